"""A separate rclpy process with one /clock subscription (best effort, KEEP_LAST 1, as
ROS's clock QoS and `ros2 topic echo /clock` make). Prints one line for the
first message as "ready <stamp ns>", and spins until killed. Domain from ROS_DOMAIN_ID."""

import os
import sys

import rclpy
import rclpy.context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock


def main() -> None:
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST"
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    node = Node("clock_listener", context=ctx, enable_rosout=False)
    first = []

    def on_clock(m):
        if not first:
            first.append(m)
            print(f"ready {m.clock.sec * 1_000_000_000 + m.clock.nanosec}", flush=True)

    qos = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE,
                     history=HistoryPolicy.KEEP_LAST, depth=1)
    node.create_subscription(Clock, "/clock", on_clock, qos)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    while ctx.ok():
        ex.spin_once(timeout_sec=0.1)


if __name__ == "__main__":
    sys.exit(main())
