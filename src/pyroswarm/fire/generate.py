"""Landscapes made rather than read: one fuel everywhere (`homogeneous`), seeded patchy ones with
terrain (`generate_patchy`), and the values at risk on top of any landscape: a grid of values
(`read_values`) and clusters of valued cells, "communities" (`place_communities`)."""

from __future__ import annotations

import heapq
from pathlib import Path

import numpy as np

from pyroswarm.errors import InputError
from pyroswarm.fire import io
from pyroswarm.fire.landscape import (
    DEFAULT_CURING_PCT,
    DEFAULT_GFL_KG_M2,
    DEFAULT_PC_PCT,
    DEFAULT_PDF_PCT,
    Landscape,
    parse_fuel_name,
)


def homogeneous(
    rows: int, cols: int, fuel: str = "C-2", cell_size_m: float = 100.0, name: str | None = None
) -> Landscape:
    """A flat landscape of one fuel type."""
    code, pc, pdf = parse_fuel_name(fuel)
    n = rows * cols
    return Landscape(
        name=name or f"homogeneous-{fuel}-{rows}x{cols}",
        rows=rows,
        cols=cols,
        cell_size_m=cell_size_m,
        fuel=np.full(n, code, dtype=np.int16),
        pc_pct=np.full(n, pc if pc is not None else DEFAULT_PC_PCT),
        pdf_pct=np.full(n, pdf if pdf is not None else DEFAULT_PDF_PCT),
        gfl_kg_m2=np.full(n, DEFAULT_GFL_KG_M2),
        curing_pct=np.full(n, DEFAULT_CURING_PCT),
        slope_pct=np.zeros(n),
        aspect_deg=np.zeros(n),
        elev_m=np.zeros(n),
        value=np.ones(n),
    )


def _smooth_field(rng: np.random.Generator, rows: int, cols: int, scale_cells: float) -> np.ndarray:
    """A zero-mean, unit-variance Gaussian random field with correlation length ~ scale_cells."""
    noise = rng.standard_normal((rows, cols))
    fy = np.fft.fftfreq(rows)[:, None]
    fx = np.fft.fftfreq(cols)[None, :]
    kernel = np.exp(-2.0 * (np.pi * scale_cells) ** 2 * (fx**2 + fy**2))
    f = np.real(np.fft.ifft2(np.fft.fft2(noise) * kernel))
    return (f - f.mean()) / (f.std() + 1e-12)


def slope_aspect(elev_m: np.ndarray, cell_size_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Slope (percent) and aspect (degrees clockwise from north, the downslope direction) of an
    elevation grid [row (north to south), col (west to east)], by central differences."""
    dz_drow, dz_dcol = np.gradient(np.asarray(elev_m, dtype=np.float64), cell_size_m)
    slope = 100.0 * np.hypot(dz_drow, dz_dcol)
    east, north = -dz_dcol, dz_drow  # downhill vector: rows grow southward
    return slope, np.degrees(np.arctan2(east, north)) % 360.0


def generate_patchy(
    rows: int,
    cols: int,
    rng: np.random.Generator,
    *,
    fuel_types: tuple[str, ...] = ("C-2", "C-3", "O-1a"),
    nonfuel_fraction: float = 0.1,
    patch_cells: float = 3.0,
    relief_m: float = 0.0,
    cell_size_m: float = 100.0,
    name: str | None = None,
    fuel_system: str = "fbp",
) -> Landscape:
    """A seeded synthetic landscape: patchy fuel types, a non-fuel fraction, optional terrain.

    Each fuel type gets a smooth random field (correlation length `patch_cells` cells); a cell takes
    the type whose field is largest, which makes patches. Non-fuel cells are the `nonfuel_fraction`
    quantile of another field (so they clump like rock and water). With `relief_m` > 0 a smooth
    elevation surface of that standard deviation gives slope (percent) and aspect (degrees, the
    downslope azimuth, as GIS aspect rasters give Cell2Fire's `saz`). With fuel_system "sb40" the
    fuel types are Scott & Burgan / Anderson names (GR2, TL3, FM10) and non-fuel cells are NB9.
    """
    if rows < 1 or cols < 1:
        raise InputError(f"generator: rows and cols must be >= 1, got {rows}x{cols}")
    if not 0.0 <= nonfuel_fraction < 1.0:
        raise InputError(f"generator: nonfuel_fraction must be in [0, 1), got {nonfuel_fraction}")
    if not fuel_types:
        raise InputError("generator: fuel_types must name at least one FBP fuel type")
    parsed: list[tuple[int, float | None, float | None]] = []
    for ft in fuel_types:
        try:
            if fuel_system == "sb40":
                from pyroswarm.fire.sb40 import code_of_name

                parsed.append((code_of_name(ft), 0.0, 0.0))
            else:
                parsed.append(parse_fuel_name(ft))
        except KeyError:
            raise InputError(
                f"generator: unknown fuel type {ft!r} (expected FBP names like C-2, O-1a, M-1 (50 PC))"
            ) from None
    n = rows * cols
    fields = np.stack([_smooth_field(rng, rows, cols, patch_cells) for _ in parsed])
    pick = np.argmax(fields, axis=0).reshape(-1)
    fuel = np.array([p[0] for p in parsed], dtype=np.int16)[pick]
    pc = np.array([p[1] if p[1] is not None else DEFAULT_PC_PCT for p in parsed])[pick]
    pdf = np.array([p[2] if p[2] is not None else DEFAULT_PDF_PCT for p in parsed])[pick]
    if nonfuel_fraction > 0:
        nf_field = _smooth_field(rng, rows, cols, patch_cells).reshape(-1)
        fuel = np.where(
            nf_field < np.quantile(nf_field, nonfuel_fraction), 99 if fuel_system == "sb40" else 19, fuel
        ).astype(np.int16)
    elev = np.zeros(n)
    slope = np.zeros(n)
    aspect = np.zeros(n)
    if relief_m > 0:
        z = _smooth_field(rng, rows, cols, max(patch_cells * 3, 4.0)) * relief_m + 1000.0
        slope, aspect = slope_aspect(z, cell_size_m)
        slope, aspect, elev = slope.reshape(-1), aspect.reshape(-1), z.reshape(-1)
    return Landscape(
        name=name or f"patchy-{rows}x{cols}",
        rows=rows,
        cols=cols,
        cell_size_m=cell_size_m,
        fuel=fuel,
        pc_pct=pc,
        pdf_pct=pdf,
        gfl_kg_m2=np.full(n, DEFAULT_GFL_KG_M2),
        curing_pct=np.full(n, DEFAULT_CURING_PCT),
        slope_pct=np.round(slope),
        aspect_deg=np.round(aspect),
        elev_m=elev,
        value=np.ones(n),
        fuel_system=fuel_system,
    )


VALUE_SUFFIXES = {".asc": "an ESRI ASCII grid", ".tif": "a GeoTIFF raster", ".tiff": "a GeoTIFF raster"}


def read_values(path: str | Path, lsc: Landscape, value_max: float = 1000.0) -> np.ndarray:
    """float [cell]: the value of each cell from a values grid (ESRI ASCII .asc or GeoTIFF .tif) of the
    landscape's shape, in units of an ordinary fuel cell (1), each in [0, value_max]. A NODATA cell is
    worth 0 where the landscape has no fuel (it never burns) and is an error where it has fuel. Only
    the shape is checked against the landscape, not the header's cell size or corner. Every fault is
    a one-line InputError naming the file (and the row and col of the first bad cell)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VALUE_SUFFIXES:
        raise InputError(
            f"{path}: expected an ESRI ASCII grid (.asc) or a GeoTIFF (.tif), got a file named {path.name!r}"
        )
    io.check_input_file(path, VALUE_SUFFIXES[suffix])  # refuses a pipe or folder before any open
    grid = io.read_ascii_grid(path) if suffix == ".asc" else io.read_geotiff_grid(path)
    if grid.data.shape != (lsc.rows, lsc.cols):
        raise InputError(
            f"{path}: values grid is {grid.data.shape[0]}x{grid.data.shape[1]} (rows x cols), "
            f"expected {lsc.rows}x{lsc.cols} as the landscape {lsc.name}"
        )
    vals = grid.data.reshape(-1).astype(np.float64)
    if grid.nodata is not None:
        missing = vals == grid.nodata
        bad = missing & lsc.burnable
        if bad.any():
            r, c = lsc.rc(int(np.flatnonzero(bad)[0]) + 1)
            raise InputError(
                f"{path}: NODATA at row {r}, col {c}, a cell with fuel; give every burnable cell a "
                f"value (NODATA is read as 0 on non-fuel cells only)"
            )
        vals = np.where(missing, 0.0, vals)
    bad = ~np.isfinite(vals) | (vals < 0) | (vals > value_max)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        r, c = lsc.rc(k + 1)
        raise InputError(
            f"{path}: values must be numbers in [0, {value_max:g}] (units of an ordinary fuel cell), "
            f"got {vals[k]:g} at row {r}, col {c}"
        )
    return vals


COMMUNITY_MIN_DISTANCE = 5.0  # cells, centre to centre: no community cell is nearer than this to an ignition
_COMMUNITY_STREAM = 0x76616C  # the communities' own random stream of the generator's seed (fuel draws unchanged)


def _centre(lsc: Landscape, centres, k: int, open_: np.ndarray, cells: int) -> int:
    """The flat cell of the k-th given community centre, checked: on the grid and open (burnable, far
    enough from the ignitions, not in or beside an earlier cluster)."""
    r, c = (int(v) for v in centres[k])
    if not (r < lsc.rows and c < lsc.cols):
        raise InputError(f"landscape.community_rc [{r}, {c}] is off the {lsc.rows}x{lsc.cols} grid")
    s = r * lsc.cols + c
    if not open_[s]:
        why = (
            "has no fuel"
            if not lsc.burnable[s]
            else f"is within {COMMUNITY_MIN_DISTANCE:g} cells of an ignition or beside an earlier community"
        )
        raise InputError(f"landscape.community_rc [{r}, {c}] {why}: a community grows from an open burnable cell")
    return s


def place_communities(
    lsc: Landscape,
    ignitions,
    count: int,
    cells: int,
    value: float,
    seed: int,
    base: np.ndarray | None = None,
    centres=None,
) -> np.ndarray:
    """float [cell]: `base` (default lsc.value) with `count` clusters of `cells` burnable cells set to
    `value` each. Clusters are drawn from `seed` (the landscape's generator seed, on a stream of its
    own): each grows from a random seed cell by taking, one at a time, the open cell nearest that seed
    among the cells beside the cluster (4-neighbours; ties at random), so it is compact. Every cluster
    cell is burnable, at least COMMUNITY_MIN_DISTANCE cells from every ignition cell (1-based ids of
    `ignitions`), and neither in nor beside (8-neighbours) another cluster, so the clusters stay apart.
    `centres` ([(row, col), ...], one per cluster, `landscape.community_rc`): the clusters grow from
    these cells instead, in this order, each of which must be open. InputError if the landscape has no
    room for them."""
    rows, cols = lsc.rows, lsc.cols
    out = np.array(lsc.value if base is None else base, dtype=np.float64, copy=True)
    if count <= 0:
        return out
    rr, cc = np.divmod(np.arange(rows * cols), cols)
    open_ = lsc.burnable.copy()
    for cid in ignitions:
        r, c = lsc.rc(int(cid))
        open_ &= (rr - r) ** 2 + (cc - c) ** 2 >= COMMUNITY_MIN_DISTANCE**2
    rng = np.random.default_rng([int(seed), _COMMUNITY_STREAM])
    tie = rng.random(rows * cols)  # one random order for ties, drawn once
    placed = 0
    while placed < count:
        if centres is not None:
            s = _centre(lsc, centres, placed, open_, cells)
            sr, sc = divmod(s, cols)
            starts = None
        else:
            starts = np.flatnonzero(open_)
        if starts is not None and starts.size == 0:
            raise InputError(
                f"landscape.communities: no room for {count} clusters of {cells} burnable cells at "
                f"least {COMMUNITY_MIN_DISTANCE:g} cells from every ignition and apart from each "
                f"other on the {rows}x{cols} landscape (placed {placed}); ask for fewer or smaller"
            )
        if starts is not None:
            s = int(rng.choice(starts))
            sr, sc = divmod(s, cols)
        cluster: list[int] = []
        heap, seen = [(0, tie[s], s)], {s}
        while heap and len(cluster) < cells:
            _, _, k = heapq.heappop(heap)
            cluster.append(k)
            r, c = divmod(k, cols)
            for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
                j = nr * cols + nc
                if 0 <= nr < rows and 0 <= nc < cols and open_[j] and j not in seen:
                    seen.add(j)
                    heapq.heappush(heap, ((nr - sr) ** 2 + (nc - sc) ** 2, tie[j], j))
        if len(cluster) < cells and centres is not None:
            raise InputError(
                f"landscape.community_rc: the open burnable patch around row {sr}, col {sc} has "
                f"{len(cluster)} cells, fewer than community_cells ({cells})"
            )
        if len(cluster) < cells:
            # the seed's open patch is smaller than a cluster (growth took all of it): closed for good
            open_[cluster] = False
            continue
        out[cluster] = value
        for k in cluster:  # the cluster and its ring are closed to later clusters
            r, c = divmod(k, cols)
            open_.reshape(rows, cols)[max(0, r - 1) : r + 2, max(0, c - 1) : c + 2] = False
        placed += 1
    return out
