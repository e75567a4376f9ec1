"""Landscapes: per-cell FBP fuel and terrain, read from Cell2Fire instance folders or generated.

Cells are numbered as in Cell2Fire: 1-based, row-major from the top-left (north-west) cell,
`id = row * cols + col + 1`. Every per-cell array here is flat, axis [cell] (length rows * cols,
row-major), so `arr.reshape(rows, cols)` is the map with north at the top.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from pyroswarm.errors import InputError
from pyroswarm.fire import io

# cffdrs-fire's numeric FBP fuel codes (cffdrs.cffbps documentation of `fuel_type`).
FUEL_CODES: dict[str, int] = {
    "C1": 1,
    "C2": 2,
    "C3": 3,
    "C4": 4,
    "C5": 5,
    "C6": 6,
    "C7": 7,
    "D1": 8,
    "D2": 9,
    "M1": 10,
    "M2": 11,
    "M3": 12,
    "M4": 13,
    "O1A": 14,
    "O1B": 15,
    "S1": 16,
    "S2": 17,
    "S3": 18,
    "NF": 19,
    "WA": 20,
}
FUEL_NAMES: dict[int, str] = {
    1: "C-1",
    2: "C-2",
    3: "C-3",
    4: "C-4",
    5: "C-5",
    6: "C-6",
    7: "C-7",
    8: "D-1",
    9: "D-2",
    10: "M-1",
    11: "M-2",
    12: "M-3",
    13: "M-4",
    14: "O-1a",
    15: "O-1b",
    16: "S-1",
    17: "S-2",
    18: "S-3",
    19: "NF",
    20: "WA",
}
NONFUEL_CODES = (19, 20)
# "fbp": the Canadian FBP system (cffdrs); "sb40": Scott & Burgan's 40 models (LANDFIRE FBFM40) and
# Anderson's 13, by Behave's Rothermel model (pyroswarm.fire.sb40)
FUEL_SYSTEMS = ("fbp", "sb40")
GRASS_CODES = (14, 15)

# Defaults of Cell2Fire's data generator, as seen in the bundled Data.csv files.
DEFAULT_GFL_KG_M2 = 0.35
DEFAULT_CURING_PCT = 60.0
# Mixedwood shares of generated landscapes (`homogeneous`, `generate_patchy`) whose fuel names give none.
# Instance folders do not use them: there a name without '(NN PC)' reads as Cell2Fire reads it (0).
DEFAULT_PC_PCT = 50.0
DEFAULT_PDF_PCT = 35.0
DEFAULT_LAT, DEFAULT_LON = 51.621244, -115.608378

BUNDLED = ("Sub20x20", "Sub40x40", "400cellsC1")
# bundled LANDFIRE clips (fuel_system "sb40"); kept apart from BUNDLED, the Cell2Fire FBP instances that
# random suites and training data draw from
BUNDLED_SB40 = ("worcester-vt-lf",)


def has_fuel(fuel: np.ndarray, fuel_system: str = "fbp") -> np.ndarray:
    """bool [cell]: which codes of a fuel system's grid burn."""
    if fuel_system == "sb40":
        from pyroswarm.fire.sb40 import BURNABLE

        return np.isin(fuel, BURNABLE)
    return ~np.isin(fuel, NONFUEL_CODES)


def parse_fuel_name(name: str) -> tuple[int, float | None, float | None]:
    """Fuel type name -> (cffdrs code, percent conifer or None, percent dead fir or None).

    Accepts the names of Cell2Fire's lookup tables and Data.csv ('C-2', 'O1a', 'M-1 (25 PC)',
    'M-3/M-4 (05 PDF)', 'Non-fuel', 'NF'). Mixed 'X/Y' types take the first (leafless) type.
    """
    text = name.strip()
    if text.lower().replace("-", "").replace(" ", "") in ("nonfuel", "nf", "na", "water", "wa"):
        return (20 if text.lower() in ("water", "wa") else 19), None, None
    pc = pdf = None
    m = re.search(r"\((\d+)\s*(PC|PDF)\)", text, flags=re.I)
    if m:
        if m.group(2).upper() == "PC":
            pc = float(m.group(1))
        else:
            pdf = float(m.group(1))
        text = text[: m.start()]
    key = text.split("/")[0].replace("-", "").replace(" ", "").upper()
    if key not in FUEL_CODES:
        raise KeyError(name)
    return FUEL_CODES[key], pc, pdf


@dataclass(frozen=True, eq=False)
class Landscape:
    """A gridded FBP landscape. Per-cell arrays have axis [cell], length rows * cols (row-major).

    fuel :: cffdrs fuel code (1..18 burnable, 19 non-fuel, 20 water)
    pc_pct, pdf_pct :: percent conifer / dead fir (mixedwood types)
    gfl_kg_m2 :: grass fuel load; curing_pct :: grass curing (O-1a/O-1b)
    slope_pct :: ground slope, percent; aspect_deg :: slope azimuth as Cell2Fire's `saz`
    elev_m :: elevation; value :: burn cost weight of each cell, in ordinary fuel cells (default 1; a
    scenario's landscape.values and communities set it, `pyroswarm.mission.world.build_world`)
    nodata :: bool [cell], the cells Forest.asc marks NODATA (no fuel data; non-fuel here), or None
    """

    name: str
    rows: int
    cols: int
    cell_size_m: float
    fuel: np.ndarray
    pc_pct: np.ndarray
    pdf_pct: np.ndarray
    gfl_kg_m2: np.ndarray
    curing_pct: np.ndarray
    slope_pct: np.ndarray
    aspect_deg: np.ndarray
    elev_m: np.ndarray
    value: np.ndarray
    lat: float = DEFAULT_LAT
    lon: float = DEFAULT_LON
    folder: Path | None = None
    # where the grid lies: its lower-left corner in map units (ESRI ASCII xllcorner/yllcorner, or a
    # GeoTIFF's transform) and its coordinate system as the folder gives it (Forest.prj's text, or a
    # GeoTIFF's WKT); generated landscapes lie at (0, 0) with no coordinate system
    xll: float = 0.0
    yll: float = 0.0
    crs_text: str | None = None
    _classes: dict = field(default_factory=dict, repr=False)
    nodata: np.ndarray | None = None
    # "fbp": `fuel` holds cffdrs FBP codes; "sb40": LANDFIRE FBFM40 / Anderson codes, spread by
    # Behave's Rothermel model (`pyroswarm.fire.sb40`)
    fuel_system: str = "fbp"
    # sb40 only: the canopy layers an instance folder gives (`CANOPY_GRIDS`), each float [cell] in its
    # physical unit (cc %, ch and cbh m, cbd kg/m3), 0 where the grid is NODATA; None without any
    canopy: dict[str, np.ndarray] | None = field(default=None, repr=False)

    def __post_init__(self):
        n = self.rows * self.cols
        for name in (
            "fuel",
            "pc_pct",
            "pdf_pct",
            "gfl_kg_m2",
            "curing_pct",
            "slope_pct",
            "aspect_deg",
            "elev_m",
            "value",
        ):
            arr = getattr(self, name)
            if arr.shape != (n,):
                raise InputError(f"landscape {self.name}: {name} must have {n} cells, got shape {arr.shape}")
            if not np.isfinite(arr).all():  # FBP would turn a nan into a zero rate without a word
                k = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise InputError(f"landscape {self.name}: {name} must be finite, got {arr[k]} at cell {k + 1}")
        if self.nodata is not None and self.nodata.shape != (n,):
            raise InputError(f"landscape {self.name}: nodata must have {n} cells, got shape {self.nodata.shape}")
        if self.cell_size_m <= 0:
            raise InputError(f"landscape {self.name}: cell_size_m must be positive, got {self.cell_size_m}")
        if self.fuel_system not in FUEL_SYSTEMS:
            raise InputError(
                f"landscape {self.name}: fuel_system must be one of {', '.join(FUEL_SYSTEMS)}, got {self.fuel_system!r}"
            )

    @property
    def n_cells(self) -> int:
        return self.rows * self.cols

    @property
    def burnable(self) -> np.ndarray:
        """bool [cell]: the cell has fuel."""
        return has_fuel(self.fuel, self.fuel_system)

    def fuel_name(self, code: int) -> str:
        """The name of a fuel code of this landscape's system ('C-2', 'NF'; 'GR2', 'NB1')."""
        if self.fuel_system == "sb40":
            from pyroswarm.fire.sb40 import CODE_NAMES

            return CODE_NAMES.get(int(code), str(code))
        return FUEL_NAMES.get(int(code), str(code))

    def cell_id(self, row: int, col: int) -> int:
        """1-based Cell2Fire id of (row, col)."""
        return row * self.cols + col + 1

    def rc(self, cell_id: int) -> tuple[int, int]:
        """(row, col) of a 1-based Cell2Fire id."""
        return divmod(cell_id - 1, self.cols)

    def check_ignition(self, cell_id: int, where: str = "ignition") -> int:
        """Validate a 1-based ignition id; returns the 0-based flat index."""
        if not 1 <= cell_id <= self.n_cells:
            raise InputError(f"{where}: cell {cell_id} is out of range for {self.name} (expected 1..{self.n_cells})")
        if not self.burnable[cell_id - 1]:
            r, c = self.rc(cell_id)
            if self.nodata is not None and self.nodata[cell_id - 1]:
                raise InputError(
                    f"{where}: cell {cell_id} (row {r}, col {c}) of {self.name} is NODATA in its "
                    f"fuel grid (no fuel data); pick a burnable cell"
                )
            raise InputError(
                f"{where}: cell {cell_id} (row {r}, col {c}) of {self.name} is non-fuel "
                f"({self.fuel_name(self.fuel[cell_id - 1])}); pick a burnable cell"
            )
        return cell_id - 1

    def cell_classes(self) -> tuple[np.ndarray, np.ndarray]:
        """Cells with identical FBP inputs share a class, so FBP runs once per class.

        Returns (class_of_cell [cell], representative cell of each class [class]).
        """
        if "classes" not in self._classes:
            # mixed-radix code of the per-column value ranks; constant columns are skipped, so a
            # homogeneous 1000x1000 landscape costs two passes, not a 2-D unique over 7 columns
            code = np.zeros(self.n_cells, dtype=np.int64)
            span = 1  # code < span
            # an sb40 landscape's canopy layers are inputs of its crown fire (pyroswarm.fire.sb40)
            layers = tuple(self.canopy[k] for k in sorted(self.canopy)) if self.canopy else ()
            for col in (
                self.fuel,
                self.pc_pct,
                self.pdf_pct,
                self.gfl_kg_m2,
                self.curing_pct,
                self.slope_pct,
                self.aspect_deg,
                *layers,
            ):
                if (col == col[0]).all():
                    continue
                vals, inv = np.unique(col, return_inverse=True)
                if span * len(vals) >= 2**62:  # renumber only when the code would overflow int64
                    uniq, code = np.unique(code, return_inverse=True)
                    code, span = code.reshape(-1), len(uniq)
                code = code * len(vals) + inv.reshape(-1)
                span *= len(vals)
            _, first, inverse = np.unique(code, return_index=True, return_inverse=True)
            self._classes["classes"] = (inverse.reshape(-1).astype(np.int32), first.astype(np.int64))
        return self._classes["classes"]

    def resolve(self, relpath: str | Path) -> Path:
        """A path given relative to the instance folder (as Cell2Fire's `Weathers/Weather5.csv`)."""
        p = Path(relpath)
        if not p.is_absolute() and self.folder is not None and (self.folder / p).exists():
            return self.folder / p
        return p


def bundled_instance_dir(name: str) -> Path:
    """Folder of a bundled Cell2Fire instance (package data)."""
    root = resources.files("pyroswarm.fire") / "instances"
    return Path(str(root / name))


# The grids of an instance folder. Cell2Fire's binary reads Forest.asc (its header) and Data.csv; when a
# folder has no Data.csv, Cell2Fire's data generator (DataGeneratorC.py) writes one from Forest.asc,
# elevation.asc, saz.asc and slope.asc. Those are the grids pyroswarm reads, each for the Data.csv
# column it fills; every other grid in the folder is named on stderr as ignored.
TERRAIN_GRIDS = (("elevation", "elev"), ("slope", "ps"), ("saz", "saz"))
IGNORED_GRIDS = {
    "aspect": "Cell2Fire reads the slope azimuth from saz.asc only (copy it to saz.asc to use it)",
    # the generator lists cur.asc but stores its values only under the name curing.asc, which it
    # never opens: grass curing comes from Data.csv's cur column, else 60 %
    "cur": "Cell2Fire's data generator does not use its values (give curing in Data.csv's cur column)",
    "curing": "Cell2Fire's data generator does not use its values (give curing in Data.csv's cur column)",
    "values": "Cell2Fire does not read it; a scenario reads a values grid through its landscape.values key",
}
GRID_SUFFIXES = (".asc", ".tif", ".tiff")

# What each Data.csv column pyroswarm reads may hold: (lowest, highest, meaning and unit). Checked where a
# value is given; per-cell columns on cells with fuel only, as no rate is computed elsewhere (and
# Cell2Fire's data generator writes the grids' NODATA value, e.g. -9999, on cells without fuel data).
DATA_RANGES: dict[str, tuple[float, float, str]] = {
    # FBP caps the slope effect at 70 %, but real slope grids pass 1000 % on cliffs: the bound is
    # there to catch NODATA markers such as -9999 and 65535, not steep ground
    "ps": (0.0, 10000.0, "slope, %"),
    "saz": (0.0, 360.0, "slope azimuth, degrees"),
    "elev": (-500.0, 9000.0, "elevation, m"),
    "gfl": (0.0, 10.0, "grass fuel load, kg/m2"),
    "cur": (0.0, 100.0, "grass curing, %"),
    "pc": (0.0, 100.0, "percent conifer"),
    "pdf": (0.0, 100.0, "percent dead balsam fir"),
    "lat": (-90.0, 90.0, "latitude, degrees"),
    "lon": (-180.0, 180.0, "longitude, degrees"),
}
# columns the binary parses with C++ std::stoi, which keeps the integer part ("12.7" is 12)
_INTEGER_KEYS = ("ps", "saz", "elev", "cur", "pc", "pdf")
_WARNED: set[str] = set()  # warnings already printed by this process (a folder is often loaded many times)


def load_instance(name_or_dir: str | Path, fuel_system: str = "fbp") -> Landscape:
    """Read a Cell2Fire instance folder as the Cell2Fire binary does, or a bundled instance by name.

    Fuel comes from `Forest.asc` through `fbp_lookup_table.csv`. Per-cell inputs come from `Data.csv`
    when it exists, because that is the file the binary reads (in the bundled Sub40x40 it holds slope
    for the first 400 cells only, and the reference runs reflect that). A terrain column Data.csv lacks
    (or all of them, without Data.csv) comes from `elevation.asc`, `slope.asc`, `saz.asc`, the grids
    Cell2Fire's data generator reads, else flat ground. Percent conifer (M-1/M-2) and dead fir
    (M-3/M-4) come from Data.csv's `pc`/`pdf`, else from the lookup name ('M-1 (25 PC)'), else 0, as
    the binary reads an empty field. With fuel_system "sb40" the fuel grid's values are LANDFIRE FBFM40
    (or Anderson) codes themselves, read from `Forest.asc` or else `fbfm40.asc` (either may be a
    GeoTIFF), with no lookup table; a NODATA cell is non-burnable. An sb40 folder may also give LANDFIRE's
    layers by their names (`slope`, `aspect`, `elevation`, `CANOPY_GRIDS`), each on the fuel grid's cells
    and coordinate system, and no grid twice (`_one_grid`). Any grid may be a single-band
    GeoTIFF instead (`Forest.tif`, ...; read with rasterio, an optional extra); an .asc is taken first
    where both exist. Other grids in
    the folder are named on stderr as ignored. A value out of its physical range (`DATA_RANGES`), not
    finite, or a grid of another shape than Forest.asc, is an InputError naming the file and cell.
    """
    text = str(name_or_dir)
    folder = Path(text)
    if isinstance(name_or_dir, str) and text in BUNDLED + BUNDLED_SB40:  # a bare bundled name: never a folder
        folder = bundled_instance_dir(text)
    elif not folder.is_dir():
        raise InputError(
            f"instance {text!r}: not a folder and not a bundled instance "
            f"(bundled: {', '.join(BUNDLED)}; LANDFIRE, fuel_system sb40: {', '.join(BUNDLED_SB40)})"
        )
    if fuel_system not in FUEL_SYSTEMS:
        raise InputError(f"fuel_system: expected one of {', '.join(FUEL_SYSTEMS)}, got {fuel_system!r}")
    if fuel_system == "sb40":
        return _load_sb40(folder, text)
    lookup_path = folder / "fbp_lookup_table.csv"
    found = io.read_grid(folder, "Forest")
    if found is None:
        landfire = any((folder / f"fbfm40{ext}").exists() for ext in GRID_SUFFIXES)
        raise InputError(
            f"{folder / 'Forest.asc'}: missing; a Cell2Fire instance folder needs Forest.asc (or a "
            f"GeoTIFF Forest.tif) and fbp_lookup_table.csv"
            + ("; its fbfm40 grid of LANDFIRE codes needs fuel_system sb40" if landfire else "")
        )
    if not lookup_path.exists():
        raise InputError(
            f"{lookup_path}: missing; a Cell2Fire instance folder needs Forest.asc and "
            f"fbp_lookup_table.csv (a grid of LANDFIRE FBFM40 codes needs fuel_system sb40)"
        )
    forest_path, forest = found
    lookup = io.read_fbp_lookup(lookup_path)
    rows, cols = forest.data.shape
    n = rows * cols
    codes_grid = forest.data.reshape(-1)
    fuel = np.full(n, 19, dtype=np.int16)
    nodata = np.zeros(n, dtype=bool)
    pc = np.zeros(n)  # Cell2Fire reads an empty pc / pdf field as 0
    pdf = np.zeros(n)
    for value in np.unique(codes_grid):
        mask = codes_grid == value
        if forest.nodata is not None and value == forest.nodata:
            nodata |= mask
            continue
        if not np.isfinite(value) or value != np.round(value):
            r, c = divmod(int(np.flatnonzero(mask)[0]), cols)
            raise InputError(f"{forest_path}: fuel codes must be integers, got {value:g} (first at row {r}, col {c})")
        if abs(value) > io.INT_MAX:
            r, c = divmod(int(np.flatnonzero(mask)[0]), cols)
            raise InputError(
                f"{forest_path}: fuel code {value:g} (first at row {r}, col {c}) is not a code of "
                f"{lookup_path.name} (codes are integers below 2**63)"
            )
        iv = int(value)
        if iv not in lookup:
            first = int(np.flatnonzero(mask)[0])
            r, c = divmod(first, cols)
            raise InputError(f"{forest_path}: fuel code {iv} (first at row {r}, col {c}) is not in {lookup_path.name}")
        try:
            code, cpc, cpdf = parse_fuel_name(lookup[iv])
        except KeyError:
            raise InputError(
                f"{lookup_path}: fuel type {lookup[iv]!r} of grid value {iv} is not an FBP "
                f"fuel type (expected C-1..C-7, D-1, D-2, M-1..M-4, O-1a, O-1b, S-1..S-3, "
                f"Non-fuel)"
            ) from None
        fuel[mask] = code
        if cpc is not None:
            pc[mask] = cpc
        if cpdf is not None:
            pdf[mask] = cpdf
    return _with_terrain(folder, text, forest_path, forest, fuel, pc, pdf, nodata, "fbp")


# An sb40 folder's grids, by the Data.csv column they fill: Cell2Fire's names and LANDFIRE's (`aspect`, as
# LANDFIRE's Asp product: degrees, the downslope azimuth, the same quantity as Cell2Fire's saz)
SB40_TERRAIN_STEMS = {"elev": ("elevation",), "ps": ("slope",), "saz": ("saz", "aspect")}
# LANDFIRE's canopy layers: stem -> (the factor from LANDFIRE's stored integers to the unit, highest value
# in that unit, meaning and unit). LANDFIRE stores CH and CBH in m x 10 and CBD in kg/m3 x 100 (each
# product's metadata says so); the grids are read as LANDFIRE distributes them.
CANOPY_GRIDS: dict[str, tuple[float, float, str]] = {
    "cc": (1.0, 100.0, "canopy cover, %"),
    "ch": (0.1, 100.0, "canopy height, m (stored as m x 10)"),
    "cbh": (0.1, 100.0, "canopy base height, m (stored as m x 10)"),
    "cbd": (0.01, 2.0, "canopy bulk density, kg/m3 (stored as kg/m3 x 100)"),
}
LANDFIRE_FLAT_ASPECT = -1.0  # LANDFIRE's Asp value for slopes of 2 degrees or less


def _one_grid(folder: Path, stems: tuple[str, ...]) -> tuple[Path, io.AsciiGrid] | None:
    """The one grid file of any of `stems` (.asc, .tif, .tiff) in an sb40 folder; two such files (a
    Cell2Fire and a LANDFIRE name, or an .asc beside a .tif) are an InputError, not a silent pick."""
    found = [folder / f"{stem}{ext}" for stem in stems for ext in GRID_SUFFIXES if (folder / f"{stem}{ext}").exists()]
    if len(found) > 1:
        raise InputError(f"{found[1]}: both {found[0].name} and {found[1].name} give the same grid; keep one of them")
    if not found:
        return None
    p = found[0]
    return p, (io.read_ascii_grid(p) if p.suffix == ".asc" else io.read_geotiff_grid(p))


def _same_crs(a: str, b: str) -> bool:
    if a == b:
        return True
    try:
        from rasterio.crs import CRS

        return CRS.from_wkt(a) == CRS.from_wkt(b)
    except Exception:  # noqa: BLE001  (a WKT rasterio cannot parse: the texts differ, so they differ)
        return False


def _check_same_grid(path: Path, grid: io.AsciiGrid, forest_path: Path, forest: io.AsciiGrid) -> None:
    """InputError unless a grid lies exactly on the fuel grid: shape, cell size, corner and, where both
    carry one (GeoTIFFs), coordinate system."""
    rows, cols = forest.data.shape
    if grid.data.shape != (rows, cols):
        raise InputError(
            f"{path}: grid is {grid.data.shape[0]}x{grid.data.shape[1]} (rows x cols), expected "
            f"{rows}x{cols} as {forest_path.name}"
        )
    tol = 1e-6 * forest.cellsize
    if (
        abs(grid.cellsize - forest.cellsize) > tol
        or abs(grid.xll - forest.xll) > tol
        or abs(grid.yll - forest.yll) > tol
    ):
        raise InputError(
            f"{path}: grid has cell size {grid.cellsize:g} and lower-left corner ({grid.xll:.6g}, "
            f"{grid.yll:.6g}), expected {forest.cellsize:g} and ({forest.xll:.6g}, {forest.yll:.6g}) "
            f"as {forest_path.name}"
        )
    if (grid.crs_text is None) != (forest.crs_text is None) and path.suffix != ".asc" and forest_path.suffix != ".asc":
        has, lacks = (path.name, forest_path.name) if grid.crs_text else (forest_path.name, path.name)
        raise InputError(f"{path}: {has} has a coordinate system and {lacks} has none; give both the same one")
    if grid.crs_text is not None and forest.crs_text is not None and not _same_crs(grid.crs_text, forest.crs_text):
        raise InputError(
            f"{path}: coordinate system {_crs_name(grid.crs_text)}, expected {_crs_name(forest.crs_text)} "
            f"as {forest_path.name}"
        )


def _crs_name(wkt: str) -> str:
    """A coordinate system's short name (EPSG:5070) where rasterio can say, else the WKT's first name."""
    try:
        from rasterio.crs import CRS

        crs = CRS.from_wkt(wkt)
        return crs.to_string() if crs.to_epsg() is not None else repr(wkt.split('"')[1])
    except Exception:  # noqa: BLE001
        m = re.search(r'"([^"]*)"', wkt)
        return repr(m.group(1)) if m else "(unnamed)"


def _read_canopy(
    folder: Path, forest_path: Path, forest: io.AsciiGrid, burnable: np.ndarray
) -> dict[str, np.ndarray] | None:
    """The canopy layers (`CANOPY_GRIDS`) an sb40 folder gives, in their units; None if it gives none."""
    out = {}
    cols = forest.data.shape[1]
    for stem, (scale, hi, what) in CANOPY_GRIDS.items():
        found = _one_grid(folder, (stem,))
        if found is None:
            continue
        p, g = found
        _check_same_grid(p, g, forest_path, forest)
        vals = g.data.reshape(-1).astype(np.float64)
        if g.nodata is not None:
            vals = np.where(vals == g.nodata, 0.0, vals)  # no canopy data: no canopy
        vals = vals * scale
        bad = burnable & ((vals < 0) | (vals > hi))
        if bad.any():
            r, c = divmod(int(np.flatnonzero(bad)[0]), cols)
            raise InputError(
                f"{p}: values must be in 0..{hi / scale:g} ({what}), got {vals[r * cols + c] / scale:g} "
                f"at row {r}, col {c}"
            )
        out[stem] = vals
    return out or None


def _load_sb40(folder: Path, text: str) -> Landscape:
    """An instance folder whose fuel grid holds FBFM40 / Anderson codes (`load_instance`)."""
    from pyroswarm.fire.sb40 import check_codes

    found = _one_grid(folder, ("Forest", "fbfm40"))
    if found is None:
        raise InputError(
            f"{folder / 'Forest.asc'}: missing; an sb40 instance folder needs a fuel grid of FBFM40 "
            f"codes, Forest.asc or fbfm40.asc (or a GeoTIFF Forest.tif / fbfm40.tif)"
        )
    forest_path, forest = found
    codes = forest.data.reshape(-1).astype(np.float64)
    nodata = np.zeros(codes.shape, dtype=bool) if forest.nodata is None else codes == forest.nodata
    codes = np.where(nodata, 99.0, codes)  # NB9, bare ground: no fuel data burns nowhere
    cols = forest.data.shape[1]
    bad = ~np.isfinite(codes) | (codes != np.round(codes))
    if bad.any():
        r, c = divmod(int(np.flatnonzero(bad)[0]), cols)
        raise InputError(
            f"{forest_path}: fuel codes must be integers, got {codes[r * cols + c]:g} (first at row {r}, col {c})"
        )
    check_codes(codes, str(forest_path), cols)
    n = codes.size
    fuel = codes.astype(np.int16)
    grids = {}
    for key, stems in SB40_TERRAIN_STEMS.items():
        got = _one_grid(folder, stems)
        if got is not None:
            _check_same_grid(*got, forest_path, forest)
            if key == "saz":  # LANDFIRE's flat mark: as north, as FlamMap reads it (slopes are 2 degrees or less)
                data = got[1].data
                got = (
                    got[0],
                    io.AsciiGrid(
                        np.where(data == LANDFIRE_FLAT_ASPECT, 0.0, data),
                        got[1].cellsize,
                        got[1].xll,
                        got[1].yll,
                        got[1].nodata,
                        got[1].crs_text,
                    ),
                )
        grids[key] = got
    canopy = _read_canopy(folder, forest_path, forest, has_fuel(fuel, "sb40"))
    return _with_terrain(
        folder, text, forest_path, forest, fuel, np.zeros(n), np.zeros(n), nodata, "sb40", grids=grids, canopy=canopy
    )


def _with_terrain(
    folder: Path,
    text: str,
    forest_path: Path,
    forest,
    fuel: np.ndarray,
    pc: np.ndarray,
    pdf: np.ndarray,
    nodata: np.ndarray,
    fuel_system: str,
    grids: dict | None = None,
    canopy: dict | None = None,
) -> Landscape:
    """The landscape of a fuel grid, with the folder's terrain and per-cell data (`load_instance`).
    `grids` (sb40): each terrain column's grid, found and checked already (None: none), in place of
    the Cell2Fire names TERRAIN_GRIDS."""
    rows, cols = forest.data.shape
    n = rows * cols
    burnable = has_fuel(fuel, fuel_system)
    gfl = np.full(n, DEFAULT_GFL_KG_M2)
    cur = np.full(n, DEFAULT_CURING_PCT)
    slope = np.zeros(n)
    aspect = np.zeros(n)
    elev = np.zeros(n)
    lat, lon = DEFAULT_LAT, DEFAULT_LON
    arrays = {"elev": elev, "ps": slope, "saz": aspect, "gfl": gfl, "cur": cur, "pc": pc, "pdf": pdf}
    data_path = folder / "Data.csv"
    given: dict[str, np.ndarray] = {}  # Data.csv column -> its values, nan where the field is empty
    if data_path.exists():
        given = io.read_data_csv(data_path, n, DATA_RANGES)
        for key, arr in arrays.items():
            vals = given.get(key)
            if vals is None:
                continue
            ok = ~np.isnan(vals)
            if key in ("ps", "saz", "elev"):
                arr[:] = np.where(ok, vals, 0.0)  # Cell2Fire reads an empty field as 0
            else:
                arr[ok] = vals[ok]  # empty: the default above (pc/pdf: the lookup name's, else 0)
        for key in ("lat", "lon"):
            vals = given.get(key)
            if vals is not None and np.isfinite(vals).any():
                if key == "lat":
                    lat = float(vals[np.isfinite(vals)][0])
                else:
                    lon = float(vals[np.isfinite(vals)][0])
    read_grids = {}  # Data.csv column -> the grid file its values came from
    misfits: list[str] = []
    for stem, key in TERRAIN_GRIDS:
        if key in given:  # Data.csv gives it, as the binary reads it; a grid of another shape is named
            shape = _grid_shape(folder, stem)
            if shape is not None and shape[1] != (rows, cols):
                # Cell2Fire's own Sub40x40 ships 20x20 slope and saz grids beside its 40x40 forest, so this
                # is a warning, not an error: the grid is not read either way
                misfits.append(
                    f"{shape[0]}: ignored; Data.csv gives its values, and the grid is "
                    f"{shape[1][0]}x{shape[1][1]}, not {rows}x{cols} as {forest_path.name}"
                )
            continue
        grid = io.read_grid(folder, stem) if grids is None else grids.get(key)
        if grid is None:
            continue
        p, g = grid
        if g.data.shape != (rows, cols):
            raise InputError(
                f"{p}: grid is {g.data.shape[0]}x{g.data.shape[1]} (rows x cols), expected "
                f"{rows}x{cols} as {forest_path.name}"
            )
        vals = g.data.reshape(-1)
        if g.nodata is not None:
            vals = np.where(vals == g.nodata, 0.0, vals)
        bad = ~np.isfinite(vals)
        if bad.any():
            r, c = divmod(int(np.flatnonzero(bad)[0]), cols)
            raise InputError(
                f"{p}: values must be finite numbers, got {vals[r * cols + c]} (first at row {r}, col {c})"
            )
        arrays[key][:] = vals
        read_grids[key] = p
    _check_ranges(data_path, given, read_grids, arrays, burnable, cols)
    for key in _INTEGER_KEYS:
        if key in given or key in read_grids:
            np.trunc(arrays[key], out=arrays[key])
    crs = forest.crs_text
    prj = forest_path.with_suffix(".prj")
    if crs is None and prj.exists():
        try:
            crs = io.read_input_bytes(prj, "a projection file (.prj)", io.TABLE_BYTES).decode("utf-8", errors="replace")
        except OSError:
            crs = None
    lsc = Landscape(
        name=folder.name if text not in BUNDLED + BUNDLED_SB40 else text,
        rows=rows,
        cols=cols,
        cell_size_m=float(forest.cellsize),
        fuel=fuel,
        pc_pct=pc,
        pdf_pct=pdf,
        gfl_kg_m2=gfl,
        curing_pct=cur,
        slope_pct=slope,
        aspect_deg=aspect,
        elev_m=elev,
        value=np.ones(n),
        lat=lat,
        lon=lon,
        folder=folder,
        xll=float(forest.xll),
        yll=float(forest.yll),
        crs_text=crs,
        nodata=nodata if nodata.any() else None,
        fuel_system=fuel_system,
        canopy=canopy,
    )
    bundled = text in BUNDLED + BUNDLED_SB40
    for line in ignored_grids(folder, fuel_system) + ([] if bundled else misfits):  # after the load: one-line errors
        if line not in _WARNED:
            _WARNED.add(line)
            print(f"warning: {line}", file=sys.stderr)
    return lsc


def _grid_shape(folder: Path, stem: str) -> tuple[Path, tuple[int, int]] | None:
    """(file, (rows, cols)) of the grid STEM.asc / .tif / .tiff of a folder from its header alone (a
    big grid's body is not read), or None if there is none or its header cannot say."""
    for ext in GRID_SUFFIXES:
        p = folder / f"{stem}{ext}"
        if not p.exists():
            continue
        if ext == ".asc":
            io.check_input_file(p, "an ASCII grid")
            with open(p, "rb") as fh:
                head = fh.read(4096).decode("utf-8-sig", errors="replace").lower().split()
            try:
                return p, (int(float(head[head.index("nrows") + 1])), int(float(head[head.index("ncols") + 1])))
            except (ValueError, IndexError, OverflowError):
                return None  # a broken header: the grid is not read, and says nothing
        g = io.read_geotiff_grid(p)
        return p, g.data.shape
    return None


def ignored_grids(folder: Path, fuel_system: str = "fbp") -> list[str]:
    """One line per grid file (.asc, .tif, .tiff) of an instance folder that `load_instance` does not
    read: the file and why. A terrain grid whose values Data.csv gives is not listed: it is not read,
    as the Cell2Fire binary does not read it, which docs/fire.md states."""
    read = {"Forest"} | {stem for stem, _ in TERRAIN_GRIDS}
    if fuel_system == "sb40":  # every sb40 name is read, or two of one grid are refused (`_one_grid`)
        read |= {"fbfm40", *CANOPY_GRIDS, *(stem for stems in SB40_TERRAIN_STEMS.values() for stem in stems)}
    out = []
    try:
        names = sorted(p.name for p in folder.iterdir() if p.is_file())
    except OSError:
        return out
    for name in names:
        path = folder / name
        stem, suffix = path.stem, path.suffix.lower()
        if suffix not in GRID_SUFFIXES or name.startswith("."):
            continue
        if stem in read:
            taken = next((folder / f"{stem}{ext}" for ext in GRID_SUFFIXES if (folder / f"{stem}{ext}").exists()), None)
            if taken is not None and not taken.samefile(path):
                out.append(f"{path}: ignored; {taken.name} is read instead")
            elif suffix != path.suffix:  # 'slope.ASC': read_grid looks for the lower-case suffix
                out.append(f"{path}: ignored; name it {stem}{suffix} to have it read")
            continue
        why = IGNORED_GRIDS.get(stem.lower(), "not a grid Cell2Fire reads (it reads Forest, elevation, slope and saz)")
        out.append(f"{path}: ignored; {why}")
    return out


def _check_ranges(
    data_path: Path,
    given: dict[str, np.ndarray],
    read_grids: dict[str, Path],
    arrays: dict[str, np.ndarray],
    burnable: np.ndarray,
    cols: int,
) -> None:
    """InputError for the first value out of DATA_RANGES, in Data.csv (naming its line) or in a grid
    (naming row and col). The slope azimuth of a flat cell is not checked: GIS aspect rasters mark flat
    ground -1 (or 65535), Cell2Fire's own instances carry that, and no rate depends on it."""
    flat = np.trunc(arrays["ps"]) == 0  # as the binary reads it
    for key, (lo, hi, what) in DATA_RANGES.items():
        if key in given:
            vals, where = given[key], None
        elif key in read_grids:
            vals, where = arrays[key], read_grids[key]
        else:
            continue
        check = ~np.isnan(vals)
        if key not in ("lat", "lon"):
            check &= burnable
        if key == "saz":
            check &= ~flat
        bad = check & ((vals < lo) | (vals > hi))
        if not bad.any():
            continue
        k = int(np.flatnonzero(bad)[0])
        rule = f"must be in {lo:g}..{hi:g} ({what}{'; any value where the slope is 0' if key == 'saz' else ''})"
        if where is not None:
            r, c = divmod(k, cols)
            raise InputError(f"{where}: values {rule}, got {vals[k]:g} at row {r}, col {c}")
        line = io.data_line(data_path, k)
        raise InputError(f"{data_path}:{line}: column {key} {rule}, got {vals[k]:g}")
