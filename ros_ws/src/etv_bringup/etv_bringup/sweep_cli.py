"""``etv-sweep SPEC.yaml``: a robustness campaign over parameter spread, seeds and cases.

Every case (a body drawn from the spec's distributions, a noise seed, an envelope case,
a strategy) runs on the pure cores, which the lockstep node suite equals bit for bit,
on Dask workers: a local cluster (one worker per core) or an existing one (--scheduler).
Writes to OUT (default sweeps/<spec name>):

  results.jsonl   every case's record as it arrives (what --resume continues from)
  results.csv     the table: one row per case, its varied values, figures and verdict
  summary.md      yield, quantiles, the worst cases with the etv-run line to rerun each
  plots/*.png     yield per case, figure distributions, score against each parameter
  cases/*.yaml    the worst cases as scenario files for etv-run (profile: a .csv beside)

Exit status: 0 every case ran (whether or not it met its targets), 1 some cases raised
an error (recorded in the table), 2 a bad spec or option, 130 interrupted (--resume
continues without redoing finished cases).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import textwrap
import time
from pathlib import Path

from etv_core.cli_exit import quiet_on_closed_pipe, stop_on_sigterm


def _case_list(library: dict) -> str:
    groups: dict = {}
    for name, case in library.items():
        groups.setdefault(case.group, []).append(name)
    return "\n".join(
        textwrap.fill(f"{g}: {'; '.join(n)}", 88, initial_indent="  ", subsequent_indent="    ")
        for g, n in groups.items()
    )


def build_parser() -> argparse.ArgumentParser:
    from etv_bringup import sweep_spec

    parser = argparse.ArgumentParser(
        prog="etv-sweep",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="cases a spec may name (the envelope benchmark's; a group name selects its "
        "cases, all selects every case):\n"
        + _case_list(sweep_spec.library())
        + "\n\n"
        + sweep_spec.__doc__
        + "\n"
        "example: etv-sweep dv-e5-spread --samples 20 --workers 2 --out sweeps/quick",
    )
    parser.add_argument(
        "spec", type=Path, help="campaign spec: a file, or a shipped spec's name (dv-e5-spread)"
    )
    parser.add_argument("--samples", type=int, help="bodies to draw (overrides the spec)")
    parser.add_argument("--seed", type=int, help="master seed of the draws (overrides the spec)")
    parser.add_argument(
        "--workers", type=int, help="local worker processes (default: one per core)"
    )
    parser.add_argument(
        "--scheduler", help="run on an existing Dask cluster, e.g. tcp://127.0.0.1:8786"
    )
    parser.add_argument("--out", type=Path, help="output directory (default sweeps/<spec name>)")
    parser.add_argument(
        "--resume", action="store_true", help="continue the campaign in OUT, skipping done cases"
    )
    parser.add_argument("--no-plots", action="store_true", help="do not write PNG figures")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


@quiet_on_closed_pipe
def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    opts = parser.parse_args(argv)
    if opts.samples is not None and opts.samples < 1:
        parser.error("--samples must be >= 1")
    if opts.seed is not None and opts.seed < 0:
        parser.error("--seed must be >= 0")
    if opts.workers is not None and opts.workers < 1:
        parser.error("--workers must be >= 1")
    if opts.workers is not None and opts.scheduler:
        parser.error("--workers is for the local cluster; an existing cluster has its own")
    stop_on_sigterm()
    from etv_bringup import sweep_engine as engine
    from etv_bringup.sweep_report import plots, summary, write_table
    from etv_bringup.sweep_spec import jobs, load_spec

    client = cluster = appender = None
    out = None
    try:
        spec = load_spec(opts.spec)
        changes = {"samples": opts.samples, "seed": opts.seed}
        spec = dataclasses.replace(spec, **{k: v for k, v in changes.items() if v is not None})
        out = opts.out or Path("sweeps") / opts.spec.stem
        done = engine.open_store(out, spec, opts.resume)
        pending = [j for j in jobs(spec) if j.index not in done]
        finished = sum(len(r) for r in done.values())
        print(
            f"etv-sweep: {spec.n_cases} cases ({spec.n_jobs} bodies x cases, "
            f"{len(spec.strategies)} strategies), {finished} already done, out {out}",
            file=sys.stderr,
        )
        t0 = time.monotonic()
        progress = engine.Progress(spec.n_cases, finished, not opts.quiet)
        if pending:
            client, cluster = engine.connect(opts.workers, opts.scheduler)
            appender = engine.Appender(out, progress)
            engine.execute(client, pending, appender)
            appender.close()
        wall = time.monotonic() - t0
    except KeyboardInterrupt:
        if appender is not None:
            appender.close()
        print(
            f"\netv-sweep: interrupted; finished cases are kept in {out}; "
            "rerun with --resume to continue",
            file=sys.stderr,
        )
        return 130
    except BrokenPipeError:
        raise  # quiet_on_closed_pipe
    except (ValueError, OSError, engine.CampaignError) as exc:
        print(f"etv-sweep: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if client is not None:
            try:
                engine.close(client, cluster)
            except Exception:  # a cluster that is going away anyway
                pass
    try:
        records = engine.read_results(out)
        write_table(records, out / "results.csv")
        (out / "summary.md").write_text(
            summary(spec, records, out, spec.n_cases, wall if pending else None)
        )
        written = [] if opts.no_plots else plots(spec, records, out / "plots")
        errors = sum(bool(r["error"]) for r in records)
        met = sum(r["meets_targets"] for r in records)
        print(
            f"{len(records)} cases: {met} meet every target ({met / max(len(records), 1):.0%}), "
            f"{errors} raised an error; {out / 'results.csv'}, {out / 'summary.md'}"
            + (f", {len(written)} plots in {out / 'plots'}" if written else "")
        )
    except KeyboardInterrupt:
        print(
            "\netv-sweep: interrupted while writing the report; --resume rewrites it",
            file=sys.stderr,
        )
        return 130
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
