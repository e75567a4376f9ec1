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

So the planner blends in the value of the first as well, u_i, read off the same runs: the cells of
i's footprint that no other front cell's run burns. `pyroswarm.mission.world.slot_instance` weighs
them by what the fleet can do this slot, rho = the share of the fire's needed drops that greedy's
plan delivers: rho d_i + (1 - rho) u_i. A fleet that could put out the whole fire within three
slots at that rate sees d alone, as before; on the bundled 300-cell fire, which 50 drones cannot
contain (rho about 0.05),
the sum of d is 25,306 cells where the whole mission burns about 2,300, and u is what is left
(docs/missions.md measures both against greedy and the `rollout` reference).

A front cell's d has a floor, `objective.holdover` times the value of its cheapest unburned
neighbour: a cell beside fuel it cannot ignite under the forecast spreads in none of its runs, yet
never burns out (a cell burns out only when no unburned neighbour is left), so without the floor
the planner leaves it lit to the horizon and the fire is never out.
"""

from __future__ import annotations

import numpy as np

from pyroswarm.fire.engine import BURNING, UNBURNED, FireSimulator, FireState

MEMORY_PER_CHUNK = 2e8  # bytes of engine state per batch of runs


def front_cells(state: FireState) -> np.ndarray:
    """bool [rows, cols]: burning cells of simulation 0 with at least one unburned neighbour."""
    st = state.status[0]
    burning = st[1:-1, 1:-1] == BURNING
    h, w = burning.shape
    open_ = np.zeros_like(burning)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                open_ |= st[1 + dr:1 + dr + h, 1 + dc:1 + dc + w] == UNBURNED
    return burning & open_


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


def future_damage(sim: FireSimulator, state: FireState, value: np.ndarray, slots_left: int, *,
                  samples: int = 4, seed: int = 0, alone: bool = False, holdover: float = 0.0):
    """d [I] for the burning cells of simulation 0 of `state` in flat (row-major) order, the order of
    `SlotInstance.cells` (see the module docstring). value [rows * cols]; slots_left: engine periods
    K after the next one (0: d = 0). With `alone`, (d, u): u_i is the value of the cells of i's
    footprint (what its run burns after the next period) that no other front cell's run burns, what
    putting out i alone saves while the rest of the fire stays lit (from the same runs).

    holdover: a floor on d for front cells, in units of the value of their cheapest unburned
    neighbour. A cell that burns next to fuel it cannot ignite under the forecast (its runs spread
    nowhere) stays lit for the whole mission, and a lit cell is a holdover fire: it takes fuel as soon
    as the weather lets it. Without the floor such a cell costs nothing and the fire is never put
    out (docs/missions.md)."""
    burning = state.burning()[0]
    cells = np.flatnonzero(burning.reshape(-1))
    out = np.zeros(cells.size)
    if slots_left <= 0 or cells.size == 0:
        return (out, out.copy()) if alone else out
    front = np.flatnonzero(front_cells(state).reshape(-1))
    if front.size == 0:
        return (out, out.copy()) if alone else out
    cv = sim.settings.ros_cv
    draws = max(1, int(samples)) if cv > 0 else 1
    rng = np.random.default_rng(seed)
    noise = (1.0 + cv * np.abs(rng.standard_normal(draws))).astype(np.float32) if cv > 0 else None
    runs = np.repeat(front, draws)  # run n leaves cell runs[n] burning, with noise draw n % draws
    lsc = sim.landscape
    per_run = (lsc.rows + 2) * (lsc.cols + 2) * 40  # status, progress, hfi, ignited_at
    chunk = max(1, int(MEMORY_PER_CHUNK // per_run))
    gain = np.zeros(front.size)
    feet: list[np.ndarray] = []  # per run, the flat cells it burned after the next period (with `alone`)
    for a in range(0, runs.size, chunk):
        r = runs[a:a + chunk]
        st = state.take(np.zeros(r.size, dtype=np.int64))
        if noise is not None:
            st.noise = noise[np.arange(a, a + r.size) % draws]
        mask = np.repeat(burning[None], r.size, axis=0)
        mask.reshape(r.size, -1)[np.arange(r.size), r] = False
        sim.quench(st, mask)
        sim.step(st)
        first = st.burned_value(value)
        before = st.ever_ignited() if alone else None
        for _ in range(slots_left):
            if not st.any_burning().any():
                break
            sim.step(st)
        # run a + n is front cell (a + n) // draws
        np.add.at(gain, np.arange(a, a + r.size) // draws, (st.burned_value(value) - first) / draws)
        if alone:
            new = (st.ever_ignited() & ~before).reshape(r.size, -1)
            feet += [np.flatnonzero(row) for row in new]
    if holdover > 0:
        least = least_open_value(state, value, front)
        gain = np.maximum(gain, holdover * least)
    out[np.searchsorted(cells, front)] = gain
    if not alone:
        return out
    v = np.asarray(value, dtype=np.float64).reshape(-1)
    cover = np.zeros(v.size)
    for f in feet:
        cover[f] += 1.0 / draws
    u = np.zeros(front.size)
    for k in range(front.size):  # the cells of k's footprint that no other front cell's runs burn
        mine, count = np.unique(np.concatenate(feet[k * draws:(k + 1) * draws]), return_counts=True)
        own = count / draws
        only = cover[mine] - own < 1e-9
        u[k] = float((own * v[mine])[only].sum())
    s = np.zeros(cells.size)
    s[np.searchsorted(cells, front)] = u
    return out, s


CONTAIN_SLOTS = 3  # a fleet that could put the fire out within this many slots at this slot's rate: d alone


def weigh_by_fleet(inst, future: np.ndarray, alone: np.ndarray):
    """The slot instance with its value of the future weighed by what the fleet can do: rho = the
    share of the fire's needed drops that greedy's plan delivers this slot (milliseconds), and
    future = rho d + (1 - rho) u (see the module docstring). A fleet that could put out the whole fire
    within CONTAIN_SLOTS slots at that rate counts as winning (rho = 1: d as it is). On the tuning
    suite, the blend applied to such fires too let small fires that take two or three slots to put
    out burn on where the burn weight is low; the big fires it is for need ten slots and more."""
    from dataclasses import replace

    from pyroswarm.plan.feasibility import greedy_pairs

    if inst.n_cells == 0:
        return inst
    rho = min(1.0, len(greedy_pairs(inst)) / float(inst.drops_needed.sum()))
    if CONTAIN_SLOTS * rho >= 1.0:
        return inst
    return replace(inst, future=rho * np.asarray(future, dtype=np.float64) + (1.0 - rho) * np.asarray(alone))
