"""``ros2 bag play BAG`` (``ros2 run tail_ilc_bags replay``) with rosbag2's options:
the recorded serialized messages at their recorded timing (scaled by --rate), with the
recorded QoS, on the recorded topics (--remap old:=new, or --ros-args -r); --topics,
--regex, --exclude-topics, --exclude-regex choose them; --start-offset and
--playback-duration and --playback-until-sec|nsec cut the bag (the later end, as
rosbag2);
--qos-profile-overrides-path replaces a topic's QoS; --clock publishes /clock in the
bag's time, so nodes
with use_sim_time replay in it; -p starts paused (space toggles in a terminal); -l
loops. Works on bag directories and bare .mcap files from any writer; unknown types
are skipped with a warning."""
from __future__ import annotations

import argparse
import re
import select
import sys
import termios
import threading
import time
import tty

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from tail_ilc_bags.bag_reader import (
    CorruptBag,
    bag_files,
    file_summary,
    merged_topics,
    read_messages,
)
from tail_ilc_bags.playback_clock import PlaybackClock
from tail_ilc_bags.qos_overrides import read_overrides
from tail_ilc_bags.recorder import message_class


def recorded_qos(profiles: list[dict]) -> QoSProfile:
    """The QoS to replay with: reliable / transient-local only if every recorded
    publisher offered it (as ros2 bag play does)."""
    reliable = bool(profiles) and all(p.get("reliability") in (1, "reliable")
                                      for p in profiles)
    latched = bool(profiles) and all(p.get("durability") in (1, "transient_local")
                                     for p in profiles)
    depth = max([int(p.get("depth", 10) or 10) for p in profiles] or [10])
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(depth, 10),
                      reliability=ReliabilityPolicy.RELIABLE if reliable or not profiles
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text} must be > 0")
    return value


def _not_negative(text: str) -> float:
    value = float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text} must be >= 0")
    return value


def parser() -> argparse.ArgumentParser:
    """rosbag2 jazzy's play options (ros2bag/verb/play.py) that apply to topics."""
    p = argparse.ArgumentParser(prog="ros2 bag play", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bag", help="Bag to open (directory or .mcap file)")
    p.add_argument("-s", "--storage", default="", choices=["", "mcap"],
                   help="Storage implementation of bag (detected)")
    p.add_argument("-r", "--rate", type=_positive, default=1.0,
                   help="rate at which to play back messages. Valid range > 0.0.")
    p.add_argument("--topics", default=[], metavar="topic", nargs="+",
                   help="Space-delimited list of topics to play.")
    p.add_argument("-e", "--regex", default="", help="Play only topics matches with regular "
                   "expression.")
    p.add_argument("-x", "--exclude-regex", default="", help="regular expressions to exclude "
                   "topics from replay.")
    p.add_argument("--exclude-topics", default=[], metavar="topic", nargs="+",
                   help="Space-delimited list of topics not to play.")
    p.add_argument("-l", "--loop", action="store_true", help="enables loop playback")
    p.add_argument("--remap", "-m", default=[], nargs="+", help="list of topics to be "
                   "remapped: in the form \"old_topic1:=new_topic1 old_topic2:=new_topic2\"")
    p.add_argument("--clock", type=_positive, nargs="?", const=40, default=0,
                   help="Publish to /clock at a specific frequency in Hz, to act as a ROS "
                   "Time Source. Defaults to not publishing.")
    p.add_argument("-d", "--delay", type=_not_negative, default=0.0,
                   help="Sleep duration before play (each loop), in seconds.")
    p.add_argument("--playback-duration", type=float, default=-1.0, help="Playback "
                   "duration, in seconds. Negative durations mark an infinite playback.")
    p.add_argument("--disable-keyboard-controls", action="store_true",
                   help="disables keyboard controls for playback")
    p.add_argument("-p", "--start-paused", action="store_true",
                   help="Start the playback player in a paused state.")
    p.add_argument("--start-offset", type=_not_negative, default=0.0,
                   help="Start the playback player this many seconds into the bag file.")
    until = p.add_mutually_exclusive_group()
    until.add_argument("--playback-until-sec", type=float, default=-1.0, help="Playback "
                       "until timestamp, expressed in seconds since epoch. Mutually "
                       "exclusive argument with `--playback-until-nsec`. A negative value "
                       "disables this feature. Default is %(default)f.")
    until.add_argument("--playback-until-nsec", type=int, default=-1, help="Playback "
                       "until timestamp, expressed in nanoseconds since epoch. Mutually "
                       "exclusive argument with `--playback-until-sec`. A negative value "
                       "disables this feature. Default is %(default)s.")
    p.add_argument("--qos-profile-overrides-path", default=None, help="Path to a yaml file "
                   "defining overrides of the QoS profile for specific topics.")
    p.add_argument("--wait-subscribers", type=float, default=1.0, help="seconds to let "
                   "subscribers match before the first message (this player's)")
    return p


def parse_args(argv):
    p = parser()
    args = p.parse_args(argv)
    args.remaps = {}
    for pair in args.remap:
        old, sep, new = pair.partition(":=")
        if not sep or not old or not new:
            p.error(f"--remap {pair!r} is not old_topic:=new_topic")
        args.remaps[old] = new
    for flag, pattern in (("--regex", args.regex), ("--exclude-regex", args.exclude_regex)):
        try:
            re.compile(pattern)
        except re.error as exc:
            p.error(f"{flag} {pattern!r} is not a regular expression: {exc}")
    try:
        args.qos_overrides = read_overrides(args.qos_profile_overrides_path)
    except ValueError as exc:
        p.error(str(exc))
    args.until_ns = args.playback_until_nsec if args.playback_until_nsec >= 0 else (
        int(round(args.playback_until_sec * 1e9)) if args.playback_until_sec >= 0 else None)
    return args


def plays(name: str, args) -> bool:
    """rosbag2's play filter: --topics or --regex (default every topic), less the
    excluded ones."""
    if args.topics or args.regex:
        if name not in args.topics and not (args.regex and re.search(args.regex, name)):
            return False
    if name in args.exclude_topics:
        return False
    return not (args.exclude_regex and re.search(args.exclude_regex, name))


class Keyboard:
    """Space toggles pause when stdin is a terminal (rosbag2's keyboard control)."""

    def __init__(self, clock: PlaybackClock, enabled: bool):
        self.clock, self.saved = clock, None
        if enabled and sys.stdin.isatty():
            self.saved = termios.tcgetattr(sys.stdin)
            tty.setcbreak(sys.stdin)
            threading.Thread(target=self._read, daemon=True).start()
            print("Press SPACE for Pause/Resume", flush=True)

    def _read(self) -> None:
        while self.saved is not None:
            if select.select([sys.stdin], [], [], 0.2)[0] and sys.stdin.read(1) == " ":
                print("Paused" if self.clock.toggle() else "Resumed", flush=True)

    def close(self) -> None:
        if self.saved is not None:
            termios.tcsetattr(sys.stdin, termios.TCSADRAIN, self.saved)
            self.saved = None


def play_until_ns(start_ns: int, duration_s: float, until_ns: int | None) -> int | None:
    """The last bag time [ns] played (None: to the end), as rosbag2's player sets it
    (configure_play_until_timestamp): with a duration >= 0 or an until time, the later of
    start + duration and until; a duration of 0 plays nothing (0)."""
    if duration_s < 0 and until_ns is None:
        return None
    from_duration = 0 if duration_s == 0 else start_ns + int(duration_s * 1e9)
    return max(from_duration, until_ns if until_ns is not None else -1)


def play_once(args, node, publishers, clock_pub, start_ns: int) -> int:
    """One pass over the bag from ``start_ns``; the messages published."""
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    clock = PlaybackClock(start_ns, args.rate, paused=args.start_paused)
    keyboard = Keyboard(clock, not args.disable_keyboard_controls)
    end_ns = play_until_ns(start_ns, args.playback_duration, args.until_ns)
    period, next_tick, count = 1.0 / args.clock if args.clock else None, 0.0, 0

    def wait_until(bag_ns: int) -> None:
        nonlocal next_tick
        while True:
            if clock_pub is not None and time.monotonic() >= next_tick:
                now = clock.now_ns()
                clock_pub.publish(Clock(clock=Time(sec=now // 10**9, nanosec=now % 10**9)))
                next_tick = time.monotonic() + period
            wait = clock.wait_s(bag_ns)
            if wait <= 0:
                return
            time.sleep(min(wait, 0.05, period or 0.05))

    try:
        for msg in read_messages(args.bag, set(publishers)):
            if msg.log_time_ns < start_ns:
                continue
            if end_ns is not None and (end_ns == 0 or msg.log_time_ns > end_ns):
                break
            wait_until(msg.log_time_ns)
            publishers[msg.topic].publish(msg.data)
            count += 1
    finally:
        keyboard.close()
    return count


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    # the player's own options end at --ros-args (rcl would take --remap's old:=new)
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    args = parse_args(own)
    try:
        summaries = [file_summary(file) for file in bag_files(args.bag)]
        topics = merged_topics(summaries)
        first = min((s.start_ns for s in summaries if s.message_count), default=0)
    except (OSError, ValueError) as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 2
    rclpy.init(args=argv[:1] + argv[1 + len(own):])
    node = rclpy.create_node("rosbag2_player")
    publishers = {}
    for name, topic in topics.items():
        if not plays(name, args):
            continue
        try:
            publishers[name] = node.create_publisher(
                message_class(topic.type), args.remaps.get(name, name),
                args.qos_overrides.get(name) or recorded_qos(topic.qos))
        except (ImportError, AttributeError, ValueError) as exc:
            node.get_logger().warning(f"skipping {name}: unknown type {topic.type} ({exc})")
    clock_pub = None
    if args.clock:
        from rosgraph_msgs.msg import Clock
        clock_pub = node.create_publisher(Clock, "/clock", 1)
    count, code = 0, 0
    try:
        time.sleep(args.wait_subscribers)
        while True:
            time.sleep(args.delay)
            count += play_once(args, node, publishers, clock_pub,
                               first + int(args.start_offset * 1e9))
            if not args.loop:
                break
        time.sleep(0.2)  # let reliable deliveries finish
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except CorruptBag as exc:  # what came before the bad chunk was played; not the rest
        print(f"replay: stopped: {exc}", file=sys.stderr, flush=True)
        code = 3
    finally:
        print(f"replayed {count} messages from {args.bag}", flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
