"""What a finished campaign writes: the table, the markdown summary, the plots, and a
scenario file for each worst case so that ``etv-run`` reruns it."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np
import yaml

from etv_bringup.scenario import NODE_NAMES, Scenario
from etv_bringup.sweep_spec import FIGURES, Spec, case_scenario, jobs, library, merged_targets

UNITS = {
    "settling_ratio_max": "x floor",
    "ratio_large_max": "x floor",
    "small_excess_max": "s",
    "overshoot_band_max": "x band",
    "overshoot_pct_max": "%",
    "steady_mean": "rad",
    "steady_max": "rad",
    "tracking_rms": "rad",
    "max_abs_u": "V",
    "recovery_time": "s",
}
PLOTTED = (
    "ratio_large_max",
    "small_excess_max",
    "overshoot_band_max",
    "steady_max",
    "tracking_rms",
    "recovery_time",
)
WORST = 3
"""Worst cases listed per strategy."""
DRIVERS = 3
"""Parameters listed per case and strategy in "What drives the score"."""


def write_table(records: list[dict], path: Path) -> None:
    """One CSV row per case, in case order (empty cells: figure not defined for the case)."""
    columns: dict = {}
    for r in records:
        columns.update(dict.fromkeys(r))
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(columns))
        writer.writeheader()
        for r in records:
            writer.writerow({k: "" if v is None else v for k, v in r.items()})


def score(record: dict, targets: dict, finite: bool = False) -> float:
    """How far a case is from its targets: the largest value / bound (> 1 misses a
    target); ``inf`` for an error, an unmet flag, an unsettled edge, a missed recovery
    (``finite``: those left out)."""
    if record["error"]:
        return 0.0 if finite else math.inf
    worst = 0.0
    for name, bound in targets.items():
        value = record.get(name)
        if value is None:
            continue
        if isinstance(bound, bool) or bound == 0:
            if (bool(value) != bound) if isinstance(bound, bool) else value > 0:
                worst = worst if finite else math.inf
        elif math.isfinite(value) or not finite:
            worst = max(worst, value / bound)
    return worst


def _rank(record: dict, targets: dict) -> tuple:
    """Worst first: by score, then by how many targets are missed, then by the finite
    part of the score."""
    return (
        -score(record, targets),
        -len(misses(record, targets)),
        -score(record, targets, finite=True),
        record["case_id"],
    )


def drivers(records: list[dict], names: list[str], targets: dict) -> list[tuple[str, float]]:
    """The varied parameters ``names`` by the strength of their Spearman rank correlation
    with the records' score (``targets``: the case's), strongest first; a parameter that
    does not vary over the records is left out. An error or an unsettled edge (score
    inf) ranks above every finite score."""
    from scipy.stats import spearmanr

    ran = [r for r in records if not r["error"]]
    scores = np.array([min(score(r, targets), 1e300) for r in ran])
    out = []
    for name in names:
        x = np.array([r[f"p.{name}"] for r in ran], dtype=float)
        if len(ran) < 3 or np.ptp(x) == 0 or np.ptp(scores) == 0:
            continue
        out.append((name, float(spearmanr(x, scores).statistic)))
    return sorted(out, key=lambda kv: -abs(kv[1]))


def misses(record: dict, targets: dict) -> list[str]:
    out = []
    for name, bound in targets.items():
        value = record.get(name)
        if value is None:
            continue
        if (bool(value) != bound) if isinstance(bound, bool) else not value <= bound:
            out.append(
                f"{name} {_fmt(value)}" + ("" if isinstance(bound, bool) else f" > {bound:g}")
            )
    return out


def _fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int):
        return str(value)
    return f"{value:.4g}"


def scenario_doc(scenario: Scenario) -> dict:
    """A scenario as the YAML document :func:`etv_bringup.scenario.load_scenario` reads."""
    doc = {
        "description": scenario.description,
        "duration": scenario.duration,
        "seed": scenario.seed,
        "rate_hz": scenario.rate_hz,
        "params": scenario.params,
        "design": dict(scenario.design),
        "nodes": list(scenario.nodes),
    }
    for section in NODE_NAMES:
        values = scenario.sections.get(section, {})
        doc[section] = {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}
    return doc


def slug(case: str) -> str:
    """A file name for an envelope case name (``step 0 <-> pi/2`` -> ``step-0-pi-2``)."""
    return re.sub(r"[^A-Za-z0-9.]+", "-", case).strip("-")


def write_case(scenario: Scenario, case: str, path: Path) -> None:
    """``scenario`` as a scenario file at ``path``, its reference the envelope case's
    profile in a CSV file beside it (exact: every float written as its repr)."""
    profile = library()[case].profile
    csv_path = path.with_suffix(".csv")
    rows = zip(profile.times.tolist(), profile.angles.tolist())
    csv_path.write_text("time,angle\n" + "".join(f"{t!r},{a!r}\n" for t, a in rows))
    doc = scenario_doc(scenario)
    doc["reference"] = {**doc["reference"], "kind": "csv", "csv_path": csv_path.name}
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


def rerun_command(spec: Spec, record: dict, out: Path) -> str:
    """Write ``OUT/cases/case-<id>.yaml`` (and its reference ``.csv``) and return the
    ``etv-run`` line that reruns it."""
    job = next(jobs(spec, start=record["job"]))
    folder = out / "cases"
    folder.mkdir(exist_ok=True)
    path = folder / f"case-{record['case_id']}.yaml"
    write_case(job.scenario, job.case, path)
    return (
        f"etv-run --scenario {path} --controller {record['strategy']} --mode lockstep "
        f"--out bags/sweep-case-{record['case_id']}"
    )


def _quantiles(values: list[float]) -> str:
    """p5, median, p95 of the finite values, and the worst (NaN, e.g. an estimate after
    the monitor latched, left out; inf, e.g. never recovered, kept)."""
    a = np.asarray(values, dtype=float)
    a = a[~np.isnan(a)]
    finite = a[np.isfinite(a)]
    worst = _fmt(float(a.max())) if a.size else "-"
    if not finite.size:
        return f" - | - | - | {worst}"
    q = np.quantile(finite, (0.05, 0.5, 0.95))
    return " | ".join(_fmt(float(v)) for v in q) + f" | {worst}"


def summary(spec: Spec, records: list[dict], out: Path, total: int, wall: float | None) -> str:
    """The campaign's markdown summary (writes the worst cases' scenario files)."""
    targets = {c: merged_targets(case_scenario(c)[1], spec) for c in spec.cases}
    ran = [r for r in records if not r["error"]]
    errors = [r for r in records if r["error"]]
    lines = [
        f"# Robustness campaign: {spec.description or Path(spec.path).stem}",
        "",
        f"Spec `{spec.path}`: {len(spec.cases)} case(s) x {len(spec.strategies)} strategies x "
        f"{spec.samples} sample(s) x {spec.seeds} noise seed(s)"
        + (f" x {spec.grid_points} grid points" if spec.grid_points > 1 else "")
        + f", seed {spec.seed}: {total} cases; {len(records)} done"
        + (f" in {wall:.0f} s" if wall is not None else "")
        + f", {len(errors)} raised an error.",
        "",
        "Varied: "
        + (
            ", ".join(
                f"{v.name} {v.kind} {list(v.args)}" + (" (x nominal)" if v.relative else "")
                for v in spec.vary
            )
            or "nothing"
        )
        + ".",
        "",
        "## Yield (share of cases meeting every target)",
        "",
        "| case | targets | " + " | ".join(spec.strategies) + " |",
        "| --- | --- | " + " | ".join("---" for _ in spec.strategies) + " |",
    ]

    def yield_of(rs):
        return f"{sum(r['meets_targets'] for r in rs) / len(rs):.0%} ({len(rs)})" if rs else "-"

    for case in spec.cases:
        tg = ", ".join(f"{k} {_fmt(v)}" for k, v in targets[case].items())
        cells = [
            yield_of([r for r in records if r["case"] == case and r["strategy"] == s])
            for s in spec.strategies
        ]
        lines.append(f"| {case} | {tg} | " + " | ".join(cells) + " |")
    lines.append(
        "| **all** | | "
        + " | ".join(yield_of([r for r in records if r["strategy"] == s]) for s in spec.strategies)
        + " |"
    )
    lines += [
        "",
        "## Figures over the cases that have them (p5, median, p95, worst)",
        "",
        "| figure | unit | strategy | cases | p5 | median | p95 | worst |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name in FIGURES:
        if name not in UNITS:
            continue
        for s in spec.strategies:
            values = [r[name] for r in ran if r["strategy"] == s and r[name] is not None]
            if values:
                lines.append(
                    f"| {name} | {UNITS[name]} | {s} | {len(values)} | {_quantiles(values)} |"
                )
    counts = []
    for name in ("stable", "sensor_fault"):
        for s in spec.strategies:
            rs = [r for r in ran if r["strategy"] == s]
            hits = sum(bool(r[name]) == (name == "stable") for r in rs)
            counts.append(f"{s}: {hits}/{len(rs)} {'stable' if name == 'stable' else 'no fault'}")
    lines += ["", "Stability and faults: " + "; ".join(counts) + ".", ""]
    names = [v.name for v in spec.vary if v.kind != "same_as"]  # a copy ranks the same
    if names:
        lines += [
            "## What drives the score (Spearman rank correlation with each varied parameter)",
            "",
            f"The {DRIVERS} strongest per case and strategy (+: a larger value, a worse score).",
            "",
            "| case | strategy | " + " | ".join(f"#{k + 1}" for k in range(DRIVERS)) + " |",
            "| --- | --- | " + " | ".join("---" for _ in range(DRIVERS)) + " |",
        ]
        for case in spec.cases:
            for s in spec.strategies:
                rs = [r for r in records if r["case"] == case and r["strategy"] == s]
                top = drivers(rs, names, targets[case])[:DRIVERS]
                cells = [f"{n} {rho:+.2f}" for n, rho in top] + ["-"] * (DRIVERS - len(top))
                lines.append(f"| {case} | {s} | " + " | ".join(cells) + " |")
        lines.append("")
    scored = sorted(records, key=lambda r: _rank(r, targets[r["case"]]))
    worst = [r for s in spec.strategies for r in [q for q in scored if q["strategy"] == s][:WORST]]
    lines += [
        f"## The {WORST} worst cases of each strategy",
        "",
        "Score: the largest figure / target over the case's targets (> 1 misses; inf: an "
        "error, an unsettled edge, a fault or instability). Each has a scenario file; the "
        "command reruns it through the ROS nodes (lockstep equals the campaign bit for bit).",
        "",
    ]
    for r in worst:
        params = ", ".join(f"{k[2:]} {v:.4g}" for k, v in r.items() if k.startswith("p."))
        why = r["error"] or "; ".join(misses(r, targets[r["case"]])) or "meets every target"
        lines += [
            f"* case {r['case_id']}: {r['case']}, {r['strategy']}, score "
            f"{_fmt(score(r, targets[r['case']]))}: {why}",
            f"  values: {params or 'nominal'}; noise seed {r['seed']}",
            f"  `{rerun_command(spec, r, out)}`",
        ]
    if errors:
        kinds: dict = {}
        for r in errors:
            kinds.setdefault(r["error"], []).append(r["case_id"])
        lines += ["", "## Errors", ""]
        for message, ids in sorted(kinds.items(), key=lambda kv: -len(kv[1])):
            lines.append(f"* {len(ids)} case(s), e.g. {ids[:5]}: {message}")
    return "\n".join(lines) + "\n"


def plots(spec: Spec, records: list[dict], folder: Path) -> list[Path]:
    """``yield.png`` (per case and strategy), ``figures.png`` (distributions against the
    targets), ``sensitivity-<case>.png`` (the case's score against each varied parameter)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    folder.mkdir(parents=True, exist_ok=True)
    targets = {c: merged_targets(case_scenario(c)[1], spec) for c in spec.cases}
    colours = dict(zip(spec.strategies, ("tab:blue", "tab:orange", "tab:green")))
    title = spec.description or Path(spec.path).stem
    written = []

    fig, ax = plt.subplots(figsize=(max(6, 1.4 * len(spec.cases) + 2), 4))
    width = 0.8 / len(spec.strategies)
    for k, s in enumerate(spec.strategies):
        ys = []
        for case in spec.cases:
            rs = [r for r in records if r["case"] == case and r["strategy"] == s]
            ys.append(100 * sum(r["meets_targets"] for r in rs) / len(rs) if rs else 0)
        xs = np.arange(len(spec.cases)) + (k - (len(spec.strategies) - 1) / 2) * width
        ax.bar(xs, ys, width, label=s, color=colours.get(s))
    ax.set_xticks(np.arange(len(spec.cases)), list(spec.cases), rotation=30, ha="right")
    ax.set_ylabel("yield: cases meeting every target [%]")
    ax.set_ylim(0, 105)
    ax.set_title(f"{title}: yield ({len(records)} cases)")
    ax.legend()
    fig.tight_layout()
    written.append(folder / "yield.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for ax, name in zip(axes.flat, PLOTTED):
        bounds = {targets[c].get(name) for c in spec.cases} - {None}
        judged = [c for c in spec.cases if name in targets[c]]  # the cases it is a target of
        rs = [r for r in records if r["case"] in judged] if judged else records
        drawn = False
        for s in spec.strategies:
            v = np.sort([r[name] for r in rs if r["strategy"] == s and r[name] is not None])
            v = v[np.isfinite(v)]
            drawn = drawn or bool(v.size)
            if v.size:
                ax.step(
                    v,
                    np.arange(1, v.size + 1) / v.size,
                    where="post",
                    label=s,
                    color=colours.get(s),
                )
        for b in bounds:
            ax.axvline(b, color="red", ls="--", lw=1, label=f"target {b:g}")
        ax.set_xlabel(f"{name} [{UNITS[name]}]")
        ax.set_ylabel("share of cases <= x")
        if not drawn:
            ax.text(0.5, 0.5, "no case has this figure", ha="center", transform=ax.transAxes)
        elif name in ("steady_max", "tracking_rms"):
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
        elif name in ("small_excess_max", "overshoot_band_max"):
            ax.set_xscale("symlog", linthresh=1e-2 if name == "small_excess_max" else 0.1)
            ax.set_xlim(left=0)
        ax.grid(alpha=0.3)
        if drawn:
            ax.legend(fontsize=7)
    fig.suptitle(f"{title}: each figure over the cases it is a target of (red: target)")
    fig.tight_layout()
    written.append(folder / "figures.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    names = [v.name for v in spec.vary]
    for case in spec.cases if names else ():
        cols = min(4, len(names))
        rows = math.ceil(len(names) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.8 * rows), squeeze=False)
        for ax, name in zip(axes.flat, names):
            for s in spec.strategies:
                rs = [r for r in records if r["strategy"] == s and r["case"] == case]
                x = [r[f"p.{name}"] for r in rs]
                y = [min(score(r, targets[case]), 20.0) for r in rs]
                ax.scatter(x, y, s=6, alpha=0.5, label=s, color=colours.get(s))
            ax.axhline(1.0, color="red", ls="--", lw=1)
            ax.set_yscale("log")
            ax.yaxis.set_minor_formatter(NullFormatter())
            ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 3))
            ax.set_xlabel(name)
            ax.set_ylabel("score (20: inf)")
            ax.grid(alpha=0.3)
        for ax in list(axes.flat)[len(names) :]:
            ax.set_visible(False)
        axes.flat[0].legend(fontsize=7)
        fig.suptitle(
            f"{title}: case {case}, score (worst figure / target; > 1 misses) "
            "against each varied parameter"
        )
        fig.tight_layout()
        written.append(folder / f"sensitivity-{slug(case)}.png")
        fig.savefig(written[-1], dpi=100)
        plt.close(fig)
    return written
