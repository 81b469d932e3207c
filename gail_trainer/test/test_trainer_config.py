"""The run configuration, its command line, the snapshot schedule and the lock-step wire format."""
import argparse

import numpy as np
import pytest

from gail_trainer.config import TrainConfig, add_config_arguments, config_from_args, field_docs
from gail_trainer.run_files import RunConflict, open_run, snapshot_rounds
from gail_trainer.swarm_task import mission_arena
from swarm_sim_node.lockstep import (
    OP_RESET,
    OP_STEP,
    LockstepError,
    LockstepSim,
    SimState,
    decode_reply,
    decode_request,
    encode_reply,
    encode_request,
)


def test_every_field_is_documented_and_an_option():
    docs = field_docs()
    assert set(docs) == set(TrainConfig.__dataclass_fields__)
    parser = argparse.ArgumentParser()
    add_config_arguments(parser, algo="gail")
    help_text = parser.format_help()
    for name in docs:
        if name != "algo":
            assert "--" + name.replace("_", "-") in help_text
    args = parser.parse_args(["--mission", "foraging", "--out", "runs/x", "--demos", "a,b", "--disc-hidden", "16,8",
                              "--gamma", "0.9"])
    cfg = config_from_args(args)
    assert (cfg.algo, cfg.demos, cfg.disc_hidden, cfg.gamma, cfg.envs) == ("gail", ("a", "b"), (16, 8), 0.9, 64)


def test_invalid_configurations_name_each_problem():
    with pytest.raises(ValueError) as err:
        TrainConfig(algo="gail", mission="x", envs=0, control_period=0.3, learning_rate=-1)
    text = str(err.value)
    for part in ("mission: must be one of", "demos: gail needs", "envs: must be >= 1", "learning_rate: must be"):
        assert part in text
    with pytest.raises(ValueError, match="episode_seconds: 51.0 is not a multiple of control_period 0.7"):
        TrainConfig(algo="ppo", control_period=0.7)


def test_round_sizes_and_snapshot_schedule():
    cfg = TrainConfig(algo="ppo")
    assert cfg.round_timesteps == 64 * 3 * 51 and cfg.round_timesteps % cfg.batch_size == 0
    assert cfg.rounds == cfg.timesteps // cfg.round_timesteps
    s = snapshot_rounds(250, 100)
    assert len(s) == 100 and s[-1] == 250 and s == sorted(set(s))
    assert snapshot_rounds(7, 100) == list(range(1, 8))


def test_a_run_directory_refuses_another_configuration(tmp_path):
    cfg = TrainConfig(algo="ppo", out=str(tmp_path / "r"))
    open_run(cfg)
    open_run(TrainConfig(algo="ppo", out=str(tmp_path / "r"), sim="ros"))  # the backend may change on resume
    with pytest.raises(RunConflict, match="differs in seed, envs"):
        open_run(TrainConfig(algo="ppo", out=str(tmp_path / "r"), seed=4, envs=8))
    open_run(TrainConfig(algo="ppo", out=str(tmp_path / "r"), seed=4), overwrite=True)
    assert TrainConfig.load(tmp_path / "r" / "config.json").seed == 4


def test_lockstep_wire_format_round_trips_and_rejects_bad_requests():
    core = LockstepSim(mission_arena("foraging"), n_envs=2, n_robots=3)
    reply = core.handle(encode_request(7, OP_RESET, seed=12))
    seq, state = decode_reply(reply)
    assert seq == 7 and state.obs.shape == (2, 3, 10) and state.obs.dtype == np.float32
    again = LockstepSim(mission_arena("foraging"), n_envs=2, n_robots=3).reset(12)
    assert np.array_equal(state.pos, again.pos) and np.array_equal(state.obs, again.obs)
    assert np.array_equal(state.theta, again.theta) and np.array_equal(state.theta, core.sim.theta)
    seq, state = decode_reply(core.handle(encode_request(8, OP_STEP, cmd=np.full((2, 3, 2), 0.3))))
    assert seq == 8 and (state.speed > 0).any()
    assert np.array_equal(SimState.concat(state.split([1, 1])).pos, state.pos)
    for bad, problem in ((encode_request(9, OP_STEP, cmd=np.zeros((1, 3, 2))), "cmd: this simulator has 2 envs"),
                         (encode_request(9, OP_RESET, seed=-1), "seed: must be an integer"),
                         (np.array([9.0, 5.0, 0.0]), "op: must be"), (np.array([1.0]), "request: need at least")):
        with pytest.raises(LockstepError, match=problem):
            decode_request(bad, n_envs=2, n_robots=3)
    with pytest.raises(LockstepError, match="rejected"):
        decode_reply(core.error_reply(np.array([9.0, 5.0])))
    with pytest.raises(LockstepError, match="do not fit"):
        decode_reply(encode_reply(1, state)[:-1])
