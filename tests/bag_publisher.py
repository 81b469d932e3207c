"""A tiny real publisher of the interface topics, run as its own process by the bag tests.

Every round (``--rate`` per second of wall time) it publishes one message on each
interface topic of ``--robots`` robots, carrying the round number r where the type
allows it (odom/pose x = r, cmd_vel v = r / 1000, features[0] = r, reward = r,
/clock = r * 0.1 s, JSON strings {"round": r}), and appends ``{"round": r, "wall": ns}``
to ``--log`` after the round. Before the first round it waits until every topic has
a subscriber (so a recorder that has started sees every message). With ``--rounds``
it stops publishing after that many rounds, logs ``{"done": true}`` and idles until
SIGINT/SIGTERM.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool, Float32, Float32MultiArray, String, UInt8

SESSION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--robots", type=int, default=2)
    p.add_argument("--rate", type=float, default=20.0)
    p.add_argument("--rounds", type=int, default=None)
    p.add_argument("--log", required=True)
    p.add_argument("--session", default=None, help="JSON of a session to publish latched on /swarm/session")
    a = p.parse_args()
    rclpy.init()
    node = Node("bag_test_publisher")
    pubs = {"/clock": node.create_publisher(Clock, "/clock", 10),
            "/swarm/features": node.create_publisher(Float32MultiArray, "/swarm/features", 10),
            "/swarm/reward": node.create_publisher(Float32, "/swarm/reward", 10),
            "/swarm/command": node.create_publisher(String, "/swarm/command", 10),
            "/swarm/command_status": node.create_publisher(String, "/swarm/command_status", 10)}
    for i in range(a.robots):
        pubs[f"/robot_{i}/odom"] = node.create_publisher(Odometry, f"/robot_{i}/odom", 10)
        pubs[f"/vicon/robot_{i}/robot_{i}"] = node.create_publisher(PoseStamped, f"/vicon/robot_{i}/robot_{i}", 10)
        pubs[f"/robot_{i}/cmd_vel"] = node.create_publisher(Twist, f"/robot_{i}/cmd_vel", 10)
        pubs[f"/robot_{i}/bumper"] = node.create_publisher(Bool, f"/robot_{i}/bumper", 10)
        pubs[f"/robot_{i}/ground_color"] = node.create_publisher(UInt8, f"/robot_{i}/ground_color", 10)
    if a.session:
        session_pub = node.create_publisher(String, "/swarm/session", SESSION_QOS)
        session_pub.publish(String(data=a.session))
    log = open(a.log, "a", buffering=1)
    try:
        deadline = time.monotonic() + 60
        while any(pub.get_subscription_count() == 0 for pub in pubs.values()):
            if time.monotonic() > deadline:
                print("no subscriber within 60 s", file=sys.stderr)
                return 3
            rclpy.spin_once(node, timeout_sec=0.05)
        r = 0
        period = 1.0 / a.rate
        next_t = time.monotonic()
        while a.rounds is None or r < a.rounds:
            t = r * 0.1
            stamp = node.get_clock().now().to_msg()
            stamp.sec, stamp.nanosec = int(t), int(round((t - int(t)) * 1e9))
            clock = Clock()
            clock.clock = stamp
            pubs["/clock"].publish(clock)
            for i in range(a.robots):
                odom = Odometry()
                odom.header.stamp = stamp
                odom.pose.pose.position.x = float(r)
                pubs[f"/robot_{i}/odom"].publish(odom)
                pose = PoseStamped()
                pose.header.stamp = stamp
                pose.pose.position.x = float(r)
                pubs[f"/vicon/robot_{i}/robot_{i}"].publish(pose)
                twist = Twist()
                twist.linear.x = r / 1000.0
                pubs[f"/robot_{i}/cmd_vel"].publish(twist)
                pubs[f"/robot_{i}/bumper"].publish(Bool(data=bool(r % 2)))
                pubs[f"/robot_{i}/ground_color"].publish(UInt8(data=r % 3))
            pubs["/swarm/features"].publish(Float32MultiArray(data=[float(r)] * 23))
            pubs["/swarm/reward"].publish(Float32(data=float(r)))
            pubs["/swarm/command"].publish(String(data=json.dumps({"round": r})))
            pubs["/swarm/command_status"].publish(String(data=json.dumps({"round": r})))
            log.write(json.dumps({"round": r, "wall": time.time_ns()}) + "\n")
            r += 1
            next_t += period
            while (wait := next_t - time.monotonic()) > 0:
                rclpy.spin_once(node, timeout_sec=wait)
        log.write(json.dumps({"done": True, "rounds": r}) + "\n")
        while True:
            rclpy.spin_once(node, timeout_sec=0.2)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        log.close()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
