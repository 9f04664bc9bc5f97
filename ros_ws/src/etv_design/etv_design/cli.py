"""``etv-design``: T-S model, PDC and NUIO synthesis by LMIs, and the gains file."""

from __future__ import annotations

import argparse
import json
import math
import sys

from etv_core.cli_exit import quiet_on_closed_pipe
from etv_core.errors import DesignError, ParameterError
from etv_core.gains_format import save_gains
from etv_core.ts_model import DEFAULT_D, DEFAULT_REGION, MEMBERSHIPS, VARIANTS, Membership
from etv_design.lmi import DEFAULT_MARGIN
from etv_design.synthesis import DEFAULT_OBSERVER_RADIUS, LOOP_DESIGN, loop_design, loop_synthesis

LOOP = object()
"""Default of an option the loop design chooses per body (``loop_design``)."""

EXIT_DESIGN_FAILED = 1
EXIT_BAD_ARGS = 2

DESCRIPTION = """\
Build the Takagi-Sugeno model of a throttle parameter set, solve the LMIs of the
PDC controller (Theorem 2: (26)-(27) with a decay rate and a peak-voltage bound)
and of the unknown input observer (Theorems 3-4: E from (39), X2 from (33)/(34)),
re-check every LMI with numpy, print a summary and write a ROS 2 params file
that etv-controller and etv-observer load with --ros-args --params-file FILE.

Exit status: 0 designed and certified; 1 the design is infeasible or a
certificate failed (the message names the inequality); 2 bad arguments."""

EPILOG = """\
examples:
  etv-design --params dv-e5 --out gains.yaml
  etv-design --params dv-e5 --alpha 40 --u-max none --json
  etv-design --params paper-table1 --model paper --u-max none --obs-radius none
  etv-design --paper-gains          # evaluate the paper's published gains
See docs/DESIGN_LMI.md for the derivation and the measured findings."""


def _number(text: str, allow=()):
    low = text.strip().lower()
    if low in allow:
        return None if low == "none" else low
    try:
        v = float(text)
    except ValueError:
        words = " or ".join(repr(a) for a in allow)
        raise argparse.ArgumentTypeError(
            f"expected a number{' or ' + words if words else ''}, got {text!r}"
        ) from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def _positive(allow=()):
    def parse(text: str):
        v = _number(text, allow)
        if isinstance(v, float) and v <= 0.0:
            raise argparse.ArgumentTypeError(f"expected a value > 0, got {text!r}")
        return v

    return parse


def _nonneg(text: str) -> float:
    v = _number(text)
    if v < 0.0:
        raise argparse.ArgumentTypeError(f"expected a value >= 0, got {text!r}")
    return v


def _pair(text: str) -> tuple[float, float]:
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected two comma-separated numbers, got {text!r}")
    return tuple(_number(p) for p in parts)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="etv-design",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "--params",
        default="dv-e5",
        metavar="SET",
        help="parameter set name (dv-e5, paper-table1) or path to a params file "
        "(default: %(default)s)",
    )
    ap.add_argument(
        "--model",
        choices=VARIANTS,
        default="offset",
        help="T-S variant: 'offset' keeps the sgn terms as affine offsets a "
        "controller can cancel (exact); 'paper' folds them into A_i as the "
        "paper does (default: %(default)s)",
    )
    ap.add_argument(
        "--alpha",
        type=_nonneg,
        default=None,
        help="controller decay rate [1/s] (default: the loop design's "
        f"{LOOP_DESIGN['alpha']:g} times the body's time scale, 1 for dv-e5, lowered "
        "to the largest that fits the supply for a weak motor; docs/DESIGN_LMI.md)",
    )
    ap.add_argument(
        "--region",
        type=_pair,
        default=None,
        metavar="X1,X2",
        help="state box |x1 - x_ref| <= X1 rad, |x2| <= X2 rad/s inside the "
        "invariant ellipsoid (default: the loop's local box "
        f"{LOOP_DESIGN['region'][0]:g},{LOOP_DESIGN['region'][1]:g}, X2 times the "
        "time scale; the whole "
        f"pi/2 step is {DEFAULT_REGION[0]:.4f},{DEFAULT_REGION[1]:g})",
    )
    ap.add_argument(
        "--u-max",
        type=_positive(("auto", "none")),
        default="auto",
        metavar="V",
        help="peak feedback voltage over the ellipsoid: a value, 'auto' (supply "
        "minus the hold voltage) or 'none' (default: %(default)s)",
    )
    ap.add_argument(
        "--radius",
        type=_positive(("none",)),
        default=None,
        metavar="R",
        help="controller poles in |lambda| < R rad/s, or 'none' (default)",
    )
    ap.add_argument(
        "--beta",
        type=_positive(("auto",)),
        default=None,
        metavar="B",
        help="observer decay rate [1/s], or 'auto': 0.9 x the slowest fixed "
        f"eigenvalue (default: {LOOP_DESIGN['beta']:g} times the time scale)",
    )
    ap.add_argument(
        "--obs-radius",
        type=_positive(("none",)),
        default=LOOP,
        metavar="R",
        help="observer poles in |lambda| < R rad/s, or 'none' (default: "
        f"{DEFAULT_OBSERVER_RADIUS:g}, 1/(5 dt) at 1 kHz, widened to hold a strongly "
        "damped body's invariant zero)",
    )
    ap.add_argument(
        "--disturbance",
        type=_pair,
        default=DEFAULT_D,
        metavar="D1,D2",
        help=f"unknown-input direction D (default: the paper's {DEFAULT_D[0]:g},{DEFAULT_D[1]:g})",
    )
    ap.add_argument(
        "--membership",
        choices=MEMBERSHIPS,
        default="crisp",
        help="membership functions written to the gains file (default: %(default)s)",
    )
    ap.add_argument(
        "--width",
        type=_pair,
        default=(0.01, 1.0),
        metavar="W1,W2",
        help="smooth membership widths [rad, rad/s] (default: 0.01,1)",
    )
    ap.add_argument(
        "--margin",
        type=_positive(),
        default=DEFAULT_MARGIN,
        help="certificate margin: normalised LMI eigenvalues <= -margin (default: %(default)s)",
    )
    ap.add_argument("--out", metavar="FILE", help="write the gains (ROS params file) to FILE")
    ap.add_argument("--json", action="store_true", help="print JSON instead of the summary")
    ap.add_argument(
        "--paper-gains",
        action="store_true",
        help="evaluate the paper's published K_TS,i, X1 (35) and X2 (36) on its "
        "own model (paper-table1, paper variant) and exit",
    )
    return ap


def _fail(args, message: str, code: int) -> int:
    print(f"etv-design: error: {message}", file=sys.stderr)
    if args is not None and args.json:
        print(json.dumps({"ok": False, "error": message}))
    return code


@quiet_on_closed_pipe
def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (never raises for bad input)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, or argparse already printed the error
        return int(exc.code or 0)
    try:
        if args.paper_gains:
            from etv_design.paper_gains import evaluate_paper_numbers, report

            print(report(evaluate_paper_numbers()))
            return 0
        loop = loop_design(args.params)
        given = {"alpha": args.alpha} if args.alpha is not None else {}
        if args.obs_radius is not LOOP:
            given["obs_radius"] = args.obs_radius
        d = loop_synthesis(
            args.params,
            variant=args.model,
            beta={None: loop["beta"], "auto": None}.get(args.beta, args.beta),
            region=loop["region"] if args.region is None else args.region,
            u_max=args.u_max,
            radius=args.radius,
            D=args.disturbance,
            membership=Membership(args.membership, args.width),
            margin=args.margin,
            **given,
        )
        if "alpha" not in given and d.pdc.alpha < loop["alpha"] and not args.json:
            print(
                f"etv-design: note: alpha {d.pdc.alpha:.4g} 1/s, lowered from the loop "
                f"design's {loop['alpha']:.4g}: the motor's headroom on the certified box "
                "is the limit",
                file=sys.stderr,
            )
        if args.out:
            save_gains(args.out, d)
    except DesignError as exc:
        return _fail(args, str(exc), EXIT_DESIGN_FAILED)
    except ParameterError as exc:
        return _fail(args, str(exc), EXIT_BAD_ARGS)
    if args.json:
        print(json.dumps({"ok": True, "out": args.out, **d.to_dict()}))
    else:
        print(d.summary())
        if args.out:
            print(f"gains written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
