"""FlamMap as an outside reference for fuel_system "sb40": the engine's per-cell head fire on the bundled
LANDFIRE clip (worcester-vt-lf) against FlamMap's grids for the same cells (tests/data/flammap-worcester-vt,
its README names the source), by fuel model, on the cells FlamMap calls surface fire (fire type 1).

Conditions are FlamMap's run log: dead 1-h/10-h/100-h 6/8/10 %, live herbaceous/woody 75/60 %, no wind.
Per cell: head rate of spread (m/min), flame length (m) and fireline intensity (kW/m) from
`pyroswarm.fire.sb40` on the landscape's cell classes, and FlamMap's, converted from chains/h, ft and
BTU/ft/s. Relative error = ours / FlamMap's - 1. Each figure is given twice: with the slope as the clip
holds it (LANDFIRE's whole percent), and with that slope rounded to whole degrees, as a FlamMap landscape
file (.lcp) stores slope; the second isolates the models from that rounding of the input.

    python benchmarks/bench_sb40_flammap.py [--download DIR]   (DIR: the whole LANDFIRE download)
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from pyroswarm.fire import io, sb40
from pyroswarm.fire.landscape import load_instance

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "flammap-worcester-vt"
INSTANCE = "worcester-vt-lf"
# FlamMap's run log (run1_log.txt): the five moistures of every fuel model, %, and a wind of 0 mph
MOISTURE = sb40.FuelMoisture(0.06, 0.08, 0.10, 0.75, 0.60, name="FlamMap run1")
CH_PER_H_TO_M_PER_MIN = 20.1168 / 60.0  # a chain is 66 ft
FT_TO_M = 0.3048
BTU_FT_S_TO_KW_M = 1.05505585262 / 0.3048  # kJ per BTU over m per ft
QUANTITIES = ("ros", "fl", "fli")
LABELS = {"ros": "head ROS", "fl": "flame length", "fli": "fireline intensity"}
FOLIAR_MOISTURE = 1.20  # the run log's foliar moisture, 120 %


def slope_in_whole_degrees(slope_pct: np.ndarray) -> np.ndarray:
    """Percent slope rounded to whole degrees and back, as a FlamMap .lcp holds slope."""
    return 100.0 * np.tan(np.radians(np.round(np.degrees(np.arctan(np.asarray(slope_pct) / 100.0)))))


def flammap_grids(lsc, folder: Path = DATA) -> dict[str, np.ndarray]:
    """FlamMap's grids on the landscape's cells (flat [cell]), in m/min, m, kW/m, degrees and its fire
    type (0 none, 1 surface, 2 passive crown, 3 active crown). The clip must lie on the landscape."""
    out = {}
    for key, name, factor in (
        ("ros", "ROS_ch_hr", CH_PER_H_TO_M_PER_MIN),
        ("fl", "FL_ft", FT_TO_M),
        ("fli", "FLI_BTU_ft-s", BTU_FT_S_TO_KW_M),
        ("type", "fire_type", 1.0),
        ("dir", "max_spread_direction_radians", 180.0 / math.pi),
    ):
        g = io.read_geotiff_grid(folder / f"{name}.tif")
        if g.data.shape != (lsc.rows, lsc.cols) or abs(g.xll - lsc.xll) > 1e-3 or abs(g.yll - lsc.yll) > 1e-3:
            raise SystemExit(f"{folder / name}.tif does not lie on {lsc.name}'s grid")
        vals = g.data.reshape(-1).astype(np.float64)
        out[key] = np.where(vals == g.nodata, np.nan, vals * factor) if g.nodata is not None else vals * factor
    return out


def engine_grids(lsc, slope_pct: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The engine's head fire per cell (flat [cell]) under FlamMap's conditions: ROS m/min, flame length
    m, fireline intensity kW/m, head azimuth degrees; one Behave run per cell class."""
    slope = lsc.slope_pct if slope_pct is None else slope_pct
    classes, reps = lsc.cell_classes()
    if slope_pct is not None:  # other slopes: classes of (fuel, slope, aspect) anew
        key = np.stack([lsc.fuel, slope, lsc.aspect_deg], axis=1)
        _, reps, classes = np.unique(key, axis=0, return_index=True, return_inverse=True)
        classes = classes.reshape(-1)
    fuel = lsc.fuel[reps]
    zeros = np.zeros(len(reps))
    r = sb40.rothermel_rates(fuel, slope[reps], lsc.aspect_deg[reps], zeros, zeros, MOISTURE)
    fl = np.array(
        [
            sb40.flame_length_m(int(fuel[k]), float(slope[reps[k]]), float(lsc.aspect_deg[reps[k]]), 0.0, 0.0, MOISTURE)
            for k in range(len(reps))
        ]
    )
    return {"ros": r.hros[classes], "fl": fl[classes], "fli": r.hfi[classes], "dir": r.raz_deg[classes]}


def agreement(ours: dict, theirs: dict, cells: np.ndarray) -> dict[str, tuple[float, float]]:
    """(median, 90th percentile) of |relative error| of each quantity over `cells` (flat indices)."""
    out = {}
    for q in QUANTITIES:
        rel = np.abs(ours[q][cells] / theirs[q][cells] - 1.0)
        out[q] = (float(np.median(rel)), float(np.percentile(rel, 90)))
    return out


def direction_error(ours: dict, theirs: dict, cells: np.ndarray) -> float:
    """Median absolute difference (degrees) of the head's azimuth over `cells`."""
    d = np.abs((ours["dir"][cells] - theirs["dir"][cells] + 180.0) % 360.0 - 180.0)
    return float(np.median(d))


def crown_grids(lsc, slope_pct: np.ndarray, foliar: float = FOLIAR_MOISTURE) -> dict[str, np.ndarray]:
    """Behave's crown fire per cell (Scott & Reinhardt, `sb40.crown_fire`) from the landscape's canopy
    layers: fire type (0 none, 1 surface, 2 passive, 3 active), head ROS m/min, intensity kW/m, flame m."""
    cz = lsc.canopy
    key = np.stack([lsc.fuel, slope_pct, lsc.aspect_deg, cz["cc"], cz["ch"], cz["cbh"], cz["cbd"]], axis=1)
    rows, classes = np.unique(key, axis=0, return_inverse=True)
    got = np.array(
        [sb40.crown_fire(int(r[0]), r[1], r[2], 0.0, 0.0, MOISTURE, r[3], r[4], r[5], r[6], foliar) for r in rows]
    )
    classes = classes.reshape(-1)
    return {"type": got[classes, 0], "ros": got[classes, 1], "fli": got[classes, 2], "fl": got[classes, 3]}


def crown_table(ours: dict, theirs: dict, burnable: np.ndarray) -> list[str]:
    """Cells by FlamMap's fire type (rows) and the engine's (columns), over the burnable cells."""
    names = {1: "surface", 2: "passive", 3: "active"}
    lines = ["| FlamMap \\ pyroswarm | " + " | ".join(names.values()) + " |", "|---|---|---|---|"]
    for t, name in names.items():
        row = [int(((theirs["type"] == t) & (ours["type"] == u) & burnable).sum()) for u in names]
        lines.append(f"| {name} | " + " | ".join(map(str, row)) + " |")
    return lines


def table(lsc, ours: dict, theirs: dict, surface: np.ndarray) -> list[str]:
    head = (
        "| fuel model | cells | ROS median | ROS p90 | flame length median | flame length p90 | intensity median "
        "| intensity p90 |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|"]
    for code in np.unique(lsc.fuel[surface]):
        cells = surface[lsc.fuel[surface] == code]
        a = agreement(ours, theirs, cells)
        lines.append(
            f"| {lsc.fuel_name(code)} ({code}) | {len(cells)} | "
            + " | ".join(f"{a[q][0]:.4f} | {a[q][1]:.4f}" for q in QUANTITIES)
            + " |"
        )
    a = agreement(ours, theirs, surface)
    lines.append(
        f"| **all** | {len(surface)} | " + " | ".join(f"{a[q][0]:.4f} | {a[q][1]:.4f}" for q in QUANTITIES) + " |"
    )
    return lines


# the LANDFIRE files of the full download as pyretechnics keeps them (test/data/landfire_inputs/...)
DOWNLOAD_FILES = {
    "fbfm40": "LF2022_FBFM40_230_CONUS/LC22_F40_230.tif",
    "slope": "LF2020_SlpP_220_CONUS/LC20_SlpP_220.tif",
    "aspect": "LF2020_Asp_220_CONUS/LC20_Asp_220.tif",
    "elevation": "LF2020_Elev_220_CONUS/LC20_Elev_220.tif",
    "cc": "LF2022_CC_230_CONUS/LC22_CC_230.tif",
    "ch": "LF2022_CH_230_CONUS/LC22_CH_230.tif",
    "cbh": "LF2022_CBH_230_CONUS/LC22_CBH_230.tif",
    "cbd": "LF2022_CBD_230_CONUS/LC22_CBD_230.tif",
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--download",
        type=Path,
        metavar="DIR",
        help="the whole 613 x 549 download instead of the bundled clip: a folder holding "
        "pyretechnics' landfire_inputs/ and flammap_outputs/ (its test/data)",
    )
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        if args.download is None:
            lsc, folder = load_instance(INSTANCE, fuel_system="sb40"), DATA
        else:  # LANDFIRE's files under the sb40 names, linked into a folder of their own
            inst = Path(tmp) / "worcester-vt-download"
            inst.mkdir()
            for stem, rel in DOWNLOAD_FILES.items():
                (inst / f"{stem}.tif").symlink_to((args.download / "landfire_inputs" / rel).resolve())
            lsc, folder = load_instance(inst, fuel_system="sb40"), args.download / "flammap_outputs"
        return report(lsc, flammap_grids(lsc, folder))


def report(lsc, theirs: dict) -> int:
    burnable = lsc.burnable
    types = {t: int(((theirs["type"] == t) & burnable).sum()) for t in (0, 1, 2, 3)}
    surface = np.flatnonzero((theirs["type"] == 1) & burnable & (theirs["ros"] > 0))
    print(
        f"{lsc.name}: {lsc.rows}x{lsc.cols} cells of {lsc.cell_size_m:g} m, {int(burnable.sum())} burnable; "
        f"FlamMap's fire type on them: {types[1]} surface, {types[2]} passive crown, {types[3]} active crown, "
        f"{types[0]} none"
    )
    print(
        f"moisture {MOISTURE.as_tuple} (1-h, 10-h, 100-h, herbaceous, woody), wind 0; relative error = ours / "
        f"FlamMap - 1, |.| median and 90th percentile over FlamMap's surface-fire cells\n"
    )
    for label, slope in (
        ("slope as the clip holds it (whole percent)", None),
        ("slope rounded to whole degrees, as FlamMap's .lcp holds it", slope_in_whole_degrees(lsc.slope_pct)),
    ):
        ours = engine_grids(lsc, slope)
        print(f"### {label}\n")
        print("\n".join(table(lsc, ours, theirs, surface)))
        sloped = surface[lsc.slope_pct[surface] > 0]
        print(
            f"\nhead direction, median |difference| on {len(sloped)} sloped surface cells: "
            f"{direction_error(ours, theirs, sloped):.2f} degrees\n"
        )
    if lsc.canopy is not None and {"cc", "ch", "cbh", "cbd"} <= set(lsc.canopy):
        slope = slope_in_whole_degrees(lsc.slope_pct)
        crown = crown_grids(lsc, slope)
        print(
            f"### crown fire type (Scott & Reinhardt from the canopy layers, foliar moisture "
            f"{FOLIAR_MOISTURE:.0%}; slope in whole degrees)\n"
        )
        print("\n".join(crown_table(crown, theirs, burnable)))
        passive = np.flatnonzero((theirs["type"] == 2) & burnable)
        if passive.size:
            surf = engine_grids(lsc, slope)
            a = agreement(crown, theirs, passive)
            b = agreement(surf, theirs, passive)
            print(
                f"\non FlamMap's {passive.size} passive crown fire cells, |relative error| median / p90: "
                + ", ".join(f"{LABELS[q]} {a[q][0]:.4f} / {a[q][1]:.4f}" for q in QUANTITIES)
                + "; the surface fire alone: "
                + ", ".join(f"{LABELS[q]} {b[q][0]:.4f} / {b[q][1]:.4f}" for q in QUANTITIES)
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
