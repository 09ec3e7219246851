"""``arnnedvsc replay BAG``: republish a bag's messages on their topics with the recorded timing.

The CDR bytes go out as they were recorded (``Publisher.publish(bytes)``: no deserialisation),
spaced by their log times divided by ``--rate``; each topic gets its recorded QoS
(reliability, durability: a latched path stays latched). ``--clock`` also publishes
``/clock`` with the bag's time (at ``--clock-hz``), for nodes with ``use_sim_time``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from arnnedvsc_ros.progress import ProgressLine

NAME = "replay"
HELP = "Republish a bag's messages on their topics with the recorded timing (like ros2 bag play)."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", metavar="BAG", help="bag directory")
    p.add_argument("--rate", type=float, default=1.0, help="speed factor (2 = twice as fast)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    p.add_argument("--loop", action="store_true", help="start again at the end (Ctrl-C stops)")
    p.add_argument("--clock", action="store_true", help="publish /clock with the bag's time")
    p.add_argument("--clock-hz", type=float, default=100.0, help="/clock rate (default 100)")
    p.add_argument("--delay", type=float, default=0.5,
                   help="seconds to wait after advertising, so subscribers can match")
    p.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                   help="before starting, wait (up to 30 s) until every topic has N subscribers")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--allow-outside", action="store_true",
                   help="read storage files that metadata.yaml places outside the bag folder "
                   "(absolute paths, .., symlinks out); refused by default")


def plan(bag: str | Path, topics: list[str] | None):
    """(info, selected topic summaries) of the bag; BagError when a topic is not in it."""
    from arnnedvsc_ros.bag.errors import BagError
    from arnnedvsc_ros.bag.reader import bag_info

    info = bag_info(bag)
    chosen = info.topics
    if topics:
        want = {t if t.startswith("/") else "/" + t for t in topics}
        names = {t.name for t in info.topics}
        missing = sorted(want - names)
        if missing:
            raise BagError(f"{bag}: no topic {', '.join(missing)}; topics: {', '.join(names)}")
        chosen = [t for t in info.topics if t.name in want]
    return info, chosen


def messages(files: list[Path], topics: set[str], warn=None):
    """(topic, log_time, raw CDR) over the files in order, each in log-time order, from
    checked chunks only: a damaged chunk is skipped and said (``warn``), never published."""
    from arnnedvsc_ros.bag import folder
    from arnnedvsc_ros.bag.chunks import DamagedChunk
    from arnnedvsc_ros.bag.errors import BagError
    from arnnedvsc_ros.bag.mcapindex import raw_messages

    for file in files:
        damaged: list[DamagedChunk] = []
        with folder.open_regular(file) as fh:
            stream = raw_messages(fh, topics, damaged)
            if stream is None:
                raise BagError(f"{file}: no chunk index to replay from; run `arnnedvsc bag "
                               f"reindex {file.parent}` to write one")
            yield from stream
        for d in damaged:
            (warn or _warn)(f"skipped damaged {d.where()}: its messages were not published")


def _warn(text: str) -> None:
    print(f"arnnedvsc replay: warning: {text}", file=sys.stderr)


def _qos(summary):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    offered = summary.qos[0] if summary.qos else {}
    best_effort = any(q.get("reliability") == "best_effort" for q in summary.qos)
    latched = bool(summary.qos) and all(q.get("durability") == "transient_local"
                                        for q in summary.qos)
    depth = max(int(offered.get("depth", 10) or 10), 100)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                      else ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def _publishers(node, chosen: list, clock: bool) -> dict:
    """A publisher per chosen topic that has a Python message class (the others are skipped,
    said on stderr); /clock not, when the replayed clock comes from the bag's time."""
    from arnnedvsc_ros.nodes.recorder import message_class

    pubs = {}
    for t in chosen:
        if clock and t.name == "/clock":
            continue  # the replayed clock comes from the bag's time instead
        try:
            cls = message_class(t.type)
        except (ImportError, AttributeError, ValueError):
            print(f"arnnedvsc replay: skipping {t.name}: no Python package for {t.type}",
                  file=sys.stderr)
            continue
        pubs[t.name] = node.create_publisher(cls, t.name, _qos(t))
    return pubs


def replay(bag: str | Path, *, rate: float = 1.0, topics: list[str] | None = None,
           loop: bool = False, clock: bool = False, clock_hz: float = 100.0,
           delay: float = 0.5, wait_for: int = 0, progress: bool = True) -> int:
    """Publish the bag; returns the number of messages published."""
    import rclpy
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    if rate <= 0:
        raise ValueError("--rate must be positive")
    info, chosen = plan(bag, topics)
    rclpy.init()
    sent = 0
    try:
        node = Node("arnnedvsc_replay")
        pubs = _publishers(node, chosen, clock)
        clock_pub = node.create_publisher(Clock, "/clock", 10) if clock else None
        if wait_for > 0:
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline and any(
                    p.get_subscription_count() < wait_for for p in pubs.values()):
                time.sleep(0.02)
        time.sleep(max(delay, 0.0))
        clock_step = int(1e9 / clock_hz) if clock and clock_hz > 0 else None
        total = sum(t.count for t in chosen if t.name in pubs)

        def publish_clock(ns: int) -> None:
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(int(ns), 1_000_000_000)
            clock_pub.publish(msg)

        line = ProgressLine() if progress else None
        while True:
            t_bag0 = None
            wall0 = 0.0
            next_clock = None
            for topic, log_ns, data in messages(info.files, set(pubs)):
                if t_bag0 is None:
                    t_bag0, wall0 = log_ns, time.monotonic()
                    next_clock = log_ns
                target = wall0 + (log_ns - t_bag0) / 1e9 / rate
                while True:  # sleep until the message is due, ticking /clock meanwhile
                    now = time.monotonic()
                    if clock_step is not None and next_clock is not None:
                        clock_due = wall0 + (next_clock - t_bag0) / 1e9 / rate
                        if clock_due <= min(target, now):
                            publish_clock(next_clock)
                            next_clock += clock_step
                            continue
                        wake = min(target, clock_due)
                    else:
                        wake = target
                    if now >= target:
                        break
                    time.sleep(min(wake - now, 0.05))
                pubs[topic].publish(data)
                sent += 1
                if line is not None:
                    line.show(f"  replay {sent}/{total}  bag time "
                              f"{(log_ns - t_bag0) / 1e9:8.3f} s")
            if not loop or t_bag0 is None:
                break
        if line is not None:
            line.end(f"  replayed {sent} messages")
        time.sleep(0.2)  # let the last reliable samples go out before the node is destroyed
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return sent


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.analysis.batch import check_bag_dir
    from arnnedvsc_ros.bag.folder import allow_outside

    allow_outside(args.allow_outside)
    from arnnedvsc_ros.bag.errors import BagError

    try:
        check_bag_dir(args.bag)  # not a bag (an output folder): say so, not "reindex"
        n = replay(args.bag, rate=args.rate, topics=args.topics, loop=args.loop,
                   clock=args.clock, clock_hz=args.clock_hz, delay=args.delay,
                   wait_for=args.wait_for_subscribers, progress=not args.quiet)
    except (BagError, ValueError) as exc:
        print(f"arnnedvsc replay: {exc}", file=sys.stderr)
        return 1
    print(f"published {n} messages")
    return 0
