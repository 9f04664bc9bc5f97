"""Scenario files: what ``etv-run`` brings up, as parameters of each node.

A scenario (YAML, shipped in ``etv_bringup/scenarios/`` or given by path) names the
parameter set, the reference, the disturbances, the gains and the duration::

    description: one line
    duration: 10.0            # [s] simulated (lockstep) or wall (realtime)
    seed: 1                   # seeds d(t) (seed) and the sensor noise (seed + 1)
    rate_hz: 1000.0
    params: dv-e5             # parameter set of the plant (name or params file)
    design: {variant: offset, alpha: 40.0}   # gains designed once for the run
    plant:      {theta_init: 0.1, disturbance.d_std: 1.0e-4, ...}
                # faults: fault.sensor_stuck_time: 1.0, ... (etv_plant.faults;
                # scenarios/faults-*.yaml)
    reference:  {kind: pwm, amplitude: 1.5707963, frequency: 0.2}
                # kind: csv, csv_path: a file beside the scenario or relative to the cwd
    observer:   {...}
    controller: {strategy: ts-pdc}

Each node section holds ROS parameters of that node, so the same values reach
an in-process node (``parameter_overrides``) and a separate process
(``--params-file``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from etv_core import yaml_load
from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams, as_parameter_set

SCENARIO_DIR = Path(__file__).parent / "scenarios"
NODE_NAMES = {
    "plant": "etv_plant",
    "reference": "etv_reference",
    "observer": "etv_observer",
    "controller": "etv_controller",
}
_TOP_KEYS = {"description", "duration", "seed", "rate_hz", "params", "design", "nodes"} | set(
    NODE_NAMES
)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; ``node_parameters()`` gives each node's ROS parameters."""

    name: str
    description: str = ""
    duration: float = 10.0
    seed: int = 1
    rate_hz: float = 1000.0
    params: str = "dv-e5"
    design: dict = field(default_factory=dict)
    sections: dict = field(default_factory=dict)
    nodes: tuple = tuple(NODE_NAMES)

    def __post_init__(self):
        if not (
            isinstance(self.duration, (int, float))
            and math.isfinite(self.duration)
            and self.duration > 0
        ):
            raise ParameterError(
                f"scenario {self.name}: duration must be > 0, got {self.duration!r}"
            )
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ParameterError(f"scenario {self.name}: seed must be an integer >= 0")
        if not (isinstance(self.rate_hz, (int, float)) and 1.0 <= self.rate_hz <= 10000.0):
            raise ParameterError(f"scenario {self.name}: rate_hz must be in [1, 10000]")
        bad = [n for n in self.nodes if n not in NODE_NAMES]
        if bad or "plant" not in self.nodes:
            raise ParameterError(
                f"scenario {self.name}: nodes must include 'plant' and be among "
                f"{', '.join(NODE_NAMES)}, got {list(self.nodes)}"
            )

    def with_overrides(
        self, duration: float | None = None, seed: int | None = None, params: str | None = None
    ) -> Scenario:
        """This scenario with another duration, seed or parameter set (the plant's and the
        gains' design's: a shipped name or a params file); a set the plant cannot simulate
        is a :class:`ParameterError`."""
        changes: dict[str, Any] = {
            k: v
            for k, v in (("duration", duration), ("seed", seed), ("params", params))
            if v is not None
        }
        out = dataclasses.replace(self, **changes)
        if params is not None:
            out.physical()
        return out

    def with_reference_file(self, path: str | Path, duration: float | None = None) -> Scenario:
        """This scenario following the ``time,angle`` CSV ``path`` (linear interpolation),
        for ``duration`` s or, if None, until the profile's last time. Raises
        :class:`ParameterError` (one line) for a file the plate cannot follow."""
        from etv_reference.profiles import check_profile, load_profile

        path = Path(path).resolve()
        profile = load_profile(path)
        p = self.physical()
        check_profile(profile, path, p.theta_min, p.theta_max)
        reference = {
            **self.sections.get("reference", {}),
            "kind": "csv",
            "csv_path": str(path),
            "angle_min": float(p.theta_min),
            "angle_max": float(p.theta_max),
        }
        end = float(profile.times[-1]) if duration is None else duration
        if not end > 0.0:
            raise ParameterError(f"csv profile {path}: last time {end:g} s; need a duration > 0")
        return dataclasses.replace(
            self,
            sections={**self.sections, "reference": reference},
            duration=end,
            description=f"{self.description}; reference {path.name}",
        )

    def physical(self) -> PhysicalParams:
        """The named set, as loaded (no overrides)."""
        params = as_parameter_set(self.params)
        if not isinstance(params, PhysicalParams):
            raise ParameterError(
                f"scenario {self.name}: params {self.params!r} is not a "
                "physical set the plant can simulate"
            )
        return params

    def plant_params(self) -> PhysicalParams:
        """What the plant really runs: the named set with the ``plant`` section's
        overrides of its fields applied (recorded in the bag as ``plant_params``)."""
        base = self.physical()
        fields = {f.name for f in dataclasses.fields(base)}
        overrides = {k: v for k, v in self.sections.get("plant", {}).items() if k in fields}
        try:
            return dataclasses.replace(base, **overrides)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"scenario {self.name}: plant: {exc}") from None

    @property
    def perturbation_time(self) -> float | None:
        """When the plant's step perturbation acts [s] (None: no perturbation)."""
        plant = self.sections.get("plant", {})
        if not plant.get("disturbance.step_amplitude", 0.0):
            return None
        return float(plant.get("disturbance.step_time", 6.0))

    @property
    def ticks(self) -> int:
        return int(round(self.duration * self.rate_hz))

    def node_parameters(self) -> dict[str, dict]:
        """ROS parameters per node name (loop rate and seeds filled in)."""
        out = {}
        for section, node in NODE_NAMES.items():
            if section not in self.nodes:
                continue
            values = dict(self.sections.get(section, {}))
            values["rate_hz"] = float(self.rate_hz)
            out[node] = values
        plant = out["etv_plant"]
        plant.update({k: v for k, v in dataclasses.asdict(self.physical()).items()})
        plant.setdefault("disturbance.seed", self.seed)
        plant.setdefault("sensor.seed", self.seed + 1)
        plant.setdefault("fault.seed", self.seed + 2)
        plant.update({k: v for k, v in self.sections.get("plant", {}).items()})
        return out


def available_scenarios() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def describe_scenarios() -> str:
    """One line per shipped scenario, for ``--help``."""
    lines = []
    for name in available_scenarios():
        try:
            lines.append(f"  {name:14} {load_scenario(name).description}")
        except ParameterError as exc:
            lines.append(f"  {name:14} (invalid: {exc})")
    return "\n".join(lines)


def load_scenario(name_or_path: str) -> Scenario:
    """Load a shipped scenario by name or a scenario file by path."""
    path = yaml_load.shipped(name_or_path, SCENARIO_DIR, "scenario", available_scenarios)
    doc = yaml_load.load_file(path)
    if not isinstance(doc, dict):
        raise ParameterError(f"{path}: a scenario is a mapping of keys, got {type(doc).__name__}")
    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise ParameterError(
            f"{path}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(_TOP_KEYS))}"
        )
    sections = {}
    for key in NODE_NAMES:
        value = doc.get(key) or {}
        if not isinstance(value, dict):
            raise ParameterError(f"{path}: '{key}' must be a mapping of node parameters")
        sections[key] = value
    csv = sections["reference"].get("csv_path")
    if isinstance(csv, str) and csv and not Path(csv).is_absolute():
        beside = path.parent / csv  # a profile next to its scenario file
        if beside.is_file():
            sections["reference"] = {**sections["reference"], "csv_path": str(beside.resolve())}
    nodes = doc.get("nodes", list(NODE_NAMES))
    if not isinstance(nodes, list):
        raise ParameterError(f"{path}: 'nodes' must be a list")
    design = doc.get("design") or {}
    if not isinstance(design, dict):
        raise ParameterError(f"{path}: 'design' must be a mapping")
    scenario = Scenario(
        name=path.stem,
        description=str(doc.get("description", "")),
        duration=doc.get("duration", 10.0),
        seed=doc.get("seed", 1),
        rate_hz=doc.get("rate_hz", 1000.0),
        params=str(doc.get("params", "dv-e5")),
        design=design,
        sections=sections,
        nodes=tuple(nodes),
    )
    scenario.physical()
    return scenario
