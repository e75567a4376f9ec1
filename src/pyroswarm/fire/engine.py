"""The fire-spread engine: Cell2Fire's cell-to-cell elliptical spread, vectorized and batched.

Semantics (Pais et al. 2021, Cell2Fire; checked message by message against the binary's runs in
tests/data/cell2fire-reference):
- Every fire period (default 60 min) each burning cell adds ROS_k x period to its progress toward each
  of its 8 neighbours k that is still unburned; ROS_k comes from the sender's own FBP head, flank and
  back rates and the fire ellipse (`directional_ros`), at the period's weather row.
- A burning cell sends only while its own head ROS > 0.1 m/min and head fire intensity > 0.1 kW/m at
  the period's weather; the first period it fails, it burns out for good.
- When the progress reaches the neighbour's centre (one cell size for edge neighbours, sqrt(2) cell
  sizes for diagonal ones) the sender messages the neighbour, and again every period until the
  neighbour ignites; a messaged unburned cell ignites if its own head ROS > 0.1 m/min at the period's
  weather. A fire front thus moves at most one cell per period, and cells ignited in a period start
  sending in the next. Ignition cells ignite without thresholds.
- A burning cell with no unburned neighbour left burns out.
- Period p (0-based) uses weather row max(0, ceil(p L / M) - 1) for fire period L and weather period
  M (60 min): with L = M, row max(0, p - 1); an N-row weather file covers N periods, as in Cell2Fire.

Cell states: `UNBURNED`, `BURNING` (with a head fire intensity, kW/m), `BURNED` (burned out),
`QUENCHED` (put out by drones; does not reignite), `NONFUEL`.

All arrays carry a batch axis first: one `FireState` holds B simulations of one landscape.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from pyroswarm.errors import InputError
from pyroswarm.fire.fbp import FBPSettings, fbp_rates
from pyroswarm.fire.landscape import Landscape
from pyroswarm.fire.weather import Weather

UNBURNED, BURNING, BURNED, QUENCHED, NONFUEL = 0, 1, 2, 3, 4

# Neighbour k: (row offset, col offset); rows grow southward. Azimuths clockwise from north.
NEIGHBOURS = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
NEIGHBOUR_AZIMUTH_DEG = np.array([0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0])
NEIGHBOUR_DISTANCE = np.array([1.0, np.sqrt(2.0)] * 4)  # in cell sizes


@dataclass(frozen=True)
class EngineSettings:
    """Engine options. Defaults are Cell2Fire's defaults.

    period_minutes :: fire period length
    ros_threshold_m_min :: a messaged cell ignites only if its head ROS >= this
    hfi_threshold_kw_m :: ... and its head fire intensity >= this
    ros_cv :: Cell2Fire's ROS-CV: each simulation draws Z ~ N(0, 1) once from its seed and multiplies
              every rate by (1 + ros_cv |Z|) (0: deterministic)
    moisture :: fuel moisture of an sb40 landscape (`pyroswarm.fire.sb40.FuelMoisture`; None: Scott
                and Burgan's scenario D2L2); FBP landscapes take theirs from the weather's FFMC and BUI
    """

    period_minutes: float = 60.0
    ros_threshold_m_min: float = 0.1
    hfi_threshold_kw_m: float = 0.1
    ros_cv: float = 0.0
    fbp: FBPSettings = field(default_factory=FBPSettings)
    moisture: object | None = None

    def __post_init__(self):
        if not self.period_minutes > 0:
            raise InputError(f"engine: period_minutes must be positive, got {self.period_minutes}")
        if self.ros_cv < 0:
            raise InputError(f"engine: ros_cv must be >= 0, got {self.ros_cv}")


def fit_fire_ellipse(hros: np.ndarray, fros: np.ndarray, bros: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Semi-axes (along the head axis, across it) of Cell2Fire's fire ellipse, m/min. Arrays [item].

    Cell2Fire does not take the ellipse with semi-axes (HROS + BROS) / 2 and FROS as such: it fits an
    ellipse by direct least squares (Halir & Flusser 1998, "Numerically stable direct least squares
    fitting of ellipses", the stable form of Fitzgibbon et al. 1999) through six points in the head
    axis frame with the back tip at the origin: (0, 0), (B, +-L^2/A0), (A0, +-L), (F + B, 0), where
    F, L, B are head, flank, back ROS and A0 = (F + B) / 2. The fit is exact only when L^2 = F B, so
    it is reproduced here rather than replaced by the closed form.

    The points are symmetric about the head axis, so the fitted conic has no xy and no y term:
    A x^2 + C y^2 + D x + E = 0 under Fitzgibbon's constraint 4 A C = 1. Halir and Flusser's
    reduction then leaves a 2x2 eigenproblem, solved here in closed form for all items at once
    (no library fits many ellipses vectorized); tests check it against the general 6-parameter fit.
    """
    f = np.asarray(hros, dtype=np.float64)
    fl = np.asarray(fros, dtype=np.float64)
    b = np.asarray(bros, dtype=np.float64)
    semi_x = np.zeros(f.shape)
    semi_y = np.zeros(f.shape)
    ok = (f > 0) & (fl > 0) & (b >= 0)
    if not ok.any():
        return semi_x, semi_y
    f, fl, b = f[ok], fl[ok], b[ok]
    a0 = (f + b) / 2.0
    # the six points; the y-sign does not matter in any sum below (only y^2 enters)
    xs = (np.zeros_like(f), b, b, a0, a0, f + b)
    y2s = (np.zeros_like(f), (fl * fl / a0) ** 2, (fl * fl / a0) ** 2, fl * fl, fl * fl, np.zeros_like(f))
    sx4 = sum(x**4 for x in xs)
    sx2y2 = sum(x * x * y2 for x, y2 in zip(xs, y2s, strict=True))
    sy4 = sum(y2 * y2 for y2 in y2s)
    sx3 = sum(x**3 for x in xs)
    sx2 = sum(x * x for x in xs)
    sy2x = sum(y2 * x for x, y2 in zip(xs, y2s, strict=True))
    sy2 = sum(y2s)
    sx = sum(xs)
    # scatter blocks: S1 = [x^2 y^2]'[x^2 y^2], S2 = [x^2 y^2]'[x 1], S3 = [x 1]'[x 1] (6 points)
    det3 = sx2 * 6.0 - sx * sx
    i00, i01, i11 = 6.0 / det3, -sx / det3, sx2 / det3  # S3^-1
    # T = -S3^-1 S2^T, rows (D, E) by columns (A, C)
    t00 = -(i00 * sx3 + i01 * sx2)
    t01 = -(i00 * sy2x + i01 * sy2)
    t10 = -(i01 * sx3 + i11 * sx2)
    t11 = -(i01 * sy2x + i11 * sy2)
    m00 = sx4 + sx3 * t00 + sx2 * t10
    m01 = sx2y2 + sx3 * t01 + sx2 * t11
    m10 = sx2y2 + sy2x * t00 + sy2 * t10
    m11 = sy4 + sy2x * t01 + sy2 * t11
    # C1^-1 M with C1 = [[0, 2], [2, 0]]
    n00, n01, n10, n11 = m10 / 2.0, m11 / 2.0, m00 / 2.0, m01 / 2.0
    half_tr = (n00 + n11) / 2.0
    disc = np.sqrt(np.maximum(half_tr * half_tr - (n00 * n11 - n01 * n10), 0.0))
    ca = np.zeros_like(f)
    cc = np.zeros_like(f)
    for lam in (half_tr + disc, half_tr - disc):
        va, vc = n01, lam - n00
        flat = np.abs(va) + np.abs(vc) == 0
        va, vc = np.where(flat, lam - n11, va), np.where(flat, n10, vc)
        pick = va * vc > 0  # the eigenvector that is an ellipse (4 A C > 0)
        ca, cc = np.where(pick, va, ca), np.where(pick, vc, cc)
    cd = t00 * ca + t01 * cc
    ce = t10 * ca + t11 * cc
    with np.errstate(divide="ignore", invalid="ignore"):
        g = cd * cd / (4.0 * ca) - ce
        semi_x[ok] = np.sqrt(g / ca)
        semi_y[ok] = np.sqrt(g / cc)
    return semi_x, semi_y


def directional_ros(
    hros: np.ndarray, fros: np.ndarray, bros: np.ndarray, raz_deg: np.ndarray, azimuth_deg: np.ndarray
) -> np.ndarray:
    """ROS (m/min) from the ignition point toward each azimuth: Cell2Fire's elliptical spread.

    With the fitted semi-axes a (head axis) and b (`fit_fire_ellipse`), e = sqrt(a^2 - b^2) / a and,
    in polar form around a focus, r(theta) = a (1 - e^2) / (1 - e cos theta), theta from the head
    direction `raz_deg` (azimuth the head spreads toward). As in Cell2Fire, an undefined rate (b > a)
    becomes 1e-4 m/min.

    Inputs are arrays [item]; azimuth_deg [k]; returns [item, k].
    """
    a, b = fit_fire_ellipse(hros, fros, bros)
    a, b = a[:, None], b[:, None]
    theta = np.radians(np.asarray(azimuth_deg)[None, :] - np.asarray(raz_deg)[:, None])
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.sqrt(a * a - b * b) / a
        r = a * (1.0 - e * e) / (1.0 - e * np.cos(theta))
    r = np.where(np.isnan(r), 1e-4, r)
    return np.where(a > 0, r, 0.0)


@dataclass(eq=False)
class FireState:
    """B simulations of one landscape at a period boundary.

    status :: uint8 [B, rows + 2, cols + 2], padded by one NONFUEL ring (use the accessors)
    progress :: float32 [B, rows + 2, cols + 2, 8], metres travelled toward each neighbour
    period :: fire periods done since ignition
    hfi :: float32 like status: head fire intensity (kW/m) of burning cells at the last period's weather
    ignited_at :: int16 like status: period in which each cell ignited (0 = ignition), -1 if never
    """

    status: np.ndarray
    progress: np.ndarray
    weather: list[Weather]
    noise: np.ndarray | None
    hfi: np.ndarray
    ignited_at: np.ndarray
    period: int = 0
    # (r0, r1, c0, c1), padded coordinates: every burning cell of the batch lies in rows r0..r1-1 and
    # columns c0..c1-1 (it only grows; None: unknown, scan the grid). `step` scans this box, not the
    # grid: on a 500x500 landscape the scan was half of the value of the future's engine time.
    box: tuple[int, int, int, int] | None = None

    def take(self, index: Sequence[int] | np.ndarray) -> FireState:
        """A new state holding copies of simulations `index` (repeats allowed), e.g. to try several
        quench plans on one fire."""
        idx = np.asarray(index, dtype=np.int64)
        return FireState(
            status=self.status[idx].copy(),
            progress=self.progress[idx].copy(),
            weather=[self.weather[i] for i in idx],
            noise=None if self.noise is None else self.noise[idx].copy(),
            hfi=self.hfi[idx].copy(),
            ignited_at=self.ignited_at[idx].copy(),
            period=self.period,
            box=self.box,
        )

    @staticmethod
    def stack(states: Sequence[FireState]) -> FireState:
        """One state holding copies of the simulations of `states` in order (all at the same period, all
        with ROS noise or none), so that one `step` advances them together; `take` splits it again.
        Its box holds every member's box."""
        if len({s.period for s in states}) != 1 or len({s.noise is None for s in states}) != 1:
            raise ValueError("FireState.stack: the states must be at one period, with noise in all or none")
        boxes = [s.box for s in states]
        box = (
            None
            if any(b is None for b in boxes)
            else (
                min(b[0] for b in boxes),
                max(b[1] for b in boxes),
                min(b[2] for b in boxes),
                max(b[3] for b in boxes),
            )
        )
        return FireState(
            status=np.concatenate([s.status for s in states]),
            progress=np.concatenate([s.progress for s in states]),
            weather=[w for s in states for w in s.weather],
            noise=None if states[0].noise is None else np.concatenate([s.noise for s in states]),
            hfi=np.concatenate([s.hfi for s in states]),
            ignited_at=np.concatenate([s.ignited_at for s in states]),
            period=states[0].period,
            box=box,
        )

    def age_hours(self, period_minutes: float = 60.0) -> np.ndarray:
        """float [B, rows, cols]: hours since each burning cell ignited (0 elsewhere)."""
        age = (self.period - self.ignited_at[:, 1:-1, 1:-1]) * (period_minutes / 60.0)
        return np.where(self.burning(), age, 0.0)

    @property
    def batch(self) -> int:
        return self.status.shape[0]

    def cells(self) -> np.ndarray:
        """uint8 [B, rows, cols]: cell states (UNBURNED, BURNING, BURNED, QUENCHED, NONFUEL)."""
        return self.status[:, 1:-1, 1:-1]

    def burning(self) -> np.ndarray:
        """bool [B, rows, cols]."""
        return self.cells() == BURNING

    def burned_or_burning(self) -> np.ndarray:
        """bool [B, rows, cols]: Cell2Fire's ForestGrid value 1 (burning, burned out or quenched)."""
        return burned_mask(self.cells())

    def intensity(self) -> np.ndarray:
        """float [B, rows, cols]: head fire intensity (kW/m) of burning cells at the last period's
        weather, 0 elsewhere."""
        return np.where(self.burning(), self.hfi[:, 1:-1, 1:-1], 0.0)

    def ever_ignited(self) -> np.ndarray:
        """bool [B, rows, cols]: cells that ever ignited (burning, burned out or quenched)."""
        return self.ignited_at[:, 1:-1, 1:-1] >= 0

    def inner_box(self) -> tuple[slice, slice]:
        """Rows and columns (of the unpadded grid) that hold every cell that ever burned: the box."""
        if self.box is None:
            return slice(None), slice(None)
        r0, r1, c0, c1 = self.box
        h, w = self.status.shape[1] - 2, self.status.shape[2] - 2
        return slice(max(r0 - 1, 0), min(r1 - 1, h)), slice(max(c0 - 1, 0), min(c1 - 1, w))

    def burned_value(self, value: np.ndarray) -> np.ndarray:
        """float [B]: the value (value [rows * cols]) of the cells each simulation ever ignited."""
        rs, cs = self.inner_box()
        v = np.asarray(value, dtype=np.float64).reshape(self.status.shape[1] - 2, -1)[rs, cs]
        ever = self.ignited_at[:, 1:-1, 1:-1][:, rs, cs] >= 0
        return ever.reshape(self.batch, -1) @ v.reshape(-1)

    def any_burning(self) -> np.ndarray:
        """bool [B]."""
        rs, cs = self.inner_box()
        return (self.cells()[:, rs, cs] == BURNING).reshape(self.batch, -1).any(axis=1)


class FireSimulator:
    """Batched Cell2Fire-style spread on one landscape.

    FBP runs once per (weather row, cell class) and is cached, so many simulations and periods
    share it. `start` ignites, `step` advances one fire period, `quench` puts cells out between
    periods, `run` does a whole simulation and returns the hourly grids.
    """

    def __init__(self, landscape: Landscape, settings: EngineSettings | None = None):
        self.landscape = landscape
        self.settings = settings or EngineSettings()
        cls, _ = landscape.cell_classes()
        self.n_classes = int(cls.max()) + 1
        # padded class map: the ring gets an extra class index with zero rates
        self._class_pad = np.full((landscape.rows + 2, landscape.cols + 2), self.n_classes, dtype=np.int32)
        self._class_pad[1:-1, 1:-1] = cls.reshape(landscape.rows, landscape.cols)
        self._row_index: dict[tuple[float, float, float, float], int] = {}
        self._weather_rows = np.zeros((0, 4))
        m = self.n_classes + 1
        self._rosdir = np.zeros((0, m, 8), dtype=np.float32)
        self._hfi = np.zeros((0, m), dtype=np.float32)
        self._hros = np.zeros((0, m), dtype=np.float32)
        self._known = np.zeros((0, m), dtype=bool)
        self._dist_m = (NEIGHBOUR_DISTANCE * landscape.cell_size_m).astype(np.float32)
        width = landscape.cols + 2
        self._offsets = np.array([dr * width + dc for dr, dc in NEIGHBOURS], dtype=np.int64)

    # -- FBP cache ---------------------------------------------------------------------------
    # Rates live in tables [weather row, cell class]. A pair is computed the first time a burning
    # cell or a messaged cell needs it, many pairs per cffdrs call, so the FBP work follows the fire
    # (a fire that touches five fuel classes costs five classes per weather row, whatever the map).
    def _rows_for(self, weathers: Sequence[Weather], period: int) -> np.ndarray:
        """Table row of each simulation's weather in `period`."""
        pm = self.settings.period_minutes
        keys = [w.rows_tuple(w.row_for_period(period, pm)) for w in weathers]
        missing = list(dict.fromkeys(k for k in keys if k not in self._row_index))
        if missing:
            for k in missing:
                self._row_index[k] = len(self._row_index)
            n = len(missing)
            m = self.n_classes + 1
            self._weather_rows = np.concatenate([self._weather_rows, np.array(missing)])
            self._rosdir = np.concatenate([self._rosdir, np.zeros((n, m, 8), dtype=np.float32)])
            self._hfi = np.concatenate([self._hfi, np.zeros((n, m), dtype=np.float32)])
            self._hros = np.concatenate([self._hros, np.zeros((n, m), dtype=np.float32)])
            known = np.zeros((n, m), dtype=bool)
            known[:, -1] = True  # the padding ring's class: zero rates
            self._known = np.concatenate([self._known, known])
        return np.array([self._row_index[k] for k in keys], dtype=np.int64)

    def _ensure(self, rows: np.ndarray, classes: np.ndarray) -> None:
        """Compute FBP for the (table row, class) pairs not yet known, in one cffdrs call."""
        need = ~self._known[rows, classes]
        if not need.any():
            return
        m = self.n_classes + 1
        pairs = np.unique(rows[need] * m + classes[need])
        ur, uc = np.divmod(pairs, m)
        lsc = self.landscape
        _, rep = lsc.cell_classes()
        cell = rep[uc]
        w = self._weather_rows[ur]
        if lsc.fuel_system == "sb40":
            from pyroswarm.fire.sb40 import DEFAULT_MOISTURE, parse_moisture, rothermel_rates

            m = parse_moisture(self.settings.moisture if self.settings.moisture is not None else DEFAULT_MOISTURE)
            canopy = None
            if lsc.canopy and all(k in lsc.canopy for k in ("cc", "ch", "cbh", "cbd")):  # crown fire needs all four
                canopy = {k: lsc.canopy[k][cell] for k in ("cc", "ch", "cbh", "cbd")}
            r = rothermel_rates(
                lsc.fuel[cell],
                lsc.slope_pct[cell],
                lsc.aspect_deg[cell],
                w[:, 0],
                w[:, 1],
                m,
                canopy=canopy,
                foliar_moisture=self.settings.fbp.fmc_pct / 100.0,
            )
        else:
            r = fbp_rates(
                lsc.fuel[cell],
                lsc.pc_pct[cell],
                lsc.pdf_pct[cell],
                lsc.gfl_kg_m2[cell],
                lsc.curing_pct[cell],
                lsc.slope_pct[cell],
                lsc.aspect_deg[cell],
                w[:, 0],
                w[:, 1],
                w[:, 2],
                w[:, 3],
                self.settings.fbp,
                lat=lsc.lat,
                lon=lsc.lon,
            )
        if lsc.fuel_system == "sb40":  # Behave's own ellipse in closed form (a circle stays a circle)
            from pyroswarm.fire.sb40 import focal_ros

            self._rosdir[ur, uc] = focal_ros(r.hros, r.bros, r.raz_deg, NEIGHBOUR_AZIMUTH_DEG)
        else:
            self._rosdir[ur, uc] = directional_ros(r.hros, r.fros, r.bros, r.raz_deg, NEIGHBOUR_AZIMUTH_DEG)
        self._hros[ur, uc] = r.hros
        self._hfi[ur, uc] = r.hfi
        self._known[ur, uc] = True

    def rates(self, weather: Weather, period: int) -> dict[str, np.ndarray]:
        """Per-cell FBP potentials [rows, cols] at the weather of `period`: head ROS (m/min),
        head fire intensity (kW/m) and ROS toward each neighbour [8, rows, cols]."""
        u = int(self._rows_for([weather], period)[0])
        self._ensure(np.full(self.n_classes, u), np.arange(self.n_classes))
        cls = self._class_pad[1:-1, 1:-1]
        return {
            "hros": self._hros[u][cls],
            "hfi": self._hfi[u][cls],
            "ros_dir": np.moveaxis(self._rosdir[u][cls], -1, 0),
        }

    # -- simulation --------------------------------------------------------------------------
    def start(
        self,
        ignitions: Sequence[int | Sequence[int]],
        weather: Weather | Sequence[Weather],
        seeds: Sequence[int] | int | None = None,
    ) -> FireState:
        """Ignite B simulations. ignitions[b]: a 1-based cell id or a list of them.

        weather: one Weather for all, or one per simulation. seeds: one per simulation (or one base
        seed, simulation b gets seed + b); they drive the ROS noise only.
        """
        lsc = self.landscape
        b = len(ignitions)
        if b == 0:
            raise InputError("simulate: no ignitions given")
        weathers = [weather] * b if isinstance(weather, Weather) else list(weather)
        if len(weathers) != b:
            raise InputError(f"simulate: {b} ignitions but {len(weathers)} weather series")
        status = np.full((b, lsc.rows + 2, lsc.cols + 2), NONFUEL, dtype=np.uint8)
        inner = status[:, 1:-1, 1:-1]
        inner[:] = np.where(lsc.burnable.reshape(lsc.rows, lsc.cols), UNBURNED, NONFUEL)
        u0 = self._rows_for(weathers, 0)
        ign_b, ign_i = [], []
        for k, ign in enumerate(ignitions):
            for cid in [ign] if np.isscalar(ign) else list(ign):
                idx = lsc.check_ignition(int(cid))
                ign_b.append(k)
                ign_i.append((idx // lsc.cols + 1) * (lsc.cols + 2) + idx % lsc.cols + 1)  # padded flat index
        ign_b, ign_i = np.array(ign_b), np.array(ign_i)
        cls = self._class_pad.reshape(-1)[ign_i]
        self._ensure(u0[ign_b], cls)
        status.reshape(b, -1)[ign_b, ign_i] = BURNING
        hfi = np.zeros(status.shape, dtype=np.float32)
        hfi.reshape(b, -1)[ign_b, ign_i] = self._hfi[u0[ign_b], cls]
        ignited = np.full(status.shape, -1, dtype=np.int16)
        ignited.reshape(b, -1)[ign_b, ign_i] = 0
        noise = None
        if self.settings.ros_cv > 0:
            if seeds is None:
                raise InputError("simulate: ros_cv > 0 needs seeds")
            seed_list = [seeds + k for k in range(b)] if np.isscalar(seeds) else list(seeds)
            z = np.abs([np.random.default_rng(int(s)).standard_normal() for s in seed_list])
            noise = (1.0 + self.settings.ros_cv * z).astype(np.float32)
        progress = np.zeros((b, lsc.rows + 2, lsc.cols + 2, 8), dtype=np.float32)
        w = lsc.cols + 2
        box = (int(ign_i.min() // w), int(ign_i.max() // w) + 1, int((ign_i % w).min()), int((ign_i % w).max()) + 1)
        return FireState(
            status=status, progress=progress, weather=weathers, noise=noise, hfi=hfi, ignited_at=ignited, box=box
        )

    def step(self, state: FireState) -> None:
        """Advance every simulation of `state` by one fire period (in place).

        Sparse over the burning cells of the whole batch: the work grows with the fire front, not
        with the grid, so a small fire on a 1000x1000 landscape costs about what it costs on 40x40.
        """
        u = self._rows_for(state.weather, state.period)
        state.period += 1
        st = state.status.reshape(state.batch, -1)  # views of the padded arrays
        prog = state.progress.reshape(state.batch, -1, 8)
        if state.box is None:
            sb, sc = np.nonzero(st == BURNING)
        else:  # the same cells in the same order (batch, then flat index), from the box only
            r0, r1, c0, c1 = state.box
            w = state.status.shape[2]
            sb, rr, cc = np.nonzero(state.status[:, r0:r1, c0:c1] == BURNING)
            sc = (rr + r0) * w + (cc + c0)
        if sb.size == 0:
            return
        cls_flat = self._class_pad.reshape(-1)
        ub, cb = u[sb], cls_flat[sc]
        tgt = sc[:, None] + self._offsets[None, :]  # [n, 8] flat padded index of each neighbour
        # one cffdrs call per period: the senders' rates and their neighbours' (for ignition)
        self._ensure(np.concatenate([ub, np.repeat(ub, 8)]), np.concatenate([cb, cls_flat[tgt].reshape(-1)]))
        hros = self._hros[ub, cb]
        rd = self._rosdir[ub, cb]  # [n, 8]
        if state.noise is not None:
            hros = hros * state.noise[sb]
            rd = rd * state.noise[sb, None]
        # a burning cell that fails the send thresholds burns out for good (Cell2Fire)
        sends = (hros > self.settings.ros_threshold_m_min) & (self._hfi[ub, cb] > self.settings.hfi_threshold_kw_m)
        st[sb[~sends], sc[~sends]] = BURNED
        sb, sc, rd, tgt = sb[sends], sc[sends], rd[sends], tgt[sends]
        open_ = st[sb[:, None], tgt] == UNBURNED
        p = prog[sb, sc] + np.where(open_, rd * np.float32(self.settings.period_minutes), np.float32(0))
        prog[sb, sc] = p
        hit = open_ & (p >= self._dist_m[None, :])
        hb = np.broadcast_to(sb[:, None], hit.shape)[hit]
        ht = tgt[hit]
        uh, ch = u[hb], cls_flat[ht]
        ok = self._hros[uh, ch] > self.settings.ros_threshold_m_min
        st[hb[ok], ht[ok]] = BURNING
        state.ignited_at.reshape(state.batch, -1)[hb[ok], ht[ok]] = state.period
        if state.box is not None and ok.any():
            w = state.status.shape[2]
            r, c = ht[ok] // w, ht[ok] % w
            r0, r1, c0, c1 = state.box
            state.box = (
                min(r0, int(r.min())),
                max(r1, int(r.max()) + 1),
                min(c0, int(c.min())),
                max(c1, int(c.max()) + 1),
            )
        # burn-out: no unburned neighbour left
        done = ~(st[sb[:, None], tgt] == UNBURNED).any(axis=1)
        st[sb[done], sc[done]] = BURNED
        hf = state.hfi.reshape(state.batch, -1)
        keep = ~done
        hf[sb[keep], sc[keep]] = self._hfi[u[sb[keep]], cls_flat[sc[keep]]]
        nb, nc = hb[ok], ht[ok]
        hf[nb, nc] = self._hfi[u[nb], cls_flat[nc]]

    def quench(self, state: FireState, cells: np.ndarray) -> int:
        """Put out the burning cells where `cells` (bool [B, rows, cols]) is true. Returns how many."""
        cells = np.asarray(cells, dtype=bool)
        inner = state.status[:, 1:-1, 1:-1]
        if cells.shape != inner.shape:
            raise InputError(f"quench: mask must have shape {inner.shape}, got {cells.shape}")
        hit = cells & (inner == BURNING)
        inner[hit] = QUENCHED
        return int(hit.sum())

    def run_states(
        self,
        ignitions: Sequence[int | Sequence[int]],
        weather: Weather | Sequence[Weather],
        hours: int,
        seeds: Sequence[int] | int | None = None,
        on_period: Callable[[int], None] | None = None,
    ) -> np.ndarray:
        """Simulate `hours` fire periods; returns the cell states uint8 [B, hours + 1, rows, cols]
        (frame 0 = ignition). `on_period(t)` is called after each period (for progress bars)."""
        if hours < 0:
            raise InputError(f"simulate: hours must be >= 0, got {hours}")
        state = self.start(ignitions, weather, seeds)
        for w in state.weather:  # fail before simulating, not halfway
            if hours > 0:
                w.row_for_period(hours - 1, self.settings.period_minutes)
        frames = np.empty((state.batch, hours + 1, self.landscape.rows, self.landscape.cols), dtype=np.uint8)
        frames[:, 0] = state.cells()
        for t in range(1, hours + 1):
            self.step(state)
            frames[:, t] = state.cells()
            if on_period is not None:
                on_period(t)
        return frames

    def run(
        self,
        ignitions: Sequence[int | Sequence[int]],
        weather: Weather | Sequence[Weather],
        hours: int,
        seeds: Sequence[int] | int | None = None,
    ) -> np.ndarray:
        """Like `run_states`, but bool [B, hours + 1, rows, cols]: True where burning or burned
        (Cell2Fire's ForestGrid convention)."""
        return burned_mask(self.run_states(ignitions, weather, hours, seeds))


MAX_DROPS = 2**20  # drops one cell may need: past any fleet, far inside int32


def drops_needed(hfi_kw_m: np.ndarray, kw_per_drop: float) -> np.ndarray:
    """ceil(g): the drops (int32) a burning cell of head fire intensity hfi_kw_m (kW/m) needs in one
    slot to go out, at least 1 and at most MAX_DROPS, each drop handling kw_per_drop kW/m.
    `FireSimulator.quench` puts out a cell that got them; fewer do nothing (whole-cell quenching).
    The cap keeps a tiny kw_per_drop or a huge intensity from wrapping the count to a negative one
    (which any drop, or none, would meet); a cell at the cap is out of reach of any fleet."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        need = np.ceil(np.asarray(hfi_kw_m, dtype=np.float64) / kw_per_drop)
    need = np.nan_to_num(need, nan=MAX_DROPS, posinf=MAX_DROPS, neginf=1)
    return np.clip(need, 1, MAX_DROPS).astype(np.int32)


def burned_mask(states: np.ndarray) -> np.ndarray:
    """Cell2Fire's ForestGrid value: True for burning, burned out or quenched cells."""
    return (states == BURNING) | (states == BURNED) | (states == QUENCHED)
