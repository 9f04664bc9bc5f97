"""The loop closed through identification (issue 15, item 4): identify -> etv-design -> run.

For bodies drawn +-40 % around dv-e5 (as bench_identify.py): record the `identify`
scenario, identify from voltage and angle only (coefficients mode: the nominal J and R fix
the scale), design the loop's gains on the identified set (etv-design's loop design), and
run cases of the envelope library (`etv_bringup.envelope`) on the body with the T-S loop.
Two comparisons, each figure against 10 %:

* A (the issue's): the identified design on body X against the nominal design on the
  nominal body, every figure relative to what its own body can do: settling time over
  that body's bang-bang floor, overshoot in % of the step; steady-state error, sine
  tracking RMS and knock recovery have no body-dependent floor here (the 2 Hz sine of
  +-0.3 rad needs at most 7.1 V on these bodies, peak terms summed, of the 12 V
  supply) and are compared as they are.
* B (stricter): the identified design on X against the design made from X's true
  parameters on X: what identification costs, with the body's own limits taken out.

Figures: ratio (worst settling / floor over the edges >= 0.1 rad), overshoot (worst, those
edges), steady-state error (worst |e| over the holds), sine 2 Hz tracking RMS, recovery
after the 0.05 N m knock at 0.8 rad. Overshoot and steady-state error sit at the noise
level: besides the relative change the absolute one is printed, against a resolution
(0.2 percentage points, a tenth of the 2 % settling band; 0.4 mrad, one quantisation
step of the sensor). Usage: python benchmarks/bench_identify_loop.py [--seeds 1-4]
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from bench_identify import draw_body

from etv_bringup import envelope
from etv_bringup.identify import identify
from etv_bringup.identify_cli import params_text
from etv_bringup.identify_sim import excitation_run, record_of
from etv_core.errors import DesignError
from etv_core.parameters import PhysicalParams, as_dict
from etv_core.time_scale import time_scale
from etv_design.synthesis import loop_design, loop_gains

CASES = (
    "step 0.1 mid",
    "step 0.3 low",
    "step 0.3 high",
    "step 0.6 mid",
    "step 0 <-> pi/2",
    "limp-home 0.3 -> 0.02",
    "limp-home 0.02 -> 0.3",
    "sine 2 Hz",
    "knock at 0.8 rad",
)
BIG_EDGE = 0.1  # [rad] edges this large count for the ratio and the overshoot
FIGURES = ("ratio", "overshoot_pct", "sse_mrad", "track_mrad", "recovery_ms")
RESOLUTION = {"overshoot_pct": 0.2, "sse_mrad": 0.4}
GOAL = 0.10
ALPHAS = (1.0, 2 / 3, 0.47, 1 / 3)
"""The decay rates tried, as fractions of the loop design's (150 1/s at dv-e5's time scale)."""
PHYSICAL = ("J", "B", "Kt", "Kv", "R", "L", "m1", "D", "Fs", "theta0")


def figures(body: PhysicalParams, gains) -> dict[str, float]:
    """The five figures of the T-S loop with ``gains`` on ``body`` over :data:`CASES`."""
    changes = {n: v for n, v in as_dict(body).items() if n in PHYSICAL}
    ratio, over, sse = [], [], []
    out = {}
    for case in envelope.cases():
        if case.name not in CASES:
            continue
        r = envelope.run_case(case, "ts-pdc", gains=gains, changes=changes)
        for e in r["edges"]:
            if abs(e["step"]) >= BIG_EDGE:
                ratio.append((math.inf if e["ratio"] is None else e["ratio"], case.name))
                over.append(e["overshoot_pct"])
        if r["steady_max"] is not None:
            sse.append(1e3 * r["steady_max"])
        if case.group == "sine":
            out["track_mrad"] = 1e3 * r["tracking_rms"]
        if r["recovery"] is not None:
            rt = r["recovery"]["recovery_time"]
            out["recovery_ms"] = math.inf if rt is None else 1e3 * rt
    out.update(ratio=max(ratio)[0], overshoot_pct=max(over), sse_mrad=max(sse))
    out["worst_edge"] = max(ratio)[1]
    return out


def params_text_of(body: PhysicalParams) -> str:
    values = "\n".join(f"    {k}: {v!r}" for k, v in as_dict(body).items())
    return f"/**:\n  ros__parameters:\n    model: physical\n{values}\n"


def design_for(path: Path):
    """The loop design on ``path`` (etv-design's defaults: :func:`loop_design`, at the body's
    time scale), adapted as a user of etv-design would: where the NUIO's structurally fixed
    eigenvalue (the invariant zero of (A, D, C)) is slower than the loop's beta,
    ``--beta auto``; where a weak motor cannot hold the decay rate alpha within the supply
    (the peak-voltage bound), the next of :data:`ALPHAS` x alpha."""
    options: dict = {}
    notes = []
    base = loop_design(str(path))["alpha"]
    for fraction in ALPHAS:
        alpha = options["alpha"] = fraction * base
        for _ in range(2):
            try:
                return loop_gains(str(path), **options), ", ".join(notes) or "loop design"
            except DesignError as exc:
                text = str(exc)
                if "fixed by the structure" in text and "beta" not in options:
                    options["beta"] = None
                    notes.append("beta auto (" + text.split(" fixed")[0] + ")")
                    continue
                if "peak-voltage bound" not in text or fraction == ALPHAS[-1]:
                    raise
                notes.append(f"alpha {alpha:.4g} over the supply")
                break
    raise AssertionError("unreachable")


def change(got: dict, ref: dict) -> dict[str, tuple[float, float]]:
    """Per figure: (relative change, absolute change)."""
    out = {}
    for n in FIGURES:
        a, b = got[n], ref[n]
        rel = 0.0 if a == b else (a / b - 1.0 if b and math.isfinite(a / b) else math.inf)
        out[n] = (rel, a - b)
    return out


def met(n: str, rel: float, diff: float) -> bool:
    return abs(rel) <= GOAL or abs(diff) <= RESOLUTION.get(n, -1.0)


def fmt(figs: dict) -> str:
    return " ".join(f"{figs.get(n, float('nan')):13.3f}" for n in FIGURES) + (
        f"   worst ratio: {figs['worst_edge']}"
    )


def report(title: str, pairs: list[tuple[int, dict]]) -> None:
    print(f"\n{title}")
    print("seed " + " ".join(f"{n:>21}" for n in FIGURES))
    fails = {n: 0 for n in FIGURES}
    for seed, ch in pairs:
        cells = []
        for n in FIGURES:
            rel, diff = ch[n]
            ok = met(n, rel, diff)
            fails[n] += not ok
            cells.append(f"{100 * rel:+7.1f}% ({diff:+7.3f}){' ' if ok else '!'}")
        print(f"{seed:>4} " + " ".join(f"{c:>21}" for c in cells))
    worst = {n: max(abs(ch[n][0]) for _, ch in pairs) for n in FIGURES}
    print("worst" + " ".join(f"{100 * worst[n]:20.1f}%" for n in FIGURES))
    print(
        "met  "
        + " ".join(f"{len(pairs) - fails[n]:>15} of {len(pairs):<3}" for n in FIGURES)
        + f"  (within {100 * GOAL:g} % or the resolution; '!' marks a miss)"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1-4", help="seed range a-b (default 1-4)")
    opts = parser.parse_args()
    a, b = (int(x) for x in opts.seeds.split("-"))
    nominal = PhysicalParams()
    gains_nominal = loop_gains("dv-e5")
    t0 = time.perf_counter()
    reference = figures(nominal, gains_nominal)
    print(f"cases: {', '.join(CASES)}; T-S PDC + NUIO; body's floors (envelope.run_case)")
    print(f"nominal design, nominal body: {time.perf_counter() - t0:.0f} s", flush=True)
    rows = [("nominal design, nominal body", reference)]
    vs_nominal, vs_true = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(a, b + 1):
            body = draw_body(seed, nominal)
            result = identify(record_of(excitation_run(body, gains_nominal, seed)))
            path = Path(tmp) / f"identified-{seed}.yaml"
            path.write_text(params_text(result, f"seed {seed}"))
            gains, how = design_for(path)
            true_path = Path(tmp) / f"true-{seed}.yaml"
            true_path.write_text(params_text_of(body))
            true_gains, true_how = design_for(true_path)
            figs, exact = figures(body, gains), figures(body, true_gains)
            rows += [
                (f"seed {seed}: identified design", figs),
                (f"seed {seed}: true-set design", exact),
                (f"seed {seed}: nominal design", figures(body, gains_nominal)),
            ]
            vs_nominal.append((seed, change(figs, reference)))
            vs_true.append((seed, change(figs, exact)))
            print(
                f"seed {seed}: time scale {time_scale(body):.3f}; identified: {how}; "
                f"true set: {true_how} "
                f"({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
    print(f"\n{'':32}" + " ".join(f"{n:>13}" for n in FIGURES))
    for name, figs in rows:
        print(f"{name:32}{fmt(figs)}")
    report("A: identified design on body X vs nominal design on the nominal body", vs_nominal)
    report("B: identified design on body X vs the design from X's true set, on X", vs_true)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
