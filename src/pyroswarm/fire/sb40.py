"""Scott & Burgan fuels: surface spread and intensity by the Rothermel model as Behave computes it.

The fuel codes are LANDFIRE's FBFM40 codes: the 40 models of Scott and Burgan (2005, "Standard fire
behavior fuel models", USDA Forest Service RMRS-GTR-153) numbered 101-109 (GR), 121-124 (GS),
141-149 (SH), 161-165 (TU), 181-189 (TL) and 201-204 (SB), the non-burnable 91-99 (NB), and the 13
Anderson (1982, INT-GTR-122) models 1-13. The rates come from Behave's own C++ through pyrothermel
(MIT licence); no code of any other implementation is used.

What Behave gives and the engine takes: the head rate of spread and its direction, the backing rate
(from the ignition point, straight back) and the head fire's fireline intensity and flame length.
Behave's fire ellipse has its ignition point at the rear focus, so its rate in a direction theta
off the head is r = a (1 - e^2) / (1 - e cos theta) with a = (H + B) / 2 and e = (H - B) / (H + B);
the half-width rate is then sqrt(H B), and with that flank rate the engine's ellipse fit
(`pyroswarm.fire.engine.fit_fire_ellipse`, exact when flank^2 = head x back) is Behave's ellipse,
so cell-to-cell spread is Behave's in every direction (tests/test_20_sb40.py checks the 8
neighbour directions against Behave's direction-of-interest runs).

Wind is the weather file's 10-m open wind (WS, WD, as for FBP), taken to midflame by Behave's own
wind adjustment factor for unsheltered fuel: the spread is a surface fire (`crown_fire` gives Behave's
crown fire over LANDFIRE's canopy layers, cell by cell, which the spread does not use yet). Fuel moisture is
not in the hourly file: it is one of Scott and Burgan's moisture scenarios or explicit fractions
(`FuelMoisture`), held for the whole run; the file's FFMC and BUI are not read under this system.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pyroswarm.errors import InputError

# FBFM40 / Anderson code -> Behave's fuel model code (the numbering is LANDFIRE's and Behave's)
_GROUPS = {"GR": (101, 9), "GS": (121, 4), "SH": (141, 9), "TU": (161, 5), "TL": (181, 9), "SB": (201, 4)}
SB40_NAMES: dict[int, str] = {start + k: f"{g}{k + 1}" for g, (start, n) in _GROUPS.items() for k in range(n)}
ANDERSON_NAMES: dict[int, str] = {k: f"FM{k}" for k in range(1, 14)}
NONBURNABLE_NAMES: dict[int, str] = {91: "NB1", 92: "NB2", 93: "NB3", 98: "NB8", 99: "NB9"}
CODE_NAMES: dict[int, str] = {**ANDERSON_NAMES, **NONBURNABLE_NAMES, **SB40_NAMES}
BURNABLE = np.array(sorted({**ANDERSON_NAMES, **SB40_NAMES}), dtype=np.int64)
NONBURNABLE = np.array(sorted(NONBURNABLE_NAMES), dtype=np.int64)
# the predictor's fuel groups (conifer 1, deciduous 2, mixedwood 3, grass 4, slash 5) for these
# models: timber litter and understory as conifer, shrubs as deciduous, grass(-shrub) as grass
GROUP_OF_PREFIX = {"GR": 4, "GS": 4, "SH": 2, "TU": 1, "TL": 1, "SB": 5}
ANDERSON_GROUP = {1: 4, 2: 4, 3: 4, 4: 2, 5: 2, 6: 2, 7: 2, 8: 1, 9: 1, 10: 1, 11: 5, 12: 5, 13: 5}


NAME_CODES: dict[str, int] = {name: code for code, name in CODE_NAMES.items()}
GENERATOR_TYPES = ("GR2", "SH5", "TL3")  # a generated sb40 landscape's fuels unless fuel_types names others


def code_of_name(name: str) -> int:
    """The FBFM40 / Anderson code of a model name ('GR2', 'tl3', 'FM10'); KeyError if none."""
    return NAME_CODES[name.strip().upper()]


def fuel_group(code: int) -> int:
    """The predictor's fuel group of an FBFM40 or Anderson code (0: non-burnable)."""
    if code in ANDERSON_GROUP:
        return ANDERSON_GROUP[code]
    name = SB40_NAMES.get(int(code))
    return GROUP_OF_PREFIX[name[:2]] if name else 0


# Scott & Burgan (2005), fuel moisture scenarios: dead 1-h, 10-h, 100-h (D1 very low .. D4 high) and
# live herbaceous, woody (L1 fully cured .. L4 green), as fractions
DEAD_SCENARIOS = {1: (0.03, 0.04, 0.05), 2: (0.06, 0.07, 0.08), 3: (0.09, 0.10, 0.11), 4: (0.12, 0.13, 0.14)}
LIVE_SCENARIOS = {1: (0.30, 0.60), 2: (0.60, 0.90), 3: (0.90, 1.20), 4: (1.20, 1.50)}
MOISTURE_KEYS = ("one_hour", "ten_hour", "hundred_hour", "live_herbaceous", "live_woody")


@dataclass(frozen=True)
class FuelMoisture:
    """Fuel moisture, fractions of dry weight: dead 1-h, 10-h, 100-h; live herbaceous and woody."""

    one_hour: float
    ten_hour: float
    hundred_hour: float
    live_herbaceous: float
    live_woody: float
    name: str = "custom"

    def __post_init__(self):
        for key in MOISTURE_KEYS:
            v = getattr(self, key)
            hi = 0.6 if key in ("one_hour", "ten_hour", "hundred_hour") else 3.0
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0.01 <= v <= hi:
                raise InputError(f"fuel_moisture.{key} must be a fraction of dry weight in [0.01, {hi:g}], got {v!r}")

    @property
    def as_tuple(self) -> tuple[float, ...]:
        return tuple(float(getattr(self, k)) for k in MOISTURE_KEYS)


DEFAULT_MOISTURE = "D2L2"


def parse_moisture(value, where: str = "fuel_moisture") -> FuelMoisture:
    """A moisture scenario name `D<1-4>L<1-4>` (case-insensitive) or a table of the five fractions
    (`MOISTURE_KEYS`); anything else is an InputError naming `where`."""
    if isinstance(value, FuelMoisture):
        return value
    if isinstance(value, str):
        m = re.fullmatch(r"\s*[dD]([1-4])\s*[lL]([1-4])\s*", value)
        if not m:
            raise InputError(
                f"{where}: expected a Scott & Burgan moisture scenario D1L1 .. D4L4 (dead D1 very "
                f"low .. D4 high, live L1 cured .. L4 green) or a table of {', '.join(MOISTURE_KEYS)}, "
                f"got {value!r}"
            )
        d, live = int(m.group(1)), int(m.group(2))
        return FuelMoisture(*DEAD_SCENARIOS[d], *LIVE_SCENARIOS[live], name=f"D{d}L{live}")
    if isinstance(value, dict):
        missing = [k for k in MOISTURE_KEYS if k not in value]
        extra = sorted(set(value) - set(MOISTURE_KEYS), key=str)
        if missing or extra:
            wrong = f"missing {', '.join(missing)}" if missing else f"unknown {', '.join(map(str, extra))}"
            raise InputError(f"{where}: a moisture table needs exactly {', '.join(MOISTURE_KEYS)}; {wrong}")
        try:
            return FuelMoisture(*(value[k] for k in MOISTURE_KEYS))
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
    raise InputError(
        f"{where}: expected a moisture scenario name such as {DEFAULT_MOISTURE!r} or a table of "
        f"{', '.join(MOISTURE_KEYS)}, got {value!r}"
    )


def check_codes(codes: np.ndarray, where: str, cols: int) -> None:
    """InputError naming the first code (and its row, col) that is not an FBFM40 or Anderson code."""
    known = np.isin(codes, np.concatenate([BURNABLE, NONBURNABLE]))
    if not known.all():
        k = int(np.flatnonzero(~known)[0])
        r, c = divmod(k, cols)
        raise InputError(
            f"{where}: fuel code {codes[k]:g} (first at row {r}, col {c}) is not an FBFM40 code "
            f"(91-93, 98, 99 non-burnable; 101-109 GR, 121-124 GS, 141-149 SH, 161-165 TU, "
            f"181-189 TL, 201-204 SB) nor an Anderson model 1-13"
        )


def _pyrothermel():
    try:
        import pyrothermel
    except ImportError:
        raise InputError(
            "fuel_system sb40 needs pyrothermel (Behave's Rothermel model): pip install 'pyroswarm[sb40]'"
        ) from None
    return pyrothermel


@lru_cache(maxsize=1 << 16)
def _point(
    code: int,
    slope_pct: float,
    aspect_deg: float,
    ws_kmh: float,
    wd_deg: float,
    moisture: tuple[float, ...],
    cc_pct: float = 0.0,
    ch_m: float = 0.0,
    cbh_m: float = 0.0,
) -> tuple[float, float, float, float, float]:
    """(head m/min, back m/min, head azimuth deg, head fireline intensity kW/m, flame length m) of
    one Behave surface run; under a canopy (cover, height, base height) Behave takes the 10-m wind to
    midflame with its sheltered wind adjustment factor, in the open with the fuel bed's."""
    p = _pyrothermel()
    fm = p.MoistureScenario(*moisture)
    # the fuel model in Behave's own US units: pyrothermel 0.1.4 round-trips a metric FuelModel's
    # surface-area-to-volume ratios wrongly (TL6's 2000 1/ft reads back as 60960 "cm2/cm3"), which
    # more than doubles some models' rates; in US units it is Behave's built-in model exactly
    model = p.FuelModel.from_existing(int(code), "us_standard")
    run = p.PyrothermelRun(
        model,
        fm,
        float(ws_kmh),
        wind_input_mode="ten_meter",
        wind_direction=float(wd_deg),
        slope=math.degrees(math.atan(slope_pct / 100.0)),
        aspect=float(aspect_deg),
        canopy_cover=cc_pct / 100.0,
        canopy_height=ch_m,
        canopy_ratio=(ch_m - min(cbh_m, ch_m)) / ch_m if ch_m > 0 else 0.0,
    )
    head = run.run_surface_fire_in_direction_of_max_spread()
    azimuth = float(head["direction"]) % 360.0
    back = run.run_surface_fire_in_direction_of_interest(azimuth + 180.0)["spread_rate"]
    to_m_min = 1000.0 / 60.0  # pyrothermel's metric rates are km/h
    return (
        float(head["spread_rate"]) * to_m_min,
        float(back) * to_m_min,
        azimuth,
        float(head["fireline_intensity"]),
        float(head["flame_length"]),
    )


# Behave's crown fire types (Scott & Reinhardt 2001) as FlamMap numbers them: 1 surface, 2 passive
# (torching), 3 active (crowning). A "conditional" crown fire would be active but cannot start here.
FIRE_TYPES = {"surface": 1, "torching": 2, "crowning": 3, "conditional_crown_fire": 1}
DEFAULT_FOLIAR_MOISTURE = 1.0  # fraction of dry weight (100 %), pyrothermel's default


def focal_ros(hros: np.ndarray, bros: np.ndarray, raz_deg: np.ndarray, azimuth_deg: np.ndarray) -> np.ndarray:
    """[item, k] ROS (m/min) from the ignition point toward each azimuth on Behave's fire ellipse (the
    ignition point at its rear focus): a (1 - e^2) / (1 - e cos theta), a = (H + B) / 2,
    e = (H - B) / (H + B), theta off the head `raz_deg`. The engine's fitted ellipse gives the same
    where it is defined; this closed form also keeps a circle (no wind, flat ground, H = B) a circle,
    where the fit's two axes tie to rounding and its Cell2Fire rule would stop the fire."""
    h = np.asarray(hros, dtype=np.float64)[:, None]
    b = np.asarray(bros, dtype=np.float64)[:, None]
    theta = np.radians(np.asarray(azimuth_deg, dtype=np.float64)[None, :] - np.asarray(raz_deg)[:, None])
    a = (h + b) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.where(a > 0, (h - b) / (h + b), 0.0)
    return np.where(a > 0, a * (1.0 - e * e) / (1.0 - e * np.cos(theta)), 0.0)


def rothermel_rates(
    fuel: np.ndarray,
    slope_pct: np.ndarray,
    aspect_deg: np.ndarray,
    ws_kmh: np.ndarray,
    wd_deg: np.ndarray,
    moisture: FuelMoisture,
    canopy: dict[str, np.ndarray] | None = None,
    foliar_moisture: float = DEFAULT_FOLIAR_MOISTURE,
):
    """Behave's head/flank/back ROS (m/min), head azimuth and head intensity for items (arrays
    [item]), as `pyroswarm.fire.fbp.SpreadRates`; non-burnable items get zero rates. Each distinct
    input is run once (cached), as the engine's tables hold each (weather row, cell class) once.

    With `canopy` ({"cc", "ch", "cbh", "cbd"}, each [item]: %, m, m, kg/m3), an item under a canopy
    spreads as Behave's crown run says (`crown_fire`): where the fire torches or crowns, the head
    rate and intensity are the crown run's final ones, and the back rate is scaled by the same factor
    (Behave's crown run gives the head fire only, so the fire keeps its surface ellipse's shape).
    Where the fire stays on the surface it spreads at the surface rate under the canopy's sheltered
    wind adjustment factor, the surface run the crown run starts from."""
    from pyroswarm.fire.fbp import SpreadRates

    fuel = np.asarray(fuel, dtype=np.int64)
    n = fuel.shape[0]
    out = SpreadRates(*(np.zeros(n) for _ in range(5)))
    cols = [np.broadcast_to(np.asarray(a, dtype=np.float64), (n,)) for a in (slope_pct, aspect_deg, ws_kmh, wd_deg)]
    layers = (
        None
        if canopy is None
        else [np.broadcast_to(np.asarray(canopy[k], dtype=np.float64), (n,)) for k in ("cc", "ch", "cbh", "cbd")]
    )
    m = moisture.as_tuple
    for k in np.flatnonzero(np.isin(fuel, BURNABLE)):
        slope, aspect, ws, wd = (float(c[k]) for c in cols)
        if layers is None:
            head, back, az, hfi, _ = _point(int(fuel[k]), slope, aspect, ws, wd, m)
        else:
            cc, ch, cbh, cbd = (float(c[k]) for c in layers)
            head, back, az, hfi, _ = _point(int(fuel[k]), slope, aspect, ws, wd, m, cc, ch, cbh)
            kind, final, crown_hfi, _ = crown_fire(
                int(fuel[k]), slope, aspect, ws, wd, moisture, cc, ch, cbh, cbd, foliar_moisture=foliar_moisture
            )
            if kind >= 2 and head > 0:
                back *= final / head
                head, hfi = final, crown_hfi
        out.hros[k], out.bros[k], out.raz_deg[k], out.hfi[k] = head, back, az, hfi
        out.fros[k] = math.sqrt(head * back)
    return out


def flame_length_m(
    code: int, slope_pct: float, aspect_deg: float, ws_kmh: float, wd_deg: float, moisture: FuelMoisture
) -> float:
    """Behave's head fire flame length (m) at one point (0 for a non-burnable code)."""
    if int(code) not in set(BURNABLE.tolist()):
        return 0.0
    return _point(int(code), float(slope_pct), float(aspect_deg), float(ws_kmh), float(wd_deg), moisture.as_tuple)[4]


@lru_cache(maxsize=1 << 16)
def _crown_point(
    code: int,
    slope_pct: float,
    aspect_deg: float,
    ws_kmh: float,
    wd_deg: float,
    moisture: tuple[float, ...],
    cc_pct: float,
    ch_m: float,
    cbh_m: float,
    cbd_kg_m3: float,
    foliar: float,
) -> tuple[int, float, float, float]:
    """(fire type 1/2/3, final head m/min, fireline intensity kW/m, flame length m) of one Behave crown
    run (Scott & Reinhardt) over a canopy."""
    p = _pyrothermel()
    fm = p.MoistureScenario(*moisture, foliar_moisture=foliar)
    run = p.PyrothermelRun(
        p.FuelModel.from_existing(int(code), "us_standard"),
        fm,
        float(ws_kmh),
        wind_input_mode="ten_meter",
        wind_direction=float(wd_deg),
        slope=math.degrees(math.atan(slope_pct / 100.0)),
        aspect=float(aspect_deg),
        canopy_cover=cc_pct / 100.0,
        canopy_height=ch_m,
        canopy_ratio=(ch_m - cbh_m) / ch_m,
        canopy_base_height=cbh_m,
        canopy_bulk_density=cbd_kg_m3,
    )
    run.run_surface_fire_in_direction_of_max_spread()
    c = run.run_crown_fire_scott_and_reinhardt()
    return (
        FIRE_TYPES[c["fire_type"]],
        float(c["spread_rate"]) * 1000.0 / 60.0,
        float(c["fireline_intensity"]),
        float(c["flame_length"]),
    )


def crown_fire(
    code: int,
    slope_pct: float,
    aspect_deg: float,
    ws_kmh: float,
    wd_deg: float,
    moisture: FuelMoisture,
    cc_pct: float,
    ch_m: float,
    cbh_m: float,
    cbd_kg_m3: float,
    foliar_moisture: float = DEFAULT_FOLIAR_MOISTURE,
) -> tuple[int, float, float, float]:
    """Behave's crown fire at one point (Scott & Reinhardt 2001, Van Wagner's initiation): (fire type 1
    surface / 2 passive / 3 active, head m/min, fireline intensity kW/m, flame length m). Without a
    canopy (no cover, height or bulk density) it is the surface fire: Behave would read a base height of
    0 as a canopy that any flame lights. A non-burnable code gives (0, 0, 0, 0)."""
    code = int(code)
    if code not in _BURNABLE_SET:
        return (0, 0.0, 0.0, 0.0)
    if cc_pct <= 0 or ch_m <= 0 or cbd_kg_m3 <= 0:
        head, _, _, hfi, fl = _point(
            code, float(slope_pct), float(aspect_deg), float(ws_kmh), float(wd_deg), moisture.as_tuple
        )
        return (1, head, hfi, fl)
    return _crown_point(
        code,
        float(slope_pct),
        float(aspect_deg),
        float(ws_kmh),
        float(wd_deg),
        moisture.as_tuple,
        float(cc_pct),
        float(ch_m),
        float(min(cbh_m, ch_m)),
        float(cbd_kg_m3),
        float(foliar_moisture),
    )


_BURNABLE_SET = frozenset(int(c) for c in BURNABLE)
