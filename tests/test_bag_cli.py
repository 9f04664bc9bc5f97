"""etv-bag on synthetic lockstep bags whose answers are known."""

from __future__ import annotations

import csv
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import serialize_message

from etv_bag.bag_writer import Rosbag2McapWriter, qos_profile
from etv_bringup.bag_cli import main
from etv_bringup.metrics import RECOVERY_BAND
from etv_core import contract

RATE, SECONDS = 1000.0, 4.0
T_PERTURB, PERTURB_TAU, OBS_OFFSET = 3.2, 0.1, 0.001
TICKS = int(RATE * SECONDS)


def _cdr(value: float) -> bytes:
    return b"\x00\x01\x00\x00" + struct.pack("<d", value)


def _signals(tau: float) -> dict[str, np.ndarray]:
    """Reference edges at 0.5 s (0 -> pi/2) and 2.5 s (back to 0), first-order response,
    a decaying perturbation from 3.2 s, a noisy disturbance that steps at 3.2 s."""
    t = np.arange(TICKS) / RATE
    ref = np.where((t >= 0.5) & (t < 2.5), math.pi / 2, 0.0)
    y = np.zeros_like(t)
    for start, stop, before, after in ((0.5, 2.5, 0.0, math.pi / 2), (2.5, 9.0, math.pi / 2, 0.0)):
        on = (t >= start) & (t < stop)
        y[on] = after + (before - after) * np.exp(-(t[on] - start) / tau)
    later = t >= T_PERTURB
    y[later] += 0.2 * np.exp(-(t[later] - T_PERTURB) / PERTURB_TAU)
    u = np.clip(30.0 * (ref - y), -12.0, 12.0)
    rng = np.random.default_rng(3)
    velocity = np.gradient(y, t)
    return {
        contract.REFERENCE: ref,
        contract.ANGLE: y,
        contract.TRUTH_ANGLE: y,
        contract.ESTIMATE_ANGLE: y + OBS_OFFSET,
        contract.TRUTH_VELOCITY: velocity,
        contract.ESTIMATE_VELOCITY: velocity - 2 * OBS_OFFSET,
        contract.VOLTAGE: 30.0 * (ref - y),
        contract.TRUTH_VOLTAGE_APPLIED: u,
        contract.TRUTH_CURRENT: u / 1.5,
        contract.TRUTH_DISTURBANCE: rng.normal(0.0, 0.01, t.size) + np.where(later, 0.5, 0.0),
    }


def make_bag(bag_dir: Path, tau: float = 0.04, stop_after: int | None = None) -> Path:
    """A lockstep bag as the recorder writes it: log_time is sim time, stamped in batches of
    5 ticks (a recorder that lags), publish_time is wall time at 4x real time."""
    qos = [qos_profile("keep_last", contract.QOS.depth, "reliable", "volatile")]
    sig = _signals(tau)
    writer = Rosbag2McapWriter(
        bag_dir,
        {t: (ty, qos) for t, ty in contract.TOPIC_TYPES.items()},
        chunk_size=16 * 1024,
        custom_data={
            "log_time_clock": "ros_time_sim",
            "publish_time_clock": "system",
            "loop_rate_hz": repr(RATE),
        },
    )
    for k in range(TICKS if stop_after is None else stop_after):
        log = (k // 5) * 5_000_000
        pub = 1_800_000_000_000_000_000 + k * 250_000
        for topic in contract.DATA_TOPICS:
            writer.add_message(topic, _cdr(float(sig[topic][k])), log, pub)
        if k % 100 == 0:
            diag = DiagnosticArray(
                status=[
                    DiagnosticStatus(
                        name="/etv_plant",
                        message="ok",
                        values=[KeyValue(key="deadline_misses", value=str(k // 100))],
                    )
                ]
            )
            writer.add_message(contract.DIAGNOSTICS, serialize_message(diag), log, pub)
    if stop_after is None:
        writer.close()
    else:
        writer.flush()  # then abandoned, as by a killed recorder
    return bag_dir


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    return make_bag(root / "fast", tau=0.04), make_bag(root / "slow", tau=0.08)


def _run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_info(bags, capsys):
    code, out, err = _run(capsys, "info", bags[0])
    assert code == 0 and err == ""
    assert "Files:             fast_0.mcap" in out
    assert "Storage id:        mcap" in out and "ROS Distro:        jazzy" in out
    assert "Complete:          yes" in out
    assert f"Messages:          {TICKS * 10 + TICKS // 100}" in out
    for topic in contract.DATA_TOPICS:  # rate from log times stamped in batches of 5 ticks
        assert (
            f"Topic: {topic} | Type: std_msgs/msg/Float64 | Count: {TICKS} | Rate: 1001.0 Hz" in out
        )
    assert "Topic: /diagnostics | Type: diagnostic_msgs/msg/DiagnosticArray | Count: 40" in out


def test_metrics_json_matches_construction(bags, capsys):
    code, out, _ = _run(capsys, "metrics", bags[0], "--json", "--perturbation-time", T_PERTURB)
    assert code == 0
    m = json.loads(out)
    assert m["time_base"] == "index" and m["complete"]
    ts = 0.04 * math.log(50.0)
    assert [e["step"] for e in m["edges"]] == pytest.approx([math.pi / 2, -math.pi / 2])
    assert [e["settling_time"] for e in m["edges"]] == pytest.approx([ts, ts], abs=1.5e-3)
    assert m["settling"]["max_overshoot_pct"] == 0.0
    assert m["observer"]["angle"]["rms"] == pytest.approx(OBS_OFFSET)
    assert m["observer"]["velocity"]["max_abs"] == pytest.approx(2 * OBS_OFFSET)
    assert m["voltage"]["applied_min"] == pytest.approx(-12.0)
    assert m["voltage"]["applied_max"] == pytest.approx(12.0)
    assert m["voltage"]["command_max"] == pytest.approx(30.0 * math.pi / 2)
    band = RECOVERY_BAND  # absolute, not 2 % of the last step
    rec = m["perturbation"]
    assert rec["source"] == "given" and rec["peak_abs_error"] == pytest.approx(0.2, abs=1e-6)
    assert rec["recovery_time"] == pytest.approx(PERTURB_TAU * math.log(0.2 / band), abs=1.5e-3)
    assert all(v["missing"] == 0 for v in m["messages"].values() if "missing" in v)
    assert m["loop_timing"]["realtime_factor"] == pytest.approx(4.0, rel=1e-3)
    assert m["diagnostics"]["/etv_plant"]["values"] == {"deadline_misses": "39"}
    assert m["tracking"]["iae"] > 0 and m["tracking"]["ise"] > 0


def test_metrics_text_and_detected_perturbation(bags, capsys):
    code, out, _ = _run(capsys, "metrics", bags[0])
    assert code == 0
    assert "settling time mean (2 %/1 mrad band)" in out and "IAE" in out and "recovery time" in out
    code, out, _ = _run(capsys, "metrics", bags[0], "--json")
    rec = json.loads(out)["perturbation"]
    assert rec["source"] == "detected" and rec["time"] == pytest.approx(T_PERTURB, abs=0.02)


def test_plot_writes_the_seven_figures(bags, tmp_path, capsys):
    code, out, _ = _run(capsys, "plot", bags[0], "--out", tmp_path / "png")
    assert code == 0
    names = sorted(Path(p).name for p in out.split())
    assert names == [
        "fig3_noise.png",
        "fig4_angle.png",
        "fig5_tracking_error.png",
        "fig6_voltage.png",
        "fig7_velocity.png",
        "fig8_perturbation.png",
        "fig9_observer_error.png",
    ]
    for name in names:
        assert (tmp_path / "png" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_of_two_bags_overlays_them(bags, tmp_path, capsys):
    code, out, _ = _run(capsys, "plot", bags[0], bags[1], "--out", tmp_path / "ov")
    assert code == 0
    assert sorted(Path(p).name for p in out.split()) == [
        "compare_angle.png",
        "compare_tracking_error.png",
        "compare_voltage.png",
    ]


def test_plot_marks_come_from_the_metrics(bags):
    from etv_bag.bag_reader import read_bag
    from etv_bringup.metrics import bag_metrics
    from etv_bringup.plots import _segments, run_line

    bag = read_bag(bags[0])
    m = bag_metrics(bag)
    segs = _segments(m, SECONDS)
    assert [round(e["time"], 6) for e, _, _ in segs] == [0.5, 2.5]
    # the second segment ends at the perturbation, as the metrics' does
    assert [end for _, end, _ in segs] == [2.5, pytest.approx(T_PERTURB, abs=0.02)]
    assert [hw for _, _, hw in segs] == [pytest.approx(0.02 * math.pi / 2)] * 2
    assert run_line(bag).startswith(f"run {Path(bags[0]).name} | controller ")


def test_export_csv(bags, tmp_path, capsys):
    code, _, _ = _run(capsys, "export", bags[0], "--csv", tmp_path / "csv")
    assert code == 0
    with open(tmp_path / "csv" / "etv_angle.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["log_time_ns", "publish_time_ns", "t_s", "value"] and len(rows) == TICKS + 1
    with open(tmp_path / "csv" / "signals.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "t_s" and contract.ANGLE in rows[0] and len(rows) == TICKS + 1
    assert float(rows[1001][0]) == pytest.approx(1.0)
    with open(tmp_path / "csv" / "diagnostics.csv") as f:
        rows = list(csv.reader(f))
    assert rows[1][3:5] == ["/etv_plant", "0"] and rows[-1][-1] == "deadline_misses=39"


def test_compare(bags, tmp_path, capsys):
    code, out, _ = _run(capsys, "compare", bags[0], bags[1], "--out", tmp_path / "cmp")
    assert code == 0
    line = next(ln for ln in out.splitlines() if "settling time mean" in ln)
    fast, slow = (float(x) for x in line.split()[-4::2])
    assert fast == pytest.approx(0.04 * math.log(50), abs=1.5e-3)
    assert slow == pytest.approx(0.08 * math.log(50), abs=1.5e-3)
    assert sorted(p.name for p in (tmp_path / "cmp").iterdir()) == [
        "compare_angle.png",
        "compare_tracking_error.png",
        "compare_voltage.png",
    ]
    code, out, _ = _run(capsys, "compare", bags[0], bags[1], "--json", "--out", tmp_path / "c2")
    assert code == 0 and set(json.loads(out)) == {"a", "b"}


def test_killed_recorder_bag_is_read_up_to_the_flush(tmp_path, capsys):
    bag = make_bag(tmp_path / "killed", stop_after=1500)
    code, out, err = _run(capsys, "info", bag)
    assert code == 0 and "Complete:          no" in out
    assert "Count: 1500 |" in out and "warning" in err and err.count("\n") == 1


@pytest.mark.parametrize(
    "setup, message",
    [
        (lambda p: p / "missing", "no bag at"),
        (lambda p: (p / "empty").mkdir() or p / "empty", "has no .mcap file"),
        (
            lambda p: (p / "junk.mcap").write_bytes(b"not an mcap file at all") and p / "junk.mcap",
            "is not an MCAP file",
        ),
    ],
)
def test_bad_bags_are_one_line_errors(tmp_path, capsys, setup, message):
    code, out, err = _run(capsys, "metrics", setup(tmp_path))
    assert code == 2 and out == ""
    assert err.startswith("etv-bag: error: ") and message in err and err.count("\n") == 1


def test_truncated_before_first_chunk(tmp_path, capsys):
    bag = make_bag(tmp_path / "early", stop_after=1500)
    mcap = bag / "early_0.mcap"
    mcap.write_bytes(mcap.read_bytes()[:600])
    code, _, err = _run(capsys, "metrics", bag)
    assert code == 2 and "holds no messages" in err


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["metrics", "x", "--time-base", "wall"])
    assert exc.value.code == 2
