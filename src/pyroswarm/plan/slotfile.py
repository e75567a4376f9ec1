"""A slot instance as files, for other solvers and for reading back: `slot-NNN.json` (the scalars, the
names and what the slot is) beside `slot-NNN.npz` (every array), written by `save_instance` and read
by `load_instance` (`SlotInstance.save` / `SlotInstance.load`). docs/plan.md, "Slot instances as
data", gives the schema.

JSON and npz rather than one format of our own: any language reads both, and the arrays keep their
dtypes and shapes exactly, so a loaded instance plans to the same objective as the one saved.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from pyroswarm.errors import InputError

FORMAT = "pyroswarm-slot"
VERSION = 1
SCALARS = ("slot_minutes", "speed_m_per_min", "battery_range_m", "risk", "safe_distance_m")
ARRAYS = (
    "cells",
    "cell_xy",
    "drops_needed",
    "base_xy",
    "base_safe",
    "drone_base",
    "battery",
    "available",
    "dist_m",
    "reach",
    "mu",
    "sigma",
)
OPTIONAL = ("busy_minutes", "future", "quenched_value", "threat")
EPIGRAPH = "epigraph."  # prefix of the predictor epigraph's arrays in the npz


def save_instance(inst, path: str | Path, meta: dict | None = None) -> tuple[Path, Path]:
    """Write `inst` as path (.json) and the .npz beside it; meta: what the slot is (scenario, slot,
    seed, ...), kept as given. Returns (json path, npz path). Files are written whole or not at all."""
    from pyroswarm.outputs import staged_files

    path = Path(path)
    if path.suffix != ".json":
        raise InputError(f"slot instance file: expected a .json path, got {path}")
    arrays = {k: getattr(inst, k) for k in ARRAYS}
    arrays.update({k: getattr(inst, k) for k in OPTIONAL if getattr(inst, k) is not None})
    if inst.epigraph is not None:
        for f in dataclasses.fields(inst.epigraph):
            arrays[EPIGRAPH + f.name] = np.asarray(getattr(inst.epigraph, f.name))
    npz = path.with_suffix(".npz")
    head = {
        "format": FORMAT,
        "version": VERSION,
        "arrays": npz.name,
        **{k: float(getattr(inst, k)) for k in SCALARS},
        "base_names": list(inst.base_names),
        "weights": dataclasses.asdict(inst.weights),
        "n_cells": inst.n_cells,
        "n_bases": inst.n_bases,
        "n_drones": inst.n_drones,
        "has": sorted(k for k in (*OPTIONAL, "epigraph") if getattr(inst, k) is not None),
        "meta": meta or {},
    }
    with staged_files(path, npz) as (tmp_json, tmp_npz):
        with open(tmp_npz, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        tmp_json.write_text(json.dumps(head, indent=1) + "\n")
    return path, npz


def load_instance(path: str | Path):
    """The SlotInstance saved at path (.json, its .npz beside it). A file that is not one is an
    InputError naming it and what is wrong."""
    from pyroswarm.plan.instance import SlotInstance, Weights
    from pyroswarm.predict.export import Epigraph

    path = Path(path)
    try:
        head = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not a readable slot instance file ({type(exc).__name__}: {exc})") from None
    if not isinstance(head, dict) or head.get("format") != FORMAT:
        raise InputError(f"{path}: expected a {FORMAT} file (key format = {FORMAT!r})")
    if head.get("version") != VERSION:
        raise InputError(f"{path}: format version {head.get('version')!r}, this pyroswarm reads {VERSION}")
    npz = path.parent / str(head.get("arrays", ""))
    try:
        with np.load(npz, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        kw = {k: float(head[k]) for k in SCALARS}
        kw.update({k: arrays[k] for k in ARRAYS})
        kw.update({k: arrays[k] for k in OPTIONAL if k in arrays})
        ep = {k[len(EPIGRAPH) :]: v for k, v in arrays.items() if k.startswith(EPIGRAPH)}
        if ep:
            ep["const"] = float(ep["const"])
            kw["epigraph"] = Epigraph(**ep)
        kw["base_names"] = tuple(str(b) for b in head["base_names"])
        kw["weights"] = Weights(**head["weights"])
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{path}: incomplete slot instance ({type(exc).__name__}: {exc}; arrays in {npz})") from None
    inst = SlotInstance(**kw)
    said = (head.get("n_cells"), head.get("n_bases"), head.get("n_drones"))
    if (inst.n_cells, inst.n_bases, inst.n_drones) != said:
        raise InputError(
            f"{path}: its arrays hold {inst.n_cells} cells, {inst.n_bases} bases and "
            f"{inst.n_drones} drones, the file says {said[0]}, {said[1]}, {said[2]}"
        )
    return inst
