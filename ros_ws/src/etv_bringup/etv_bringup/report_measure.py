"""What ``etv-report`` measures in one strategy's bag (:class:`Measured`), the bang-bang
floors of its edges and the physical facts its verdicts quote."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from etv_core import contract


@dataclass
class Measured:
    """Everything the report quotes about one strategy's bag."""

    strategy: str
    bag: Path
    metrics: dict
    duration: float
    edges: list = field(default_factory=list)  # dicts: time, before, after, settling...
    steady_abs_error: float | None = None  # mean |e| over the steady windows
    steady_max_error: float | None = None
    steady_std_error: float | None = None
    steady_voltage_std: float | None = None  # voltage ripple at rest
    mean_abs_velocity: float = math.nan
    max_abs_velocity: float = math.nan
    travel: float = math.nan  # total plate travel [rad]
    voltage_min: float = math.nan
    voltage_max: float = math.nan
    observer_rms: dict = field(default_factory=dict)  # angle/velocity, whole run
    observer_steady_rms: dict = field(default_factory=dict)
    perturbation: dict | None = None
    post_perturbation_abs_error: float | None = None
    iae: float = math.nan

    @property
    def settled_edges(self) -> list:
        return [e for e in self.edges if e["settling_time"] is not None]

    @property
    def max_settling(self) -> float | None:
        if not self.edges or len(self.settled_edges) != len(self.edges):
            return None
        return max(e["settling_time"] for e in self.edges)


def _segments(n: int, cuts) -> list[tuple[int, int]]:
    bounds = sorted({0, n, *[int(c) for c in cuts if 0 < c < n]})
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b - a >= 2]


def measure(strategy: str, bag_dir: Path) -> Measured:
    """Read one bag and compute the report's figures (on the recorded true angle)."""
    from etv_bag.bag_reader import read_bag
    from etv_bringup.metrics import (
        aligned_signals,
        bag_metrics,
        edge_responses,
        find_edges,
        steady_window,
        step_response,
    )

    bag = read_bag(bag_dir)
    m = bag_metrics(bag)
    t, sig = aligned_signals(bag)
    y = sig[m["angle_topic"]]
    ref = sig[contract.REFERENCE]
    u = sig[contract.VOLTAGE]
    n = t.size
    dt = float(t[1] - t[0]) if n > 1 else 1e-3
    out = Measured(strategy, Path(bag_dir), m, float(n * dt))
    e = ref - y
    edge_idx = list(find_edges(ref))
    if m["perturbation"] and m["perturbation"]["source"] != "recorded":
        # only the scenario's own perturbation counts (none within this run): segment the
        # edges without the stop bag_metrics took from a step it detected in d(t)
        m = dict(
            m,
            perturbation=None,
            edges=[dict(asdict(r), step=r.step) for r in edge_responses(t, y, ref)],
        )
    tp = m["perturbation"]["time"] if m["perturbation"] else None
    ip = int(round(tp / dt)) if tp is not None else None
    cuts = edge_idx + ([ip] if ip is not None else [])
    # the initial move from x0 to the first reference value is an edge of its own
    first_end = min([c for c in cuts if c > 0] + [n])
    span = float(np.ptp(ref)) or abs(float(ref[0] - y[0]))
    edges = []
    if abs(ref[0] - y[0]) > 0.05 * max(span, 1e-9):
        r0 = step_response(t[:first_end], y[:first_end], 0.0, float(y[0]), float(ref[0]))
        edges.append(
            {
                "time": 0.0,
                "before": float(y[0]),
                "after": float(ref[0]),
                "settling_time": r0.settling_time,
                "overshoot_pct": r0.overshoot_pct,
                "steady_state_error": r0.steady_state_error,
                "initial": True,
            }
        )
    edges += [dict(ed, initial=False) for ed in m["edges"]]
    out.edges = edges
    windows = [
        (w.start, w.stop)
        for w in (steady_window(a, b, dt) for a, b in _segments(n, cuts))
        if w is not None
    ]
    if windows:
        idx = np.concatenate([np.arange(a, b) for a, b in windows])
        out.steady_abs_error = float(np.mean(np.abs(e[idx])))
        out.steady_max_error = float(np.max(np.abs(e[idx])))
        out.steady_std_error = float(np.mean([np.std(e[a:b]) for a, b in windows]))
        out.steady_voltage_std = float(np.mean([np.std(u[a:b]) for a, b in windows]))
        for key, est, truth in (
            ("angle", contract.ESTIMATE_ANGLE, contract.TRUTH_ANGLE),
            ("velocity", contract.ESTIMATE_VELOCITY, contract.TRUTH_VELOCITY),
        ):
            if est in sig and truth in sig:
                err = sig[est][idx] - sig[truth][idx]
                out.observer_steady_rms[key] = float(np.sqrt(np.mean(err * err)))
        if ip is not None:
            post = [(a, b) for a, b in windows if a >= ip]
            if post:
                a, b = post[0]
                out.post_perturbation_abs_error = float(np.mean(np.abs(e[a:b])))
    if contract.TRUTH_VELOCITY in sig:
        w = sig[contract.TRUTH_VELOCITY]
        out.mean_abs_velocity = float(np.mean(np.abs(w)))
        out.max_abs_velocity = float(np.max(np.abs(w)))
        out.travel = float(np.sum(np.abs(w)) * dt)
    out.voltage_min, out.voltage_max = float(np.min(u)), float(np.max(u))
    out.observer_rms = {k: v["rms"] for k, v in (m["observer"] or {}).items()}
    out.perturbation = m["perturbation"]
    out.iae = m["tracking"]["iae"] if m["tracking"] else math.nan
    return out


def edge_floors(params_name: str, edges_by_strategy: dict) -> dict:
    """Bang-bang minimum move time per distinct (before, after) reference edge."""
    from etv_bringup.summary import edge_floor

    floors = {}
    for edges in edges_by_strategy.values():
        for ed in edges:
            key = edge_key(ed)
            if key not in floors:
                floors[key] = edge_floor(params_name, ed["before"], ed["after"])
    return floors


def edge_key(ed) -> tuple:
    # initial moves start from each run's own first angle; key them by the nominal x0
    return (
        round(ed["before"], 3) if ed.get("initial") else round(ed["before"], 6),
        round(ed["after"], 6),
        bool(ed.get("initial")),
    )


# --- physical facts quoted by the verdicts -----------------------------------------


def physical_facts(params_name: str) -> dict:
    """Voltages the paper's claims run into, for the plant set and for the paper's Table 1."""
    from etv_core.parameters import PhysicalParams, as_parameter_set

    p = as_parameter_set(params_name)
    facts = {}
    if isinstance(p, PhysicalParams):
        top = math.pi / 2
        spring = p.m1 * (top - p.theta0) + p.D
        facts["raise_to_top_v"] = p.R / p.Kt * (spring + p.Fs)  # move up at pi/2 (quasi-static)
        facts["hold_top_v"] = p.R / p.Kt * max(spring - p.Fs, 0.0)
        facts["spring_top_v"] = p.R / p.Kt * spring
        facts["gear_ratio"] = p.gear_ratio
    r = p.reduced()
    facts["friction_step_v"] = r.mu / abs(r.b)
    paper = as_parameter_set("paper-table1").reduced()
    facts["paper_leave_limp_home_v"] = paper.lam / abs(paper.b)
    return facts
