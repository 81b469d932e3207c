"""The simulator node over DDS: sensors, reset and pause services, cmd_vel limits and the watchdog.

One simulator process (4 robots, foraging arena, 4x real time) serves every test of the
module; the test process talks to it through a probe node, as any other node would.
"""
import math
import re
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_system import SIM, Probe, arena_path, running_nodes, wait_until
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Trigger

from swarm_interface.ros_messages import quaternion_to_yaw, stamp_to_ns
from swarm_robot.arena import load_arena
from swarm_robot.robot_model import V_MAX, W_MAX
from swarm_sim_node.engine import SwarmSim
from swarm_sim_node.scan import cast_scan

pytestmark = pytest.mark.ros
ROBOTS = 4
RATE = 4.0
CMD_TIMEOUT = 0.5
PHYSICS_DT = 0.1


def stamp(msg) -> int:
    return stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)


def pose_of(msg: PoseStamped):
    q = msg.pose.orientation
    return stamp(msg), (msg.pose.position.x, msg.pose.position.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))


def odom_of(msg: Odometry):
    p = msg.pose.pose.position
    return stamp(msg), (p.x, p.y, msg.twist.twist.linear.x, msg.twist.twist.angular.z)


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    log_dir = tmp_path_factory.mktemp("sim_node")
    params = {"swarm_sim": {"robots": ROBOTS, "arena_file": arena_path("foraging"), "seed": 3, "rate_factor": RATE,
                            "cmd_timeout": CMD_TIMEOUT, "physics_dt": PHYSICS_DT, "warn_period": 0.5}}
    with running_nodes([SIM], params, log_dir) as supervisor:
        probe = Probe()
        try:
            probe.record("/clock", Clock, convert=lambda m: stamp_to_ns(m.clock.sec, m.clock.nanosec))
            for i in range(ROBOTS):
                probe.record(f"/vicon/robot_{i}/robot_{i}", PoseStamped, convert=pose_of)
                probe.record(f"/robot_{i}/odom", Odometry, convert=odom_of)
                probe.record(f"/robot_{i}/scan", LaserScan, convert=lambda m: (stamp(m), np.array(m.ranges)))
            wait_until(lambda: len(probe.received("/robot_3/scan")) > 5, 30, "the first scans")
            yield probe, supervisor
        finally:
            probe.close()


def latest_clock(probe) -> float:
    return probe.received("/clock")[-1] / 1e9


RESET_AT = re.compile(r"respawned with seed \d+ in arena .* at t=([\d.]+) s")


def reset_time_of(text: str, default: float | None = None) -> float:
    """The simulated time (s) of the last reset a reset reply or the simulator's log names:
    messages stamped before it belong to the old episode, however late they arrive."""
    times = RESET_AT.findall(text)
    assert times or default is not None, text
    return float(times[-1]) if times else default


def test_scan_beams_hit_the_other_robots_as_ray_casting_from_the_poses(sim):
    probe, _ = sim
    poses = [dict(probe.received(f"/vicon/robot_{i}/robot_{i}")) for i in range(ROBOTS)]
    scans = [dict(probe.received(f"/robot_{i}/scan")) for i in range(ROBOTS)]
    common = set.intersection(*(set(p) for p in poses), *(set(s) for s in scans))
    assert common, "no stamp with every robot's pose and scan"
    t = max(common)
    pos = np.array([[poses[i][t][:2] for i in range(ROBOTS)]])
    yaw = np.array([[poses[i][t][2] for i in range(ROBOTS)]])
    want = cast_scan(pos, yaw)[0]
    got = np.stack([scans[i][t] for i in range(ROBOTS)])
    assert got.shape == (ROBOTS, 360)
    assert np.array_equal(np.isfinite(got), np.isfinite(want))
    assert np.isfinite(got).sum() > 20  # the robots do see each other
    np.testing.assert_allclose(got[np.isfinite(got)], want[np.isfinite(want)], atol=1e-4)


def test_reset_respawns_from_the_seed_parameter_then_from_the_next_seed(sim):
    probe, _ = sim
    assert probe.set_parameters("swarm_sim", {"seed": 11})[0].successful
    reply = probe.call("/swarm_sim/reset", Trigger)
    assert reply.success and "seed 11" in reply.message
    reset_time = reset_time_of(reply.message)  # the probe's own /clock may lag behind the reset
    want = SwarmSim(load_arena(arena_path("foraging")), n_envs=1, n_robots=ROBOTS, seed=11)
    wait_until(lambda: probe.received("/vicon/robot_0/robot_0")[-1][0] / 1e9 > reset_time + 0.5, 10, "new poses")
    for i in range(ROBOTS):
        _, (x, y, yaw) = probe.received(f"/vicon/robot_{i}/robot_{i}")[-1]
        assert (x, y) == tuple(want.pos[0, i])  # bit-exact: robots stand still after a reset
        assert yaw == pytest.approx(want.theta[0, i], abs=1e-9)

    reply = probe.call("/swarm_sim/reset", Trigger)
    assert reply.success and "seed 12" in reply.message


def test_reset_with_a_broken_arena_file_is_refused_and_the_sim_keeps_running(sim, tmp_path):
    probe, _ = sim
    bad = tmp_path / "broken.json"
    bad.write_text('{"version": 1, "mission": "foraging", "patches": [{"color": "red"}]}')
    assert probe.set_parameters("swarm_sim", {"arena_file": str(bad)})[0].successful
    try:
        reply = probe.call("/swarm_sim/reset", Trigger)
        assert not reply.success
        assert "patches[0].color" in reply.message and "broken.json" in reply.message
        before = latest_clock(probe)
        wait_until(lambda: latest_clock(probe) > before + 1.0, 10, "the clock to keep running")
    finally:
        probe.set_parameters("swarm_sim", {"arena_file": arena_path("foraging")})


def test_non_finite_and_over_limit_cmd_vel_never_move_a_robot_beyond_its_limits(sim):
    probe, supervisor = sim
    pub = probe.publisher("/robot_0/cmd_vel", Twist)
    probe.clear("/robot_0/odom")
    nan, inf = math.nan, math.inf
    bursts = [(nan, 0.0), (0.2, inf), (5.0, 100.0), (-1.0, -inf), (1e308, -1e308), (inf, nan), (5.0, -100.0)]
    for v, w in bursts:
        for _ in range(8):
            msg = Twist()
            msg.linear.x, msg.angular.z = v, w
            pub.publish(msg)
            time.sleep(0.02)  # paces the bursts; nothing is read here
    last_sent = latest_clock(probe)
    wait_until(lambda: probe.received("/robot_0/odom")[-1][0] / 1e9 > last_sent + 2 * CMD_TIMEOUT, 60,
               "odometry from after the last command's timeout")
    # odometry of the episode before the previous test's reset can still arrive after the clear
    reset = reset_time_of((supervisor.log_dir / "swarm_sim.log").read_text(), default=0.0)
    odom = [o for o in probe.received("/robot_0/odom") if o[0] / 1e9 >= reset]
    assert len(odom) > 20
    speeds = np.array([o[1][2] for o in odom])
    turns = np.array([o[1][3] for o in odom])
    assert np.isfinite(speeds).all() and np.isfinite(turns).all()
    assert (speeds >= 0).all() and (speeds <= V_MAX + 1e-12).all()
    assert (np.abs(turns) <= W_MAX + 1e-12).all()
    assert speeds.max() > 0.25  # v = 5 was clamped to the maximum, not rejected
    assert np.abs(turns).max() == pytest.approx(W_MAX)
    xy = np.array([o[1][:2] for o in odom])
    t = np.array([o[0] for o in odom]) / 1e9
    steps = np.hypot(*np.diff(xy, axis=0).T)
    assert (steps <= V_MAX * np.maximum(np.diff(t), PHYSICS_DT) + 1e-9).all()
    log = (supervisor.log_dir / "swarm_sim.log").read_text()
    assert "robot_0: non-finite cmd_vel" in log and "robot_0: cmd_vel (v=5" in log


def test_the_watchdog_stops_a_robot_whose_commands_stop(sim):
    """The wiring: cmd_vel reaches the watchdog, which stops the robot (its exact boundary: test_sim_watchdog.py).

    Judged by stamps: the sim received the last command no earlier than the probe's
    latest /clock when it was published, so the robot moves for at least CMD_TIMEOUT
    after that; once stopped, it stays where it stopped.
    """
    probe, _ = sim
    pub = probe.publisher("/robot_1/cmd_vel", Twist)
    msg = Twist()
    msg.linear.x, msg.angular.z = 0.2, 1.0  # a 0.2 m circle: no wall in the way
    probe.clear("/robot_1/odom")
    deadline = time.monotonic() + 60
    while not any(o[2] > 0.1 for _, o in probe.received("/robot_1/odom")):
        assert time.monotonic() < deadline, "the commanded robot never moved"
        pub.publish(msg)
        time.sleep(PHYSICS_DT / RATE)  # one command per physics step
    pub.publish(msg)
    last_sent = latest_clock(probe)

    def stopped_for(seconds: float) -> bool:
        odom = probe.received("/robot_1/odom")
        moving = [t for t, o in odom if o[2] > 0.0 or o[3] != 0.0]
        return bool(moving) and odom[-1][0] / 1e9 >= moving[-1] / 1e9 + seconds
    wait_until(lambda: stopped_for(2.0), 90, "2 s of odometry of the stopped robot")
    odom = probe.received("/robot_1/odom")
    last_move = max(t for t, o in odom if o[2] > 0.0 or o[3] != 0.0) / 1e9
    assert last_move >= last_sent + CMD_TIMEOUT - 1e-9
    after = [o for t, o in odom if t / 1e9 > last_move]
    assert after and all(o[2] == 0.0 and o[3] == 0.0 for o in after)
    assert len({o[:2] for o in after}) == 1  # and it stays where it stopped


def test_pause_freezes_the_clock_and_resume_restarts_it(sim):
    probe, _ = sim
    reply = probe.call("/swarm_sim/pause", Trigger)
    assert reply.success
    frozen = float(reply.message.removeprefix("paused at t=").removesuffix(" s"))
    wait_until(lambda: latest_clock(probe) == pytest.approx(frozen, abs=5e-4), 60, "the clock the sim paused at")
    count = len(probe.received("/clock"))
    assert probe.call("/swarm_sim/pause", Trigger).success  # the sim's executor ran again meanwhile
    time.sleep(0.5)  # gives a running clock time to show; the verdict is by stamps
    assert max(probe.received("/clock")[count - 1:]) / 1e9 == pytest.approx(frozen, abs=5e-4)
    assert probe.call("/swarm_sim/resume", Trigger).success
    wait_until(lambda: latest_clock(probe) > frozen + 1.0, 10, "the clock to run again")


def test_the_rate_factor_can_be_changed_while_running_and_bad_values_are_refused(sim):
    probe, _ = sim
    refused = probe.set_parameters("swarm_sim", {"rate_factor": -1.0})[0]
    assert not refused.successful and "rate_factor must be a finite number >= 0" in refused.reason
    assert not probe.set_parameters("swarm_sim", {"robots": 7})[0].successful  # read-only
    assert probe.set_parameters("swarm_sim", {"rate_factor": 1.0})[0].successful
    try:
        # wall time is what the rate factor is about; load can only slow the sim, so only the upper
        # bound is tight (at the old factor, 4, the clock would run 4 s per second)
        s0 = latest_clock(probe)
        wait_until(lambda: latest_clock(probe) > s0 + 0.5, 20, "the clock at the new rate")
        s0, w0 = latest_clock(probe), time.monotonic()
        wait_until(lambda: latest_clock(probe) > s0 + 2.0, 30, "2 s more of simulated time")
        rtf = (latest_clock(probe) - s0) / (time.monotonic() - w0)
        assert rtf < 1.3
    finally:
        probe.set_parameters("swarm_sim", {"rate_factor": RATE})


def test_a_cmd_vel_publisher_with_incompatible_qos_is_named_in_the_log(sim):
    """The commands are taken outside the executor, but a best-effort driver still gets rclpy's warning."""
    probe, supervisor = sim
    probe.node.create_publisher(Twist, "/robot_0/cmd_vel",
                                QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    log = supervisor.log_dir / "swarm_sim.log"
    wait_until(lambda: "'/robot_0/cmd_vel', offering incompatible QoS" in log.read_text(), 60,
               "the simulator's incompatible-QoS warning")
