"""Input channels of the spread predictors, built from a fire state, its landscape and its weather.

Every channel is a map [rows, cols]; a stack is float32 [channel, rows, cols]. Channels come in
groups whose dihedral transforms differ (see `pyroswarm.data.augment`): plain maps, the 8 directional
rate channels (which permute with the grid) and 2-vectors (which rotate with it).

Fire state (what the convex input of Convex-NN-S is):
  burning, burned (burned out or quenched)
Fire detail:
  age_h :: hours since a burning cell ignited / 8, capped at 1
  intensity :: log1p(head fire intensity kW/m) / 10 of burning cells
  arrival :: for an unburned cell, max over burning neighbours j of (hours j has burned + 1) x reach of j
             toward it, capped at 2: >= 1 means the fire front reaches its centre this hour if the
             weather holds (Cell2Fire accumulates progress that way; computed from the other channels)
Landscape:
  burnable, conifer, deciduous, mixedwood, grass, slash (one-hot FBP fuel groups)
  slope_e, slope_n :: upslope direction times slope fraction (a 2-vector)
Weather potential at the period's weather row (what would happen if a cell burned):
  hros :: log1p(head ROS m/min) / 3; hfi :: log1p(head fire intensity kW/m) / 10
  reach_k, k = N, NE, E, SE, S, SW, W, NW :: ROS toward neighbour k x period / distance, capped at 2
  wind_e, wind_n :: direction the wind blows toward times WS / 50 km/h (a 2-vector)
"""

from __future__ import annotations

import numpy as np

from pyroswarm.fire.engine import BURNED, BURNING, NEIGHBOUR_DISTANCE, NEIGHBOURS, QUENCHED, FireSimulator, FireState
from pyroswarm.fire.landscape import Landscape
from pyroswarm.fire.weather import Weather

STATE_CHANNELS = ("burning", "burned")
DETAIL_CHANNELS = ("age_h", "intensity", "arrival")
LANDSCAPE_CHANNELS = ("burnable", "conifer", "deciduous", "mixedwood", "grass", "slash", "slope_e", "slope_n")
WEATHER_CHANNELS = (
    "hros",
    "hfi",
    *(f"reach_{d}" for d in ("n", "ne", "e", "se", "s", "sw", "w", "nw")),
    "wind_e",
    "wind_n",
)
CHANNELS = STATE_CHANNELS + DETAIL_CHANNELS + LANDSCAPE_CHANNELS + WEATHER_CHANNELS
N_CHANNELS = len(CHANNELS)

# channel index groups used by the dihedral transforms
REACH = [CHANNELS.index(f"reach_{d}") for d in ("n", "ne", "e", "se", "s", "sw", "w", "nw")]
VECTORS = [(CHANNELS.index("slope_e"), CHANNELS.index("slope_n")), (CHANNELS.index("wind_e"), CHANNELS.index("wind_n"))]

_FUEL_GROUP = {
    1: 1,
    2: 1,
    3: 1,
    4: 1,
    5: 1,
    6: 1,
    7: 1,
    8: 2,
    9: 2,
    10: 3,
    11: 3,
    12: 3,
    13: 3,
    14: 4,
    15: 4,
    16: 5,
    17: 5,
    18: 5,
}


def landscape_channels(lsc: Landscape) -> np.ndarray:
    """float32 [8, rows, cols]: burnable, fuel groups, upslope vector."""
    out = np.zeros((len(LANDSCAPE_CHANNELS), lsc.rows, lsc.cols), dtype=np.float32)
    out[0] = lsc.burnable.reshape(lsc.rows, lsc.cols)
    if lsc.fuel_system == "sb40":  # Scott & Burgan groups mapped onto the FBP ones (pyroswarm.fire.sb40)
        from pyroswarm.fire.sb40 import fuel_group

        table = np.array([fuel_group(f) for f in range(256)])
    else:
        table = np.array([_FUEL_GROUP.get(int(f), 0) for f in range(21)])
    group = table[lsc.fuel].reshape(lsc.rows, lsc.cols)
    for g in range(1, 6):
        out[g] = group == g
    # Cell2Fire's saz is the downslope (aspect) azimuth; upslope points the other way
    up = np.radians(lsc.aspect_deg + 180.0).reshape(lsc.rows, lsc.cols)
    frac = np.minimum(lsc.slope_pct / 100.0, 1.0).reshape(lsc.rows, lsc.cols)
    out[6] = frac * np.sin(up)
    out[7] = frac * np.cos(up)
    return out


def weather_channels(sim: FireSimulator, weather: Weather, period: int) -> np.ndarray:
    """float32 [12, rows, cols]: FBP potentials at the weather row of `period`, and the wind."""
    lsc = sim.landscape
    r = sim.rates(weather, period)
    out = np.zeros((len(WEATHER_CHANNELS), lsc.rows, lsc.cols), dtype=np.float32)
    out[0] = np.log1p(r["hros"]) / 3.0
    out[1] = np.log1p(r["hfi"]) / 10.0
    dist = (NEIGHBOUR_DISTANCE * lsc.cell_size_m)[:, None, None]
    out[2:10] = np.minimum(r["ros_dir"] * sim.settings.period_minutes / dist, 2.0)
    ws, wd, _, _ = weather.rows_tuple(weather.row_for_period(period, sim.settings.period_minutes))
    toward = np.radians(wd + 180.0)
    out[10] = ws / 50.0 * np.sin(toward)
    out[11] = ws / 50.0 * np.cos(toward)
    return out


def state_channels(state: FireState, period_minutes: float = 60.0) -> np.ndarray:
    """float32 [B, 4, rows, cols]: burning, burned, age, intensity."""
    cells = state.cells()
    out = np.zeros((cells.shape[0], 4, *cells.shape[1:]), dtype=np.float32)
    out[:, 0] = cells == BURNING
    out[:, 1] = (cells == BURNED) | (cells == QUENCHED)
    out[:, 2] = np.minimum(state.age_hours(period_minutes) / 8.0, 1.0)
    out[:, 3] = np.log1p(state.intensity()) / 10.0
    return out


def arrival(burning: np.ndarray, age_h: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """The `arrival` channel [B, H, W] from burning [B, H, W], age in hours [B, H, W] and the reach
    channels [B, 8, H, W] (neighbour order of `pyroswarm.fire.engine.NEIGHBOURS`)."""
    b, h, w = burning.shape
    src = np.where(burning[:, None] > 0, np.minimum((age_h[:, None] + 1.0) * reach, 2.0), 0.0)
    out = np.zeros((b, h + 2, w + 2), dtype=np.float32)
    for k, (dr, dc) in enumerate(NEIGHBOURS):
        win = out[:, 1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]
        np.maximum(win, src[:, k], out=win)
    return out[:, 1:-1, 1:-1] * (burning == 0)


def assemble(state_ch: np.ndarray, landscape_ch: np.ndarray, weather_ch: np.ndarray) -> np.ndarray:
    """Stack the groups in `CHANNELS` order: state [B, 4, ...] (burning, burned, age, intensity),
    landscape [8, ...] and weather [B or 1, 12, ...] -> [B, C, ...], adding `arrival`."""
    b = state_ch.shape[0]
    lc = np.broadcast_to(landscape_ch, (b, *landscape_ch.shape))
    wc = np.broadcast_to(weather_ch, (b, *weather_ch.shape[-3:]))
    reach = wc[:, 2:10]
    arr = arrival(state_ch[:, 0], np.asarray(state_ch[:, 2], dtype=np.float32) * 8.0, reach)
    return np.concatenate([state_ch, arr[:, None], lc, wc], axis=1).astype(np.float32)


# the channels a cell put out earlier keeps: where it lies (slope) and the wind, as a cell without fuel
QUENCHED_KEEPS = ("slope_e", "slope_n", "wind_e", "wind_n")
_QUENCHED_ZERO = np.array([c not in QUENCHED_KEEPS for c in CHANNELS])


def features(sim: FireSimulator, state: FireState) -> np.ndarray:
    """float32 [B, C, rows, cols] for every simulation of `state`, at the weather of its next period.

    A cell put out in an earlier slot (QUENCHED) is shown as a cell without fuel: every channel but
    QUENCHED_KEEPS is 0 there. The engine never lets it burn or spread again, and the target counts it
    0; no training state holds one, so shown as burned out the predictor counted it burned at t+1 and
    overstated a mission's C_t+1 by about one cell per cell put out before."""
    lc = landscape_channels(sim.landscape)
    wcs = {}
    for w in state.weather:
        if id(w) not in wcs:
            wcs[id(w)] = weather_channels(sim, w, state.period)
    wc = np.stack([wcs[id(w)] for w in state.weather])
    x = assemble(state_channels(state, sim.settings.period_minutes), lc, wc)
    quenched = state.cells() == QUENCHED
    if quenched.any():
        x[:, _QUENCHED_ZERO] *= ~quenched[:, None]
    return x


def target(state: FireState) -> np.ndarray:
    """The predictors' target: bool [B, rows, cols], burning or burned out (quenched cells are 0)."""
    c = state.cells()
    return (c == BURNING) | (c == BURNED)
