"""The --sim ros backend: the gail_trainer node drives real lock-step simulator nodes over DDS."""
import numpy as np
import pytest
import rclpy
from std_msgs.msg import Float64MultiArray

from gail_trainer.lockstep_client import GailTrainerNode
from gail_trainer.lockstep_launch import lockstep_nodes
from gail_trainer.sim_backend import LocalSim
from gail_trainer.swarm_task import SwarmTask, default_arena_path, mission_arena
from gail_trainer.swarm_vec_env import SwarmVecEnv
from swarm_interface.domain import DomainBusy
from swarm_sim_node.lockstep import OP_STEP, LockstepError, decode_reply, encode_request
from swarm_sim_node.lockstep_node import to_float64_array

pytestmark = pytest.mark.ros
MISSION = "foraging"  # the arena with patches: colours and foraging rewards cross the wire too


@pytest.fixture(scope="module")
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def rollout(env, steps, seed):
    rng = np.random.default_rng(seed)
    out = [env.reset()]
    rewards = []
    for _ in range(steps):
        obs, rew, _, infos = env.step(rng.uniform(-1, 1, (env.num_envs, 2)).astype(np.float32))
        out.append(np.stack([i["terminal_observation"] for i in infos]) if "terminal_observation" in infos[0]
                   else obs)
        rewards.append(rew)
    return np.stack(out), np.stack(rewards)


def test_same_seed_same_trajectories_in_process_and_over_ros(ros):
    arena = mission_arena(MISSION)
    shards = (3, 2)
    with lockstep_nodes(shards, robots=3, arena_file=default_arena_path(MISSION), check_domain=False) as names:
        node = GailTrainerNode(sim_nodes=names, n_robots=3, control_period=1.0, mission=MISSION, timeout=30)
        try:
            assert node.shards == shards and node.n_envs == 5
            ros_env = SwarmVecEnv(SwarmTask(mission=MISSION, backend=node, episode_seconds=12.0,
                                            bounds=arena.bounds), seed=9)
            got = rollout(ros_env, 14, seed=4)  # past one episode end
        finally:
            node.close()
    local = LocalSim(arena, shards=shards, n_robots=3)
    want = rollout(SwarmVecEnv(SwarmTask(mission=MISSION, backend=local, episode_seconds=12.0,
                                         bounds=arena.bounds), seed=9), 14, seed=4)
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    assert np.ptp(got[0][:, :, 0]) > 0.1  # the robots did move


def test_bad_requests_are_rejected_and_the_node_keeps_serving(ros):
    with lockstep_nodes((2,), robots=3, arena_file=default_arena_path(MISSION), prefix="bad",
                        check_domain=False) as names:
        node = GailTrainerNode(sim_nodes=names, n_robots=3, control_period=1.0, timeout=30)
        try:
            pub = node._requests["/" + names[0]]
            node._seq = 41
            pub.publish(Float64MultiArray(data=to_float64_array(encode_request(42, OP_STEP, cmd=np.zeros((1, 3, 2))))))
            reply = _wait_reply(node, names[0], 42)
            with pytest.raises(LockstepError, match="rejected"):
                decode_reply(reply)
            node.reset(3)
            state = node.step(np.full((2, 3, 2), 0.2))
            assert state.obs.shape == (2, 3, 10) and np.isfinite(state.pos).all()
        finally:
            node.close()


def test_missing_or_mismatched_nodes_give_clear_errors(ros):
    with pytest.raises(TimeoutError, match="no lock-step node answers at /nobody_here"):
        GailTrainerNode(sim_nodes=["nobody_here"], n_robots=3, control_period=1.0, timeout=1.5)
    with lockstep_nodes((1,), robots=2, arena_file=default_arena_path(MISSION), prefix="odd") as names:
        with pytest.raises(ValueError, match=r"simulates 2 robots per env, not 3.*'foraging', not 'aggregation'"):
            GailTrainerNode(sim_nodes=names, n_robots=3, control_period=1.0, mission="aggregation", timeout=30)
        # a second trainer launching nodes of the same names would drive the first one's node too
        with pytest.raises(DomainBusy, match=r"is busy: a node announces itself on /odd_0/info"):
            with lockstep_nodes((1,), robots=2, arena_file=default_arena_path(MISSION), prefix="odd"):
                pass


def _wait_reply(node, name, seq):
    import time
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        data = node._replies.get("/" + name)
        if data is not None and int(data[0]) == seq:
            return data
        node._executor.spin_once(timeout_sec=0.1)
    raise TimeoutError("no reply")


def test_a_training_run_over_ros_equals_the_in_process_run(tmp_path):
    """`swarmgail train ppo --sim ros` with one lock-step node learns exactly what the in-process run learns."""
    from gail_trainer.run_files import RunFiles, read_rounds
    from swarmgail.cli import main as swarmgail
    from turtlebot_controller.policy_runtime import load_policy

    common = ["train", "ppo", "--mission", "aggregation", "--envs", "3", "--timesteps", str(2 * 3 * 3 * 51),
              "--snapshots", "2", "--eval-episodes", "2", "--no-progress"]
    assert swarmgail([*common, "--out", str(tmp_path / "local")]) == 0
    assert swarmgail([*common, "--out", str(tmp_path / "ros"), "--sim", "ros", "--launch-sim-nodes", "1"]) == 0
    local, ros = (read_rounds(RunFiles(tmp_path / n).rounds_csv) for n in ("local", "ros"))
    assert [r["mission_return_mean"] for r in ros] == [r["mission_return_mean"] for r in local]
    a, b = (load_policy(tmp_path / n / "policy.npz") for n in ("local", "ros"))
    assert all(np.array_equal(x, y) for x, y in zip(a.weights, b.weights))
