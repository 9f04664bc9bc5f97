"""The closed loop on the pure cores, without ROS: the same tick order as lockstep.

Tick ``k``: the plant integrates over the last period with the command of tick
``k - 1`` and reports ``y_k``; the reference gives ``y_d,k``; the observer
updates with ``y_k`` and ``u_{k-1}``; the controller computes ``u_k``. The
lockstep node suite runs exactly this order, so the two agree to the bit.
The nodes' safety layers run here too: the plant's injected faults
(``fault.*``), the observer's input checks and residual monitor
(``residual.*``), the controller's fallback (``fallback_ticks``) and its level-2
monitor on the two sensors (``monitor.*``), both of which switch the plant's power
stage off one tick later, as ``/etv/power_stage`` does, so a fault scenario also
agrees to the bit.
"""

from __future__ import annotations

import numpy as np

from etv_bringup.scenario import Scenario
from etv_controller import strategies
from etv_controller.fallback import SAFE_VOLTAGE, SafeController
from etv_controller.monitor import Level2Monitor, MonitorConfig
from etv_controller.pdc import ControllerConfig
from etv_core import contract
from etv_core.parameters import PhysicalParams
from etv_observer.command_lag import electrical_lag
from etv_observer.residual import MonitoredObserver, ResidualConfig
from etv_observer.strategies import make_observer
from etv_plant.faults import FaultInjector, Faults
from etv_plant.plant import Disturbances, Sensor, ThrottlePlant
from etv_plant.power_stage import CODE_OF, DRIVE, state_of
from etv_plant.sensors import SecondSensor, SecondSensorReader
from etv_reference.profiles import Profile, Reference, ReferenceConfig


def _prefixed(values: dict, prefix: str) -> dict:
    return {k[len(prefix) :]: v for k, v in values.items() if k.startswith(prefix)}


def _fields(cls, values: dict) -> dict:
    names = set(cls.__dataclass_fields__)
    return {k: v for k, v in values.items() if k in names}


def build_cores(scenario: Scenario, gains, profile: Profile | None = None):
    """Plant, reference, observer and controller cores configured by ``scenario``
    (``profile``: an already loaded profile for a ``csv`` reference)."""
    params = scenario.node_parameters()
    plant_p = params["etv_plant"]
    physical = PhysicalParams(**_fields(PhysicalParams, plant_p))  # set + section overrides
    plant = ThrottlePlant(
        physical,
        Disturbances(**_prefixed(plant_p, "disturbance.")),
        Sensor(**_prefixed(plant_p, "sensor.")),
        theta_init=plant_p.get("theta_init"),
    )
    reference = Reference(
        ReferenceConfig(**_fields(ReferenceConfig, params.get("etv_reference", {}))), profile
    )
    # every strategy (controller and observer sections' ``strategy``): etv_controller.strategies
    observer = make_observer(
        params.get("etv_observer", {}).get("strategy", "nuio"), gains, scenario.params
    )
    controller = strategies.make_controller(
        ControllerConfig(**_fields(ControllerConfig, params.get("etv_controller", {}))),
        gains,
        scenario.params,
    )
    return plant, reference, observer, controller


def monitored_observer(core, gains, observer_params: dict) -> MonitoredObserver:
    """The observer core inside its residual monitor, as ``etv-observer`` builds it: the
    supply it clamps commands at, the body data of the model-error tolerance and the
    command's lag through the current."""
    plate = gains.reduced_params()
    return MonitoredObserver(
        core,
        ResidualConfig(**_prefixed(observer_params, "residual.")),
        (plate.theta_min, plate.theta_max),
        float(observer_params.get("v_supply", plate.v_supply)),
        -plate.a32,
        plate=plate,
        current_lag=electrical_lag(gains),
    )


def simulate(
    scenario: Scenario, gains, health: dict | None = None, profile: Profile | None = None
) -> dict[str, np.ndarray]:
    """Run ``scenario`` on the cores; one array per contract topic, one value per tick.

    ``health``, if given, receives the safety layers' state at the end: ``sensor_fault``
    (the observer's monitor latched), ``fallbacks`` (times the controller fell back to
    its safe command) and ``fallback_ticks``. ``profile``: the reference's samples for a
    ``csv`` reference, instead of its file.
    """
    plant, reference, core, controller = build_cores(scenario, gains, profile)
    params = scenario.node_parameters()
    faults = FaultInjector(Faults(**_prefixed(params["etv_plant"], "fault.")))
    plate = gains.reduced_params()
    observer = monitored_observer(core, gains, params.get("etv_observer", {}))
    safe = SafeController(controller, controller.config.fallback_ticks)
    monitor = Level2Monitor(
        MonitorConfig(**_prefixed(params.get("etv_controller", {}), "monitor.")),
        plate.theta_min,
        plate.theta_max,
    )
    sensor2 = SecondSensorReader(
        SecondSensor(**_prefixed(params["etv_plant"], "sensor2.")),
        plant.p.theta_min,
        plant.p.theta_max,
    )
    dt = 1.0 / scenario.rate_hz
    n = scenario.ticks
    topics = (
        (contract.ANGLE,)
        + contract.TRUTH_TOPICS
        + (
            contract.REFERENCE,
            contract.ESTIMATE_ANGLE,
            contract.ESTIMATE_VELOCITY,
            contract.VOLTAGE,
            contract.POWER_STAGE,
            contract.POWER_STAGE_STATUS,
            contract.SENSOR_1,
            contract.SENSOR_2,
        )
    )
    rows = []  # one tuple per tick, in ``topics`` order
    u, stage = 0.0, contract.POWER_STAGE_DRIVE
    for k in range(n):
        step = dt if k > 0 else 0.0
        plant.power_stage.set(state_of(stage))
        plant.step(step, faults.voltage((k - 1) * dt, u) if k > 0 else u)
        s = plant.sample()
        y = faults.measure(k * dt, s.angle_measured)
        y2 = faults.measure2(k * dt, sensor2.read(s.theta))
        y_d, _ = reference.value(k * dt)
        x_hat = observer.update(step, y, u, bridge_off=stage == contract.POWER_STAGE_OFF)
        applied = plant.power_stage.state  # the bridge's status over the last period
        monitor.update(step, y, y2, y_d, applied == DRIVE)
        u = safe.update(step, x_hat, y, y_d)
        stage = contract.POWER_STAGE_OFF if monitor.fault else safe.power_stage
        if monitor.fault:
            u = SAFE_VOLTAGE
        rows.append(
            (
                y,
                s.theta,
                s.omega,
                s.current,
                s.voltage_applied,
                s.disturbance,
                y_d,
                x_hat[0],
                x_hat[1],
                u,
                stage,
                CODE_OF[applied],
                y,
                y2,
            )
        )
    columns = np.array(rows, dtype=float).reshape(n, len(topics)).T.copy()
    out = dict(zip(topics, columns))
    out["t"] = np.arange(n) * dt
    if health is not None:
        health.update(
            sensor_fault=bool(observer.latched),
            fallbacks=safe.fallbacks,
            fallback_ticks=safe.fallback_ticks_total,
        )
    return out
