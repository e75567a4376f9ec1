"""sb3-contrib's MaskablePPO on pyroswarm/FireSwarm-v0, with no wrapper: the env's flat MultiDiscrete
action and its `action_masks()` are what MaskablePPO takes (docs/missions.md, "Learning").

Trains for --timesteps steps on one scenario, then plays the trained policy (deterministic, masked)
on held-out episode seeds beside a masked random policy and the greedy planner, and prints each one's
mean return (minus the mission cost; higher is better).

    pip install 'pyroswarm[rl]'
    python examples/sb3_maskable_ppo.py [--scenario forest20-c] [--timesteps 2048] [--episodes 3]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import gymnasium
import numpy as np

import pyroswarm  # noqa: F401  (registers pyroswarm/FireSwarm-v0)
from pyroswarm.mission.gym import ENV_ID, PlannerPolicy, masked_random, mean_return

TRAIN_SEEDS = 10_000  # training episodes draw seeds from 0..TRAIN_SEEDS - 1; the held-out ones lie above


def train(scenario: str, timesteps: int, seed: int, n_steps: int = 256):
    """A MaskablePPO model trained on `scenario` for `timesteps` env steps (CPU, seeded)."""
    import torch
    from sb3_contrib import MaskablePPO

    torch.set_num_threads(1)  # a network this small gains nothing from threads, which fight the env for the cores

    env = gymnasium.make(ENV_ID, scenario=scenario)
    env.reset(seed=seed % TRAIN_SEEDS)  # seeds the env's own generator: later resets draw from it
    model = MaskablePPO(
        "MultiInputPolicy", env, n_steps=n_steps, batch_size=min(64, n_steps), seed=seed, device="cpu", verbose=0
    )
    return model.learn(timesteps)


def learned(model, env) -> Callable[[dict], np.ndarray]:
    def act(obs: dict) -> np.ndarray:
        action, _ = model.predict(obs, action_masks=env.unwrapped.action_masks(), deterministic=True)
        return action

    return act


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="forest20-c")
    ap.add_argument("--timesteps", type=int, default=2048)
    ap.add_argument("--n-steps", type=int, default=256, help="PPO rollout length")
    ap.add_argument("--episodes", type=int, default=3, help="held-out episodes per policy")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    held_out = TRAIN_SEEDS + rng.permutation(TRAIN_SEEDS)[: args.episodes]
    model = train(args.scenario, args.timesteps, args.seed, args.n_steps)
    env = gymnasium.make(ENV_ID, scenario=args.scenario)
    out = {
        "random (masked)": mean_return(env, masked_random(env, rng), held_out),
        "greedy planner": mean_return(env, PlannerPolicy(env, "greedy"), held_out),
        f"MaskablePPO ({args.timesteps} steps)": mean_return(env, learned(model, env), held_out),
    }
    print(f"{args.scenario}: mean return over {args.episodes} held-out episodes (higher is better)")
    for name, value in out.items():
        print(f"  {name:<28} {value:10.1f}")
    return out


if __name__ == "__main__":
    main()
