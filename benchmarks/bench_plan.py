"""Solve time of the slot planners against fire size and fleet size (2 cores), with the gap of GA-free
baselines beside them. First cut: mip-ccro, mip and greedy on Sub40x40 fires after 1..8 hours of
free burn, 3 bases and 20 drones. A naive per-drone model (measured early in development) took 24-30 s (or > 300 s
at 1-3 % gap) for 40 cells and 12 drones.

    python benchmarks/bench_plan.py [--time-limit 60] [--sweep goal --seeds 20] [--objective mission|slot]
    python benchmarks/bench_plan.py --sweep goal --only 12,24,40 --pattern-phase [--time-limit 30]

--only: those seeds of the sweep. --pattern-phase: the drone-pattern branch and price alone
(`pattern_plan`, from mip-ccro's start, given the whole time limit), per seed its time, whether it
proves the gap, its gap, nodes and LP rounds; the way docs/plan.md measures a change to it.

--objective mission (the default, as missions plan): each slot's objective carries the value of the
future from engine runs over the next 11 slots (`pyroswarm.mission.future`) and counts quenched cells
as burned; slot: the paper's one-slot C_t+1 alone.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pyroswarm.data.features import features
from pyroswarm.fire import FireSimulator, load_instance, read_weather
from pyroswarm.mission.world import default_surrogate
from pyroswarm.plan.feasibility import polished_start
from pyroswarm.plan.instance import DeliveryModel, Weights, build_instance
from pyroswarm.plan.planners import PLANNERS, plain_mip_cap
from pyroswarm.plan.validate import check_plan


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--drones", type=int, default=20)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--sweep", choices=["none", "goal", "small", "full"], default="small")
    ap.add_argument("--objective", choices=["mission", "slot"], default="mission")
    ap.add_argument("--no-baselines", action="store_true", help="sweep: mip-ccro only (no benders, no GA)")
    ap.add_argument("--only", default=None, help="sweep: these seeds only (comma-separated)")
    ap.add_argument("--pattern-phase", action="store_true", help="sweep: the pattern branch and price alone")
    args = ap.parse_args()
    only = [int(s) for s in args.only.split(",")] if args.only else None
    if args.pattern_phase:
        pattern_phase(args.time_limit, only or list(range(args.seeds)), SWEEPS[args.sweep], args.objective)
        return
    lsc = load_instance("Sub40x40")
    sim = FireSimulator(lsc)
    sur = default_surrogate()
    w = read_weather(lsc.resolve("Weathers/Weather45.csv"), hold_last=True)
    base_rc = np.array([[2, 2], [37, 37], [2, 37]])
    drone_base = np.arange(args.drones) % 3
    print(
        f"Sub40x40, ignition 820, Weathers/Weather45.csv; 3 bases, {args.drones} drones; gap 0.1 %, "
        f"time limit {args.time_limit:g} s\n"
    )
    names = ("mip-ccro", "mip", "greedy")
    print(f"{'hours':>5} {'burning':>7} {'z vars':>6} {'epigraph':>8} | " + " | ".join(f"{n:>22}" for n in names))
    st = sim.start([820], w)
    for h in range(1, 9):
        sim.step(st)
        burning = st.burning()[0]
        x = features(sim, st)[0]
        te = time.perf_counter()
        ep = sur.epigraph(x, np.flatnonzero(burning.reshape(-1)), lsc.value)
        te = time.perf_counter() - te
        inst = build_instance(
            burning,
            st.intensity()[0],
            lsc.cell_size_m,
            base_rc,
            ("A", "B", "C"),
            drone_base,
            np.ones(args.drones),
            np.ones(args.drones, dtype=bool),
            slot_minutes=60,
            speed_m_per_min=900,
            battery_range_m=30000,
            kw_per_drop=KW_PER_DROP,
            safe_distance_m=300,
            risk=0.05,
            delivery=DeliveryModel(3.0, 0.4, 300.0),
            weights=Weights(10.0, 2.0, 0.0005),
            epigraph=ep,
        )
        inst = with_future(inst, sim, st, lsc.value, base_rc, args.objective)
        cells = []
        for name in ("mip-ccro", "mip", "greedy"):
            t0 = time.perf_counter()
            r = PLANNERS[name](inst, time_limit=args.time_limit, gap=1e-3)
            dt = time.perf_counter() - t0
            bad = check_plan(
                inst, r.sorties, chance=name != "mip", sortie_cap=plain_mip_cap(inst) if name == "mip" else None
            )
            cells.append(f"{dt:6.2f} s obj {r.objective:7.2f}{' !' if bad else ''}")
        print(f"{h:5d} {inst.n_cells:7d} {ep.n_z:6d} {te:7.3f}s | " + " | ".join(f"{c:>22}" for c in cells))
    if args.sweep != "none":
        sweep(
            args.time_limit,
            args.seeds,
            SWEEPS[args.sweep],
            baselines=not args.no_baselines,
            objective=args.objective,
            only=only,
        )


FUTURE_SLOTS = 11  # a 12-slot scenario's window
KW_PER_DROP = 4000.0


def with_future(inst, sim, st, value, base_rc, objective: str):
    """The instance as a mission's slot sees it under the default objective: the quenched cells'
    value and the value of the future (`mission.future.slot_future`); as it is for --objective slot."""
    if objective == "slot":
        return inst
    from dataclasses import replace

    from pyroswarm.config import ObjectiveSpec
    from pyroswarm.mission.future import slot_future

    cells = np.flatnonzero(st.burning()[0].reshape(-1))
    future = slot_future(sim, st, value, FUTURE_SLOTS, inst, base_rc, KW_PER_DROP, holdover=ObjectiveSpec().holdover)
    return replace(inst, future=future, quenched_value=value[cells])


def synthetic_instance(rng, n_cells: int, n_drones: int, n_bases: int, sur, size: int = 40, objective: str = "mission"):
    """A real engine fire with about n_cells burning cells: a seeded patchy landscape (40x40, or 60x60
    past 100 cells) under a 20 km/h wind, ignited at several cells and burned until that many burn
    (or the hour with the most burning cells); bases on random cells outside the fire, real features."""
    size = 40 if n_cells <= 100 else 60
    from pyroswarm.fire import constant_weather, generate_patchy

    lsc = generate_patchy(size, size, rng, fuel_types=("C-2", "C-3", "O-1a"), nonfuel_fraction=0.05)
    sim = FireSimulator(lsc)
    ign = [int(c) + 1 for c in rng.choice(np.flatnonzero(lsc.burnable), size=max(1, n_cells // 15), replace=False)]
    st = sim.start([ign], constant_weather(20, float(rng.integers(0, 360)), 92, 80))
    best = st.take([0])
    for _ in range(40):
        if st.burning()[0].sum() >= n_cells:
            best = st
            break
        sim.step(st)
        if st.burning()[0].sum() > best.burning()[0].sum():
            best = st.take([0])
    st = best
    burning = st.burning()[0]
    far = np.argwhere(~st.burned_or_burning()[0])
    base_rc = far[rng.choice(len(far), size=n_bases, replace=False)]
    ep = sur.epigraph(features(sim, st)[0], np.flatnonzero(burning.reshape(-1)), lsc.value)
    inst = build_instance(
        burning,
        st.intensity()[0],
        lsc.cell_size_m,
        base_rc,
        tuple(f"B{k}" for k in range(n_bases)),
        np.arange(n_drones) % n_bases,
        np.ones(n_drones),
        np.ones(n_drones, dtype=bool),
        slot_minutes=60,
        speed_m_per_min=900,
        battery_range_m=30000,
        kw_per_drop=KW_PER_DROP,
        safe_distance_m=300,
        risk=0.05,
        delivery=DeliveryModel(3.0, 0.4, 300.0),
        weights=Weights(10.0, 2.0, 0.0005),
        epigraph=ep,
    )
    return with_future(inst, sim, st, lsc.value, base_rc, objective)


def pattern_phase(time_limit: float, seeds: list[int], configs: list[tuple[int, int, int]], objective: str) -> None:
    """`pattern_plan` alone on the sweep's slots of the given seeds (gap 0.1 %)."""
    from pyroswarm.plan.patterns import pattern_plan
    from pyroswarm.plan.result import order_sorties, score

    sur = default_surrogate()
    for n_cells, n_drones, n_bases in configs:
        print(f"pattern phase alone, {n_cells} cells, {n_drones} drones, {n_bases} bases, limit {time_limit:g} s")
        for s in seeds:
            inst = synthetic_instance(np.random.default_rng(s), n_cells, n_drones, n_bases, sur, objective=objective)
            start = [(x.drone, x.cell) for x in polished_start(inst)]
            t0 = time.perf_counter()
            p = pattern_plan(inst, start, time_limit=time_limit, gap=1e-3, seed=s)
            dt = time.perf_counter() - t0
            obj = score(inst, order_sorties(inst, p.pairs)).objective
            print(
                f"  seed {s}: {dt:.2f} s, proven {p.proven}, gap {(obj - p.bound) / abs(p.bound):.4%}, "
                f"plan {obj:.1f}, root LP {p.lp:.1f}, {p.nodes} nodes, {p.rounds} LP rounds",
                flush=True,
            )


def sweep(
    time_limit: float,
    seeds: int,
    configs: list[tuple[int, int, int]],
    baselines: bool = True,
    objective: str = "mission",
    only: list[int] | None = None,
) -> None:
    sur = default_surrogate()
    print(
        f"\nEngine fires on seeded patchy landscapes, random bases outside the fire, {seeds} seeds each, gap 0.1 %, "
        f"limit {time_limit:g} s, objective {objective}; GA gets mip-ccro's wall-clock time\n"
    )
    print(
        "| cells (asked / got) | drones | bases | mip-ccro median / p90 / p95 s | of which local-search start, "
        "median / max s | benders median / p90 s | GA gap to mip-ccro, median | sorties (mip-ccro) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for n_cells, n_drones, n_bases in configs:
        tm, tb, tls, gaps, got, flown = [], [], [], [], [], []
        for s in only if only is not None else range(seeds):
            inst = synthetic_instance(np.random.default_rng(s), n_cells, n_drones, n_bases, sur, objective=objective)
            a = PLANNERS["mip-ccro"](inst, time_limit=time_limit, gap=1e-3, seed=s)
            t0 = time.perf_counter()
            polished_start(inst)  # the part of mip-ccro's time its start takes, timed again on its own
            tls.append(time.perf_counter() - t0)
            b = PLANNERS["benders"](inst, time_limit=time_limit, gap=1e-3, seed=s) if baselines else a
            g = PLANNERS["ga"](inst, time_limit=max(a.runtime_s, 0.2), seed=s) if baselines else a
            got.append(inst.n_cells)
            flown.append(len(a.sorties))
            tm.append(a.runtime_s)
            print(
                f"  seed {s}: {inst.n_cells} cells, mip-ccro {a.status} {a.runtime_s:.2f} s, gap "
                f"{a.gap if a.gap is not None else float('nan'):.4f}",
                flush=True,
            )
            tb.append(b.runtime_s)
            gaps.append((g.objective - a.objective) / max(abs(a.objective), 1e-9))
        print(
            f"| {n_cells} / {int(np.median(got))} | {n_drones} | {n_bases} | {np.median(tm):.2f} / "
            f"{np.percentile(tm, 90):.2f} / {np.percentile(tm, 95):.2f} | {np.median(tls):.2f} / {max(tls):.2f} | "
            f"{np.median(tb):.2f} / "
            f"{np.percentile(tb, 90):.2f} | "
            f"{100 * np.median(gaps):.1f} % | {int(np.median(flown))} |",
            flush=True,
        )
        print(
            f"  mip-ccro over all {len(tm)} slots: {sum(tm):.1f} s; over 5 s: {sum(t > 5.0 for t in tm)}; "
            f"at the limit: {sum(t >= time_limit for t in tm)}",
            flush=True,
        )


SWEEPS = {
    "goal": [(100, 20, 3)],
    "small": [(10, 20, 3), (50, 20, 3), (100, 20, 3)],
    "full": [(10, 20, 3), (50, 20, 3), (100, 20, 3), (200, 20, 3), (50, 5, 3), (50, 50, 3), (50, 20, 1), (50, 20, 8)],
}


if __name__ == "__main__":
    main()
