"""Write an in-process rollout as a demonstration bag, in the format of a recorded demonstration.

A PPO policy's rollouts become demonstrations for GAIL exactly as recorded human
demonstrations do (paper IV-C): each episode is one rosbag2 MCAP bag written with
``swarm_bags.BagWriter``, holding the session (source ``"ppo"``) and the
interface topics at the simulator's clock, laid out so that
``swarm_bags.recorded_rollout`` reads the rollout's arrays back:

* ``/clock`` every physics step;
* at each control step ``t_k`` (k = 0..T): ``/vicon/robot_i/robot_i`` and
  ``/robot_i/odom`` stamped ``t_k`` (pose, achieved speed), ``/robot_i/ground_color``,
  ``/robot_i/bumper`` (contact in the period up to ``t_k``), ``/swarm/features``;
* for k < T, ``/robot_i/cmd_vel`` at ``t_k``: the command held until ``t_{k+1}``;
* ``/swarm/reward`` at ``t_{k+1}``: the reward of step k.

A bag without ``/swarm/command`` events is read back from its topics (one rollout
per bag), not re-executed.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm_robot.arena import Arena
from swarm_robot.robot_model import OBS_LABELS

from .rollout import Rollout

BUMPER = OBS_LABELS.index("bumper")
_COLOR = slice(OBS_LABELS.index("ground_gray"), OBS_LABELS.index("ground_black") + 1)


def write_rollout_bag(path: str | Path, rollout: Rollout, env: int, *, arena: Arena, control_period: float,
                      physics_dt: float, source: str = "ppo", extra: dict | None = None) -> Path:
    """Write episode ``env`` of ``rollout`` as the bag directory ``path`` (which must not exist)."""
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Bool, Float32, Float32MultiArray, String, UInt8

    from swarm_interface import topics as T

    from .metadata import SESSION_KEY
    from .session import Session
    from .writer import BagWriter

    n_steps, n = rollout.acts.shape[0], rollout.acts.shape[2]
    cp, dt = int(round(control_period * 1e9)), int(round(physics_dt * 1e9))
    substeps = int(round(cp / dt))
    t0 = cp  # episode start (s of sim time) = one control period, so nothing is stamped before 0
    session = Session(mission=arena.mission, arena=arena.to_dict(), n_robots=n, control_period=control_period,
                      physics_dt=physics_dt, seed=int(rollout.seeds[env]), clock="sim", source=source,
                      duration=n_steps * control_period, extra={"episode_start": t0 * 1e-9, **(extra or {})})
    writer = BagWriter(path)
    writer.set_custom_data(SESSION_KEY, session.to_json())
    writer.add_topic(T.SESSION, T.STRING)
    for topic, msgtype in T.interface_topics(n).items():
        writer.add_topic(topic, msgtype)

    def put(topic, msg, ns):
        writer.write(topic, serialize_message(msg), ns)

    def stamp(msg, ns):
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 10**9, ns % 10**9
        msg.header.frame_id = "world"
        return msg

    put(T.SESSION, String(data=session.to_json()), 0)
    obs, pos, theta = rollout.obs[:, env], rollout.pos[:, env], rollout.theta[:, env]
    colors = obs[..., _COLOR].argmax(-1)
    for k in range(n_steps + 1):
        now = t0 + k * cp
        for s in range(substeps if k < n_steps else 1):
            clock = Clock()
            ns = now + s * dt
            clock.clock.sec, clock.clock.nanosec = ns // 10**9, ns % 10**9
            put(T.CLOCK, clock, ns)
        for i in range(n):
            yaw = float(theta[k, i])
            pose = stamp(PoseStamped(), now)
            pose.pose.position.x, pose.pose.position.y = float(pos[k, i, 0]), float(pos[k, i, 1])
            pose.pose.orientation.z, pose.pose.orientation.w = np.sin(yaw / 2), np.cos(yaw / 2)
            put(T.robot_topic("pose", i), pose, now)
            odom = stamp(Odometry(), now)
            odom.child_frame_id = T.robot_name(i)
            odom.pose.pose = pose.pose
            odom.twist.twist.linear.x = float(obs[k, i, 0])
            put(T.robot_topic("odom", i), odom, now)
            put(T.robot_topic("ground_color", i), UInt8(data=int(colors[k, i])), now)
            put(T.robot_topic("bumper", i), Bool(data=bool(obs[k, i, BUMPER])), now)
            if k < n_steps:
                twist = Twist()
                twist.linear.x, twist.angular.z = float(rollout.acts[k, env, i, 0]), float(rollout.acts[k, env, i, 1])
                put(T.robot_topic("cmd_vel", i), twist, now)
        put(T.FEATURES, Float32MultiArray(data=rollout.features[k, env].astype(np.float32).tolist()), now)
        if k > 0:
            put(T.REWARD, Float32(data=float(rollout.rewards[k - 1, env])), now)
    writer.close()
    return Path(path)
