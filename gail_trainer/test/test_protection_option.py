"""``--protection``: the trainer's simulator and the evaluation run the robots' protection layer."""
import argparse

import numpy as np

from gail_trainer.config import TrainConfig, add_config_arguments, config_from_args
from gail_trainer.evaluation import evaluate_policy
from gail_trainer.training import make_backend
from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW, OBS_LABELS
from turtlebot_controller.policy_runtime import save_policy


def test_protection_option_reaches_the_simulator_and_the_evaluation(tmp_path):
    parser = argparse.ArgumentParser()
    add_config_arguments(parser, algo="ppo")
    on = config_from_args(parser.parse_args(["--mission", "full_speed", "--out", str(tmp_path / "r"), "--protection",
                                             "--envs", "2", "--timesteps", "400"]))
    off = config_from_args(parser.parse_args(["--mission", "full_speed", "--out", str(tmp_path / "r"), "--envs", "2",
                                              "--timesteps", "400"]))
    assert on.protection and not off.protection
    assert make_backend(on)._sims[0].sim.protection.shape == (2, 3)
    assert make_backend(off)._sims[0].sim.protection is None
    # a policy that drives straight at full speed: the walls stop it, unless the layer turns it away
    save_policy(tmp_path / "forward", weights=[np.zeros((4, 10)), np.zeros((2, 4))],
                biases=[np.zeros(4), np.array([1.0, 0.0])], activation="tanh", obs_labels=OBS_LABELS,
                action_low=ACTION_LOW, action_high=ACTION_HIGH)
    cfg = TrainConfig(algo="ppo", mission="full_speed", out=str(tmp_path / "r"), envs=2, timesteps=400,
                      episode_seconds=30.0)
    seeds = (1, 2, 3)
    plain = evaluate_policy(tmp_path / "forward", cfg, seeds)
    guarded = evaluate_policy(tmp_path / "forward", cfg, seeds, protection=True)
    assert (guarded > plain).all(), (plain, guarded)
