"""Cell2Fire-style grids folders as data: `Grids/GridsK/ForestGridHH.csv` plus the runs CSV that named
each run's ignition and weather (as `pyroswarm simulate --runs` takes it). pyroswarm writes true hours;
the Cell2Fire binary numbers its files differently (`read_run_frames`), so say which with `numbering`.

Cell2Fire's grids say only burned-or-burning (1) or not (0), so the rest of the state is rebuilt:
a 1-cell is burning while it has a burnable neighbour that is still 0, else burned out (the engine's
burn-out rule); its age is the hours since the first frame it is 1 in; its intensity is the FBP head
fire intensity at the hour's weather. Quenching is 0. Each run becomes one environment.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pyroswarm.data.dataset import FORMAT, Dataset
from pyroswarm.data.features import landscape_channels, weather_channels
from pyroswarm.errors import InputError
from pyroswarm.fire import io
from pyroswarm.fire.engine import NEIGHBOURS, FireSimulator
from pyroswarm.fire.landscape import Landscape
from pyroswarm.fire.runs import load_weathers, read_runs_csv


def _burning(frames: np.ndarray, burnable: np.ndarray) -> np.ndarray:
    """bool [T, H, W]: burned cells with a burnable, unburned neighbour."""
    t, h, w = frames.shape
    open_ = np.zeros((t, h + 2, w + 2), dtype=bool)
    open_[:, 1:-1, 1:-1] = burnable & ~frames
    has = np.zeros(frames.shape, dtype=bool)
    for dr, dc in NEIGHBOURS:
        has |= open_[:, 1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]
    return frames & has


def read_run_frames(
    grids_dir: Path, k: int, shape: tuple[int, int], numbering: str = "hours"
) -> tuple[np.ndarray, np.ndarray]:
    """The frames of run k and the hour of each. `hours`: ForestGridHH.csv is the state after HH
    hours, as `pyroswarm simulate` writes. `cell2fire`: as the Cell2Fire binary numbers its --grids
    output, ForestGrid00 is the ignition and ForestGridNN (NN >= 1) the state after NN + 1 periods;
    the state after 1 period is never written."""
    folder = Path(grids_dir) / f"Grids{k}"
    files = sorted(folder.glob("ForestGrid*.csv"), key=lambda p: int(re.sub(r"\D", "", p.stem) or 0))
    if len(files) < 2:
        raise InputError(f"{folder}: expected ForestGrid00.csv, ForestGrid01.csv, ... (at least two hours)")
    frames = np.stack([io.read_forest_grid(p) for p in files])
    if frames.shape[1:] != shape:
        raise InputError(
            f"{files[0]}: grid is {frames.shape[1]}x{frames.shape[2]}, the instance is {shape[0]}x{shape[1]}"
        )
    nums = np.array([int(re.sub(r"\D", "", p.stem) or 0) for p in files])
    hour_of = {nn: t for nn, t in io.grid_file_numbers(int(nums.max()) + 1, numbering)}
    return frames, np.array([hour_of[int(n)] for n in nums])


def grids_dataset(lsc: Landscape, runs_csv: str | Path, grids_dir: str | Path, numbering: str = "hours") -> Dataset:
    """A `Dataset` (q = 0) from a Cell2Fire-style grids folder and its runs CSV: one pair per two
    frames one hour apart (`read_run_frames` says which hours the files are)."""
    if numbering not in io.GRID_NUMBERINGS:
        raise InputError(f"--grid-numbering: expected one of {', '.join(io.GRID_NUMBERINGS)}, got {numbering!r}")
    grids_dir = Path(grids_dir)
    if (grids_dir / "Grids").is_dir():
        grids_dir = grids_dir / "Grids"
    specs = read_runs_csv(runs_csv, lsc, 0)
    weathers = load_weathers(lsc, specs, None, hold_last=True)
    sim = FireSimulator(lsc)
    land = landscape_channels(lsc)
    burnable = lsc.burnable.reshape(lsc.rows, lsc.cols)
    envs = []
    for k, w in enumerate(weathers, start=1):
        frames, hours = read_run_frames(grids_dir, k, (lsc.rows, lsc.cols), numbering)
        pair = np.flatnonzero(np.diff(hours) == 1)  # frame i -> i + 1, one hour apart
        if pair.size == 0:
            raise InputError(f"{grids_dir / f'Grids{k}'}: no two grids one hour apart (hours {hours.tolist()})")
        burning = _burning(frames, burnable)
        first = np.where(frames.any(axis=0), hours[frames.argmax(axis=0)], -1)
        t_of = hours[pair]
        wch = np.stack([weather_channels(sim, w, int(t)) for t in t_of])
        state = np.zeros((pair.size, 4, lsc.rows, lsc.cols), dtype=np.float32)
        for n, (i, t) in enumerate(zip(pair, t_of, strict=True)):
            state[n, 0] = burning[i]
            state[n, 1] = frames[i] & ~burning[i]
            state[n, 2] = np.where(burning[i], np.minimum((t - first) / 8.0, 1.0), 0.0)
            state[n, 3] = np.where(burning[i], wch[n, 1], 0.0)  # log1p(hfi)/10 at the hour's weather
        envs.append(
            {
                "land": land,
                "value": lsc.value.reshape(lsc.rows, lsc.cols).astype(np.float32),
                "weather": wch.astype(np.float16),
                "state": state.astype(np.float16),
                "period": t_of.astype(np.int8),
                "q": np.zeros((pair.size, lsc.rows, lsc.cols), np.float16),
                "y": frames[pair + 1],
                "y0": frames[pair],
            }
        )
    meta = {
        "format": FORMAT,
        "source": "cell2fire-grids",
        "numbering": numbering,
        "instance": lsc.name,
        "environments": len(envs),
        "pairs": int(sum(len(e["period"]) for e in envs)),
    }
    return Dataset(envs, meta)
