"""One campaign job on the pure cores, and the figures and verdict of each of its cases.

:func:`run_job` runs a :class:`~etv_bringup.sweep_spec.Job` (one body on one envelope
case) with every strategy of the campaign through :func:`etv_bringup.simulate.simulate`,
which the lockstep node suite equals bit for bit, and returns one flat record per
strategy: the envelope benchmark's figures (``envelope.figures``, ``goal_figures``),
the run's stability and the controller's fallbacks. A case that raises is recorded with
its error; it never stops the campaign.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import time
import traceback

import numpy as np

from etv_bringup import envelope
from etv_bringup.run import with_controller
from etv_bringup.simulate import simulate
from etv_bringup.sweep_spec import FIGURES, Job, library
from etv_core import contract
from etv_core.parameters import PhysicalParams
from etv_plant.min_time import min_move_time

FLOOR_DT = 1e-4
"""[s] time step of the bang-bang floor (:func:`etv_plant.min_time.min_move_time`): its
default 1e-5 costs about 2 s per edge, more than the run, and every body has its own
floors; 1e-4 gives floors at most 0.2 ms longer (measured on dv-e5 at 12 V and at 9 V
with J + 20 %), below the 1 ms the settling time is resolved to."""
STABLE_BAND = (0.1, 0.02)
"""A stable case ends (last 10 % of the run) within max(10 % of the reference's range,
0.02 rad) of its reference: not diverged, not at a stop, not in limp-home."""


@functools.lru_cache(maxsize=8)
def _gains(params: str, design: str):
    from etv_design.synthesis import loop_gains

    return loop_gains(params, **json.loads(design))


def gains_for(scenario):
    """The T-S gains the case's controller runs: designed once per worker for the nominal set."""
    return _gains(scenario.params, json.dumps(scenario.design, sort_keys=True))


def stable(signals: dict) -> bool:
    """Finite, and the last 10 % of the run within :data:`STABLE_BAND` of the reference."""
    ref = np.asarray(signals[contract.REFERENCE])
    theta = np.asarray(signals[contract.TRUTH_ANGLE])
    if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(signals[contract.VOLTAGE]))):
        return False
    tail = slice(int(0.9 * ref.size), ref.size)
    band = max(STABLE_BAND[0] * float(np.ptp(ref)), STABLE_BAND[1])
    return bool(np.all(np.abs(ref - theta)[tail] < band))


def meets(record: dict, targets: dict) -> bool:
    """Every target of the case met: numbers ``<=`` their bound, flags equal to it; a figure
    the case does not have (no edge of that size, no knock) is not judged."""
    for name, bound in targets.items():
        value = record.get(name)
        if value is None:
            continue
        if isinstance(bound, bool) and bool(value) != bound:
            return False
        if not isinstance(bound, bool) and not value <= bound:
            return False
    return True


def skeleton(job: Job, strategy: str) -> dict:
    """A case's record before it ran: identification, varied values, empty figures."""
    return {
        "case_id": job.index * len(job.strategies) + job.strategies.index(strategy),
        "job": job.index,
        "sample": job.sample,
        "grid": job.grid,
        "rep": job.rep,
        "case": job.case,
        "strategy": strategy,
        "seed": job.scenario.seed,
        **{f"p.{k}": v for k, v in job.values.items()},
        **dict.fromkeys(FIGURES),
        "meets_targets": False,
        "error": "",
        "wall_s": None,
    }


def _plain(value):
    return value.item() if isinstance(value, np.generic) else value


def run_case(job: Job, strategy: str, floors: dict) -> dict:
    """The record of one case: identification, varied values, figures, verdict or error
    (``floors``: the body's floors by move, shared by the job's strategies)."""
    record = skeleton(job, strategy)
    t0 = time.perf_counter()

    def floor_of(params, before, after):
        if (before, after) not in floors:
            floors[before, after] = min_move_time(params, before, after, dt=FLOOR_DT)
        return floors[before, after]

    try:
        case = library()[job.case]
        scenario = with_controller(job.scenario, strategy)
        plant = scenario.node_parameters()["etv_plant"]
        physical = PhysicalParams(
            **{f.name: plant[f.name] for f in dataclasses.fields(PhysicalParams)}
        )
        health: dict = {}
        signals = simulate(scenario, gains_for(scenario), health=health, profile=case.profile)
        result = envelope.figures(case, strategy, scenario, signals, physical, floor_of)
        record.update({k: _plain(v) for k, v in envelope.goal_figures(result).items()})
        record["stable"] = stable(signals)
        record["fallbacks"] = health["fallbacks"]
        record["meets_targets"] = meets(record, job.targets)
    except Exception as exc:  # recorded, never stops the campaign
        last = traceback.extract_tb(exc.__traceback__)[-1]
        record["error"] = (
            f"{type(exc).__name__}: {exc} ({last.filename.split('/')[-1]}:{last.lineno})"
        )
    record["wall_s"] = time.perf_counter() - t0
    return record


def run_job(job: Job) -> list[dict]:
    """Every strategy of ``job``; the bang-bang floors of its edges are computed once."""
    floors: dict = {}
    return [run_case(job, strategy, floors) for strategy in job.strategies]
