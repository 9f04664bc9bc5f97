"""Design time of the PDC + NUIO synthesis (goal: under 1 s).

Prints the one-off import cost of cvxpy, the first design in this process (what a
node pays at start-up without a gains file) and the steady-state design time.
Run: .venv/bin/python benchmarks/bench_design.py
"""

from __future__ import annotations

import statistics
import time

GOAL_S = 1.0
REPEATS = 10


def main() -> int:
    t0 = time.perf_counter()
    import cvxpy  # noqa: F401  (the heavy import, timed on its own)

    t_import = time.perf_counter() - t0
    from etv_design.synthesis import design

    cases = [
        ("dv-e5 offset (defaults)", dict(params="dv-e5")),
        (
            "paper-table1 paper",
            dict(params="paper-table1", variant="paper", u_max=None, obs_radius=None),
        ),
    ]
    print(f"import cvxpy: {t_import * 1e3:.0f} ms (once per process)")
    ok = True
    for i, (name, kwargs) in enumerate(cases):
        t0 = time.perf_counter()
        d = design(**kwargs)
        first = time.perf_counter() - t0
        times, pdc, nuio = [], [], []
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            d = design(**kwargs)
            times.append(time.perf_counter() - t0)
            pdc.append(d.pdc.solve_time)
            nuio.append(d.nuio.solve_time)
        med = statistics.median(times)
        total_first = first + (t_import if i == 0 else 0.0)
        ok &= med < GOAL_S and total_first < GOAL_S
        print(
            f"{name}: first {first * 1e3:.0f} ms"
            + (f" ({total_first * 1e3:.0f} ms with the import)" if i == 0 else "")
            + f", then median {med * 1e3:.1f} ms / min {min(times) * 1e3:.1f} ms over "
            f"{REPEATS} (PDC {statistics.median(pdc) * 1e3:.1f} ms, "
            f"NUIO {statistics.median(nuio) * 1e3:.1f} ms)"
        )
    print(f"goal PDC + NUIO < {GOAL_S:g} s: {'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
