"""Which observer a strategy name means: the NUIO or the switched-system UIO baseline."""

from __future__ import annotations

from etv_core.errors import ParameterError
from etv_observer.nuio import NUIO

OBSERVER_STRATEGIES = ("nuio", "switched-uio")


def make_observer(strategy: str, gains=None, params="dv-e5"):
    """The observer core: ``nuio`` needs the T-S ``gains``, ``switched-uio`` designs its
    per-mode UIO for ``params`` (a parameter set or its name)."""
    if strategy == "nuio":
        return NUIO(gains)
    if strategy == "switched-uio":
        from etv_design.switched_design import design_switched
        from etv_observer.switched_uio import SwitchedUIO

        return SwitchedUIO(design_switched(params))
    raise ParameterError(
        f"observer strategy must be one of {', '.join(OBSERVER_STRATEGIES)}, got {strategy!r}"
    )
