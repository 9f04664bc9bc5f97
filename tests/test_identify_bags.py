"""etv-identify on bags a rig would record: written by the independent ``rosbags`` writer, in
both rosbag2 storages (mcap, sqlite3), std_msgs/Float64 and sensor_msgs/JointState topics
under the rig's own names; bad bags get one line and a non-zero exit."""

from __future__ import annotations

import dataclasses
import json
import sqlite3

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from etv_bag.bag_reader import read_bag
from etv_bringup import bag_cli, identify_cli
from etv_bringup.identify_sim import excitation_run
from etv_core import contract
from etv_core.parameters import PhysicalParams, load_parameter_set
from etv_design.synthesis import loop_gains

TS = get_typestore(Stores.ROS2_JAZZY)
F64 = TS.types["std_msgs/msg/Float64"]
JS = TS.types["sensor_msgs/msg/JointState"]
HEADER = TS.types["std_msgs/msg/Header"]
TIME = TS.types["builtin_interfaces/msg/Time"]
BODY = dataclasses.replace(
    PhysicalParams(), J=0.0017, B=0.011, Kt=0.45, Kv=0.45, R=1.2, m1=0.07, D=0.45, theta0=0.08
)
START_NS = 1_700_000_000 * 10**9


def _joint_state(ns: int, position: float, effort: float):
    stamp = TIME(sec=ns // 10**9, nanosec=ns % 10**9)
    return JS(
        header=HEADER(stamp=stamp, frame_id=""),
        name=["throttle"],
        position=np.array([position]),
        velocity=np.array([0.0]),
        effort=np.array([effort]),
    )


def write_rig_bag(path, storage, angle, voltage, current=None, jitter_seed=None):
    """/rig/joint_states (JointState: position = angle, effort = current) and
    /rig/voltage (Float64), stamped at 1 kHz receive times (optionally jittered)."""
    rng = np.random.default_rng(jitter_seed)
    with Writer(path, version=9, storage_plugin=storage) as w:
        c_js = w.add_connection("/rig/joint_states", JS.__msgtype__, typestore=TS)
        c_u = w.add_connection("/rig/voltage", F64.__msgtype__, typestore=TS)
        for k in range(len(angle)):
            ns = START_NS + k * 1_000_000
            if jitter_seed is not None:
                ns += int(rng.integers(0, 400_000))
            effort = 0.0 if current is None else float(current[k])
            msg = _joint_state(ns, float(angle[k]), effort)
            w.write(c_js, ns, TS.serialize_cdr(msg, JS.__msgtype__))
            w.write(c_u, ns, TS.serialize_cdr(F64(data=float(voltage[k])), F64.__msgtype__))
    return path


@pytest.fixture(scope="module")
def run():
    return excitation_run(BODY, loop_gains("dv-e5"), seed=3)


RIG_TOPICS = ["--angle-topic", "/rig/joint_states", "--voltage-topic", "/rig/voltage"]


def _truth(p):
    return {
        "b": p.Kt / (p.R * p.J),
        "a": (p.Kt * p.Kv / p.R + p.B) / p.J,
        "k": p.m1 / p.J,
        "lam": p.D / p.J,
        "mu": p.Fs / p.J,
    }


def test_sqlite3_bag_of_joint_states_identifies_the_coefficients(run, tmp_path, capsys):
    bag = write_rig_bag(
        tmp_path / "rig", StoragePlugin.SQLITE3, run[contract.ANGLE], run[contract.VOLTAGE]
    )
    out = tmp_path / "params.yaml"
    assert identify_cli.main([str(bag), *RIG_TOPICS, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Kt/(R J)" in printed and "validation" in printed and "undetermined:" in printed
    got = load_parameter_set(str(out))
    assert isinstance(got, PhysicalParams)
    assert got.J == PhysicalParams().J  # the stated convention
    for name, value in _truth(BODY).items():
        assert _truth(got)[name] == pytest.approx(value, rel=0.05), name
    assert got.theta0 == pytest.approx(BODY.theta0, rel=0.05)
    loop_gains(str(out))  # etv-design takes it like any set


def test_mcap_bag_with_current_identifies_the_physical_parameters(run, tmp_path, capsys):
    bag = write_rig_bag(
        tmp_path / "rig",
        StoragePlugin.MCAP,
        run[contract.ANGLE],
        run[contract.VOLTAGE],
        run[contract.TRUTH_CURRENT],
        jitter_seed=1,  # receive times 0..0.4 ms late: resampled onto a uniform axis
    )
    out = tmp_path / "params.yaml"
    args = [str(bag), *RIG_TOPICS, "--current", "--current-topic", "/rig/joint_states"]
    assert identify_cli.main([*args, "--joint", "throttle", "--json", "--out", str(out)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["mode"] == "current"
    got = load_parameter_set(str(out))
    for name in ("J", "B", "Kt", "R", "L", "m1", "D", "Fs", "theta0"):
        assert result["estimates"][name]["value"] == getattr(got, name)
        if name == "L" and not result["estimates"]["L"]["determined"]:
            continue  # the jitter blurs L (1.5 ms against 0..0.4 ms late receipts): said so
        assert getattr(got, name) == pytest.approx(getattr(BODY, name), rel=0.05), name


def test_sqlite3_bag_without_message_definitions_reads(run, tmp_path, capsys):
    """Bags from before Iron hold no definitions: Float64 and JointState are known here."""
    n = 300
    bag = write_rig_bag(
        tmp_path / "old", StoragePlugin.SQLITE3, run[contract.ANGLE][:n], run[contract.VOLTAGE][:n]
    )
    with sqlite3.connect(bag / "old.db3") as conn:
        conn.execute("DROP TABLE message_definitions")
    data = read_bag(bag)
    assert data.topics["/rig/joint_states"].messages[7].position[0] == run[contract.ANGLE][7]
    np.testing.assert_array_equal(data.topics["/rig/voltage"].values, run[contract.VOLTAGE][:n])
    assert bag_cli.main(["info", str(bag)]) == 0
    assert "Storage id:        sqlite3" in capsys.readouterr().out


def _fails(args, capsys, *words):
    assert identify_cli.main([str(a) for a in args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err
    return err


def test_bad_bags_get_one_line_and_exit_2(run, tmp_path, capsys):
    angle, volt = run[contract.ANGLE], run[contract.VOLTAGE]
    short = write_rig_bag(tmp_path / "short", StoragePlugin.MCAP, angle[:600], volt[:600])
    _fails([short, *RIG_TOPICS], capsys, "too short")
    _fails([short], capsys, "no messages on /etv/angle", "/rig/voltage")
    still = write_rig_bag(
        tmp_path / "still", StoragePlugin.SQLITE3, np.full(3000, 0.08), volt[:3000]
    )
    _fails([still, *RIG_TOPICS], capsys, "no excitation")
    flat = np.full(3000, 12.0)
    sat = write_rig_bag(tmp_path / "sat", StoragePlugin.MCAP, angle[:3000], flat)
    _fails([sat, *RIG_TOPICS], capsys, "saturated")
    idle = write_rig_bag(tmp_path / "idle", StoragePlugin.SQLITE3, angle[:3000], 0 * volt[:3000])
    _fails([idle / "idle.db3", *RIG_TOPICS], capsys, "no excitation: the voltage")
    (tmp_path / "junk.db3").write_text("not a bag")
    _fails([tmp_path / "junk.db3"], capsys, "not a rosbag2 sqlite3 file")
    _fails([short, *RIG_TOPICS, "--current", "--current-topic", "/nope"], capsys, "/nope")
    _fails([tmp_path / "missing", *RIG_TOPICS], capsys, "no bag at")


TOPICS = (contract.ANGLE, contract.VOLTAGE, contract.TRUTH_CURRENT)


def test_lockstep_bag_is_read_tick_by_tick(run, tmp_path, capsys):
    """A lockstep run's recorder stamps with the simulated clock in batches (many samples
    share one log time): sample k of each topic is tick k at the recorded loop rate."""
    path = tmp_path / "lockstep"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.set_custom_data("log_time_clock", "ros_time_sim")
        w.set_custom_data("loop_rate_hz", "1000.0")
        conns = {t: w.add_connection(t, F64.__msgtype__, typestore=TS) for t in TOPICS}
        for k in range(run[contract.ANGLE].size):
            ns = (k // 15) * 15_000_000  # a batch of 15 ticks per log time
            for t, c in conns.items():
                w.write(c, ns, TS.serialize_cdr(F64(data=float(run[t][k])), F64.__msgtype__))
    assert identify_cli.main([str(path), "--current", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for name in ("J", "B", "Kt", "R", "m1", "D", "Fs", "theta0"):
        assert result["estimates"][name]["value"] == pytest.approx(getattr(BODY, name), rel=0.05)
