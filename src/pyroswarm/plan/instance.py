"""One slot's planning instance: burning cells, bases, drones, distances, reachability, risk data.

Coordinates are metres between cell centres: x = col x cell size (east), y = row x cell size (south).
Indices: i over burning cells (axis [cell] of every per-cell array), j over bases, l over drones.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from pyroswarm.errors import InputError
from pyroswarm.fire.engine import drops_needed
from pyroswarm.predict.export import Epigraph


@dataclass(frozen=True)
class DeliveryModel:
    """tau_i, the random time a drone spends over target i (minutes): mean mu, coefficient of variation
    cv, correlation exp(-d_ik / correlation_length_m) between targets (so Sigma is positive definite)."""

    mean_minutes: float = 3.0
    cv: float = 0.4
    correlation_length_m: float = 300.0

    def __post_init__(self):
        if self.mean_minutes <= 0 or self.cv < 0 or self.correlation_length_m <= 0:
            raise InputError(
                f"delivery: mean_minutes and correlation_length_m must be > 0 and cv >= 0, got "
                f"{self.mean_minutes}, {self.correlation_length_m}, {self.cv}"
            )

    def moments(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mu [I], Sigma [I, I]) for targets at xy [I, 2] metres."""
        n = xy.shape[0]
        mu = np.full(n, self.mean_minutes)
        sd = self.cv * mu
        d = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=2)
        return mu, sd[:, None] * sd[None, :] * np.exp(-d / self.correlation_length_m)


@dataclass(frozen=True)
class Weights:
    """Objective (T1): burn (omega_1, per predicted burning cell), base (omega_2, per active base per slot),
    move (omega_3, per metre flown)."""

    burn: float = 1.0
    base: float = 2.0
    move: float = 0.0005


@dataclass(frozen=True, eq=False)
class SlotInstance:
    """Everything a planner needs for one slot. Arrays as named: [I] cells, [J] bases, [L] drones.

    cells :: flat indices (row * cols + col) of the burning cells
    drops_needed :: ceil(g_i), drops that put cell i out. C4 is all-or-nothing (whole-cell quenching):
      a cell gets exactly ceil(g_i) drops (y_i = 1) or none, as in the engine, where fewer do nothing
    dist_m :: [I, J] base-to-cell distance; reach :: [I, J] pi_ij (straight path crosses no other
      burning cell and dist >= safe distance)
    base_safe :: [J] no burning cell within the safe distance (C8)
    drone_base, battery, available :: [L] home base y_jl, battery fraction u_l, availability z_l
    busy_minutes :: [L] overrun zeta_l carried from the last slot: drone l starts work that many minutes
      into the slot and has slot_minutes - busy_minutes[l] left (None: all zero)
    mu, sigma :: delivery-time moments [I], [I, I] (minutes, minutes^2), Sigma positive definite
    epigraph :: the predictor's LP epigraph over q at `cells` (None: no predictor, burn = 0)
    future :: [I] the value of the future: burn cost from the end of this slot to the mission's horizon
      that cell i causes if it is left burning (None: the paper's one-slot objective)
    quenched_value :: [I] value counted for a cell that is put out (None: 0, the paper's C_t+1, where a
      quenched cell counts as saved; the default objective counts it as burned, as the mission's burn
      cost does, so a quench is worth only the spread it prevents)
    threat :: [I] value units: the value cell i's fire reaches first, each reached cell's value
      weighted exp(-T / slot_minutes) with T its arrival (minutes) along the engine's spread
      (`pyroswarm.plan.threat.fire_threat`, for `greedy-threat`; None: not computed)

    The burn part of the objective (T1) is omega_1 (C_t+1(y) + quenched_value'y + future'(1 - y)), y_i = 1
    for each cell put out.
    """

    cells: np.ndarray
    cell_xy: np.ndarray
    drops_needed: np.ndarray
    base_xy: np.ndarray
    base_names: tuple[str, ...]
    base_safe: np.ndarray
    drone_base: np.ndarray
    battery: np.ndarray
    available: np.ndarray
    dist_m: np.ndarray
    reach: np.ndarray
    mu: np.ndarray
    sigma: np.ndarray
    slot_minutes: float
    speed_m_per_min: float
    battery_range_m: float
    risk: float
    safe_distance_m: float
    weights: Weights = field(default_factory=Weights)
    epigraph: Epigraph | None = None
    busy_minutes: np.ndarray | None = None
    future: np.ndarray | None = None
    quenched_value: np.ndarray | None = None
    threat: np.ndarray | None = None
    context: object | None = None  # the mission behind the slot (MissionContext), for `rollout`

    @property
    def n_cells(self) -> int:
        return int(self.cells.shape[0])

    def save(self, path, meta: dict | None = None):
        """Write the instance as path (.json) and an .npz beside it (`pyroswarm.plan.slotfile`); the
        mission context is not saved. Returns the two paths."""
        from pyroswarm.plan.slotfile import save_instance

        return save_instance(self, path, meta)

    @staticmethod
    def load(path) -> SlotInstance:
        """The instance `save` wrote at path (.json)."""
        from pyroswarm.plan.slotfile import load_instance

        return load_instance(path)

    @property
    def n_bases(self) -> int:
        return int(self.base_xy.shape[0])

    @property
    def n_drones(self) -> int:
        return int(self.drone_base.shape[0])

    @property
    def kappa(self) -> float:
        """sqrt((1 - delta) / delta): the one-sided Chebyshev factor of the robust chance constraint."""
        return float(np.sqrt((1.0 - self.risk) / self.risk))

    @cached_property
    def time_left(self) -> np.ndarray:
        """float [L]: minutes of the slot each drone can work (slot length minus its carried overrun)."""
        busy = np.zeros(self.n_drones) if self.busy_minutes is None else self.busy_minutes
        return self.slot_minutes - busy

    def linear_burn(self) -> tuple[float, np.ndarray]:
        """(const, coef [I]): the objective's burn terms outside the predictor, const + coef'y, before the
        weight omega_1: coef = quenched_value - future, const = sum(future)."""
        coef = np.zeros(self.n_cells)
        const = 0.0
        if self.future is not None:
            coef -= self.future
            const = float(np.sum(self.future))
        if self.quenched_value is not None:
            coef += self.quenched_value
        return const, coef

    def burn_model(self, cells, fixed_y: np.ndarray | None = None) -> tuple[float, np.ndarray, Epigraph | None]:
        """The objective's burn part as a model over y sees it, with y only at `cells` (y = 0 elsewhere;
        fixed_y [I] there if given): (constant, coef [I], epigraph), before the weight omega_1, so
        that burn = constant + coef'y + obj'z. The epigraph is reduced to that box
        (`Epigraph.reduced`), its linear term moved into coef and its constant into the constant."""
        const, coef = self.linear_burn()
        ep = self.epigraph
        if ep is None or not ep.n_z:
            return const + (ep.const if ep is not None else 0.0), coef, ep
        cells = np.asarray(cells, dtype=np.int64)
        lo, hi = np.zeros(self.n_cells), np.zeros(self.n_cells)
        hi[cells] = 1.0
        if fixed_y is not None:
            lo[cells] = hi[cells] = np.asarray(fixed_y, dtype=np.float64)[cells]
        ep, lin = ep.reduced(lo, hi)
        return const + ep.const, coef + lin, ep

    def usable(self) -> np.ndarray:
        """bool [I, L]: drone l may bomb cell i (available, home base safe, cell reachable from it)."""
        ok = self.reach[:, self.drone_base] & self.base_safe[self.drone_base][None, :]
        return ok & self.available[None, :]

    def coverable(self, usable: np.ndarray | None = None) -> np.ndarray:
        """bool [I, L]: `usable` (default `usable()`) at the cells that at least ceil(g_i) of its drones
        may bomb; a cell fewer can reach is never put out whole, so the models give it no variables."""
        u = self.usable() if usable is None else usable
        return u & (u.sum(axis=1) >= self.drops_needed)[:, None]


def segment_blocked(
    base_xy: np.ndarray, cell_xy: np.ndarray, burning_rc: np.ndarray, shape: tuple[int, int], cell_size_m: float
) -> np.ndarray:
    """bool [I, J]: the straight path from base j to burning cell i crosses another burning cell.

    The segment is sampled every quarter cell; a sample inside a burning cell other than i blocks it.
    """
    rows, cols = shape
    burning = np.zeros(shape, dtype=bool)
    burning[burning_rc[:, 0], burning_rc[:, 1]] = True
    n_i, n_j = cell_xy.shape[0], base_xy.shape[0]
    if n_i == 0 or n_j == 0:
        return np.zeros((n_i, n_j), dtype=bool)
    length = np.linalg.norm(cell_xy[:, None, :] - base_xy[None, :, :], axis=2)
    steps = int(np.ceil(length.max() / (cell_size_m / 4.0))) + 1
    t = np.linspace(0.0, 1.0, steps)[None, None, :]

    def along(axis: int, size: int) -> np.ndarray:  # [I, J, steps] grid index of the samples on one axis
        b = base_xy[None, :, None, axis]
        return np.clip(np.rint((b + t * (cell_xy[:, None, None, axis] - b)) / cell_size_m).astype(int), 0, size - 1)

    flat = along(1, rows) * cols + along(0, cols)
    own = (burning_rc[:, 0] * cols + burning_rc[:, 1])[:, None, None]
    return (burning.reshape(-1)[flat] & (flat != own)).any(axis=2)


def build_instance(
    burning: np.ndarray,
    intensity_kw_m: np.ndarray,
    cell_size_m: float,
    base_rc: np.ndarray,
    base_names: tuple[str, ...],
    drone_base: np.ndarray,
    battery: np.ndarray,
    available: np.ndarray,
    *,
    slot_minutes: float,
    speed_m_per_min: float,
    battery_range_m: float,
    kw_per_drop: float,
    safe_distance_m: float,
    risk: float,
    delivery: DeliveryModel = DeliveryModel(),
    weights: Weights = Weights(),
    epigraph: Epigraph | None = None,
    busy_minutes: np.ndarray | None = None,
    future: np.ndarray | None = None,
    quenched_value: np.ndarray | None = None,
    threat: np.ndarray | None = None,
) -> SlotInstance:
    """Make the slot instance from a fire state (burning bool [R, C], intensity kW/m [R, C]) and a fleet.
    A drone busy for the whole slot (busy_minutes >= slot_minutes) is unavailable. threat: [I] as
    `SlotInstance.threat`, in the order of np.flatnonzero(burning)."""
    if not 0 < risk < 1:
        raise InputError(f"safety.risk must be in (0, 1), got {risk}")
    for name, v in (
        ("slot_minutes", slot_minutes),
        ("speed_m_per_min", speed_m_per_min),
        ("battery_range_m", battery_range_m),
        ("kw_per_drop", kw_per_drop),
    ):
        if not 0 < v < np.inf:
            raise InputError(f"{name} must be a positive finite number, got {v}")
    if not 0 <= safe_distance_m < np.inf:
        raise InputError(f"safe_distance_m must be a finite number >= 0, got {safe_distance_m}")
    shape = burning.shape
    rc = np.argwhere(burning)
    cells = rc[:, 0] * shape[1] + rc[:, 1]
    cell_xy = np.stack([rc[:, 1], rc[:, 0]], axis=1).astype(np.float64) * cell_size_m
    base_rc = np.asarray(base_rc, dtype=np.int64).reshape(-1, 2)
    base_xy = np.stack([base_rc[:, 1], base_rc[:, 0]], axis=1).astype(np.float64) * cell_size_m
    dist = np.linalg.norm(cell_xy[:, None, :] - base_xy[None, :, :], axis=2)
    base_safe = (dist >= safe_distance_m).all(axis=0) if len(cells) else np.ones(len(base_rc), dtype=bool)
    reach = (dist >= safe_distance_m) & ~segment_blocked(base_xy, cell_xy, rc, shape, cell_size_m)
    need = drops_needed(intensity_kw_m[burning], kw_per_drop).astype(np.int64)  # as the training data
    mu, sigma = delivery.moments(cell_xy)
    available = np.asarray(available, dtype=bool)
    if busy_minutes is not None:
        busy_minutes = np.maximum(0.0, np.asarray(busy_minutes, dtype=np.float64))
        available = available & (busy_minutes < slot_minutes)
    return SlotInstance(
        cells=cells,
        cell_xy=cell_xy,
        drops_needed=need,
        base_xy=base_xy,
        base_names=tuple(base_names),
        base_safe=base_safe,
        drone_base=np.asarray(drone_base, dtype=np.int64),
        battery=np.asarray(battery, dtype=np.float64),
        available=available,
        dist_m=dist,
        reach=reach,
        mu=mu,
        sigma=sigma,
        slot_minutes=slot_minutes,
        speed_m_per_min=speed_m_per_min,
        battery_range_m=battery_range_m,
        risk=risk,
        safe_distance_m=safe_distance_m,
        weights=weights,
        epigraph=epigraph,
        busy_minutes=busy_minutes,
        future=None if future is None else np.asarray(future, dtype=np.float64),
        quenched_value=None if quenched_value is None else np.asarray(quenched_value, np.float64),
        threat=None if threat is None else np.asarray(threat, dtype=np.float64),
    )
