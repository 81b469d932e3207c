"""The behaviours node driving the simulator node over DDS: Come, beacons, malformed commands.

One simulator and one behaviours process (3 robots, foraging arena, 4x real time) serve
the module. Commands go through the real ``swarmgail teleop``/``beacon`` commands or a
probe publisher; robot positions are read from the pose topics.
"""
import json
import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import Pose, PoseArray, PoseStamped, Twist
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_system import BEHAVIORS, SIM, Probe, arena_path, running_nodes, wait_until
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from swarm_interface.qos import COMMAND_QOS

pytestmark = pytest.mark.ros
ROBOTS = 3
DESIGN_EXAMPLE = '{"behavior": "come", "robots": [0, 2], "target": [1.0, -0.5]}'
"""The command of DESIGN.md's ``ros2 topic pub --once`` example, verbatim."""


@pytest.fixture(scope="module", params=["", "/swarm/poses"], ids=["pose-topics", "pose-array"])
def swarm(request, tmp_path_factory):
    """The behaviours node reading every robot's pose topic (as on real robots), or the simulator's one
    PoseArray of all (as ``swarmgail sim`` runs it)."""
    log_dir = tmp_path_factory.mktemp("behaviors")
    common = {"robots": ROBOTS, "arena_file": arena_path("foraging"), "seed": 5}
    params = {"swarm_sim": {**common, "rate_factor": 4.0},
              "swarm_behaviors": {**common, "use_sim_time": True, "pose_array_topic": request.param}}
    with running_nodes([SIM, BEHAVIORS], params, log_dir) as supervisor:
        probe = Probe()
        probe.behaviors_log = supervisor.processes[1].log_path
        probe.pose_array_topic = request.param
        try:
            for i in range(ROBOTS):
                probe.record(f"/vicon/robot_{i}/robot_{i}", PoseStamped,
                             convert=lambda m: (m.pose.position.x, m.pose.position.y,
                                                  m.header.stamp.sec + m.header.stamp.nanosec * 1e-9))
            probe.record("/swarm/command_status", String, qos=COMMAND_QOS, convert=lambda m: json.loads(m.data))
            for i in range(ROBOTS):
                probe.record(f"/robot_{i}/cmd_vel", Twist, convert=lambda m: (m.linear.x, m.angular.z))
            wait_until(lambda: all(probe.received(f"/vicon/robot_{i}/robot_{i}") for i in range(ROBOTS)), 30, "poses")
            yield probe
        finally:
            probe.close()


def positions(probe) -> np.ndarray:
    """The latest position (N, 2) m of every robot."""
    return np.array([probe.received(f"/vicon/robot_{i}/robot_{i}")[-1][:2] for i in range(ROBOTS)])


def paths(probe) -> list[np.ndarray]:
    """Every robot's poses received so far, (K_i, 3): x m, y m, stamp s of simulated time."""
    return [np.array(probe.received(f"/vicon/robot_{i}/robot_{i}")) for i in range(ROBOTS)]


def swarmgail(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "swarmgail.cli", *args], capture_output=True, text=True, timeout=60)


def settle(probe, seconds: float = 1.0) -> np.ndarray:
    """Positions once no robot has moved more than 1 mm over ``seconds`` of simulated time (pose stamps),
    all of it after the call."""
    since = max(p[-1, 2] for p in paths(probe))

    def rested() -> bool:
        for p in paths(probe):
            recent = p[p[:, 2] >= p[-1, 2] - seconds]
            if p[-1, 2] - seconds < since or np.abs(recent[:, :2] - recent[-1, :2]).max() >= 1e-3:
                return False
        return True
    wait_until(rested, 60, "the robots to come to rest")
    return positions(probe)


def fresh_start(probe) -> np.ndarray:
    """Every robot stopped with the arena's beacons, then respawned with the next seed; the new positions.

    Each test starts here, so none inherits a jam another left behind.
    """
    assert probe.call("/swarm_behaviors/reset", Trigger).success
    assert probe.call("/swarm_sim/reset", Trigger).success
    for i in range(ROBOTS):
        probe.clear(f"/vicon/robot_{i}/robot_{i}")
    wait_until(lambda: all(probe.received(f"/vicon/robot_{i}/robot_{i}") for i in range(ROBOTS)), 30, "new poses")
    return settle(probe, 0.3)


def closest_approach(path: np.ndarray, point: np.ndarray) -> float:
    """The least distance (m) from ``point`` (2,) to the polyline ``path`` (K, 2) m."""
    a, b = path[:-1], path[1:]
    ab = b - a
    t = np.clip(np.einsum("kj,kj->k", point - a, ab) / np.maximum(np.einsum("kj,kj->k", ab, ab), 1e-12), 0, 1)
    return float(np.linalg.norm(a + t[:, None] * ab - point, axis=1).min(initial=np.linalg.norm(path[-1] - point)))


def latest_behavior_state(probe) -> dict:
    """The behaviours node's latched ``/swarm/behavior_state``, read by a subscription of its own."""
    from swarm_behaviors.node import STATE_QOS

    got = []
    sub = probe.node.create_subscription(String, "/swarm/behavior_state", lambda m: got.append(json.loads(m.data)),
                                         STATE_QOS)
    try:
        wait_until(lambda: got, 20, "the latched behaviour state")
        return got[-1]
    finally:
        probe.node.destroy_subscription(sub)


def test_come_makes_the_robots_converge_on_the_target(swarm):
    probe = swarm
    target = np.array([-1.2, 1.2])
    start = positions(probe)
    assert np.linalg.norm(start - target, axis=1).min() > 0.8
    done = swarmgail("teleop", "come", "--robots", "all", "--target=-1.2,1.2")
    assert done.returncode == 0 and done.stdout.startswith("accepted"), done.stdout + done.stderr
    end = settle(probe)
    dist = np.linalg.norm(end - target, axis=1)
    assert dist.min() < 0.25 and dist.mean() < 0.6 and dist.max() < 1.0, dist


def test_a_beacon_switches_the_robots_that_enter_it(swarm):
    """Robots whose centre went into the circle switch to stop; the others carry on with Come.

    Which robots enter depends on the spawn, on collisions on the way and, on a loaded
    machine, on how late the node acts on each pose, so the test reads each robot's path from
    the pose topic and judges it by that and by what the node decided (its latched
    ``/swarm/behavior_state``), not by where the jostling left it. The node acts at 10 Hz on
    poses published at 10 Hz (3 cm apart at full speed; the probe may miss some under load, so
    a path is judged by its segments, not its samples), so a robot the node switched may have
    gone less than 3 cm inside. A switched robot came within 3 cm of the circle and is then
    commanded to stand (read from its cmd_vel: one held up behind it may still shove it); a
    robot that went 3 cm inside was switched; one that was not is still on Come to the target
    and was driven.
    """
    probe = swarm
    start = fresh_start(probe)
    target = np.array([1.2, -1.2])
    center = (start.mean(0) + target) / 2  # across the swarm's way to the target
    radius = 0.6
    done = swarmgail("beacon", "set", "--beacon", f"{center[0]},{center[1]},{radius},stop")
    assert done.returncode == 0 and "accepted" in done.stdout, done.stdout + done.stderr
    for i in range(ROBOTS):
        probe.clear(f"/vicon/robot_{i}/robot_{i}")
        probe.clear(f"/robot_{i}/cmd_vel")
    done = swarmgail("teleop", "come", "--robots", "all", f"--target={target[0]},{target[1]}")
    assert done.returncode == 0, done.stdout + done.stderr
    # 30 s of simulated time: enough to cross the arena at full speed
    t0 = min(p[0, 2] for p in paths(probe))
    wait_until(lambda: min(p[-1, 2] for p in paths(probe)) >= t0 + 30.0, 120, "30 s of simulated time")
    tracks = paths(probe)
    closest = np.array([closest_approach(p[:, :2], center) for p in tracks])
    state = latest_behavior_state(probe)
    switched = np.array(state["behaviors"]) == "stop"
    assert switched.any(), (closest, state)
    # a switched robot reached the circle and is commanded to stand: the last 1 s (10 commands at 10 Hz)
    # of the 1.5 s after the state was read (one switched near the end still had Come commands before)
    assert (closest[switched] < radius + 0.03).all(), (closest, state)
    cmds = {i: f"/robot_{i}/cmd_vel" for i in np.flatnonzero(switched)}
    seen = {i: len(probe.received(t)) for i, t in cmds.items()}
    wait_until(lambda: all(len(probe.received(t)) >= seen[i] + 15 for i, t in cmds.items()), 60, "15 more commands")
    last_cmds = [np.array(probe.received(t)[-10:]) for t in cmds.values()]
    assert all((c == 0).all() for c in last_cmds), last_cmds
    # one that went well inside was switched; one that was not switched is still on Come, and was driven
    assert switched[closest < radius - 0.03].all(), (closest, state)
    assert (np.array(state["behaviors"])[~switched] == "come").all(), (closest, state)
    assert all(np.allclose(state["targets"][i], target) for i in np.flatnonzero(~switched)), state
    driven = [np.abs(np.array(probe.received(f"/robot_{i}/cmd_vel"))[:, 0]).max() > 0.05
              for i in np.flatnonzero(~switched)]
    assert all(driven), (closest, state)
    done = swarmgail("beacon", "clear")
    assert done.returncode == 0 and "accepted" in done.stdout, done.stdout + done.stderr


def test_a_pose_array_of_the_wrong_size_or_with_a_non_finite_pose_is_ignored_with_a_warning(swarm):
    probe = swarm
    if not probe.pose_array_topic:
        pytest.skip("the node reads the per-robot pose topics")
    fresh_start(probe)
    poses = probe.publisher(probe.pose_array_topic, PoseArray, qos=100)
    short = PoseArray(poses=[Pose(), Pose()])
    bad = PoseArray(poses=[Pose() for _ in range(ROBOTS)])
    bad.poses[1].position.x = float("nan")
    poses.publish(short)
    poses.publish(bad)
    log = probe.behaviors_log
    wait_until(lambda: "ignoring a pose array of 2 poses (robots: 3)" in log.read_text(errors="replace")
               and "robot_1: ignoring a pose with a non-finite position" in log.read_text(errors="replace"), 20,
               "the warnings")
    assert "Traceback" not in log.read_text(errors="replace")
    target = np.array([-1.0, 0.5])
    start = positions(probe)
    done = swarmgail("teleop", "come", "--robots", "all", f"--target={target[0]},{target[1]}")
    assert done.returncode == 0, done.stdout + done.stderr
    wait_until(lambda: (np.linalg.norm(positions(probe) - target, axis=1)
                        < np.linalg.norm(start - target, axis=1) - 0.3).all(), 30, "the robots to approach the target")


def test_a_client_whose_reader_the_node_learns_of_late_still_gets_its_answer(swarm):
    """The answer stays in the node's last answers (transient local): a reader that joins after it was
    sent, as the teleop's can in effect do under load, reads it; the recorder's volatile reader would not."""
    from swarm_interface.qos import STATUS_QOS

    probe = swarm
    done = swarmgail("teleop", "stop", "--robots", "all", "--id", "answered-before-you-came")
    assert done.returncode == 0 and done.stdout.startswith("accepted"), done.stdout + done.stderr
    got = []
    sub = probe.node.create_subscription(String, "/swarm/command_status", lambda m: got.append(json.loads(m.data)),
                                         STATUS_QOS)
    try:
        wait_until(lambda: any(s.get("id") == "answered-before-you-came" for s in got), 20, "the earlier answer")
    finally:
        probe.node.destroy_subscription(sub)
    assert [s for s in got if s.get("id") == "answered-before-you-came"] == [
        {"status": "accepted", "kind": "command", "id": "answered-before-you-came"}]


def test_malformed_commands_are_rejected_with_reasons_and_a_valid_command_still_works(swarm):
    probe = swarm
    bad_commands = [
        ("{not json", "data: not valid JSON"),
        ('{"behavior": "dance", "robots": "all"}', "behavior: unknown behaviour 'dance'"),
        ('{"behavior": "come", "robots": "all", "target": [NaN, 0.0]}', "target[0]: must be finite"),
        ('{"behavior": "come", "robots": "all", "target": [1e400, 0.0]}', "target[0]: must be finite"),
        ('{"behavior": "stop", "robots": [100000000000000000000000000]}', "robots[0]: robot id"),
        ('{"behavior": "stop", "robots": [' + "9" * 5000 + "]}",
         "robots[0]: must be an integer robot id, got an integer of 5000 digits"),
        ("x" * 1_000_000, "data: too large"),
        ('{"behavior": 7, "robots": "all"}', "behavior: must be a string"),
        ("[1, 2, 3]", "data: must be a JSON object"),
        ('{"behavior": "stop", "robots": "all", "speed": 1}', "speed: unknown key"),
    ]
    bad_beacons = [
        ('{"beacons": [{"center": [0, 0], "radius": -1, "behavior": "stop"}]}', "beacons[0].radius"),
        ('{"beacons": "all"}', "beacons: must be a list"),
        ("\u0000\ufffd", "data: not valid JSON"),
    ]
    fresh_start(probe)
    commands = probe.publisher("/swarm/command", String, qos=COMMAND_QOS)
    beacons = probe.publisher("/swarm/beacons", String, qos=COMMAND_QOS)
    probe.clear("/swarm/command_status")
    for text, _ in bad_commands:
        commands.publish(String(data=text))
    for text, _ in bad_beacons:
        beacons.publish(String(data=text))
    start = positions(probe)
    commands.publish(String(data=DESIGN_EXAMPLE))

    def by_kind(kind):
        return [s for s in probe.received("/swarm/command_status") if s["kind"] == kind]
    wait_until(lambda: len(by_kind("command")) == len(bad_commands) + 1 and len(by_kind("beacons")) == len(bad_beacons),
               30, "a status for every message")
    for (text, reason), status in zip(bad_commands + bad_beacons, by_kind("command")[:-1] + by_kind("beacons")):
        assert status["status"] == "rejected" and status["reason"].startswith(reason), (text[:60], status)
    assert by_kind("command")[-1] == {"status": "accepted", "kind": "command", "id": None}
    assert "Traceback" not in probe.behaviors_log.read_text(errors="replace")

    target = np.array([1.0, -0.5])
    wait_until(lambda: (np.linalg.norm(positions(probe)[[0, 2]] - target, axis=1)
                        < np.linalg.norm(start[[0, 2]] - target, axis=1) - 0.3).all(), 30,
               "robots 0 and 2 to approach the target")


def test_a_burst_of_commands_and_beacon_sets_is_answered_completely_and_in_order(swarm):
    """50 commands back to back then a stop, and 50 beacon sets: every one answered, in the order sent.

    The publisher uses the node's command QoS (reliable, keep-all), as every project client
    does; a keep-last sender would itself drop samples of a burst before they are delivered.
    """
    probe = swarm
    commands = probe.publisher("/swarm/command", String, qos=COMMAND_QOS)
    beacons = probe.publisher("/swarm/beacons", String, qos=COMMAND_QOS)
    wait_until(lambda: commands.get_subscription_count() > 0 and beacons.get_subscription_count() > 0, 15,
               "the behaviours node's subscriptions")
    probe.clear("/swarm/command_status")
    sent = []
    for k in range(50):
        behavior = ("random", "deploy", "stop")[k % 3]
        sent.append(("command", f"burst-{k}"))
        commands.publish(String(data=json.dumps({"behavior": behavior, "robots": "all", "id": f"burst-{k}"})))
    sent.append(("command", "burst-stop"))
    commands.publish(String(data=json.dumps({"behavior": "stop", "robots": "all", "id": "burst-stop"})))
    for k in range(50):
        sent.append(("beacons", f"set-{k}"))
        zone = {"center": [0.0, 0.0], "radius": 0.1 + 0.01 * k, "behavior": "stop"}
        beacons.publish(String(data=json.dumps({"id": f"set-{k}", "beacons": [zone] if k < 49 else []})))

    def answered(kind):
        return [s["id"] for s in probe.received("/swarm/command_status") if s["kind"] == kind]
    wait_until(lambda: len(answered("command")) >= 51 and len(answered("beacons")) >= 50, 60,
               "an answer to every command and beacon set of the burst")
    assert answered("command") == [i for kind, i in sent if kind == "command"]
    assert answered("beacons") == [i for kind, i in sent if kind == "beacons"]
    assert all(s["status"] == "accepted" for s in probe.received("/swarm/command_status"))
    wait_until(lambda: all(np.abs(np.array(probe.received(f"/robot_{i}/cmd_vel")[-3:])).max() == 0
                           for i in range(ROBOTS)), 30, "every robot commanded to stop by the final stop")


def test_behavior_state_is_latched_and_a_bad_arena_file_refuses_the_reset(swarm, tmp_path):
    """A late subscriber gets the latest state at once; an arena_file that does not load leaves the old arena."""
    from swarm_behaviors.node import STATE_QOS

    probe = swarm
    probe.record("/swarm/behavior_state", String, qos=STATE_QOS, convert=lambda m: json.loads(m.data))
    wait_until(lambda: probe.received("/swarm/behavior_state"), 20, "the latched behaviour state")
    state = probe.received("/swarm/behavior_state")[-1]
    assert len(state["behaviors"]) == ROBOTS and len(state["targets"]) == ROBOTS and "beacons" in state
    bad = tmp_path / "bad.json"
    bad.write_text('{"version": 1, "mission": "foraging", "walls": [{"start": [0, 0], "end": [0, 0]}]}')
    assert all(r.successful for r in probe.set_parameters("swarm_behaviors", {"arena_file": str(bad)}))
    try:
        response = probe.call("/swarm_behaviors/reset", Trigger)
        assert not response.success and "walls[0]: has zero length" in response.message, response.message
    finally:
        probe.set_parameters("swarm_behaviors", {"arena_file": arena_path("foraging")})
    assert probe.call("/swarm_behaviors/reset", Trigger).success
    done = swarmgail("teleop", "stop", "--robots", "all")
    assert done.returncode == 0 and done.stdout.startswith("accepted"), done.stdout + done.stderr


def test_a_bumper_publisher_with_incompatible_qos_is_named_in_the_log(swarm):
    """The bumpers are taken outside the executor, but a best-effort driver still gets rclpy's warning."""
    probe = swarm
    probe.node.create_publisher(Bool, "/robot_0/bumper", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    wait_until(lambda: "'/robot_0/bumper', offering incompatible QoS" in probe.behaviors_log.read_text(), 60,
               "the behaviours node's incompatible-QoS warning")
