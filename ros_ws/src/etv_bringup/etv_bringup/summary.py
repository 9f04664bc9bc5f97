"""The end-of-run summary: metrics of a bag next to the physical floor, and plots."""

from __future__ import annotations

from pathlib import Path

from etv_bag.bag_reader import read_bag
from etv_bringup.bag_cli import _fmt, summary
from etv_bringup.metrics import bag_metrics
from etv_bringup.verdict import describe, verdict


def bag_plant_params(bag):
    """The plant parameters a bag's run really used: ``plant_params`` (JSON, overrides
    included) when the recorder wrote them, else the named set of ``params``."""
    import json

    from etv_core.parameters import as_parameter_set, params_from_mapping

    recorded = bag.custom_data.get("plant_params")
    if recorded:
        return params_from_mapping(json.loads(recorded), f"{bag.path}: plant_params")
    return as_parameter_set(bag.custom_data.get("params", "dv-e5"))


def edge_floor(params, before: float, after: float) -> float | None:
    """Bang-bang minimum time for one reference edge (``params``: a set or its name), or
    None if it is not computable."""
    from etv_core.errors import ParameterError
    from etv_core.parameters import PhysicalParams, as_parameter_set
    from etv_plant.min_time import min_move_time

    try:
        params = as_parameter_set(params)
        if not isinstance(params, PhysicalParams):
            return None
        return min_move_time(params, before, after)
    except ParameterError:
        return None


def summarise(
    bag_dir, plots: bool = True, expected: dict[str, int] | None = None
) -> tuple[str, int]:
    """Text summary of a recorded run and its exit status (:mod:`etv_bringup.verdict`;
    ``expected``: messages per topic); writes ``<bag>/plots/*.png`` when ``plots``."""
    bag = read_bag(bag_dir)
    m = bag_metrics(bag)
    code, reasons = verdict(m, expected)
    params = bag_plant_params(bag)
    lines = [f"metrics of {bag_dir} (angle: {m['angle_topic']}):"]
    lines += [f"  {label:<38}{_fmt(value, unit)}" for label, value, unit in summary(m)]
    if m["edges"]:
        lines.append(
            "  edge [s]   step [rad]   settling [s]   floor [s]   ratio   overshoot [%]   sse [rad]"
        )
        floors: dict = {}
        for e in m["edges"]:
            key = (round(e["before"], 6), round(e["after"], 6))
            if key not in floors:
                floors[key] = edge_floor(params, e["before"], e["after"])
            floor = floors[key]
            ratio = e["settling_time"] / floor if floor and e["settling_time"] is not None else None
            lines.append(
                f"  {e['time']:8.3f}   {e['step']:+10.4f}   {_fmt(e['settling_time']):>12}"
                f"   {_fmt(floor):>9}   {_fmt(ratio):>5}   {e['overshoot_pct']:13.3f}"
                f"   {e['steady_state_error']:+.2e}"
            )
    if plots:
        from etv_bringup.plots import plot_bag

        written = plot_bag(bag, Path(bag_dir) / "plots")
        lines.append(f"plots: {len(written)} PNG files in {Path(bag_dir) / 'plots'}")
    lines.append(describe(code, reasons))
    return "\n".join(lines), code
