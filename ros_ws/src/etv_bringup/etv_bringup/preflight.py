"""Pre-flight check of a scenario's node parameters, before anything starts.

``etv-run`` builds every node of the scenario once with its parameters in a
private context, without spinning, and destroys it again. So a wrong type, an
out-of-range value, a missing or broken file (gains, CSV profile) or an
unknown parameter name (a typo, which ROS would silently ignore) stops the run
with one line naming the scenario section and the problem, and no node, no
process and no recorder has started: never a half-started suite.
"""

from __future__ import annotations

from etv_core.errors import ParameterError

SECTION_OF = {
    "etv_plant": "plant",
    "etv_reference": "reference",
    "etv_observer": "observer",
    "etv_controller": "controller",
}


def one_line(exc: BaseException) -> str:
    """The first line of an exception's message, without rcl's source locations."""
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0].split(", at /")[0]


def check_nodes(
    scenario_name: str,
    params: dict[str, dict],
    classes: dict,
    to_ros_params,
    lockstep: bool,
    domain_id: int,
) -> dict[str, tuple[str, ...]]:
    """Build and destroy each node of ``params`` (node name -> ROS parameters); raise
    :class:`ParameterError` naming the section and the problem on the first failure.
    Returns the contract topics each node subscribes (what its readers are, for
    :mod:`etv_ros.start_gate`)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.exceptions import ParameterException
    from rclpy.logging import LoggingSeverity, set_logger_level

    from etv_core import contract

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    reads: dict[str, tuple[str, ...]] = {}
    try:
        for name, values in params.items():
            where = f"scenario {scenario_name}: {SECTION_OF.get(name, name)}"
            if name not in classes:
                raise ParameterError(f"{where}: node {name} is not available in this installation")
            set_logger_level(name, LoggingSeverity.WARN)  # no start-up chatter twice
            try:
                node = classes[name](
                    context=ctx, lockstep=lockstep, parameter_overrides=to_ros_params(values)
                )
            except (ValueError, TypeError, OSError, ParameterException) as exc:
                raise ParameterError(f"{where}: {one_line(exc)}") from None
            finally:
                set_logger_level(name, LoggingSeverity.UNSET)
            try:
                unknown = sorted(k for k in values if not node.has_parameter(k))
                subscribed = (sub.topic_name for sub in node.subscriptions)
                reads[name] = tuple(t for t in subscribed if t in contract.TOPIC_TYPES)
            finally:
                node.destroy_node()
            if unknown:
                raise ParameterError(f"{where}: unknown parameter(s) {', '.join(unknown)}")
    finally:
        rclpy.try_shutdown(context=ctx)
    return reads
