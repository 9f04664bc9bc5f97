"""``etv-run``: bring up the suite for a scenario, record it, stop cleanly, summarise.

Modes: ``lockstep`` (simulated time on ``/clock``; deterministic, as fast as the
CPU allows) and ``realtime`` (wall clock, every node on its own timer).
Layouts: ``--processes one`` (every node in this process, one executor),
``--processes two`` (plant, recorder and the clock here; reference, observer and
controller together in a second process) and ``--processes many`` (each node its own
process, started from its entry point with a generated ``--params-file``, as a user
would).

Exit status: 0 only for a run that ended healthy; otherwise the sum of 4 (a
fault latched), 8 (the controller fell back), 16 (the plant's watchdog tripped),
32 (samples lost) and 64 (commands from a foreign publisher rejected); 1: no
metrics, 2: the run could not be done, 130: interrupted. The summary's
``health:`` line says which (:mod:`etv_bringup.verdict`).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from etv_bag.live import DEFAULT_ADDRESS
from etv_bringup.scenario import Scenario, describe_scenarios, load_scenario
from etv_core import contract
from etv_core.cli_exit import quiet_on_closed_pipe, stop_on_sigterm
from etv_core.text import plain
from etv_ros import start_gate
from etv_ros.env import prepare_ros_env

ENTRY_POINTS = {
    "etv_plant": "etv-plant",
    "etv_reference": "etv-reference",
    "etv_observer": "etv-observer",
    "etv_controller": "etv-controller",
}
_OUTPUT = {
    "reference": "/etv/reference",
    "observer": "/etv/estimate/angle",
    "controller": "/etv/voltage",
}
START_TIMEOUT = 30.0  # [s] for discovery of every node
MANY_AHEAD = 2
"""Ticks the clock master of ``--processes many`` keeps published beyond the last answered
(:class:`etv_ros.clock_master.ClockMaster`): the plant's next tick waits for the command
only, not for the command's trip through the master's process too."""
STALL_TIMEOUT = 10.0  # [s] a lockstep tick that takes longer aborts the run
SPIN_SLICE = 0.25  # [s] the lockstep drive loop checks progress and the processes this often
PAUSE_SPIN = 0.001  # [s] the executor's turn at each pause of an inline lockstep (1 % of a slice)
MAX_DURATION = 3600.0  # [s] simulated; about 3.6 GB of bag at 1 kHz
BYTES_PER_MESSAGE = 62  # measured: a 3 s realtime bag held 33962 messages in 2.10 MB
GUARD_SETTLE = 0.2  # [s] discovery window before tick 0 for another run's publishers
GUARD_PERIOD = 0.1  # [s] the domain is checked for foreign publishers this often
START_LEAD = 0.1  # [s] realtime, two and many: tick 0 this long after the go (every process has it)
REALTIME_SWITCH_INTERVAL = 0.0002
"""[s] Python's GIL switch interval during a realtime run in this process (default 5 ms):
how long the nodes' timer waits at most for the recorder's thread, which holds the GIL
for 0.3-0.5 ms each poll (a third of the plant's lateness in ``--processes two``)."""


class RunError(RuntimeError):
    """The run could not be completed (a node died, discovery or a tick timed out)."""


@dataclass
class RunResult:
    """What a run did."""

    bag: Path
    mode: str
    processes: str
    ticks: int
    sim_time: float
    wall_time: float
    recorded: dict = field(default_factory=dict)
    cpu_time: float | None = None
    """CPU seconds of this process (every thread) over the run; None for ``two``, ``many``."""

    @property
    def speed(self) -> float:
        """Simulated seconds per wall second."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("nan")


def _designed_gains(scenario: Scenario, out: Path) -> Path | None:
    """Design the gains once for the run (when the scenario asks) and write them."""
    if "controller" not in scenario.nodes and "observer" not in scenario.nodes:
        return None
    given = scenario.sections.get("controller", {}).get("gains_file") or scenario.sections.get(
        "observer", {}
    ).get("gains_file")
    if given:
        return Path(given)
    from etv_core.gains_format import save_gains
    from etv_design.synthesis import loop_gains

    path = out / "gains.yaml"
    save_gains(path, loop_gains(scenario.params, **scenario.design))
    return path


CONTROLLERS = ("ts-pdc", "switched-uio", "pid")
"""``--controller`` choices: the T-S PDC with the NUIO (the paper's method) and the baselines."""


def with_controller(scenario: Scenario, controller: str) -> Scenario:
    """``scenario`` with the controller and observer ``strategy`` parameters of ``controller``
    (one of :data:`CONTROLLERS`; ``ts-pdc`` is the controller strategy ``tracking``)."""
    from etv_controller.strategies import CLI_NAMES, OBSERVER_FOR

    if controller not in CLI_NAMES:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    strategy = CLI_NAMES[controller]
    sections = dict(scenario.sections)
    sections["controller"] = {**sections.get("controller", {}), "strategy": strategy}
    sections["observer"] = {**sections.get("observer", {}), "strategy": OBSERVER_FOR[strategy]}
    return dataclasses.replace(scenario, sections=sections)


def bag_custom_data(scenario: Scenario, mode: str) -> dict:
    """What the bag records about the run (``custom_data`` in metadata.yaml); a lockstep
    bag's times are simulated, so the wall-clock start of the run is recorded here."""
    plant = scenario.node_parameters()["etv_plant"]
    wall = time.time_ns()
    data = {
        "wall_clock_start": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(wall // 10**9))
        + f".{wall % 10**9:09d}Z",
        "wall_clock_start_ns": str(wall),
        "scenario": scenario.name,
        "params": scenario.params,
        "seed": str(scenario.seed),
        "mode": mode,
        "loop_rate_hz": str(float(scenario.rate_hz)),
        "plant_params": json.dumps(dataclasses.asdict(scenario.plant_params())),
    }
    if "controller" in scenario.nodes:
        data["controller"] = str(
            scenario.sections.get("controller", {}).get("strategy", "tracking")
        )
    from etv_plant.plant import Disturbances

    direction = plant.get("disturbance.d_direction", Disturbances().d_direction)
    data["d_direction"] = ",".join(str(float(v)) for v in direction)  # D of d(t), for plots
    if scenario.perturbation_time is not None:
        data["perturbation_time"] = str(scenario.perturbation_time)
    return data


def node_parameters(scenario: Scenario, gains: Path | None) -> dict[str, dict]:
    params = scenario.node_parameters()
    for node in ("etv_observer", "etv_controller"):
        if node in params and gains is not None:
            params[node].setdefault("gains_file", str(gains))
        if node in params:
            params[node].setdefault("params", scenario.params)  # what the baselines design for
    return params


def _to_ros_params(values: dict) -> list:
    from rclpy.parameter import Parameter

    return [Parameter(k, value=list(v) if isinstance(v, tuple) else v) for k, v in values.items()]


def _node_classes():
    from etv_plant.node import PlantNode
    from etv_reference.node import ReferenceNode

    classes = {"etv_plant": PlantNode, "etv_reference": ReferenceNode}
    try:
        from etv_controller.node import ControllerNode
        from etv_observer.node import ObserverNode

        classes.update(etv_observer=ObserverNode, etv_controller=ControllerNode)
    except ImportError:
        pass
    return classes


class _Progress:
    """Prints simulated time and speed about once a second (to stderr), the speed from
    tick 0 (start-up and the start barrier before it count in neither)."""

    def __init__(self, total: float, enabled: bool):
        self.total, self.enabled = total, enabled
        self.t0 = time.monotonic()
        self.last = self.t0

    def start(self, t0: float) -> None:
        """Tick 0 is (or was) at ``t0`` (``time.monotonic()``)."""
        self.t0 = self.last = t0

    def __call__(self, sim: float, force: bool = False) -> None:
        now = time.monotonic()
        if sim <= 0.0:  # not started: the clock starts at tick 0
            self.start(now)
            return
        if not self.enabled or (now - self.last < 1.0 and not force):
            return
        self.last = now
        wall = now - self.t0
        tty = sys.stderr.isatty()  # redraw one line on a terminal, else one per report
        print(
            f"{chr(13) if tty else ''}  {sim:6.2f} / {self.total:.2f} s simulated, "
            f"{sim / wall if wall > 0 else 0.0:5.2f} x real time",
            end="" if tty else "\n",
            file=sys.stderr,
            flush=True,
        )
        if force and tty:
            print(file=sys.stderr)


class _DomainGuard:
    """Stops the run once a contract topic has a publisher that is not this run's, or
    once another process sent a message on a topic this one publishes (the
    :class:`etv_ros.local_bus.LocalBus` dropped it: it may come and go before the graph
    shows its publisher)."""

    def __init__(self, node, scenario: Scenario, domain_id: int, recorder=None):
        from etv_ros.local_bus import LocalBus

        produced = _produced_topics(scenario)
        self._node, self._domain, self._recorder = node, domain_id, recorder
        self._bus = LocalBus.of(node.context)
        self._own = {t: int(t in produced) for t in contract.DATA_TOPICS + contract.SAFETY_TOPICS}
        self._next = 0.0

    def settle(self, executor) -> None:
        """Before tick 0: give another run's endpoints time to be discovered, then check."""
        end = time.monotonic() + GUARD_SETTLE
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        self(force=True)

    def __call__(self, force: bool = False) -> None:
        from etv_ros.domains import foreign_publishers

        if self._recorder is not None and self._recorder.write_error:
            raise RunError(self._recorder.write_error)  # disk full: the bag cannot grow
        now = time.monotonic()
        if not force and now < self._next:
            return
        self._next = now + GUARD_PERIOD
        found = foreign_publishers(self._node, self._own) or _foreign_messages(self._bus)
        if found:
            raise RunError(
                f"ROS_DOMAIN_ID {self._domain} is not this run's alone: {found[0]}; "
                "stop the other run, or use --isolate or another --domain-id"
            )


def _wait_matched(executor, nodes, deadline: float) -> None:
    """Spin until every publisher of the in-process nodes is matched to all its readers."""
    wanted: dict = {}
    for node in nodes:
        for sub in node.subscriptions:
            wanted[sub.topic_name] = wanted.get(sub.topic_name, 0) + 1
    while True:
        pending = [
            (node.get_name(), pub.topic_name)
            for node in nodes
            for pub in node.publishers
            if pub.get_subscription_count() < wanted.get(pub.topic_name, 0)
        ]
        if not pending:
            return
        if time.monotonic() > deadline:
            raise RunError(f"discovery timed out: {pending[:3]} not matched")
        executor.spin_once(timeout_sec=0.01)


def run_in_process(
    scenario: Scenario,
    out: Path,
    lockstep: bool,
    domain_id: int,
    gains: Path | None,
    progress: bool = True,
    namespace: str = "/",
    live: tuple[str, int] | None = None,
    remote: tuple[str, ...] = (),
    reads: dict[str, tuple[str, ...]] | None = None,
) -> RunResult:
    """All nodes in one process and one executor; the nodes named in ``remote`` (``--processes
    two``: :data:`TWO_REMOTE`) in a second process (:mod:`etv_bringup.group`); ``live``:
    serve Foxglove on (host, port). ``reads``: the topics each node subscribes (from
    :func:`etv_bringup.preflight.check_nodes`), needed with ``remote``: every node then
    waits for its readers and the common start (:mod:`etv_ros.start_gate`)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.task import Future

    from etv_bag.recorder_node import LOCKSTEP_POLL_PERIOD, POLL_PERIOD, Recorder
    from etv_ros.clock_master import ClockMaster
    from etv_ros.entry import make_executor, settle_heap
    from etv_ros.local_bus import LocalBus

    ctx = Context()
    _init(ctx, domain_id, namespace_args(namespace, lockstep))
    nodes, far = [], []
    executor = master = None
    try:
        bus = LocalBus.install(ctx)  # None: this process's readers match its writers (DDS)
        if bus is not None:
            print("etv-run: nodes in this process talk without DDS (local bus)", file=sys.stderr)
        classes = _node_classes()
        params = node_parameters(scenario, gains)
        gated = any(n in remote for n in params)
        dispatch = None  # realtime, this process alone: its shared timer starts with the run
        if bus is not None and not lockstep and not gated:
            from etv_ros.timer_dispatch import TimerDispatch

            dispatch = TimerDispatch.of(ctx, 1.0 / scenario.rate_hz)
            dispatch.hold_start()
        far_reads: Counter = Counter()  # topic -> readers in the far process
        far_waits: list[str] = []  # what this process's nodes and clock master read from there
        if gated:
            if reads is None:
                raise ValueError("run_in_process with remote nodes needs reads")
            far_reads = _readers(reads, remote)
            answer = _answer_topic(scenario)
            recorded = list(recorded_topics(lockstep))  # what the recorder reads from far nodes
            here = [n for n in params if n not in remote]
            far_waits = sorted(set(_readers(reads, here)) | ({answer} if lockstep else set()))
            params = {
                n: {
                    **v,
                    start_gate.PARAMETER: start_readers(reads, remote, lockstep, answer, recorded)
                    if n in remote
                    else start_readers(reads, here, lockstep, None, []),
                }
                for n, v in params.items()
            }
        far = (
            [
                _start_group(
                    [n for n in params if n in remote],  # the observer before the controller
                    params,
                    out,
                    lockstep,
                    domain_id,
                    namespace,
                    far_waits,
                )
            ]
            if gated
            else []
        )
        for name, values in params.items():
            if name in remote:
                continue
            if name not in classes:
                raise RunError(f"node {name} is not available in this installation")
            nodes.append(
                classes[name](
                    context=ctx, lockstep=lockstep, parameter_overrides=_to_ros_params(values)
                )
            )
        recorder = Recorder(  # in no executor: it polls on its own thread
            str(out),
            context=ctx,
            topics=recorded_topics(lockstep),
            use_sim_time=lockstep,
            custom_data=bag_custom_data(scenario, "lockstep" if lockstep else "realtime"),
            live=_live_bridge(live, recorded_topics(lockstep)),
            polling=True,
            poll_period=LOCKSTEP_POLL_PERIOD if lockstep else POLL_PERIOD,
        )
        executor = make_executor(ctx)
        for node in nodes:
            executor.add_node(node)
        if lockstep:
            master = ClockMaster(
                scenario.ticks,
                1.0 / scenario.rate_hz,
                context=ctx,
                answer_topic=_answer_topic(scenario),
            )
            executor.add_node(master)
        local_pubs = [p for n in nodes + ([master] if master else []) for p in n.publishers]
        if bus is not None:  # to this process's subscribers without DDS
            waited = resolved_waited(recorder, far_reads) if gated else None
            for pub in local_pubs:
                bus.attach(pub, defer=waited is not None and pub.topic_name not in waited)
        # this process's publishers go to the bag straight from publish(), no DDS reader
        recorder.tap(local_pubs, shared=bus is not None)
        nodes.append(recorder)
        recorder.start()
        go = start_gate.StartSignal(recorder) if gated else None
        show = _Progress(scenario.duration, progress)
        deadline = time.monotonic() + START_TIMEOUT
        alive = (lambda: _check_alive(far)) if far else (lambda: None)
        if master is not None:
            if bus is None:  # on the bus, nothing here needs matching
                _wait_matched(executor, nodes + [master], deadline)
            if far:
                _wait_remote(
                    executor,
                    nodes + [master],
                    master,
                    recorder,
                    scenario,
                    far_reads,
                    deadline,
                    far,
                )
                _wait_reported(executor, go, len(params), deadline, far)
            guard = _DomainGuard(master, scenario, domain_id, recorder)
            guard.settle(executor)
            settle_heap()
            t0, cpu0 = time.monotonic(), time.process_time()
            ticks = _drive_lockstep(
                executor, master, show, alive, guard=guard, explain=lambda: _intruders(nodes)
            )
        else:
            # before the first spin: ungated without a bus the nodes' timers fire from then
            # on, and a collection over the start-up heap (24 ms idle, up to 120 ms at load)
            # would stall every one of them
            settle_heap()
            if bus is None:
                _wait_matched(executor, nodes, deadline)
            if far:
                _wait_remote(executor, nodes, None, recorder, scenario, far_reads, deadline, far)
                _wait_reported(executor, go, len(params), deadline, far)
            guard = _DomainGuard(recorder, scenario, domain_id, recorder)
            guard.settle(executor)
            t0, cpu0 = time.monotonic(), time.process_time()
            if dispatch is not None:  # tick 0 a period from now: the run's ticks, no more
                dispatch.start()
            if go is not None:  # every node's tick 0 at once, START_LEAD from now
                go.go(START_LEAD)
                t0 += START_LEAD
            show.start(t0)
            end, never = t0 + scenario.duration, Future()
            switch = sys.getswitchinterval()
            sys.setswitchinterval(REALTIME_SWITCH_INTERVAL)  # the recorder's thread yields sooner
            try:
                while (left := end - time.monotonic()) > 0:
                    executor.spin_until_future_complete(never, timeout_sec=min(SPIN_SLICE, left))
                    alive()
                    guard()
                    show(time.monotonic() - t0)
            finally:
                sys.setswitchinterval(switch)
            ticks = None
        wall, cpu = time.monotonic() - t0, time.process_time() - cpu0
        cpu_used: float | None = None if far else cpu  # this process's alone would mislead
        published = _published_counts(nodes)
        if master is not None:
            published[contract.CLOCK_TOPIC] = master.published
        if lockstep and far:  # the far nodes answered every tick too
            published.update({t: ticks for t in _produced_topics(scenario)})
        if far and not lockstep:
            _stop(far)  # nothing more from there; what they sent is waiting for the recorder
        _drain(executor, recorder, published)
        _stop(far)
        show(scenario.duration if lockstep else wall, force=True)
        recorder.close()
        return RunResult(
            out,
            "lockstep" if lockstep else "realtime",
            "two" if far else "one",
            ticks if ticks is not None else nodes[0].loop.tick,
            scenario.duration if lockstep else wall,
            wall,
            dict(recorder.counts),
            cpu_used,
        )
    finally:
        _stop(far)
        if executor is not None:
            executor.shutdown()
        for node in nodes + ([master] if master is not None else []):
            node.destroy_node()  # the clock master too: it is not in nodes
        rclpy.try_shutdown(context=ctx)


TWO_REMOTE = ("etv_reference", "etv_observer", "etv_controller")
"""``--processes two``: these nodes run in the second process; plant, recorder and the clock
master in this one. A lockstep tick crosses the process boundary twice (the clock, the
angle, the two sensors and the power-stage status out; the command and the power-stage
request back: 7 messages the loop waits for); the reference and the estimates go to the
recorder after the command (:func:`resolved_waited`), and the plant's truth is recorded
where it is published."""


def resolved_waited(node, reads) -> set[str]:
    """The resolved names (``node``'s namespace and remapping) of the topics nodes in
    another process wait for: those in ``reads`` (contract names) and ``/clock``. The
    :class:`etv_ros.local_bus.LocalBus` sends the others to DDS after the chain."""
    names = {node.resolve_topic_name(contract.relative(t)) for t in reads}
    return names | {node.resolve_topic_name(contract.CLOCK_TOPIC)}


def _start_group(names, params, out: Path, lockstep: bool, domain_id: int, namespace: str, waited):
    """Start ``names`` in one child process with their parameter files in ``out/params``;
    ``waited``: the contract topics this process's nodes read from there."""
    param_dir = out / "params"
    param_dir.mkdir(parents=True, exist_ok=True)
    for name in names:
        clean = {k: list(v) if isinstance(v, tuple) else v for k, v in params[name].items()}
        (param_dir / f"{name}.yaml").write_text(yaml.safe_dump({name: {"ros__parameters": clean}}))
    cmd = [sys.executable, "-m", "etv_bringup.group", "--params", str(param_dir), "--nodes"]
    cmd += list(names) + ["--domain-id", str(domain_id), "--namespace", namespace]
    cmd += ["--lockstep"] if lockstep else []
    cmd += ["--waited", *waited] if waited else []
    return subprocess.Popen(cmd, env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)))


def _readers(reads: dict[str, tuple[str, ...]], names) -> Counter:
    """Readers per topic among the nodes named in ``names`` (``reads``: node -> topics)."""
    return Counter(t for n, topics in reads.items() if n in names for t in topics)


def start_readers(reads, here, lockstep: bool, answer: str | None, recorded) -> str:
    """The ``start_readers`` (:mod:`etv_ros.start_gate`) of the nodes in a process with the
    nodes ``here``: the readers in other processes of every topic: the other nodes'
    (``reads``), the clock master's of ``answer`` (lockstep; None: the master is here) and
    the recorder's of the topics in ``recorded`` (empty: the recorder is here). Readers in
    the same process are left out: they match at once, or not at all on a
    :class:`etv_ros.local_bus.LocalBus`."""
    counts = _readers(reads, [n for n in reads if n not in here])
    if lockstep and answer is not None:
        counts[answer] += 1
    counts.update(recorded)
    return start_gate.format_readers({contract.relative(t): n for t, n in counts.items()})


def _wait_reported(executor, go, nodes: int, deadline: float, procs) -> None:
    """Spin until ``nodes`` nodes have reported their publishers matched and are ready for
    the go (:meth:`etv_ros.start_gate.StartSignal.ready`)."""
    while not go.ready(nodes):
        _check_alive(procs)
        if time.monotonic() > deadline:
            raise RunError(
                f"discovery timed out: {go.reported()} of {nodes} nodes have their readers matched"
                " (and every one must acknowledge the start signal)"
            )
        executor.spin_once(timeout_sec=0.02)


def _wait_remote(executor, local_nodes, master, recorder, scenario, reads, deadline, procs):
    """Spin until the far process's nodes are up: the recorder matched to every producer,
    each topic they read (``reads``: topic -> readers there) has a reader per far node, and
    (lockstep) /clock its subscription in every process."""
    from etv_ros.local_bus import LocalBus

    local = Counter(sub.topic_name for node in local_nodes for sub in node.subscriptions)
    produced = _produced_topics(scenario)

    def ready() -> bool:
        # /clock: this process's dispatch (not matched on a bus), the recorder's own (none if
        # tapped), one per far process
        here = 0 if LocalBus.of(recorder.context) is not None else 1
        own = 0 if contract.CLOCK_TOPIC in recorder.tapped else 1
        if master is not None and master.clock_subscribers() < here + own + len(procs):
            return False
        if any(recorder.matched().get(t, 0) < 1 for t in produced):
            return False
        return all(
            recorder.count_subscribers(contract.relative(t))
            >= n + local[recorder.resolve_topic_name(contract.relative(t))]
            for t, n in reads.items()
        )

    while not ready():
        _check_alive(procs)
        if time.monotonic() > deadline:
            raise RunError("discovery timed out: the second process's nodes did not come up")
        executor.spin_once(timeout_sec=0.05)


def _live_bridge(live: tuple[str, int] | None, topics: dict[str, str]):
    """The Foxglove live view on ``live`` = (host, port), or None."""
    if live is None:
        return None
    from etv_bag.live import LiveBridge

    bridge = LiveBridge(topics, *live)
    print(f"etv-run: Foxglove live view on {bridge.url}", file=sys.stderr)
    return bridge


def recorded_topics(lockstep: bool) -> dict[str, str]:
    """Topic -> type the recorder records: every contract topic, and ``/clock`` in lockstep
    (the simulated time the data is stamped with, for tools that replay the bag)."""

    return {**contract.TOPIC_TYPES, **({contract.CLOCK_TOPIC: contract.CLOCK} if lockstep else {})}


def namespace_args(namespace: str, lockstep: bool) -> list[str]:
    """ROS remapping arguments that move a loop into ``namespace``: every node's
    namespace, and in lockstep its ``/clock`` too (each lockstep loop has its own)."""
    if namespace == "/":
        return []
    args = ["-r", f"__ns:={namespace}"]
    return args + (["-r", f"/clock:={namespace}/clock"] if lockstep else [])


def _init(ctx, domain_id: int, ros_args: tuple[str, ...] | list[str] = ()) -> None:
    """Init a private context (``ros_args`` apply to every node in it); Ctrl-C raises
    KeyboardInterrupt (rclpy's handler would only shut the context down and leave the
    run loop spinning)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    args = ["etv-run", "--ros-args", *ros_args] if ros_args else None
    rclpy.init(
        args=args,
        context=ctx,
        domain_id=domain_id,
        signal_handler_options=SignalHandlerOptions.NO,
    )


def _foreign_messages(bus) -> list[str]:
    """What other processes sent on topics this process publishes (dropped on ``bus``)."""
    if bus is None or not bus.foreign:
        return []
    topics = ", ".join(f"{n} on {t}" for t, n in sorted(bus.foreign.items()))
    return [f"another process sent messages on this run's topics ({topics})"]


def _intruders(nodes) -> str:
    """Why an in-process lockstep run may have stalled: messages another process sent on
    this run's topics, commands the plant rejected."""
    from etv_ros.local_bus import LocalBus

    found = _foreign_messages(LocalBus.of(nodes[0].context)) if nodes else []
    if found:
        return f": {found[0]} (another run on this domain? use --isolate)"
    for node in nodes:
        for authority in getattr(node, "authority", {}).values():
            if authority.intruders:
                return (
                    f": the plant rejected {authority.rejected} messages on {authority.topic} "
                    f"while {', '.join(authority.intruders)} published there too (another run "
                    "on this domain? use --isolate)"
                )
    return ""


def _drive_lockstep(
    executor, master, show, check=lambda: None, guard=lambda: None, explain=lambda: ""
) -> int:
    """Start the clock and spin until every tick is answered; ``check`` runs while a tick
    is pending (e.g. that the node processes are alive), ``guard`` on every spin (it
    rate-limits itself), ``explain`` adds the likely cause to a stall. Returns the ticks
    answered."""
    from rclpy.task import Future

    master.start()
    last, last_change = -1, time.monotonic()
    while not master.done:  # callbacks run in rclpy's C++ loop; back here every SPIN_SLICE
        if master.paused:  # the ticks ran inline (etv_ros.local_bus) for a slice: let the
            # executor serve what else came (other processes' messages, parameter requests)
            executor.spin_until_future_complete(Future(), timeout_sec=PAUSE_SPIN)
            master.resume()
        else:
            executor.spin_until_future_complete(master.yielded, timeout_sec=SPIN_SLICE)
        guard()
        if master.answered != last:
            last, last_change = master.answered, time.monotonic()
        else:
            check()
            if time.monotonic() - last_change > STALL_TIMEOUT:
                raise RunError(f"lockstep stalled at tick {master.answered}{explain()}")
        show(master.sim_time)
    return master.answered


def _answer_topic(scenario: Scenario) -> str:

    return contract.VOLTAGE if "controller" in scenario.nodes else contract.ANGLE


def _published_counts(nodes) -> dict:
    """Messages each in-process node published per data topic (one per tick)."""
    out = {}
    for node in nodes:
        loop = getattr(node, "loop", None) or getattr(node, "_loop", None)
        if loop is None:
            continue
        for pub in node.publishers:
            if pub.topic_name.startswith("/etv/"):
                out[pub.topic_name] = loop.tick
    return out


def _drain(executor, recorder, published: dict, timeout: float = 10.0) -> None:
    """Spin until the recorder has every message that was published."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(recorder.counts.get(t, 0) >= n for t, n in published.items()):
            return
        executor.spin_once(timeout_sec=0.01)


def _entry(command: str) -> str:
    local = Path(sys.executable).parent / command
    return str(local) if local.exists() else command


def run_processes(
    scenario: Scenario,
    out: Path,
    lockstep: bool,
    domain_id: int,
    gains: Path | None,
    progress: bool = True,
    namespace: str = "/",
    live: tuple[str, int] | None = None,
    reads: dict[str, tuple[str, ...]] | None = None,
) -> RunResult:
    """Each node its own process; this process runs the clock master (lockstep); the
    recorder process serves Foxglove on ``live`` = (host, port). ``reads``: the topics each
    node subscribes (:func:`etv_bringup.preflight.check_nodes`): every node waits for its
    readers and the common start (:mod:`etv_ros.start_gate`)."""
    import rclpy
    from rclpy.context import Context

    from etv_ros.clock_master import ClockMaster
    from etv_ros.entry import make_executor

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    param_dir = out / "params"
    param_dir.mkdir(parents=True, exist_ok=True)
    procs: list[subprocess.Popen] = []
    ctx = Context()
    _init(ctx, domain_id, namespace_args(namespace, lockstep))
    master = None
    executor = make_executor(ctx)
    try:
        mode = ["-p", f"lockstep:={'true' if lockstep else 'false'}"]
        if reads is None:
            raise ValueError("run_processes needs reads")
        answer, recorded = _answer_topic(scenario), list(recorded_topics(lockstep))
        n_nodes = len(reads)
        for name, values in node_parameters(scenario, gains).items():
            path = param_dir / f"{name}.yaml"
            clean = {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}
            clean[start_gate.PARAMETER] = start_readers(reads, [name], lockstep, answer, recorded)
            path.write_text(yaml.safe_dump({name: {"ros__parameters": clean}}))
            procs.append(
                subprocess.Popen(
                    [_entry(ENTRY_POINTS[name]), "--ros-args", "--params-file", str(path)]
                    + mode
                    + namespace_args(namespace, lockstep),
                    env=env,
                )
            )
        rec_cmd = [_entry("etv-record"), "--out", str(out)]
        for key, value in bag_custom_data(scenario, "lockstep" if lockstep else "realtime").items():
            rec_cmd += ["--custom-data", f"{key}={value}"]
        if lockstep:
            rec_cmd += ["--use-sim-time", "--clock"]
        if live is not None:
            from etv_bag.live import format_address

            rec_cmd += ["--foxglove", format_address(*live)]
        if namespace != "/":
            rec_cmd += ["--ros-args", *namespace_args(namespace, lockstep)]
        recorder = subprocess.Popen(rec_cmd, env=env)
        procs.append(recorder)
        show = _Progress(scenario.duration, progress)
        deadline = time.monotonic() + START_TIMEOUT
        if lockstep:
            master = ClockMaster(
                scenario.ticks,
                1.0 / scenario.rate_hz,
                context=ctx,
                answer_topic=_answer_topic(scenario),
                ahead=MANY_AHEAD,
            )
            executor.add_node(master)
            go = start_gate.StartSignal(master)
            # one /clock subscription per process (etv_ros.clock_dispatch; the recorder's own)
            matched = _RecorderMatched(master, [*_produced_topics(scenario), contract.CLOCK_TOPIC])
            readers = _readers(reads, reads)  # + recorder, master
            readers.update({t: 1 for t in readers})
            readers[_answer_topic(scenario)] += 1
            while (
                master.clock_subscribers() < n_nodes + 1
                or go.reported() < n_nodes  # every node's publishers matched to their readers
                or not matched.all
                or any(
                    master.count_subscribers(contract.relative(t)) < n for t, n in readers.items()
                )
            ):
                _check_alive(procs)
                if time.monotonic() > deadline:
                    raise RunError(
                        "discovery timed out: not every node came up "
                        f"(recorder unmatched on {matched.missing}; {go.reported()} of "
                        f"{n_nodes} nodes matched to their readers)"
                    )
                executor.spin_once(timeout_sec=0.05)
            guard = _DomainGuard(master, scenario, domain_id)
            guard(force=True)
            t0 = time.monotonic()
            ticks = _drive_lockstep(
                executor, master, show, lambda: _check_alive(procs), guard=guard
            )
        else:
            watcher = rclpy.create_node("etv_run_watch", context=ctx)
            executor.add_node(watcher)
            go = start_gate.StartSignal(watcher)
            # every publisher up, and the recorder matched with every one it records
            matched = _RecorderMatched(watcher, _produced_topics(scenario))
            wanted = [contract.ANGLE] + [_OUTPUT[n] for n in scenario.nodes if n in _OUTPUT]
            wanted = [contract.relative(t) for t in wanted]
            while (
                not matched.all
                or not go.ready(n_nodes)  # every node's publishers matched, the go's reader too
                or not all(watcher.count_publishers(t) >= 1 for t in wanted)
            ):
                _check_alive(procs)
                if time.monotonic() > deadline:
                    raise RunError(
                        "discovery timed out: not every node came up "
                        f"(recorder unmatched on {matched.missing}; {go.reported()} of "
                        f"{n_nodes} nodes matched to their readers)"
                    )
                executor.spin_once(timeout_sec=0.05)
            guard = _DomainGuard(watcher, scenario, domain_id)
            guard(force=True)
            go.go(START_LEAD)  # every node's tick 0 at once
            t0 = time.monotonic() + START_LEAD
            show.start(t0)
            while time.monotonic() - t0 < scenario.duration:
                _check_alive(procs)
                guard()
                executor.spin_once(timeout_sec=0.05)
                show(time.monotonic() - t0)
            ticks = int(scenario.duration * scenario.rate_hz)
        wall = time.monotonic() - t0
        show(scenario.duration if lockstep else wall, force=True)
        if lockstep:
            _wait_recorded(out, ticks, scenario)
    finally:
        _stop(procs[:-1])  # the nodes first: nothing more is published
        _stop(procs[-1:])  # then the recorder, which finalises the bag
        executor.shutdown()
        if master is not None:
            master.destroy_node()
        rclpy.try_shutdown(context=ctx)
    from etv_bag.bag_reader import message_counts

    return RunResult(
        out,
        "lockstep" if lockstep else "realtime",
        "many",
        ticks,
        scenario.duration if lockstep else wall,
        wall,
        message_counts(out),
    )


def _wait_recorded(out: Path, ticks: int, scenario: Scenario, timeout: float = 10.0) -> None:
    """Wait until the recorder process has flushed every tick of every node to disk."""
    from etv_bag.bag_reader import BagReadError, message_counts

    expected = [contract.ANGLE] + ([contract.VOLTAGE] if "controller" in scenario.nodes else [])
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            counts = message_counts(out)
        except BagReadError:
            counts = {}
        if all(counts.get(t, 0) >= ticks for t in expected):
            return
        time.sleep(0.1)


def _produced_topics(scenario: Scenario) -> list[str]:

    out = [contract.ANGLE, *contract.TRUTH_TOPICS, contract.SENSOR_1, contract.SENSOR_2]
    out.append(contract.POWER_STAGE_STATUS)
    return (
        out
        + [_OUTPUT[n] for n in scenario.nodes if n in _OUTPUT]
        + ([contract.ESTIMATE_VELOCITY] if "observer" in scenario.nodes else [])
        + ([contract.POWER_STAGE] if "controller" in scenario.nodes else [])
    )


class _RecorderMatched:
    """Follows the recorder's ``matched publishers`` status (``contract.RECORDER_STATUS``)."""

    def __init__(self, node, topics: list[str]):
        from diagnostic_msgs.msg import DiagnosticArray

        from etv_bag.recorder_node import MATCHED_STATUS
        from etv_ros.qos import topic_qos

        self._topics, self._name = topics, MATCHED_STATUS
        self.counts: dict[str, int] = {}
        node.create_subscription(
            DiagnosticArray, contract.relative(contract.RECORDER_STATUS), self._on_diag, topic_qos()
        )

    def _on_diag(self, msg) -> None:
        for status in msg.status:
            if status.name == self._name:
                self.counts = {kv.key: int(kv.value) for kv in status.values}

    @property
    def missing(self) -> list[str]:
        return [t for t in self._topics if self.counts.get(t, 0) < 1]

    @property
    def all(self) -> bool:
        return not self.missing


def _check_alive(procs) -> None:
    for p in procs:
        if p.poll() is not None:
            raise RunError(f"{Path(p.args[0]).name} exited with code {p.returncode}")


def _stop(procs, timeout: float = 10.0) -> None:
    """SIGINT every child (the recorder finalises its bag), then wait, then kill."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def bag_estimate(scenario: Scenario) -> int:
    """Bytes a run of ``scenario`` records: every produced topic and /diagnostics per tick."""
    return int(
        scenario.duration
        * scenario.rate_hz
        * (len(_produced_topics(scenario)) + 1)
        * BYTES_PER_MESSAGE
    )


def check_duration(scenario: Scenario, out: Path | None) -> None:
    """Refuse a duration beyond :data:`MAX_DURATION`, or a bag the disk cannot hold."""
    import shutil

    need = bag_estimate(scenario)
    if not scenario.duration <= MAX_DURATION:
        raise ValueError(
            f"duration {scenario.duration:g} s is beyond the limit of {MAX_DURATION:g} s "
            f"(the bag would need about {need / 1e9:.3g} GB at {BYTES_PER_MESSAGE} bytes per "
            "message); split the run"
        )
    where = Path(out) if out is not None else Path("bags")
    while not where.exists():
        where = where.parent
    free = shutil.disk_usage(where).free
    if need > free:
        raise ValueError(
            f"the bag needs about {need / 1e6:.0f} MB but {where} has {free / 1e6:.0f} MB free"
        )


def default_out(scenario: Scenario, mode: str) -> Path:
    return Path("bags") / f"{scenario.name}-{mode}-{time.strftime('%Y%m%d-%H%M%S')}"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="etv-run",
        description=plain(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="scenarios (name, or a path to a scenario YAML file):\n"
        + describe_scenarios()
        + "\n\nexample: etv-run --scenario paper --mode lockstep --duration 10 --seed 1 "
        "--out bags/paper\n"
        "         etv-run --reference pedal.csv --controller pid   # a recorded pedal trace",
    )
    parser.add_argument("--scenario", default="paper", help="scenario name or file (default paper)")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument(
        "--processes",
        choices=("one", "two", "many"),
        default="one",
        help="all nodes in this process; two: plant and recorder here, reference, observer "
        "and controller in a second process (7 messages cross per lockstep tick); or each "
        "node its own process",
    )
    parser.add_argument(
        "--reference",
        type=Path,
        metavar="FILE.csv",
        help="follow this time,angle CSV (seconds, rad; linear interpolation; a header line "
        "is optional) instead of the scenario's reference; the run lasts until its last time "
        "unless --duration is given. Angles must lie within the plant's stops",
    )
    parser.add_argument(
        "--duration",
        type=float,
        help=f"override the scenario's duration [s], at most {MAX_DURATION:g} s; the full "
        "loop records about 1 MB per simulated second at 1 kHz (checked against free disk)",
    )
    parser.add_argument("--seed", type=int, help="override the scenario's seed")
    parser.add_argument(
        "--params",
        metavar="SET",
        help="run another body: the parameter set of the plant and of the gains' design (a "
        "shipped name, e.g. dv-e5, or a params file such as etv-identify writes); the "
        "scenario's plant overrides still apply",
    )
    parser.add_argument(
        "--controller",
        choices=CONTROLLERS,
        help="control strategy: ts-pdc (the paper's T-S PDC + NUIO), "
        "switched-uio (switched-system UIO baseline), pid (industry "
        "baseline); default: the scenario's (ts-pdc)",
    )
    parser.add_argument(
        "--out", type=Path, help="bag directory (default bags/<scenario>-<mode>-<time>)"
    )
    parser.add_argument(
        "--domain-id",
        type=int,
        default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0),
        help="ROS domain id (default $ROS_DOMAIN_ID or 0); the run stops if another "
        "run publishes on it",
    )
    parser.add_argument(
        "--isolate",
        nargs="?",
        const="1-100",
        metavar="LO-HI",
        help="run on a domain id no other run on this host holds (domain_coordinator), "
        "from LO-HI (default 1-100); printed at start",
    )
    parser.add_argument(
        "--namespace",
        default="/",
        help="run the loop in this ROS namespace (e.g. bank2: topics /bank2/etv/..., and in "
        "lockstep its own /bank2/clock), so two throttles share a domain without crossing",
    )
    parser.add_argument(
        "--foxglove",
        nargs="?",
        const=DEFAULT_ADDRESS,
        metavar="[HOST:]PORT",
        help="watch the run live in Foxglove: serve every recorded topic over Foxglove's "
        "WebSocket protocol (default 127.0.0.1:8765; loopback unless you name a host)",
    )
    parser.add_argument("--no-plots", action="store_true", help="do not write PNG figures")
    parser.add_argument("--quiet", action="store_true", help="no progress line")
    return parser


def run(
    scenario: Scenario,
    mode: str = "lockstep",
    processes: str = "one",
    out: Path | None = None,
    domain_id: int = 0,
    progress: bool = True,
    namespace: str = "/",
    foxglove: str | None = None,
    local_bus: bool = False,
) -> RunResult:
    """Run ``scenario`` and record it to ``out``; the Python face of ``etv-run``.
    ``namespace`` (e.g. ``/bank2``) moves the whole loop to ``/bank2/etv/...``;
    ``foxglove``: ``[HOST:]PORT`` to serve the run live to Foxglove. ``local_bus``: the
    nodes in this process talk to each other without DDS (:mod:`etv_ros.local_bus`; for
    every later participant of the process too, so only where this is the first: the
    ``etv-run`` command, a benchmark)."""
    from etv_core.contract import normalise_namespace

    namespace = normalise_namespace(namespace)
    prepare_ros_env()
    from etv_bag.live import parse_address

    live = parse_address(foxglove) if foxglove is not None else None
    out = Path(out) if out is not None else default_out(scenario, mode)
    if out.exists() and any(out.iterdir()):
        raise FileExistsError(f"{out} exists and is not empty; choose another --out")
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:  # gains and every node's parameters checked before anything starts
        try:
            gains = _designed_gains(scenario, out)
        except ValueError as exc:
            raise type(exc)(f"scenario {scenario.name}: design: {exc}") from None
        from etv_bringup.preflight import check_nodes
        from etv_ros.local_bus import ignoring_local_endpoints

        # the process's first participant sets it for the process (etv_ros.local_bus)
        with ignoring_local_endpoints() if local_bus else contextlib.nullcontext():
            reads = check_nodes(
                scenario.name,
                node_parameters(scenario, gains),
                _node_classes(),
                _to_ros_params,
                mode == "lockstep",
                domain_id,
            )
    except BaseException:
        if created:
            import shutil

            shutil.rmtree(out, ignore_errors=True)
        raise
    lockstep = mode == "lockstep"
    if processes == "many":
        return run_processes(
            scenario, out, lockstep, domain_id, gains, progress, namespace, live, reads
        )
    remote = TWO_REMOTE if processes == "two" else ()
    return run_in_process(
        scenario, out, lockstep, domain_id, gains, progress, namespace, live, remote, reads
    )


@quiet_on_closed_pipe
def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    opts = parser.parse_args(argv)
    if opts.duration is not None and not opts.duration > 0:
        parser.error("--duration must be > 0")
    if opts.seed is not None and opts.seed < 0:
        parser.error("--seed must be >= 0")
    if not 0 <= opts.domain_id <= 232:
        parser.error("--domain-id must be in 0..232")
    stop_on_sigterm()  # stop like Ctrl-C: close the bag
    reservation = None
    try:
        scenario = load_scenario(opts.scenario).with_overrides(
            opts.duration, opts.seed, opts.params
        )
        if opts.reference is not None:
            scenario = scenario.with_reference_file(opts.reference, opts.duration)
        if opts.controller is not None:
            scenario = with_controller(scenario, opts.controller)
        check_duration(scenario, opts.out)
        print(
            f"etv-run: {scenario.name} ({scenario.description}), {opts.mode}, "
            f"processes={opts.processes}, {scenario.duration:g} s, seed {scenario.seed}",
            file=sys.stderr,
        )
        if opts.isolate is not None:
            from etv_ros.domains import parse_range, reserve_domain

            reservation = reserve_domain(parse_range(opts.isolate), os.getpid())
            opts.domain_id = reservation.domain_id
            print(
                f"etv-run: isolated on ROS_DOMAIN_ID={opts.domain_id} "
                f"(attach tools with ROS_DOMAIN_ID={opts.domain_id})",
                file=sys.stderr,
            )
        result = run(
            scenario,
            opts.mode,
            opts.processes,
            opts.out,
            opts.domain_id,
            progress=not opts.quiet,
            namespace=opts.namespace,
            foxglove=opts.foxglove,
            local_bus=True,
        )
    except KeyboardInterrupt:
        print("\netv-run: interrupted; the bag holds what was recorded until then", file=sys.stderr)
        return 130
    except BrokenPipeError:
        raise  # quiet_on_closed_pipe
    except (ValueError, OSError, RuntimeError) as exc:  # RunError, no free domain
        print(f"etv-run: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if reservation is not None:
            reservation.release()
    print(
        f"bag: {result.bag}  ({result.ticks} ticks, {result.sim_time:.2f} s in "
        f"{result.wall_time:.2f} s wall, {result.speed:.2f} x real time)"
    )
    from etv_bringup.summary import summarise

    expected = None
    if result.mode == "lockstep":
        expected = {t: result.ticks for t in _produced_topics(scenario)}
    try:
        text, code = summarise(result.bag, plots=not opts.no_plots, expected=expected)
    except ValueError as exc:
        print(f"etv-run: no metrics for this bag: {exc}", file=sys.stderr)
        return 1
    print(text)
    return code


if __name__ == "__main__":
    sys.exit(main())
