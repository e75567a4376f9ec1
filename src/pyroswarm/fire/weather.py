"""Hourly fire weather: wind speed and direction, FFMC and BUI per hour (Cell2Fire `Weather.csv`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pyroswarm.errors import InputError
from pyroswarm.fire import io

WEATHER_PERIOD_MINUTES = 60.0


@dataclass(frozen=True, eq=False)
class Weather:
    """Hourly weather rows. Arrays have axis [row].

    ws_kmh :: 10-m open wind speed, km/h
    wd_deg :: direction the wind blows FROM, degrees clockwise from north (Cell2Fire's WD)
    ffmc, bui :: Fine Fuel Moisture Code and Buildup Index (CFFWIS)
    hold_last :: when a simulation needs more rows than given, repeat the last row (True)
                 or refuse (False, the default for weather files)
    """

    ws_kmh: np.ndarray
    wd_deg: np.ndarray
    ffmc: np.ndarray
    bui: np.ndarray
    source: str = "constant"
    hold_last: bool = False

    def __post_init__(self):
        n = len(self.ws_kmh)
        if n == 0 or any(len(a) != n for a in (self.wd_deg, self.ffmc, self.bui)):
            raise InputError(f"weather {self.source}: ws, wd, ffmc and bui need the same number (>0) of rows")
        for name, arr in (("WS", self.ws_kmh), ("WD", self.wd_deg), ("FFMC", self.ffmc), ("BUI", self.bui)):
            lo, hi, _ = io.WEATHER_RANGES[name]
            arr = np.asarray(arr, dtype=np.float64)
            bad = np.flatnonzero((arr < lo) | (arr > hi) | ~np.isfinite(arr))
            if bad.size:
                raise InputError(
                    f"weather {self.source}: row {bad[0] + 1}: {name} must be in [{lo:g}, {hi:g}], got {arr[bad[0]]:g}"
                )

    @property
    def n_rows(self) -> int:
        return len(self.ws_kmh)

    def row_for_period(self, period: int, period_minutes: float = 60.0) -> int:
        """0-based weather row used in 0-based fire period `period` (rows are hourly).

        Cell2Fire with `--weather rows` uses row max(0, ceil(period * L / 60) - 1) for fire periods of
        L minutes: with L = 60, periods 0 and 1 both use the first row (seen in every reference run),
        and an N-row file covers N periods (Cell2Fire stops there). Past that this raises, unless
        `hold_last`, which repeats the last row.
        """
        if period * period_minutes >= self.n_rows * WEATHER_PERIOD_MINUTES and not self.hold_last:
            raise InputError(
                f"weather {self.source}: has {self.n_rows} hourly rows, which cover "
                f"{self.n_rows * WEATHER_PERIOD_MINUTES / 60:g} h of fire; fire period {period + 1} "
                f"(ending at {(period + 1) * period_minutes / 60:g} h) is past that (simulate "
                f"fewer hours, or hold the last row with --hold-weather)"
            )
        row = max(0, math.ceil(period * period_minutes / WEATHER_PERIOD_MINUTES - 1e-9) - 1)
        return min(row, self.n_rows - 1)

    def rows_tuple(self, row: int) -> tuple[float, float, float, float]:
        return (float(self.ws_kmh[row]), float(self.wd_deg[row]), float(self.ffmc[row]), float(self.bui[row]))


def read_weather(path: str | Path, hold_last: bool = False, label: str | None = None) -> Weather:
    """Read a Cell2Fire weather CSV (columns WS, WD, FFMC, BUI; others ignored), each value in the
    range of `io.WEATHER_RANGES` (a WD of 360 is read as 0). Only a regular file is read (a named
    pipe or device is a one-line InputError, `io.read_input_bytes`).

    `label` names the file in messages (default: the path)."""
    t = io.read_weather_table(path)
    return Weather(t["WS"], t["WD"] % 360.0, t["FFMC"], t["BUI"], source=label or str(path), hold_last=hold_last)


def constant_weather(ws_kmh: float, wd_deg: float, ffmc: float = 90.0, bui: float = 60.0) -> Weather:
    """Constant weather (the last row is held for any number of hours); wd_deg is taken modulo 360
    (the values must be finite and WS, FFMC, BUI in the ranges of `io.WEATHER_RANGES`)."""
    one = lambda v: np.array([float(v)])  # noqa: E731
    return Weather(
        one(ws_kmh),
        one(wd_deg % 360.0),
        one(ffmc),
        one(bui),
        source=f"constant(ws={ws_kmh:g} km/h, wd={wd_deg:g} deg)",
        hold_last=True,
    )
