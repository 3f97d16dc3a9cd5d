"""rclpy on its own Context per test: nodes, an executor spun in a thread, deep reliable
QoS, and a recorder of every message a topic delivers.

The executor is rclpy's EventsExecutor and the recorder takes serialized messages
(raw=True), deserializing them after the run: a probe built on SingleThreadedExecutor
with deserialization in the callback took about 6,000 messages/s here, too slow to follow
a 12 s lockstep run on four topics; it lost the last few thousand messages of each topic
when the graph's nodes exited (they linger only graph.linger_s = 1 s for late readers)."""

from __future__ import annotations

import threading
import time

import rclpy
import rclpy.context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

# Deeper than the graph's own 10000, so that the probe never evicts a sample it has not
# taken yet.
PROBE_DEPTH = 20000


def deep_qos(depth: int = PROBE_DEPTH) -> QoSProfile:
    """Reliable, volatile, KEEP_LAST `depth`."""
    return QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
    )


def best_effort_qos(depth: int = 10) -> QoSProfile:
    """Best effort, volatile, KEEP_LAST `depth`: a reader that never holds a writer back."""
    return QoSProfile(
        reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
    )


class Ros:
    """One rclpy Context on `domain`, its nodes and one executor."""

    def __init__(self, domain: int):
        self.domain = domain
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.executor = EventsExecutor(context=self.ctx)
        self.nodes: list[Node] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.spin_errors: list[BaseException] = []

    def node(self, name: str, **kwargs) -> Node:
        kwargs.setdefault("enable_rosout", False)
        n = Node(name, context=self.ctx, **kwargs)
        self.executor.add_node(n)
        self.nodes.append(n)
        return n

    def start_spinning(self) -> None:
        if self._thread is not None:
            return

        def loop():
            while not self._stop.is_set() and self.ctx.ok():
                try:
                    self.executor.spin_once(timeout_sec=0.05)
                except BaseException as e:  # noqa: BLE001 - reported by the test
                    self.spin_errors.append(e)
                    return

        self._thread = threading.Thread(target=loop, name=f"rclpy-spin-{self.domain}", daemon=True)
        self._thread.start()

    def wait_future(self, future, timeout_s: float = 600.0):
        """The result of an rclpy future completed by the spinning thread (`timeout_s`
        only ends a hung call: procs.HANG_S)."""
        deadline = time.monotonic() + timeout_s
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError(f"no answer within {timeout_s} s")
            time.sleep(0.01)
        return future.result()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        try:
            self.executor.shutdown(timeout_sec=2.0)
        except Exception:  # noqa: BLE001 - teardown goes on
            pass
        for n in self.nodes:
            try:
                n.destroy_node()
            except Exception:  # noqa: BLE001
                pass
        self.ctx.try_shutdown()


class Recorder:
    """Keeps every message of the topics it subscribes to, in arrival order (serialized
    in the callback, deserialized on first access), with the monotonic time of the last
    arrival."""

    def __init__(self, node: Node):
        self.node = node
        self.raw: dict[str, list[bytes]] = {}
        self.types: dict[str, type] = {}
        self._decoded: dict[str, list] = {}
        self.subscriptions = {}
        self.last_arrival = time.monotonic()

    def subscribe(self, topic: str, msg_type, qos: QoSProfile | None = None) -> None:
        self.raw[topic] = []
        self.types[topic] = msg_type
        box = self.raw[topic]

        def callback(data, box=box):
            box.append(data)
            self.last_arrival = time.monotonic()

        self.subscriptions[topic] = self.node.create_subscription(
            msg_type, topic, callback, qos or deep_qos(), raw=True
        )

    def counts(self) -> dict[str, int]:
        return {t: len(m) for t, m in self.raw.items()}

    def messages(self, topic: str) -> list:
        """Every message received on `topic` so far, deserialized."""
        done = self._decoded.setdefault(topic, [])
        box = self.raw[topic]
        for data in box[len(done) : len(box)]:
            done.append(deserialize_message(data, self.types[topic]))
        return done

    def drain(self, quiet_s: float = 1.0, timeout_s: float = 15.0,
              expect: dict[str, int] | None = None) -> None:
        """Waits until the spinning thread has taken what DDS still holds. With `expect`
        ({topic: count}): until every such topic has its count, which ends the wait on an
        event whatever the machine's load; should one never get there (messages lost),
        once nothing has arrived for 10 s. Without: until no message has arrived for
        `quiet_s`, or `timeout_s` passed."""
        if expect is not None:
            while not all(len(self.raw[t]) >= c for t, c in expect.items()):
                if time.monotonic() - self.last_arrival >= 10.0:
                    return
                time.sleep(0.05)
            return
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if time.monotonic() - self.last_arrival >= quiet_s:
                return
            time.sleep(0.05)


class MatchedBefore:
    """Whether `subscription` had a matched writer before `event()` became true: a thread
    polls both every 10 ms (the match first, then the event) until the event, or stop().

    A best-effort reader is sent what its writers publish once they match; a probe that
    only matched after the plant's step 0 (Fast DDS was seen to learn of RustDDS's writers
    tens of seconds late on a busy machine: README, "Known limitations") may get nothing,
    on any machine, so a test may require best-effort samples only when this is true."""

    def __init__(self, subscription, event):
        self.result = False
        self._stop = threading.Event()

        def loop():
            while not self._stop.is_set():
                matched = subscription.get_publisher_count() >= 1
                if event():
                    return
                if matched:
                    self.result = True
                    return
                time.sleep(0.01)

        self._thread = threading.Thread(target=loop, name="matched-before", daemon=True)
        self._thread.start()

    def stop(self) -> bool:
        self._stop.set()
        self._thread.join(timeout=5.0)
        return self.result


def stamp_ns(stamp) -> int:
    """builtin_interfaces/Time as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec
