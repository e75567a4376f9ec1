"""FBP rates of spread and intensity per cell, through cffdrs-fire (Rust backend, whole grids).

What cffdrs-fire does not give is written here, from the FBP system's published equations
(Forestry Canada Fire Danger Group 1992, ST-X-3; Wotton, Alexander, Taylor 2009, GLC-X-10):
- the length-to-breadth ratio LB (ST-X-3 eq. 79, grass eq. 80) and the flank rate
  FROS = (HROS + BROS) / (2 LB) (eq. 89), because cffdrs-fire 0.3.0 outputs no flank rate;
- Cell2Fire's FFMC moisture constant: Cell2Fire computes m = 147.2 (101 - FFMC) / (59.5 + FFMC), cffdrs
  uses 250 * 59.5 / 101 = 147.27723. With `match_cell2fire` the FFMC handed to cffdrs is shifted so that
  both give the same m; then head and back rates agree with Cell2Fire to 5e-6 (see
  tests/data/cell2fire-reference/README.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyroswarm.errors import InputError
from pyroswarm.fire.landscape import GRASS_CODES, NONFUEL_CODES

CFFDRS_M_CONSTANT = 250.0 * 59.5 / 101.0
CELL2FIRE_M_CONSTANT = 147.2
CELL2FIRE_FMC_PCT = 120.0  # Cell2Fire runs with julian day 0 when Data.csv has no date


@dataclass(frozen=True)
class FBPSettings:
    """How FBP inputs are set. Defaults reproduce the Cell2Fire binary on its instances.

    fmc_pct :: foliar moisture content, percent (Cell2Fire: 120, as its jd = 0)
    match_cell2fire :: shift FFMC so the moisture content equals Cell2Fire's (constant 147.2)
    """

    fmc_pct: float = CELL2FIRE_FMC_PCT
    match_cell2fire: bool = True

    def __post_init__(self):
        if not 0 < self.fmc_pct < 300:
            raise InputError(f"fbp: fmc_pct must be in (0, 300), got {self.fmc_pct}")


@dataclass(frozen=True, eq=False)
class SpreadRates:
    """FBP outputs per item (cell class or cell). Axis [item].

    hros, fros, bros :: head, flank, back rate of spread, m/min
    raz_deg :: azimuth the head fire spreads toward, degrees clockwise from north
    hfi :: head fire intensity, kW/m
    """

    hros: np.ndarray
    fros: np.ndarray
    bros: np.ndarray
    raz_deg: np.ndarray
    hfi: np.ndarray


def _fbp_class():
    """cffdrs-fire's Rust FBP class.

    Imported lazily and from the Rust backend module itself: `cffdrs.cffbps.FBP` (the auto
    dispatcher) imports the Python backend and with it scipy.stats, 1.0 s against 0.19 s here
    (measured with python -X importtime). Falls back to the dispatcher if that module moves.
    """
    try:
        from cffdrs.cffbps.rust.core import FBP
    except ImportError:  # pragma: no cover - depends on the installed cffdrs-fire layout
        from cffdrs.cffbps import FBP
    return FBP


def cell2fire_ffmc(ffmc: np.ndarray | float) -> np.ndarray:
    """FFMC that gives cffdrs the fine-fuel moisture Cell2Fire computes from `ffmc`."""
    ffmc = np.asarray(ffmc, dtype=np.float64)
    m = CELL2FIRE_M_CONSTANT * (101.0 - ffmc) / (59.5 + ffmc)
    return (CFFDRS_M_CONSTANT * 101.0 - 59.5 * m) / (m + CFFDRS_M_CONSTANT)


def length_to_breadth(wsv_kmh: np.ndarray, fuel: np.ndarray) -> np.ndarray:
    """FBP length-to-breadth ratio of the fire ellipse (ST-X-3 eq. 79; grass O-1: eq. 80)."""
    wsv = np.asarray(wsv_kmh, dtype=np.float64)
    lb = 1.0 + 8.729 * (1.0 - np.exp(-0.030 * wsv)) ** 2.155
    grass = np.isin(fuel, GRASS_CODES)
    lb_grass = np.where(wsv < 1.0, 1.0, 1.1 * np.maximum(wsv, 1.0) ** 0.464)
    return np.where(grass, lb_grass, lb)


def fbp_rates(
    fuel: np.ndarray,
    pc_pct: np.ndarray,
    pdf_pct: np.ndarray,
    gfl_kg_m2: np.ndarray,
    curing_pct: np.ndarray,
    slope_pct: np.ndarray,
    aspect_deg: np.ndarray,
    ws_kmh: np.ndarray,
    wd_deg: np.ndarray,
    ffmc: np.ndarray,
    bui: np.ndarray,
    settings: FBPSettings = FBPSettings(),
    lat: float = 51.6,
    lon: float = -115.6,
) -> SpreadRates:
    """FBP head/flank/back ROS, spread azimuth and head intensity for items (all arrays [item]).

    Non-fuel items get zero rates. Weather arrays give each item its own weather.
    """
    FBP = _fbp_class()

    fuel = np.asarray(fuel, dtype=np.int64)
    n = fuel.shape[0]
    out = SpreadRates(*(np.zeros(n) for _ in range(5)))
    burn = ~np.isin(fuel, NONFUEL_CODES)
    if not burn.any():
        return out
    idx = np.flatnonzero(burn)

    def sel(a):
        return np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=np.float64), (n,))[idx])

    ff = sel(ffmc)
    if settings.match_cell2fire:
        ff = cell2fire_ffmc(ff)
    model = FBP()
    model.initialize(
        fuel_type=fuel[idx],
        wx_date=20000101,
        lat=lat,
        long=lon,
        elevation=0.0,
        slope=sel(slope_pct),
        aspect=sel(aspect_deg),
        ws=sel(ws_kmh),
        wd=sel(wd_deg),
        ffmc=ff,
        bui=sel(bui),
        pc=sel(pc_pct),
        pdf=sel(pdf_pct),
        gfl=sel(gfl_kg_m2),
        gcf=sel(curing_pct),
        fmc=settings.fmc_pct,
        out_request=["hros", "bros", "hfi", "raz", "wsv"],
    )
    hros, bros, hfi, raz, wsv = (np.nan_to_num(np.asarray(v, dtype=np.float64)) for v in model.runFBP())
    lb = length_to_breadth(wsv, fuel[idx])
    out.hros[idx] = hros
    out.bros[idx] = bros
    out.fros[idx] = (hros + bros) / (2.0 * lb)
    out.raz_deg[idx] = raz % 360.0
    out.hfi[idx] = hfi
    return out
