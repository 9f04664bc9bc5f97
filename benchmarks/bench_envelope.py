"""The closed loop across the throttle's operating envelope (issue 10), on the pure cores.

Every case of `etv_bringup.envelope.cases()` (steps of 0.005 .. 0.6 rad and 0 <-> pi/2 at
low, middle and high operating points, moves into/out of/across limp-home, a seeded
staircase, sines, ramps, a pedal-like profile, knocks, the paper's PWM) under every
strategy (ts-pdc, switched-uio, pid), with the paper scenario's d(t) and sensor noise,
then the T-S loop on plants whose parameters are off design (single parameters +-30 %,
the four +-20 % combinations). Prints every figure against its goal and writes the
summary table to docs/ENVELOPE.md. The pure cores equal `etv-run --mode lockstep` bit
for bit (tests/test_run.py); `--lockstep N` also runs the first N selected cases (T-S
loop) through `etv-run --mode lockstep` with their profile as `--reference` CSV, checks
every recorded contract topic against the cores bit for bit and prints both figures.

    python benchmarks/bench_envelope.py                 # everything, ~5 min on one core
    python benchmarks/bench_envelope.py --quick         # ts-pdc, nominal only
    python benchmarks/bench_envelope.py --cases sine --controllers pid
    python benchmarks/bench_envelope.py --quick --cases limp-home --lockstep 2
    python benchmarks/bench_envelope.py --controllers ts-pdc --cases staircase "knock at" \
        "step 0.01 mid" "limp-home 0.1 -> 0.05" --random-bodies 6   # off design only

Goals (T-S PDC + NUIO, nominal dv-e5): edges >= 0.3 rad settle within 1.15 x the
bang-bang floor, smaller ones within floor + 20 ms; overshoot within the settling
band (2 % of the step or 1 mrad); steady-state |e| mean <= 5e-4, max <= 1e-3 rad on
0.3 s holds; sine RMS <= 5 mrad at 1 Hz, <= 15 mrad at 5 Hz; off design: finite, every
edge settles within 2 x its nominal time, knock recovery <= 100 ms, no sensor fault.
Baselines: finite commands and estimates on every case, no fault.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from etv_bringup import envelope
from etv_bringup.metrics import RECOVERY_BAND, SETTLING_BAND_MIN
from etv_core.parameters import load_parameter_set
from etv_design.synthesis import loop_gains
from etv_plant.min_time import min_move_time

RATIO_GOAL, MARGIN_GOAL = envelope.GOALS["ratio_large_max"], envelope.GOALS["small_excess_max"]
SS_MEAN_GOAL, SS_MAX_GOAL = envelope.GOALS["steady_mean"], envelope.GOALS["steady_max"]
RECOVERY_GOAL = envelope.GOALS["recovery_time"]
FLOOR_DT = 1e-4  # [s] step of an off-design body's floor (within 0.2 ms of 1e-5, faster)
OFF_DESIGN_CASES = ("staircase", "knock at 0.8 rad", "step 0.01 mid", "limp-home 0.1 -> 0.05")
ROOT = Path(__file__).resolve().parents[1]


def off_design() -> dict[str, dict]:
    """Plant changes the gains were not designed for: single parameters +-30 %, four
    +-20 % combinations (Kt and Kv together: one motor constant)."""
    p = load_parameter_set("dv-e5")
    groups = {"J": ("J",), "B": ("B",), "Kt=Kv": ("Kt", "Kv"), "R": ("R",), "L": ("L",)}
    groups |= {n: (n,) for n in ("m1", "D", "Fs", "theta0")}
    out = {}
    for label, names in groups.items():
        for f in (1.3, 0.7):
            out[f"{label} {f - 1:+.0%}"] = {n: getattr(p, n) * f for n in names}
    motor, body = ("Kt", "Kv"), ("J", "B", "R", "m1", "D", "Fs")
    for label, fm, fb in (
        ("all +20 %", 1.2, 1.2),
        ("all -20 %", 0.8, 0.8),
        ("weak motor, stiff body", 0.8, 1.2),
        ("strong motor, light body", 1.2, 0.8),
    ):
        out[label] = {n: getattr(p, n) * fm for n in motor} | {n: getattr(p, n) * fb for n in body}
    return out


def random_bodies(n: int, seed: int) -> dict[str, dict]:
    """``n`` bodies with every parameter of :func:`off_design` drawn uniformly within
    +-20 % (Kt and Kv together), seeded: bodies the law was not tuned on."""
    import numpy as np

    p = load_parameter_set("dv-e5")
    rng = np.random.default_rng(seed)
    out = {}
    for i in range(n):
        f = {k: float(rng.uniform(0.8, 1.2)) for k in ("J", "B", "Kt", "R", "L", "m1", "D", "Fs")}
        f["theta0"] = float(rng.uniform(0.8, 1.2))
        f["Kv"] = f["Kt"]
        label = (
            f"random {seed}.{i} ("
            + " ".join(f"{k}{v - 1:+.0%}" for k, v in f.items() if k != "Kv")
            + ")"
        )
        out[label] = {k: getattr(p, k) * v for k, v in f.items()}
    return out


def edge_goal(e: dict) -> float | None:
    """The settling-time goal of one edge [s]."""
    if e["floor"] is None:
        return None
    if envelope.is_big(e["step"]):
        return RATIO_GOAL * e["floor"]
    return e["floor"] + MARGIN_GOAL


def misses(r: dict) -> list[str]:
    """Nominal T-S goals ``r`` misses, one short phrase each."""
    out = []
    for e in r["edges"]:
        goal, ts = edge_goal(e), e["settling_time"]
        move = f"{e['before']:.3f}->{e['after']:.3f}"
        if ts is None:
            out.append(f"{move} never settles")
        elif goal is not None and ts > goal + 1e-9:
            out.append(f"{move} {ts * 1e3:.0f} ms > {goal * 1e3:.0f} ms")
        over = e["overshoot_pct"] / 100 * abs(e["step"])
        if over > e["band"] + 1e-12:
            out.append(f"{move} overshoot {over * 1e3:.2f} mrad > {e['band'] * 1e3:.2f}")
    if r["steady_mean"] is not None and r["steady_mean"] > SS_MEAN_GOAL:
        out.append(f"steady mean {r['steady_mean']:.1e}")
    if r["steady_max"] is not None and r["steady_max"] > SS_MAX_GOAL:
        out.append(f"steady max {r['steady_max']:.1e}")
    goal = envelope.SINE_GOALS.get(r["case"])
    if goal is not None and r["tracking_rms"] > goal:
        out.append(f"RMS {r['tracking_rms'] * 1e3:.1f} mrad > {goal * 1e3:g}")
    out += health(r)
    return out


def health(r: dict) -> list[str]:
    out = []
    if not r["finite"]:
        out.append("non-finite command or estimate")
    if r["fault_time"] is not None:
        out.append(f"sensor fault latched at {r['fault_time']:.3f} s")
    rec = r["recovery"]
    if rec is not None and r["group"] == "knock" and "knock" in r["case"]:
        if rec["recovery_time"] is None or rec["recovery_time"] > RECOVERY_GOAL:
            out.append("knock not recovered in 100 ms")
    return out


def _ms(v) -> str:
    return "-" if v is None else f"{v * 1e3:.1f}"


def print_case(r: dict, check: bool) -> None:
    print(f"== {r['case']}  [{r['controller']}]")
    for e in r["edges"]:
        goal = edge_goal(e)
        ratio = "-" if e["ratio"] is None else f"{e['ratio']:.2f}"
        print(
            f"   {e['time']:6.3f} s  {e['before']:6.3f} -> {e['after']:6.3f}  settling "
            f"{_ms(e['settling_time']):>6} ms  floor {_ms(e['floor']):>5} ms  ratio {ratio:>5}"
            f"  goal {_ms(goal):>6} ms  overshoot {e['overshoot_pct']:5.2f} %"
        )
    ss = (
        "-"
        if r["steady_mean"] is None
        else f"mean {r['steady_mean']:.1e} (goal {SS_MEAN_GOAL:g}), "
        f"max {r['steady_max']:.1e} (goal {SS_MAX_GOAL:g})"
    )
    rec = r["recovery"]
    rec = (
        "-" if rec is None else f"{_ms(rec['recovery_time'])} ms (peak {rec['peak_abs_error']:.3f})"
    )
    goal = envelope.SINE_GOALS.get(r["case"])
    print(
        f"   steady |e| {ss} rad; tracking RMS {r['tracking_rms']:.2e} rad"
        + (f" (goal {goal:g})" if goal else "")
        + f"; max |u| {r['max_abs_u']:.2f} V; recovery {rec}; finite {r['finite']}"
    )
    bad = misses(r) if check else health(r)
    print("   goals: " + ("met" if not bad else "MISSED: " + "; ".join(bad)), flush=True)


def _cell_edges(r: dict) -> str:
    if not r["edges"]:
        return "-"
    worst = max(
        r["edges"],
        key=lambda e: math.inf if e["settling_time"] is None else e["settling_time"] - e["floor"],
    )
    if worst["settling_time"] is None:
        return f"{sum(e['settling_time'] is None for e in r['edges'])} unsettled"
    return f"{_ms(worst['settling_time'])} / {_ms(worst['floor'])}"


def table(results: list[dict]) -> list[str]:
    lines = [
        "| case | strategy | worst edge: settling / floor [ms] | overshoot max [%] | "
        "steady-state mean / max [mrad] | tracking RMS [mrad] | max \\|u\\| [V] | "
        "recovery [ms] | goals |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in results:
        os_ = max((e["overshoot_pct"] for e in r["edges"]), default=None)
        ss = (
            "-"
            if r["steady_mean"] is None
            else f"{r['steady_mean'] * 1e3:.2f} / {r['steady_max'] * 1e3:.2f}"
        )
        rec = _ms(r["recovery"]["recovery_time"]) if r["recovery"] else "-"
        bad = misses(r) if r["controller"] == "ts-pdc" else health(r)
        verdict = "; ".join(bad) or ("met" if r["controller"] == "ts-pdc" else "finite, no fault")
        lines.append(
            f"| {r['case']} | {r['controller']} | {_cell_edges(r)} | "
            f"{'-' if os_ is None else f'{os_:.2f}'} | {ss} | {r['tracking_rms'] * 1e3:.2f} | "
            f"{r['max_abs_u']:.1f} | {rec} | {verdict} |"
        )
    return lines


def _slow_edge(e: dict, e0: dict, q: float, body) -> str:
    """One edge slower than 2 x nominal, with that body's own bang-bang floor: the goal is
    out of physical reach only where the floor exceeds 2 x the nominal settling time."""
    own = min_move_time(body, e["before"], e["after"], dt=FLOOR_DT)
    reach = "out of reach" if own > 2.0 * e0["settling_time"] else "reachable"
    return (
        f"{e['before']:.3f}->{e['after']:.3f} x{q:.1f} ({e['settling_time'] * 1e3:.0f} ms; "
        f"own floor {own * 1e3:.1f} ms, {reach})"
    )


def run_off_design(
    cases, gains, nominal: dict, variants: dict, tuning: dict | None = None
) -> tuple[list[str], int]:
    """Off-design rows and the number of variants that miss a goal."""
    lines = [
        "| plant | worst edge / nominal settling | knock recovery [ms] | finite | sensor fault "
        "| goals |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    failed = 0
    nominal_body = load_parameter_set("dv-e5")
    for label, change in variants.items():
        body = dataclasses.replace(nominal_body, **change)
        worst, rec, ok, fault, bad = 0.0, None, True, None, []
        for case in cases:
            r = envelope.run_case(
                case, "ts-pdc", gains, changes=change, floors=False, tuning=tuning
            )
            ok &= r["finite"]
            fault = fault or r["fault_time"]
            if r["recovery"] is not None and r["group"] == "knock":
                rec = r["recovery"]["recovery_time"]
                if rec is None or rec > RECOVERY_GOAL:
                    bad.append(f"recovery {_ms(rec)} ms")
            for e, e0 in zip(r["edges"], nominal[case.name]["edges"]):
                if e["settling_time"] is None:
                    bad.append(f"{case.name}: {e['before']:.3f}->{e['after']:.3f} unsettled")
                    worst = math.inf
                elif e0["settling_time"]:
                    q = e["settling_time"] / e0["settling_time"]
                    worst = max(worst, q)
                    if q > 2.0:
                        bad.append(_slow_edge(e, e0, q, body))
        if not ok:
            bad.append("non-finite")
        if fault is not None:
            bad.append(f"sensor fault at {fault:.3f} s")
        failed += bool(bad)
        print(
            f"   {label:26} worst edge x{worst:.2f} of nominal (goal 2), knock recovery "
            f"{_ms(rec)} ms (goal 100), finite {ok}, fault {fault}: "
            + ("met" if not bad else "MISSED: " + "; ".join(bad)),
            flush=True,
        )
        lines.append(
            f"| {label} | x{worst:.2f} | {_ms(rec)} | {ok} | {fault or '-'} | "
            + ("met" if not bad else "; ".join(bad))
            + " |"
        )
    return lines, failed


def lockstep_check(case, gains, cores: dict, folder: Path) -> bool:
    """Run ``case`` (T-S loop) through ``etv-run --mode lockstep --reference CSV``, print
    its figures beside the cores' (``cores``), and say whether every recorded contract
    topic equals the cores bit for bit."""
    from etv_bag.bag_reader import read_bag
    from etv_bringup.run import run
    from etv_bringup.simulate import simulate
    from etv_ros.domains import reserve_domain

    csv = folder / "profile.csv"
    csv.write_text(
        "".join(
            f"{float(t)!r},{float(a)!r}\n" for t, a in zip(case.profile.times, case.profile.angles)
        )
    )
    sc = envelope.scenario(case, "ts-pdc").with_reference_file(csv)
    domain = reserve_domain()
    try:
        t0 = time.perf_counter()
        result = run(sc, out=folder / "bag", domain_id=domain.domain_id, progress=False)
        wall = time.perf_counter() - t0
    finally:
        domain.release()
    bag = read_bag(result.bag)
    sig = simulate(sc, gains)
    equal = all(
        np.array_equal(bag.topics[topic].values, values)
        for topic, values in sig.items()
        if topic != "t" and topic in bag.topics
    )
    recorded = {topic: bag.topics[topic].values for topic in sig if topic in bag.topics}
    fig = envelope.figures(case, "ts-pdc", sc, {**sig, **recorded}, sc.physical())
    print(
        f"  lockstep {case.name}: {len(recorded)} topics, bit for bit the cores: {equal}; "
        f"{case.duration:.2f} s simulated in {wall:.1f} s wall; worst edge "
        f"{_worst(fig)} ms (cores {_worst(cores)} ms), tracking RMS "
        f"{fig['tracking_rms'] * 1e3:.2f} mrad (cores {cores['tracking_rms'] * 1e3:.2f})"
    )
    return equal


def _worst(r: dict) -> str:
    times = [e["settling_time"] for e in r["edges"]]
    if not times:
        return "-"
    return "unsettled" if None in times else f"{max(times) * 1e3:.1f}"


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="ts-pdc only, no off-design plants")
    ap.add_argument("--controllers", nargs="+", choices=envelope.CONTROLLERS)
    ap.add_argument("--cases", nargs="+", metavar="TEXT", help="only cases whose name has TEXT")
    ap.add_argument("--seed", type=int, default=0, help="staircase and pedal seed (default 0)")
    ap.add_argument("--no-off-design", action="store_true")
    ap.add_argument(
        "--lockstep",
        type=int,
        default=0,
        metavar="N",
        help="also run the first N selected cases through etv-run --mode lockstep",
    )
    ap.add_argument(
        "--random-bodies",
        type=int,
        default=0,
        metavar="N",
        help="off design: N seeded random bodies (every parameter within +-20 %%) instead "
        "of the listed plants",
    )
    ap.add_argument("--body-seed", type=int, default=1, help="seed of --random-bodies")
    ap.add_argument(
        "--no-adapt", action="store_true", help="T-S law without its online body estimate"
    )
    ap.add_argument(
        "--out", type=Path, default=ROOT / "docs" / "ENVELOPE.md", help="markdown summary"
    )
    opts = ap.parse_args()
    controllers = opts.controllers or (("ts-pdc",) if opts.quick else envelope.CONTROLLERS)
    cases = [
        c
        for c in envelope.cases(opts.seed)
        if not opts.cases or any(s in c.name for s in opts.cases)
    ]
    if not cases:
        print("bench_envelope: no case matches --cases", file=sys.stderr)
        return 2
    gains = loop_gains("dv-e5")
    tuning = {"adapt": False} if opts.no_adapt else None
    t0 = time.perf_counter()
    results, nominal = [], {}
    for case in cases:
        for ctrl in controllers:
            r = envelope.run_case(case, ctrl, gains, tuning=tuning if ctrl == "ts-pdc" else None)
            results.append(r)
            if ctrl == "ts-pdc":
                nominal[case.name] = r
            print_case(r, ctrl == "ts-pdc")
    ts = [r for r in results if r["controller"] == "ts-pdc"]
    missed = sum(bool(misses(r)) for r in ts)
    unhealthy = sum(bool(health(r)) for r in results)
    print(
        f"nominal: {len(ts) - missed} of {len(ts)} ts-pdc cases meet every goal; "
        f"{unhealthy} runs (any strategy) non-finite, faulted or unrecovered"
    )
    lines = [
        "# The closed loop across the operating envelope",
        "",
        "Generated by `python benchmarks/bench_envelope.py` (pure cores, bit-for-bit the "
        "lockstep run; dv-e5 plant, paper-scenario d(t) and sensor noise, seed "
        f"{opts.seed}). Settling band: 2 % of the step or {SETTLING_BAND_MIN * 1e3:g} mrad; "
        f"recovery band {RECOVERY_BAND * 1e3:g} mrad (`etv_bringup/metrics.py`). Goals "
        "are those of issue 10 (see the script's docstring); the floor is the one-switch "
        "bang-bang move at 12 V (`etv_plant/min_time.py`). Goals are judged for the T-S "
        "loop; for the baselines only finiteness, faults and knock recovery.",
        "",
        *table(results),
    ]
    cases_off = [c for c in cases if any(c.name.startswith(s) for s in OFF_DESIGN_CASES)]
    if not (opts.quick or opts.no_off_design) and "ts-pdc" in controllers and cases_off:
        print("== off-design plants, ts-pdc (gains designed for nominal dv-e5)")
        variants = (
            random_bodies(opts.random_bodies, opts.body_seed)
            if opts.random_bodies
            else off_design()
        )
        off, failed = run_off_design(cases_off, gains, nominal, variants, tuning)
        print(f"off design: {len(off) - 2 - failed} of {len(off) - 2} plants meet every goal")
        lines += [
            "",
            "## Off-design plants (T-S PDC + NUIO, gains for nominal dv-e5)",
            "",
            f"Cases: {', '.join(c.name for c in cases_off)}.",
            "",
            *off,
        ]
    same = True
    if opts.lockstep > 0:
        print(f"== {min(opts.lockstep, len(cases))} cases through etv-run --mode lockstep")
        for case in cases[: opts.lockstep]:
            with tempfile.TemporaryDirectory() as folder:
                core = nominal.get(case.name) or envelope.run_case(case, "ts-pdc", gains)
                same = lockstep_check(case, gains, core, Path(folder)) and same
    print(f"({time.perf_counter() - t0:.0f} s)")
    if not same:
        print("bench_envelope: a lockstep run differs from the pure cores", file=sys.stderr)
        return 1
    partial = opts.cases or opts.controllers or opts.quick or opts.random_bodies or opts.no_adapt
    if opts.out and not partial:
        opts.out.write_text("\n".join(lines) + "\n")
        print(f"wrote {opts.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
