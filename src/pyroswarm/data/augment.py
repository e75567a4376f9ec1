"""The 8 dihedral symmetries of the grid, applied to maps, feature stacks, landscapes and weather.

Transform k (0..7): flip west-east first if k >= 4, then rotate k % 4 quarter turns counterclockwise
(as the map is drawn, north up). Azimuths (wind direction, slope aspect, neighbour directions) go
with the grid: a quarter turn counterclockwise takes north to west (theta -> theta - 90) and the flip
takes east to west (theta -> -theta). So a transformed landscape under transformed weather burns like
the transformed original (tested).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pyroswarm.data.features import N_CHANNELS, REACH, VECTORS
from pyroswarm.fire.landscape import Landscape
from pyroswarm.fire.weather import Weather

N_TRANSFORMS = 8


def transform_maps(maps: np.ndarray, k: int) -> np.ndarray:
    """Apply transform k to the last two axes [..., rows, cols]."""
    if not 0 <= k < N_TRANSFORMS:
        raise ValueError(f"dihedral transform must be 0..7, got {k}")
    out = maps[..., ::-1] if k >= 4 else maps
    return np.ascontiguousarray(np.rot90(out, k % 4, axes=(-2, -1)))


def transform_azimuth(theta_deg, k: int):
    """Azimuth (degrees clockwise from north) after transform k."""
    theta = np.asarray(theta_deg, dtype=np.float64)
    if k >= 4:
        theta = -theta
    return (theta - 90.0 * (k % 4)) % 360.0


def transform_vector(east: np.ndarray, north: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """A 2-vector field's components (east, north) after transform k (maps not moved here)."""
    if k >= 4:
        east = -east
    for _ in range(k % 4):
        east, north = -north, east
    return east, north


def transform_features(x: np.ndarray, k: int) -> np.ndarray:
    """Feature stacks [..., C, rows, cols] (`pyroswarm.data.features` order) after transform k:
    maps move, the 8 reach channels permute with the neighbour directions, vectors rotate."""
    if x.shape[-3] != N_CHANNELS:
        raise ValueError(f"expected {N_CHANNELS} channels, got {x.shape[-3]}")
    out = transform_maps(x, k).copy()
    old = out[..., REACH, :, :].copy()
    for j in range(8):
        new_j = int(round(float(transform_azimuth(45.0 * j, k)) / 45.0)) % 8
        out[..., REACH[new_j], :, :] = old[..., j, :, :]
    for ie, in_ in VECTORS:
        e, n = transform_vector(out[..., ie, :, :], out[..., in_, :, :], k)
        out[..., ie, :, :], out[..., in_, :, :] = e.copy(), n.copy()
    return out


def transform_landscape(lsc: Landscape, k: int) -> Landscape:
    """The landscape seen through transform k (aspects turned with it)."""

    def grid(a):
        return transform_maps(a.reshape(lsc.rows, lsc.cols), k).reshape(-1)

    rows, cols = (lsc.rows, lsc.cols) if k % 2 == 0 else (lsc.cols, lsc.rows)
    return replace(
        lsc,
        name=f"{lsc.name}~d{k}",
        rows=rows,
        cols=cols,
        fuel=grid(lsc.fuel),
        pc_pct=grid(lsc.pc_pct),
        pdf_pct=grid(lsc.pdf_pct),
        gfl_kg_m2=grid(lsc.gfl_kg_m2),
        curing_pct=grid(lsc.curing_pct),
        slope_pct=grid(lsc.slope_pct),
        aspect_deg=grid(transform_azimuth(lsc.aspect_deg, k)),
        elev_m=grid(lsc.elev_m),
        value=grid(lsc.value),
        nodata=None if lsc.nodata is None else grid(lsc.nodata),
        _classes={},
    )


def transform_weather(w: Weather, k: int) -> Weather:
    return replace(w, wd_deg=transform_azimuth(w.wd_deg, k), source=f"{w.source}~d{k}")


def transform_cell(cell_id: int, rows: int, cols: int, k: int) -> int:
    """1-based Cell2Fire id of a cell after transform k."""
    ids = np.arange(1, rows * cols + 1).reshape(rows, cols)
    moved = transform_maps(ids, k)
    r, c = np.argwhere(moved == cell_id)[0]
    return int(r * moved.shape[1] + c + 1)
