"""Gains for the observer and controller nodes: from parameters, a gains file, or a design.

Three sources, in this order:

1. the gains themselves as parameters (``--ros-args --params-file gains.yaml``, the
   file ``etv-design`` writes): every field of :mod:`etv_core.gains_format` is
   declared, so rcl's overrides land on them;
2. ``gains_file:=PATH`` (the same file, read by the node);
3. neither: ``design(params)`` at start-up (logged).

Giving both 1 and 2 is refused: two sources of gains are one too many.
"""

from __future__ import annotations

from collections.abc import Callable

from rcl_interfaces.msg import ParameterDescriptor

from etv_core.errors import ParameterError
from etv_core.gains_format import Gains, gains_from_mapping, load_gains, parameter_names


def gains_from_node(node, design: Callable[[str], Gains]) -> Gains:
    """Declare the gains parameters on ``node`` and return the gains they select."""
    node.declare_parameter(
        "gains_file",
        "",
        ParameterDescriptor(
            description="gains file written by etv-design; empty: the gains parameters, or a "
            "design at start-up",
            read_only=True,
        ),
    )
    node.declare_parameter(
        "params",
        "dv-e5",
        ParameterDescriptor(
            description="parameter set to design for when no gains are given", read_only=True
        ),
    )
    given = {}
    for name in parameter_names():
        p = node.declare_parameter(
            name,
            None,
            ParameterDescriptor(
                description="gains field (etv-design's params file)",
                dynamic_typing=True,
                read_only=True,
            ),
        )
        if p.value is not None:
            given[name] = p.value
    path = node.get_parameter("gains_file").value
    if given:
        if path:
            raise ParameterError(
                f"gains given twice: as parameters ({len(given)} fields, "
                f"from --params-file) and as gains_file:={path}; give one"
            )
        return gains_from_mapping(given, "gains parameters")
    if path:
        return load_gains(path)
    params = node.get_parameter("params").value
    gains = design(params)
    node.get_logger().info(
        f"no gains given: designed gains for '{params}' at start-up "
        f"(K = {gains.K[0, 0].round(3).tolist()})"
    )
    return gains
