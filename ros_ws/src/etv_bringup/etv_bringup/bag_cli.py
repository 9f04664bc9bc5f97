"""``etv-bag``: inspect, score, plot, export and compare recorded runs.

    etv-bag info BAG                  topics, types, counts, rates, duration (as ros2 bag info)
    etv-bag metrics BAG [--json]      settling, overshoot, steady-state error, IAE/ISE, voltage,
                                      observer error, perturbation recovery, loss, loop timing
    etv-bag plot BAG [--out DIR]      PNG figures after the paper's figures 3-8, observer error
    etv-bag plot BAG1 BAG2 [...]      the runs overlaid (angle, tracking error, voltage)
    etv-bag export BAG --csv DIR      one CSV per topic plus signals.csv on one time axis
    etv-bag compare BAG1 BAG2         metrics side by side and overlaid plots
    etv-bag reindex BAG               rebuild a bag cut short so every reader opens it

Bad input is reported in one line with exit code 2.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from datetime import UTC, datetime
from pathlib import Path

from etv_bag.bag_reader import BagReadError, read_bag
from etv_bag.reindex import ReindexError
from etv_bringup.metrics import (
    RECOVERY_BAND,
    SETTLING_BAND_FRACTION,
    SETTLING_BAND_MIN,
    TIME_BASES,
    MetricsError,
    aligned_signals,
    bag_metrics,
    sample_period,
)
from etv_core import contract
from etv_core.cli_exit import quiet_on_closed_pipe
from etv_core.text import plain


def _warn_truncated(bag) -> None:
    if not bag.complete:
        print(
            f"etv-bag: warning: {bag.path} was not closed (recorder killed?); "
            f"read {bag.message_count} messages up to its last flushed chunk",
            file=sys.stderr,
        )


def _load(path, decode_all: bool = True, allow_empty: bool = False):
    bag = read_bag(path, allow_empty=allow_empty, decode_all=decode_all)
    _warn_truncated(bag)
    return bag


def _storage(bag) -> str:
    return "sqlite3" if all(f.suffix == ".db3" for f in bag.files) else "mcap"


def _stamp(ns: int) -> str:
    when = datetime.fromtimestamp(ns // 1_000_000_000, tz=UTC)
    sec, frac = divmod(ns, 1_000_000_000)
    return f"{when:%b %d %Y %H:%M:%S}.{frac:09d} UTC ({sec}.{frac:09d})"


def _size(n: float) -> str:
    if n < 1024:
        return f"{int(n)} B"
    for unit in ("KiB", "MiB"):
        n /= 1024
        if n < 1024:
            return f"{n:.1f} {unit}"
    return f"{n / 1024:.1f} GiB"


def cmd_info(args) -> int:
    bag = _load(args.bag, decode_all=False, allow_empty=True)
    meta = bag.metadata or {}
    custom = bag.custom_data
    lines = [
        ("Files", ", ".join(f.name for f in bag.files)),
        ("Bag size", _size(sum(f.stat().st_size for f in bag.files))),
        ("Storage id", meta.get("storage_identifier", _storage(bag))),
        ("ROS Distro", meta.get("ros_distro", "unknown")),
        ("Complete", "yes" if bag.complete else "no (not closed; read up to the last flush)"),
        ("Duration", f"{bag.duration_ns / 1e9:.9f}s"),
    ]
    if bag.message_count:
        lines += [("Start", _stamp(bag.start_ns)), ("End", _stamp(bag.end_ns))]
    lines += [
        ("Messages", str(bag.message_count)),
        ("Log time clock", custom.get("log_time_clock", "unknown")),
        ("Publish clock", custom.get("publish_time_clock", "unknown")),
    ]
    if "wall_clock_start" in custom:
        lines.append(("Wall clock start", custom["wall_clock_start"]))
    for key, value in lines:
        print(f"{key + ':':<19}{value}")
    prefix = "Topic information: "
    for i, (name, data) in enumerate(sorted(bag.topics.items())):
        period = sample_period(data.log_time)
        rate = f"{1.0 / period:.1f} Hz" if period else "-"
        print(
            f"{prefix if i == 0 else ' ' * len(prefix)}Topic: {name} | Type: {data.type} | "
            f"Count: {data.count} | Rate: {rate} | Serialization Format: cdr"
        )
    if not bag.topics:
        print(prefix)
    return 0


def _fmt(value, unit: str = "") -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.6g}{(' ' + unit) if unit else ''}"
    return f"{value}{(' ' + unit) if unit else ''}"


def summary(m: dict) -> list[tuple[str, object, str]]:
    """The scalar figures of a metrics dict, as ``(label, value, unit)`` rows."""

    def get(*keys):
        node = m
        for key in keys:
            if not isinstance(node, dict) or node.get(key) is None:
                return None
            node = node[key]
        return node

    data = [v for k, v in m["messages"].items() if k in contract.DATA_TOPICS]
    lost = m.get("lost_reported_by_recorder")
    return [
        ("duration", m["duration_s"], "s"),
        ("time base", m["time_base"], ""),
        ("reference edges", get("settling", "edges"), ""),
        ("settling time mean (2 %/1 mrad band)", get("settling", "mean_time"), "s"),
        ("settling time max", get("settling", "max_time"), "s"),
        ("edges not settled", get("settling", "unsettled"), ""),
        ("overshoot max", get("settling", "max_overshoot_pct"), "%"),
        ("steady-state error mean |e|", get("settling", "mean_abs_steady_state_error"), "rad"),
        ("IAE", get("tracking", "iae"), "rad.s"),
        ("ISE", get("tracking", "ise"), "rad^2.s"),
        ("tracking error RMS", get("tracking", "rms_error"), "rad"),
        ("tracking error max |e|", get("tracking", "max_abs_error"), "rad"),
        ("voltage command min", get("voltage", "command_min"), "V"),
        ("voltage command max", get("voltage", "command_max"), "V"),
        ("voltage applied min", get("voltage", "applied_min"), "V"),
        ("voltage applied max", get("voltage", "applied_max"), "V"),
        ("observer angle error RMS", get("observer", "angle", "rms"), "rad"),
        ("observer angle error max", get("observer", "angle", "max_abs"), "rad"),
        ("observer velocity error RMS", get("observer", "velocity", "rms"), "rad/s"),
        ("observer velocity error max", get("observer", "velocity", "max_abs"), "rad/s"),
        ("perturbation time", get("perturbation", "time"), "s"),
        ("perturbation peak |e|", get("perturbation", "peak_abs_error"), "rad"),
        ("recovery band (absolute)", get("perturbation", "band"), "rad"),
        ("recovery time", get("perturbation", "recovery_time"), "s"),
        ("messages lost (recorder)", sum(lost.values()) if lost else None, ""),
        ("messages missing (inferred)", sum(d.get("missing") or 0 for d in data), ""),
        ("topics never published", sum(1 for d in data if d["count"] == 0), ""),
        ("realtime factor", get("loop_timing", "realtime_factor"), ""),
        ("angle publish period mean", get("loop_timing", "angle_publish_period", "mean"), "s"),
        ("angle publish period max", get("loop_timing", "angle_publish_period", "max"), "s"),
        ("angle latency mean", get("loop_timing", "angle_latency_mean_s"), "s"),
    ]


def _metrics(args, path):
    bag = _load(path)
    return bag, bag_metrics(
        bag, band=args.band, perturbation_time=args.perturbation_time, base=args.time_base
    )


def cmd_metrics(args) -> int:
    _, m = _metrics(args, args.bag)
    if args.json:
        print(json.dumps(m, indent=2))
        return 0
    print(f"bag: {m['bag']}{'' if m['complete'] else ' (not closed)'}")
    for label, value, unit in summary(m):
        print(f"  {label:<38}{_fmt(value, unit)}")
    if m["edges"]:
        print("  edges:   time [s]   step [rad]   settling [s]   overshoot [%]   sse [rad]")
        for e in m["edges"]:
            print(
                f"        {e['time']:9.4f}   {e['step']:+10.4f}   {_fmt(e['settling_time']):>12}"
                f"   {e['overshoot_pct']:13.3f}   {e['steady_state_error']:+.3e}"
            )
    return 0


def _default_out(bag_path: str, suffix: str) -> Path:
    path = Path(bag_path).resolve()
    base = path.parent if path.is_file() else path
    return base.parent / f"{base.name}_{suffix}"


def _labels(paths: list[str]) -> list[str]:
    names = [Path(p).resolve().name for p in paths]
    if len(set(names)) < len(names):
        return [f"{chr(65 + i)}: {n}" for i, n in enumerate(names)]
    return names


def cmd_plot(args) -> int:
    bags = [_load(path) for path in args.bag]
    if len(bags) == 1:
        out = Path(args.out) if args.out else _default_out(args.bag[0], "plots")
        from etv_bringup.plots import plot_bag

        paths = plot_bag(
            bags[0],
            out,
            base=args.time_base,
            perturbation_time=args.perturbation_time,
            band=args.band,
        )
    else:
        names = "_vs_".join(Path(p).resolve().name for p in args.bag[1:])
        out = Path(args.out) if args.out else _default_out(args.bag[0], f"vs_{names}")
        from etv_bringup.plots import plot_compare

        paths = plot_compare(bags, _labels(args.bag), out, base=args.time_base)
    for path in paths:
        print(path)
    return 0


def _csv_name(topic: str) -> str:
    return topic.strip("/").replace("/", "_") + ".csv"


def cmd_export(args) -> int:
    bag = _load(args.bag)
    out = Path(args.csv)
    out.mkdir(parents=True, exist_ok=True)
    t0 = bag.start_ns or 0
    for name, data in sorted(bag.topics.items()):
        path = out / _csv_name(name)
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            if data.values is not None:
                writer.writerow(["log_time_ns", "publish_time_ns", "t_s", "value"])
                for lt, pt, v in zip(data.log_time, data.publish_time, data.values):
                    writer.writerow([int(lt), int(pt), f"{(lt - t0) * 1e-9:.9f}", repr(float(v))])
            else:
                writer.writerow(
                    [
                        "log_time_ns",
                        "publish_time_ns",
                        "t_s",
                        "name",
                        "level",
                        "message",
                        "hardware_id",
                        "values",
                    ]
                )
                for lt, pt, msg in zip(data.log_time, data.publish_time, data.messages):
                    for st in getattr(msg, "status", []):
                        writer.writerow(
                            [
                                int(lt),
                                int(pt),
                                f"{(lt - t0) * 1e-9:.9f}",
                                st.name,
                                st.level,
                                st.message,
                                st.hardware_id,
                                ";".join(f"{kv.key}={kv.value}" for kv in st.values),
                            ]
                        )
        print(path)
    if contract.ANGLE in bag.topics:
        t, sig = aligned_signals(bag, args.time_base)
        names = sorted(sig)
        path = out / "signals.csv"
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["t_s"] + names)
            for i in range(t.size):
                writer.writerow([f"{t[i]:.9f}"] + [repr(float(sig[n][i])) for n in names])
        print(path)
    return 0


def cmd_compare(args) -> int:
    bag_a, ma = _metrics(args, args.bag1)
    bag_b, mb = _metrics(args, args.bag2)
    la, lb = _labels([args.bag1, args.bag2])
    if args.json:
        print(json.dumps({"a": ma, "b": mb}, indent=2))
    else:
        width = max(20, len(la), len(lb)) + 2
        print(f"  {'':<38}{la:>{width}}{lb:>{width}}")
        for (label, va, unit), (_, vb, _) in zip(summary(ma), summary(mb)):
            print(f"  {label:<38}{_fmt(va, unit):>{width}}{_fmt(vb, unit):>{width}}")
    out = Path(args.out) if args.out else _default_out(args.bag1, f"vs_{Path(args.bag2).name}")
    from etv_bringup.plots import plot_compare

    paths = plot_compare([bag_a, bag_b], [la, lb], out, base=args.time_base)
    print("\n".join(str(p) for p in paths), file=sys.stderr if args.json else sys.stdout)
    return 0


def _add_metric_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--band",
        type=float,
        default=SETTLING_BAND_FRACTION,
        help=f"settling band, fraction of each step, at least {SETTLING_BAND_MIN * 1e3:g} mrad "
        f"(default: {SETTLING_BAND_FRACTION}); the recovery band after a perturbation is "
        f"{RECOVERY_BAND * 1e3:g} mrad, absolute (etv_bringup.metrics)",
    )
    p.add_argument(
        "--perturbation-time",
        type=float,
        default=None,
        metavar="S",
        help="perturbation time [s from the start] (default: detected as a step "
        "in /etv/truth/disturbance)",
    )
    _add_time_base(p)


def _add_time_base(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--time-base",
        choices=TIME_BASES,
        default="auto",
        help="index: sample k is tick k (lockstep); publish: when each message was sent "
        "(publish_time); log: when the recorder got it (log_time); auto: index when "
        "log_time is simulated time, else publish when every message has one (default)",
    )


def cmd_reindex(args) -> int:
    from etv_bag.reindex import reindex

    done = reindex(args.bag)
    total = sum(done["counts"].values())
    state = "was complete" if done["had_footer"] else "was cut short"
    print(f"reindexed {done['file']} ({state}): {total} messages in {len(done['counts'])} topics")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="etv-bag",
        description=plain(__doc__.splitlines()[0]),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n".join(__doc__.splitlines()[2:10]),
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("info", help="topics, types, counts, rates, duration")
    p.add_argument("bag", metavar="BAG")
    p.set_defaults(func=cmd_info)
    p = sub.add_parser("metrics", help="control-performance figures")
    p.add_argument("bag", metavar="BAG")
    p.add_argument("--json", action="store_true", help="print JSON")
    _add_metric_options(p)
    p.set_defaults(func=cmd_metrics)
    p = sub.add_parser(
        "plot",
        help="PNG figures (paper's figures 3-8, observer error); with several bags, overlays",
    )
    p.add_argument("bag", metavar="BAG", nargs="+", help="one bag, or several to overlay")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="output directory (default: <BAG>_plots, or <BAG1>_vs_<BAG2> for an overlay)",
    )
    _add_metric_options(p)
    p.set_defaults(func=cmd_plot)
    p = sub.add_parser("export", help="CSV files")
    p.add_argument("bag", metavar="BAG")
    p.add_argument("--csv", metavar="DIR", required=True, help="output directory")
    _add_time_base(p)
    p.set_defaults(func=cmd_export)
    p = sub.add_parser("compare", help="two runs side by side")
    p.add_argument("bag1", metavar="BAG1")
    p.add_argument("bag2", metavar="BAG2")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--out", metavar="DIR", help="plot directory (default: <BAG1>_vs_<BAG2>)")
    _add_metric_options(p)
    p.set_defaults(func=cmd_compare)
    p = sub.add_parser(
        "reindex",
        help="rebuild summary, index, footer and metadata.yaml of a bag cut short "
        "(SIGKILL, power loss, disk full); the cut file is kept as <file>.cut",
    )
    p.add_argument("bag", metavar="BAG")
    p.set_defaults(func=cmd_reindex)
    return parser


@quiet_on_closed_pipe
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except BrokenPipeError:
        raise  # quiet_on_closed_pipe: the reader went away, not an error of the bag
    except (BagReadError, MetricsError, ReindexError, OSError) as exc:
        print(f"etv-bag: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
