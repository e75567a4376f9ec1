"""Big missions: the stages of one slot on the bundled 100x100 fire (`patchy100-eight-fires`, 5 bases,
50 drones) and on the same fire moved into a 500x500 landscape with 100 drones, timed one by one:
the engine features, the predictor's LP epigraph (on the fire's window, as missions build it, and on
the whole grid), the value of the future (engine runs), the slot
instance, `mip-ccro` to a 1 % gap within 30 s (its proven gap beside it), and the report's GIF frames
of an episode of that size.

    python benchmarks/bench_big.py [--time-limit 30] [--sizes 100,500]
"""

from __future__ import annotations

import argparse
import re
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from pyroswarm.config import bundled_scenarios, load_scenario
from pyroswarm.data.features import features
from pyroswarm.mission.future import future_damage
from pyroswarm.mission.world import build_world, default_surrogate, ignite, slot_instance
from pyroswarm.plan.planners import PLANNERS
from pyroswarm.report.episode import episode_frames

NAME = "patchy100-eight-fires"


def scenario_file(size: int, folder: Path) -> Path:
    """The bundled big fire at its size (100), or moved to the middle of a size x size landscape
    with twice the drones per base."""
    text = bundled_scenarios()[NAME].read_text()
    if size != 100:
        shift = size // 2 - 50
        text = text.replace("rows = 100", f"rows = {size}").replace("cols = 100", f"cols = {size}")
        text = re.sub(r"\[(\d+), (\d+)\]", lambda m: f"[{int(m[1]) + shift}, {int(m[2]) + shift}]", text)
        text = re.sub(r"(?m)^row = (\d+)$", lambda m: f"row = {int(m[1]) + shift}", text)
        text = re.sub(r"(?m)^col = (\d+)$", lambda m: f"col = {int(m[1]) + shift}", text)
        text = text.replace("drones = 10", "drones = 20")
    path = folder / f"big{size}.toml"
    path.write_text(text)
    return path


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def measure(size: int, folder: Path, sur, time_limit: float) -> str:
    """One table row: the stages of the first slot at this size."""
    scn = load_scenario(scenario_file(size, folder))
    world = build_world(scn)
    state = ignite(world)
    burning = np.flatnonzero(state.burning()[0].reshape(-1))
    n = len(world.drone_base)
    x, t_feat = timed(lambda: features(world.sim, state.take([0]))[0])
    _, t_full = timed(lambda: sur.epigraph(x, burning, world.landscape.value))
    _, t_epi = timed(lambda: sur.epigraph_near(x, burning, world.landscape.value, state.ever_ignited()[0]))
    _, t_fut = timed(
        lambda: future_damage(
            world.sim,
            state.take([0]),
            world.landscape.value,
            int(scn.general.horizon_slots) - 1,
            samples=scn.objective.future_samples,
        )
    )
    inst, t_inst = timed(lambda: slot_instance(world, state, np.ones(n), np.ones(n, dtype=bool), sur))
    res, t_plan = timed(lambda: PLANNERS["mip-ccro"](inst, time_limit=time_limit, gap=0.01))
    ep = SimpleNamespace(
        frames=np.repeat(state.cells()[0][None], 13, axis=0), base_rc=world.base_rc, slots=[], scenario=scn
    )
    _, t_gif = timed(lambda: episode_frames(ep))
    gap = "–" if res.gap is None else f"{100 * res.gap:.2f} %"
    return (
        f"| {size}x{size} | {n} | {len(burning)} | {t_feat:.2f} s | {t_epi:.2f} s ({t_full:.2f} s) | "
        f"{t_fut:.2f} s | {t_inst:.2f} s | {t_plan:.1f} s ({res.status.value}) | {gap} | {t_gif:.2f} s |"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--sizes", default="100,500")
    args = ap.parse_args()
    sur = default_surrogate()
    print(
        "| landscape | drones | burning cells | features | epigraph: fire's window (whole grid) | "
        "value of the future | instance (all) | mip-ccro | gap | GIF frames (13 slots) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for size in (int(s) for s in args.sizes.split(",")):
            print(measure(size, Path(tmp), sur, args.time_limit), flush=True)


if __name__ == "__main__":
    main()
