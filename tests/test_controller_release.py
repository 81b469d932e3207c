"""The behaviours node releases a robot a controller drives, and takes it back when the controller leaves."""
import json
import signal
import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from ros_system import BEHAVIORS, SIM, Probe, arena_path, running_nodes, wait_until
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW, OBS_LABELS
from turtlebot_controller.policy_runtime import save_policy

pytestmark = pytest.mark.ros


def still_policy(path) -> None:
    """An exported policy whose mean action is always (0, 0): any motion of its robot comes from elsewhere."""
    weights = [np.zeros((8, 10)), np.zeros((2, 8))]
    biases = [np.zeros(8), np.array([-1.0, 0.0])]  # normalised (-1, 0) -> (0 m/s, 0 rad/s)
    save_policy(path, weights=weights, biases=biases, activation="tanh", obs_labels=OBS_LABELS,
                action_low=ACTION_LOW, action_high=ACTION_HIGH)


def test_behaviours_node_releases_the_robot_a_controller_drives(tmp_path):
    still_policy(tmp_path / "policy")
    common = {"robots": 2, "arena_file": arena_path("full_speed"), "seed": 4}
    params = {"swarm_sim": {**common, "rate_factor": 2.0},
              "swarm_behaviors": {**common, "use_sim_time": True, "release_period": 0.5}}
    probe = Probe("release_probe")
    clock = []
    probe.record("/clock", Clock, convert=lambda m: clock.append(m.clock.sec + m.clock.nanosec * 1e-9))
    for i in range(2):
        probe.record(f"/robot_{i}/cmd_vel", Twist, convert=lambda m: (clock[-1] if clock else 0.0, m.linear.x))
    try:
        with running_nodes([SIM, BEHAVIORS], params, tmp_path / "logs") as supervisor:
            command = probe.publisher("/swarm/command", String)
            command.publish(String(data=json.dumps({"behavior": "random", "robots": "all"})))
            wait_until(lambda: any(v > 0 for _, v in probe.received("/robot_0/cmd_vel")), 30, "robot 0 to drive")
            ctl = subprocess.Popen([sys.executable, "-m", "swarmgail.cli", "controller", "--policy",
                                    str(tmp_path / "policy"), "--robot", "0", "--swarm", "2",
                                    "--log-dir", str(tmp_path / "ctl")], stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT)
            behaviours_log = next(p for p in supervisor.processes if p.name == "swarm_behaviors").log_path
            wait_until(lambda: "robot_0: released" in behaviours_log.read_text(), 40, "robot 0 to be released")
            released_at = clock[-1]
            probe.clear("/robot_0/cmd_vel")

            def after_release(topic):
                # a message the behaviours node sent just before the release may still be in flight
                return [(t, v) for t, v in probe.received(topic) if t > released_at + 0.5]
            # the probe discovers the controller's publisher on its own schedule: wait for its commands
            wait_until(lambda: len(after_release("/robot_0/cmd_vel")) >= 20 and clock[-1] > released_at + 3.0,
                       60, "20 commands on robot 0 over 3 s of simulated time after the release")
            # the controller alone publishes robot 0's commands (its policy: stand still) ...
            during = after_release("/robot_0/cmd_vel")
            assert all(v == 0.0 for _, v in during), during[-10:]
            # ... while the behaviours node drives robot 1 at random
            assert any(v > 0 for _, v in after_release("/robot_1/cmd_vel"))
            ctl.send_signal(signal.SIGINT)
            out = ctl.communicate(timeout=60)[0].decode()
            assert ctl.returncode == 0, out
            wait_until(lambda: "taken back" in behaviours_log.read_text(), 30, "robot 0 to be taken back")
            probe.clear("/robot_0/cmd_vel")
            wait_until(lambda: len(probe.received("/robot_0/cmd_vel")) > 5, 30, "the behaviours node's commands")
            # taken back standing still, not in its old random walk
            assert all(v == 0.0 for _, v in probe.received("/robot_0/cmd_vel"))
    finally:
        probe.close()
