"""The mission loop (the paper's slot-by-slot DP) as a Gymnasium-style environment.

One `step(plan)` is one slot:
1. the plan's sorties are checked against the physics (drone exists, is not busy for the whole slot,
   bombs a burning cell reachable from its safe home base, within its battery) -- a broken plan is an
   error, not a silent repair;
2. delivery times tau are drawn (seeded; `pyroswarm.mission.delivery`) with the scenario's mu and Sigma;
3. each drone flies its sorties in order from minute zeta_l (the overrun it carried in): out D/alpha,
   tau_i over the target, back D/alpha. A drop counts if it is delivered by the end of the slot; a
   sortie whose drop comes later is an overrun (its drop is lost) and a sortie that would start after
   the slot's end is not flown (also an overrun). The drone's overrun zeta = max(0, return - Delta) is
   carried into the next slot (fly1); it is unavailable for those minutes, and for the whole slot when
   zeta >= Delta (fly2);
4. cells that received >= ceil(g_i) drops are put out (quenched, for good);
5. the engine spreads the fire one period of Delta minutes;
6. batteries fall by the distance flown / D_l (batt1); a drone that ends below s gets a fresh battery
   (batt2, counted as a swap);
7. the episode ends when no cell burns (terminated) or after horizon_slots slots (truncated).

Choice (the paper's z_lt rule, changed): zeta blocks the drone for zeta minutes of the next slot, not for the
whole slot. The paper's z_lt = ceil(zeta / M) would idle every drone whose last sortie (which C6 lets
end after the slot) returns a minute late; the planner instead gets Delta - zeta for that drone.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from pyroswarm.config import Scenario
from pyroswarm.data.features import target
from pyroswarm.errors import InputError
from pyroswarm.fire.engine import FireState
from pyroswarm.mission.delivery import DISTRIBUTIONS, sample_tau
from pyroswarm.mission.world import World, build_world, default_surrogate, ignite, slot_instance
from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.result import PlanResult, Sortie
from pyroswarm.predict.export import ConvexSurrogate


@dataclass(frozen=True, eq=False)
class MissionContext:
    """The mission behind a slot instance (`SlotInstance.context`), for planners that simulate the
    rest of the mission (`rollout`, `clairvoyant`): the world, a copy of the fire (its ROS noise
    included), the fleet's state, the slot and the episode seed; and, for the `clairvoyant`
    reference only, the state of the episode's own delivery-time generator, the delivery distribution,
    and a dict that lives for the episode (`memo`: what a planner carries from one slot to the next)."""

    world: World
    state: FireState
    battery: np.ndarray
    busy: np.ndarray
    slot: int
    seed: int
    rng_state: dict | None = None  # the env's bit generator at this slot's start (before its draw)
    distribution: str = "lognormal"
    memo: dict | None = None
    surrogate: ConvexSurrogate | None = None  # the env's predictor, to build later slots' instances as it does

    @property
    def check_samples(self) -> int:
        """Engine runs per candidate with which mip-ccro checks its plan (objective.check_samples; none
        in the paper's one-slot mode)."""
        o = self.world.scenario.objective
        return int(o.check_samples) if o.lookahead == "mission" else 0

    def check(self, inst, plan: list, *, seed: int, samples: int | None = None, deadline: float | None = None):
        """mip-ccro's `plan` against a few alternatives, by engine runs of the rest of the mission
        (`pyroswarm.mission.rollout.check`): (the plan to fly, what won, mean cost per candidate)."""
        from pyroswarm.mission.rollout import check

        return check(
            self, inst, plan, seed=seed, samples=self.check_samples if samples is None else samples, deadline=deadline
        )

    def generator(self) -> np.random.Generator:
        """A new generator in the episode's own state at this slot's start: it draws exactly the
        delivery times the episode will draw from this slot on, if the same cells burn. The env's own
        generator is not touched, so looking at the future changes nothing for anyone."""
        if self.rng_state is None:
            raise InputError(
                "MissionContext.generator: this context carries no generator state (made outside MissionEnv)"
            )
        bits = getattr(np.random, self.rng_state["bit_generator"])()
        bits.state = self.rng_state
        return np.random.Generator(bits)


@dataclass
class Observation:
    """What a policy sees at the start of a slot: the fire (simulation 0 of `state`), the fleet, and the
    slot's planning instance (the predictor's epigraph included)."""

    slot: int
    state: FireState
    battery: np.ndarray
    busy_minutes: np.ndarray
    instance: SlotInstance


@dataclass(frozen=True)
class SortieRecord:
    """One planned sortie and what became of it (a row of sorties.csv). Minutes from the slot's start;
    None where the sortie was not flown. `cell` is the 1-based Cell2Fire cell id."""

    slot: int
    drone: int
    base: str
    cell: int
    row: int
    col: int
    order: int
    depart_min: float | None
    drop_min: float | None
    return_min: float | None
    delivered: bool
    cell_put_out: bool
    reason: str


def sortie_records(
    slot: int, inst: SlotInstance, legs: list[Leg], drops: np.ndarray, cols: int, base_names: tuple[str, ...]
) -> list[SortieRecord]:
    """The legs of a slot as records, each with the reason it did or did not help."""
    out = []
    for g in legs:
        x = g.sortie
        flat = int(inst.cells[x.cell])
        need, got = int(inst.drops_needed[x.cell]), int(drops[x.cell])
        put_out = got >= need
        if not g.flown:
            why = "not flown: the drone was busy past the slot's end"
        elif not g.delivered:
            why = f"lost: the drop came at minute {g.drop:.1f}, after the slot's end"
        elif put_out:
            why = "put out"
        else:
            why = f"wasted: the cell got {got} of the {need} drops it needs"
        out.append(
            SortieRecord(
                slot,
                x.drone,
                base_names[x.base],
                flat + 1,
                flat // cols,
                flat % cols,
                x.order,
                g.depart,
                g.drop,
                g.back,
                g.delivered,
                put_out,
                why,
            )
        )
    return out


@dataclass
class SlotOutcome:
    """What happened in one slot (a row of slots.csv)."""

    slot: int
    burning: int
    predicted_next: float | None
    actual_next: float
    sorties_planned: int
    sorties_flown: int
    drops: int
    drops_lost: int
    overrun: int
    quenched: int
    distance_m: float
    bases_active: int
    battery_min: float
    battery_mean: float
    busy_drones: int
    swaps: int
    status: str
    solve_time_s: float
    gap: float | None = None  # the plan's proven relative gap (None: no bound, e.g. greedy)
    sorties: list[SortieRecord] = field(default_factory=list)  # every planned sortie (sorties.csv)
    bases_unsafe: list[str] = field(default_factory=list)  # closed this slot: fire within the safe distance
    paths: list[tuple[int, int, int, int, bool]] = field(default_factory=list)  # base r, c, cell r, c, dropped


@dataclass(frozen=True)
class Leg:
    """One planned sortie, as flown: minutes from the slot's start (None where it was not flown)."""

    sortie: Sortie
    depart: float | None  # leaves its base
    drop: float | None  # its drop is delivered (or would have been)
    back: float | None  # is back at its base (may be past the slot's end)
    delivered: bool  # the drop came within the slot

    @property
    def flown(self) -> bool:
        return self.depart is not None


@dataclass
class Flight:
    """What `fly` did: drops [I] delivered in the slot, metres flown [L], overrun zeta [L] carried
    into the next slot, the overrun count (drops lost late plus sorties not flown), and every
    planned sortie's leg, in the order flown."""

    drops: np.ndarray
    flown: np.ndarray
    zeta: np.ndarray
    overrun: int
    legs: list[Leg]

    @property
    def done(self) -> list[tuple[Sortie, bool]]:
        """The sorties flown, each with its delivered flag."""
        return [(g.sortie, g.delivered) for g in self.legs if g.flown]


def fly(inst: SlotInstance, sorties: list[Sortie], tau: np.ndarray, busy: np.ndarray) -> Flight:
    """Execute the sorties with delivery times tau [I] (module docstring, step 3)."""
    alpha = inst.speed_m_per_min
    slot = inst.slot_minutes
    drops = np.zeros(inst.n_cells, dtype=np.int64)
    flown = np.zeros(inst.n_drones)
    clock = np.asarray(busy, dtype=np.float64).copy()
    overrun = 0
    legs: list[Leg] = []
    for s in sorted(sorties, key=lambda s: (s.drone, s.order)):
        if clock[s.drone] >= slot:
            overrun += 1  # would start after the slot: not flown
            legs.append(Leg(s, None, None, None, False))
            continue
        d = float(inst.dist_m[s.cell, s.base])
        depart = float(clock[s.drone])
        delivered = depart + d / alpha + float(tau[s.cell])
        ok = delivered <= slot
        if ok:
            drops[s.cell] += 1
        else:
            overrun += 1
        clock[s.drone] = delivered + d / alpha
        flown[s.drone] += 2.0 * d
        legs.append(Leg(s, depart, delivered, float(clock[s.drone]), ok))
    return Flight(drops, flown, np.maximum(0.0, clock - slot), overrun, legs)


@dataclass
class SlotResult:
    """What `advance` did: drops [I] delivered, flown [L] metres, the fleet's new battery [L] and busy
    minutes [L], the overrun count, every planned sortie's leg, cells quenched, and which drones got a
    fresh battery [L]."""

    drops: np.ndarray
    flown: np.ndarray
    battery: np.ndarray
    busy: np.ndarray
    overrun: int
    legs: list[Leg]
    quenched: int
    swapped: np.ndarray


def advance(
    world: World,
    state: FireState,
    battery: np.ndarray,
    inst: SlotInstance,
    sorties: list[Sortie],
    tau: np.ndarray,
    busy: np.ndarray,
    *,
    spread: bool = True,
) -> SlotResult:
    """One slot of physics, in place on `state` (simulation 0): fly the sorties with delivery times
    tau, quench the cells that got all their drops, spread one period (unless not `spread`: the
    caller steps the engine, as the vector env does for many missions at once), update batteries
    (batt1, batt2) and overruns (fly1). `MissionEnv.step` and the `rollout` planner's simulations both
    use it."""
    s = world.scenario
    f = fly(inst, sorties, tau, busy)
    drops, flown = f.drops, f.flown
    lsc = world.landscape
    out = np.zeros((state.batch, lsc.rows * lsc.cols), dtype=bool)
    out[0, inst.cells[drops >= inst.drops_needed]] = True
    quenched = world.sim.quench(state, out.reshape(state.batch, lsc.rows, lsc.cols))
    if spread:
        world.sim.step(state)
    battery = battery - flown / s.fleet.battery_range_m
    low = battery < s.fleet.battery_swap_below
    battery[low] = 1.0
    # fly() started each drone at its carried overrun, so zeta is fly1
    return SlotResult(drops, flown, battery, f.zeta, f.overrun, f.legs, quenched, low)


def future_seed(episode_seed: int, slot: int) -> int:
    """The seed of the value of the future's engine runs in a slot of an episode."""
    return int(np.random.SeedSequence([episode_seed, slot]).generate_state(1)[0])


class _Pending(NamedTuple):
    """A slot flown but not yet spread (`MissionEnv.fly` to `MissionEnv.settle`)."""

    plan: PlanResult | list[Sortie]
    sorties: list[Sortie]
    before_cost: float
    burning: int
    result: SlotResult


class MissionEnv:
    """Gymnasium-style: `reset(seed=...) -> (obs, info)`, `step(plan) -> (obs, reward, terminated,
    truncated, info)`. `plan` is a PlanResult or a list of Sortie for obs.instance. The reward is minus
    the slot's realised cost: burn weight x value of newly ignited cells + base weight x bases used +
    move weight x metres flown."""

    def __init__(
        self,
        scenario: Scenario | str | Path,
        surrogate: ConvexSurrogate | None | str = "default",
        delivery_distribution: str = "lognormal",
        *,
        planner_features: bool = True,
    ):
        """scenario: a bundled name, a TOML file or a loaded Scenario; surrogate: "default" (the bundled
        predictor), None or a ConvexSurrogate; delivery_distribution: "lognormal" or "normal";
        planner_features: False leaves the predictor's epigraph, the value of the future and the threat
        out of `obs.instance` (the geometry, fleet and delivery times a plan is checked and flown with
        stay), and `planning_instance()` computes them when a planner asks. A bad argument is an
        InputError naming it."""
        from pyroswarm import argcheck

        self.scenario = argcheck.scenario("MissionEnv", scenario)
        argcheck.surrogate("MissionEnv", surrogate)
        argcheck.one_of("MissionEnv", "delivery_distribution", delivery_distribution, DISTRIBUTIONS)
        if not isinstance(planner_features, bool):
            raise InputError(f"MissionEnv: planner_features must be True or False, got {planner_features!r}")
        self.planner_features = planner_features
        self._planning: Observation | None = None
        self.world: World = build_world(self.scenario)
        self.surrogate = default_surrogate() if surrogate == "default" else surrogate
        self.distribution = delivery_distribution
        self.obs: Observation | None = None

    # -- state helpers --------------------------------------------------------------------------------
    def _observe(self) -> Observation:
        self.obs = self._instance_obs(full=self.planner_features)
        self._planning = self.obs if self.planner_features else None
        return self.obs

    def planning_instance(self) -> SlotInstance:
        """The current slot's full planning instance (predictor epigraph, value of the future, threat,
        mission context): `obs.instance` itself with planner_features, else computed on the first call
        of the slot. Its cells, fleet and delivery times are those of `obs.instance`."""
        if self.obs is None:
            raise InputError("planning_instance() needs reset() first")
        if self._planning is None or self._planning.slot != self.obs.slot:
            self._planning = self._instance_obs(full=True)
        return self._planning.instance

    def _instance_obs(self, full: bool) -> Observation:
        if full:
            inst = slot_instance(
                self.world,
                self.state,
                self.battery,
                np.ones(len(self.battery), dtype=bool),
                self.surrogate,
                busy_minutes=self.busy,
                seed=future_seed(self.seed, self.slot),
            )
        else:  # what checking and flying a plan need: no predictor, no value of the future, no threat
            inst = slot_instance(
                self.world,
                self.state,
                self.battery,
                np.ones(len(self.battery), dtype=bool),
                None,
                busy_minutes=self.busy,
                lookahead="slot",
                threat=False,
            )
        # one copy of the fire and fleet serves the policy and the mission context (the rollout copies
        # it again before it simulates)
        state, battery, busy = self.state.take([0]), self.battery.copy(), self.busy.copy()
        # the generator's state is read, never advanced: every planner's episode draws as before
        inst = replace(
            inst,
            context=MissionContext(
                self.world,
                state,
                battery,
                busy,
                self.slot,
                self.seed,
                rng_state=self.rng.bit_generator.state,
                distribution=self.distribution,
                memo=self.memo,
                surrogate=self.surrogate,
            ),
        )
        return Observation(self.slot, state, battery, busy, inst)

    def ever_burned(self) -> np.ndarray:
        """bool [rows, cols]: cells that ever ignited (burning, burned out or quenched)."""
        return self.state.ever_ignited()[0]

    def burn_cost(self) -> float:
        return float(self.state.burned_value(self.world.landscape.value)[0])

    @property
    def burning_now(self) -> int:
        return int(self.state.burning()[0].sum())

    # -- the Gymnasium-style API ----------------------------------------------------------------------
    def reset(self, seed: int | None = None, ignitions: list[int] | None = None) -> tuple[Observation, dict]:
        """Start an episode: seed an int in 0..2**32-1, or None for the scenario's; ignitions: 1-based
        cell ids (burnable, no base on one) to ignite instead of the scenario's."""
        from pyroswarm import argcheck

        seed = argcheck.seed("MissionEnv.reset", seed, allow_none=True)
        if ignitions is not None:
            ignitions = self.check_ignitions("MissionEnv.reset", ignitions)
        self.seed = self.scenario.general.seed if seed is None else seed
        self.rng = np.random.default_rng(self.seed)
        self.memo: dict = {}  # the episode's: a planner's notes from slot to slot (MissionContext.memo)
        self.state = ignite(self.world, self.seed, ignitions)
        n = len(self.world.drone_base)
        self.battery = np.ones(n)
        self.busy = np.zeros(n)
        self.slot = 0
        burning = self.burning_now
        self.done = burning == 0
        self._cost = self.burn_cost()  # the burn cost so far, kept from step to step (the state changes only there)
        return self._observe(), {"burning": burning, "burn_cost": self._cost}

    def check_ignitions(self, where: str, cells) -> list[int]:
        """1-based ignition ids: a non-empty list of distinct ints, each a burnable cell of the grid
        without a base on it (InputError naming `where` otherwise)."""
        lsc = self.world.landscape
        cells = [cells] if isinstance(cells, int | np.integer) and not isinstance(cells, bool) else cells
        if (
            not isinstance(cells, list | tuple | np.ndarray)
            or len(cells) == 0
            or not all(isinstance(c, int | np.integer) and not isinstance(c, bool) for c in cells)
        ):
            raise InputError(
                f"{where}: ignition must be a cell id or a non-empty list of cell ids (1-based ints), got {cells!r}"
            )
        cells = [int(c) for c in cells]
        if len(set(cells)) != len(cells):
            raise InputError(f"{where}: ignition cells must differ, got {cells}")
        bases = {int(r) * lsc.cols + int(c) + 1 for r, c in self.world.base_rc}
        for c in cells:
            lsc.check_ignition(c, f"{where}: ignition")
            if c in bases:
                raise InputError(f"{where}: ignition cell {c} holds a base; pick another cell")
        return cells

    def check(self, sorties: list[Sortie]) -> None:
        """The physics a plan must respect (InputError naming the first broken sortie)."""
        inst = self.obs.instance
        usable = inst.usable()
        per_drone: dict[int, float] = {}
        cols = self.world.landscape.cols
        seen: set[tuple[int, int]] = set()

        def where(i: int) -> str:  # as the CLI and the files name cells: 1-based Cell2Fire ids
            flat = int(inst.cells[i])
            return f"cell {flat + 1} (row {flat // cols}, col {flat % cols})"

        for s in sorties:
            if (s.drone, s.order) in seen:
                raise InputError(
                    f"plan: drone {s.drone} has two sorties with order {s.order} (each sortie of a "
                    "drone needs its own place in the drone's sequence)"
                )
            seen.add((s.drone, s.order))
            if not 0 <= s.drone < inst.n_drones:
                raise InputError(f"plan: sortie by drone {s.drone}, the fleet has drones 0..{inst.n_drones - 1}")
            if not 0 <= s.cell < inst.n_cells:
                raise InputError(f"plan: sortie to cell index {s.cell}, the slot has {inst.n_cells} burning cells")
            if s.base != int(inst.drone_base[s.drone]):
                raise InputError(
                    f"plan: drone {s.drone} flies from base {s.base}, its home is {inst.drone_base[s.drone]}"
                )
            if not usable[s.cell, s.drone]:
                raise InputError(
                    f"plan: drone {s.drone} cannot bomb {where(s.cell)} (busy, unsafe base, or path over the fire)"
                )
            per_drone[s.drone] = per_drone.get(s.drone, 0.0) + 2.0 * float(inst.dist_m[s.cell, s.base])
        for l, dist in per_drone.items():
            if dist > inst.battery_range_m * inst.battery[l] + 1e-6:
                raise InputError(
                    f"plan: drone {l} would fly {dist:.0f} m on a battery good for "
                    f"{inst.battery_range_m * inst.battery[l]:.0f} m"
                )

    def step(self, plan: PlanResult | list[Sortie]) -> tuple[Observation, float, bool, bool, dict]:
        pending = self.fly(plan)
        self.world.sim.step(self.state)
        return self.settle(pending)

    def fly(self, plan: PlanResult | list[Sortie]) -> _Pending:
        """The first half of `step`: check and fly `plan` and put out what it put out, leaving the
        fire's spread over the slot to the caller (`self.world.sim.step(self.state)`), then `settle`."""
        if self.obs is None or self.done:
            raise InputError("step() needs reset() first, and no step after the episode ended")
        inst = self.obs.instance
        if not isinstance(plan, PlanResult | list | tuple) or not all(
            isinstance(x, Sortie) for x in (plan.sorties if isinstance(plan, PlanResult) else plan)
        ):
            from pyroswarm.argcheck import shown

            raise InputError(f"MissionEnv.step: plan must be a PlanResult or a list of Sortie, got {shown(plan)}")
        sorties = list(plan.sorties if isinstance(plan, PlanResult) else plan)
        self.check(sorties)
        before_cost = self._cost
        burning = inst.n_cells
        tau = sample_tau(inst.mu, inst.sigma, self.rng, distribution=self.distribution)
        r = advance(self.world, self.state, self.battery, inst, sorties, tau, self.busy, spread=False)
        return _Pending(plan, sorties, before_cost, burning, r)

    def settle(self, pending: _Pending) -> tuple[Observation, float, bool, bool, dict]:
        """The second half of `step`, after the fire spread: the reward, the slot's outcome and the
        next observation."""
        plan, sorties, before_cost, burning, r = pending
        inst = self.obs.instance
        s = self.scenario
        drops, flown, overrun, quenched, low = r.drops, r.flown, r.overrun, r.quenched, r.swapped
        done = [(g.sortie, g.delivered) for g in r.legs if g.flown]
        lsc = self.world.landscape
        self.battery, self.busy = r.battery, r.busy
        self.slot += 1
        dist = float(flown.sum())
        bases_used = len({x.base for x, _ in done})
        w = s.objective
        after_cost = self._cost = self.burn_cost()
        reward = -(w.burn * (after_cost - before_cost) + w.base * bases_used + w.move * dist)
        status = plan.status.value if isinstance(plan, PlanResult) else "external"
        nxt = target(self.state)[0]  # what the predictor predicts: burning or burned out, not quenched
        actual_next = float(lsc.value.reshape(nxt.shape)[nxt].sum())
        brc = self.world.base_rc
        cols = lsc.cols
        outcome = SlotOutcome(
            slot=self.slot - 1,
            burning=burning,
            predicted_next=plan.predicted_burn if isinstance(plan, PlanResult) else None,
            actual_next=actual_next,
            sorties_planned=len(sorties),
            sorties_flown=len(done),
            drops=int(drops.sum()),
            drops_lost=sum(1 for _, ok in done if not ok),
            overrun=overrun,
            quenched=quenched,
            distance_m=dist,
            bases_active=bases_used,
            battery_min=float(self.battery.min()) if len(self.battery) else 1.0,
            battery_mean=float(self.battery.mean()) if len(self.battery) else 1.0,
            busy_drones=int((self.busy > 0).sum()),
            swaps=int(low.sum()),
            status=status,
            solve_time_s=float(plan.runtime_s) if isinstance(plan, PlanResult) else 0.0,
            gap=plan.gap if isinstance(plan, PlanResult) else None,
            sorties=sortie_records(self.slot - 1, inst, r.legs, drops, cols, inst.base_names),
            bases_unsafe=[inst.base_names[j] for j in np.flatnonzero(~inst.base_safe)],
            paths=[
                (
                    int(brc[x.base][0]),
                    int(brc[x.base][1]),
                    int(inst.cells[x.cell]) // cols,
                    int(inst.cells[x.cell]) % cols,
                    ok,
                )
                for x, ok in done
            ],
        )
        burning_after = self.burning_now
        terminated = burning_after == 0
        truncated = not terminated and self.slot >= s.general.horizon_slots
        self.done = terminated or truncated
        obs = self._observe()
        return (
            obs,
            reward,
            terminated,
            truncated,
            {"outcome": outcome, "burn_cost": after_cost, "burning": burning_after},
        )
