"""Batches of simulations on one landscape: run lists, chunked batched runs, Cell2Fire-style output."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pyroswarm.errors import InputError
from pyroswarm.fire import io
from pyroswarm.fire.engine import EngineSettings, FireSimulator
from pyroswarm.fire.landscape import Landscape
from pyroswarm.fire.weather import Weather, read_weather

CHUNK = 512  # simulations per batch: bounds memory (progress is 32 bytes per cell and simulation)


@dataclass(frozen=True)
class RunSpec:
    """One simulation: 1-based ignition cell, weather file (None: the instance's Weather.csv), seed."""

    ignition: int
    weather: str | None
    seed: int


def default_ignition(landscape: Landscape, rng: np.random.Generator) -> int:
    """The instance's `Ignitions.csv` (what the Cell2Fire binary reads) or `IgnitionPoints.csv` first
    cell; without either, a burnable cell drawn with `rng`."""
    if landscape.folder is not None:
        for name in ("Ignitions.csv", "IgnitionPoints.csv"):
            p = landscape.folder / name
            if p.exists():
                ids = io.read_ignition_points(p)
                if ids:
                    landscape.check_ignition(ids[0], where=str(p))
                    return ids[0]
    burnable = np.flatnonzero(landscape.burnable)
    if burnable.size == 0:
        raise InputError(f"landscape {landscape.name}: has no burnable cell")
    return int(rng.choice(burnable)) + 1


def read_runs_csv(path: str | Path, landscape: Landscape, base_seed: int) -> list[RunSpec]:
    """A run list: columns `ignition` (1-based cell id), `weather` (file relative to the instance
    folder, e.g. Weathers/Weather204.csv; empty = the instance's Weather.csv) and optional `seed`
    (default: base_seed + row index from 0). Every row is validated before anything runs: ignition
    and seed integers ("95" or "95.0", not "95.7"). Only a regular file of at most io.TABLE_BYTES is
    read (a named pipe or a device is a one-line InputError)."""
    path = Path(path)
    header, rows = io.read_csv_rows(path, "a run list", io.TABLE_BYTES)
    lower = [h.lower() for h in header]
    for col in ("ignition", "weather"):
        if col not in lower:
            raise InputError(f"{path}: expected columns ignition,weather[,seed], got {','.join(header)}")
    gi, wi = lower.index("ignition"), lower.index("weather")
    si = lower.index("seed") if "seed" in lower else None
    if not rows:
        raise InputError(f"{path}: no runs listed")
    specs = []
    for k, (line, cells) in enumerate(rows):
        cells = cells + [""] * (len(header) - len(cells))

        def cell(j, cells=cells):
            return cells[j]

        ign = io.parse_integer(cell(gi))
        if ign is None:
            raise InputError(f"{path}:{line}: ignition must be an integer cell id, got {cell(gi)!r}")
        landscape.check_ignition(ign, where=f"{path}:{line}")
        seed = base_seed + k
        if si is not None and cell(si):
            seed = io.parse_integer(cell(si))
            if seed is None:
                raise InputError(f"{path}:{line}: seed must be an integer, got {cell(si)!r}")
            if not 0 <= seed < 2**32:
                raise InputError(f"{path}:{line}: seed must be in 0..{2**32 - 1}, got {seed}")
        elif seed >= 2**32:
            raise InputError(
                f"{path}:{line}: the default seed, --seed + the row's index ({seed}), is past "
                f"{2**32 - 1}; give a smaller --seed or a seed column"
            )
        specs.append(RunSpec(ign, cell(wi) or None, seed))
    return specs


def load_weathers(
    landscape: Landscape, specs: Sequence[RunSpec], override: str | None, hold_last: bool
) -> list[Weather]:
    """Read each run's weather once per distinct file."""
    cache: dict[str, Weather] = {}
    out = []
    for s in specs:
        name = override or s.weather or "Weather.csv"
        if name not in cache:
            p = landscape.resolve(name)
            if not p.exists():
                where = f" (looked in {landscape.folder.name}/ and the working folder)" if landscape.folder else ""
                raise InputError(f"weather file {name}: not found{where}")
            label = f"{landscape.name}/{name}" if landscape.folder and p == landscape.folder / name else name
            cache[name] = read_weather(p, hold_last=hold_last, label=label)
        out.append(cache[name])
    return out


def simulate_runs(
    landscape: Landscape,
    specs: Sequence[RunSpec],
    weathers: Sequence[Weather],
    hours: int,
    settings: EngineSettings,
    on_period: Callable[[int], None] | None = None,
) -> np.ndarray:
    """Run every spec, batched in chunks; states uint8 [run, hours + 1, rows, cols]."""
    sim = FireSimulator(landscape, settings)
    for w in weathers:  # check every run's weather covers the hours before any work
        if hours > 0:
            w.row_for_period(hours - 1, settings.period_minutes)
    parts = []
    for lo in range(0, len(specs), CHUNK):
        chunk = specs[lo : lo + CHUNK]
        parts.append(
            sim.run_states(
                [s.ignition for s in chunk],
                list(weathers[lo : lo + CHUNK]),
                hours,
                seeds=[s.seed for s in chunk],
                on_period=on_period,
            )
        )
    return np.concatenate(parts)


def write_run_outputs(
    out_dir: Path,
    states: np.ndarray,
    config: dict,
    on_run: Callable[[int], None] | None = None,
    numbering: str = "hours",
    final: bool = False,
    grids: str = "all",
) -> None:
    """Write `Grids/GridsK/ForestGridNN.csv` (K from 1; NN the hour, or Cell2Fire's own numbering with
    numbering="cell2fire", `io.grid_file_numbers`) and `simulate.json` into `out_dir`, a new folder:
    the caller stages it (`pyroswarm.outputs.staged_output`), so a failure leaves old outputs whole.
    grids: "all" the hourly grids, "final" only each run's last grid file, "none" no grids (for batch
    users who want the burn probability or simulate.json only).
    (Animations are the report layer's: `pyroswarm.report.animation.write_gifs`.)"""
    from pyroswarm.fire.engine import burned_mask

    burned = burned_mask(states)
    for k in range(burned.shape[0]):
        if grids != "none":
            io.write_grids(out_dir / "Grids" / f"Grids{k + 1}", burned[k], numbering, final, last_only=grids == "final")
        if on_run is not None:
            on_run(k)
    from pyroswarm.jsonsafe import dumps

    (out_dir / "simulate.json").write_text(dumps(config, indent=2) + "\n")


def specs_config(specs: Sequence[RunSpec]) -> list[dict]:
    return [asdict(s) for s in specs]


def burn_probability(states: np.ndarray) -> np.ndarray:
    """float [rows, cols] in [0, 1]: the share of the runs (states [runs, frames, rows, cols]) in which
    each cell burned (burning, burned out or quenched at the last frame)."""
    from pyroswarm.fire.engine import burned_mask

    return burned_mask(states[:, -1]).mean(axis=0)


def write_burn_probability(out_dir: Path, bp: np.ndarray, landscape, runs: int) -> list[str]:
    """`BurnProbability.asc` (an ESRI ASCII grid on the landscape's own corner and cell size, with its
    .prj copied where it has one), `BurnProbability.tif` where rasterio is installed, and
    `BurnProbability.png`, a map with its colour scale. Returns the names written."""
    rows, cols = bp.shape
    head = (
        f"ncols {cols}\nnrows {rows}\nxllcorner {landscape.xll:.6f}\nyllcorner {landscape.yll:.6f}\n"
        f"cellsize {landscape.cell_size_m:g}\nNODATA_value -9999\n"
    )
    body = "\n".join(" ".join(f"{v:.6g}" for v in row) for row in bp)
    (out_dir / "BurnProbability.asc").write_text(head + body + "\n")
    names = ["BurnProbability.asc"]
    if landscape.crs_text:
        (out_dir / "BurnProbability.prj").write_text(landscape.crs_text)
        names.append("BurnProbability.prj")
    try:
        import rasterio
        from rasterio.transform import from_origin
    except ImportError:
        rasterio = None
    if rasterio is not None:
        size = landscape.cell_size_m
        corner = from_origin(landscape.xll, landscape.yll + rows * size, size, size)
        with rasterio.open(
            out_dir / "BurnProbability.tif",
            "w",
            driver="GTiff",
            height=rows,
            width=cols,
            count=1,
            dtype="float32",
            crs=landscape.crs_text or None,
            transform=corner,
        ) as dst:
            dst.write(bp.astype(np.float32), 1)
        names.append("BurnProbability.tif")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 5.2), dpi=100)
    km = landscape.cell_size_m / 1000.0
    im = ax.imshow(
        np.ma.masked_where(~landscape.burnable.reshape(rows, cols), bp),
        cmap="inferno_r",
        vmin=0,
        vmax=1,
        extent=(0, cols * km, 0, rows * km),
        interpolation="nearest",
    )
    ax.set_facecolor("#9aa7b0")  # non-burnable cells
    ax.set_xlabel("east (km from the west edge)")
    ax.set_ylabel("north (km from the south edge)")
    ax.set_title(f"{landscape.name}: burn probability over {runs} run{'s' if runs != 1 else ''}")
    fig.colorbar(im, ax=ax, label="share of runs in which the cell burned (grey: non-burnable)")
    fig.tight_layout()
    fig.savefig(out_dir / "BurnProbability.png")
    plt.close(fig)
    return [*names, "BurnProbability.png"]
