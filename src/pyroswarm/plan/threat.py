"""`greedy-threat`: the air-attack supervisor's rule, a baseline with no predictor, no value of the
future and no solver.

Drops go first to the burning cells that threaten the most value soon. The threat of burning cell i is

    threat_i = sum over the unburned cells c that i's fire reaches first of value_c exp(-T_c / L),

L the slot (= the engine's fire period, minutes) and T_c the minutes until the fire reaches c along
the engine's own spread (`arrival`): a shortest path over the 8-neighbour cell graph, where a hop
from cell a to its neighbour b takes the whole fire periods a needs to cover the centre distance at
its rate of spread toward b (the engine's `directional_ros` at the slot's weather), at least one
(a cell ignited in a period sends from the next). The first hop from a burning cell counts the
progress it has already made. A hop leaves only cells that send (head ROS and intensity over the
engine's thresholds) and enters only unburned cells that can ignite (head ROS over its threshold).
So T_c is the period in which the engine, left alone at this weather with no ROS noise, ignites c.
Cells beyond `THREAT_PERIODS` periods are not counted. A cell c is credited to the burning cell
whose fire reaches it first; a tie in whole periods goes to the fire that gets there first within
the period (the summed distance-over-ROS times), and an exact tie to the lower cell index.

The plan: burning cells in decreasing threat (ties, among them every cell that threatens nothing:
nearer to the nearest base that can reach them first, then the lower index), each given its
ceil(g_i) drops from the nearest drones that can still fit one more sortie (battery C1, the robust
slot time C6), as `greedy` does (`feasibility.greedy_pairs`), or none if too few can (the next cell
is tried). With drones enough for every cell it flies to the cells `greedy` flies to; where they are
short, the threat decides which cells they go to.

`SlotInstance.threat` carries the threats (`pyroswarm.mission.world.slot_instance` computes them with
`fire_threat`). An instance without them (one built by hand) uses `proxy_threat`: the cell's drops
needed (its intensity) times its sides open to the fire's outside.
"""

from __future__ import annotations

import time

import numpy as np

from pyroswarm.fire.engine import BURNING, NEIGHBOUR_DISTANCE, NEIGHBOURS, UNBURNED, FireSimulator, FireState
from pyroswarm.plan.feasibility import greedy_pairs, nothing_to_do
from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.result import PlanResult, Status, order_sorties

THREAT_PERIODS = 12  # exp(-12): what lies farther weighs under a millionth of the next period's cells
_WITHIN = 1e-3  # weight of the within-period time in a hop's length: breaks ties, never overturns periods
_ROUND = 1e-9  # relative: threats equal to this are a tie (sums of the same terms in another order)


def hop_periods(distance_m: np.ndarray, ros_m_min: np.ndarray, period_minutes: float) -> np.ndarray:
    """Whole fire periods (float, >= 1; inf where ros <= 0) a front at ros_m_min (m/min) needs to
    cover distance_m (metres), as the engine adds ROS x period to a cell's progress each period."""
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.ceil(np.maximum(distance_m, 0.0) / (ros_m_min * period_minutes) - 1e-9)
    return np.where(ros_m_min > 0, np.maximum(n, 1.0), np.inf)


def arrival(
    ros_dir: np.ndarray,
    sends: np.ndarray,
    ignites: np.ndarray,
    sources: np.ndarray,
    cell_size_m: float,
    period_minutes: float,
    *,
    progress: np.ndarray | None = None,
    periods: int = THREAT_PERIODS,
) -> tuple[np.ndarray, np.ndarray]:
    """First arrival of the fire from burning `sources` at every cell, over the 8-neighbour graph.

    ros_dir :: float [8, R, C] m/min, each cell's ROS toward neighbour k (`NEIGHBOURS` order)
    sends :: bool [R, C] cells that spread once burning; ignites :: bool [R, C] cells that can ignite
    sources :: int [S, 2] (row, col) of the burning cells; progress :: float [S, 8] metres each has
      already covered toward each neighbour (None: 0)
    Returns (minutes [R, C]: whole periods x period_minutes, inf where not reached within `periods`
    periods or a source; root int [R, C]: the index into `sources` of the fire that gets there
    first, -1 where none). Ties as the module docstring says.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    rows, cols = sends.shape
    n = rows * cols
    sources = np.asarray(sources, dtype=np.int64).reshape(-1, 2)
    n_src = sources.shape[0]
    minutes = np.full((rows, cols), np.inf)
    root = np.full((rows, cols), -1, dtype=np.int64)
    if n_src == 0:
        return minutes, root
    is_src = np.zeros((rows, cols), dtype=bool)
    is_src[sources[:, 0], sources[:, 1]] = True
    covered = np.zeros((8, rows, cols))
    if progress is not None:
        covered[:, sources[:, 0], sources[:, 1]] = np.asarray(progress, dtype=np.float64).T
    r, c = np.mgrid[0:rows, 0:cols]
    tails, heads, weights = [], [], []
    for k, (dr, dc) in enumerate(NEIGHBOURS):
        rb, cb = r + dr, c + dc
        inside = (rb >= 0) & (rb < rows) & (cb >= 0) & (cb < cols)
        ok = inside & sends & (is_src | ignites)
        ok[inside] &= ignites[rb[inside], cb[inside]]
        left = NEIGHBOUR_DISTANCE[k] * cell_size_m - covered[k]
        ros = np.asarray(ros_dir[k], dtype=np.float64)
        hops = hop_periods(left, ros, period_minutes)
        ok &= np.isfinite(hops)
        with np.errstate(divide="ignore", invalid="ignore"):
            within = np.maximum(left, 0.0) / ros
        w = (hops + _WITHIN * within / (periods + 1.0) / period_minutes) * period_minutes
        tails.append((r * cols + c)[ok])
        heads.append((rb * cols + cb)[ok])
        weights.append(w[ok])
    # a virtual start linked to every source, the link growing with the source's index: the last
    # tie-break, far below the within-period time's resolution
    start = n
    src_flat = sources[:, 0] * cols + sources[:, 1]
    tails.append(np.full(n_src, start))
    heads.append(src_flat)
    weights.append(period_minutes * 1e-9 * (1.0 + np.arange(n_src)) / n_src)
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(tails), np.concatenate(heads))), shape=(n + 1, n + 1)
    ).tocsr()
    dist, pred = dijkstra(
        graph, directed=True, indices=start, return_predecessors=True, limit=(periods + 0.5) * period_minutes
    )
    dist, pred = dist[:n], pred[:n]
    reached = np.isfinite(dist) & ~is_src.reshape(-1)
    # walk each reached cell back to its source (a path has at most `periods` hops)
    top = np.where(reached, np.arange(n), -1)
    for _ in range(periods + 1):
        up = pred[np.maximum(top, 0)]
        step = (top >= 0) & (up != start) & (up >= 0)
        top = np.where(step, up, top)
    index_of = np.full(n, -1, dtype=np.int64)
    index_of[src_flat] = np.arange(n_src)
    minutes.reshape(-1)[reached] = np.rint(dist[reached] / period_minutes) * period_minutes
    root.reshape(-1)[reached] = index_of[top[reached]]
    return minutes, root


def fire_arrival(
    sim: FireSimulator, state: FireState, *, periods: int = THREAT_PERIODS
) -> tuple[np.ndarray, np.ndarray]:
    """`arrival` for simulation 0 of `state` on the engine's own rates: (minutes [rows, cols], root
    [rows, cols] indexing np.argwhere of its burning cells), at the weather of the next fire period
    and without ROS noise (the dispatcher knows the forecast, not the draw)."""
    st = sim.settings
    cells = state.cells()[0]
    minutes = np.full(cells.shape, np.inf)
    root = np.full(cells.shape, -1, dtype=np.int64)
    src = np.argwhere(cells == BURNING)
    if src.shape[0] == 0:
        return minutes, root
    # a front moves at most one cell a period, so nothing past `periods` cells of the fire is reached
    r0, c0 = np.maximum(src.min(axis=0) - periods, 0)
    r1, c1 = np.minimum(src.max(axis=0) + periods + 1, cells.shape)
    box = (slice(r0, r1), slice(c0, c1))
    rates = sim.rates(state.weather[0], state.period)
    hros, hfi = rates["hros"][box], rates["hfi"][box]
    sends = (hros > st.ros_threshold_m_min) & (hfi > st.hfi_threshold_kw_m)
    ignites = (cells[box] == UNBURNED) & (hros > st.ros_threshold_m_min)
    progress = state.progress[0, src[:, 0] + 1, src[:, 1] + 1]
    minutes[box], root[box] = arrival(
        rates["ros_dir"][:, box[0], box[1]],
        sends,
        ignites,
        src - [r0, c0],
        sim.landscape.cell_size_m,
        st.period_minutes,
        progress=progress,
        periods=periods,
    )
    return minutes, root


def fire_threat(
    sim: FireSimulator, state: FireState, value: np.ndarray, *, periods: int = THREAT_PERIODS
) -> np.ndarray:
    """float [I]: threat_i (value units) of each burning cell of simulation 0 of `state`, in flat
    index order (as `SlotInstance.cells`), from `fire_arrival`. value: [rows * cols] each cell's value."""
    minutes, root = fire_arrival(sim, state, periods=periods)
    n_src = int(state.burning()[0].sum())
    hit = root >= 0
    v = np.asarray(value, dtype=np.float64).reshape(root.shape)
    gain = v[hit] * np.exp(-minutes[hit] / sim.settings.period_minutes)
    return np.bincount(root[hit], weights=gain, minlength=n_src)


def proxy_threat(inst: SlotInstance) -> np.ndarray:
    """float [I]: the threat where the instance carries none: drops_needed_i (its intensity) times the
    number of its 8 neighbours that are not burning cells of the instance (its sides open to unburned
    ground; the grid spacing is the smallest nonzero gap between burning cells' coordinates, and
    every cell's value counts 1)."""
    xy = inst.cell_xy
    if inst.n_cells < 2:
        return inst.drops_needed.astype(np.float64).copy() * 8.0
    gaps = np.abs(xy[:, None, :] - xy[None, :, :])
    pos = gaps[gaps > 0]
    spacing = float(pos.min()) if pos.size else 1.0
    cheb = gaps.max(axis=2)
    burning_nb = ((cheb > 0) & (cheb <= spacing * 1.001)).sum(axis=1)
    return inst.drops_needed * (8.0 - np.minimum(burning_nb, 8))


def threat_order(inst: SlotInstance, threat: np.ndarray) -> np.ndarray:
    """int [I]: the cells in greedy-threat's order: threat descending, then distance to the nearest
    base that can reach them (metres, ascending; unreachable cells last), then index."""
    threat = np.asarray(threat, dtype=np.float64)
    usable = inst.usable()
    near = np.where(usable, inst.dist_m[:, inst.drone_base], np.inf).min(axis=1, initial=np.inf)
    scale = max(float(threat.max(initial=0.0)), np.finfo(float).tiny)
    key = np.round(threat / scale / _ROUND)  # equal up to rounding is a tie
    return np.lexsort((np.arange(inst.n_cells), near, -key))


def plan_greedy_threat(inst: SlotInstance, time_limit: float = 0.0, gap: float = 0.0, seed: int = 0) -> PlanResult:
    """Most threatening burning cell first, whole cells only (module docstring): `SlotInstance.threat`,
    or `proxy_threat` where the instance has none. Deterministic; time_limit, gap and seed unused."""
    t0 = time.perf_counter()
    empty = nothing_to_do("greedy-threat", inst, "", t0)
    if empty is not None:
        return empty
    threat = proxy_threat(inst) if inst.threat is None else inst.threat
    pairs = greedy_pairs(inst, threat_order(inst, threat))
    return PlanResult.from_plan(
        "greedy-threat", Status.HEURISTIC, inst, order_sorties(inst, pairs), runtime_s=time.perf_counter() - t0
    )
