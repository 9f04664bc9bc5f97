"""Which observer a strategy name means: the NUIO or the switched-system UIO baseline."""
from __future__ import annotations

from etv_plant.errors import ParameterError

from .nuio import NUIO

OBSERVER_STRATEGIES = ("nuio", "switched-uio")


def make_observer(strategy: str, gains=None, params="dv-e5"):
    """The observer core: ``nuio`` needs the T-S ``gains``, ``switched-uio`` designs its
    per-mode UIO for ``params`` (a parameter set or its name)."""
    if strategy == "nuio":
        return NUIO(gains)
    if strategy == "switched-uio":
        from etv_controller.switched import SwitchedUIO, design_switched
        return SwitchedUIO(design_switched(params))
    raise ParameterError(f"observer strategy must be one of {', '.join(OBSERVER_STRATEGIES)}, "
                         f"got {strategy!r}")
