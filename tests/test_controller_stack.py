"""A swarm of controller nodes (one per robot, over DDS) driving the simulator node, judged by sim time.

The stack's return is compared with the in-process evaluation of the same policy and
seed (:func:`gail_trainer.rollouts.run_policy`). The stack cannot act exactly like the
in-process loop: a controller's tick at sim time k (its timer on ``/clock``) may run
before the sensors stamped k are taken (it then acts on those stamped k - 0.1 s), and
its command reaches the simulator for the physics step after the one it was decided
in, or one or two later when the machine is loaded. The tolerance is therefore the
largest difference from the in-process return among the in-process runs of every such
schedule (observation 0 or 1 physics step old, command 1 to 3 steps late), computed
here with the same cores.
"""
import json
import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from ros_system import SIM, Probe, arena_path, running_nodes, wait_until
from std_msgs.msg import String
from std_srvs.srv import Trigger

from feature_aggregator.features import SwarmFeatures
from feature_aggregator.rewards import MissionReward
from gail_trainer.rollouts import run_policy, runtime_actor
from gail_trainer.swarm_task import mission_arena
from swarm_interface.ros_messages import stamp_to_ns
from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW, OBS_LABELS, clamp_action
from swarm_sim_node.engine import SwarmSim
from turtlebot_controller.policy_runtime import load_policy, save_policy
from turtlebot_controller.status import status_topic

pytestmark = pytest.mark.ros

MISSION, ROBOTS, SEED, STEPS = "full_speed", 3, 11, 12
NS = 1_000_000_000


def wandering_policy(path) -> None:
    """A fixed random 10-64-64-2 tanh policy: fast, turning by what it sees."""
    rng = np.random.default_rng(7)
    weights = [rng.normal(size=(64, 10)) * 0.8, rng.normal(size=(64, 64)) * 0.3, rng.normal(size=(2, 64)) * 0.3]
    biases = [np.zeros(64), np.zeros(64), np.array([0.6, 0.0])]
    save_policy(path, weights=weights, biases=biases, activation="tanh", obs_labels=OBS_LABELS,
                action_low=ACTION_LOW, action_high=ACTION_HIGH, metadata={"test": "wandering"})


def schedule_return(policy, *, obs_age: int, lag: int) -> float:
    """In-process return when each 1 s tick acts on the state ``obs_age`` physics steps old and its
    command takes effect ``lag`` physics steps after the tick (0, 0 is the in-process evaluation)."""
    arena = mission_arena(MISSION)
    sim = SwarmSim(arena, n_envs=1, n_robots=ROBOTS, seed=SEED)
    features = SwarmFeatures(n_envs=1, n_robots=ROBOTS, bounds=arena.bounds)
    reward = MissionReward(mission=MISSION, n_envs=1, n_robots=ROBOTS)
    features.update(positions=sim.pos, speeds=sim.speed, colors=sim.ground_color(), dt=0.0)
    snap, cmd, total = sim.observe(), np.zeros((1, ROBOTS, 2)), 0.0
    for j in range(STEPS * sim.substeps):
        phase = j % sim.substeps
        if obs_age == 0 and phase == 0:
            snap = sim.observe()
        if phase == lag:
            cmd = clamp_action(policy(snap))
        sim.set_command(cmd)
        sim.physics_step()
        if obs_age == 1 and phase == sim.substeps - 2:
            snap = sim.observe()
        if phase == sim.substeps - 1:
            f = features.update(positions=sim.pos, speeds=sim.speed, colors=sim.ground_color(), dt=1.0)
            total += float(reward.step(features=f, positions=sim.pos, colors=sim.ground_color())[0])
    return total


def stack_return(odom: dict[int, dict[int, tuple]], start_ns: int) -> float:
    """The mission return of the recorded odometry ({robot: {stamp ns: (x, y, v)}}) from ``start_ns``."""
    arena = mission_arena(MISSION)
    features = SwarmFeatures(n_envs=1, n_robots=ROBOTS, bounds=arena.bounds)
    reward = MissionReward(mission=MISSION, n_envs=1, n_robots=ROBOTS)
    colors = np.zeros((1, ROBOTS), dtype=np.uint8)  # the full-speed arena has no patches
    total = 0.0
    for k in range(STEPS + 1):
        rows = np.array([odom[i][start_ns + k * NS] for i in range(ROBOTS)])
        f = features.update(positions=rows[None, :, :2], speeds=rows[None, :, 2], colors=colors, dt=1.0 if k else 0.0)
        if k:
            total += float(reward.step(features=f, positions=rows[None, :, :2], colors=colors)[0])
    return total


def test_controller_stack_reaches_the_in_process_return(tmp_path):
    wandering_policy(tmp_path / "policy")
    policy = load_policy(tmp_path / "policy")
    reference = float(run_policy(runtime_actor(policy), arena=mission_arena(MISSION), seeds=[SEED], n_robots=ROBOTS,
                                 episode_seconds=STEPS).returns[0])
    assert schedule_return(policy, obs_age=0, lag=0) == pytest.approx(reference, abs=1e-9)
    realisable = [schedule_return(policy, obs_age=a, lag=d) for a in (0, 1) for d in (1, 2, 3)]
    tolerance = max(abs(r - reference) for r in realisable) + 1e-6

    probe = Probe("stack_probe")
    odom = {i: {} for i in range(ROBOTS)}
    for i in range(ROBOTS):
        probe.record(f"/robot_{i}/odom", Odometry, convert=lambda m, i=i: odom[i].__setitem__(
            stamp_to_ns(m.header.stamp.sec, m.header.stamp.nanosec),
            (m.pose.pose.position.x, m.pose.pose.position.y, m.twist.twist.linear.x)))
        probe.record(status_topic(f"/robot_{i}"), String, convert=lambda m: json.loads(m.data))
        probe.record(f"/robot_{i}/cmd_vel", Twist)
    sim_params = {"robots": ROBOTS, "arena_file": arena_path(MISSION), "seed": SEED, "paused": True,
                  "cmd_timeout": 2.0, "rate_factor": 2.0}
    ctl = None
    try:
        with running_nodes([SIM], {"swarm_sim": sim_params}, tmp_path / "logs"):
            ctl = subprocess.Popen([sys.executable, "-m", "swarmgail.cli", "controller", "--policy",
                                    str(tmp_path / "policy"), "--swarm", str(ROBOTS), "--control-rate", "1",
                                    "--no-protection", "--log-dir", str(tmp_path / "ctl"), "--status-period", "5"],
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
            # the world starts once every controller has every input (the paused simulator republishes
            # its state every second; an idle controller reports what it still misses)
            def ready(i: int) -> bool:
                idle = [s for s in probe.received(status_topic(f"/robot_{i}")) if s.get("idle")]
                return bool(idle) and idle[-1]["missing"] == []
            wait_until(lambda: all(ready(i) for i in range(ROBOTS)), 90, "every controller to have its inputs")
            assert probe.call("/swarm_sim/resume", Trigger).success
            end = (STEPS + 1) * NS
            wait_until(lambda: all(end in odom[i] for i in range(ROBOTS)), 120, f"odometry stamped {end / NS} s")
            ctl.send_signal(2)
            out = ctl.communicate(timeout=30)[0].decode()
        assert ctl.returncode == 0, out
    finally:
        if ctl is not None and ctl.poll() is None:
            ctl.kill()
        probe.close()
    # the controllers drove from their first tick (t = 1 s) on, never short of inputs
    for i in range(ROBOTS):
        seen = [s for s in probe.received(status_topic(f"/robot_{i}"))
                if 1.0 <= s["stamp"] <= STEPS + 1 and not s.get("idle")]  # idle: the loaded sim lagged a second
        assert seen and all(s["driving"] for s in seen), f"robot {i}'s controller was not driving: {seen}"
    # robots stood still until the first tick, so the stack's episode runs from t = 1 s
    result = stack_return(odom, NS)
    assert abs(result - reference) <= tolerance, (result, reference, realisable)
    assert "stopped cleanly" in out
