"""A learning curve on FireSwarm-v0: sb3-contrib's MaskablePPO trained for --timesteps steps, its
mean return on held-out episode seeds after every --every steps, beside a masked random policy, the
greedy planner and mip-ccro on the same seeds, all in one run.

    pip install 'pyroswarm[rl]'
    python benchmarks/bench_rl.py [--scenario forest20-c] [--timesteps 8192] [--every 2048] [--episodes 5]

Training episodes draw their seeds from 0..9999 (the env's own generator, seeded once); the held-out
seeds lie above. Returns are minus the mission cost (higher is better).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "examples"))


def main() -> None:
    import gymnasium
    import torch
    from sb3_contrib import MaskablePPO

    import pyroswarm  # noqa: F401  (registers the env)
    from pyroswarm.mission.gym import ENV_ID, PlannerPolicy, masked_random, mean_return
    from sb3_maskable_ppo import TRAIN_SEEDS, learned

    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="forest20-c")
    ap.add_argument("--timesteps", type=int, default=8192)
    ap.add_argument("--every", type=int, default=2048)
    ap.add_argument("--n-steps", type=int, default=256)
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(args.seed)
    held_out = TRAIN_SEEDS + rng.permutation(TRAIN_SEEDS)[: args.episodes]
    ev = gymnasium.make(ENV_ID, scenario=args.scenario)
    rows = [
        ("random (masked)", mean_return(ev, masked_random(ev, rng), held_out)),
        ("greedy planner", mean_return(ev, PlannerPolicy(ev, "greedy"), held_out)),
        ("mip-ccro planner", mean_return(ev, PlannerPolicy(ev, "mip-ccro"), held_out)),
    ]
    env = gymnasium.make(ENV_ID, scenario=args.scenario)
    env.reset(seed=args.seed % TRAIN_SEEDS)
    model = MaskablePPO(
        "MultiInputPolicy",
        env,
        n_steps=args.n_steps,
        batch_size=min(64, args.n_steps),
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    t0, done = time.perf_counter(), 0
    while done < args.timesteps:
        model.learn(args.every, reset_num_timesteps=False)
        done += args.every
        rows.append((f"MaskablePPO after {done} steps", mean_return(ev, learned(model, ev), held_out)))
        print(f"  {rows[-1][0]}: {rows[-1][1]:.1f} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    print(
        f"{args.scenario}: mean return over {args.episodes} held-out episodes (higher is better); "
        f"training {time.perf_counter() - t0:.0f} s"
    )
    for name, value in rows:
        print(f"| {name} | {value:.1f} |")


if __name__ == "__main__":
    main()
