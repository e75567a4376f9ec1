"""Dataset files: environments of pairs with their metadata, made in a process pool.

A dataset file is a compressed numpy `.npz`: key `meta` holds JSON (pyroswarm version, seed, settings,
channel names, one spec per environment), and each environment e holds arrays `e{e}/{name}` as made
by `pyroswarm.data.episodes.generate_environment`. Feature stacks are assembled when batches are
drawn, so a file stays small.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pyroswarm import __version__
from pyroswarm.data.augment import N_TRANSFORMS, transform_features, transform_maps
from pyroswarm.data.episodes import DataSettings, environment_specs, generate_environment
from pyroswarm.data.features import CHANNELS, assemble
from pyroswarm.errors import InputError
from pyroswarm.fire.engine import EngineSettings

FORMAT = "pyroswarm-dataset-1"
ARRAYS = ("land", "value", "weather", "state", "period", "q", "y", "y0")


@dataclass
class Dataset:
    """Environments of pairs. envs[e] maps array name -> array (see `generate_environment`)."""

    envs: list[dict[str, np.ndarray]]
    meta: dict = field(default_factory=dict)

    @property
    def n_pairs(self) -> int:
        return int(sum(len(e["period"]) for e in self.envs))

    def subset(self, env_index: list[int]) -> Dataset:
        return Dataset([self.envs[i] for i in env_index], dict(self.meta))

    def save(self, path: str | Path) -> None:
        """Write atomically: a failed write leaves an existing file whole."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        from pyroswarm.jsonsafe import dumps

        arrays = {"meta": np.array(dumps(self.meta))}
        for e, env in enumerate(self.envs):
            for k in ARRAYS:
                arrays[f"e{e}/{k}"] = env[k]
        from pyroswarm.outputs import staged_files

        with staged_files(path) as (tmp,), tmp.open("wb") as fh:
            np.savez_compressed(fh, **arrays)


def load_dataset(path: str | Path) -> Dataset:
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: dataset file not found")
    from pyroswarm.fire.io import NPZ_ERRORS, open_npz

    try:
        with open_npz(path, "pyroswarm dataset") as d:
            meta = json.loads(str(d["meta"]))
            if meta.get("format") != FORMAT:
                raise InputError(
                    f"{path}: not a pyroswarm dataset (format {meta.get('format')!r}, expected {FORMAT!r})"
                )
            n = meta["environments"]
            envs = [{k: d[f"e{e}/{k}"] for k in ARRAYS} for e in range(n)]
    except InputError:
        raise  # already one line naming the file (a FIFO, a cut archive, another format)
    except (*NPZ_ERRORS, TypeError, AttributeError) as exc:  # TypeError/AttributeError: meta not a dict
        raise InputError(f"{path}: cannot read dataset ({type(exc).__name__}: {exc})") from None
    return Dataset(envs, meta)


def _work(args):
    spec, settings, engine = args
    return generate_environment(spec, settings, engine)


def make_dataset(
    settings: DataSettings,
    seed: int,
    engine: EngineSettings | None = None,
    workers: int = 2,
    on_env: Callable[[], None] | None = None,
    backend: str = "process",
    address: str | None = None,
) -> Dataset:
    """Generate every environment of `settings` (seeded) on `workers` processes, or on Ray
    (`pyroswarm.parallel.run_tasks`: the same environments either way)."""
    from pyroswarm.parallel import run_tasks

    engine = engine or EngineSettings()
    specs = environment_specs(settings, seed)
    jobs = [(s, settings, engine) for s in specs]
    envs = run_tasks(
        _work,
        jobs,
        backend=backend,
        workers=workers,
        address=address,
        on_result=(lambda k, env: on_env()) if on_env else None,
    )
    meta = {
        "format": FORMAT,
        "pyroswarm": __version__,
        "seed": seed,
        "settings": asdict(settings),
        "engine": {
            "period_minutes": engine.period_minutes,
            "ros_cv": engine.ros_cv,
            "ros_threshold_m_min": engine.ros_threshold_m_min,
            "hfi_threshold_kw_m": engine.hfi_threshold_kw_m,
        },
        "channels": list(CHANNELS),
        "environments": len(envs),
        "specs": [asdict(s) for s in specs],
        "pairs": int(sum(len(e["period"]) for e in envs)),
    }
    from pyroswarm.jsonsafe import dumps

    return Dataset(envs, json.loads(dumps(meta)))  # JSON-normal, as a loaded file has it


def env_features(env: dict[str, np.ndarray], idx: np.ndarray) -> np.ndarray:
    """float32 [n, C, H, W] feature stacks of pairs `idx` of one environment."""
    per = env["period"][idx].astype(np.int64)
    return assemble(env["state"][idx].astype(np.float32), env["land"], env["weather"][per].astype(np.float32))


def batches(
    ds: Dataset, batch_size: int, rng: np.random.Generator | None = None, augment: bool = False, quenched: bool = True
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Yield (x [B,C,H,W], q [B,H,W], y [B,H,W], y0 [B,H,W], value [B,H,W]) per environment chunk.

    With `rng`, environments and pairs are shuffled; with `augment`, each batch goes through a random
    dihedral transform. `quenched=False` keeps only the pairs without quenching (Convex-NN-S data).
    """
    order = np.arange(len(ds.envs)) if rng is None else rng.permutation(len(ds.envs))
    chunks = []
    for e in order:
        env = ds.envs[e]
        idx = np.arange(len(env["period"]))
        if not quenched:
            idx = idx[~(env["q"].reshape(len(idx), -1) > 0).any(axis=1)]
        if rng is not None:
            idx = rng.permutation(idx)
        chunks += [(e, idx[i : i + batch_size]) for i in range(0, len(idx), batch_size)]
    if rng is not None:
        chunks = [chunks[i] for i in rng.permutation(len(chunks))]
    for e, idx in chunks:
        env = ds.envs[e]
        x = env_features(env, idx)
        q = env["q"][idx].astype(np.float32)
        y = env["y"][idx].astype(np.float32)
        y0 = env["y0"][idx].astype(np.float32)
        v = np.broadcast_to(env["value"], y.shape).astype(np.float32)
        if augment and rng is not None:
            k = int(rng.integers(N_TRANSFORMS))
            x = transform_features(x, k)
            q, y, y0, v = (transform_maps(a, k) for a in (q, y, y0, v))
        yield x, q, y, y0, v
