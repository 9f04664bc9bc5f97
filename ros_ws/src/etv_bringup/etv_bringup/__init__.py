"""Bring-up, scenarios, closed loop on the cores, metrics, plots, report and the user CLIs.

Modules:

* ``bag_cli``: etv-bag: inspect, score, plot, export and compare recorded runs.
* ``demo``: etv-demo (make demo): the paper's closed-loop scenario, recorded and summarised.
* ``envelope``: The throttle's operating envelope as a library of reference cases, and their
  figures.
* ``group``: Several suite nodes in one process, one executor: the far side of etv-run --processes
  two.
* ``identify``: Identification of a throttle body from its voltage and measured angle (pure
  numpy/scipy).
* ``identify_bag``: The signals of a recorded bag that identification uses, on one uniform time
  axis.
* ``identify_cli``: etv-identify: a throttle body's parameter set from a recorded bag
  (docs/IDENTIFY.md).
* ``identify_sim``: The identify scenario on the pure cores with any body as the plant (benchmarks,
  tests).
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
* ``sweep``: One campaign job on the pure cores, and the figures and verdict of each of its cases.
* ``sweep_cli``: etv-sweep SPEC.yaml: a robustness campaign over parameter spread, seeds and cases.
* ``sweep_engine``: The campaign engine: jobs on Dask workers, results appended to a file as they
  arrive.
* ``sweep_report``: What a finished campaign writes: the table, the markdown summary, the plots,
  and a scenario file for each worst case so that etv-run reruns it.
* ``sweep_spec``: Campaign specs for etv-sweep: what to vary, over which cases and strategies.
* ``verdict``: Whether a recorded run ended healthy, and the exit status that says so.
"""

__all__ = [
    "bag_cli",
    "demo",
    "envelope",
    "group",
    "identify",
    "identify_bag",
    "identify_cli",
    "identify_sim",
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
    "sweep",
    "sweep_cli",
    "sweep_engine",
    "sweep_report",
    "sweep_spec",
    "verdict",
]

from etv_core.cli_exit import lazy_main

# the console scripts (pyproject.toml, setup.py): each imports its module when it runs
bag_main = lazy_main("etv_bringup.bag_cli:main")
identify_main = lazy_main("etv_bringup.identify_cli:main")
run_main = lazy_main("etv_bringup.run:main")
demo_main = lazy_main("etv_bringup.demo:main")
report_main = lazy_main("etv_bringup.report:main")
sweep_main = lazy_main("etv_bringup.sweep_cli:main")
