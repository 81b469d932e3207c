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
from swarm_interface.ros_messages import quaternion_to_yaw, stamp_to_ns
from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW, OBS_LABELS, clamp_action
from swarm_sim_node.engine import SwarmSim
from turtlebot_controller.observation import PoseLidar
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


def schedule_run(policy, *, obs_age: int, lag: int) -> tuple[float, np.ndarray]:
    """In-process return and positions (STEPS + 1, N, 2) m at each second when each 1 s tick acts on the
    state ``obs_age`` physics steps old and its command takes effect ``lag`` physics steps after the tick
    (0, 0 is the in-process evaluation)."""
    arena = mission_arena(MISSION)
    sim = SwarmSim(arena, n_envs=1, n_robots=ROBOTS, seed=SEED)
    features = SwarmFeatures(n_envs=1, n_robots=ROBOTS, bounds=arena.bounds)
    reward = MissionReward(mission=MISSION, n_envs=1, n_robots=ROBOTS)
    features.update(positions=sim.pos, speeds=sim.speed, colors=sim.ground_color(), dt=0.0)
    snap, cmd, total = sim.observe(), np.zeros((1, ROBOTS, 2)), 0.0
    trajectory = [sim.pos[0].copy()]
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
            trajectory.append(sim.pos[0].copy())
    return total, np.array(trajectory)


def stack_trajectory(odom: dict[int, dict[int, tuple]], start_ns: int) -> np.ndarray:
    """Positions (STEPS + 1, N, 2) m of the recorded odometry at ``start_ns`` + k s."""
    return np.array([[odom[i][start_ns + k * NS][:2] for i in range(ROBOTS)] for k in range(STEPS + 1)])


def commands_of_recorded_states(policy, odom: dict[int, dict[int, tuple]], robot: int) -> list[np.ndarray]:
    """The policy's command (v, w) for ``robot`` on every recorded state: speed from its odometry, lidar
    from every robot's pose (the controller's :class:`PoseLidar`), gray floor, bumper 0 or 1."""
    lidar = PoseLidar(n_robots=ROBOTS)
    out = []
    for stamp in sorted(set.intersection(*(set(odom[i]) for i in range(ROBOTS)))):
        rows = np.array([odom[i][stamp] for i in range(ROBOTS)])
        obs = np.zeros(len(OBS_LABELS))
        obs[1:6] = lidar.sectors(rows[:, :2], rows[:, 3])[robot]
        obs[6] = 1.0
        for near in (stamp - NS // 10, stamp, stamp + NS // 10):
            if near not in odom[robot]:
                continue
            obs[0] = abs(odom[robot][near][2])
            for bumper in (0.0, 1.0):
                obs[9] = bumper
                out.append(clamp_action(policy(obs.astype(np.float32))))
    return out


def deviation(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance (m) between two trajectories' robots at the same second."""
    return float(np.hypot(*(a - b).transpose(2, 0, 1)).max())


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
    in_process, path = schedule_run(policy, obs_age=0, lag=0)
    assert in_process == pytest.approx(reference, abs=1e-9)
    realisable = [schedule_run(policy, obs_age=a, lag=d) for a in (0, 1) for d in (1, 2, 3)]
    tolerance = max(abs(r - reference) for r, _ in realisable) + 1e-6
    # the trajectory is judged too: the stack's robots stay within the schedules' spread of the in-process paths
    path_tolerance = max(deviation(p, path) for _, p in realisable) + 0.05

    probe = Probe("stack_probe")
    odom = {i: {} for i in range(ROBOTS)}
    for i in range(ROBOTS):
        probe.record(f"/robot_{i}/odom", Odometry, convert=lambda m, i=i: odom[i].__setitem__(
            stamp_to_ns(m.header.stamp.sec, m.header.stamp.nanosec),
            (m.pose.pose.position.x, m.pose.pose.position.y, m.twist.twist.linear.x,
             quaternion_to_yaw(m.pose.pose.orientation.x, m.pose.pose.orientation.y, m.pose.pose.orientation.z,
                               m.pose.pose.orientation.w))))
        probe.record(status_topic(f"/robot_{i}"), String, convert=lambda m: json.loads(m.data))
        probe.record(f"/robot_{i}/cmd_vel", Twist, convert=lambda m: (m.linear.x, m.angular.z))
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
    assert abs(result - reference) <= tolerance, (result, reference, [r for r, _ in realisable])
    off = deviation(stack_trajectory(odom, NS), path)
    print(f"stack: return {result:.3f} (in-process {reference:.3f}), trajectory within {off:.3f} m "
          f"of the in-process one (schedules' spread {path_tolerance - 0.05:.3f} m)")
    assert off <= path_tolerance, (off, path_tolerance)
    # and command by command: a command a controller sent is the policy's on the observation of a recorded
    # state. Its inputs arrive separately, so a tick may combine one robot's pose of one 0.1 s with another's
    # of the next; the speed of the neighbouring stamps is tried, other mixtures are not: most, not all,
    # commands are explained exactly. A wrong observation (lidar, speed, frame) explains none.
    for i in range(ROBOTS):
        sent = [c for c in probe.received(f"/robot_{i}/cmd_vel") if c != (0.0, 0.0)]
        explained = commands_of_recorded_states(policy, odom, i)
        unexplained = [c for c in sent if not any(np.allclose(c, e, atol=1e-6) for e in explained)]
        print(f"robot {i}: {len(sent) - len(unexplained)} of {len(sent)} commands are the policy's on a recorded state")
        assert sent and len(unexplained) <= 0.2 * len(sent), (i, unexplained[:3], len(sent))
        assert len({(round(v, 6), round(w, 6)) for v, w in sent}) >= 3, sent  # the output follows the input
    assert "stopped cleanly" in out
