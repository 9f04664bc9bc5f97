"""Bring-up, scenarios, closed loop on the cores, metrics, plots, report and the user CLIs.

Modules:

* ``bag_cli``: etv-bag: inspect, score, plot, export and compare recorded runs.
* ``demo``: etv-demo (make demo): the paper's closed-loop scenario, recorded and summarised.
* ``loop_figures``: The closed-loop figures issue 4 asks for, from per-tick signals (pure numpy).
* ``metrics``: Closed-loop performance figures from recorded signals (pure numpy; no ROS).
* ``pid_tuning``: The PID's omega sweep on the physical plant core (docs/BASELINES.md).
* ``plots``: PNG figures of a run (after the paper's figures 3-8, and the observer error) and
  overlays.
* ``preflight``: Pre-flight check of a scenario's node parameters, before anything starts.
* ``report``: etv-report: the paper reproduction report, generated from recorded bags.
* ``run``: etv-run: bring up the suite for a scenario, record it, stop cleanly, summarise.
* ``scenario``: Scenario files: what etv-run brings up, as parameters of each node.
* ``simulate``: The closed loop on the pure cores, without ROS: the same tick order as lockstep.
* ``summary``: The end-of-run summary: metrics of a bag next to the physical floor, and plots.
"""

__all__ = [
    "bag_cli",
    "demo",
    "loop_figures",
    "metrics",
    "pid_tuning",
    "plots",
    "preflight",
    "report",
    "run",
    "scenario",
    "simulate",
    "summary",
]

from etv_core.cli_exit import lazy_main

# the console scripts (pyproject.toml, setup.py): each imports its module when it runs
bag_main = lazy_main("etv_bringup.bag_cli:main")
identify_main = lazy_main("etv_bringup.identify_cli:main")
run_main = lazy_main("etv_bringup.run:main")
demo_main = lazy_main("etv_bringup.demo:main")
report_main = lazy_main("etv_bringup.report:main")
sweep_main = lazy_main("etv_bringup.sweep_cli:main")
