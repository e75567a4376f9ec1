"""`rollout`: the reference planner. Candidate plans are scored by Monte Carlo runs of the fire engine
itself over the rest of the mission, so no predictor stands between a plan and its outcome.

It is a one-step rollout (Bertsekas, "Rollout algorithms for discrete optimization", 2013): for each
candidate plan of this slot and each of `samples` draws of the unknowns, the mission is simulated to
the horizon with the exact physics of `MissionEnv` (`pyroswarm.mission.env.advance`): this slot's
delivery times drawn from the slot's mu and Sigma, the ROS noise drawn afresh when the scenario has
some (the planner does not know the episode's draw), and every later slot planned by the base policy,
`greedy`, and flown with its own delivery draws. A run's cost is the mission's realised cost from now
on (burn weight x burn cost added, base weight x bases used, move weight x metres flown, as
`MissionEnv`'s reward counts it). The candidate with the lowest mean cost wins; all candidates see
the same draws (common random numbers), so their differences are not noise of the draws.

Candidates: `greedy`'s plan, the plan of `mip-ccro` (on the slot's own objective), `greedy` taking
cells by their value of the future instead of distance, the `mip-ccro` plan with each of its least
valuable cells removed in turn (up to 3), and no sorties. The rollout policy is therefore never worse
than greedy or mip-ccro by its own estimate, which is what a reference must be; its cost is compute:
candidates x samples x remaining slots engine periods and greedy plans per slot (`time_limit` caps
the samples, at least 2 are always run).

It needs the mission (`SlotInstance.context`), so it runs inside `pyroswarm run` / `bench`, not on a
bare slot instance (`pyroswarm plan`).
"""

from __future__ import annotations

import time

import numpy as np

from pyroswarm.errors import InputError
from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.result import PlanResult, Sortie, Status, order_sorties

SAMPLES = 6


def _base_instance(world, state, battery, busy):
    """A slot instance without predictor or future terms: greedy needs only the geometry and fleet."""
    from pyroswarm.mission.world import slot_instance

    return slot_instance(
        world,
        state,
        battery,
        np.ones(len(battery), dtype=bool),
        None,
        busy_minutes=busy,
        lookahead="slot",
        threat=False,
    )


def simulate(ctx, inst: SlotInstance, sorties: list[Sortie], rng: np.random.Generator, noise: float | None) -> float:
    """Realised cost of flying `sorties` now and greedy after, to the horizon, for one draw."""
    from pyroswarm.mission.delivery import sample_tau, sample_tau_at
    from pyroswarm.mission.env import advance
    from pyroswarm.plan.planners import plan_greedy

    world = ctx.world
    s = world.scenario
    w = s.objective
    value = world.landscape.value
    state = ctx.state.take([0])
    if noise is not None:
        state.noise = np.array([noise], dtype=np.float32)
    battery, busy = ctx.battery.copy(), ctx.busy.copy()

    start = float(state.burned_value(value)[0])
    cost = 0.0
    slot = ctx.slot
    cur, plan = inst, sorties
    while True:
        # this slot: every candidate on the same draw of every cell (common random numbers; its copula
        # is computed once for all of them). Later slots, where the runs' fires differ anyway: only the
        # planned cells' times, as the slot's full copula would be most of the run's cost
        tau = (
            sample_tau(cur.mu, cur.sigma, rng)
            if cur is inst
            else sample_tau_at(cur.mu, cur.sigma, np.unique([x.cell for x in plan]), rng)
        )
        r = advance(world, state, battery, cur, plan, tau, busy)
        battery, busy = r.battery, r.busy
        cost += w.base * len({g.sortie.base for g in r.legs if g.flown}) + w.move * float(r.flown.sum())
        slot += 1
        if slot >= s.general.horizon_slots or not state.any_burning()[0]:
            break
        cur = _base_instance(world, state, battery, busy)
        plan = plan_greedy(cur).sorties
    return cost + w.burn * (float(state.burned_value(value)[0]) - start)


def _by_value(inst: SlotInstance) -> list[Sortie]:
    """Greedy's rule with cells taken by their value of the future (largest first) instead of distance."""
    from pyroswarm.plan.feasibility import greedy_pairs

    if inst.future is None or not np.any(inst.future > 0):
        return []
    return order_sorties(inst, greedy_pairs(inst, np.argsort(-inst.future, kind="stable")))


def _greedy(inst: SlotInstance) -> list[Sortie]:
    from pyroswarm.plan.planners import plan_greedy

    return plan_greedy(inst).sorties


def _minus(inst: SlotInstance, mip: list[Sortie], n: int) -> list[tuple[str, list[Sortie]]]:
    """mip-ccro's plan without each of its n least valuable cells (by the value of the future), one at a time."""
    cells = sorted({s.cell for s in mip}, key=lambda i: (inst.future[i] if inst.future is not None else 0.0, i))
    return [
        (f"mip-ccro-minus-{i}", order_sorties(inst, [(s.drone, s.cell) for s in mip if s.cell != i])) for i in cells[:n]
    ]


def _unique(out: list[tuple[str, list[Sortie]]]) -> list[tuple[str, list[Sortie]]]:
    seen, uniq = set(), []
    for name, plan in out:
        key = frozenset((s.drone, s.cell) for s in plan)
        if key not in seen:
            seen.add(key)
            uniq.append((name, plan))
    return uniq


def candidates(inst: SlotInstance, time_limit: float, gap: float, seed: int) -> list[tuple[str, list[Sortie]]]:
    from pyroswarm.plan.planners import plan_greedy, solve_mip_ccro

    out = [("greedy", plan_greedy(inst).sorties)]
    mip = solve_mip_ccro(inst, time_limit=time_limit, gap=gap, seed=seed).sorties
    out.append(("mip-ccro", mip))
    out.append(("value-greedy", _by_value(inst)))
    out += _minus(inst, mip, 3)
    out.append(("none", []))
    return _unique(out)


# mip-ccro's check: its own plan first (it wins ties), then greedy's, its plan without its least
# valuable cell, and no sorties: the candidates rollout's choices come from (its value-greedy seldom
# won; without no sorties the check lost most)
CHECK_MINUS = 1
# after the first run of every candidate, only those within this share of the best run again: the
# rest cannot catch up in one more run of the same draws, unless the draws are very unlike
CHECK_RACE = 0.05


def check(ctx, inst: SlotInstance, plan: list[Sortie], *, seed: int, samples: int, deadline: float | None = None):
    """mip-ccro's plan `plan` checked by engine runs, as `rollout` scores its candidates but with
    fewer candidates and samples: (the plan to fly, the winner's name, mean realised cost per
    candidate as {name: cost}). Every candidate runs on draw 0; only those within CHECK_RACE of the
    best run on the later draws (common random numbers throughout), and a candidate's cost is its
    mean over the draws it ran. The model's plan is kept unless another candidate's cost is lower;
    with one candidate (all the same plan) or samples = 0 nothing is run. Past `deadline`
    (time.perf_counter()) no further draw starts; the first always runs."""
    cands = [("mip-ccro", plan), ("greedy", _greedy(inst)), *_minus(inst, plan, CHECK_MINUS)]
    cands = _unique([*cands, ("none", [])])
    if samples <= 0 or len(cands) == 1:
        return plan, "mip-ccro", {}
    total = np.zeros(len(cands))
    runs = np.zeros(len(cands))
    live = np.arange(len(cands))
    for k in range(samples):
        if k and deadline is not None and time.perf_counter() > deadline:
            break
        total[live] += draw_costs(ctx, inst, [cands[j][1] for j in live], seed, k)
        runs[live] += 1
        mean = total[live] / runs[live]
        live = live[mean <= mean.min() * (1.0 + CHECK_RACE) + 1e-9]
        if live.size == 1:
            break
    mean = total / np.maximum(runs, 1)
    # among the candidates that ran every draw the survivors ran, the lowest mean wins
    full = runs == runs.max()
    best = int(np.flatnonzero(full)[np.argmin(mean[full])])
    if full[0] and mean[best] >= mean[0] - 1e-9 * max(1.0, abs(mean[0])):  # the model's plan wins ties
        best = 0
    return cands[best][1], cands[best][0], {name: float(m) for (name, _), m in zip(cands, mean, strict=True)}


def sample_draw(seed: int, slot: int, k: int, ros_cv: float) -> tuple[np.random.SeedSequence, float | None]:
    """Sample k of a slot: the seed of its delivery-time draws, and its ROS noise factor (None without
    ROS noise)."""
    draw = np.random.SeedSequence([int(seed), int(slot), int(k)])
    z = np.random.default_rng(draw.spawn(1)[0]).standard_normal()  # a child stream: not the delivery draws
    return draw, (float(1.0 + ros_cv * abs(z)) if ros_cv > 0 else None)


def draw_costs(ctx, inst: SlotInstance, plans: list[list[Sortie]], seed: int, k: int) -> np.ndarray:
    """float [len(plans)]: each plan's realised cost (`simulate`) on draw k of this slot, every plan on
    the same delivery and noise draws (common random numbers)."""
    draw, noise = sample_draw(seed, ctx.slot, k, ctx.world.sim.settings.ros_cv)
    return np.array([simulate(ctx, inst, p, np.random.default_rng(draw), noise) for p in plans])


def plan_rollout(
    inst: SlotInstance, time_limit: float = 30.0, gap: float = 1e-3, seed: int = 0, *, samples: int = SAMPLES
) -> PlanResult:
    from pyroswarm.plan.feasibility import nothing_to_do

    t0 = time.perf_counter()
    empty = nothing_to_do("rollout", inst, "", t0)
    if empty is not None:
        return empty
    ctx = inst.context
    if ctx is None:
        raise InputError(
            "planner rollout simulates the rest of the mission: run it with `pyroswarm run` or "
            "`bench`, not on a single slot"
        )
    from pyroswarm.plan.planners import checked_budget

    cands = candidates(inst, *checked_budget(time_limit, gap), seed)
    costs = np.zeros((0, len(cands)))
    for k in range(max(2, samples)):
        if k >= 2 and time.perf_counter() - t0 > time_limit:
            break
        costs = np.vstack([costs, draw_costs(ctx, inst, [plan for _, plan in cands], seed, k)])
    mean = costs.mean(axis=0)
    best = int(np.argmin(mean))
    return PlanResult.from_plan(
        "rollout",
        Status.HEURISTIC,
        inst,
        cands[best][1],
        runtime_s=time.perf_counter() - t0,
        reason=f"{cands[best][0]} of {len(cands)} candidates, {costs.shape[0]} samples, mean cost {mean[best]:.1f}",
    )
