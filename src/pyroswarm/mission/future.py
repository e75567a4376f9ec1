"""The value of the future: how much burn each burning cell causes over the slots ahead.

The paper's objective sees only the next hour (C_t+1), so a cell's later spread is invisible and one
hour's saving seldom pays for a base or a few sorties. pyroswarm's default objective adds, for every
burning cell i left burning, the burn cost it causes from the end of this slot over the next
`objective.future_slots` slots, measured with the fire engine itself (the planner's forecast is the
scenario's weather):

    d_i = cost(t + 1 + K) - cost(t + 1)   in a run where every other burning cell is put out now,

cost being the value of the cells ever ignited. It enters the slot objective as the linear term
omega_1 sum_i d_i (1 - y_i). Cells with no unburned neighbour cannot spread, so d_i = 0 for them
without a run. With ROS noise (spread.ros_cv > 0) the planner does not know the episode's draw:
d_i is the mean over `samples` draws of its own.

Why "every other cell put out" (the value of the last cell) rather than "only cell i put out" (the
value of the first): with the rest of the fire burning, putting out one cell saves almost nothing
later, since its neighbours burn the same ground, so the second measure makes every quench look
worthless and the planner lets fires grow (the failure of the one-slot objective, made worse). The
first measures what a burning cell can still do if the fleet wins everywhere else, which is what
containment needs: a fire is out only when its last cell is. Its error is the other way: two
neighbouring cells left burning do less than the sum of their d_i, so quenching looks worth more than
it is when most of the fire stays lit.

What is kept of the rules built on d was decided by switching each off in turn on suites none of it
was tuned on, a random suite and a values-at-risk suite (benchmarks/future_ablation.py; the tables
are in benchmarks/results/2026-12-18-future-ablation.md). Two rules made no difference there, with
or without mip-ccro's engine check of its plan, and are gone: a blend of d with the value of the
first cell weighted by the share of the fire's drops the fleet delivers, and forcing the fight
wherever a model of the fleet put the fire out. Each still helped on a scenario of the suites the
rules were tuned on, but on none of the fresh ones.

Kept, because a behaviour rests on it: the fought value. `slot_future` asks, below the CONTAIN_SLOTS
rule (a fleet that could put the whole fire out within that many slots at the rate greedy's plan
delivers now is winning, and keeps d), whether fighting on pays (`fight_pays`): a model of the fleet
(`FleetModel`: every slot the front cells nearest a base, up to this slot's drop count) fighting to
the window's end, against nothing flying, each priced by the scenario's weights. Where it does not
pay (a fire that outgrows the fleet and whose burn is worth less than the flights), a cell's value is
the future burn that flipping its decision of this slot changes while the modelled fleet fights on
(`fought_damage`), at most d. With d there, the plan model flew half as much again as greedy on such
a fire for more burn (the test of a fire not worth its flights). The ablation found it inert on
the fresh suites, with the engine check and without; it stays for fires like that one, where a
mission run without the check needs it.

A front cell's value has a floor, `objective.holdover` times the value of its cheapest unburned
neighbour: a cell beside fuel it cannot ignite under the forecast spreads in none of its runs, yet
never burns out (a cell burns out only when no unburned neighbour is left), so without the floor
the planner leaves it lit to the horizon and the fire is never out. Where the fleet is winning, the
floor counts once for every slot of the window: a front cell left lit stays lit, and a holdover,
until its unburned neighbours are gone (counted once, one lit cell was not worth a base and a
sortie at low burn weights, and the last cell of a fire the fleet had beaten stayed lit).
Elsewhere it counts once, so that a big fire's many front cells do not all look worth a sortie.
On the fresh random suite without the engine check, switching off the floor, counting it once where
winning, or never calling a fire winning each lost a fire the full stack put out.
"""

from __future__ import annotations

import numpy as np

from pyroswarm.fire.engine import BURNING, UNBURNED, FireSimulator, FireState

MEMORY_PER_CHUNK = 2e8  # bytes of engine state per batch of runs


def _open_burning(status: np.ndarray) -> np.ndarray:
    """bool [B, rows * cols]: burning cells with at least one unburned neighbour, for padded cell
    states status [B, rows + 2, cols + 2] (the border is never UNBURNED)."""
    h, w = status.shape[1] - 2, status.shape[2] - 2
    open_ = np.zeros((status.shape[0], h, w), dtype=bool)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                open_ |= status[:, 1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w] == UNBURNED
    return (open_ & (status[:, 1:-1, 1:-1] == BURNING)).reshape(status.shape[0], -1)


def front_cells(state: FireState) -> np.ndarray:
    """bool [rows, cols]: burning cells of simulation 0 with at least one unburned neighbour."""
    return _open_burning(state.status[:1])[0].reshape(state.status.shape[1] - 2, -1)


def least_open_value(state: FireState, value: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """float [len(cells)]: for each flat (row-major) cell of simulation 0, the least value among its
    unburned neighbours (inf where it has none). Only the cells asked are looked at, not the grid."""
    st = state.status[0]
    w = st.shape[1]  # padded width: the border is never UNBURNED
    cells = np.asarray(cells, dtype=np.int64)
    padded = (cells // (w - 2) + 1) * w + cells % (w - 2) + 1
    around = padded[:, None] + np.array([dr * w + dc for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc])
    v = np.asarray(value, dtype=np.float64).reshape(st.shape[0] - 2, w - 2)
    inner = np.pad(v, 1, constant_values=np.inf).reshape(-1)[around]
    return np.where(st.reshape(-1)[around] == UNBURNED, inner, np.inf).min(axis=1)


def _noise(sim: FireSimulator, samples: int, seed: int) -> tuple[int, np.ndarray | None]:
    """(draws, ROS noise factors float32 [draws] or None without ROS noise) for the runs of a slot."""
    cv = sim.settings.ros_cv
    if cv <= 0:
        return 1, None
    draws = max(1, int(samples))
    rng = np.random.default_rng(seed)
    return draws, (1.0 + cv * np.abs(rng.standard_normal(draws))).astype(np.float32)


def _batches(state: FireState, runs: np.ndarray, draws: int, noise: np.ndarray | None):
    """(index of the first run, the runs' labels, a batch of copies of simulation 0) per chunk of
    `runs` that fits MEMORY_PER_CHUNK; run n gets noise draw n % draws."""
    h, w = state.status.shape[1:]
    chunk = max(1, int(MEMORY_PER_CHUNK // (h * w * 40)))  # status, progress, hfi, ignited_at
    for a in range(0, runs.size, chunk):
        r = runs[a : a + chunk]
        st = state.take(np.zeros(r.size, dtype=np.int64))
        if noise is not None:
            st.noise = noise[np.arange(a, a + r.size) % draws]
        yield a, r, st


def _run_on(
    sim: FireSimulator, st: FireState, periods: int, fleet: FleetModel | None = None, weights=None
) -> np.ndarray:
    """Step the batch `st` up to `periods` fire periods (fewer once nothing burns), `fleet` (if any)
    putting out its cells before each. Returns what the fleet spent per run, base weight x bases used
    + move weight x metres (with `weights`; else 0)."""
    spent = np.zeros(st.batch)
    shape = st.status.shape[1] - 2, st.status.shape[2] - 2
    for _ in range(periods):
        if not st.any_burning().any():
            break
        if fleet is not None:
            mask, flown, used = fleet.take(st)
            if weights is not None:
                spent += weights.move * flown + weights.base * used
            sim.quench(st, mask.reshape(st.batch, *shape))
        sim.step(st)
    return spent


def with_holdover(d: np.ndarray, state: FireState, value: np.ndarray, holdover: float) -> np.ndarray:
    """d [I] (burning cells of simulation 0, flat order) with each front cell's value floored at
    `holdover` x the value of its cheapest unburned neighbour (see `future_damage`)."""
    if holdover <= 0:
        return d
    cells = np.flatnonzero(state.burning()[0].reshape(-1))
    front = np.flatnonzero(front_cells(state).reshape(-1))
    if front.size == 0:
        return d
    out = np.array(d, dtype=np.float64)
    k = np.searchsorted(cells, front)
    out[k] = np.maximum(out[k], holdover * least_open_value(state, value, front))
    return out


def future_damage(
    sim: FireSimulator,
    state: FireState,
    value: np.ndarray,
    slots_left: int,
    *,
    samples: int = 4,
    seed: int = 0,
    holdover: float = 0.0,
) -> np.ndarray:
    """d [I] for the burning cells of simulation 0 of `state` in flat (row-major) order, the order of
    `SlotInstance.cells` (see the module docstring). value [rows * cols]; slots_left: engine periods
    K after the next one (0: d = 0).

    holdover: a floor on d for front cells, in units of the value of their cheapest unburned
    neighbour. A cell that burns next to fuel it cannot ignite under the forecast (its runs spread
    nowhere) stays lit for the whole mission, and a lit cell is a holdover fire: it takes fuel as soon
    as the weather lets it. Without the floor such a cell costs nothing and the fire is never put
    out (docs/missions.md)."""
    burning = state.burning()[0]
    cells = np.flatnonzero(burning.reshape(-1))
    out = np.zeros(cells.size)
    if slots_left <= 0 or cells.size == 0:
        return out
    front = np.flatnonzero(front_cells(state).reshape(-1))
    if front.size == 0:
        return out
    draws, noise = _noise(sim, samples, seed)
    runs = np.repeat(front, draws)  # run n leaves cell runs[n] burning, with noise draw n % draws
    gain = np.zeros(front.size)
    for a, r, st in _batches(state, runs, draws, noise):
        mask = np.repeat(burning[None], r.size, axis=0)
        mask.reshape(r.size, -1)[np.arange(r.size), r] = False
        sim.quench(st, mask)
        sim.step(st)
        first = st.burned_value(value)
        _run_on(sim, st, slots_left)
        # run a + n is front cell (a + n) // draws
        np.add.at(gain, np.arange(a, a + r.size) // draws, (st.burned_value(value) - first) / draws)
    out[np.searchsorted(cells, front)] = gain
    return with_holdover(out, state, value, holdover)


# A fleet that could put the fire out within this many slots at this slot's rate is winning: d, with the
# holdover floor for every slot of the window, and no fight_pays (the fought value is for fires that
# outgrow the fleet, which take ten slots and more).
CONTAIN_SLOTS = 3


class FleetModel:
    """What the fleet does in the engine runs of a fire it cannot win: every slot it puts out the
    front cells (burning, with an unburned neighbour) nearest a base, within its battery's round trip,
    taken in that order until this slot's drop count `capacity` (what greedy's plan delivers now) is
    spent. Each drop flies to the nearest base's cell and back. A model, not the planner: no safe
    distance, delivery times or per-drone flight time (the capacity carries those)."""

    def __init__(
        self,
        shape: tuple[int, int],
        cell_size_m: float,
        base_rc: np.ndarray,
        battery_range_m: float,
        kw_per_drop: float,
        capacity: int,
    ):
        rows, cols = shape
        r, c = np.divmod(np.arange(rows * cols), cols)
        self.dist_m = np.full(rows * cols, np.inf)
        self.base = np.zeros(rows * cols, dtype=np.int64)
        bases = np.asarray(base_rc, dtype=np.float64).reshape(-1, 2)
        for j, (br, bc) in enumerate(bases):  # one base at a time: a [cells, bases] array is big on big grids
            d = np.hypot(r - br, c - bc) * cell_size_m
            closer = d < self.dist_m
            self.dist_m[closer] = d[closer]
            self.base[closer] = j
        reach = np.flatnonzero(2.0 * self.dist_m <= battery_range_m)
        self.order = reach[np.argsort(self.dist_m[reach], kind="stable")]  # nearest first, ties by cell id
        self.order_rc = np.divmod(self.order, cols)
        self.shape = (rows, cols)
        self.kw_per_drop = float(kw_per_drop)
        self.capacity = int(capacity)
        self.n_bases = bases.shape[0]

    @classmethod
    def for_slot(cls, sim: FireSimulator, inst, base_rc: np.ndarray, kw_per_drop: float, capacity: int) -> FleetModel:
        """The fleet model of slot instance `inst` on `sim`'s landscape, `capacity` drops a slot."""
        lsc = sim.landscape
        return cls((lsc.rows, lsc.cols), lsc.cell_size_m, base_rc, inst.battery_range_m, kw_per_drop, capacity)

    def take(self, st: FireState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(cells bool [B, rows * cols] to put out, metres flown [B], bases used [B]) for a batch.
        Only the box of cells that ever burned is scanned."""
        from pyroswarm.fire.engine import drops_needed

        rows, cols = self.shape
        rs, cs = st.inner_box()
        r0, r1 = rs.start or 0, rows if rs.stop is None else rs.stop
        c0, c1 = cs.start or 0, cols if cs.stop is None else cs.stop
        rr, cc = self.order_rc
        inside = (rr >= r0) & (rr < r1) & (cc >= c0) & (cc < c1)
        o, ro, co = self.order[inside], rr[inside], cc[inside]
        n = st.batch
        want = _open_burning(st.status[:, r0 : r1 + 2, c0 : c1 + 2])[:, (ro - r0) * (c1 - c0) + (co - c0)]
        # only the open burning cells, row by row in the fleet's order (a front is a thin share of the box)
        b, k = np.nonzero(want)
        need = drops_needed(st.hfi[b, ro[k] + 1, co[k] + 1], self.kw_per_drop).astype(np.int64)
        total = np.cumsum(need)
        row_start = np.searchsorted(b, np.arange(n))
        before = np.concatenate([[0], total])[row_start]  # drops of the rows above, per row
        got = total - before[b] <= self.capacity
        b, k, need = b[got], k[got], need[got]
        mask = np.zeros((n, rows * cols), dtype=bool)
        mask[b, o[k]] = True
        flown = np.bincount(b, weights=need * (2.0 * self.dist_m[o[k]]), minlength=n)
        used = np.zeros((n, self.n_bases), dtype=bool)
        used[b, self.base[o[k]]] = True
        return mask, flown, used.sum(axis=1)


def fight_pays(
    sim: FireSimulator,
    state: FireState,
    value: np.ndarray,
    slots_left: int,
    fleet: FleetModel,
    weights,
    *,
    samples: int = 4,
    seed: int = 0,
) -> tuple[bool, float, float, float]:
    """(fighting pays, cost fighting, cost not flying, share put out): the weighted cost (burn weight x
    burn added, base weight x bases used per slot, move weight x metres) of this slot and `slots_left`
    more, in engine runs where `fleet` fights every slot, against runs where nothing flies; and the
    share of the fighting runs in which nothing burns at the end."""
    draws, noise = _noise(sim, samples, seed)
    cost = np.zeros(2)
    out = 0.0
    for k, model in enumerate((fleet, None)):
        for _, _, st in _batches(state, np.zeros(draws, dtype=np.int64), draws, noise):
            start = st.burned_value(value)
            spent = _run_on(sim, st, slots_left + 1, model, weights)
            cost[k] += float(np.sum(weights.burn * (st.burned_value(value) - start) + spent)) / draws
            if k == 0:
                out += float(np.sum(~st.any_burning())) / draws
    return bool(cost[0] < cost[1]), float(cost[0]), float(cost[1]), out


def fought_damage(
    sim: FireSimulator,
    state: FireState,
    value: np.ndarray,
    slots_left: int,
    fleet: FleetModel,
    *,
    samples: int = 4,
    seed: int = 0,
) -> np.ndarray:
    """d [I] for the burning cells of simulation 0 (the order of `SlotInstance.cells`) with the fleet
    fighting on: the burn after the next period when `fleet` fights this slot and `slots_left` more,
    against the same runs with front cell i's decision of this slot flipped (put out if the fleet
    model leaves it, left if it takes it). Floored at 0; 0 for cells that cannot spread."""
    burning = state.burning()[0]
    cells = np.flatnonzero(burning.reshape(-1))
    out = np.zeros(cells.size)
    front = np.flatnonzero(front_cells(state).reshape(-1))
    if slots_left <= 0 or front.size == 0:
        return out
    draws, noise = _noise(sim, samples, seed)
    shape = burning.shape
    flips = np.concatenate([[-1], front])  # run 0: the fleet as modelled; run 1 + k: front cell k flipped now
    runs = np.repeat(flips, draws)
    fut = np.zeros(flips.size)
    taken = fleet.take(state.take([0]))[0][0]  # what the fleet model puts out this slot, unflipped
    for a, r, st in _batches(state, runs, draws, noise):
        mask = np.repeat(taken[None], r.size, axis=0)
        k = np.flatnonzero(r >= 0)
        mask[k, r[k]] = ~mask[k, r[k]]
        sim.quench(st, mask.reshape(r.size, *shape))
        sim.step(st)
        first = st.burned_value(value)
        _run_on(sim, st, slots_left, fleet)
        np.add.at(fut, np.arange(a, a + r.size) // draws, (st.burned_value(value) - first) / draws)
    gain = np.where(taken[front], fut[1:] - fut[0], fut[0] - fut[1:])
    out[np.searchsorted(cells, front)] = np.maximum(gain, 0.0)
    return out


def slot_future(
    sim: FireSimulator,
    state: FireState,
    value: np.ndarray,
    slots_left: int,
    inst,
    base_rc: np.ndarray,
    kw_per_drop: float,
    *,
    samples: int = 4,
    seed: int = 0,
    holdover: float = 0.0,
) -> np.ndarray:
    """The value of the future of the slot instance `inst` (built from `state`, simulation 0), as the
    default objective uses it (see the module docstring): d, its holdover floor counted for every
    slot of the window where the fleet is winning (CONTAIN_SLOTS rho >= 1) and once elsewhere; where
    the fleet is not winning and fighting on does not pay, the fought value, at most d."""
    if inst.n_cells == 0 or slots_left <= 0:
        return np.zeros(inst.n_cells)
    from pyroswarm.plan.feasibility import greedy_pairs

    drops = len(greedy_pairs(inst))  # rho = drops / needed: the share greedy's plan delivers this slot
    rho = min(1.0, drops / float(inst.drops_needed.sum()))
    if CONTAIN_SLOTS * rho >= 1.0:  # winning: a cell left lit stays a holdover for every slot of the window
        return future_damage(sim, state, value, slots_left, samples=samples, seed=seed, holdover=holdover * slots_left)
    d = future_damage(sim, state, value, slots_left, samples=samples, seed=seed, holdover=holdover)
    fleet = FleetModel.for_slot(sim, inst, base_rc, kw_per_drop, drops)
    if fight_pays(sim, state, value, slots_left, fleet, inst.weights, samples=samples, seed=seed)[0]:
        return d
    return with_holdover(
        np.minimum(fought_damage(sim, state, value, slots_left, fleet, samples=samples, seed=seed), d),
        state,
        value,
        holdover,
    )
