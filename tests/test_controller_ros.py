"""The controller node over real DDS: a lab robot's configuration against the simulator, stale inputs, hazards."""
import json
import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from ros_system import SIM, Probe, running_nodes, wait_until
from std_msgs.msg import String

from swarm_interface.ros_messages import stamp_to_ns
from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW, OBS_LABELS, V_MAX
from swarmgail.orchestrator import NodeSpec
from turtlebot_controller.hazards import hazard_vector_type
from turtlebot_controller.policy_runtime import save_policy

pytestmark = pytest.mark.ros

NS = 1_000_000_000
TIMEOUT = 0.5


def forward_policy(path) -> None:
    """An exported 10-64-64-2 policy whose mean action is always full speed, no turn."""
    rng = np.random.default_rng(0)
    weights = [rng.normal(size=(64, 10)), rng.normal(size=(64, 64)), np.zeros((2, 64))]
    biases = [np.zeros(64), np.zeros(64), np.array([1.0, 0.0])]  # normalised (1, 0) -> (V_MAX, 0)
    save_policy(path, weights=weights, biases=biases, activation="tanh", obs_labels=OBS_LABELS,
                action_low=ACTION_LOW, action_high=ACTION_HIGH, metadata={"test": "forward"})


def lab_robot(policy, robots: str = "[0, 1]") -> NodeSpec:
    """Robot 0 configured as lab robot ``tb4_0`` (Jazzy, best-effort sensors, vrpn_mocap poses), its
    odometry relayed by the test on ``/relay/odom``, everything else remapped to the simulator's topics."""
    remaps = {"/tb4_0/cmd_vel": "/robot_0/cmd_vel", "/tb4_0/scan": "/robot_0/scan",
              "/tb4_0/ground_color": "/robot_0/ground_color", "/tb4_0/bumper": "/robot_0/bumper",
              "/tb4_0/odom": "/relay/odom", "/vrpn_mocap/tb4_0/pose": "/vicon/robot_0/robot_0",
              "/vrpn_mocap/tb4_1/pose": "/vicon/robot_1/robot_1"}
    args = ["-r", "__ns:=/tb4_0"]
    for a, b in remaps.items():
        args += ["-r", f"{a}:={b}"]
    params = {"robot": 0, "robots": robots, "policy": str(policy), "namespace": "/tb4_{i}",
              "pose_topic": "/vrpn_mocap/tb4_{i}/pose", "cmd_vel_type": "twist_stamped", "sensor_qos": "sensor_data",
              "scan_yaw": "0.0", "pose_freeze_timeout": "0.0",  # the simulator's laser frame and exact poses
              "use_sim_time": "true", "input_timeout": str(TIMEOUT), "protection": "true"}
    for k, v in params.items():
        args += ["-p", f"{k}:={v}"]
    return NodeSpec("tb4_0", "turtlebot_controller.node", tuple(args))


def test_lab_robot_configuration_drives_the_simulator_and_stops_on_stale_odometry(tmp_path):
    forward_policy(tmp_path / "policy")
    probe = Probe("lab_probe")
    relay = probe.node.create_publisher(Odometry, "/relay/odom", qos_profile_sensor_data)
    relaying = [True]
    last_relayed = [0]

    def on_odom(msg: Odometry) -> None:
        if relaying[0]:
            relay.publish(msg)
            last_relayed[0] = stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
    probe.node.create_subscription(Odometry, "/robot_0/odom", on_odom, 100)
    probe.record("/robot_0/odom", Odometry, convert=lambda m: (stamp_to_ns(m.header.stamp.sec, m.header.stamp.nanosec),
                                                             m.twist.twist.linear.x))
    probe.record("/robot_0/cmd_vel", TwistStamped, convert=lambda m: (
        stamp_to_ns(m.header.stamp.sec, m.header.stamp.nanosec), m.twist.linear.x, m.twist.angular.z))
    probe.record("/tb4_0/turtlebot_controller/status", String, convert=lambda m: json.loads(m.data))
    sim = {"robots": 2, "cmd_vel_stamped": True, "seed": 3, "rate_factor": 1.0}
    try:
        with running_nodes([SIM, lab_robot(tmp_path / "policy")], {"swarm_sim": sim}, tmp_path / "logs"):
            def moving() -> bool:
                return any(v > 0.9 * V_MAX for _, v in probe.received("/robot_0/odom"))
            wait_until(moving, 60, "robot 0 to drive at the policy's speed")
            cmds = probe.received("/robot_0/cmd_vel")
            assert any(abs(v - V_MAX) < 1e-9 and w == 0.0 for _, v, w in cmds), cmds[-5:]
            # the odometry stops: the robot must stop within the timeout (judged by sim time)
            relaying[0] = False
            cut = last_relayed[0]
            wait_until(lambda: any(s["missing"] == ["odom"] for s in probe.received(
                "/tb4_0/turtlebot_controller/status")), 30, "the controller to report stale odometry")
            wait_until(lambda: probe.received("/robot_0/cmd_vel")[-1][0] > cut + 2 * NS, 30, "more commands")
        cmds = probe.received("/robot_0/cmd_vel")
        # a command decided more than the timeout after the last odometry (plus one 0.1 s step for a
        # message taken after the clock tick of its own stamp) is a stop
        late = [(t, v, w) for t, v, w in cmds if t > cut + int((TIMEOUT + 0.1) * NS)]
        assert late and all(v == 0.0 and w == 0.0 for _, v, w in late), late[:5]
        stale = [s for s in probe.received("/tb4_0/turtlebot_controller/status") if s["missing"]]
        assert stale[-1]["stamp"] * NS > cut + TIMEOUT * NS
        # the final stop on shutdown
        assert cmds[-1][1:] == (0.0, 0.0)
    finally:
        probe.close()
    log = (tmp_path / "logs" / "tb4_0.log").read_text()
    assert log.count("stopped: stale or no odom") == 1, log  # said once


@pytest.mark.skipif(hazard_vector_type() is None, reason="irobot_create_msgs not built: run `make interfaces`")
def test_hazard_detection_bump_starts_the_protection_layer(tmp_path):
    """The real message type, as a Create 3 publishes it, reaches the controller over DDS."""
    from irobot_create_msgs.msg import HazardDetection, HazardDetectionVector

    forward_policy(tmp_path / "policy")
    probe = Probe("hazard_probe")
    probe.record("/tb4_0/turtlebot_controller/status", String, convert=lambda m: json.loads(m.data))
    spec = lab_robot(tmp_path / "policy", robots="[0]")  # alone: no robot ahead to turn away from
    spec = NodeSpec(spec.name, spec.module, tuple(a.replace("/relay/odom", "/robot_0/odom") for a in spec.args))
    try:
        with running_nodes([SIM, spec], {"swarm_sim": {"robots": 1, "cmd_vel_stamped": True, "seed": 3}},
                           tmp_path / "logs"):
            def status():
                return probe.received("/tb4_0/turtlebot_controller/status")
            wait_until(lambda: any(s["driving"] for s in status()), 60, "the controller to drive")
            hazards = probe.publisher("/tb4_0/hazard_detection", HazardDetectionVector)
            cliff = HazardDetectionVector(detections=[HazardDetection(type=HazardDetection.CLIFF)])
            bump = HazardDetectionVector(detections=[HazardDetection(type=HazardDetection.STALL),
                                                     HazardDetection(type=HazardDetection.BUMP)])
            hazards.publish(cliff)
            seen = len(status())
            wait_until(lambda: len(status()) > seen + 2, 30, "two more seconds of status messages")
            assert all(s["events"] == 0 for s in status())  # a cliff is not a bump
            hazards.publish(bump)
            wait_until(lambda: any(s["events"] >= 1 and s["protecting"] for s in status()), 30,
                       "the protection layer to act on the bump")
    finally:
        probe.close()


def test_controller_refuses_a_missing_policy(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "turtlebot_controller.node", "--ros-args", "-p",
                           f"policy:={tmp_path / 'nothing'}"], capture_output=True, timeout=30)
    assert proc.returncode == 2
    assert b"no such file" in proc.stderr


def test_a_base_of_the_other_cmd_vel_type_a_foreign_pose_type_and_no_hazard_publisher_are_named(tmp_path):
    """A TurtleBot 4 on Jazzy hears TwistStamped; a controller fixed to Twist must not claim to drive it. A pose
    topic carrying another message type, a Create 3 whose hazards are not relayed, and a Create 3 whose
    reflexes are on (its motion_control node's parameters) are named in the status."""
    from rclpy.node import Node

    forward_policy(tmp_path / "policy")
    probe = Probe("graph_probe")
    base = Node("motion_control", namespace="/tb4_0", context=probe.context)  # the Create 3's, as it declares them
    base.declare_parameter("reflexes_enabled", True)
    base.declare_parameter("reflexes.REFLEX_BUMP", True)
    base.declare_parameter("reflexes.REFLEX_PROXIMITY_SLOWDOWN", True)
    probe.executor.add_node(base)
    probe.record("/tb4_0/turtlebot_controller/status", String, convert=lambda m: json.loads(m.data))
    probe.node.create_publisher(String, "/vrpn_mocap/tb4_1/pose", 10)  # an older receiver's own message type
    spec = lab_robot(tmp_path / "policy")
    spec = NodeSpec(spec.name, spec.module, tuple(
        a.replace("/relay/odom", "/robot_0/odom").replace("cmd_vel_type:=twist_stamped", "cmd_vel_type:=twist")
        .replace("/vrpn_mocap/tb4_1/pose:=/vicon/robot_1/robot_1", "/vrpn_mocap/tb4_1/pose:=/vrpn_mocap/tb4_1/pose")
        for a in spec.args) + ("-p", "graph_check_period:=0.5"))
    hazards = hazard_vector_type() is not None
    try:
        with running_nodes([SIM, spec], {"swarm_sim": {"robots": 2, "cmd_vel_stamped": True, "seed": 3}},
                           tmp_path / "logs"):
            def status():
                return probe.received("/tb4_0/turtlebot_controller/status")

            def warned(text: str) -> bool:
                return any(text in w for s in status() for w in s.get("warnings", ()))
            wait_until(lambda: any("does not hear it" in m for s in status() for m in s["missing"]), 60,
                       "the controller to name the cmd_vel type mismatch")
            wait_until(lambda: warned("/vrpn_mocap/tb4_1/pose carries std_msgs/msg/String"), 60,
                       "the foreign pose type to be named")
            if hazards:
                wait_until(lambda: warned("create3_republisher"), 60, "the missing hazard publisher to be named")
            wait_until(lambda: warned("reflexes are on (REFLEX_BUMP, REFLEX_PROXIMITY_SLOWDOWN)"), 60,
                       "the Create 3's reflexes to be named")
            assert not any(s["driving"] for s in status()), [s for s in status() if s["driving"]][:1]
    finally:
        probe.executor.remove_node(base)
        base.destroy_node()
        probe.close()
    log = (tmp_path / "logs" / "tb4_0.log").read_text()
    assert "does not hear it" in log and "std_msgs/msg/String" in log and log.count("reflexes are on") == 1


def test_the_pose_relay_feeds_controllers_one_pose_array_and_drops_an_occluded_subject(tmp_path):
    """Robot 1's receiver reports it occluded (an all-zero pose): the relay publishes it as NaN, and a controller
    reading the relay's array (its lidar from both robots' poses) stops and says which pose is missing."""
    from geometry_msgs.msg import PoseArray, PoseStamped

    forward_policy(tmp_path / "policy")
    probe = Probe("relay_probe")
    probe.record("/lab/poses", PoseArray, convert=lambda m: [(p.position.x, p.position.y) for p in m.poses])
    probe.record("/tb4_0/turtlebot_controller/status", String, convert=lambda m: json.loads(m.data))
    receiver = probe.node.create_publisher(PoseStamped, "/lab/tb4_1/pose", 10)
    visible = [True]

    def publish_robot_1() -> None:  # a motion-capture receiver at 10 Hz
        pose = PoseStamped()
        pose.header.frame_id = "world"
        pose.header.stamp = probe.node.get_clock().now().to_msg()
        if visible[0]:
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = 1.2, -0.4, 0.2
            pose.pose.orientation.w = 1.0
        receiver.publish(pose)
    probe.node.create_timer(0.1, publish_robot_1)
    relay = NodeSpec("pose_relay", "turtlebot_controller.pose_relay", (
        "-r", "/lab/tb4_0/pose:=/vicon/robot_0/robot_0", "-p", "robots:=[0, 1]", "-p", "pose_topic:=/lab/tb4_{i}/pose",
        "-p", "output_topic:=/lab/poses", "-p", "freeze_timeout:=0.0"))  # the simulator's poses are exact
    spec = lab_robot(tmp_path / "policy")
    spec = NodeSpec(spec.name, spec.module, tuple(a.replace("/relay/odom", "/robot_0/odom") for a in spec.args) + (
        "-p", "pose_array_topic:=/lab/poses"))
    try:
        with running_nodes([SIM, relay, spec], {"swarm_sim": {"robots": 2, "cmd_vel_stamped": True, "seed": 3}},
                           tmp_path / "logs"):
            def status():
                return probe.received("/tb4_0/turtlebot_controller/status")
            wait_until(lambda: any(s["driving"] for s in status()), 60, "the controller to drive on the relayed poses")
            assert any(a[1] == (1.2, -0.4) and np.isfinite(a[0]).all() for a in probe.received("/lab/poses"))
            visible[0] = False
            wait_until(lambda: any(not s["driving"] and "pose of robot 1" in s["missing"] for s in status()), 60,
                       "the controller to stop without robot 1's pose")
            wait_until(lambda: np.isnan(probe.received("/lab/poses")[-1][1]).all(), 30,
                       "the relay to publish robot 1 as unknown")
    finally:
        probe.close()
    assert (tmp_path / "logs" / "pose_relay.log").read_text().count("robot 1: all-zero pose") == 1
