"""A seeded random scenario suite: `pyroswarm bench --suite random:N[:SEED]`.

Planners are judged on missions they were not tuned on. `draw_suite(n, seed)` draws n scenario files
from a seed; scenario k depends only on (seed, k), so `random:10:7` is the first ten of `random:50:7`.
What is drawn (uniformly unless said otherwise):

- landscape: one of the bundled Cell2Fire instances (40 %) or a generated patchy landscape of 20x20 to
  100x100 cells (100 m cells; 1-3 fuel types of the training set's ten; 0-20 % non-fuel; flat or with
  relief);
- weather: for a bundled instance, one of its weather files (half the time), else constant weather:
  wind 0-40 km/h from any of 8 directions, FFMC 85-94, BUI 30-120;
- 1-3 ignitions at burnable cells, a detection delay of 1-4 slots of 60 min, ROS noise 0 or 0.2;
- 1-4 bases at safe spots: every cell of the fire at detection (simulated without noise) at least
  the safe distance plus two cells away, and the nearest fire cell within 3 km (so a drone can fly
  several sorties a slot); 4-50 drones split at random over the bases, at least one each;
- burn weight 1-10 (the base and move weights keep their defaults), drop intensity 3,000-10,000 kW/m
  per drop.

A draw whose fire is out by detection, or that leaves no safe spot for a base, is drawn again (from
the same scenario's generator, so the result stays a function of (seed, k)).

Values at risk: `values:N[:SEED]` draws only scenarios with communities, from a generator of its own
(seeded by (SEED, k, VALUES_SUITE)), so its scenario k is not random:'s: every landscape is generated
(as above), fleets have 4-VALUES_MAX_DRONES drones (so that where the fleet flies first decides), and
1-4 communities of 4-16 cells each, every cell worth 10, 20, 50 or 100 ordinary cells, are drawn from
a further stream (SEED, k, VALUES_STREAM). Each grows (`landscape.community_rc`) from a cell the
unfought fire reaches within THREAT_REACH slots of detection, at least 5 cells from the ignitions,
so that every community is at risk; as many as fit are placed (a draw with room for none is drawn
again). `random:` shares that stream: VALUES_SHARE of its generated landscapes get communities drawn
the same way, and only those files differ from the ones random:N:SEED gave before values existed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from pyroswarm.config import toml_text
from pyroswarm.errors import InputError

FUELS = ("C-1", "C-2", "C-3", "C-4", "C-6", "D-1", "M-1 (50 PC)", "O-1a", "O-1b", "S-1")
SUITE_RE = re.compile(r"^(random|values):(\d+)(?::(\d+))?$")
KINDS = ("random", "values")
# values at risk come from a stream of their own, (seed, k, VALUES_STREAM), so that a scenario drawn
# without them is the file random:N:SEED gave before values existed; values:N:SEED's scenarios are drawn
# whole from (seed, k, VALUES_SUITE), apart from random:N:SEED's
VALUES_STREAM = 1
VALUES_SUITE = 2
# the share of random:'s generated landscapes that get communities (values:N:SEED draws valued scenarios only)
VALUES_SHARE = 0.4
COMMUNITY_VALUES = (10.0, 20.0, 50.0, 100.0)
# communities grow from cells the unfought fire reaches within this many slots after detection, so that
# each is at risk during the mission (anywhere on the map, most were never reached and every planner tied)
THREAT_REACH = 6
VALUES_MAX_DRONES = 20
COMMUNITY_TRIES = 40  # candidate centres tried per scenario
SAFE_DISTANCE_M = 300.0
BASE_MAX_DISTANCE_M = 3000.0


@dataclass(frozen=True)
class SuiteScenario:
    name: str
    toml: str


def parse_suite(spec: str, kinds: bool = False) -> tuple:
    """'random:N[:SEED]' or 'values:N[:SEED]' -> (N, SEED), with `kinds` (N, SEED, KIND); SEED defaults
    to 0. KIND 'values' draws only scenarios with values at risk (communities)."""
    m = SUITE_RE.match(spec.strip())
    if not m or int(m.group(2)) < 1:
        raise InputError(f"--suite: expected random:N[:SEED] or values:N[:SEED] with N >= 1, got {spec!r}")
    n, seed = int(m.group(2)), int(m.group(3) or 0)
    return (n, seed, m.group(1)) if kinds else (n, seed)


def _in_path(sim, state, ignitions: list[int], reach: int) -> np.ndarray:
    """Flat cells the fire of `state` (at detection, no noise) ignites within `reach` periods if nothing
    flies, that were not ignited at detection and lie at least COMMUNITY_MIN_DISTANCE cells from every
    ignition: where a community is threatened during the mission."""
    from pyroswarm.fire.generate import COMMUNITY_MIN_DISTANCE

    lsc = sim.landscape
    free = state.take([0])
    before = free.ever_ignited()[0].reshape(-1)
    for _ in range(reach):
        if not free.any_burning()[0]:
            break
        sim.step(free)
    reached = free.ever_ignited()[0].reshape(-1) & ~before
    rr, cc = np.divmod(np.arange(lsc.rows * lsc.cols), lsc.cols)
    for cid in ignitions:
        r, c = lsc.rc(int(cid))
        reached &= (rr - r) ** 2 + (cc - c) ** 2 >= COMMUNITY_MIN_DISTANCE**2
    return np.flatnonzero(reached)


def _communities(rng: np.random.Generator, lsc, ignitions: list[int], land_seed: int, path: np.ndarray) -> dict | None:
    """The landscape keys of 1-4 communities of 4-16 cells, each cell worth one of COMMUNITY_VALUES,
    grown from cells of the fire's free path `path` (`_in_path`), as many as fit there (None if not
    even one fits)."""
    from pyroswarm.fire.generate import place_communities

    count = int(rng.integers(1, 5))
    cells = int(rng.integers(4, 17))
    value = float(rng.choice(COMMUNITY_VALUES))
    centres: list[tuple[int, int]] = []
    for cand in rng.permutation(path)[:COMMUNITY_TRIES]:
        trial = [*centres, (int(cand) // lsc.cols, int(cand) % lsc.cols)]
        try:
            place_communities(lsc, ignitions, len(trial), cells, value, land_seed, centres=trial)
        except InputError:
            continue
        centres = trial
        if len(centres) == count:
            break
    if not centres:
        return None
    return {"community_cells": cells, "community_value": value, "community_rc": [list(c) for c in centres]}


def draw_scenario(seed: int, k: int, kind: str = "random") -> SuiteScenario:
    """Scenario k of suite `seed` of `kind` ('random' or 'values'; see the module docstring)."""
    from pyroswarm.data.episodes import WEATHER_FILES
    from pyroswarm.fire import EngineSettings, FireSimulator, generate_patchy, load_instance
    from pyroswarm.fire.engine import NONFUEL, UNBURNED
    from pyroswarm.fire.landscape import BUNDLED
    from pyroswarm.fire.weather import constant_weather, read_weather

    if kind not in KINDS:
        raise InputError(f"suite kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    valued = kind == "values"
    rng = np.random.default_rng([int(seed), int(k), VALUES_SUITE] if valued else [int(seed), int(k)])
    name = f"{'values' if valued else 'suite'}{seed}-{k:03d}"
    for _ in range(50):
        values: dict[str, dict] = {
            "": {"name": name, "seed": int(rng.integers(0, 2**31 - 1)), "slot_minutes": 60, "horizon_slots": 12}
        }
        if not valued and rng.random() < 0.4:  # values: generated landscapes only (communities)
            inst = str(rng.choice(BUNDLED))
            lsc = load_instance(inst)
            land = {"instance": inst}
            desc = inst
        else:
            size = int(rng.integers(2, 11)) * 10
            fuels = [str(f) for f in rng.choice(FUELS, size=int(rng.integers(1, 4)), replace=False)]
            land = {
                "generator": "patchy",
                "rows": size,
                "cols": size,
                "cell_size_m": 100.0,
                "fuel_types": fuels,
                "nonfuel_fraction": round(float(rng.uniform(0.0, 0.2)), 3),
                "relief_m": float(rng.choice([0.0, 0.0, 30.0, 80.0])),
                "seed": int(rng.integers(0, 2**31 - 1)),
            }
            lsc = generate_patchy(
                size,
                size,
                np.random.default_rng(land["seed"]),
                fuel_types=tuple(fuels),
                nonfuel_fraction=land["nonfuel_fraction"],
                relief_m=land["relief_m"],
                cell_size_m=100.0,
                name=name,
            )
            desc = f"generated {size}x{size} ({', '.join(fuels)})"
        if "instance" in land and rng.random() < 0.5:
            files = np.asarray(WEATHER_FILES[land["instance"]])
            wfile = f"Weathers/Weather{int(rng.choice(files))}.csv"
            weather = {"file": wfile}
            wx = replace(read_weather(lsc.resolve(wfile), label=wfile), hold_last=True)
            desc += f", weather {wfile}"
        else:
            weather = {
                "ws_kmh": round(float(rng.uniform(0.0, 40.0)), 1),
                "wd_deg": float(rng.integers(0, 8) * 45),
                "ffmc": round(float(rng.uniform(85.0, 94.0)), 1),
                "bui": round(float(rng.uniform(30.0, 120.0)), 1),
            }
            wx = constant_weather(weather["ws_kmh"], weather["wd_deg"], weather["ffmc"], weather["bui"])
            desc += f", wind {weather['ws_kmh']:g} km/h from {weather['wd_deg']:g} deg"
        burnable = np.flatnonzero(lsc.burnable)
        if burnable.size == 0:
            continue
        n_ign = int(rng.integers(1, 4))
        ign = sorted(int(c) + 1 for c in rng.choice(burnable, size=min(n_ign, burnable.size), replace=False))
        delay = int(rng.integers(1, 5))
        values[""]["detection_delay_minutes"] = 60 * delay
        sim = FireSimulator(lsc, EngineSettings(period_minutes=60.0))
        state = sim.start([ign], wx)
        for _ in range(delay):
            sim.step(state)
        if not state.any_burning()[0]:
            continue
        cells = state.cells()[0]
        fire = np.argwhere((cells != UNBURNED) & (cells != NONFUEL))  # burning, burned or quenched
        rr, cc = np.mgrid[0 : lsc.rows, 0 : lsc.cols]
        grid = np.stack([rr.reshape(-1), cc.reshape(-1)], axis=1)
        d = np.full(grid.shape[0], np.inf)
        for a in range(0, fire.shape[0], 256):  # chunks keep a 100x100 map's distances small
            f = fire[a : a + 256]
            d = np.minimum(d, np.sqrt(((grid[:, None, :] - f[None, :, :]) ** 2).sum(axis=2)).min(axis=1))
        d *= lsc.cell_size_m
        ok = np.flatnonzero((d >= SAFE_DISTANCE_M + 2 * lsc.cell_size_m) & (d <= BASE_MAX_DISTANCE_M))
        n_bases = int(rng.integers(1, 5))
        if ok.size < n_bases:
            continue
        spots = grid[rng.choice(ok, size=n_bases, replace=False)]
        # values: fleets that cannot put every fire out at once, so that where they fly first decides
        n_drones = int(rng.integers(max(4, n_bases), VALUES_MAX_DRONES + 1 if valued else 51))
        split = np.ones(n_bases, dtype=int) + rng.multinomial(n_drones - n_bases, np.ones(n_bases) / n_bases)
        bases = [
            {"name": chr(ord("A") + j), "row": int(r), "col": int(c), "drones": int(n)}
            for j, ((r, c), n) in enumerate(zip(spots, split, strict=True))
        ]
        if "generator" in land:
            vrng = np.random.default_rng([int(seed), int(k), VALUES_STREAM])
            comm = None
            if valued or vrng.random() < VALUES_SHARE:
                comm = _communities(vrng, lsc, ign, land["seed"], _in_path(sim, state, ign, THREAT_REACH))
            if comm is None and valued:
                continue
            if comm is not None:
                land = {**land, **comm}
                n_comm = len(comm["community_rc"])
                desc += (
                    f"; {n_comm} communit{'y' if n_comm == 1 else 'ies'} in the fire's path, of "
                    f"{comm['community_cells']} cells worth {comm['community_value']:g}"
                )
        values["landscape"] = land
        values["weather"] = weather
        values["ignition"] = {"cells": ign}
        values["fleet"] = {"speed_m_per_min": 900.0, "battery_range_m": 30000.0, "battery_swap_below": 0.2}
        values["drops"] = {"intensity_kw_per_m_per_drop": float(rng.integers(30, 101) * 100)}
        values["objective"] = {"burn": round(float(rng.uniform(1.0, 10.0)), 1)}
        values["safety"] = {"safe_distance_m": SAFE_DISTANCE_M, "risk": 0.05}
        values["spread"] = {"ros_cv": float(rng.choice([0.0, 0.2]))}
        comment = (
            f"{kind} suite {seed}, scenario {k}: {desc}; {len(ign)} ignition(s), found after {delay} h; "
            f"{n_bases} base(s), {n_drones} drones"
        )
        return SuiteScenario(name, toml_text(values, bases, comment, digits=6))
    raise InputError(f"suite {seed}: scenario {k} could not be drawn in 50 tries")


def draw_suite(n: int, seed: int, kind: str = "random") -> list[SuiteScenario]:
    return [draw_scenario(seed, k, kind) for k in range(n)]


def write_suite(n: int, seed: int, folder: Path, kind: str = "random") -> list[Path]:
    """Write the suite's scenario files into folder; returns their paths (in suite order)."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for s in draw_suite(n, seed, kind):
        p = folder / f"{s.name}.toml"
        p.write_text(s.toml)
        paths.append(p)
    return paths
