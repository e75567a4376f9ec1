"""Raster and table I/O for Cell2Fire instance folders (the only module that parses or writes them).

Reads ESRI ASCII grids (`Forest.asc`, `elevation.asc`, `slope.asc`, `saz.asc`), Cell2Fire's
`fbp_lookup_table.csv`, `Data.csv`, weather files and `IgnitionPoints.csv`; writes Cell2Fire-style
hourly grids (`Grids/GridsK/ForestGridHH.csv`). Every parse error is an `InputError` naming the file
and line.
"""

from __future__ import annotations

import csv
import io
import math
import os
import stat
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pyroswarm.errors import InputError

_HEADER_KEYS = ("ncols", "nrows", "xllcorner", "yllcorner", "cellsize", "nodata_value")


@dataclass(frozen=True)
class AsciiGrid:
    """An ESRI ASCII raster. `data` axes: [row (north to south), col (west to east)]."""

    data: np.ndarray
    cellsize: float
    xll: float
    yll: float
    nodata: float | None
    crs_text: str | None = None  # a GeoTIFF's coordinate system (WKT); an .asc's is in its .prj


def not_text(path: Path, exc: UnicodeDecodeError) -> InputError:
    """The one-line error for a file that should be text and is not (binary, or not UTF-8)."""
    return InputError(
        f"{path}: not a UTF-8 text file (byte 0x{exc.object[exc.start]:02x} at offset {exc.start}); "
        "expected a text file"
    )


# Size limits of what one input read takes, so a wrong path (a disk image, /dev/zero) is a one-line
# error, not a machine out of memory. Generous: a 1000x1000 grid is about 4 MB, its Data.csv 60 MB.
GRID_BYTES = 2 << 30  # ASCII grids, Data.csv, ForestGrid CSVs
TABLE_BYTES = 256 << 20  # other CSV tables: fuel lookup, weather, ignitions, run lists
TOML_BYTES = 16 << 20  # scenario files


def _size_text(n: int) -> str:
    for unit, shift in (("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if n >= 1 << shift:
            return f"{n / (1 << shift):g} {unit}"
    return f"{n} bytes"


def _kind_text(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def check_input_file(path: str | Path, what: str) -> Path:
    """`path` if it is a regular file (after symlinks), else a one-line InputError naming the file,
    `what` it should be and what it is. Checked by stat before any open: opening a named pipe
    blocks until something writes it, and a device (/dev/zero) never ends."""
    path = Path(path)
    try:
        st = os.stat(path)
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{path}: expected {what} (a regular file), found {_kind_text(st.st_mode)}")
    return path


def read_input_bytes(path: str | Path, what: str, limit: int) -> bytes:
    """The bytes of an input file, refusing (one-line InputError naming the file) anything but a
    regular file and any file past `limit` bytes. The file is opened non-blocking and checked again
    on its descriptor, so a file swapped for a pipe between the check and the open cannot hang."""
    path = check_input_file(path, what)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{path}: expected {what} (a regular file), found {_kind_text(st.st_mode)}")
        if st.st_size > limit:
            raise InputError(
                f"{path}: {what} is {_size_text(st.st_size)}, past the limit of {_size_text(limit)} "
                f"for this kind of file"
            )
        chunks, total = [], 0
        while True:  # the file may grow while read: stop one byte past the limit
            chunk = os.read(fd, min(1 << 24, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise InputError(
                    f"{path}: {what} is larger than the limit of {_size_text(limit)} for this kind of file"
                )
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    return b"".join(chunks)


def read_input_text(path: str | Path, what: str, limit: int, newlines: bool = True) -> str:
    """`read_input_bytes` decoded as UTF-8, a leading byte order mark dropped (editors on Windows
    write one); with `newlines`, CRLF and CR line ends become LF, as text-mode open() does. Text that
    is not UTF-8 is a one-line InputError (`not_text`)."""
    raw = read_input_bytes(path, what, limit)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise not_text(Path(path), exc) from None
    if newlines and "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text


INT_MAX = 2**63 - 1  # codes and ids past 64 bits are typing errors, and would print as 300 digits


def parse_integer(text: str) -> int | None:
    """An integer written as "2" or "2.0" (spreadsheets write ids as floats), at most INT_MAX in
    size; None for anything else: "2.9", "nan", "inf", "1e300", "", text."""
    text = text.strip()
    try:
        v: int | float = int(text)
    except ValueError:
        try:
            v = float(text)
        except ValueError:
            return None
        if not math.isfinite(v) or v != int(v):
            return None
    return int(v) if abs(v) <= INT_MAX else None


# what numpy raises on a file that is not an .npz archive: cut, noise, a plain .npy, a pickle
NPZ_ERRORS = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile)


def open_npz(path: str | Path, what: str):
    """np.load of an .npz archive (no pickles), or a one-line InputError naming the file and `what`
    it should have been."""
    check_input_file(path, what)
    try:
        d = np.load(path, allow_pickle=False)
    except NPZ_ERRORS as exc:
        raise InputError(f"{path}: not a {what} ({type(exc).__name__}: {exc})") from None
    if not isinstance(d, np.lib.npyio.NpzFile):
        raise InputError(f"{path}: not a {what} (a single numpy array, not an .npz archive)")
    return d


GRID_CELLS = 10**9  # rows x cols of one grid: past it the arrays alone would not fit in memory
CELLSIZE_MAX = 1e5  # map units (metres): a cell 100 km wide is a typing error, not a landscape


def read_ascii_grid(path: str | Path) -> AsciiGrid:
    """Read an ESRI ASCII grid; rows run from the top (north) as in the file. Every header value must
    be a finite number (ncols, nrows positive integers, rows x cols at most GRID_CELLS; cellsize in
    (0, CELLSIZE_MAX]) and every grid value finite (missing cells are marked with NODATA_value)."""
    path = Path(path)
    text = read_input_text(path, "an ESRI ASCII grid", GRID_BYTES)
    # the header is in the first lines: split only those, the body is parsed in one piece
    lines = text.split("\n", 12)[:12]
    header: dict[str, float] = {}
    at: dict[str, int] = {}  # header key -> line number
    i = 0
    while i < len(lines) and len(header) < 6:
        parts = lines[i].split()
        if not parts:
            i += 1
            continue
        key = parts[0].lower()
        if key in ("xllcenter", "yllcenter"):
            key = key.replace("center", "corner")
        if key not in _HEADER_KEYS:
            break
        if len(parts) != 2:
            raise InputError(f"{path}:{i + 1}: expected '{parts[0]} VALUE' in the header, got {lines[i]!r}")
        if key in header:
            raise InputError(f"{path}:{i + 1}: header {parts[0]} is given twice (lines {at[key]} and {i + 1})")
        try:
            value = float(parts[1])
        except ValueError:
            raise InputError(f"{path}:{i + 1}: header {parts[0]} must be a number, got {parts[1]!r}") from None
        if not math.isfinite(value):
            raise InputError(f"{path}:{i + 1}: header {parts[0]} must be a finite number, got {parts[1]!r}")
        header[key], at[key] = value, i + 1
        i += 1
    for key in ("ncols", "nrows", "cellsize"):
        if key not in header:
            raise InputError(
                f"{path}: ASCII grid header lacks '{key}' (expected ncols, nrows, xllcorner, "
                f"yllcorner, cellsize, NODATA_value)"
            )
    for key in ("ncols", "nrows"):
        v = header[key]
        if v != int(v) or v < 1:
            raise InputError(f"{path}:{at[key]}: {key} must be a positive integer, got {v:g}")
    if header["ncols"] * header["nrows"] > GRID_CELLS:  # (floats: a huge header value stays short in the message)
        raise InputError(
            f"{path}: {header['nrows']:g} rows x {header['ncols']:g} columns is "
            f"{header['ncols'] * header['nrows']:.3g} cells, past the limit of {GRID_CELLS:.0e}"
        )
    ncols, nrows = int(header["ncols"]), int(header["nrows"])
    cellsize = header["cellsize"]
    if not 0 < cellsize <= CELLSIZE_MAX:
        raise InputError(
            f"{path}:{at['cellsize']}: cellsize must be positive and at most {CELLSIZE_MAX:g} "
            f"(map units), got {cellsize:g}"
        )
    xll, yll, nodata = header.get("xllcorner", 0.0), header.get("yllcorner", 0.0), header.get("nodata_value")
    fast = _fast_grid_body(text, i, nrows, ncols)
    if fast is not None and np.isfinite(fast).all():
        return AsciiGrid(fast, cellsize, xll, yll, nodata)
    rows = []
    for j, line in enumerate(text.split("\n")[i:], start=i):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != ncols:
            raise InputError(f"{path}:{j + 1}: expected {ncols} values in grid row {len(rows) + 1}, got {len(parts)}")
        try:
            row = [float(p) for p in parts]
        except ValueError:
            bad = next(p for p in parts if not _is_number(p))
            raise InputError(f"{path}:{j + 1}: grid values must be numbers, got {bad!r}") from None
        if not all(map(math.isfinite, row)):
            c = next(k for k, v in enumerate(row) if not math.isfinite(v))
            raise InputError(
                f"{path}: values must be finite numbers, got {row[c]} (first at row {len(rows)}, col {c}, "
                f"line {j + 1}; mark a missing cell with the NODATA_value)"
            )
        rows.append(row)
    if len(rows) != nrows:
        raise InputError(f"{path}: expected {nrows} grid rows (nrows), got {len(rows)}")
    return AsciiGrid(np.asarray(rows, dtype=np.float64), cellsize, xll, yll, nodata)


def read_geotiff_grid(path: str | Path) -> AsciiGrid:
    """Read a single-band GeoTIFF raster (national fuel and terrain grids ship as these) through
    rasterio, an optional dependency (`pip install 'pyroswarm[geotiff]'`). North-up rasters with
    square cells only, as an ESRI ASCII grid has; the band's nodata value is kept as NODATA_value."""
    path = Path(path)
    try:
        import rasterio
    except ImportError:
        raise InputError(
            f"{path}: reading GeoTIFF needs rasterio, which is not installed: "
            f"pip install 'pyroswarm[geotiff]' (or convert the raster to an ESRI ASCII .asc)"
        ) from None
    from rasterio.errors import RasterioError

    check_input_file(path, "a GeoTIFF raster")  # GDAL would block on a named pipe
    try:
        with rasterio.open(path) as src:
            if src.count != 1:
                raise InputError(f"{path}: expected a single-band raster, got {src.count} bands")
            t = src.transform
            if t.b != 0 or t.d != 0:
                raise InputError(f"{path}: expected a north-up raster (no rotation), got transform {tuple(t)[:6]}")
            if not (t.a > 0 and t.e < 0 and abs(t.a + t.e) <= 1e-6 * t.a):
                raise InputError(
                    f"{path}: expected square cells, north up, got a cell of {t.a:g} x {-t.e:g} (map units)"
                )
            data = src.read(1).astype(np.float64)
            nodata = None if src.nodata is None else float(src.nodata)
            xll, yll = float(t.c), float(t.f + t.e * src.height)
            crs = src.crs.to_wkt() if src.crs is not None else None
    except RasterioError as exc:
        raise InputError(f"{path}: cannot read GeoTIFF ({str(exc).splitlines()[0] if str(exc) else exc})") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read GeoTIFF ({exc.strerror or exc})") from None
    if not (math.isfinite(float(t.a)) and math.isfinite(xll) and math.isfinite(yll)):
        raise InputError(f"{path}: the raster's transform must be finite, got {tuple(t)[:6]}")
    if nodata is not None and math.isnan(nodata):
        # float rasters often mark missing cells with nan, which no comparison finds: give those cells a
        # finite marker the readers compare with ==
        missing = np.isnan(data)
        finite = data[np.isfinite(data)]
        nodata = -9999.0 if not (finite == -9999.0).any() else float(finite.min()) - 1.0
        data[missing] = nodata
    bad = ~np.isfinite(data)
    if bad.any():
        r, c = (int(x) for x in np.argwhere(bad)[0])
        raise InputError(
            f"{path}: values must be finite numbers, got {data[r, c]} (first at row {r}, col {c}; mark "
            f"a missing cell with the band's nodata value)"
        )
    return AsciiGrid(data, float(t.a), xll, yll, nodata, crs)


def read_grid(folder: Path, stem: str) -> tuple[Path, AsciiGrid] | None:
    """The grid STEM.asc of a folder, else STEM.tif / STEM.tiff (GeoTIFF); None if none exists."""
    for ext in (".asc", ".tif", ".tiff"):
        p = folder / f"{stem}{ext}"
        if p.exists():
            return p, (read_ascii_grid(p) if ext == ".asc" else read_geotiff_grid(p))
    return None


def _fast_grid_body(text: str, start_line: int, nrows: int, ncols: int) -> np.ndarray | None:
    """The grid's values parsed in C (numpy), or None if anything is off; the caller then parses line
    by line to name the line at fault. Per-line Python parsing took most of a 1000x1000 load."""
    body = text.split("\n", start_line)[-1] if start_line else text
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an empty body: the careful path reports it
            data = np.loadtxt(io.StringIO(body), dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        return None
    return data if data.shape == (nrows, ncols) else None


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_csv_rows(
    path: str | Path, what: str = "a CSV table", limit: int = GRID_BYTES
) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Read a CSV file: (header, [(line number, cells)]), skipping empty lines. `what` names the
    file's kind in errors; a file past `limit` bytes, or not a regular file, is refused."""
    path = Path(path)
    text = read_input_text(path, what, limit, newlines=False)
    try:
        reader = csv.reader(io.StringIO(text, newline=""))
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise InputError(f"{path}: empty file, expected a CSV header") from None
        rows = [(reader.line_num, [c.strip() for c in r]) for r in reader if any(c.strip() for c in r)]
    except csv.Error as exc:
        raise InputError(f"{path}: not a readable CSV file ({exc})") from None
    return header, rows


# Data.csv readers by size: below FAST_CSV_BYTES the csv module (as quick there, and the line at fault
# is named anyway); up to PANDAS_CSV_BYTES numpy's C loadtxt; past it pandas' C reader, whose import
# (0.2-0.3 s) pays for itself from about 10 MB (numpy: about 33 ms a MB with the empty fields filled,
# pandas about 9 ms a MB; measured on Sub40x40 tiled to 200x200 and 1000x1000).
FAST_CSV_BYTES = 1 << 16
PANDAS_CSV_BYTES = 8 << 20


def read_numeric_columns(
    path: str | Path, keys: tuple[str, ...], reject: tuple[bytes, ...] = ()
) -> tuple[int, dict[str, np.ndarray]] | None:
    """Rows and the named numeric columns (header names matched case- and space-insensitively; empty
    fields are nan) of a CSV file past FAST_CSV_BYTES, parsed by numpy or pandas (above); None for a
    small file, or when the fast parser fails or finds a value that is not a number: the caller then
    parses it line by line and names the line at fault. On a 1000x1000 Data.csv: 0.3 s, against 8 s
    line by line; a 200x200 landscape loads in about 0.05 s, without pandas' import (benchmarks/bench_load.py).
    Also None when any of `reject` stands in the body (words the fast parsers would read as missing,
    which the line-by-line parse names). Anything but a regular file, or a file past GRID_BYTES, is a
    one-line InputError."""
    path = check_input_file(path, "a CSV table")
    if path.stat().st_size < FAST_CSV_BYTES:
        return None
    raw = read_input_bytes(path, "a CSV table", GRID_BYTES)
    if raw.startswith(_BOM):
        raw = raw[len(_BOM) :]
    start = raw.find(b"\n") + 1  # the header's names are not values
    if any(raw.find(word, start) >= 0 for word in reject):
        return None
    try:
        if len(raw) < PANDAS_CSV_BYTES:
            return _numpy_columns(raw, keys)
        import pandas as pd

        want = set(keys)
        df = pd.read_csv(
            io.BytesIO(raw),
            usecols=lambda c: c.strip().lower() in want,
            dtype=np.float64,
            index_col=False,
            skip_blank_lines=True,
            engine="c",
        )
    except (OSError, ValueError):  # pandas' ParserError is a ValueError
        return None
    return len(df), {c.strip().lower(): df[c].to_numpy(dtype=np.float64) for c in df.columns}


_BOM = b"\xef\xbb\xbf"  # UTF-8 byte order mark


def _numpy_columns(raw: bytes, keys: tuple[str, ...]) -> tuple[int, dict[str, np.ndarray]] | None:
    """`read_numeric_columns` by numpy's loadtxt on a file's bytes: the empty fields are filled with
    nan in the bytes first (loadtxt has no missing values), and anything it cannot take (quotes, short
    rows that lack a column wanted, text in a number column) raises ValueError, so the caller falls back."""
    end = raw.find(b"\n")
    if end < 0 or b'"' in raw:
        return None
    try:
        names = [h.strip().lower() for h in raw[:end].decode("utf-8").split(",")]
    except UnicodeDecodeError:
        return None
    cols = {}
    for j, name in enumerate(names):
        if name in keys and name not in cols:  # the first column of a name, as the line parser takes
            cols[name] = j
    body = raw[end:]  # from the header's newline, so a first empty field follows a newline
    if b"\r" in body:
        body = body.replace(b"\r\n", b"\n")
    if not body.endswith(b"\n"):
        body += b"\n"
    # loadtxt converts only the columns wanted, so only their empty fields need filling; ",," twice,
    # since the first pass fills every other field of a run of empty ones. An empty last field of a
    # short row is left alone (and fails, falling back) unless the header's last column is wanted.
    body = body.replace(b",,", b",nan,")
    if b",," in body:
        body = body.replace(b",,", b",nan,")
    if len(names) - 1 in cols.values():
        body = body.replace(b",\n", b",nan\n")
    if 0 in cols.values():
        body = body.replace(b"\n,", b"\nnan,")
    if not cols:
        return sum(1 for line in body.split(b"\n") if line.strip()), {}
    data = np.loadtxt(
        io.BytesIO(body), delimiter=",", usecols=list(cols.values()), dtype=np.float64, comments=None, ndmin=2
    )
    return data.shape[0], {name: data[:, k].copy() for k, name in enumerate(cols)}


def read_fbp_lookup(path: str | Path) -> dict[int, str]:
    """Cell2Fire's `fbp_lookup_table.csv`: grid value -> FBP fuel type name (e.g. 'C-2', 'Non-fuel').
    Each grid_value an integer ("2" or "2.0", not "2.9"), given once."""
    header, rows = read_csv_rows(path, "a fuel lookup table", TABLE_BYTES)
    lower = [h.lower() for h in header]
    if "grid_value" not in lower or "fuel_type" not in lower:
        raise InputError(f"{path}: expected columns grid_value and fuel_type, got {', '.join(header)}")
    gi, fi = lower.index("grid_value"), lower.index("fuel_type")
    table: dict[int, str] = {}
    first: dict[int, int] = {}  # grid value -> line that gives it
    for line, cells in rows:
        if max(gi, fi) >= len(cells):
            raise InputError(
                f"{path}:{line}: expected an integer grid_value and a fuel_type, got {len(cells)} field(s)"
            )
        code = parse_integer(cells[gi])
        if code is None:
            raise InputError(f"{path}:{line}: grid_value must be an integer fuel code, got {cells[gi]!r}")
        if code in first:
            raise InputError(
                f"{path}:{line}: grid_value {code} is given twice (lines {first[code]} and {line}); "
                f"each fuel code needs one fuel_type"
            )
        table[code], first[code] = cells[fi], line
    return table


# the weather columns read, with their ranges: what the FBP system takes (FFMC 101 is its ceiling)
WEATHER_RANGES = {
    "WS": (0.0, 300.0, "km/h"),
    "WD": (0.0, 360.0, "degrees the wind blows from"),
    "FFMC": (0.0, 101.0, "Fine Fuel Moisture Code"),
    "BUI": (0.0, 1000.0, "Buildup Index"),
}


def read_weather_table(path: str | Path) -> dict[str, np.ndarray]:
    """A Cell2Fire weather file: columns WS (km/h), WD (deg, from), FFMC, BUI; one row per hour. Every
    value must be a finite number in its range (WEATHER_RANGES); a one-line InputError names the
    file, line, column and value otherwise."""
    header, rows = read_csv_rows(path, "a weather table", TABLE_BYTES)
    upper = [h.upper() for h in header]
    need = tuple(WEATHER_RANGES)
    missing = [c for c in need if c not in upper]
    if missing:
        raise InputError(
            f"{path}: weather file lacks column(s) {', '.join(missing)} "
            f"(expected {', '.join(need)}; found {', '.join(header)})"
        )
    if not rows:
        raise InputError(f"{path}: weather file has a header but no rows")
    out = {c: np.empty(len(rows)) for c in need}
    index = {c: upper.index(c) for c in need}
    for k, (line, cells) in enumerate(rows):
        for c in need:
            idx = index[c]
            lo, hi, unit = WEATHER_RANGES[c]
            text = cells[idx] if idx < len(cells) else ""
            try:
                v = float(text)
            except ValueError:
                raise InputError(f"{path}:{line}: column {c} must be a number, got {text!r}") from None
            if not math.isfinite(v):
                raise InputError(f"{path}:{line}: column {c} must be finite, got {text!r}")
            if not lo <= v <= hi:
                raise InputError(f"{path}:{line}: column {c} must be in [{lo:g}, {hi:g}] ({unit}), got {text!r}")
            out[c][k] = v
    return out


def read_ignition_points(path: str | Path) -> list[int]:
    """`IgnitionPoints.csv` / `Ignitions.csv`: columns Year,Ncell -> list of 1-based cell ids (each an
    integer, "95" or "95.0", never "95.7")."""
    header, rows = read_csv_rows(path, "an ignition table", TABLE_BYTES)
    lower = [h.lower() for h in header]
    if "ncell" not in lower:
        raise InputError(f"{path}: expected a column Ncell, got {', '.join(header)}")
    ci = lower.index("ncell")
    ids = []
    for line, cells in rows:
        text = cells[ci] if ci < len(cells) else ""
        cell = parse_integer(text)
        if cell is None:
            raise InputError(f"{path}:{line}: Ncell must be an integer cell id, got {text!r}")
        ids.append(cell)
    return ids


def forest_grid_bytes(frames: np.ndarray) -> np.ndarray:
    """Cell2Fire ForestGrid CSV text of bool frames [..., rows, cols] as uint8 [..., rows * cols * 2].

    Built as one array ('0'/'1' interleaved with ',' and a newline ending each row), because
    formatting cell by cell in Python is what made writing grids slow.
    """
    frames = np.asarray(frames, dtype=bool)
    out = np.empty((*frames.shape, 2), dtype=np.uint8)
    out[..., 0] = frames + ord("0")
    out[..., 1] = ord(",")
    out[..., -1, 1] = ord("\n")
    return out.reshape(*frames.shape[:-2], -1)


GRID_NUMBERINGS = ("hours", "cell2fire")


def grid_file_numbers(hours: int, numbering: str = "hours", final: bool = False) -> list[tuple[int, int]]:
    """(file number NN of ForestGridNN.csv, hour of the state it holds) for frames 0..hours.
    `hours`: NN is the hour. `cell2fire`: as the Cell2Fire binary writes `--grids`, ForestGrid00 is the
    ignition and ForestGridNN (NN >= 1) the state after NN + 1 periods; the state after 1 period is
    never written. With `final`, as the binary's `--final-grid` adds: the final state once more, in
    the file numbered one past the last (with `hours` numbering the last file already is the final
    state, so nothing is added)."""
    if numbering == "hours":
        return [(t, t) for t in range(hours + 1)]
    if numbering == "cell2fire":
        files = [(0, 0)] + [(t - 1, t) for t in range(2, hours + 1)]
        return files + ([(files[-1][0] + 1, hours)] if final and hours >= 1 else [])
    raise InputError(f"grid numbering: expected one of {', '.join(GRID_NUMBERINGS)}, got {numbering!r}")


def write_grids(
    sim_dir: Path, frames: np.ndarray, numbering: str = "hours", final: bool = False, last_only: bool = False
) -> None:
    """Write frames[t] (bool [H, W], burning or burned, t = hours 0..T) as `sim_dir/ForestGridNN.csv`,
    NN as `grid_file_numbers` says (byte for byte what the Cell2Fire binary writes, with `cell2fire`;
    `final` as its `--final-grid`); `last_only`: only the last of those files."""
    sim_dir.mkdir(parents=True, exist_ok=True)
    numbers = grid_file_numbers(frames.shape[0] - 1, numbering, final)
    if last_only:
        numbers = numbers[-1:]
        frames = frames[[numbers[0][1]]]
        numbers = [(numbers[0][0], 0)]
    text = forest_grid_bytes(frames)
    for nn, t in numbers:
        (sim_dir / f"ForestGrid{nn:02d}.csv").write_bytes(text[t].tobytes())


def read_forest_grid(path: str | Path) -> np.ndarray:
    """Read one Cell2Fire ForestGridHH.csv as bool [H, W]."""
    path = Path(path)
    text = read_input_text(path, "a ForestGrid CSV", GRID_BYTES)
    try:
        arr = np.loadtxt(io.StringIO(text), delimiter=",", dtype=np.int64, ndmin=2)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: expected a comma-separated 0/1 grid ({exc})") from None
    if not np.isin(arr, (0, 1)).all():
        raise InputError(f"{path}: expected only 0 and 1 values")
    return arr.astype(bool)


def data_line(path: Path, k: int) -> int:
    """Line number of Data.csv's k-th data row (0-based), as the line parser counts lines."""
    _, rows = read_csv_rows(path)
    return rows[k][0] if k < len(rows) else k + 2


# Every word numpy or pandas reads as a missing value (nan, NaN, NA, N/A, null, None, #N/A, <NA>, 1.#IND,
# ...) has one of these bytes or "Na"; a Data.csv holding one is read line by line, so that a 'nan'
# written out is an error and only an empty field means "not given". Single bytes, as finding one
# in a 1000x1000 Data.csv is a memchr pass.
_NA_BYTES = tuple(bytes([c]) for c in b"nAU#/<")


def read_data_csv(path: Path, n: int, ranges: dict[str, tuple[float, float, str]]) -> dict[str, np.ndarray]:
    """Cell2Fire's Data.csv: the columns of `ranges` (column -> (low, high, what it is)) that it has,
    a value per cell, nan where the field is empty. A field that is not a finite number is an
    InputError naming the line and column."""
    keys = tuple(ranges)
    fast = read_numeric_columns(path, keys, reject=(*_NA_BYTES, b"Na"))
    if fast is not None and fast[0] == n and not any(np.isinf(v).any() for v in fast[1].values()):
        return fast[1]
    header, rows = read_csv_rows(path)
    if len(rows) != n:
        raise InputError(f"{path}: expected one row per cell of Forest.asc ({n}), got {len(rows)}")
    lower = [h.lower() for h in header]
    out = {}
    for key in keys:
        if key not in lower:
            continue
        j = lower.index(key)
        vals = np.full(n, np.nan)
        for k, (line, cells) in enumerate(rows):
            text = cells[j] if j < len(cells) else ""
            if text:
                try:
                    vals[k] = float(text)
                except ValueError:
                    raise InputError(f"{path}:{line}: column {key} must be a number, got {text!r}") from None
                if not np.isfinite(vals[k]):
                    raise InputError(
                        f"{path}:{line}: column {key} must be a finite number ({ranges[key][2]}), got {text!r}"
                    )
        out[key] = vals
    return out
