"""``arnnedvsc bag``: ``info DIR`` (a rosbag2-like summary) and ``reindex DIR`` (crash repair)."""

from __future__ import annotations

import argparse
import sys
from datetime import UTC, datetime

NAME = "bag"
HELP = "Inspect a recorded bag, or rebuild one whose recorder was killed."


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="bag_command", required=True, metavar="ACTION")
    info = sub.add_parser("info", help="summarise a bag directory like `ros2 bag info`")
    info.add_argument("directory", metavar="DIR")
    info.add_argument("--qos", action="store_true", help="also print each topic's offered QoS")
    info.add_argument("--no-verify", action="store_true",
                      help="do not check every chunk's CRC (faster on huge bags)")
    reindex = sub.add_parser("reindex", help="recover a crashed recording and write metadata.yaml")
    reindex.add_argument("directory", metavar="DIR")
    reindex.add_argument("--no-backup", action="store_true",
                         help="do not keep damaged originals as <file>.orig")
    for action in (info, reindex):
        action.add_argument("--allow-outside", action="store_true",
                            help="read storage files that metadata.yaml places outside the "
                            "bag folder (absolute paths, .., symlinks out); refused by default")


def _stamp(ns: int) -> str:
    when = datetime.fromtimestamp(ns / 1e9, tz=UTC).strftime("%b %d %Y %H:%M:%S.%f")
    return f"{when[:-3]} ({ns / 1e9:.9f})"


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def _print_info(directory: str, show_qos: bool, verify: bool = True) -> None:
    from arnnedvsc_ros.bag.reader import bag_info

    info = bag_info(directory, verify=verify)
    files = "\n".join(f"{'':19}{f.name}" for f in info.files).lstrip()
    print(f"Files:             {files}")
    print(f"Bag size:          {_size(info.size)}")
    print(f"Storage id:        {info.storage} (metadata version {info.version}, "
          f"ros_distro {info.ros_distro})")
    print(f"Compression:       {info.compression}")
    print(f"Duration:          {info.duration_ns / 1e9:.9f}s")
    print(f"Start:             {_stamp(info.start_ns)}")
    print(f"End:               {_stamp(info.end_ns)}")
    print(f"Messages:          {info.message_count}")
    for i, t in enumerate(info.topics):
        label = "Topic information: " if i == 0 else " " * 19
        print(f"{label}Topic: {t.name} | Type: {t.type} | Count: {t.count} | "
              f"Serialization Format: {t.serialization_format}")
        if show_qos:
            for q in t.qos:
                print(f"{'':21}QoS: {q.get('reliability')}, {q.get('durability')}, "
                      f"{q.get('history')} depth {q.get('depth')}")
    for key, value in info.custom_data.items():
        first = value.splitlines()[0] if value else ""
        more = " ..." if "\n" in value else ""
        print(f"Custom data:       {key}: {first}{more}")
    for name, data in info.records.items():
        print(f"Metadata record:   {name} ({', '.join(data)})")
    for warning in info.warnings:
        print(f"arnnedvsc bag info: warning: {warning}", file=sys.stderr)
    if info.warnings:
        print(f"arnnedvsc bag info: warning: `arnnedvsc bag reindex {directory}` rewrites the "
              "files without the damaged parts", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.analysis.batch import check_bag_dir
    from arnnedvsc_ros.bag.errors import BagError
    from arnnedvsc_ros.bag.folder import allow_outside

    allow_outside(args.allow_outside)
    try:
        # not a bag at all (an output folder): say so, rather than suggest a reindex
        check_bag_dir(args.directory)
        if args.bag_command == "info":
            _print_info(args.directory, args.qos, verify=not args.no_verify)
        else:
            from arnnedvsc_ros.bag.reindex import reindex

            print(reindex(args.directory, keep_original=not args.no_backup))
    except BagError as exc:
        print(f"arnnedvsc bag {args.bag_command}: {exc}", file=sys.stderr)
        return 1
    return 0
