"""A failed write (a full disk) in every writer: one line, exit status 1, nothing half-written that looks complete.

The faults are injected into :mod:`swarm_interface.atomic`'s steps: ``_sync`` (the fsync of a
complete temporary, where a full disk shows at the latest) first cuts the temporary to half, as
ENOSPC leaves it, then raises; ``_replace`` (the rename into place) raises. Covered: the helpers
themselves; an exported policy (no .npz without its .json, no truncated one); a training run
failing at a checkpoint (the command's line, the previous checkpoint intact, the rerun resumes
from it into the uninterrupted run bit for bit); ``swarmgail evaluate``; an experiment job's
record (not counted done, run again) and the Ray engine stopping on it.
"""
from __future__ import annotations

import errno
import functools
import json
import os
import pickle
import sys

import numpy as np
import pytest
import torch

from gail_trainer.experiment.engine import (
    JobWriteError,
    append_session,
    done_jobs,
    execute,
    load_marker,
    read_marker,
    run_jobs,
)
from gail_trainer.experiment.grid import Job
from gail_trainer.run_comparison import compare_runs
from gail_trainer.run_files import RunFiles, read_rounds
from swarm_interface import atomic
from swarm_interface.atomic import AtomicFiles, WriteError, atomic_open, atomic_path, atomic_write_text, describe
from swarmgail.cli import main as swarmgail
from turtlebot_controller.policy_runtime import PolicyFormatError, load_policy, save_policy

ENOSPC_TEXT = "no space left on device"


def cut_and_fail(tmp, target, *, code: int = errno.ENOSPC):
    """What a full disk does to a write: the temporary holds half the bytes, then the OSError."""
    with open(tmp, "r+b") as fh:
        fh.truncate(os.path.getsize(tmp) // 2)
    raise OSError(code, os.strerror(code))


def fail_sync(monkeypatch, *names: str, code: int = errno.ENOSPC) -> list:
    """Make writing any file whose path ends with one of ``names`` fail; the paths that failed."""
    real, hits = atomic._sync, []

    def sync(tmp, target):
        if str(target).endswith(names):
            hits.append(str(target))
            cut_and_fail(tmp, target, code=code)
        real(tmp, target)

    monkeypatch.setattr(atomic, "_sync", sync)
    return hits


def temporaries(root) -> list:
    return sorted(str(p) for p in root.rglob("*") if p.name.endswith(atomic.TEMP_SUFFIX))


# ------------------------------------------------------------------- helpers


def test_a_failed_write_leaves_the_old_file_and_names_the_target(tmp_path, monkeypatch):
    target = tmp_path / "a.json"
    atomic_write_text(target, "old\n")
    plain = tmp_path / "plain"
    plain.write_text("x")
    assert target.stat().st_mode == plain.stat().st_mode  # the usual permissions, not a temporary's 0600
    fail_sync(monkeypatch, "a.json")
    with pytest.raises(WriteError) as info:
        atomic_write_text(target, "new, longer content\n")
    assert target.read_text() == "old\n" and temporaries(tmp_path) == []
    err = info.value
    assert (err.errno, err.filename) == (errno.ENOSPC, str(target)) and isinstance(err, OSError)
    assert describe(err) == f"{ENOSPC_TEXT} writing {target}"
    assert pickle.loads(pickle.dumps(err)).filename == str(target)  # a Ray worker hands it to the driver

    # the tool's own error, mid-write, is named for the target too; an exception that is no OSError passes
    with pytest.raises(WriteError, match="Permission denied") as info, atomic_open(tmp_path / "b.csv", "w") as fh:
        fh.write("half")
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))
    assert info.value.filename == str(tmp_path / "b.csv") and describe(info.value).startswith("permission denied")
    with pytest.raises(KeyError), atomic_path(tmp_path / "c.npz") as tmp:
        np.savez(tmp, a=np.zeros(3))
        raise KeyError("x")
    assert not (tmp_path / "b.csv").exists() and not (tmp_path / "c.npz").exists() and temporaries(tmp_path) == []


def test_a_tool_writing_to_the_temporary_path_writes_the_same_bytes(tmp_path):
    """The temporary has the target's name: torch's archive folder, numpy's suffix, matplotlib's format."""
    state = {"w": torch.arange(5.0), "rng": np.random.default_rng(1).bit_generator.state}
    torch.save(state, tmp_path / "trainer.pt")
    (tmp_path / "atomic").mkdir()
    with atomic_path(tmp_path / "atomic" / "trainer.pt") as tmp:
        torch.save(state, tmp)
    assert (tmp_path / "atomic" / "trainer.pt").read_bytes() == (tmp_path / "trainer.pt").read_bytes()
    with atomic_path(tmp_path / "atomic" / "f.npz") as tmp:
        np.savez(tmp, a=np.arange(3))  # numpy appends .npz to a path without it
    assert sorted(p.name for p in (tmp_path / "atomic").iterdir()) == ["f.npz", "trainer.pt"]


def test_files_replaced_together_never_leave_the_marker_beside_new_companions(tmp_path, monkeypatch):
    a, b = tmp_path / "x.json", tmp_path / "x.npz"
    for p in (a, b):
        p.write_text("old")
    real = atomic._replace

    def replace(tmp, target):
        if target == b:
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        real(tmp, target)

    monkeypatch.setattr(atomic, "_replace", replace)
    with pytest.raises(WriteError, match="Input/output error") as info, AtomicFiles() as files:
        files.write_text(a, "new")
        files.write_text(b, "new")
    assert info.value.filename == str(b)
    assert a.read_text() == "new" and not b.exists() and temporaries(tmp_path) == []


# ------------------------------------------------------------ exported policy


def policy_arrays(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    return {"weights": [rng.normal(size=(4, 10)), rng.normal(size=(2, 4))], "biases": [rng.normal(size=4),
            rng.normal(size=2)], "activation": "tanh", "obs_labels": load_labels(), "action_low": [-0.31, -1.9],
            "action_high": [0.31, 1.9], "metadata": {"seed": seed}}


def load_labels() -> list[str]:
    from swarm_robot.observation_sets import observation_labels

    return list(observation_labels("paper"))


@pytest.mark.parametrize("failing", [".npz", ".json"])
def test_a_failed_policy_export_leaves_no_policy_or_the_previous_one(tmp_path, monkeypatch, failing):
    fresh, kept = tmp_path / "fresh" / "policy", tmp_path / "kept" / "policy"
    save_policy(kept, **policy_arrays(1))
    hits = fail_sync(monkeypatch, failing)
    for stem in (fresh, kept):
        with pytest.raises(WriteError) as info:
            save_policy(stem, **policy_arrays(2))
        assert info.value.filename == str(stem.with_suffix(failing)) and info.value.errno == errno.ENOSPC
    assert len(hits) == 2
    assert not fresh.with_suffix(".npz").exists() and not fresh.with_suffix(".json").exists()
    old = load_policy(kept)  # the previous export, whole: both files as they were
    assert old.metadata == {"seed": 1}
    assert np.array_equal(old.weights[0], np.asarray(policy_arrays(1)["weights"][0], dtype=np.float32))
    assert temporaries(tmp_path) == []


def test_a_policy_whose_npz_cannot_be_put_in_place_is_no_policy(tmp_path, monkeypatch):
    stem = tmp_path / "policy"
    save_policy(stem, **policy_arrays(1))
    real = atomic._replace

    def replace(tmp, target):
        if target.suffix == ".npz":
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        real(tmp, target)

    monkeypatch.setattr(atomic, "_replace", replace)
    with pytest.raises(WriteError):
        save_policy(stem, **policy_arrays(2))
    assert not stem.with_suffix(".npz").exists()  # not the old weights beside the new layout
    with pytest.raises(PolicyFormatError, match="no such file"):
        load_policy(stem)


# ------------------------------------------------------------------ training

TINY = ["train", "gail", "--mission", "full_speed", "--timesteps", str(4 * 306), "--envs", "2", "--snapshots", "4",
        "--demo-batch-size", "128", "--n-epochs", "1", "--seed", "3", "--no-progress"]
"""4 rounds of 2 envs x 3 robots x 51 steps, a snapshot and a checkpoint after each (the grid test's TINY)."""


@pytest.fixture(scope="module")
def whole_run(demo_bag, tmp_path_factory):
    """The uninterrupted tiny GAIL run."""
    out = tmp_path_factory.mktemp("whole") / "run"
    assert swarmgail([*TINY, "--demos", str(demo_bag), "--out", str(out)]) == 0
    return out


def test_a_checkpoint_that_cannot_be_written_ends_train_with_one_line_and_the_run_resumes(
        demo_bag, whole_run, tmp_path, monkeypatch, capsys):
    args = [*TINY, "--demos", str(demo_bag), "--out", str(tmp_path / "run")]
    files = RunFiles(tmp_path / "run")
    with monkeypatch.context() as patch:
        hits = fail_sync(patch, "round_00003/ppo.zip")
        capsys.readouterr()
        assert swarmgail(args) == 1
    err = capsys.readouterr().err
    assert hits == [str(files.checkpoint_dir(3) / "ppo.zip")]
    assert err.splitlines() == [f"swarmgail train gail: error: {ENOSPC_TEXT} writing {hits[0]}; the run is "
                                f"resumable from round 2 ({files.checkpoint_dir(2)}): run the same command again"]
    # the previous checkpoint is the newest, whole; nothing half-written is left
    assert files.latest_checkpoint() == (2, files.checkpoint_dir(2))
    assert torch.load(files.checkpoint_dir(2) / "trainer.pt", weights_only=False)["round"] == 2
    assert not (files.checkpoint_dir(3) / "ppo.zip").exists() and temporaries(files.root) == []
    assert [int(r["round"]) for r in read_rounds(files.rounds_csv)] == [0, 1, 2]  # complete rows only
    assert not files.policy.exists()

    assert swarmgail(args) == 0
    assert [int(r["round"]) for r in read_rounds(files.rounds_csv)] == [0, 1, 2, 3]
    diff = compare_runs(whole_run, files.root)
    assert diff.snapshots == 5 and diff.identical, diff  # bit for bit the uninterrupted run


def test_evaluate_ends_with_one_line_naming_what_it_wrote(whole_run, tmp_path, monkeypatch, capsys):
    out = tmp_path / "eval"
    fail_sync(monkeypatch, "returns.png")
    capsys.readouterr()
    assert swarmgail(["evaluate", str(whole_run), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.splitlines() == [f"swarmgail evaluate: error: {ENOSPC_TEXT} writing {out / 'returns.png'}; written "
                                f"in full before it: {out / 'returns.csv'}, {out / 'returns_full_speed.png'}"]
    assert sorted(p.name for p in out.iterdir()) == ["returns.csv", "returns_full_speed.png"]


# ---------------------------------------------------------------- experiment

JOBS = [Job("a", "fake", {"n": 1}), Job("b", "fake", {"n": 2}, deps=("a",)), Job("c", "fake", {"n": 3})]
"""b depends on a; with one Ray slot the engine runs them one at a time."""


def fake_job(job: Job) -> dict:
    return {"n": job.params["n"]}


def test_a_job_whose_record_cannot_be_written_is_not_done(tmp_path, monkeypatch):
    out = tmp_path / "grid"
    with monkeypatch.context() as patch:
        fail_sync(patch, "jobs/a.json")
        with pytest.raises(WriteError) as info:
            execute(JOBS[0], str(out), fake_job)
    assert info.value.filename == str(JOBS[0].marker(out))
    assert read_marker(JOBS[0], out) is None and done_jobs(JOBS, out) == 0 and temporaries(out) == []
    assert execute(JOBS[0], str(out), fake_job)["result"] == {"n": 1}
    assert read_marker(JOBS[0], out)["result"] == {"n": 1} and done_jobs(JOBS, out) == 1
    # a marker cut by an older engine (no fsync before its rename) is no record: the job runs again
    JOBS[2].marker(out).write_text('{"id": "c", "key": "')
    assert load_marker(JOBS[2].marker(out)) is None and read_marker(JOBS[2], out) is None


def test_engine_sessions_are_whole_lines(tmp_path):
    from gail_trainer.experiment.report import _engine_sessions

    (tmp_path / "engine.jsonl").write_text('{"start": 1.0, "end": 2.0}\n{"start": 3.0, "en')  # cut by an older engine
    append_session(tmp_path, {"start": 5.0, "end": 6.0})
    assert [s["start"] for s in _engine_sessions(tmp_path)] == [1.0, 5.0]


def fail_marker_of(job: Job, *, target: str) -> dict:
    """In the Ray worker: the marker of job ``target`` cannot be written, once (the worker is reused)."""
    if job.id == target:
        real = atomic._sync

        def sync(tmp, path):
            if path.name == target + ".json":
                atomic._sync = real
                cut_and_fail(tmp, path)
            real(tmp, path)

        atomic._sync = sync
    return fake_job(job)


@pytest.fixture(scope="module")
def local_ray():
    import ray
    import ray.cloudpickle

    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test module
    os.environ.setdefault("RAY_worker_niceness", "0")
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_the_engine_stops_on_a_job_that_cannot_write_and_reruns_it(local_ray, tmp_path):
    out = tmp_path / "grid"
    execute(JOBS[2], str(out), fake_job)  # c finished in an earlier session
    c_record = JOBS[2].marker(out).read_text()
    lines: list[str] = []
    with pytest.raises(JobWriteError) as info:
        run_jobs(JOBS, out, runner=functools.partial(fail_marker_of, target="a"), report=lines.append, interval=0.2)
    stop = info.value
    assert stop.job_id == "a" and str(stop) == f"job a: {ENOSPC_TEXT} writing {JOBS[0].marker(out)}"
    assert (stop.progress.done, stop.progress.failed, stop.progress.blocked) == (1, 1, 0)  # stopped, b not blocked
    assert read_marker(JOBS[0], out) is None and read_marker(JOBS[1], out) is None and done_jobs(JOBS, out) == 1
    assert temporaries(out) == []
    sessions = [json.loads(line) for line in (out / "engine.jsonl").read_text().splitlines()]
    assert len(sessions) == 1 and sessions[0]["failed"] == 1

    again = run_jobs(JOBS, out, runner=fake_job, report=lines.append, interval=0.2)
    assert (again.done, again.skipped, again.failed) == (3, 1, 0)  # a and b run, c is not run again
    assert read_marker(JOBS[0], out)["result"] == {"n": 1} and JOBS[2].marker(out).read_text() == c_record


def test_experiment_command_ends_with_the_jobs_line(tmp_path, monkeypatch, capsys):
    import gail_trainer.experiment

    out = tmp_path / "grid"
    error = WriteError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(out / "runs" / "x" / "policy.npz"))

    def stopped(spec, **kwargs):
        from gail_trainer.experiment.engine import Progress

        raise JobWriteError("gail/paper/full_speed/scripted/0", error, Progress(total=5))

    monkeypatch.setattr(gail_trainer.experiment, "run_experiment", stopped)
    monkeypatch.setattr("signal.signal", lambda *args: None)  # the command's SIGTERM handler: not in pytest
    assert swarmgail(["experiment", "--missions", "full_speed", "--sources", "scripted", "--runs", "1",
                      "--quick", "--out", str(out)]) == 1
    assert capsys.readouterr().err.splitlines() == [
        f"swarmgail experiment: error: {ENOSPC_TEXT} writing {out / 'runs' / 'x' / 'policy.npz'} "
        f"(job gail/paper/full_speed/scripted/0); kept: the records of 0 of 3 jobs done ({out / 'jobs'}); "
        f"the same command runs the others"]
