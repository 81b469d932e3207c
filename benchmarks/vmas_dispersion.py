"""Time VMAS ``env.step`` on the "dispersion" scenario; prints one JSON object on stdout.

Runs in the separate benchmark venv (``make bench-setup``, ``build/bench-venv``), never in
the project's ``.venv``: VMAS pulls the old ``gym`` package, which breaks ``imitation``.
It imports nothing from the project, so it runs with only torch and vmas installed.

Protocol (the one :mod:`sim_engine` uses for our simulator, from :mod:`timing`): CPU
device, random actions from ``env.get_random_actions()`` resampled every ``--resample``
steps, a warm-up, then the best of ``--repeats`` timed runs of at least ``--seconds``
each. Output::

    {"envs": E, "agents": N, "env_steps_per_s": best rate, "statistic": "best of 5 ...",
     "torch_threads": 2, "torch": "2.13.0+cpu", "vmas": "1.5.2", "device": "cpu"}
"""
from __future__ import annotations

import argparse
import json
import sys

import torch
import vmas
from timing import Protocol, best_rate


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, required=True, help="batch size E")
    parser.add_argument("--agents", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=0.5, help="minimum wall time of one timed repeat")
    parser.add_argument("--warmup", type=float, default=0.3, help="seconds of untimed stepping first")
    parser.add_argument("--resample", type=int, default=10, help="steps between new random actions")
    parser.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.envs < 1 or args.agents < 1 or args.repeats < 1 or args.resample < 1:
        parser.error("--envs, --agents, --repeats and --resample must be >= 1")

    torch.set_num_threads(args.threads)
    env = vmas.make_env(scenario="dispersion", num_envs=args.envs, device="cpu", continuous_actions=True,
                        seed=args.seed, n_agents=args.agents)
    env.reset()

    def chunk() -> float:
        actions = env.get_random_actions()
        for _ in range(args.resample):
            env.step(actions)
        return args.resample * args.envs

    protocol = Protocol(repeats=args.repeats, seconds=args.seconds, warmup=args.warmup)
    with torch.no_grad():
        value = best_rate(chunk, protocol)
    json.dump({"envs": args.envs, "agents": args.agents, "env_steps_per_s": value, "statistic": protocol.statistic,
               "torch_threads": torch.get_num_threads(), "torch": torch.__version__,
               "vmas": vmas.__version__, "device": "cpu"}, sys.stdout)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
