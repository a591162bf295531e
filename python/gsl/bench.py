"""`python -m gsl.bench`: steps per second of the vector environment stepped from Python,
against the same environments stepped in a Rust loop (same actions, same seeds), alternating
the two so both see the same machine.

    python -m gsl.bench [--envs 8] [--steps 300] [--rounds 3] [--agent panda]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gsl.envs import TurnFaucetVecEnv


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m gsl.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--steps", type=int, default=300, help="vector steps per measurement")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--agent", default=None)
    args = ap.parse_args(argv)
    envs = TurnFaucetVecEnv(args.envs, agent=args.agent)
    actions = np.random.default_rng(0).uniform(-1, 1, (args.steps, args.envs, envs.single_action_space.shape[0]))
    actions = actions.astype(np.float32)
    print(f"{args.envs} envs, agent {envs.task_spec['agent']}, {args.steps} steps per round (env steps/s)")
    print(f"{'round':>5} {'rust loop':>12} {'python loop':>12} {'python/rust':>12}")
    ratios = []
    for r in range(args.rounds):
        envs.reset(seed=r)
        rust = envs._core.step_many(actions)
        envs.reset(seed=r)
        t = time.perf_counter()
        for a in actions:
            envs.step(a)
        py = args.steps * args.envs / (time.perf_counter() - t)
        ratios.append(py / rust)
        print(f"{r:>5} {rust:>12.0f} {py:>12.0f} {py / rust:>11.1%}")
    print(f"median python/rust: {np.median(ratios):.1%}")


if __name__ == "__main__":
    main()
