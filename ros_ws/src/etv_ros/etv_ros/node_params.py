"""Declare a frozen dataclass as ROS parameters, with descriptors and validation.

Each field becomes a parameter whose descriptor carries a description and a
``FloatingPointRange`` (when given). An on-set callback rebuilds the dataclass
with the proposed values and rejects the change with the dataclass' own error
message, so a node only ever holds a valid parameter set.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)


@dataclasses.dataclass(frozen=True)
class Spec:
    """How one field is exposed: description, optional range, read-only."""

    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False


class DataclassParams:
    """Keeps ``value`` (a frozen dataclass) in sync with the node's parameters."""

    def __init__(
        self,
        node,
        initial,
        specs: dict[str, Spec],
        prefix: str = "",
        on_change: Callable | None = None,
    ):
        self._node = node
        self._cls = type(initial)
        self._prefix = prefix
        self._on_change = on_change
        self.value = initial
        for f in dataclasses.fields(initial):
            spec = specs.get(f.name, Spec(f.name))
            default = getattr(initial, f.name)
            # Floats accept integer literals on the command line (-p R:=2): _build converts.
            desc = ParameterDescriptor(
                description=spec.description,
                read_only=spec.read_only,
                dynamic_typing=isinstance(default, float),
            )
            lo, hi = spec.lo, spec.hi
            if lo is not None and hi is not None and isinstance(default, float):
                desc.floating_point_range = [
                    FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
                ]
            elif (
                lo is not None
                and hi is not None
                and isinstance(default, int)
                and not isinstance(default, bool)
            ):
                desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
            node.declare_parameter(prefix + f.name, default, desc)
        self.value = self._build(
            {f.name: node.get_parameter(prefix + f.name).value for f in dataclasses.fields(initial)}
        )
        node.add_on_set_parameters_callback(self._on_set)

    def _build(self, values: dict):
        kwargs = dataclasses.asdict(self.value)
        for k, v in values.items():
            default = kwargs[k]
            if isinstance(default, float) and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            elif isinstance(default, tuple) and isinstance(v, (list, tuple)):
                v = tuple(v)
            kwargs[k] = v
        return self._cls(**kwargs)

    def _on_set(self, params) -> SetParametersResult:
        mine = {
            p.name[len(self._prefix) :]: p.value
            for p in params
            if p.name.startswith(self._prefix)
            and p.name[len(self._prefix) :] in dataclasses.asdict(self.value)
        }
        if not mine:
            return SetParametersResult(successful=True)
        try:
            new = self._build(mine)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.value = new
        if self._on_change is not None:
            self._on_change(new)
        return SetParametersResult(successful=True)


def finite(x: float) -> bool:
    """True for a finite float (helper for input validation in nodes)."""
    return isinstance(x, float) and math.isfinite(x)
