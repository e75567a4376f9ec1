"""FireSwarm-v0's step time: the default observation (no planner features) beside
planner_features=True, and N envs stepped by Gymnasium's synchronous vector env and by pyroswarm's
vector entry point (one batched engine step for all N), all in the same run, on the same episode
seeds and actions.

    python benchmarks/bench_gym.py [--scenario forest20-a] [--steps 200] [--envs 4]

Prints milliseconds per env step (the median of --repeats passes) and the ratios.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def per_step(make, steps: int, seed: int) -> float:
    """Seconds per step of env `make()` over `steps` steps of seeded random actions."""
    env = make()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    episode = seed
    t0 = time.perf_counter()
    for _ in range(steps):
        a = rng.integers(0, env.action_space.nvec, size=env.action_space.shape)
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            episode += 1
            env.reset(seed=episode)
    return (time.perf_counter() - t0) / steps


def vector_per_step(scenario: str, n: int, steps: int, seed: int, mode: str = "sync") -> float:
    """Seconds per env step of gymnasium.make_vec(..., vectorization_mode=mode) with n envs: "sync"
    (Gymnasium's loop over n envs) or "vector_entry_point" (pyroswarm's, the fire spread batched)."""
    import gymnasium

    import pyroswarm  # noqa: F401  (registers the env)

    envs = gymnasium.make_vec("pyroswarm/FireSwarm-v0", num_envs=n, vectorization_mode=mode, scenario=scenario)
    rng = np.random.default_rng(seed)
    envs.reset(seed=seed)
    nvec = envs.single_action_space.nvec
    t0 = time.perf_counter()
    for _ in range(steps // n):
        envs.step(rng.integers(0, nvec, size=(n, *nvec.shape)))
    return (time.perf_counter() - t0) / (n * (steps // n))


def main() -> None:
    from pyroswarm.mission.gym import FireSwarmEnv

    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="forest20-a")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--envs", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rows = {
        "default (no planner features)": lambda: per_step(lambda: FireSwarmEnv(args.scenario), args.steps, 0),
        "planner_features=True": lambda: per_step(
            lambda: FireSwarmEnv(args.scenario, planner_features=True), args.steps, 0
        ),
        f"make_vec sync, {args.envs} envs": lambda: vector_per_step(args.scenario, args.envs, args.steps, 0),
        f"make_vec batched, {args.envs} envs": lambda: vector_per_step(
            args.scenario, args.envs, args.steps, 0, "vector_entry_point"
        ),
    }
    got = {name: float(np.median([run() for _ in range(args.repeats)])) for name, run in rows.items()}
    base = got["default (no planner features)"]
    print(f"{args.scenario}, {args.steps} steps, median of {args.repeats}: ms per env step")
    for name, sec in got.items():
        print(f"  {name:<32} {1000 * sec:8.2f} ms   ({sec / base:.2f} x the default's)")


if __name__ == "__main__":
    main()
