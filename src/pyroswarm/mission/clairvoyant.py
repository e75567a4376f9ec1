"""`clairvoyant`: a reference that sees the episode's own future, and so bounds what a planner can do.

It is not a real planner. Each slot it clones the episode (`Clone`: the fire with the episode's ROS
noise, the fleet's batteries and overruns, and the env's delivery-time generator in its current state,
`MissionContext.generator`) and scores plans by flying them in the clone with exactly the delivery
times the real episode will draw. The env draws one delivery time for every burning cell each slot,
whatever the plan, so a clone that flies the same plans as the episode sees the same draws; its
predicted cost is then the cost the episode realises (the tests check it to the last bit).

The search, each slot (every score is the exact mission cost from this slot to the end: burn weight
x value burned + base weight x bases used per slot + move weight x metres, as `MissionEnv` counts it):

1. candidates for this slot: the `rollout` reference's (greedy's plan, mip-ccro's, greedy by value of
   the future, mip-ccro's less each of its three least valuable cells, none), `greedy-threat`'s if that
   planner is registered, every valid plan when the slot has at most `ENUMERATE` of them, and the plan
   sequence chosen at the slot before (the incumbent); each is flown and then completed by greedy to
   the horizon (greedy's closed loop is the terminal estimate, and it is exact, not estimated);
2. `ROUNDS` rounds of local moves on the best plan: drop one of its cells, drop all sorties of one
   base, add a cell, swap a cell for one it lacks (whole cells, within battery and the robust time);
3. a beam over the next `LOOKAHEAD` slots: at slot t+d each of the `BEAM` best sequences tries, for
   that slot, the candidates of step 1 on the instance the episode would build there (predictor and
   value of the future with the episode's seeds), local moves of its own plan, and every valid plan
   when there are few, each again completed by greedy; the `BEAM` best sequences go on to t+d+1.

The best sequence's first plan is flown; the sequence is kept (`MissionContext.memo`) and is a
candidate at the next slot, so the predicted cost never rises from slot to slot, and the realised
cost is at most the cost predicted at the first slot, which is greedy's own episode or better.

Budget: the search is a fixed amount of work (deterministic: same seed, same episode) with a cap of
min(time_limit, `BUDGET_S`) seconds per slot: past it no more candidates are tried (greedy's and the
incumbent's always are), and the plan's reason says so.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from pyroswarm.errors import InputError
from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.planners import checked_budget
from pyroswarm.plan.result import PlanResult, Sortie, Status, order_sorties

LOOKAHEAD = 3  # later slots whose plans the beam searches
BEAM = 4  # sequences refined over the lookahead
ROUNDS = 2  # rounds of local moves on this slot's best plan
MOVES = 8  # local moves tried per round and per later slot
BUDGET_S = 10.0  # the search's cap per slot, seconds (time_limit lowers it)
ENUMERATE = 64  # a slot with at most this many valid plans has them all as candidates
MEMO_KEY = "clairvoyant"
NOT_REAL = "not a real planner: it sees the episode's own future delivery times and ROS noise"

Plan = list[Sortie]


@dataclass
class Clone:
    """A copy of the episode at a slot's start that flies plans with the episode's own draws. `cost`
    is the mission cost it has run up since it was made (`MissionEnv`'s minus rewards)."""

    world: object
    state: object
    battery: np.ndarray
    busy: np.ndarray
    rng: np.random.Generator
    slot: int
    distribution: str
    seed: int = 0
    surrogate: object = None
    cost: float = 0.0
    done: bool = False
    inst: SlotInstance | None = field(default=None, repr=False)

    @classmethod
    def of(cls, inst: SlotInstance) -> Clone:
        """The episode behind `inst` (its MissionContext), at this slot's start; `inst` itself is the
        slot's instance (the physics of any instance of the same state is the same)."""
        ctx = inst.context
        return cls(
            ctx.world,
            ctx.state.take([0]),
            ctx.battery.copy(),
            ctx.busy.copy(),
            ctx.generator(),
            ctx.slot,
            ctx.distribution,
            ctx.seed,
            ctx.surrogate,
            inst=inst,
        )

    def copy(self) -> Clone:
        return Clone(
            self.world,
            self.state.take([0]),
            self.battery.copy(),
            self.busy.copy(),
            copy.deepcopy(self.rng),
            self.slot,
            self.distribution,
            self.seed,
            self.surrogate,
            self.cost,
            self.done,
            self.inst,
        )

    def full_instance(self) -> SlotInstance:
        """This slot's instance as the episode would build it (predictor, value of the future with the
        episode's seeds), for the planners' own plans at later slots."""
        from pyroswarm.mission.env import future_seed
        from pyroswarm.mission.world import slot_instance

        n = len(self.battery)
        return slot_instance(
            self.world,
            self.state,
            self.battery,
            np.ones(n, dtype=bool),
            self.surrogate,
            busy_minutes=self.busy,
            seed=future_seed(self.seed, self.slot),
        )

    def instance(self) -> SlotInstance:
        """This slot's instance without predictor or value of the future: the geometry, the fleet and
        the delivery model, all that greedy and the physics use."""
        if self.inst is None:
            from pyroswarm.mission.rollout import _base_instance

            self.inst = _base_instance(self.world, self.state, self.battery, self.busy)
        return self.inst

    def fingerprint(self) -> str:
        """A hash of everything the rest of the episode depends on."""
        h = hashlib.sha256()
        for a in (self.state.status, self.state.progress, self.state.ignited_at, self.battery, self.busy):
            h.update(np.ascontiguousarray(a).tobytes())
        h.update(repr((self.slot, self.state.period, self.rng.bit_generator.state)).encode())
        return h.hexdigest()

    def fly(self, plan: Plan) -> None:
        """One slot as `MissionEnv.step` runs it: the episode's delivery draw, the physics, the cost."""
        from pyroswarm.mission.delivery import sample_tau
        from pyroswarm.mission.env import advance

        inst = self.instance()
        w = self.world.scenario.objective
        value = self.world.landscape.value
        before = float(self.state.burned_value(value)[0])
        tau = sample_tau(inst.mu, inst.sigma, self.rng, distribution=self.distribution)
        r = advance(self.world, self.state, self.battery, inst, plan, tau, self.busy)
        self.battery, self.busy = r.battery, r.busy
        bases = len({g.sortie.base for g in r.legs if g.flown})
        after = float(self.state.burned_value(value)[0])
        self.cost += w.burn * (after - before) + w.base * bases + w.move * float(r.flown.sum())
        self.slot += 1
        self.inst = None
        self.done = self.slot >= self.world.scenario.general.horizon_slots or not self.state.any_burning()[0]

    def run(self, plans: list[Plan]) -> list[Plan]:
        """Fly `plans` (one a slot; one no longer valid here is replaced by greedy's) and greedy after
        them, to the end of the episode; the plans flown."""
        from pyroswarm.plan.planners import plan_greedy
        from pyroswarm.plan.validate import check_plan

        flown = []
        k = 0
        while not self.done:
            inst = self.instance()
            plan = plans[k] if k < len(plans) else None
            if plan is None or not _valid(inst, plan, check_plan):
                plan = plan_greedy(inst).sorties
            self.fly(plan)
            flown.append(plan)
            k += 1
        return flown


def _valid(inst: SlotInstance, plan: Plan, check_plan) -> bool:
    if any(not (0 <= s.cell < inst.n_cells and 0 <= s.drone < inst.n_drones) for s in plan):
        return False
    return not check_plan(inst, plan)


def _key(plan: Plan) -> frozenset:
    return frozenset((s.drone, s.cell) for s in plan)


def _pairs(plan: Plan) -> list[tuple[int, int]]:
    return [(s.drone, s.cell) for s in plan]


def _add_cell(inst: SlotInstance, pairs: list[tuple[int, int]], i: int, usable: np.ndarray) -> list | None:
    """`pairs` with cell i put out by its ceil(g_i) nearest drones that can still fit it, or None."""
    from pyroswarm.plan.local import fits

    loads: dict[int, list[int]] = {}
    for l, c in pairs:
        loads.setdefault(l, []).append(c)
    k = int(inst.drops_needed[i])
    d = inst.dist_m[i, inst.drone_base]
    chosen = []
    for l in sorted(np.flatnonzero(usable[i]).tolist(), key=lambda l: (d[l], l)):
        if i not in loads.get(l, []) and fits(inst, l, [*loads.get(l, []), i]):
            chosen.append(l)
            if len(chosen) == k:
                return pairs + [(l, i) for l in chosen]
    return None


def local_moves(inst: SlotInstance, plan: Plan, limit: int = MOVES) -> list[Plan]:
    """Up to `limit` whole-cell neighbours of `plan`: drop one of its cells (the least valuable or, with
    no value of the future, the farthest first), drop one base's sorties, add the cell it lacks that is
    most valuable (or nearest), and swap its least valuable cell for that one."""
    usable = inst.usable()
    pairs = _pairs(plan)
    near = np.where(usable, inst.dist_m[:, inst.drone_base], np.inf).min(axis=1) if inst.n_cells else np.zeros(0)
    worth = inst.future if inst.future is not None and np.any(inst.future > 0) else -near
    inside = sorted({c for _, c in pairs}, key=lambda i: (worth[i], i))
    outside = [int(i) for i in np.argsort(-worth, kind="stable") if np.isfinite(near[i]) and int(i) not in inside]
    out: list[Plan] = []
    if inside:
        a = inside[0]
        rest = [p for p in pairs if p[1] != a]
        for b in outside[:2]:
            new = _add_cell(inst, rest, b, usable)
            if new is not None:
                out.append(order_sorties(inst, new))
                break
    for b in outside[:3]:
        new = _add_cell(inst, pairs, b, usable)
        if new is not None:
            out.append(order_sorties(inst, new))
            break
    for j in sorted({s.base for s in plan}):
        out.append([s for s in plan if s.base != j])
    for a in inside:
        out.append(order_sorties(inst, [p for p in pairs if p[1] != a]))
    # drop-a-base plans keep each drone's sortie order (a whole drone goes)
    return [order_sorties(inst, _pairs(p)) for p in out[:limit]]


def valid_plans(inst: SlotInstance, cap: int = ENUMERATE) -> list[Plan] | None:
    """Every valid whole-cell plan of the slot (each cell: none, or ceil(g_i) distinct drones within
    battery and robust time), or None if there are more than `cap`."""
    from pyroswarm.plan.local import fits

    usable = inst.usable()
    cells = [i for i in range(inst.n_cells) if usable[i].sum() >= inst.drops_needed[i]]
    bound = 1
    for i in cells:  # a cheap bound first: the search below is exponential
        bound *= 1 + math.comb(int(usable[i].sum()), int(inst.drops_needed[i]))
        if bound > 64 * cap:
            return None
    found: list[list[tuple[int, int]]] = []

    def dfs(k: int, loads: dict[int, list[int]], pairs: list[tuple[int, int]]) -> bool:
        if k == len(cells):
            found.append(list(pairs))
            return len(found) <= cap
        if not dfs(k + 1, loads, pairs):
            return False
        i = cells[k]
        for group in itertools.combinations(np.flatnonzero(usable[i]).tolist(), int(inst.drops_needed[i])):
            if all(fits(inst, l, [*loads.get(l, []), i]) for l in group):
                for l in group:
                    loads.setdefault(l, []).append(i)
                ok = dfs(k + 1, loads, pairs + [(l, i) for l in group])
                for l in group:
                    loads[l].pop()
                if not ok:
                    return False
        return True

    if not dfs(0, {}, []):
        return None
    return [order_sorties(inst, p) for p in found]


class _Search:
    """The sequences scored so far from one root, with the time cap."""

    def __init__(self, root: Clone, t0: float, time_limit: float):
        self.root, self.t0, self.limit = root, t0, time_limit
        self.runs = 0
        self.capped = False

    def late(self) -> bool:
        if time.perf_counter() - self.t0 > self.limit:
            self.capped = True
        return self.capped

    def score(self, start: Clone, plans: list[Plan]) -> tuple[float, list[Plan]]:
        c = start.copy()
        flown = c.run(plans)
        self.runs += 1
        return c.cost, flown


def _candidates(inst: SlotInstance, time_limit: float, gap: float, seed: int) -> list[tuple[str, Plan]]:
    from pyroswarm.mission.rollout import candidates
    from pyroswarm.plan.planners import get_planner

    out = candidates(inst, time_limit, gap, seed)
    try:
        threat = get_planner("greedy-threat")
    except InputError:  # not registered in this build
        threat = None
    if threat is not None:
        out.insert(1, ("greedy-threat", threat(inst, time_limit=time_limit, gap=gap, seed=seed).sorties))
    return out


def plan_clairvoyant(inst: SlotInstance, time_limit: float = 30.0, gap: float = 1e-3, seed: int = 0) -> PlanResult:
    """The clairvoyant reference's plan for this slot (module docstring); time_limit: seconds, the
    per-slot cap on the search."""
    from pyroswarm.plan.planners import plan_greedy
    from pyroswarm.plan.validate import check_plan

    t0 = time.perf_counter()
    if inst.n_cells == 0:
        return PlanResult.from_plan(
            "clairvoyant", Status.NOTHING_TO_DO, inst, [], runtime_s=0.0, reason="no burning cell"
        )
    ctx = inst.context
    if ctx is None or getattr(ctx, "rng_state", None) is None:
        raise InputError(
            "planner clairvoyant flies clones of the episode with its own future draws: run it with "
            "`pyroswarm run` or `bench`, not on a single slot"
        )
    root = Clone.of(inst)
    search = _Search(root, t0, min(time_limit, BUDGET_S))
    scored: dict[frozenset, tuple[float, list[Plan], str]] = {}

    def consider(name: str, plans: list[Plan]) -> None:
        if not plans or not _valid(inst, plans[0], check_plan):
            return
        key = _key(plans[0]) if len(plans) == 1 else (_key(plans[0]), len(plans), id(plans))
        if key in scored:
            return
        cost, flown = search.score(root, plans)
        scored[key] = (cost, flown, name)

    # greedy's episode and the incumbent always: they are what makes the reference never worse than greedy
    consider("greedy", [plan_greedy(inst).sorties])
    if not scored:  # never without a sequence, whatever greedy did
        consider("none", [[]])
    memo = ctx.memo if isinstance(ctx.memo, dict) else None
    kept = memo.get(MEMO_KEY) if memo is not None else None
    if kept is not None and kept.get("fingerprint") == root.fingerprint() and kept["plans"]:
        consider("the sequence kept from the slot before", kept["plans"])
    for name, plan in _candidates(inst, *checked_budget(time_limit, gap), seed):
        if search.late():
            break
        consider(name, [plan])
    few = valid_plans(inst) if not search.late() else None
    for k, plan in enumerate(few or []):
        if search.late():
            break
        consider(f"valid plan {k + 1} of {len(few)}", [plan])

    def best() -> tuple[float, list[Plan], str]:
        return min(scored.values(), key=lambda v: v[0])

    for _ in range(ROUNDS):
        cost, seq, name = best()
        for plan in local_moves(inst, seq[0]):
            if search.late():
                break
            consider(f"{name}, moved", [plan])
        if best()[0] >= cost:
            break

    # the beam: the BEAM best sequences; at each later slot every one of them tries other plans for
    # that slot (completed by greedy again), and the BEAM best of all sequences so far go on
    def prefix(seq: list[Plan], d: int) -> tuple:
        return tuple(_key(p) for p in seq[:d])

    beam = sorted(scored.values(), key=lambda v: v[0])[:BEAM]
    for d in range(1, LOOKAHEAD + 1):
        pool = {prefix(seq, d + 1): (cost, list(seq), name) for cost, seq, name in beam}
        for _cost, seq, name in beam:
            if len(seq) <= d or search.late():
                continue
            at = root.copy()
            for plan in seq[:d]:
                at.fly(plan)
            here = at.full_instance()
            # the seed a planner gets in that slot of the episode (`run_episode`)
            alts = [plan for _, plan in _candidates(here, *checked_budget(time_limit, gap), at.seed + at.slot)]
            alts += [*local_moves(here, seq[d]), *(valid_plans(here, cap=ENUMERATE // 2) or [])]
            for alt in alts:
                new = seq[:d] + [alt]
                if prefix(new, d + 1) in pool or search.late():
                    continue
                c, flown = search.score(at, [alt])
                pool[prefix(new, d + 1)] = (c, seq[:d] + flown, name)
        beam = sorted(pool.values(), key=lambda v: v[0])[:BEAM]
    cost, seq, name = min(beam + [best()], key=lambda v: v[0])

    nxt = root.copy()
    nxt.fly(seq[0])
    if memo is not None:
        memo[MEMO_KEY] = {
            "slot": root.slot,
            "predicted": cost,
            "sequence": seq,
            "plans": seq[1:],
            "fingerprint": nxt.fingerprint(),
        }
    capped = f"; stopped at the {search.limit:g} s cap" if search.capped else ""
    return PlanResult.from_plan(
        "clairvoyant",
        Status.HEURISTIC,
        inst,
        seq[0],
        runtime_s=time.perf_counter() - t0,
        reason=f"{NOT_REAL}; from {name}, {search.runs} clone runs, predicted mission cost "
        f"to the end {cost:.1f}{capped}",
    )
