"""Across ROS distributions: the controller on Jazzy (a TurtleBot 4's) drives a robot of the Kilted simulator.

The controller node runs from ``build/jazzy-venv`` (``make jazzy``: the Jazzy rclpy wheels, Fast DDS
2.14, and only the robot-side packages); the simulator, the base station's feature aggregator and the
test's probe run on Kilted (Fast DDS 3), all over DDS in the test's domain. Kilted to Jazzy: the
clock, odometry, poses, bumper and ground colour; Jazzy to Kilted: ``cmd_vel`` (TwistStamped, as a
Jazzy TurtleBot 4's base subscribes it) and the controller's status. Judged by outcomes, not by DDS
timing: the controller reports driving, the robot covers a distance in simulated time, the commands the
simulator's side received are the policy's, the aggregator's speed feature shows the robot at the
policy's speed, and the Jazzy process stops cleanly with a final zero command.
"""
import json
import math
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from ros_system import AGGREGATOR, SIM, Probe, running_nodes, wait_until
from std_msgs.msg import Float32MultiArray, String

from swarm_interface.processes import die_with_parent
from swarm_interface.ros_messages import stamp_to_ns
from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW, OBS_DIM, OBS_LABELS, V_MAX, W_MAX
from swarmgail.ros_env import apply_ros_defaults
from turtlebot_controller.policy_runtime import load_policy, save_policy
from turtlebot_controller.status import status_topic

pytestmark = pytest.mark.ros

JAZZY_PYTHON = Path(__file__).resolve().parents[1] / "build" / "jazzy-venv" / "bin" / "python"
ROBOTS = 2
V, W = 0.2, 0.5
"""The policy's command (m/s, rad/s): a circle of 0.4 m radius, so the robot never stays at a wall."""
DISTANCE = 1.0
"""Metres robot 0 must cover (5 s of simulated time at V)."""
NS = 1_000_000_000
BOOTSTRAP_VARIABLES = ("LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE", "AMENT_PREFIX_PATH", "PYTHONPATH")
"""Set by this Kilted process (its ROS wheels' bootstrap, conftest.py's test interfaces): a Jazzy python
started with them loads Kilted's libraries and fails to import rclpy."""


def circling_policy(path) -> None:
    """An exported 10-64-64-2 policy whose mean action is always (V, W), whatever it sees."""
    rng = np.random.default_rng(0)
    weights = [rng.normal(size=(64, OBS_DIM)), rng.normal(size=(64, 64)), np.zeros((2, 64))]
    normalised = 2 * (np.array([V, W]) - ACTION_LOW) / (ACTION_HIGH - ACTION_LOW) - 1
    biases = [np.zeros(64), np.zeros(64), normalised]
    save_policy(path, weights=weights, biases=biases, activation="tanh", obs_labels=OBS_LABELS,
                action_low=ACTION_LOW, action_high=ACTION_HIGH, metadata={"test": "circling"})


def jazzy_env() -> dict[str, str]:
    """The Jazzy process's environment: this test's domain and localhost-only discovery (with the
    project's localhost Fast DDS profile, as ``swarmgail`` gives its nodes), without the Kilted paths."""
    env = apply_ros_defaults(dict(os.environ))
    for name in BOOTSTRAP_VARIABLES:
        env.pop(name, None)
    env.update(RMW_IMPLEMENTATION="rmw_fastrtps_cpp", PYTHONUNBUFFERED="1")
    return env


def path_length(odom: dict[int, tuple[float, float]]) -> float:
    """Metres along the recorded positions ({stamp ns: (x, y)}), in stamp order."""
    xy = np.array([odom[s] for s in sorted(odom)]).reshape(-1, 2)
    return float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0


@pytest.mark.skipif(not JAZZY_PYTHON.exists(), reason=f"no Jazzy venv at {JAZZY_PYTHON}: run `make jazzy`")
def test_jazzy_controller_drives_the_kilted_simulator_and_the_aggregator_sees_it(tmp_path):
    circling_policy(tmp_path / "policy")
    command = load_policy(tmp_path / "policy")(np.zeros(OBS_DIM))
    assert command.tolist() == pytest.approx([V, W], abs=1e-6) and V <= V_MAX and W <= W_MAX

    probe = Probe("jazzy_probe")
    odom: dict[int, tuple[float, float]] = {}
    probe.record("/robot_0/odom", Odometry, convert=lambda m: odom.__setitem__(
        stamp_to_ns(m.header.stamp.sec, m.header.stamp.nanosec), (m.pose.pose.position.x, m.pose.pose.position.y)))
    probe.record("/robot_0/cmd_vel", TwistStamped, convert=lambda m: (
        stamp_to_ns(m.header.stamp.sec, m.header.stamp.nanosec), m.twist.linear.x, m.twist.angular.z))
    probe.record(status_topic("/robot_0"), String, convert=lambda m: json.loads(m.data))
    probe.record("/swarm/features", Float32MultiArray, convert=lambda m: list(m.data))
    params = {"swarm_sim": {"robots": ROBOTS, "seed": 3, "cmd_vel_stamped": True, "rate_factor": 1.0},
              "feature_aggregator": {"robots": ROBOTS, "use_sim_time": True}}
    controller_args = {"robot": 0, "robots": "[0, 1]", "policy": str(tmp_path / "policy"), "use_sim_time": "true",
                       "scan_yaw": "0.0", "pose_freeze_timeout": "0.0"}  # the simulator's laser frame, exact poses
    cmd = [str(JAZZY_PYTHON), "-u", "-m", "turtlebot_controller.node", "--ros-args", "-r", "__ns:=/robot_0"]
    for name, value in controller_args.items():
        cmd += ["-p", f"{name}:={value}"]
    log_path = tmp_path / "jazzy_controller.log"
    controller = None
    try:
        with running_nodes([SIM, AGGREGATOR], params, tmp_path / "logs"), open(log_path, "wb") as log:
            controller = subprocess.Popen(cmd, cwd=tmp_path, env=jazzy_env(), stdin=subprocess.DEVNULL, stdout=log,
                                          stderr=subprocess.STDOUT, start_new_session=True,
                                          preexec_fn=die_with_parent)

            def running(what):
                def check() -> bool:
                    assert controller.poll() is None, f"the Jazzy controller exited: {log_path.read_text()[-3000:]}"
                    return what()
                return check
            wait_until(running(lambda: any(s.get("driving") for s in probe.received(status_topic("/robot_0")))),
                       120, "the Jazzy controller to report driving")
            wait_until(running(lambda: path_length(dict(odom)) >= DISTANCE), 120,
                       f"robot 0 to drive {DISTANCE} m")
            # the aggregator's mean speed over both robots (robot 1 stands) with robot 0 at the policy's speed
            wait_until(running(lambda: any(f[0] >= 0.9 * V / ROBOTS for f in probe.received("/swarm/features"))),
                       60, "the aggregator's average_speed to show robot 0 driving")
            controller.send_signal(signal.SIGINT)
            code = controller.wait(timeout=30)
            assert code == 0, f"the Jazzy controller stopped with {code}: {log_path.read_text()[-3000:]}"
            wait_until(lambda: probe.received("/robot_0/cmd_vel")[-1][1:] == (0.0, 0.0), 10,
                       "the final zero command")
        distance = path_length(dict(odom))
        cmds = probe.received("/robot_0/cmd_vel")
        policy_cmds = [c for c in cmds if math.isclose(c[1], command[0], abs_tol=1e-9)
                       and math.isclose(c[2], command[1], abs_tol=1e-9)]
        seconds = (max(odom) - policy_cmds[0][0]) / NS if policy_cmds else 0.0
        speeds = [f[0] for f in probe.received("/swarm/features")]
        print(f"Jazzy controller -> Kilted simulator: robot 0 drove {distance:.2f} m in {seconds:.1f} s of "
              f"simulated time from the first command; the Kilted side received {len(cmds)} cmd_vel (TwistStamped) "
              f"commands, {len(policy_cmds)} of them the policy's ({V:g} m/s, {W:g} rad/s); the aggregator's "
              f"average_speed over {ROBOTS} robots reached {max(speeds):.3f} m/s in {len(speeds)} feature vectors")
        assert distance >= DISTANCE
        assert len(policy_cmds) >= 10, cmds[-10:]  # at 10 Hz, over the >= 5 s it took to drive DISTANCE
        assert all(c in policy_cmds or (c[1] == 0.0 and abs(c[2]) <= W_MAX) for c in cmds), cmds  # or a stop/turn
    finally:
        if controller is not None and controller.poll() is None:
            controller.kill()
            controller.wait(timeout=10)
        probe.close()
    log_text = log_path.read_text()
    assert "inputs fresh, driving" in log_text, log_text
    assert "Traceback" not in log_text, log_text
