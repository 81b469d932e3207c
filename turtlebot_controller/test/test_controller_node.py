"""The controller node drives a simulated TurtleBot 4 with an exported policy, over real DDS."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor

from swarm_sim_node.robot_model import ACTION_HIGH, ACTION_LOW, OBS_LABELS, V_MAX
from turtlebot_controller.policy_runtime import save_policy

pytestmark = pytest.mark.ros


def forward_policy(path) -> None:
    """An exported 10-64-64-2 policy whose mean action is always full speed, no turn."""
    rng = np.random.default_rng(0)
    weights = [rng.normal(size=(64, 10)), rng.normal(size=(64, 64)), np.zeros((2, 64))]
    biases = [np.zeros(64), np.zeros(64), np.array([1.0, 0.0])]  # normalised (1, 0) -> (V_MAX, 0)
    save_policy(path, weights=weights, biases=biases, activation="tanh", obs_labels=OBS_LABELS,
                action_low=ACTION_LOW, action_high=ACTION_HIGH, metadata={"test": "forward"})


def start(module: str, *params: str) -> subprocess.Popen:
    args = [sys.executable, "-m", module, "--ros-args"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=dict(os.environ))


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def test_controller_runs_exported_policy_on_simulated_robot(tmp_path):
    forward_policy(tmp_path / "policy")
    sim = start("swarm_sim_node.node", "robots:=1", "rate_factor:=2.0", "seed:=3")
    ctl = start("turtlebot_controller.node", "robot:=0", f"policy:={tmp_path / 'policy'}", "use_sim_time:=true",
                "protection:=false")
    odom, cmds = [], []
    rclpy.init()
    node = rclpy.create_node("controller_test_probe")
    node.create_subscription(Odometry, "/robot_0/odom", lambda m: odom.append(
        (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.pose.pose.position.x, m.pose.pose.position.y,
         m.twist.twist.linear.x)), 50)
    node.create_subscription(Twist, "/robot_0/cmd_vel", lambda m: cmds.append((m.linear.x, m.angular.z)), 50)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        def travelled() -> float:
            moving = [o for o in odom if o[3] > 0.9 * V_MAX]
            return np.hypot(odom[-1][1] - moving[0][1], odom[-1][2] - moving[0][2]) if moving else 0.0

        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (cmds and travelled() > 0.25):
            executor.spin_once(timeout_sec=0.1)
            assert sim.poll() is None and ctl.poll() is None, (sim.stderr.read() if sim.poll() is not None
                                                               else ctl.stderr.read()).decode()
        assert cmds, "the controller published no commands"
        # the numpy runtime's mean action: full speed ahead, no turn
        np.testing.assert_allclose(cmds[-1], (V_MAX, 0.0), atol=1e-6)
        moving = [o for o in odom if o[3] > 0.9 * V_MAX]
        assert moving, "the robot never reached the policy's speed"
        t0, x0, y0, _ = moving[0]
        t1, x1, y1, _ = odom[-1]
        # it drives straight at full speed (until a wall, which is not on the scan, may stop it)
        assert 0.25 < np.hypot(x1 - x0, y1 - y0) <= V_MAX * (t1 - t0) + 1e-6
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.shutdown()
        stop(ctl)
        stop(sim)
    assert ctl.returncode == 0 and sim.returncode == 0


def test_controller_refuses_a_missing_policy(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "turtlebot_controller.node", "--ros-args", "-p",
                           f"policy:={tmp_path / 'nothing'}"], capture_output=True, timeout=30)
    assert proc.returncode == 2
    assert b"no such file" in proc.stderr
