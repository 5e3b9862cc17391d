"""player: replay a bag's recorded bytes with the original timing and QoS, and publish /clock.

Usage (what `scripts/replay.sh` runs; `ros2 run picker_bag player` takes the same options):
    player BAG [--rate R] [--loop] [--topics T ...] [--start S] [--delay D] [--step] [--no-clock]
           [--wait-for T ...] [--wait-timeout S]
or with ROS parameters: -p bag:=bags/NAME -p rate:=0.5 -p topics:=/a,/b ...

- Each topic is published with the recorded publishers' reliability and durability (so `/tf_static`
  is transient local again, with a queue deep enough for all its recorded messages).
- /clock: the bag's own /clock is replayed when it has one (a simulator's: header stamps and /clock
  stay in the same time base); otherwise /clock is synthesised from the log time at `clock_rate_hz`.
- `--wait-for T ...` holds playback until each listed topic has a matched subscriber (bounded by
  `--wait-timeout`): a fixed `--delay` either wastes time or, on a slow machine, loses the first messages.
- `--start S` skips S seconds, but first publishes the latched messages recorded before that point.
- Stepping: `--step` starts paused; Enter publishes the next message (`c` + Enter continues, `p` + Enter
  pauses). Services `~/pause` (std_srvs/SetBool: true pauses, false resumes) and `~/step` (Trigger).
The thin node delegates timing to picker_bag.playback.
"""

from __future__ import annotations

import itertools
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import rclpy
import rclpy.utilities
from picker_common.node_main import run_node
from picker_common.params import declare_params
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from picker_bag.node_params import PlayerParams, player_overrides, split_list
from picker_bag.playback import (
    CLOCK_TOPIC,
    PlaybackClock,
    PlaybackError,
    PlaybackOptions,
    PlaybackPlan,
    Prefetch,
    plan_topics,
)
from picker_bag.rclpy_conv import message_class, publisher_qos
from picker_bag.reader import BagReadError, iter_messages, read_info

# Sleep granularity while waiting for a message's due time (responsive to pause/step/shutdown), and the
# final stretch before a due time that is slept in short steps (Event.wait alone overshoots by ~1-4 ms
# when the executor thread holds the GIL).
_WAIT_SLICE_S = 0.02
_FINE_WAIT_S = 0.002
_FINE_SLEEP_S = 0.0002


class PlayerNode(Node):
    def __init__(self, overrides: Sequence[Parameter] = ()) -> None:
        super().__init__("player", parameter_overrides=list(overrides))
        self.cfg = declare_params(self, PlayerParams)
        if not self.cfg.bag:
            raise PlaybackError("no bag given (player BAG, or -p bag:=DIR)")
        self.bag = Path(self.cfg.bag)
        self.info = read_info(self.bag)
        topics = split_list(self.cfg.topics) or None
        self.options = PlaybackOptions(
            rate=self.cfg.rate,
            loop=self.cfg.loop,
            topics=topics,
            start_offset_s=self.cfg.start_s,
            clock_rate_hz=self.cfg.clock_rate_hz,
            publish_clock=self.cfg.clock,
            step=self.cfg.step,
        )
        self.plan: PlaybackPlan = plan_topics(self.info, self.options)
        self.pubs: dict[str, Publisher] = {}
        for t in self.plan.topics:
            try:
                # An action's feedback topic (Name_FeedbackMessage, no exported class) is not replayed.
                cls = message_class(t.msgtype, action_parts=False)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warning(f"not replaying {t.name}: type {t.msgtype} is not importable here")
                continue
            self.pubs[t.name] = self.create_publisher(cls, t.name, publisher_qos(t.qos, t.count))
        self.clock = PlaybackClock(self.options.rate, time.monotonic_ns)
        self.clock.anchor(self.plan.start_ns)
        if self.options.step:
            self.clock.pause()
        self._wake = threading.Event()
        self._step_tokens = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.published = 0
        self._started = threading.Event()  # until set (after delay/wait_for), /clock holds at the start
        self._clock_pub: Publisher | None = None
        if self.options.publish_clock and not self.plan.recorded_clock:
            self._clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, 10)
            self.create_timer(1.0 / self.options.clock_rate_hz, self._publish_clock)
        offered = {**self.pubs, **({CLOCK_TOPIC: self._clock_pub} if self._clock_pub else {})}
        wanted = split_list(self.cfg.wait_for)
        unknown = [t for t in wanted if t not in offered]
        if unknown:
            raise PlaybackError(f"parameter wait_for: {', '.join(unknown)} not published when replaying {self.bag}")
        self._wait_pubs = {t: offered[t] for t in wanted}
        self.create_service(SetBool, "~/pause", self._srv_pause)
        self.create_service(Trigger, "~/step", self._srv_step)
        clock_note = (
            "recorded /clock"
            if self.plan.recorded_clock
            else ("synthesised /clock" if self._clock_pub else "no /clock")
        )
        self.get_logger().info(
            f"replaying {self.bag} ({len(self.pubs)} topics, {self.info.duration_ns / 1e9:.2f} s at rate "
            f"{self.options.rate:g}, {clock_note}{', paused: Enter steps' if self.options.step else ''})"
        )
        # The playback thread must get the GIL back promptly when a message is due (default hand-over
        # interval 5 ms would show up as up to 5 ms of timing error while the executor thread runs).
        sys.setswitchinterval(0.0005)
        self._thread = threading.Thread(target=self._play, name="player", daemon=True)
        self._thread.start()
        if self.options.step and sys.stdin is not None and sys.stdin.isatty():
            threading.Thread(target=self._read_keys, name="player-keys", daemon=True).start()

    # ---- controls -------------------------------------------------------------------------------------
    def pause(self, paused: bool) -> None:
        with self._lock:
            if paused:
                self.clock.pause()
            else:
                self.clock.resume()
        self._wake.set()

    def step(self) -> None:
        with self._lock:
            self._step_tokens += 1
        self._wake.set()

    def _srv_pause(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.pause(bool(req.data))
        res.success, res.message = True, "paused" if req.data else "playing"
        return res

    def _srv_step(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self.step()
        res.success, res.message = True, "stepped"
        return res

    def _read_keys(self) -> None:
        for line in sys.stdin:
            cmd = line.strip().lower()
            if cmd == "c":
                self.pause(False)
            elif cmd == "p":
                self.pause(True)
            else:
                self.step()
            if self._stop.is_set():
                return

    def _publish_clock(self) -> None:
        if self._clock_pub is None:
            return
        ns = self.clock.bag_now_ns() if self._started.is_set() else self.plan.start_ns
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        self._clock_pub.publish(msg)

    # ---- playback thread ----------------------------------------------------------------------------
    def _wait_for_subscribers(self) -> None:
        """Hold playback until every `wait_for` publisher has matched a subscriber (bounded)."""
        deadline = time.monotonic() + self.cfg.wait_timeout_s
        while self._wait_pubs and not self._stop.is_set():
            missing = [t for t, pub in self._wait_pubs.items() if pub.get_subscription_count() == 0]
            if not missing:
                return
            if time.monotonic() > deadline:
                self.get_logger().warning(
                    f"no subscriber on {', '.join(missing)} after {self.cfg.wait_timeout_s:g} s: playing anyway"
                )
                return
            self._stop.wait(0.02)

    def _wait_until_due(self, t_ns: int) -> bool:
        """Block until `t_ns` (bag time) is due or a step token is available; False on shutdown."""
        while not self._stop.is_set():
            with self._lock:
                if self.clock.paused:
                    if self._step_tokens > 0:
                        self._step_tokens -= 1
                        self.clock.anchor(t_ns)  # time continues from the stepped message
                        return True
                    remaining = None
                else:
                    remaining = (self.clock.due_wall_ns(t_ns) - time.monotonic_ns()) / 1e9
            if remaining is not None and remaining <= 0.0:
                return True
            if remaining is not None and remaining < _FINE_WAIT_S:
                time.sleep(_FINE_SLEEP_S)  # the last ms: short sleeps, for sub-ms accuracy without spinning
                continue
            timeout = _WAIT_SLICE_S if remaining is None else min(remaining - _FINE_WAIT_S / 2, _WAIT_SLICE_S)
            self._wake.wait(timeout)
            self._wake.clear()
        return False

    def _messages(self, start_ns: int | None) -> Iterator[tuple[str, str, int, bytes]]:
        return iter_messages(self.bag, topics=list(self.pubs), start_ns=start_ns)

    def _play(self) -> None:
        try:
            if self.cfg.delay_s > 0.0:
                self._stop.wait(self.cfg.delay_s)
            self._wait_for_subscribers()
            latched = [t for t in self.plan.latched_topics if t in self.pubs]
            if latched and self.plan.start_ns > self.info.start_ns:
                for topic, _typ, t_ns, data in iter_messages(self.bag, topics=latched):
                    if t_ns >= self.plan.start_ns:
                        break
                    self.pubs[topic].publish(data)
            while not self._stop.is_set():
                ahead = Prefetch(self._messages(self.plan.start_ns))
                items = iter(ahead)
                first = next(items, None)  # opening the bag takes time: anchor only once data is there
                with self._lock:
                    self.clock.anchor(self.plan.start_ns)  # each loop starts at the start point, now
                self._started.set()
                try:
                    for topic, _typ, t_ns, data in itertools.chain([first] if first else [], items):
                        if not self._wait_until_due(t_ns):
                            return
                        self.pubs[topic].publish(data)
                        self.published += 1
                finally:
                    ahead.close()
                if not self.options.loop:
                    break
        except BagReadError as exc:
            self.get_logger().error(str(exc))
        finally:
            self.get_logger().info(f"player: published {self.published} messages")
            if self.cfg.exit_when_done and not self._stop.is_set():
                # Let reliable readers fetch the last samples before the publishers go away.
                time.sleep(0.3)
                self.context.try_shutdown()

    def destroy_node(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    non_ros = rclpy.utilities.remove_ros_args(argv)[1:]
    overrides = [Parameter(name, value=value) for name, value in player_overrides(non_ros)]

    def build() -> PlayerNode:
        try:
            return PlayerNode(overrides)
        except (PlaybackError, BagReadError) as exc:
            print(f"player: {exc}", file=sys.stderr)
            raise SystemExit(2) from None

    return run_node(build, argv)


if __name__ == "__main__":
    sys.exit(main())
