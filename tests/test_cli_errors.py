"""Every file and parameter a user supplies, wrong (issue 7): one clear line, exit != 0,
never a traceback, never a half-started suite.

Covers ``etv-run`` (scenario files, and the node parameters, gains files and CSV profiles
they name), ``etv-design`` (params files), ``etv-bag`` (bags), ``etv-record`` (output and
options) and the node entry points with bad ``--params-file`` / ``-p`` values. Most cases
call ``main(argv)`` in-process (fast); a few run the real executables, as a user would.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import next_domain_id

from etv_core.gains_format import save_gains
from etv_design.synthesis import loop_gains

BIN = Path(sys.executable).parent


def _error_lines(err: str, prefix: str = "error:") -> list[str]:
    return [line for line in err.splitlines() if prefix in line]


def _assert_one_error(rc: int, err: str, *needles: str) -> None:
    assert rc not in (0, None), err
    assert "Traceback" not in err, err
    lines = _error_lines(err)
    assert len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


@pytest.fixture(scope="module")
def gains_file(tmp_path_factory):
    return save_gains(tmp_path_factory.mktemp("gains") / "gains.yaml", loop_gains("dv-e5"))


@pytest.fixture(autouse=True)
def _domain(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(next_domain_id()))


# --- etv-run: scenario files --------------------------------------------------------------


def _files(tmp: Path) -> dict[str, Path]:
    (tmp / "empty.csv").write_text("")
    (tmp / "trunc.csv").write_text("time,angle\n0.0,0.1\n0.5,\n")
    (tmp / "text.csv").write_text("time,angle\n0.0,abc\n")
    (tmp / "gains_trunc.yaml").write_text(
        "/**:\n  ros__parameters:\n    model: {format: 1, rules: 4\n"
    )
    (tmp / "gains_empty.yaml").write_text("")
    (tmp / "gains_missing.yaml").write_text("/**:\n  ros__parameters:\n    model: {format: 1}\n")
    unstable = loop_gains("dv-e5")
    save_gains(tmp / "unstable_k.yaml", dataclasses.replace(unstable, K=-unstable.K))
    return {p.stem: p for p in tmp.iterdir()}


SCENARIOS = [  # (name, scenario text, what the one error line must name)
    ("empty", "", "a scenario is a mapping"),
    ("truncated", "duration: 1.0\nplant: {theta_init: 0.1\n", "invalid YAML at line 3"),
    ("list", "- a\n- b\n", "a scenario is a mapping"),
    ("unknown_key", "durration: 1.0\n", "unknown key(s) durration"),
    ("duration_type", "duration: abc\n", "duration must be > 0"),
    ("duration_range", "duration: -1\n", "duration must be > 0"),
    ("seed_type", "seed: 1.5\n", "seed must be an integer"),
    ("rate_range", "rate_hz: 1e9\n", "rate_hz"),
    ("params_missing", "params: nope\n", "unknown parameter set 'nope'"),
    ("nodes_no_plant", "nodes: [observer]\n", "nodes must include 'plant'"),
    ("section_scalar", "plant: 5\n", "'plant' must be a mapping"),
    ("design_type", "duration: 0.2\ndesign: {alpha: x}\n", "design: alpha"),
    ("plant_type", "duration: 0.2\nplant: {R: abc}\n", "plant: R must be a number"),
    ("plant_range", "duration: 0.2\nplant: {R: -1.0}\n", "plant: "),
    ("plant_int_type", "duration: 0.2\nplant: {disturbance.seed: x}\n", "disturbance.seed"),
    ("plant_domain", "duration: 0.2\nplant: {theta_min: 2.0}\n", "theta_min"),
    (
        "plant_typo",
        "duration: 0.2\nplant: {fault.sensor_stuk_time: 1.0}\n",
        "unknown parameter(s) fault.sensor_stuk_time",
    ),
    ("fault_type", "duration: 0.2\nplant: {fault.dropout_time: x}\n", "fault.dropout_time"),
    (
        "fault_missing_field",
        "duration: 0.2\nplant: {fault.dropout_time: 1.0}\n",
        "fault.dropout_duration",
    ),
    (
        "fault_range",
        "duration: 0.2\nplant: {fault.noise_burst_time: 1.0, "
        "fault.noise_burst_duration: -1.0, fault.noise_burst_std: 0.1}\n",
        ">= 0",
    ),
    ("watchdog_type", "duration: 0.2\nplant: {watchdog_timeout: abc}\n", "watchdog_timeout"),
    ("reference_range", "duration: 0.2\nreference: {duty: 2.0}\n", "reference: "),
    ("reference_kind", "duration: 0.2\nreference: {kind: square}\n", "kind must be one of"),
    ("csv_no_path", "duration: 0.2\nreference: {kind: csv}\n", "csv_path must name a file"),
    (
        "csv_missing",
        "duration: 0.2\nreference: {kind: csv, csv_path: {tmp}/nope.csv}\n",
        "file not found",
    ),
    (
        "csv_empty",
        "duration: 0.2\nreference: {kind: csv, csv_path: {tmp}/empty.csv}\n",
        "no data rows",
    ),
    (
        "csv_truncated",
        "duration: 0.2\nreference: {kind: csv, csv_path: {tmp}/trunc.csv}\n",
        "line 3: missing value",
    ),
    (
        "csv_text",
        "duration: 0.2\nreference: {kind: csv, csv_path: {tmp}/text.csv}\n",
        "non-numeric",
    ),
    (
        "controller_strategy",
        "duration: 0.2\ncontroller: {strategy: bogus}\n",
        "strategy must be one of",
    ),
    ("controller_range", "duration: 0.2\ncontroller: {ki: -5.0}\n", "controller: "),
    ("controller_fallback", "duration: 0.2\ncontroller: {fallback_ticks: 0}\n", "fallback_ticks"),
    (
        "observer_residual",
        "duration: 0.2\nobserver: {residual.threshold: -1.0}\n",
        "residual.threshold",
    ),
    (
        "gains_truncated",
        "duration: 0.2\nobserver: {gains_file: {tmp}/gains_trunc.yaml}\n",
        "invalid YAML",
    ),
    (
        "gains_empty",
        "duration: 0.2\ncontroller: {gains_file: {tmp}/gains_empty.yaml}\n",
        "gains_empty.yaml: ",
    ),
    (
        "gains_missing_field",
        "duration: 0.2\ncontroller: {gains_file: {tmp}/gains_missing.yaml}\n",
        "missing field",
    ),
    ("gains_nofile", "duration: 0.2\nobserver: {gains_file: {tmp}/nope.yaml}\n", "cannot read"),
    (  # negated K: every local closed loop unstable
        "gains_unstable",
        "duration: 0.2\ncontroller: {gains_file: {tmp}/unstable_k.yaml}\n",
        "unstable against dv-e5: the closed loop A_1 - B_1 K_1 has the eigenvalue 307.073",
    ),
]


@pytest.mark.parametrize("name, text, needle", SCENARIOS, ids=[s[0] for s in SCENARIOS])
def test_etv_run_bad_scenario(tmp_path, capsys, name, text, needle):
    from etv_bringup.run import main

    _files(tmp_path)
    path = tmp_path / f"{name}.yaml"
    path.write_text(text.replace("{tmp}", str(tmp_path)))
    out = tmp_path / "out"
    rc = main(
        [
            "--scenario",
            str(path),
            "--out",
            str(out),
            "--quiet",
            "--no-plots",
            "--domain-id",
            str(next_domain_id()),
        ]
    )
    _assert_one_error(rc, capsys.readouterr().err, needle)
    assert not out.exists()  # nothing was started or written


def test_etv_run_many_processes_bad_scenario_starts_nothing(tmp_path):
    path = tmp_path / "typo.yaml"
    path.write_text("duration: 0.2\ncontroller: {kii: 5.0}\n")
    out = tmp_path / "out"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    t0 = time.monotonic()
    proc = subprocess.run(
        [
            str(BIN / "etv-run"),
            "--scenario",
            str(path),
            "--processes",
            "many",
            "--out",
            str(out),
            "--quiet",
            "--domain-id",
            str(next_domain_id()),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    _assert_one_error(proc.returncode, proc.stderr, "controller: unknown parameter(s) kii")
    assert not out.exists()
    assert "etv_plant" not in proc.stderr and "[INFO]" not in proc.stderr  # no node started
    assert time.monotonic() - t0 < 60


def test_etv_run_bad_arguments(tmp_path, capsys):
    from etv_bringup.run import main

    for argv in (
        ["--duration", "-1"],
        ["--seed", "-2"],
        ["--domain-id", "999"],
        ["--mode", "fast"],
        ["--duration", "abc"],
    ):
        with pytest.raises(SystemExit) as exc:
            main(argv + ["--out", str(tmp_path / "o")])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and "error:" in err
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "metadata.yaml").write_text("x: 1\n")
    rc = main(["--out", str(tmp_path / "full"), "--quiet"])
    _assert_one_error(rc, capsys.readouterr().err, "exists and is not empty")


REFERENCE_CSVS = [
    ("range", "time,angle\n0,0.1\n0.5,2.0\n", "outside the stops [-0.05, 1.65] rad"),
    ("order", "0,0.1\n0.5,0.2\n0.4,0.3\n", "line 3: time 0.4 decreases"),
    ("absurd", "0,0.1\n0.5,0.1\n0.500001,0.5\n1,0.5\n", "exceeds 1e+06 rad/s^2"),
    ("text", "0,0.1\n0.5,abc\n", "non-numeric value"),
]


@pytest.mark.parametrize("name,text,message", REFERENCE_CSVS, ids=[c[0] for c in REFERENCE_CSVS])
def test_etv_run_reference_csv_errors_are_one_line(tmp_path, capsys, name, text, message):
    from etv_bringup.run import main

    path = tmp_path / f"{name}.csv"
    path.write_text(text)
    rc = main(["--reference", str(path), "--out", str(tmp_path / "bag"), "--quiet"])
    _assert_one_error(rc, capsys.readouterr().err, message)
    assert not (tmp_path / "bag").exists()


def test_etv_run_reference_csv_sets_the_profile_and_duration(tmp_path):
    from etv_bringup.scenario import load_scenario

    path = tmp_path / "pedal.csv"
    path.write_text("time,angle\n0,0.1\n0.4,0.9\n1.5,0.3\n")
    s = load_scenario("paper").with_reference_file(path)
    assert s.duration == 1.5 and s.sections["reference"]["csv_path"] == str(path.resolve())
    assert s.sections["reference"]["kind"] == "csv"
    assert load_scenario("paper").with_reference_file(path, duration=0.7).duration == 0.7


@pytest.mark.parametrize(
    "params,message",
    [("absent.yaml", "absent.yaml: cannot read"), ("paper-table1", "not a physical set")],
)
def test_etv_run_params_errors_are_one_line(tmp_path, capsys, params, message):
    from etv_bringup.run import main

    rc = main(["--params", params, "--out", str(tmp_path / "bag"), "--quiet"])
    _assert_one_error(rc, capsys.readouterr().err, message)
    assert not (tmp_path / "bag").exists()


def test_etv_run_params_sets_the_plant_and_the_design_set(tmp_path):
    from etv_bringup.scenario import load_scenario
    from etv_core.parameters import PhysicalParams, as_dict

    p = PhysicalParams()
    body = dataclasses.replace(p, Kt=0.8 * p.Kt, Kv=0.8 * p.Kv, J=1.1 * p.J)
    path = tmp_path / "body.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": as_dict(body)}}))
    s = load_scenario("paper").with_overrides(params=str(path))
    assert s.params == str(path) and s.plant_params() == body
    assert s.node_parameters()["etv_plant"]["Kt"] == pytest.approx(body.Kt)


# --- etv-design: params files ---------------------------------------------------------------

DESIGN_FILES = [
    ("empty", "", "not a ROS params file"),
    ("truncated", "/**:\n  ros__parameters:\n    J: [1.0, 2\n", "invalid YAML at line"),
    ("no_section", "foo: 1\n", "no 'ros__parameters' section"),
    ("wrong_type", "/**:\n  ros__parameters:\n    J: abc\n", "J must be a number"),
    ("out_of_range", "/**:\n  ros__parameters:\n    R: -1.0\n", "R must be > 0"),
    ("not_finite", "/**:\n  ros__parameters:\n    B: .nan\n", "B must be finite"),
    (
        "reduced_missing",
        "/**:\n  ros__parameters:\n    model: reduced\n    a21: -40.0\n",
        "missing field(s)",
    ),
    ("bad_model", "/**:\n  ros__parameters:\n    model: quantum\n", "model must be"),
]


@pytest.mark.parametrize("name, text, needle", DESIGN_FILES, ids=[d[0] for d in DESIGN_FILES])
def test_etv_design_bad_params_file(tmp_path, capsys, name, text, needle):
    from etv_design.cli import main

    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    rc = main(["--params", str(path), "--out", str(tmp_path / "gains.yaml")])
    _assert_one_error(rc, capsys.readouterr().err, needle)
    assert not (tmp_path / "gains.yaml").exists()


def test_etv_design_bad_arguments(tmp_path, capsys):
    from etv_design.cli import main

    assert main(["--params", str(tmp_path / "nope.yaml")]) == 2
    _assert_one_error(2, capsys.readouterr().err, "cannot read")
    for argv in (
        ["--alpha", "x"],
        ["--alpha", "-1"],
        ["--region", "1"],
        ["--u-max", "nan"],
        ["--membership", "fuzzy"],
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "Traceback" not in err and "error:" in err


# --- etv-bag: bags -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def good_bag(tmp_path_factory):
    """A small real bag: 0.1 s of the paper scenario through the lockstep nodes."""
    from etv_bringup.run import run
    from etv_bringup.scenario import load_scenario

    out = tmp_path_factory.mktemp("bag") / "good"
    run(
        load_scenario("paper").with_overrides(duration=0.1),
        out=out,
        domain_id=next_domain_id(),
        progress=False,
    )
    return out


def _bad_bags(tmp: Path, good: Path) -> dict[str, tuple[Path, str]]:
    mcap = next(good.glob("*.mcap"))
    data = mcap.read_bytes()
    cases = {}

    def bag(name, files):
        d = tmp / name
        d.mkdir()
        for fname, content in files.items():
            (d / fname).write_bytes(content)
        return d

    cases["missing"] = (tmp / "nope", "no bag at")
    cases["empty_dir"] = (bag("empty_dir", {}), "has no .mcap file")
    cases["garbage"] = (bag("garbage", {"garbage_0.mcap": b"hello, not mcap"}), "not an MCAP file")
    cases["empty_mcap"] = (bag("empty_mcap", {"empty_mcap_0.mcap": b""}), "")
    cases["truncated_header"] = (bag("truncated_header", {"t_0.mcap": data[:100]}), "no messages")
    cases["text_file"] = (tmp / "notes.txt", "not an MCAP file")
    (tmp / "notes.txt").write_text("hello\n")
    cases["metadata_truncated"] = (
        bag(
            "metadata_truncated",
            {mcap.name: data, "metadata.yaml": b"rosbag2_bagfile_information: {version: 9\n"},
        ),
        "invalid YAML",
    )
    cases["metadata_empty"] = (
        bag("metadata_empty", {mcap.name: data, "metadata.yaml": b""}),
        "no 'rosbag2_bagfile_information'",
    )
    cases["metadata_wrong_type"] = (
        bag(
            "metadata_wrong_type",
            {
                mcap.name: data,
                "metadata.yaml": b"rosbag2_bagfile_information: {relative_file_paths: 5}\n",
            },
        ),
        "relative_file_paths",
    )
    cases["metadata_names_missing_file"] = (
        bag(
            "metadata_names_missing_file", {"metadata.yaml": (good / "metadata.yaml").read_bytes()}
        ),
        "is missing",
    )
    return cases


@pytest.mark.parametrize("command", ["metrics", "export", "plot"])
def test_etv_bag_bad_bags(tmp_path, capsys, good_bag, command):
    from etv_bringup.bag_cli import main

    (tmp_path / "bags").mkdir()
    for name, (path, needle) in _bad_bags(tmp_path / "bags", good_bag).items():
        argv = [command, str(path)] + (
            ["--csv", str(tmp_path / f"csv_{name}")] if command == "export" else []
        )
        rc = main(argv)
        err = capsys.readouterr().err
        assert rc == 2, (name, err)
        assert "Traceback" not in err, (name, err)
        lines = _error_lines(err, "etv-bag: error:")
        assert len(lines) == 1 and needle in lines[0], (name, err)


def test_etv_bag_killed_recorder_bag_is_read_with_a_warning(tmp_path, capsys, good_bag):
    """Truncated in the middle (a recorder killed): every complete chunk is read, rc 0."""
    from etv_bringup.bag_cli import main

    mcap = next(good_bag.glob("*.mcap"))
    half = tmp_path / "half"
    half.mkdir()
    data = mcap.read_bytes()
    (half / mcap.name).write_bytes(data[: len(data) * 3 // 4])
    assert main(["info", str(half)]) == 0
    err = capsys.readouterr().err
    assert "was not closed" in err and "Traceback" not in err
    assert main(["info", str(good_bag)]) == 0 and "warning" not in capsys.readouterr().err
    shutil.rmtree(half)


def test_etv_bag_bad_arguments(capsys):
    from etv_bringup.bag_cli import main

    for argv in ([], ["frobnicate", "x"], ["metrics"], ["metrics", "x", "--band", "abc"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        assert "Traceback" not in capsys.readouterr().err


# --- etv-record ----------------------------------------------------------------------------


def test_etv_record_bad_output_and_options(tmp_path, capsys):
    from etv_bag.recorder_node import main

    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "metadata.yaml").write_text("x: 1\n")
    (tmp_path / "file").write_text("x")
    for argv, needle in (
        (["--out", str(tmp_path / "old")], "already holds a bag"),
        (["--out", str(tmp_path / "file")], "is a file"),
        (["--out", str(tmp_path / "n1"), "--custom-data", "foo"], "KEY=VALUE"),
        (["--out", str(tmp_path / "n2"), "--chunk-size", "-5"], "chunk_size"),
        (["--out", str(tmp_path / "n3"), "--flush-period", "nan"], "flush_period"),
    ):
        rc = main(argv)
        _assert_one_error(rc, capsys.readouterr().err, needle)
    assert not any((tmp_path / n).exists() for n in ("n1", "n2", "n3"))


# --- node entry points: --params-file and -p -----------------------------------------------


def _params(tmp: Path, node: str, name: str, body: str) -> Path:
    path = tmp / f"{node}_{name}.yaml"
    path.write_text(body)
    return path


NODE_CASES = [  # (entry module, node name, params body or None for raw text, needle)
    ("etv_plant.node", "etv_plant", "", "the file is empty"),
    (
        "etv_plant.node",
        "etv_plant",
        "etv_plant:\n  ros__parameters:\n    R: [1.0, 2\n",
        "invalid YAML at line",
    ),
    (
        "etv_plant.node",
        "etv_plant",
        "etv_plant:\n  ros__parameters:\n    R: abc\n",
        "R must be a number",
    ),
    (
        "etv_plant.node",
        "etv_plant",
        "etv_plant:\n  ros__parameters:\n    R: -1.0\n",
        "Parameter R out of range",
    ),
    (
        "etv_plant.node",
        "etv_plant",
        "etv_plant:\n  ros__parameters:\n    sensor.seed: x\n",
        "sensor.seed",
    ),
    (
        "etv_plant.node",
        "etv_plant",
        "etv_plant:\n  ros__parameters:\n    fault.actuator_loss_time: 1.0\n",
        "fault.actuator_loss_duration",
    ),
    ("etv_plant.node", "etv_plant", "etv_plant: 5\n", "has no 'ros__parameters'"),
    (
        "etv_observer.node",
        "etv_observer",
        "etv_observer:\n  ros__parameters:\n    gains_file: {tmp}/nope.yaml\n",
        "cannot read",
    ),
    (
        "etv_observer.node",
        "etv_observer",
        "etv_observer:\n  ros__parameters:\n    gains_file: {gains}\n    residual.limit: 0\n",
        "residual.limit",
    ),
    (
        "etv_controller.node",
        "etv_controller",
        "etv_controller:\n  ros__parameters:\n    gains_file: {gains}\n    strategy: bogus\n",
        "strategy must be one of",
    ),
    (
        "etv_controller.node",
        "etv_controller",
        "etv_controller:\n  ros__parameters:\n    gains_file: {gains}\n    ki: abc\n",
        "ki",
    ),
    (
        "etv_reference.node",
        "etv_reference",
        "etv_reference:\n  ros__parameters:\n    kind: csv\n    csv_path: {tmp}/empty.csv\n",
        "no data rows",
    ),
    (
        "etv_reference.node",
        "etv_reference",
        "etv_reference:\n  ros__parameters:\n    duty: 3.0\n",
        "duty",
    ),
]


@pytest.mark.parametrize(
    "module, node, body, needle", NODE_CASES, ids=[f"{c[1]}-{i}" for i, c in enumerate(NODE_CASES)]
)
def test_node_entry_point_bad_params_file(tmp_path, capsys, gains_file, module, node, body, needle):
    import importlib

    (tmp_path / "empty.csv").write_text("")
    path = _params(
        tmp_path,
        node,
        "bad",
        body.replace("{tmp}", str(tmp_path)).replace("{gains}", str(gains_file)),
    )
    main = importlib.import_module(module).main
    rc = main([node, "--ros-args", "--params-file", str(path)])
    _assert_one_error(rc, capsys.readouterr().err, needle)


def test_node_entry_point_missing_params_file_and_bad_ros_args(tmp_path, capsys):
    from etv_plant.node import main

    rc = main(["etv-plant", "--ros-args", "--params-file", str(tmp_path / "nope.yaml")])
    _assert_one_error(rc, capsys.readouterr().err, "file not found")
    rc = main(["etv-plant", "--ros-args", "-p", "R"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and "parameter override rule" in err


@pytest.mark.parametrize("entry", ["etv-plant", "etv-observer", "etv-controller"])
def test_real_executable_with_an_empty_params_file(tmp_path, entry):
    path = tmp_path / "empty.yaml"
    path.write_text("")
    env = dict(
        os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(next_domain_id())
    )
    proc = subprocess.run(
        [str(BIN / entry), "--ros-args", "--params-file", str(path)],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    _assert_one_error(proc.returncode, proc.stderr, "the file is empty")
