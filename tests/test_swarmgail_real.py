"""``swarmgail real``: checks every robot's topics (naming a silent one) and records the session.

The simulator node stands in for two real robots and their motion-capture bridge.
"""
import subprocess
import sys

import pytest
from ros_system import SIM, running_nodes

from swarm_bags.reader import read_bag

pytestmark = pytest.mark.ros


def swarmgail_real(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "swarmgail.cli", "real", "--mission", "aggregation", *args],
                          capture_output=True, text=True, timeout=120)


def test_real_session_names_the_silent_robot(tmp_path):
    with running_nodes([SIM], {"swarm_sim": {"robots": 2, "seed": 1}}, tmp_path / "logs"):
        missing = swarmgail_real("--robots", "0,1,2", "--wait", "15")
    assert missing.returncode == 1, missing.stdout + missing.stderr
    assert "robot 2 silent: no pose, odom, scan" in missing.stderr
    assert "robot 0 silent" not in missing.stderr and "robot 1 silent" not in missing.stderr


@pytest.mark.slow
def test_real_session_records_the_live_robots(tmp_path):
    with running_nodes([SIM], {"swarm_sim": {"robots": 2, "seed": 1}}, tmp_path / "logs"):
        ok = swarmgail_real("--robots", "0,1", "--wait", "30", "--duration", "20", "--record", str(tmp_path / "bag"))
        assert ok.returncode == 0, ok.stdout + ok.stderr
        assert "every robot's pose, odom, scan alive" in ok.stdout
    bag = read_bag(tmp_path / "bag")
    assert bag.session.mission == "aggregation" and bag.session.n_robots == 2


def test_real_session_refuses_bad_robot_ids():
    result = swarmgail_real("--robots", "1,3")
    assert result.returncode == 2 and "0..N-1" in result.stderr


def test_a_lab_with_its_own_names_and_best_effort_robots_reaches_the_aggregator(tmp_path):
    """A robot named as in the TurtleBot 4 manual (``/robot1``) with a best-effort odometry (as a Create 3
    publishes it) and its own motion-capture topic: ``swarmgail real`` sees it alive and the aggregator's
    features follow its pose."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.qos import qos_profile_sensor_data
    from ros_system import Probe, wait_until
    from sensor_msgs.msg import LaserScan
    from std_msgs.msg import Float32MultiArray

    probe = Probe("lab_probe")
    probe.record("/swarm/features", Float32MultiArray, convert=lambda m: list(m.data))
    odom = probe.node.create_publisher(Odometry, "/robot1/odom", qos_profile_sensor_data)
    scan = probe.node.create_publisher(LaserScan, "/robot1/scan", qos_profile_sensor_data)
    pose = probe.node.create_publisher(PoseStamped, "/mocap/first/pose", qos_profile_sensor_data)

    def publish() -> None:
        stamp = probe.node.get_clock().now().to_msg()
        o, s, p = Odometry(), LaserScan(), PoseStamped()
        o.header.stamp = s.header.stamp = p.header.stamp = stamp
        o.twist.twist.linear.x = 0.2
        p.pose.position.x, p.pose.position.y, p.pose.orientation.w = 0.7, -0.3, 1.0
        odom.publish(o)
        scan.publish(s)
        pose.publish(p)
    probe.node.create_timer(0.1, publish)
    try:
        real = subprocess.Popen([sys.executable, "-m", "swarmgail.cli", "real", "--mission", "aggregation",
                                 "--robots", "0", "--namespace", "/robot1", "--pose-topic", "/mocap/first/pose",
                                 "--wait", "30", "--duration", "600"], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        try:
            wait_until(lambda: len(probe.received("/swarm/features")) >= 2 or real.poll() is not None, 90,
                       "the aggregator's features from the lab robot")
        finally:
            real.send_signal(2)
            out = real.communicate(timeout=60)[0]
        assert len(probe.received("/swarm/features")) >= 2, out
    finally:
        probe.close()
    assert "robots [0] at /robot1" in out and "ROS_DOMAIN_ID=" in out, out
    assert "every robot's pose, odom, scan alive" in out, out


def test_per_robot_names_must_match_the_robots():
    result = swarmgail_real("--robots", "0,1", "--namespace", "/robot1,/robot2,/robot3")
    assert result.returncode == 2 and "one per robot" in result.stderr


def test_recording_under_other_names_is_refused_with_the_reason(tmp_path):
    result = swarmgail_real("--robots", "0", "--namespace", "/robot1", "--record", str(tmp_path / "bag"))
    assert result.returncode == 2 and "records the interface's names" in result.stderr, result.stderr
