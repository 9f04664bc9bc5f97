"""``etv-identify``: a throttle body's parameter set from a recorded bag (docs/IDENTIFY.md).

    etv-identify BAG --out params.yaml             angle and voltage only: the state-space
                                                   coefficients and theta0 (scale: nominal J, R)
    etv-identify BAG --current --out params.yaml   with a current sensor: J, B, Kt = Kv, R, L,
                                                   m1, D, Fs, theta0

BAG is a rosbag2 directory (mcap or sqlite3) or one .mcap/.db3 file, e.g. recorded by
``etv-run --scenario identify`` or by ``ros2 bag record`` on a rig. Topics are
std_msgs/Float64 or sensor_msgs/JointState (position for the angle, effort for the voltage
or the current), in rad, V and A. The file written loads like any parameter set:
``etv-design --params params.yaml``, ``etv-plant --ros-args --params-file params.yaml``,
``params: params.yaml`` in a scenario. Bad input: one line on stderr, exit code 2; output
cut short by its reader (``| head``): exit code 141, no traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from datetime import UTC, datetime
from pathlib import Path

from etv_bag.bag_reader import BagReadError, read_bag
from etv_bringup.identify import (
    COEFFICIENT_TEXT,
    HALF_WIDTH,
    Identification,
    IdentificationError,
    identify,
)
from etv_bringup.identify_bag import record_from_bag
from etv_core import contract
from etv_core.cli_exit import quiet_on_closed_pipe
from etv_core.errors import ParameterError
from etv_core.parameters import PhysicalParams, as_dict, as_parameter_set

UNITS = {
    "J": "kg m^2",
    "B": "N m s/rad",
    "Kt": "N m/A",
    "Kv": "V s/rad",
    "R": "ohm",
    "L": "H",
    "m1": "N m/rad",
    "D": "N m",
    "Fs": "N m",
    "theta0": "rad",
    "theta_min": "rad",
    "theta_max": "rad",
    "v_supply": "V",
    "gear_ratio": "-",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="etv-identify",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("bag", type=Path, help="bag directory or .mcap/.db3 file")
    parser.add_argument("--out", type=Path, help="write the identified parameter set here")
    parser.add_argument(
        "--current",
        action="store_true",
        help="also fit the current (--current-topic): the physical parameters",
    )
    parser.add_argument(
        "--angle-topic",
        default=contract.ANGLE,
        help=f"measured angle [rad] (default {contract.ANGLE})",
    )
    parser.add_argument(
        "--voltage-topic",
        default=contract.VOLTAGE,
        help=f"voltage command or applied voltage [V] (default {contract.VOLTAGE}; "
        f"{contract.TRUTH_VOLTAGE_APPLIED} is the applied one in our bags)",
    )
    parser.add_argument(
        "--current-topic",
        default=contract.TRUTH_CURRENT,
        help="armature current [A], with --current (default: the simulated plant's, "
        "standing in for a current sensor)",
    )
    parser.add_argument("--joint", help="JointState joint name (default: the first)")
    parser.add_argument(
        "--nominal",
        default="dv-e5",
        help="physical set giving the conventions when the current is not measured (its J, R "
        "and viscous share of the damping), the stops and the supply (default dv-e5)",
    )
    parser.add_argument(
        "--holdout",
        type=float,
        default=0.25,
        help="fraction at the end of the record held back for validation (default 0.25)",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    return parser


def format_result(result: Identification) -> str:
    """The printed report: estimates with uncertainty, residuals, validation, notes."""
    lines = [
        f"mode: {result.mode} ({result.rows} windows of {2e3 * HALF_WIDTH:.0f} ms fitted)",
        f"{'parameter':<30} {'estimate':>12} {'+- 1 sigma':>11} {'rel':>7}",
    ]
    for name, e in result.estimates.items():
        label = COEFFICIENT_TEXT.get(name, f"{name:<15} [{UNITS.get(name, '')}]")
        flag = "" if e.determined else "  undetermined"
        rel = f"{100 * e.relative:6.2f}%" if math.isfinite(e.relative) else "      -"
        lines.append(f"{label:<30} {e.value:12.5g} {e.std:11.3g} {rel}{flag}")
    lines += [
        f"fit residual (RMS equation error / RMS acceleration): {result.fit_residual:.4f}",
        f"validation on the held-back part: equation error {result.validation_residual:.4f}; "
        f"0.1 s simulations from the measured state: angle RMS {result.validation_rms:.3g} rad "
        f"(nominal set: {result.nominal_validation_rms:.3g} rad)",
        "undetermined: " + (", ".join(result.undetermined) or "none"),
    ]
    lines += [f"note: {n}" for n in result.notes]
    return "\n".join(lines)


def params_text(result: Identification, source: str) -> str:
    """A ROS params file of the identified set, each estimate commented with its sigma."""
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        f"# Identified by etv-identify from {source} ({stamp}), mode {result.mode}.",
        "# Comments: 1-sigma block-jackknife uncertainty; 'nominal' values are not identified.",
        "# Estimates:",
    ]
    lines += [f"# {n}" for n in result.notes]
    lines += [
        f"#   {name:<7} = {e.value:.6g} +- {e.std:.3g}{'' if e.determined else ' (undetermined)'}"
        for name, e in result.estimates.items()
    ]
    lines += ["/**:", "  ros__parameters:", "    model: physical"]
    est = result.estimates
    for name, value in as_dict(result.params).items():
        e = est.get(name)
        if e is not None:
            note = f"+- {e.std:.3g}" + ("" if e.determined else ", undetermined")
        elif name in ("theta_min", "theta_max", "v_supply", "gear_ratio"):
            note = "nominal"
        else:
            note = "from the estimates above"
        lines.append(f"    {name + ': ' + repr(value):<32} # {UNITS[name]}, {note}")
    return "\n".join(lines) + "\n"


@quiet_on_closed_pipe
def main(argv: list[str] | None = None) -> int:
    opts = build_parser().parse_args(argv)
    try:
        if not 0.0 <= opts.holdout < 0.9:
            raise ParameterError(f"--holdout must lie within [0, 0.9), got {opts.holdout}")
        nominal = as_parameter_set(opts.nominal)
        if not isinstance(nominal, PhysicalParams):
            raise ParameterError(f"--nominal {opts.nominal} is not a physical set")
        bag = read_bag(opts.bag)
        record = record_from_bag(
            bag,
            opts.angle_topic,
            opts.voltage_topic,
            opts.current_topic if opts.current else None,
            opts.joint,
        )
        result = identify(record, opts.current, nominal, opts.holdout)
        if opts.out is not None:
            opts.out.parent.mkdir(parents=True, exist_ok=True)
            opts.out.write_text(params_text(result, str(opts.bag)))
    except KeyboardInterrupt:
        print("etv-identify: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        raise  # quiet_on_closed_pipe
    except (BagReadError, IdentificationError, ParameterError, OSError) as exc:
        print(f"etv-identify: error: {exc}", file=sys.stderr)
        return 2
    if opts.json:
        print(json.dumps(_as_json(result), indent=2))
    else:
        print(format_result(result))
    if opts.out is not None:
        print(f"wrote {opts.out}", file=sys.stderr)
    return 0


def _as_json(result: Identification) -> dict:
    return {
        "mode": result.mode,
        "estimates": {
            n: {"value": e.value, "std": e.std, "determined": e.determined}
            for n, e in result.estimates.items()
        },
        "params": as_dict(result.params),
        "fit_residual": result.fit_residual,
        "validation_residual": result.validation_residual,
        "validation_rms": result.validation_rms,
        "nominal_validation_rms": result.nominal_validation_rms,
        "undetermined": result.undetermined,
        "notes": result.notes,
    }


if __name__ == "__main__":
    sys.exit(main())
