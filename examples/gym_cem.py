"""Learning on pyroswarm/FireSwarm-v0: a cross-entropy-method loop over a 4-weight linear policy,
beside two baselines, a masked random policy and the greedy planner (docs/missions.md, "Learning").

The policy scores every listed target with weights on (distance to the nearest safe base, drops it
needs, intensity, 1), then deals drones to the best-scored cells, each cell getting all the drops it
needs from drones the action mask allows, a drone flying up to sorties_per_drone cells. Each
iteration draws a population of weight vectors around the current mean, keeps the best fifth by
mean return over the same episode seeds, and moves the mean there.

    python examples/gym_cem.py [--scenario forest20-c] [--iterations 5] [--population 10] [--episodes 3]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import gymnasium
import numpy as np

import pyroswarm  # noqa: F401  (registers pyroswarm/FireSwarm-v0)
from pyroswarm.mission.gym import ENV_ID, PlannerPolicy, masked_random, mean_return


def linear_policy(weights: np.ndarray, env) -> Callable[[dict], np.ndarray]:
    k = env.unwrapped.k
    s = env.unwrapped.s

    def act(obs: dict) -> np.ndarray:
        t = obs["targets"]
        score = t[:, 4] * weights[0] + t[:, 2] * weights[1] + t[:, 3] * weights[2] + weights[3]
        score = np.where(obs["target_mask"] == 1, score, -np.inf)
        mask = obs["action_mask"].astype(bool)
        action = np.full((env.unwrapped.n_drones, s), k, dtype=np.int64)  # [drones, sorties]; step takes it flat too
        used = np.zeros(len(action), dtype=np.int64)
        for c in np.argsort(-score, kind="stable"):
            if not np.isfinite(score[c]) or score[c] <= 0:
                break
            free = np.flatnonzero(mask[:, c] & (used < s))
            need = int(t[c, 2])
            if len(free) < need:
                continue  # fewer drops than the cell needs put out nothing
            for l in free[:need]:
                action[l, used[l]] = c
                used[l] += 1
        return action.reshape(-1)

    return act


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="forest20-c")
    ap.add_argument("--iterations", type=int, default=5)
    ap.add_argument("--population", type=int, default=10)
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    env = gymnasium.make(ENV_ID, scenario=args.scenario)
    rng = np.random.default_rng(args.seed)
    seeds = rng.integers(0, 2**31 - 1, size=args.episodes)
    print(f"{args.scenario}: mean return over {args.episodes} episodes (higher is better)")
    print(f"  random (masked)   {mean_return(env, masked_random(env, rng), seeds):10.1f}")
    print(f"  greedy planner    {mean_return(env, PlannerPolicy(env, 'greedy'), seeds):10.1f}")
    mean, std = np.array([-1.0, -0.5, 0.0, 5.0]), np.full(4, 2.0)
    for it in range(args.iterations):
        pop = mean + std * rng.standard_normal((args.population, 4))
        scores = np.array([mean_return(env, linear_policy(w, env), seeds) for w in pop])
        elite = pop[np.argsort(-scores)[: max(2, args.population // 5)]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.05
        print(f"  CEM iteration {it + 1}  {scores.max():10.1f}  (population mean {scores.mean():.1f})")
    print(f"  CEM final mean    {mean_return(env, linear_policy(mean, env), seeds):10.1f}  weights {np.round(mean, 2)}")


if __name__ == "__main__":
    main()
