"""Faults (issue 7): injection, detection, the safe fallback, and processes killed and restarted.

* cores: :mod:`etv_plant.faults`, :mod:`etv_observer.residual`, :mod:`etv_controller.fallback`;
* the closed loop on the cores for each shipped ``faults-*`` scenario: detected (or, for
  the offset, honestly not until the plate rests on its stop), safe 0 V, limp-home;
* a fault scenario through the four lockstep nodes: bag complete and readable, bit for bit
  the pure cores;
* realtime with the controller or the observer as a real process (their entry points),
  killed with SIGKILL and restarted: the plant's watchdog takes the plate to limp-home, the
  loop recovers, the restarted observer re-converges; the bag recorded meanwhile is complete.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import next_domain_id, spin_until

from etv_bag.bag_reader import read_bag
from etv_bringup.scenario import load_scenario
from etv_bringup.simulate import simulate
from etv_controller.fallback import PLAUSIBLE_ANGLE, SAFE_VOLTAGE, SafeController
from etv_controller.pdc import ControllerConfig, PDCController
from etv_core import contract
from etv_core.errors import ParameterError
from etv_core.gains_format import load_gains, save_gains
from etv_design.synthesis import loop_gains
from etv_observer.nuio import NUIO
from etv_observer.residual import MonitoredObserver, ResidualConfig, ResidualMonitor
from etv_plant.faults import FaultInjector, Faults
from etv_ros.qos import topic_qos

DT = 1e-3
THETA0 = 0.1


@pytest.fixture(scope="module")
def gains():
    return loop_gains("dv-e5")


@pytest.fixture(scope="module")
def gains_file(tmp_path_factory, gains):
    return save_gains(tmp_path_factory.mktemp("gains") / "gains.yaml", gains)


# --- fault injection core ---------------------------------------------------------------


def test_faults_are_off_by_default_and_validated():
    inj = FaultInjector()
    assert not Faults().any
    assert [inj.measure(k * DT, 0.3 + k) for k in range(5)] == [0.3 + k for k in range(5)]
    assert inj.voltage(0.0, 5.0) == 5.0
    for bad, match in [
        (dict(sensor_stuck_time="x"), "sensor_stuck_time must be a number"),
        (dict(noise_burst_time=1.0, noise_burst_duration=1.0), "noise_burst_std"),
        (dict(dropout_time=1.0), "dropout_duration"),
        (dict(actuator_loss_time=1.0, actuator_loss_duration=-1.0), ">= 0"),
        (dict(sensor_offset_time=1.0, sensor_offset_value=math.inf), "finite"),
        (dict(seed=-1), "seed"),
        (dict(dropout_time=math.nan), "number"),
    ]:
        with pytest.raises(ParameterError, match=match):
            Faults(**bad)


def test_each_fault_acts_in_its_window():
    f = Faults(
        sensor_stuck_time=0.004,
        sensor_offset_time=0.002,
        sensor_offset_value=0.5,
        dropout_time=0.006,
        dropout_duration=0.002,
        actuator_loss_time=0.001,
        actuator_loss_duration=0.002,
        noise_burst_time=0.008,
        noise_burst_duration=0.001,
        noise_burst_std=0.1,
    )
    inj = FaultInjector(f)
    ys = [inj.measure(k * DT, 0.01 * k) for k in range(10)]
    assert ys[:2] == [0.0, 0.01]  # healthy
    assert ys[2:4] == pytest.approx([0.52, 0.53])  # offset from 2 ms
    assert ys[4] == ys[5] == pytest.approx(0.54)  # stuck from 4 ms (offset included)
    assert math.isnan(ys[6]) and math.isnan(ys[7])  # dropout [6, 8) ms
    assert ys[8] == ys[9] == pytest.approx(0.54)  # stuck wins over the noise burst
    assert inj.ticks["dropout"] == 2 and inj.ticks["noise_burst"] == 1
    assert [inj.voltage(k * DT, 7.0) for k in range(4)] == [7.0, 0.0, 0.0, 7.0]
    noisy = FaultInjector(
        Faults(noise_burst_time=0.0, noise_burst_duration=0.003, noise_burst_std=0.1, seed=5)
    )
    a = [noisy.measure(k * DT, 0.2) for k in range(5)]
    again = FaultInjector(
        Faults(noise_burst_time=0.0, noise_burst_duration=0.003, noise_burst_std=0.1, seed=5)
    )
    assert a == [again.measure(k * DT, 0.2) for k in range(5)]  # seeded
    assert all(v != 0.2 for v in a[:3]) and a[3:] == [0.2, 0.2]


# --- residual monitor and safe controller cores -------------------------------------------


def test_residual_fault_heals_and_latches_for_good_on_the_third_confirmation():
    m = ResidualMonitor(ResidualConfig(threshold=0.01, limit=5, heal_ticks=20), (0.0, 1.0))
    for confirmation in (1, 2, 3):
        for _ in range(5):
            m.update(0.5, 0.7)
        assert m.latched and m.confirmations == confirmation
        for _ in range(19):
            m.update(0.5, 0.5)
            m.update(None, None)  # no new sample: neither counts nor heals
        assert m.latched
        m.update(0.5, 0.5)  # the 20th good tick in a row
        assert m.latched == (confirmation == 3) and m.heals == min(confirmation, 2)
    assert m.permanent
    for _ in range(1000):
        m.update(0.5, 0.5)
    assert m.latched  # a recurring fault stays until restart
    never = ResidualMonitor(ResidualConfig(limit=1, heal_ticks=0), (0.0, 1.0))
    never.update(math.nan, None)
    for _ in range(1000):
        never.update(0.5, 0.5)
    assert never.latched and never.heals == 0


def test_residual_monitor_debounces_and_latches():
    m = ResidualMonitor(ResidualConfig(threshold=0.01, limit=5), (0.0, 1.0))
    for _ in range(100):  # isolated bad ticks never latch
        m.update(0.5, 0.5)
        assert not m.update(0.5, 0.6)
    assert m.bad_ticks == 100 and m.counter == 1
    m.update(0.5, 0.5)
    for _k in range(4):
        assert not m.update(0.5, 0.7)
    assert m.update(0.5, 0.7) and m.latched  # 5 bad ticks in a row
    for _ in range(50):
        m.update(0.5, 0.5)
    assert m.latched  # confirmed: not healed by 50 good ticks
    m2 = ResidualMonitor(ResidualConfig(limit=2), (0.0, 1.0))
    m2.update(math.nan, 0.5)
    m2.update(None, 0.5)  # no new sample (realtime): not judged
    assert not m2.latched and m2.counter == 1
    m2.update(1e300, 0.5)  # out of the plate's travel + margin
    assert m2.latched and (m2.non_finite, m2.out_of_range, m2.missing) == (1, 1, 1)
    with pytest.raises(ParameterError, match="residual.limit"):
        ResidualConfig(limit=0)
    with pytest.raises(ParameterError, match="residual.threshold"):
        ResidualConfig(threshold=-1.0)


def test_monitored_observer_rejects_clamps_and_withholds_estimates(gains):
    obs = MonitoredObserver(NUIO(gains), ResidualConfig(limit=20), (-0.05, 1.65), 12.0)
    obs.update(0.0, 0.3, 0.0)
    for _ in range(5):
        x = obs.update(DT, 0.3, 0.0)
    for bad_y in (math.nan, math.inf, -math.inf, 1e300, -1e300):
        held = obs.update(DT, bad_y, 0.0)
        assert np.all(np.isfinite(held)) and held[0] == pytest.approx(x[0], abs=1e-3)
    x = obs.update(DT, 0.3, 1e300)  # clamped to the supply, counted
    assert np.all(np.isfinite(x)) and obs.clamped == 1
    obs.update(DT, 0.3, math.nan)
    assert obs.rejected == 6 and not obs.latched
    for _ in range(20):
        x = obs.update(DT, math.nan, 0.0)  # a dropout
    assert obs.latched and np.all(np.isnan(x))  # withheld: the controller falls back


def test_safe_controller_holds_then_falls_back_then_recovers(gains):
    safe = SafeController(PDCController(gains), fallback_ticks=5)
    u0 = safe.update(DT, (0.5, 0.0), 0.5, 0.8)
    assert u0 != 0.0
    for bad in [
        (math.nan, 0.0, 0.8),
        (0.5, math.inf, 0.8),
        (0.5, 0.0, -math.inf),
        (1e300, 0.0, 0.8),
    ]:
        assert safe.update(DT, bad[:2], 0.5, bad[2]) == u0  # held
    assert not safe.fallback and safe.rejected == 4
    assert safe.update(DT, (0.5, 1e300), 0.5, 0.8) == SAFE_VOLTAGE  # 5th in a row
    assert safe.fallback and safe.fallbacks == 1
    assert safe.update(DT, (2 * PLAUSIBLE_ANGLE, 0.0), 0.5, 0.8) == SAFE_VOLTAGE
    u = safe.update(DT, (0.5, 0.0), 0.5, 0.8)  # valid again: core reset, control resumes
    assert not safe.fallback and safe.recoveries == 1 and u != 0.0 and safe.core.z == 0.0
    with pytest.raises(ParameterError, match="fallback_ticks"):
        ControllerConfig(fallback_ticks=0)
    with pytest.raises(ValueError):
        safe.update(-1.0, (0.5, 0.0), 0.5, 0.8)


def test_model_error_is_not_a_sensor_fault(gains):
    """A limp-home angle 30 % off biases the NUIO's velocity estimate by 7 rad/s with the
    plate at rest near limp-home (the preload on the wrong side, a torque D cannot absorb):
    the residual's bounded bias follower explains it; without it the monitor latches."""
    from etv_bringup import envelope

    case = next(c for c in envelope.cases() if c.name == "limp-home 0.1 -> 0.05")
    for tolerated in (True, False):
        tuning = {} if tolerated else {"residual.model_spread": 0.0, "residual.supply_min": 99.0}
        # the nominal law (the subject is the observer's residual): with the adaptive one,
        # which learns the limp-home angle, or with the torque observer's push and velocity
        # near the set point (eso_near), the untolerated monitor does not latch here
        law = {"adapt": False, "eso_near": False}
        sc = envelope.scenario(case, changes={"theta0": 0.13}, tuning=law)
        sc = dataclasses.replace(
            sc, sections={**sc.sections, "observer": {**sc.sections["observer"], **tuning}}
        )
        sig = simulate(sc, gains, profile=case.profile)
        withheld = bool(np.isnan(sig[contract.ESTIMATE_ANGLE]).any())  # confirmed (maybe healed)
        assert withheld is not tolerated


# --- the closed loop on the cores, one shipped scenario per fault -------------------------


def _level(status) -> int:
    """A DiagnosticStatus level as an int (rclpy gives bytes, the bag decoder ints)."""
    return status.level[0] if isinstance(status.level, bytes) else int(status.level)


def _first(mask, dt=DT):
    idx = np.flatnonzero(mask)
    return idx[0] * dt if idx.size else None


def _without_monitor(scenario):
    """The observer's detection alone: the level-2 monitor off."""
    import dataclasses

    controller = {**scenario.sections.get("controller", {}), "monitor.enabled": False}
    return dataclasses.replace(scenario, sections={**scenario.sections, "controller": controller})


@pytest.mark.parametrize(
    "name, duration, detect_window, heals",
    [
        ("faults-sensor-stuck", 4.5, (2.5, 2.7), False),  # seen once the plate is told to close
        ("faults-noise-burst", 2.7, (1.0, 1.2), True),
        ("faults-dropout", 2.7, (1.0, 1.1), True),
        ("faults-actuator-loss", 2.7, (1.0, 1.2), True),
        ("faults-sensor-offset", 4.5, (2.5, 2.8), False),  # not before the plate rests on a stop
    ],
)
def test_fault_scenarios_on_the_cores(gains, name, duration, detect_window, heals):
    scenario = _without_monitor(load_scenario(name).with_overrides(duration=duration))
    sig = simulate(scenario, gains)
    t = sig["t"]
    withheld = np.isnan(sig[contract.ESTIMATE_ANGLE])
    detected = _first(withheld)
    assert detected is not None and detect_window[0] <= detected <= detect_window[1], detected
    # no false alarm before the fault, and the fault really acted
    assert np.all(np.isfinite(sig[contract.ESTIMATE_ANGLE][t < 1.0]))
    fallback = _first((t > detected) & (sig[contract.VOLTAGE] == 0.0))
    assert fallback is not None and fallback - detected <= 0.012  # 10 ticks, then 0 V
    healed = _first((t > detected) & ~withheld)  # the first confirmation's end
    assert healed is not None and healed - detected >= 0.5  # 500 good ticks at least
    episode = (t >= fallback) & (t < healed)
    assert np.all(sig[contract.VOLTAGE][episode] == 0.0)  # safe until healed
    # the bridge opens one tick after the fallback: the current free-wheels to zero within
    # a millisecond and stays there (the diodes block the back-EMF)
    assert np.all(sig[contract.TRUTH_CURRENT][episode & (t >= fallback + 0.003)] == 0.0)
    confirmations = int(np.sum(np.diff(withheld.astype(int)) == 1))
    if heals:  # the cause has gone: one confirmation, healed, tracking again
        assert confirmations == 1 and not withheld[-1]
        ref, truth = sig[contract.REFERENCE], sig[contract.TRUTH_ANGLE]
        assert abs(truth[-1] - ref[-1]) < 5e-3
    else:  # a broken sensor: confirmed again after each heal, latched at the third
        assert confirmations == 3 and withheld[-1]
        last = _first(withheld & (t > t[-1] - 0.5))
        assert np.all(withheld[t >= last])
        assert sig[contract.TRUTH_ANGLE][-1] == pytest.approx(THETA0, abs=2e-3)  # limp-home
    for topic in contract.TRUTH_TOPICS:
        assert np.all(np.isfinite(sig[topic])), topic
    y, truth = sig[contract.ANGLE], sig[contract.TRUTH_ANGLE]
    if name == "faults-dropout":
        assert np.all(np.isnan(y[(t >= 1.0) & (t < 1.2)]))
        assert np.all(np.isfinite(y[(t < 1.0) | (t >= 1.2)]))
    if name == "faults-actuator-loss":
        window = (t >= 1.001) & (t <= fallback + DT / 2)  # 0 V until the bridge opens
        assert np.all(sig[contract.TRUTH_VOLTAGE_APPLIED][window] == 0.0)
    if name == "faults-sensor-offset":
        assert np.median((y - truth)[(t > 1.0) & (t < 2.4)]) == pytest.approx(0.1, abs=1e-3)
    if name == "faults-sensor-stuck":
        assert np.ptp(y[t >= 1.0]) == 0.0


def test_one_second_of_nan_angles_heals(gains):
    import dataclasses

    scenario = load_scenario("faults-dropout").with_overrides(duration=3.5)
    plant = {**scenario.sections["plant"], "fault.dropout_duration": 1.0}
    scenario = dataclasses.replace(scenario, sections={**scenario.sections, "plant": plant})
    sig = simulate(scenario, gains)
    t, withheld = sig["t"], np.isnan(sig[contract.ESTIMATE_ANGLE])
    assert np.all(np.isnan(sig[contract.ANGLE][(t >= 1.0) & (t < 2.0)]))
    assert withheld[t == 1.5].all() and not withheld[t >= 2.7].any()  # healed, no restart
    ref, truth = sig[contract.REFERENCE], sig[contract.TRUTH_ANGLE]
    assert abs(truth[-1] - ref[-1]) < 5e-3  # tracking again


def test_healthy_paper_run_raises_no_fault(gains):
    sig = simulate(load_scenario("paper").with_overrides(duration=7.0), gains)  # knock at 6 s
    assert np.all(np.isfinite(sig[contract.ESTIMATE_ANGLE]))
    assert np.all(sig[contract.VOLTAGE][sig["t"] > 0.5] != 0.0)


# --- through the lockstep nodes -------------------------------------------------------------


@pytest.mark.parametrize(
    "name",
    ["faults-sensor-stuck", "faults-sensor-offset", "faults-noise-burst", "faults-actuator-loss"],
)
def test_every_fault_scenario_records_a_complete_bag_equal_to_the_cores(tmp_path, name):
    from etv_bringup.run import run

    scenario = load_scenario(name).with_overrides(duration=1.2)
    result = run(scenario, out=tmp_path / "bag", domain_id=next_domain_id(), progress=False)
    bag = read_bag(result.bag)
    assert bag.complete and bag.topics[contract.DIAGNOSTICS].count > 0
    cores = simulate(scenario, load_gains(result.bag / "gains.yaml"))
    for topic in contract.DATA_TOPICS:
        assert bag.topics[topic].count == 1200, topic
        np.testing.assert_array_equal(bag.topics[topic].values, cores[topic], err_msg=topic)


def test_fault_scenario_through_lockstep_nodes_bag_complete_and_bit_for_bit(tmp_path):
    from etv_bringup.run import run

    scenario = load_scenario("faults-dropout").with_overrides(duration=1.3)
    result = run(scenario, out=tmp_path / "bag", domain_id=next_domain_id(), progress=False)
    bag = read_bag(result.bag)
    assert bag.complete
    for topic in contract.DATA_TOPICS:
        assert bag.topics[topic].count == 1300, topic
    cores = simulate(scenario, load_gains(result.bag / "gains.yaml"))
    for topic in contract.DATA_TOPICS:
        np.testing.assert_array_equal(bag.topics[topic].values, cores[topic], err_msg=topic)
    last = {}
    for msg in bag.topics[contract.DIAGNOSTICS].messages:
        for status in msg.status:
            last[status.name] = status
    obs, ctrl, plant = last["/etv_observer"], last["/etv_controller"], last["/etv_plant"]
    values = {s.name: {kv.key: kv.value for kv in s.values} for s in last.values()}
    assert _level(obs) == 2 and "sensor fault" in obs.message
    assert int(values["/etv_observer"]["residual.non_finite"]) >= 50
    assert _level(ctrl) == 2 and "fallback" in ctrl.message
    assert int(values["/etv_plant"]["injected.dropout"]) == 200
    assert _level(plant) == 0


# --- realtime: a process killed and restarted ----------------------------------------------

RATE = 500.0  # Hz: keeps the in-process nodes comfortable on a loaded 2-core machine
TARGET = 0.8  # rad, a constant reference


class _Watch:
    """Latest values of the topics the tests look at."""

    def __init__(self, context):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.node import Node
        from std_msgs.msg import Float64

        self.node = Node("fault_watch", context=context)
        self.last = {}
        self.diag = {}
        qos = topic_qos()
        for topic in (contract.TRUTH_ANGLE, contract.ESTIMATE_ANGLE, contract.VOLTAGE):
            self.node.create_subscription(Float64, topic, self._cb(topic), qos)
        self.node.create_subscription(DiagnosticArray, contract.DIAGNOSTICS, self._on_diag, qos)

    def _cb(self, topic):
        def cb(msg):
            self.last[topic] = msg.data

        return cb

    def _on_diag(self, msg):
        for s in msg.status:
            self.diag[s.name] = s

    def angle(self):
        return self.last.get(contract.TRUTH_ANGLE, math.nan)


def _spawn(entry: str, domain_id: int, gains_file: Path) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    exe = str(Path(sys.executable).parent / entry)
    return subprocess.Popen(
        [exe, "--ros-args", "-p", f"gains_file:={gains_file}", "-p", f"rate_hz:={RATE}"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.stderr.read() if proc.stderr else ""


def _in_process(ros_context, gains_file, tmp_path, *, observer: bool, controller: bool):
    from rclpy.parameter import Parameter

    from etv_bag.recorder_node import Recorder
    from etv_controller.node import ControllerNode
    from etv_observer.node import ObserverNode
    from etv_plant.node import PlantNode
    from etv_reference.node import ReferenceNode
    from etv_reference.profiles import ReferenceConfig
    from etv_ros.entry import make_executor

    gains_param = [Parameter("gains_file", value=str(gains_file))]
    nodes = {
        "plant": PlantNode(context=ros_context, lockstep=False, rate_hz=RATE),
        "reference": ReferenceNode(
            ReferenceConfig(kind="step", offset=TARGET, amplitude=0.0, start_time=0.0),
            context=ros_context,
            lockstep=False,
            rate_hz=RATE,
        ),
    }
    if observer:
        nodes["observer"] = ObserverNode(
            context=ros_context, lockstep=False, rate_hz=RATE, parameter_overrides=gains_param
        )
    if controller:
        nodes["controller"] = ControllerNode(
            context=ros_context, lockstep=False, rate_hz=RATE, parameter_overrides=gains_param
        )
    nodes["recorder"] = Recorder(tmp_path / "bag", context=ros_context)
    watch = _Watch(ros_context)
    ex = make_executor(ros_context)
    for node in list(nodes.values()) + [watch.node]:
        ex.add_node(node)
    return nodes, watch, ex


def _near(watch, value, tol):
    return lambda: abs(watch.angle() - value) < tol


def _finish(ex, nodes, watch, tmp_path):
    nodes["recorder"].close()
    ex.shutdown()
    for node in list(nodes.values()) + [watch.node]:
        node.destroy_node()
    bag = read_bag(tmp_path / "bag")
    assert bag.complete
    for topic in contract.DATA_TOPICS:
        assert bag.topics[topic].count > 0, topic
    # the recorder accounted for every topic (gaps in the publishers' sequence numbers; a
    # starved test process may miss some: recorder throughput is benchmarks/bench_realtime.py)
    assert set(json.loads(bag.custom_data["lost_messages"])) >= set(contract.DATA_TOPICS)
    return bag


def test_controller_killed_watchdog_limp_home_then_recovers(
    ros_context, domain_id, gains_file, tmp_path
):
    nodes, watch, ex = _in_process(
        ros_context, gains_file, tmp_path, observer=True, controller=False
    )
    plant, obs = nodes["plant"], nodes["observer"]
    proc = _spawn("etv-controller", domain_id, gains_file)
    try:
        assert spin_until(ex, _near(watch, TARGET, 0.01), 60), watch.angle()
        proc.kill()  # SIGKILL: no goodbye
        proc.wait()
        assert spin_until(ex, lambda: plant.health.counters.get("watchdog_ticks", 0) > 0, 10)
        assert spin_until(ex, _near(watch, THETA0, 1e-3), 10), watch.angle()  # limp-home
        assert spin_until(
            ex,
            lambda: (
                watch.diag.get("/etv_plant") is not None and _level(watch.diag["/etv_plant"]) == 2
            ),
            5,
        )
        assert "watchdog" in watch.diag["/etv_plant"].message
        proc = _spawn("etv-controller", domain_id, gains_file)  # restarted
        # followed once the killed one's DDS lease has expired (up to 20 s): command authority
        assert spin_until(ex, _near(watch, TARGET, 0.01), 60), watch.angle()
        assert not obs.observer.latched  # the observer took the 0 V into account
        assert obs.health.counters.get("command_timeout_ticks", 0) > 0
    finally:
        err = _stop(proc)
    assert "Traceback" not in err
    bag = _finish(ex, nodes, watch, tmp_path)
    applied = bag.topics[contract.TRUTH_VOLTAGE_APPLIED].values
    assert np.any(applied == 0.0) and np.any(applied != 0.0)


def test_observer_killed_controller_falls_back_then_observer_reconverges(
    ros_context, domain_id, gains_file, tmp_path
):
    nodes, watch, ex = _in_process(
        ros_context, gains_file, tmp_path, observer=False, controller=True
    )
    ctrl = nodes["controller"]
    proc = _spawn("etv-observer", domain_id, gains_file)
    try:
        assert spin_until(ex, _near(watch, TARGET, 0.01), 60), watch.angle()
        proc.kill()
        proc.wait()
        assert spin_until(ex, lambda: ctrl.safe.fallback, 5)
        assert _level(ctrl.health.status()) == 2 and "fallback" in ctrl.health.message
        assert spin_until(ex, _near(watch, THETA0, 1e-3), 10), watch.angle()  # limp-home
        proc = _spawn("etv-observer", domain_id, gains_file)
        assert spin_until(ex, lambda: ctrl.safe.recoveries == 1, 60)
        # the restarted observer's estimate re-converges and the loop tracks again
        assert spin_until(ex, _near(watch, TARGET, 0.01), 20), watch.angle()
        assert spin_until(
            ex, lambda: abs(watch.last[contract.ESTIMATE_ANGLE] - watch.angle()) < 2e-3, 5
        )
    finally:
        err = _stop(proc)
    assert "Traceback" not in err
    _finish(ex, nodes, watch, tmp_path)


def test_observer_follows_the_open_bridge(gains):
    """A fallback while the plate holds pi/2: the bridge opens and the spring alone returns
    the plate. The observer, told the bridge is off, raises no sensor fault and control
    resumes; fed the 0 V command instead (the model of a shorted motor), it latches one."""
    from etv_bringup.simulate import build_cores
    from etv_plant.power_stage import state_of

    def run(told: bool):
        scenario = load_scenario("paper").with_overrides(duration=2.6)
        plant, reference, core, controller = build_cores(scenario, gains)
        plate = gains.reduced_params()
        obs = MonitoredObserver(
            core,
            ResidualConfig(),
            (plate.theta_min, plate.theta_max),
            12.0,
            -plate.a32,
            plate=plate,
        )
        safe = SafeController(controller, 10)
        u, stage, angles = 0.0, contract.POWER_STAGE_DRIVE, []
        for k in range(2600):
            dt = DT if k else 0.0
            plant.power_stage.set(state_of(stage))
            plant.step(dt, u)
            s = plant.sample()
            off = stage == contract.POWER_STAGE_OFF
            x = obs.update(dt, s.angle_measured, u, bridge_off=off and told)
            stale = 2000 <= k < 2400  # the estimate lost for 0.4 s: fallback, bridge off
            u = safe.update(dt, (math.nan, math.nan) if stale else x, s.angle_measured, 1.5)
            stage = safe.power_stage
            angles.append(s.theta)
        return obs, safe, np.array(angles)

    obs, safe, angles = run(told=True)
    assert safe.fallbacks == 1 and safe.recoveries == 1 and not obs.latched
    assert angles[2350] == pytest.approx(THETA0, abs=0.02)  # back at limp-home, bridge off
    assert angles[-1] == pytest.approx(1.5, abs=0.01)  # tracking again
    obs, _, _ = run(told=False)
    assert obs.latched


# --- the level-2 monitor on the two sensors ------------------------------------------------


@pytest.mark.parametrize(
    "name, fault, onset",
    [
        ("faults-sensor-disagreement", "sensor_disagreement", 1.0),
        ("faults-jam", "jam", 3.0),
        ("faults-runaway", "runaway", 3.0),
    ],
)
def test_level2_monitor_cuts_the_power_stage_within_250_ms(gains, name, fault, onset):
    import dataclasses
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "bench_faults", Path(__file__).parents[1] / "benchmarks" / "bench_faults.py"
    )
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    scenario, _ = bench.case(fault)  # the observer's residual check off: level 2 alone
    sig = simulate(scenario, gains)
    t = sig["t"]
    reaction = bench.reaction(sig, onset)
    assert reaction is not None and 0.0 < reaction <= 0.25, reaction
    assert bench.named_fault(sig, gains) == fault
    off = t >= onset + reaction + 2 * DT  # the bridge opened one tick after the request
    assert np.all(sig[contract.POWER_STAGE_STATUS][off] == contract.POWER_STAGE_OFF)
    assert np.all(sig[contract.POWER_STAGE][t < onset] == contract.POWER_STAGE_DRIVE)
    assert sig[contract.TRUTH_ANGLE][-1] == pytest.approx(THETA0, abs=2e-3)  # limp-home
    # the other sensor agrees with /etv/angle (the fused value) while the pair is healthy
    y1, y2 = sig[contract.SENSOR_1], sig[contract.SENSOR_2]
    np.testing.assert_array_equal(y1, sig[contract.ANGLE])
    healthy = t < min(onset, 1.0)
    assert np.max(np.abs(y1 + y2 - (-0.05 + 1.65))[healthy]) < 2e-3
    # with the scenario as shipped (observer on too) the run still ends safe
    shipped = simulate(dataclasses.replace(scenario, sections=load_scenario(name).sections), gains)
    assert shipped[contract.TRUTH_ANGLE][-1] == pytest.approx(THETA0, abs=2e-3)


def test_level2_monitor_fault_through_lockstep_nodes_bit_for_bit(tmp_path):
    from etv_bringup.run import run

    scenario = load_scenario("faults-runaway").with_overrides(duration=3.3)
    result = run(scenario, out=tmp_path / "bag", domain_id=next_domain_id(), progress=False)
    bag = read_bag(result.bag)
    cores = simulate(scenario, load_gains(result.bag / "gains.yaml"))
    for topic in contract.DATA_TOPICS + contract.SAFETY_TOPICS:
        assert bag.topics[topic].count == 3300, topic
        np.testing.assert_array_equal(bag.topics[topic].values, cores[topic], err_msg=topic)
    last = {s.name: s for msg in bag.topics[contract.DIAGNOSTICS].messages for s in msg.status}
    ctrl = last["/etv_controller"]
    assert _level(ctrl) == 2 and "level-2 monitor: runaway confirmed" in ctrl.message
