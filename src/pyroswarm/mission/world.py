"""A scenario made concrete: landscape, weather, ignitions, bases and drones, and the first slot.

The engine's fire period is the scenario's slot length, so one slot of drone work is followed by one
fire period; the detection delay must be a whole number of slots.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from pyroswarm.config import Scenario
from pyroswarm.errors import InputError
from pyroswarm.fire import EngineSettings, FireSimulator, FireState, generate_patchy, load_instance
from pyroswarm.fire.landscape import Landscape
from pyroswarm.fire.weather import Weather, constant_weather, read_weather
from pyroswarm.plan.instance import DeliveryModel, SlotInstance, Weights, build_instance
from pyroswarm.predict.export import ConvexSurrogate

DEFAULT_SURROGATE = "convex_nn_sq.surrogate.npz"


@dataclass(frozen=True, eq=False)
class World:
    scenario: Scenario
    landscape: Landscape
    weather: Weather
    ignitions: tuple[int, ...]
    base_rc: np.ndarray
    drone_base: np.ndarray
    sim: FireSimulator


def default_surrogate() -> ConvexSurrogate:
    path = Path(str(resources.files("pyroswarm.predict") / "models" / DEFAULT_SURROGATE))
    if not path.exists():
        raise InputError(f"default predictor surrogate {DEFAULT_SURROGATE} not found (made by `make models`)")
    return ConvexSurrogate.load(path)


def build_world(scn: Scenario) -> World:
    """The scenario's landscape, weather, ignitions and bases, with the checks that need the grid:
    ignitions on burnable cells of the grid, bases on the grid and not on an ignition cell."""
    where = scn.path
    lv = scn.landscape
    from pyroswarm.config import instance_path, weather_path

    if lv.instance is not None:
        try:
            lsc = load_instance(instance_path(scn), fuel_system=lv.fuel_system)
        except InputError as exc:  # the instance's own file and line, after the key that named it
            raise InputError(f"{where}: landscape.instance: {exc}") from None
    else:
        lsc = generate_patchy(
            lv.rows,
            lv.cols,
            np.random.default_rng(lv.seed),
            fuel_types=lv.fuel_types,
            nonfuel_fraction=lv.nonfuel_fraction,
            relief_m=lv.relief_m,
            cell_size_m=lv.cell_size_m,
            name=scn.name,
            fuel_system=lv.fuel_system,
        )
    wv = scn.weather
    if wv.file is not None:
        p = weather_path(scn, lsc.folder)
        if not p.exists():
            near = f" or in the instance folder {lsc.folder}" if lsc.folder is not None else ""
            raise InputError(f"{where}: weather.file {wv.file!r} not found (looked for {p}{near})")
        try:
            weather = replace(read_weather(p, label=wv.file), hold_last=True)
        except InputError as exc:
            raise InputError(f"{where}: weather.file: {exc}") from None
    else:
        weather = constant_weather(wv.ws_kmh, wv.wd_deg, wv.ffmc, wv.bui)
    ig = scn.ignition
    if ig.cells is not None:
        ids = list(ig.cells)
    else:
        ids = []
        for r, c in ig.rc:
            if not (r < lsc.rows and c < lsc.cols):
                raise InputError(f"{where}: ignition.rc [{r}, {c}] is off the {lsc.rows}x{lsc.cols} grid")
            ids.append(lsc.cell_id(r, c))
    for cid in ids:
        lsc.check_ignition(cid, where=f"{where}: ignition")
    lsc = _with_values(scn, lsc, ids)
    base_rc = []
    drone_base = []
    for j, b in enumerate(scn.bases):
        if not (b.row < lsc.rows and b.col < lsc.cols):
            raise InputError(
                f"{where}: fleet.bases[{j}] ({b.name}) at row {b.row}, col {b.col} is off the "
                f"{lsc.rows}x{lsc.cols} grid"
            )
        if lsc.cell_id(b.row, b.col) in ids:
            raise InputError(
                f"{where}: fleet.bases[{j}] ({b.name}) at row {b.row}, col {b.col} is on an ignition "
                f"cell (a base must be outside the fire)"
            )
        base_rc.append((b.row, b.col))
        drone_base += [j] * b.drones
    sim = FireSimulator(
        lsc,
        EngineSettings(period_minutes=scn.general.slot_minutes, ros_cv=scn.spread.ros_cv, moisture=wv.fuel_moisture),
    )
    return World(scn, lsc, weather, tuple(ids), np.array(base_rc), np.array(drone_base, dtype=np.int64), sim)


def _with_values(scn: Scenario, lsc: Landscape, ignitions: list[int]) -> Landscape:
    """The landscape with the scenario's values at risk: `landscape.values` read from its grid, then
    `landscape.communities` clusters placed on top (their cells take community_value); unchanged
    (every cell worth 1) when neither is set."""
    from pyroswarm.config import VALUE_MAX, values_path
    from pyroswarm.fire.generate import place_communities, read_values

    lv = scn.landscape
    count = len(lv.community_rc) if lv.community_rc is not None else lv.communities
    if lv.values is None and count == 0:
        return lsc
    value = lsc.value
    if lv.values is not None:
        try:
            value = read_values(values_path(scn), lsc, VALUE_MAX)
        except InputError as exc:  # the grid's own file and cell, after the key that named it
            raise InputError(f"{scn.path}: landscape.values: {exc}") from None
    if count:
        try:
            value = place_communities(
                lsc,
                ignitions,
                count,
                lv.community_cells,
                lv.community_value,
                lv.seed,
                base=value,
                centres=lv.community_rc,
            )
        except InputError as exc:
            raise InputError(f"{scn.path}: {exc}") from None
    return replace(lsc, value=value)


def ignite(world: World, seed: int | None = None, cells: list[int] | None = None) -> FireState:
    """Ignite and let the fire burn free for the detection delay. `seed` drives the engine's ROS noise
    (scenario key spread.ros_cv; none when it is 0); default: the scenario's seed. cells: 1-based
    ignition cell ids instead of the scenario's."""
    seed = world.scenario.general.seed if seed is None else int(seed)
    state = world.sim.start([list(world.ignitions if cells is None else cells)], world.weather, seeds=[seed])
    for _ in range(round(world.scenario.general.detection_delay_minutes / world.scenario.general.slot_minutes)):
        world.sim.step(state)
    return state


def slot_instance(
    world: World,
    state: FireState,
    battery: np.ndarray,
    available: np.ndarray,
    surrogate: ConvexSurrogate | None,
    busy_minutes: np.ndarray | None = None,
    *,
    seed: int = 0,
    lookahead: str | None = None,
    threat: bool = True,
) -> SlotInstance:
    """The planning instance of the slot starting at `state` (simulation 0). With the default
    objective.lookahead = "mission", the value of the future comes from engine runs over the next
    objective.future_slots slots (`pyroswarm.mission.future`; `seed` draws their ROS noise) and a cell
    put out counts as burned; with "slot" the objective is the paper's C_t+1."""
    from pyroswarm.data.features import features

    s = world.scenario
    burning = state.burning()[0]
    mission = (lookahead or s.objective.lookahead) == "mission"
    quenched_value = world.landscape.value[np.flatnonzero(burning.reshape(-1))] if mission else None
    epigraph = None
    if surrogate is not None:
        x = features(world.sim, state.take([0]))[0]
        epigraph = surrogate.epigraph_near(
            x, np.flatnonzero(burning.reshape(-1)), world.landscape.value, state.ever_ignited()[0]
        )
    d = s.delivery
    o = s.objective
    from pyroswarm.plan.threat import fire_threat

    # for greedy-threat (threat=False: callers whose planner never reads it, as rollout's inner greedy)
    threat = fire_threat(world.sim, state, world.landscape.value) if threat else None
    inst = build_instance(
        burning,
        state.intensity()[0],
        world.landscape.cell_size_m,
        world.base_rc,
        tuple(b.name for b in s.bases),
        world.drone_base,
        battery,
        available,
        slot_minutes=s.general.slot_minutes,
        speed_m_per_min=s.fleet.speed_m_per_min,
        battery_range_m=s.fleet.battery_range_m,
        kw_per_drop=s.drops.intensity_kw_per_m_per_drop,
        safe_distance_m=s.safety.safe_distance_m,
        risk=s.safety.risk,
        delivery=DeliveryModel(d.mean_minutes, d.cv, d.correlation_length_m),
        weights=Weights(o.burn, o.base, o.move),
        epigraph=epigraph,
        busy_minutes=busy_minutes,
        quenched_value=quenched_value,
        threat=threat,
    )
    if not mission:
        return inst
    from pyroswarm.mission.future import slot_future

    # a receding window: the fire does not stop at the mission's horizon, so every slot values the
    # same number of slots ahead (default horizon_slots - 1, what the first slot sees)
    left = s.objective.future_slots or int(s.general.horizon_slots) - 1
    future = slot_future(
        world.sim,
        state.take([0]),
        world.landscape.value,
        left,
        inst,
        world.base_rc,
        s.drops.intensity_kw_per_m_per_drop,
        samples=o.future_samples,
        seed=seed,
        holdover=o.holdover,
    )
    return replace(inst, future=future)
