"""Campaign specs for ``etv-sweep``: what to vary, over which cases and strategies.

A spec (YAML)::

    description: dv-e5 production spread
    cases: [step 0.3 mid, limp-home, knock]  # envelope cases: a name, a group, or all
    strategies: [ts-pdc, switched-uio, pid]
    samples: 200          # bodies drawn from the distributions below
    seeds: 1              # noise realisations (d(t), sensor noise) per body
    seed: 1               # master seed of the draws
    duration: null        # [s] override every case's duration
    vary:                 # PhysicalParams fields, theta_init, sensor.*, disturbance.*
      J:        {spread: 0.2}                       # nominal x U(0.8, 1.2)
      R:        {normal: [1.0, 0.1], relative: true, clip: [0.7, 1.3]}
      Kt:       {spread: 0.2}
      Kv:       {same_as: Kt}                       # the same draw as Kt (Kt = Kv in SI)
      v_supply: {uniform: [9.0, 16.0]}              # absolute values
      sensor.noise_std: {list: [1.0e-4, 2.0e-4, 4.0e-4]}   # one of them, at random
      theta0:   {grid: [0.09, 0.1, 0.11]}           # every value, crossed with every sample
    targets:              # override the cases' goals (a figure -> its upper bound; null drops it)
      overshoot_band_max: 1.5

Every body, noise seed and grid point runs every case with every strategy, and every
draw depends only on ``(seed, sample, parameter name)``: a case's values are the same
whatever the order, the number of workers, or ``samples``. Jobs are numbered sample by
sample, so a larger ``--samples`` only appends jobs (``--resume`` extends a campaign).

The cases are those of the envelope benchmark (``etv_bringup.envelope.cases()``, seed 0),
judged by its goals (``envelope.goals``) on the body's own bang-bang floor. The ECU
knows the battery voltage: a varied ``v_supply`` is the plant's supply and also the
controller's saturation and the observer's command clamp (``v_supply`` of both), so
every strategy may use the whole supply and the floor is that supply's.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import math
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from etv_bringup import envelope
from etv_bringup.run import CONTROLLERS
from etv_bringup.scenario import Scenario
from etv_core import yaml_load
from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams
from etv_plant.plant import Disturbances, Sensor

KINDS = ("uniform", "normal", "list", "grid", "spread", "same_as")
_TOP_KEYS: tuple[str, ...] = (
    "description",
    "cases",
    "strategies",
    "samples",
    "seeds",
    "seed",
    "duration",
)
_TOP_KEYS += ("vary", "targets")
FIGURES = (
    "settling_ratio_max",
    "ratio_large_max",
    "small_excess_max",
    "unsettled",
    "overshoot_band_max",
    "overshoot_pct_max",
    "steady_mean",
    "steady_max",
    "tracking_rms",
    "max_abs_u",
    "recovery_time",
    "finite",
    "sensor_fault",
    "stable",
    "fallbacks",
)
"""The figures every case yields: ``envelope.goal_figures``, then ``stable`` and ``fallbacks``
(columns of the table; targets may name any of them)."""
ENVELOPE_SEED = 0
"""The envelope library's seed (staircase, pedal): the benchmark's."""
FORMAT = 2
"""The results store's format: 2, envelope cases (1, unmarked: the six cases of before)."""


def _numeric_fields(cls, prefix: str) -> set[str]:
    return {
        prefix + f.name
        for f in dataclasses.fields(cls)
        if f.type in ("float", float) and f.name != "seed"
    }


VARIABLE = (
    _numeric_fields(PhysicalParams, "")
    | {"theta_init"}
    | _numeric_fields(Sensor, "sensor.")
    | _numeric_fields(Disturbances, "disturbance.")
)
"""Plant parameters a spec may vary."""


@dataclass(frozen=True)
class Vary:
    """One varied parameter: a distribution (or grid) of absolute values or of factors."""

    name: str
    kind: str
    args: tuple
    relative: bool = False
    clip: tuple | None = None

    def draw(self, rng: np.random.Generator) -> float:
        """One raw draw (a factor when ``relative``); not for ``grid`` or ``same_as``."""
        if self.kind in ("uniform", "spread"):
            value = float(rng.uniform(*self.args))
        elif self.kind == "normal":
            value = float(self.args[0] + self.args[1] * rng.standard_normal())
        else:  # list
            value = float(self.args[int(rng.integers(len(self.args)))])
        if self.clip is not None:
            value = min(max(value, self.clip[0]), self.clip[1])
        return value

    def apply(self, raw: float, nominal: float) -> float:
        return raw * nominal if self.relative else raw


@dataclass(frozen=True)
class Spec:
    """A validated campaign spec (``samples`` and ``seed`` may be overridden)."""

    path: str
    description: str
    cases: tuple[str, ...]
    strategies: tuple[str, ...]
    samples: int
    seeds: int
    seed: int
    duration: float | None
    vary: tuple[Vary, ...]
    targets: dict

    @property
    def grid(self) -> list[tuple[Vary, tuple]]:
        return [(v, v.args) for v in self.vary if v.kind == "grid"]

    @property
    def grid_points(self) -> int:
        return math.prod(len(args) for _, args in self.grid)

    @property
    def jobs_per_sample(self) -> int:
        return self.grid_points * self.seeds * len(self.cases)

    @property
    def n_jobs(self) -> int:
        return self.samples * self.jobs_per_sample

    @property
    def n_cases(self) -> int:
        return self.n_jobs * len(self.strategies)

    def digest(self) -> str:
        """What identifies the campaign's cases, ``samples`` left out (it only appends)."""
        doc = dataclasses.asdict(self)
        doc.pop("samples"), doc.pop("path"), doc.pop("description")
        return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


@dataclass(frozen=True)
class Job:
    """One body (sample, grid point, noise seed) on one case; runs every strategy."""

    index: int
    sample: int
    grid: int
    rep: int
    case: str
    scenario: Scenario  # the case with the body's values, its noise seed and duration
    targets: dict
    values: dict  # the varied parameters' absolute values
    strategies: tuple[str, ...]


def _fail(where: str, message: str):
    raise ParameterError(f"{where}: {message}")


def _number(where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        _fail(where, f"expected a finite number, got {value!r}")
    return float(value)


def _pair(where: str, value, ordered: bool) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        _fail(where, f"expected [a, b], got {value!r}")
    a, b = (_number(where, v) for v in value)
    if ordered and not a < b:
        _fail(where, f"needs low < high, got {value!r}")
    return a, b


def _parse_vary(where: str, name: str, entry) -> Vary:
    if name not in VARIABLE:
        _fail(where, f"cannot vary {name!r}; variable: {', '.join(sorted(VARIABLE))}")
    if not isinstance(entry, dict):
        _fail(where, f"expected a mapping such as {{uniform: [low, high]}}, got {entry!r}")
    kinds = [k for k in entry if k in KINDS]
    extra = sorted(set(entry) - set(KINDS) - {"relative", "clip"})
    if len(kinds) != 1 or extra:
        _fail(where, f"give exactly one of {', '.join(KINDS)} (and relative, clip), got {entry}")
    kind = kinds[0]
    value = entry[kind]
    relative = entry.get("relative", kind == "spread")
    if not isinstance(relative, bool):
        _fail(where, f"relative must be true or false, got {relative!r}")
    clip = _pair(f"{where}.clip", entry["clip"], True) if "clip" in entry else None
    if kind == "uniform":
        args: tuple = _pair(f"{where}.uniform", value, True)
    elif kind == "normal":
        args = _pair(f"{where}.normal", value, False)
        if not args[1] > 0:
            _fail(f"{where}.normal", f"std must be > 0, got {args[1]!r}")
    elif kind == "spread":
        x = _number(f"{where}.spread", value)
        if not 0 < x < 1:
            _fail(f"{where}.spread", f"expected a fraction in (0, 1), got {value!r}")
        args = (1.0 - x, 1.0 + x)
    elif kind in ("list", "grid"):
        if not isinstance(value, list) or not value:
            _fail(f"{where}.{kind}", f"expected a non-empty list, got {value!r}")
        args = tuple(_number(f"{where}.{kind}", v) for v in value)
    else:
        if not isinstance(value, str):
            _fail(f"{where}.same_as", f"expected a parameter name, got {value!r}")
        args = (value,)
    return Vary(name, kind, args, relative, clip)


def _count(where: str, value, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        _fail(where, f"expected an integer >= {least}, got {value!r}")
    return value


def parse_spec(doc, path: str = "<spec>") -> Spec:
    """Validate a spec document; every error is one :class:`ParameterError` line naming the key."""
    if not isinstance(doc, dict):
        _fail(path, f"a spec is a mapping of keys, got {type(doc).__name__}")
    unknown = sorted(set(doc) - set(_TOP_KEYS))
    if unknown:
        _fail(path, f"unknown key(s) {', '.join(unknown)}; allowed: {', '.join(_TOP_KEYS)}")
    cases = doc.get("cases")
    if isinstance(cases, str):
        cases = [cases]
    if not isinstance(cases, list) or not cases or not all(isinstance(c, str) for c in cases):
        _fail(f"{path}: cases", "expected a non-empty list of envelope case names or groups")
    try:
        resolved = resolve_cases(cases)
    except ParameterError as exc:
        _fail(f"{path}: cases", str(exc))
    strategies = doc.get("strategies", ["ts-pdc"])
    if isinstance(strategies, str):
        strategies = [strategies]
    if not isinstance(strategies, list) or not strategies:
        _fail(f"{path}: strategies", f"expected a list among {', '.join(CONTROLLERS)}")
    bad = [s for s in strategies if s not in CONTROLLERS]
    if bad:
        _fail(f"{path}: strategies", f"unknown {bad}; known: {', '.join(CONTROLLERS)}")
    vary_doc = doc.get("vary") or {}
    if not isinstance(vary_doc, dict):
        _fail(f"{path}: vary", "expected a mapping of parameter name -> distribution")
    vary = tuple(_parse_vary(f"{path}: vary.{n}", str(n), e) for n, e in vary_doc.items())
    names = {v.name: v for v in vary}
    for v in vary:
        if v.kind == "same_as":
            ref = names.get(v.args[0])
            if ref is None or ref.kind in ("same_as", "grid"):
                _fail(f"{path}: vary.{v.name}.same_as", "must name a drawn parameter of vary")
    duration = doc.get("duration")
    if duration is not None and not _number(f"{path}: duration", duration) > 0:
        _fail(f"{path}: duration", f"must be > 0, got {duration!r}")
    targets = doc.get("targets") or {}
    if not isinstance(targets, dict):
        _fail(f"{path}: targets", "expected a mapping of figure -> bound")
    for name, bound in targets.items():
        if name not in FIGURES:
            _fail(f"{path}: targets", f"unknown figure {name!r}; figures: {', '.join(FIGURES)}")
        if bound is not None and not isinstance(bound, bool):
            _number(f"{path}: targets.{name}", bound)
    return Spec(
        path=path,
        description=str(doc.get("description", "")),
        cases=tuple(resolved),
        strategies=tuple(dict.fromkeys(strategies)),
        samples=_count(f"{path}: samples", doc.get("samples", 1), 1),
        seeds=_count(f"{path}: seeds", doc.get("seeds", 1), 1),
        seed=_count(f"{path}: seed", doc.get("seed", 1), 0),
        duration=None if duration is None else float(duration),
        vary=vary,
        targets=dict(targets),
    )


SPEC_DIR = Path(__file__).parent / "sweeps"


def available_specs() -> list[str]:
    return sorted(p.stem for p in SPEC_DIR.glob("*.yaml"))


def load_spec(name_or_path: str | Path) -> Spec:
    """Load a shipped spec by name (``etv_bringup/sweeps/``) or a spec file by path."""
    path = yaml_load.shipped(name_or_path, SPEC_DIR, "spec", available_specs)
    doc = yaml_load.load_file(path)
    return parse_spec(doc, str(path))


def noise_seed(seed: int, sample: int, rep: int) -> int:
    """The scenario seed (d(t), sensor noise) of one body and noise realisation."""
    return int(np.random.SeedSequence([seed, sample, rep]).generate_state(1)[0] >> 2)


def body_values(spec: Spec, sample: int, grid_point: tuple, nominal: dict) -> dict:
    """Absolute values of the varied parameters for one body at one grid point."""
    raw = {}
    for v in spec.vary:
        if v.kind not in ("grid", "same_as"):
            raw[v.name] = v.draw(
                np.random.default_rng([spec.seed, sample, zlib.crc32(v.name.encode())])
            )
    grid = dict(zip((v.name for v, _ in spec.grid), grid_point))
    out = {}
    for v in spec.vary:
        if v.kind == "grid":
            out[v.name] = v.apply(grid[v.name], nominal[v.name])
        elif v.kind == "same_as":
            ref = next(r for r in spec.vary if r.name == v.args[0])
            out[v.name] = ref.apply(raw[ref.name], nominal[v.name])
        else:
            out[v.name] = v.apply(raw[v.name], nominal[v.name])
    return out


def nominal_values(scenario: Scenario) -> dict:
    """Every variable plant parameter's value in ``scenario`` (dataclass defaults if unset)."""
    plant = scenario.node_parameters()["etv_plant"]
    defaults = {"theta_init": scenario.physical().theta0}
    for cls, prefix in ((Sensor, "sensor."), (Disturbances, "disturbance.")):
        defaults |= {prefix + f.name: f.default for f in dataclasses.fields(cls)}
    return {name: float(plant.get(name, defaults.get(name, 0.0))) for name in VARIABLE}


@functools.lru_cache(maxsize=1)
def library() -> dict[str, envelope.Case]:
    """The envelope cases by name."""
    return {c.name: c for c in envelope.cases(ENVELOPE_SEED)}


def resolve_cases(selectors: list[str]) -> tuple[str, ...]:
    """The envelope case names a spec's ``cases`` select: a case name, a group (every case
    of it) or ``all``; each case once, in the order given."""
    lib = library()
    groups: dict[str, list[str]] = {}
    for name, case in lib.items():
        groups.setdefault(case.group, []).append(name)
    out: list[str] = []
    for sel in selectors:
        if sel in lib:
            out.append(sel)
        elif sel in groups or sel == "all":
            out += groups.get(sel, list(lib))
        else:
            raise ParameterError(
                f"unknown case {sel!r}: give an envelope case name, a group "
                f"({', '.join(groups)}) or all (etv-sweep --help lists the cases)"
            )
    return tuple(dict.fromkeys(out))


def case_scenario(name: str) -> tuple[Scenario, dict]:
    """``(scenario, goals)`` of the envelope case ``name`` (no controller chosen yet)."""
    case = library()[name]
    return envelope.scenario(case), envelope.goals(case)


def jobs(spec: Spec, start: int = 0) -> Iterator[Job]:
    """Every job of the campaign from index ``start``, sample by sample."""
    bases = {c: case_scenario(c) for c in spec.cases}
    nominals = {c: nominal_values(s) for c, (s, _) in bases.items()}
    points = list(itertools.product(*(args for _, args in spec.grid)))
    per = spec.jobs_per_sample
    for index in range(start, spec.n_jobs):
        sample, rest = divmod(index, per)
        g, rest = divmod(rest, spec.seeds * len(spec.cases))
        rep, c = divmod(rest, len(spec.cases))
        case = spec.cases[c]
        base, targets = bases[case]
        values = body_values(spec, sample, points[g], nominals[case])
        yield Job(
            index=index,
            sample=sample,
            grid=g,
            rep=rep,
            case=case,
            scenario=with_values(base, values, noise_seed(spec.seed, sample, rep), spec.duration),
            targets=merged_targets(targets, spec),
            values=values,
            strategies=spec.strategies,
        )


def merged_targets(case_targets: dict, spec: Spec) -> dict:
    """A case's targets with the spec's overrides (a ``null`` bound drops the target)."""
    return {k: v for k, v in {**case_targets, **spec.targets}.items() if v is not None}


def with_values(
    scenario: Scenario, values: dict, seed: int, duration: float | None = None
) -> Scenario:
    """``scenario`` with the plant parameters ``values``, its noise seed and duration; a
    varied supply is also the ECU's (controller saturation, observer clamp)."""
    sections = dict(scenario.sections)
    sections["plant"] = {**sections.get("plant", {}), **values}
    if "v_supply" in values:
        for node in ("controller", "observer"):
            sections[node] = {**sections.get(node, {}), "v_supply": values["v_supply"]}
    return dataclasses.replace(scenario, sections=sections).with_overrides(duration, seed)
