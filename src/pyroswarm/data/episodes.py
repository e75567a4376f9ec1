"""Training episodes from the engine: environments, hourly sequences M0..M8, quenched pairs.

Following the paper: each environment is a landscape with a weather series; fires start at random
burnable cells and the engine records the hourly maps M0..M8; consecutive maps make pairs
(Map_t, Map_t+1). For Convex-NN-SQ, at Map_t random drones quench: a random subset of the burning
cells is put out, and the engine spreads the rest one period: (Map_t, q_t) -> Map_t+1. By default
quenching is whole-cell (q_i in {0, 1}), as the planner decides it: the engine puts a cell out only
when it gets all ceil(g_i) drops (g_i = intensity / kW-per-drop), so partial drops do nothing. With
`quench = "partial"` each chosen cell gets a random number of drops, q_i = drops / ceil(g_i), and only
cells with q_i = 1 are put out (the earlier data, kept to compare).

Besides the bundled instances, `real` names Cell2Fire instance folders (real landscapes, often
hundreds of cells a side): each environment on one is a `window` x `window` crop centred on a random
burnable cell, under the folder's Weather.csv, so a pair costs what a bundled one does.

The target at t+1 is 1 for a burning or burned-out cell and 0 otherwise; a quenched cell is 0 (it was
saved). Its value-weighted sum is the burn cost C_t+1.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from functools import lru_cache

import numpy as np

from pyroswarm.data.features import landscape_channels, state_channels, target, weather_channels
from pyroswarm.errors import InputError
from pyroswarm.fire.engine import EngineSettings, FireSimulator, FireState, drops_needed
from pyroswarm.fire.generate import generate_patchy
from pyroswarm.fire.landscape import BUNDLED, Landscape, load_instance
from pyroswarm.fire.weather import Weather, constant_weather, read_weather

HOURS = 8  # M0..M8
QUENCH_MODES = ("whole", "partial")
WEATHER_FILES = {"Sub20x20": range(1, 130), "Sub40x40": range(0, 360), "400cellsC1": range(0, 360)}


@dataclass(frozen=True)
class EnvSpec:
    """One environment. landscape: a bundled instance name, an instance folder (a crop of rows x cols
    cells from row0, col0; rows = 0: the whole grid) or 'patchy'; weather: a file relative to the
    instance, or None for constant weather (ws, wd, ffmc, bui)."""

    index: int
    landscape: str
    weather: str | None
    ws_kmh: float = 0.0
    wd_deg: float = 0.0
    ffmc: float = 90.0
    bui: float = 60.0
    rows: int = 0
    cols: int = 0
    fuel_types: tuple[str, ...] = ()
    nonfuel_fraction: float = 0.0
    relief_m: float = 0.0
    seed: int = 0
    row0: int = 0
    col0: int = 0
    fuel_system: str = "fbp"
    moisture: str | None = None  # sb40: a Scott & Burgan moisture scenario (None: the engine's)


@dataclass(frozen=True)
class DataSettings:
    """How a dataset is made.

    environments :: number of environments (the paper: 75)
    fires :: fires (random ignitions) per environment
    quench_variants :: quenched copies of each pair (0: Convex-NN-S data only)
    kw_per_drop :: head fire intensity one drop puts out (drops needed = ceil(hfi / this))
    mix :: fraction of environments on bundled instances; the rest are synthetic landscapes
    quench :: "whole" (a quenched cell gets q = 1: the planner's whole-cell rule) or "partial"
      (q = drops / ceil(g) for a random number of drops)
    real :: Cell2Fire instance folders drawn beside `instances` (the share `mix` covers both)
    window :: side of the crop of a `real` landscape, cells (0: the whole grid)
    fuel_system :: "fbp" (the shipped data) or "sb40": every environment a synthetic Scott & Burgan
      landscape under a drawn moisture scenario and constant wind
    history :: chance that a fire has a few of its burning cells put out for good after each hour
      (`history_quench`), so that later pairs start from states holding quenched cells, as a
      mission's slots do (0: never, the shipped data)
    """

    environments: int = 75
    fires: int = 8
    quench_variants: int = 2
    kw_per_drop: float = 4000.0
    mix: float = 0.5
    instances: tuple[str, ...] = BUNDLED
    quench: str = "whole"
    real: tuple[str, ...] = ()
    window: int = 80
    history: float = 0.0
    fuel_system: str = "fbp"

    def __post_init__(self):
        if self.quench not in QUENCH_MODES:
            raise InputError(f"dataset: quench must be one of {', '.join(QUENCH_MODES)}, got {self.quench!r}")
        if self.environments < 1 or self.fires < 1 or self.quench_variants < 0:
            raise InputError(
                f"dataset: environments and fires must be >= 1 and quench_variants >= 0, got "
                f"{self.environments}, {self.fires}, {self.quench_variants}"
            )
        if self.kw_per_drop <= 0:
            raise InputError(f"dataset: kw_per_drop must be positive, got {self.kw_per_drop}")
        for name in self.instances:
            if name not in BUNDLED:
                raise InputError(f"dataset: unknown instance {name!r} (bundled: {', '.join(BUNDLED)})")
        if self.window < 0:
            raise InputError(f"dataset: window must be >= 0, got {self.window}")
        if not 0.0 <= self.history <= 1.0:
            raise InputError(f"dataset: history must be in [0, 1], got {self.history}")
        if self.fuel_system not in ("fbp", "sb40"):
            raise InputError(f"dataset: fuel_system must be fbp or sb40, got {self.fuel_system!r}")


@lru_cache(maxsize=8)
def _real_landscape(folder: str) -> Landscape:
    """A real instance folder, read once per process (a large one takes most of a second)."""
    return load_instance(folder)


def crop(lsc: Landscape, row0: int, col0: int, rows: int, cols: int) -> Landscape:
    """The rows x cols part of `lsc` from (row0, col0), clipped to the grid."""
    r1, c1 = min(lsc.rows, row0 + rows), min(lsc.cols, col0 + cols)

    def part(a):
        return np.ascontiguousarray(a.reshape(lsc.rows, lsc.cols)[row0:r1, col0:c1]).reshape(-1)

    return replace(
        lsc,
        name=f"{lsc.name}[{row0}:{r1},{col0}:{c1}]",
        rows=r1 - row0,
        cols=c1 - col0,
        fuel=part(lsc.fuel),
        pc_pct=part(lsc.pc_pct),
        pdf_pct=part(lsc.pdf_pct),
        gfl_kg_m2=part(lsc.gfl_kg_m2),
        curing_pct=part(lsc.curing_pct),
        slope_pct=part(lsc.slope_pct),
        aspect_deg=part(lsc.aspect_deg),
        elev_m=part(lsc.elev_m),
        value=part(lsc.value),
        nodata=None if lsc.nodata is None else part(lsc.nodata),
        xll=lsc.xll + col0 * lsc.cell_size_m,
        yll=lsc.yll + (lsc.rows - r1) * lsc.cell_size_m,
        _classes={},
    )


def _real_spec(e: int, folder: str, window: int, seed: int, rng: np.random.Generator) -> EnvSpec:
    lsc = _real_landscape(folder)
    weathers = sorted(p.name for p in (lsc.folder / "Weathers").glob("Weather*.csv")) if lsc.folder else []
    w = f"Weathers/{weathers[int(rng.integers(len(weathers)))]}" if weathers else "Weather.csv"
    if window <= 0 or window >= max(lsc.rows, lsc.cols):
        return EnvSpec(e, folder, w, seed=seed)
    r, c = divmod(int(rng.choice(np.flatnonzero(lsc.burnable))), lsc.cols)
    r0 = min(max(0, r - window // 2), max(0, lsc.rows - window))
    c0 = min(max(0, c - window // 2), max(0, lsc.cols - window))
    return EnvSpec(e, folder, w, rows=window, cols=window, seed=seed, row0=r0, col0=c0)


def environment_specs(settings: DataSettings, seed: int) -> list[EnvSpec]:
    """The seeded list of environments: bundled instances with their weather files, and synthetic
    patchy landscapes under constant winds of several speeds and directions."""
    rng = np.random.default_rng(seed)
    specs = []
    seeds = np.random.SeedSequence(seed).generate_state(settings.environments)
    for e in range(settings.environments):
        s = int(seeds[e])
        if settings.fuel_system == "sb40":
            specs.append(_sb40_spec(e, s, rng))
            continue
        pool = settings.instances + settings.real
        if rng.random() < settings.mix and pool:
            name = pool[int(rng.integers(len(pool)))]
            if name not in BUNDLED:
                specs.append(_real_spec(e, name, settings.window, s, rng))
                continue
            files = WEATHER_FILES[name]
            w = f"Weathers/Weather{int(rng.choice(np.asarray(files)))}.csv"
            specs.append(EnvSpec(e, name, w, seed=s))
        else:
            size = int(rng.choice([20, 30, 40]))
            fuels = tuple(
                rng.choice(
                    ["C-1", "C-2", "C-3", "C-4", "C-6", "D-1", "M-1 (50 PC)", "O-1a", "O-1b", "S-1"],
                    size=int(rng.integers(1, 4)),
                    replace=False,
                ).tolist()
            )
            specs.append(
                EnvSpec(
                    e,
                    "patchy",
                    None,
                    ws_kmh=float(rng.choice([0, 5, 10, 20, 30, 40])),
                    wd_deg=float(rng.integers(0, 8) * 45),
                    ffmc=float(rng.uniform(85, 94)),
                    bui=float(rng.uniform(30, 120)),
                    rows=size,
                    cols=size,
                    fuel_types=fuels,
                    nonfuel_fraction=float(rng.uniform(0, 0.25)),
                    relief_m=float(rng.choice([0.0, 0.0, 30.0, 80.0])),
                    seed=s,
                )
            )
    return specs


# a spread of Scott & Burgan models across the six groups, for synthetic sb40 environments
SB40_DATA_TYPES = (
    "GR1",
    "GR2",
    "GR4",
    "GR7",
    "GS1",
    "GS2",
    "SH2",
    "SH5",
    "SH7",
    "TU1",
    "TU2",
    "TU5",
    "TL2",
    "TL3",
    "TL8",
    "SB1",
    "SB2",
)


def _sb40_spec(e: int, seed: int, rng: np.random.Generator) -> EnvSpec:
    """A synthetic Scott & Burgan environment: 1-3 models, a drawn moisture scenario, constant wind."""
    size = int(rng.choice([20, 30, 40]))
    fuels = tuple(rng.choice(SB40_DATA_TYPES, size=int(rng.integers(1, 4)), replace=False).tolist())
    moisture = f"D{int(rng.integers(1, 5))}L{int(rng.integers(1, 5))}"
    wind = {"ws_kmh": float(rng.choice([0, 5, 10, 20, 30])), "wd_deg": float(rng.integers(0, 8) * 45)}
    ground = {"nonfuel_fraction": float(rng.uniform(0, 0.25)), "relief_m": float(rng.choice([0.0, 0.0, 30.0, 80.0]))}
    return EnvSpec(
        e,
        "patchy",
        None,
        rows=size,
        cols=size,
        fuel_types=fuels,
        seed=seed,
        fuel_system="sb40",
        moisture=moisture,
        **wind,
        **ground,
    )


def build_environment(spec: EnvSpec) -> tuple[Landscape, Weather]:
    if spec.landscape == "patchy":
        lsc = generate_patchy(
            spec.rows,
            spec.cols,
            np.random.default_rng(spec.seed),
            fuel_types=spec.fuel_types,
            nonfuel_fraction=spec.nonfuel_fraction,
            relief_m=spec.relief_m,
            name=f"patchy-{spec.index}",
            fuel_system=spec.fuel_system,
        )
        return lsc, constant_weather(spec.ws_kmh, spec.wd_deg, spec.ffmc, spec.bui)
    if spec.landscape in BUNDLED:
        lsc = load_instance(spec.landscape)
        return lsc, read_weather(lsc.resolve(spec.weather))
    full = _real_landscape(spec.landscape)
    weather = read_weather(full.resolve(spec.weather))
    if spec.rows:
        return crop(full, spec.row0, spec.col0, spec.rows, spec.cols), weather
    return full, weather


def random_quench(state: FireState, kw_per_drop: float, rng: np.random.Generator, whole: bool = False) -> np.ndarray:
    """float32 [B, rows, cols] quench fractions q = drops / ceil(g): for each simulation, a random share
    of its burning cells gets a uniform number of drops in 1..ceil(g), or with `whole` all ceil(g)
    (q = 1, the cell is put out)."""
    burning = state.burning()
    need = drops_needed(state.intensity(), kw_per_drop)
    q = np.zeros(burning.shape, dtype=np.float32)
    for b in range(burning.shape[0]):
        cells = np.flatnonzero(burning[b])
        if cells.size == 0:
            continue
        chosen = cells[rng.random(cells.size) < rng.uniform(0.05, 1.0)]
        if whole:
            q[b].reshape(-1)[chosen] = 1.0
            continue
        n = need[b].reshape(-1)[chosen]
        drops = rng.integers(1, n + 1)
        q[b].reshape(-1)[chosen] = drops / n
    return q


def history_quench(state: FireState, chance: float, rng: np.random.Generator, share: float = 0.3) -> np.ndarray:
    """bool [B, rows, cols]: for each simulation, with probability `chance`, a random share in
    [0, `share`) of its burning cells (rounded down), as a fleet puts out part of a front in a slot.
    Rounding down spares fires of a few cells, which one drop would end: the pairs are of fires that
    go on burning with quenched cells in them."""
    burning = state.burning()
    out = np.zeros(burning.shape, dtype=bool)
    for b in np.flatnonzero(rng.random(burning.shape[0]) < chance):
        cells = np.flatnonzero(burning[b])
        k = int(rng.uniform(0.0, share) * cells.size)
        if k:
            out[b].reshape(-1)[rng.choice(cells, size=k, replace=False)] = True
    return out


def generate_environment(spec: EnvSpec, settings: DataSettings, engine: EngineSettings) -> dict[str, np.ndarray]:
    """All pairs of one environment (see the module docstring). Arrays:

    land [8, H, W]; weather [HOURS, 12, H, W] (channels at each period's weather); value [H, W];
    state [n, 4, H, W]; period [n]; q [n, H, W]; y [n, H, W] (target at t+1); y0 [n, H, W] (target at t).
    """
    rng = np.random.default_rng(spec.seed)
    lsc, weather = build_environment(spec)
    weather = replace(weather, hold_last=True)  # files of 7 rows still give M0..M8
    if spec.moisture is not None:
        from pyroswarm.fire.sb40 import parse_moisture

        engine = replace(engine, moisture=parse_moisture(spec.moisture))
    sim = FireSimulator(lsc, engine)
    burnable = np.flatnonzero(lsc.burnable)
    if burnable.size == 0:
        raise InputError(f"environment {spec.index}: landscape has no burnable cell")
    ign = (rng.choice(burnable, size=settings.fires) + 1).tolist()
    state = sim.start(ign, weather)
    out = {
        "land": landscape_channels(lsc),
        "value": lsc.value.reshape(lsc.rows, lsc.cols).astype(np.float32),
        "weather": np.stack([weather_channels(sim, weather, t) for t in range(HOURS)]).astype(np.float16),
    }
    parts: dict[str, list[np.ndarray]] = {"state": [], "period": [], "q": [], "y": [], "y0": []}
    for t in range(HOURS):
        live = np.flatnonzero(state.any_burning())
        if live.size == 0:
            break
        variants = [np.zeros((live.size, lsc.rows, lsc.cols), dtype=np.float32)]
        sub = state.take(live)
        for _ in range(settings.quench_variants):
            variants.append(random_quench(sub, settings.kw_per_drop, rng, whole=settings.quench == "whole"))
        rep = np.tile(np.arange(live.size), len(variants))
        trial = sub.take(rep)
        q = np.concatenate(variants)
        parts["state"].append(state_channels(trial, engine.period_minutes).astype(np.float16))
        parts["y0"].append(target(trial))
        parts["period"].append(np.full(len(rep), t, dtype=np.int8))
        parts["q"].append(q.astype(np.float16))
        sim.quench(trial, q >= 1.0)
        sim.step(trial)
        parts["y"].append(target(trial))
        if settings.history > 0:  # drawn only then, so data without it is the same as before
            sim.quench(state, history_quench(state, settings.history, rng))
        sim.step(state)  # the fires go on to the next hour
    for k, v in parts.items():
        shape = {"state": (0, 4, lsc.rows, lsc.cols), "period": (0,)}.get(k, (0, lsc.rows, lsc.cols))
        out[k] = np.concatenate(v) if v else np.zeros(shape, dtype=np.float16 if k in ("state", "q") else bool)
    out["spec"] = np.array(str(asdict(spec)))
    return out
