"""Robot-steps per second of the batched simulator, against VMAS measured in the same run.

One robot-step is one robot advanced by one physics step WITH its sensors read:
``SwarmSim.physics_step()`` followed by ``SwarmSim.observe()`` (E, N, 10). The case:
N = 3 robots, E = 1, 64, 1024, 4096 environments of the empty 4 m x 4 m "full_speed"
arena, random commands (v uniform [0, V_MAX], w uniform [-W_MAX, W_MAX]) resampled every
10 physics steps (the sampling and ``set_command`` are inside the timed loop), timed after
``SETTLE_STEPS`` untimed steps have spread the robots over the arena.

The baseline is VMAS (``vmas`` from PyPI, pinned in ``vmas-requirements.txt``), scenario
"dispersion" with 3 agents, CPU device, ``env.step`` with random actions resampled every
10 steps, at the same E; robot-steps = env-steps x 3. VMAS runs as a subprocess of the
benchmark venv (``build/bench-venv``, made by ``make bench-setup``; its python can be
overridden with the ``BENCH_VENV_PYTHON`` environment variable), once per E and torch
thread count. It is timed with ``torch.set_num_threads(2)`` (the machine has 2 cores)
and also with 1 thread: on a shared machine torch's second thread often waits for a busy
core and 1 thread is then faster, so the ratio uses whichever VMAS run was faster, and
the record names its thread count.

Records: ``sim_engine_robot_steps`` (ours, robot-steps/s, ratio = ours / VMAS) and
``vmas_dispersion_env_steps`` (VMAS alone, env-steps/s, directly comparable with the
figures quoted in the issue) per E and thread count.
"""
from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
from timing import FULL, QUICK, Protocol, best_rate

from swarm_interface.workspace import ARENA_DIR, REPO_ROOT
from swarm_robot.arena import Arena, load_arena
from swarm_robot.robot_model import V_MAX, W_MAX
from swarm_sim_node.engine import SwarmSim

ENVS = (1, 64, 1024, 4096)
ROBOTS = 3
RESAMPLE_EVERY = 10
"""Physics steps between new random commands."""
SETTLE_STEPS = 300
"""Untimed physics steps (30 s simulated) before the warm-up: robots spawn bunched in the
centre and take ~10 s to reach the walls, where contacts make steps dearer; timing starts in
that steady state whatever the machine's speed."""
TORCH_THREADS = (2, 1)
"""VMAS is timed at each of these torch thread counts; the first is the nominal one."""
MISSION = "full_speed"
VMAS_SCRIPT = Path(__file__).with_name("vmas_dispersion.py")
DEFAULT_BENCH_PYTHON = REPO_ROOT / "build" / "bench-venv" / "bin" / "python"
VMAS_TIMEOUT = 300.0
"""Seconds one VMAS subprocess may take before the benchmark gives up on it."""


def bench_python() -> Path:
    """The benchmark venv's python (``BENCH_VENV_PYTHON`` or ``build/bench-venv``); raises if missing."""
    path = Path(os.environ.get("BENCH_VENV_PYTHON", DEFAULT_BENCH_PYTHON))
    if not os.access(path, os.X_OK):
        raise RuntimeError(f"benchmark venv python {path} not found: run `make bench-setup` (VMAS lives there)")
    return path


def arena() -> Arena:
    """The empty 4x4 arena: ``full_speed.json`` from the arena directory, or the default Arena."""
    path = ARENA_DIR / f"{MISSION}.json"
    return load_arena(path, ROBOTS) if path.exists() else Arena(mission=MISSION)


def ours(n_envs: int, protocol: Protocol, seed: int = 0) -> float:
    """Robot-steps per second of ``physics_step`` + ``observe`` at ``n_envs`` environments."""
    sim = SwarmSim(arena(), n_envs=n_envs, n_robots=ROBOTS, seed=seed)
    rng = np.random.default_rng(seed)
    low, high = np.array([0.0, -W_MAX]), np.array([V_MAX, W_MAX])

    def chunk() -> float:
        sim.set_command(rng.uniform(low, high, size=(n_envs, ROBOTS, 2)))
        for _ in range(RESAMPLE_EVERY):
            sim.physics_step()
            sim.observe()
        return RESAMPLE_EVERY * n_envs * ROBOTS

    for _ in range(SETTLE_STEPS // RESAMPLE_EVERY):
        chunk()
    return best_rate(chunk, protocol)


def vmas(n_envs: int, threads: int, protocol: Protocol) -> dict:
    """Run :mod:`vmas_dispersion` in the benchmark venv; its decoded JSON output."""
    cmd = [str(bench_python()), str(VMAS_SCRIPT), "--envs", str(n_envs), "--agents", str(ROBOTS),
           "--threads", str(threads), "--repeats", str(protocol.repeats), "--seconds", str(protocol.seconds),
           "--warmup", str(protocol.warmup), "--resample", str(RESAMPLE_EVERY)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=VMAS_TIMEOUT)
    if done.returncode != 0:
        raise RuntimeError(f"VMAS run {' '.join(cmd)} failed ({done.returncode}):\n{done.stderr.strip()}")
    try:
        return json.loads(done.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        raise RuntimeError(f"VMAS run printed no JSON line: {done.stdout!r} {done.stderr!r}") from None


def run(*, quick: bool = False, envs: tuple[int, ...] = ENVS) -> list[dict]:
    """Time ours and VMAS at each E (interleaved, so drifting machine load hits both alike); the records."""
    bench_python()  # fail before timing anything if the venv is missing
    protocol = QUICK if quick else FULL
    records = []
    for e in envs:
        value = ours(e, protocol)
        runs = [vmas(e, t, protocol) for t in TORCH_THREADS]
        for r in runs:
            records.append({
                "benchmark": "vmas_dispersion_env_steps",
                "params": {"envs": e, "agents": ROBOTS, "torch_threads": r["torch_threads"], "device": r["device"],
                           "vmas": r["vmas"], "torch": r["torch"], "timing": r["statistic"]},
                "value": r["env_steps_per_s"], "unit": "env-steps/s",
                "baseline": None, "baseline_value": None, "ratio": None,
            })
        best = max(runs, key=lambda r: r["env_steps_per_s"])
        base = best["env_steps_per_s"] * ROBOTS
        records.append({
            "benchmark": "sim_engine_robot_steps",
            "params": {"envs": e, "robots": ROBOTS, "arena": MISSION, "timing": protocol.statistic,
                       "baseline_torch_threads": best["torch_threads"]},
            "value": value, "unit": "robot-steps/s",
            "baseline": "vmas_dispersion", "baseline_value": base, "ratio": value / base,
        })
    return records

