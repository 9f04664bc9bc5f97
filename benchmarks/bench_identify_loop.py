"""The loop closed through identification (issue 15, item 4): identify -> etv-design -> run.

For bodies drawn +-40 % around dv-e5 (as bench_identify.py): record the `identify`
scenario, identify from voltage and angle only (coefficients mode: the nominal J and R fix
the scale), design the loop's gains on the identified set (etv-design's loop design), and
run closed-loop cases on the body with those gains. The figures are compared with the
nominal design on the nominal body (the issue's goal), with a design on the body's true
set (what perfect identification would give: the part of any gap that is the body's, not
the identification's) and with the nominal design on the body (no identification). The
envelope case library (etv_bringup.envelope) is being built concurrently; these cases
are this script's own:

* paper-7s: PWM 0 <-> pi/2 at 0.2 Hz, d(t), the 0.2 rad knock at 6 s (paper scenario, 7 s)
* small-steps: PWM 0.3 <-> 0.6 rad at 1 Hz, 3 s
* sine: 0.2 .. 1.2 rad at 1 Hz, 3 s (figure: RMS tracking error after 0.5 s)

Figures: settling ratio (settling time / the body's own bang-bang floor, worst edge),
overshoot, steady-state error, knock recovery, sine RMS error. Goal: within 10 % of the
nominal figures (for figures below their goal's resolution, see the printed margins).
Usage: python benchmarks/bench_identify_loop.py [--seeds 1-4]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_identify import draw_body

from etv_bringup.identify import identify
from etv_bringup.identify_cli import params_text
from etv_bringup.identify_sim import excitation_run, record_of
from etv_bringup.loop_figures import loop_figures
from etv_bringup.scenario import load_scenario
from etv_bringup.simulate import simulate
from etv_core import contract
from etv_core.errors import DesignError
from etv_core.parameters import PhysicalParams, as_dict
from etv_design.synthesis import loop_gains

FIGURES = ("ratio", "overshoot_pct", "sse_mrad", "recovery_ms", "sine_rms_mrad")


def cases():
    paper = load_scenario("paper").with_overrides(duration=7.0)
    small = dataclasses.replace(
        paper,
        name="small-steps",
        duration=3.0,
        sections={
            **paper.sections,
            "plant": {**paper.sections["plant"], "disturbance.step_amplitude": 0.0},
            "reference": {"kind": "pwm", "amplitude": 0.3, "offset": 0.3, "frequency": 1.0},
        },
    )
    sine = dataclasses.replace(
        small,
        name="sine",
        sections={
            **small.sections,
            "reference": {"kind": "sine", "amplitude": 1.0, "offset": 0.2, "frequency": 1.0},
        },
    )
    return {"paper-7s": paper, "small-steps": small, "sine": sine}


def run_case(scenario, body: PhysicalParams, gains) -> dict:
    plant = {**scenario.sections["plant"], **as_dict(body)}
    sc = dataclasses.replace(scenario, sections={**scenario.sections, "plant": plant})
    sig = simulate(sc, gains)
    dt = 1.0 / sc.rate_hz
    if scenario.name == "sine":
        err = sig[contract.REFERENCE] - sig[contract.TRUTH_ANGLE]
        return {"sine_rms_mrad": 1e3 * float(np.sqrt(np.mean(err[int(0.5 / dt) :] ** 2)))}
    fig = loop_figures(sig, body, dt, sc.perturbation_time)
    out = {
        "ratio": math.inf if fig["unsettled"] else fig["max_ratio"],
        "overshoot_pct": fig["max_overshoot_pct"],
        "sse_mrad": 1e3 * fig["steady_state_error_max"],
    }
    if fig["recovery"] is not None:
        rt = fig["recovery"]["recovery_time"]
        out["recovery_ms"] = math.inf if rt is None else 1e3 * rt
    return out


def run_all(body, gains) -> dict:
    out = {}
    for scenario in cases().values():
        out.update(run_case(scenario, body, gains))
    return out


def params_text_of(body: PhysicalParams) -> str:
    values = "\n".join(f"    {k}: {v!r}" for k, v in as_dict(body).items())
    return f"/**:\n  ros__parameters:\n    model: physical\n{values}\n"


def design_for(path: Path):
    """The loop design on ``path``; where the NUIO's structurally fixed eigenvalue (the
    invariant zero of (A, D, C)) is slower than the loop's beta = 40, ``--beta auto``."""
    try:
        return loop_gains(str(path)), "loop design"
    except DesignError as exc:
        if "fixed by the structure" not in str(exc):
            raise
        return loop_gains(str(path), beta=None), "beta auto (" + str(exc).split(" fixed")[0] + ")"


def fmt(figs: dict) -> str:
    return " ".join(f"{figs.get(n, float('nan')):9.3f}" for n in FIGURES)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1-4", help="seed range a-b (default 1-4)")
    opts = parser.parse_args()
    a, b = (int(x) for x in opts.seeds.split("-"))
    nominal = PhysicalParams()
    gains_nominal = loop_gains("dv-e5")
    t0 = time.perf_counter()
    reference = run_all(nominal, gains_nominal)
    print(f"(nominal design on the nominal body: {time.perf_counter() - t0:.1f} s)")
    header = f"{'':34}" + " ".join(f"{n:>9}" for n in FIGURES)
    rows = [("nominal design, nominal body", reference)]
    worst = {n: 0.0 for n in FIGURES}
    worst_exact = {n: 0.0 for n in FIGURES}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(a, b + 1):
            body = draw_body(seed, nominal)
            result = identify(record_of(excitation_run(body, gains_nominal, seed)))
            path = Path(tmp) / f"identified-{seed}.yaml"
            path.write_text(params_text(result, f"seed {seed}"))
            gains, how = design_for(path)
            figs = run_all(body, gains)
            rows.append((f"seed {seed}: identified design", figs))
            print(f"seed {seed}: {how}")
            true_path = Path(tmp) / f"true-{seed}.yaml"
            true_path.write_text(params_text_of(body))
            true_gains, true_how = design_for(true_path)
            exact = run_all(body, true_gains)
            rows.append((f"seed {seed}: true-set design", exact))
            rows.append((f"seed {seed}: nominal design", run_all(body, gains_nominal)))
            print(f"seed {seed}: true set: {true_how}")
            for n in FIGURES:
                worst[n] = max(worst[n], abs(figs[n] / reference[n] - 1.0))
                worst_exact[n] = max(worst_exact[n], abs(figs[n] / exact[n] - 1.0))
            print(f"seed {seed} done ({time.perf_counter() - t0:.0f} s)", flush=True)
    print(header)
    for name, figs in rows:
        print(f"{name:34}{fmt(figs)}")
    print(
        "worst change, identified design on its body vs nominal/nominal: "
        + ", ".join(f"{n} {100 * worst[n]:.1f} %" for n in FIGURES)
        + "  (goal: within 10 %)"
    )
    print(
        "worst change, identified design vs a design on the body's true set, same body: "
        + ", ".join(f"{n} {100 * worst_exact[n]:.1f} %" for n in FIGURES)
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
