"""``--observation``: a policy that observes more than the paper's 10 values, from training to the robot."""
from __future__ import annotations

import numpy as np
import pytest

from gail_trainer.config import TrainConfig
from gail_trainer.demonstrations import bag_demonstrations, from_rollout, load_demonstrations
from gail_trainer.evaluation import policy_rollout
from gail_trainer.swarm_task import mission_arena
from gail_trainer.train import train
from swarm_interface.workspace import BAG_DIR
from swarm_robot.observation_sets import observation_labels
from swarm_robot.robot_model import OBS_DIM
from turtlebot_controller.core import ControllerCore
from turtlebot_controller.policy_runtime import load_policy

DEMO = str(BAG_DIR / "foraging" / "demo")


def _config(tmp_path, **kw) -> TrainConfig:
    return TrainConfig(algo="gail", mission="foraging", demos=(DEMO,), envs=2, timesteps=2 * 306, snapshots=2,
                       n_epochs=1, seed=2, out=str(tmp_path / "run"), **kw)


def test_demonstrations_carry_the_heading_and_patch_memory_of_their_rollouts():
    cfg = TrainConfig(algo="gail", mission="foraging", demos=(DEMO,), observation="heading_patch")
    demos = load_demonstrations(cfg)
    rollout, _, _ = bag_demonstrations(DEMO, mission="foraging", n_rollouts=cfg.demo_rollouts)
    n = rollout.obs.shape[2]
    for k, traj in enumerate(demos.trajectories):
        e, i = divmod(k, n)
        assert traj.obs.shape == (rollout.n_steps + 1, 34 + 4)
        assert np.array_equal(traj.obs[:, :OBS_DIM], rollout.obs[:, e, i])
        assert np.allclose(traj.obs[:, 34], np.cos(rollout.theta[:, e, i]), atol=1e-6)
        assert np.allclose(traj.obs[:, 35], np.sin(rollout.theta[:, e, i]), atol=1e-6)
    black = np.concatenate([t.obs[:, 37] for t in demos.trajectories])
    assert 0 < black.mean() < 1  # the foraging loop reaches the source and leaves it for the nest


def test_a_heading_policy_trains_exports_and_sees_the_same_on_the_controller(tmp_path):
    cfg = _config(tmp_path, observation="heading_patch")
    policy = load_policy(train(cfg, progress=False))
    assert policy.obs_labels == observation_labels("heading_patch") and policy.observation == "heading_patch"
    rollout = policy_rollout(cfg.out, cfg, seeds=(5,))
    assert rollout.obs.shape[-1] == OBS_DIM + 4
    assert np.allclose(rollout.acts[:, 0], policy(rollout.obs[:-1, 0]))
    # the robot's controller rebuilds the extras from motion-capture poses and the arena's patches alone
    core = ControllerCore(policy=policy, observation=policy.observation, robots=[0, 1, 2], robot=0,
                          arena=mission_arena("foraging"))
    assert "pose of robot 0" in core.needed
    for t in range(rollout.n_steps):
        now = t * 10**9
        for r in range(3):
            core.on_pose(r, *rollout.pos[t, 0, r], rollout.theta[t, 0, r], now)
        core.on_odom(float(rollout.obs[t, 0, 0, 0]), now)
        decision = core.step(now)
        assert np.allclose(decision.obs[OBS_DIM:], rollout.obs[t, 0, 0, OBS_DIM:], atol=1e-6), t
        assert np.allclose(decision.obs[1:9], rollout.obs[t, 0, 0, 1:9], atol=1e-5), t
        assert np.allclose(decision.cmd, policy(decision.obs))


def test_demonstrations_of_another_observation_set_are_refused(tmp_path):
    rollout, _, _ = bag_demonstrations(DEMO, mission="foraging", n_rollouts=1)
    with pytest.raises(ValueError, match="observation: the demonstrations hold 34 values per observation, "
                                         "observation set 'heading' has 36"):
        train(_config(tmp_path, observation="heading"), demonstrations=from_rollout(rollout, source="scripted"),
              progress=False)
    with pytest.raises(ValueError, match="observation: must be one of paper, heading, heading_patch"):
        _config(tmp_path, observation="gps")


def _homing(local: np.ndarray, memory: bool) -> np.ndarray:
    """A hand-written foraging policy on the extras: face the source (east) until the last patch was the
    source, then the nest (west); turn at most what one control period achieves, drive when facing it."""
    heading = np.arctan2(local[..., OBS_DIM + 1], local[..., OBS_DIM])
    carrying = local[..., OBS_DIM + 3] > 0 if memory else np.zeros(heading.shape, dtype=bool)
    err = np.angle(np.exp(1j * (np.where(carrying, np.pi, 0.0) - heading)))
    return np.stack([np.where(np.abs(err) < 0.5, 0.31, 0.0), np.clip(err, -1.9, 1.9)], axis=-1)


def test_the_heading_and_patch_memory_are_enough_to_forage_and_the_memory_is_needed():
    from gail_trainer.rollouts import run_policy

    arena, seeds = mission_arena("foraging"), range(6)
    with_memory = run_policy(lambda local, _: _homing(local, True), arena=arena, seeds=seeds,
                             observation="heading_patch").returns
    heading_only = run_policy(lambda local, _: _homing(local, False), arena=arena, seeds=seeds,
                              observation="heading_patch").returns
    # the shipped demonstration collects 192; the best trivial policy on the paper's observation about 21
    assert with_memory.mean() > 100, with_memory
    assert heading_only.max() <= 3 * 10, heading_only  # each robot picks up once and never delivers
