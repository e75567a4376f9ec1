"""The paper's genetic-algorithm baseline, on the same objective and predictor, with PyGAD.

A genome has one bit per usable (cell, drone) pair: the drone bombs the cell. Every genome is repaired
before it is scored, so every plan the GA returns is feasible and whole-cell (`repair`). Fitness is
minus the objective (T1). The initial population is drawn from a seeded numpy Generator; PyGAD's own
operators are seeded with the same seed (`random_seed`).
"""

from __future__ import annotations

import time

import numpy as np

from pyroswarm.plan.feasibility import nothing_to_do
from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.local import fits
from pyroswarm.plan.result import PlanResult, Status, order_sorties, score


def repair(inst: SlotInstance, pairs: np.ndarray, genome: np.ndarray) -> list[tuple[int, int]]:
    """Feasible whole-cell (drone, cell) list from a 0/1 genome over `pairs` [(cell, drone)]: a cell
    with at least ceil(g) of its bits on keeps its ceil(g) nearest drones, one with fewer is dropped;
    then each drone drops its farthest cells until battery and robust time fit, and a cell that so
    lost a drop is dropped by all its drones (whole-cell quenching), until nothing changes."""
    on = pairs[np.asarray(genome) > 0.5]
    per_cell: dict[int, list[int]] = {}
    for i, l in on:
        per_cell.setdefault(int(i), []).append(int(l))
    chosen: dict[int, list[int]] = {}
    for i, ls in per_cell.items():
        k = int(inst.drops_needed[i])
        if len(ls) < k:
            continue
        ls.sort(key=lambda l: (inst.dist_m[i, inst.drone_base[l]], l))
        for l in ls[:k]:
            chosen.setdefault(l, []).append(i)
    while True:
        lost: set[int] = set()
        for l, cells in chosen.items():
            cells.sort(key=lambda i: inst.dist_m[i, inst.drone_base[l]])
            while cells and not fits(inst, l, cells):
                lost.add(cells.pop())
        if not lost:
            break
        for l in chosen:
            chosen[l] = [i for i in chosen[l] if i not in lost]
    return [(l, i) for l, cells in chosen.items() for i in cells]


def plan_ga(
    inst: SlotInstance,
    time_limit: float = 5.0,
    gap: float = 0.0,
    seed: int = 0,
    *,
    population: int = 40,
    generations: int = 200,
) -> PlanResult:
    """GA with a wall-clock budget (`time_limit` seconds) or `generations`, whichever ends first."""
    import pygad

    t0 = time.perf_counter()
    empty = nothing_to_do("ga", inst, "", t0)
    if empty is not None:
        return empty
    pairs = np.argwhere(inst.usable())  # rows (cell, drone)
    rng = np.random.default_rng(seed)
    density = min(0.5, 2.0 * inst.n_drones / max(len(pairs), 1))
    init = (rng.random((population, len(pairs))) < density).astype(int)
    init[0] = 0  # the empty plan is always in the population

    def fitness(_ga, genome, _idx):
        return -score(inst, order_sorties(inst, repair(inst, pairs, genome))).objective

    def on_generation(_ga):
        return "stop" if time.perf_counter() - t0 > time_limit else None

    ga = pygad.GA(
        num_generations=generations,
        num_parents_mating=max(2, population // 2),
        fitness_func=fitness,
        initial_population=init,
        gene_space=[0, 1],
        gene_type=int,
        parent_selection_type="tournament",
        K_tournament=3,
        keep_elitism=2,
        crossover_type="uniform",
        mutation_type="random",
        mutation_probability=min(0.2, 2.0 / len(pairs) + 0.01),
        random_seed=int(seed),
        on_generation=on_generation,
        suppress_warnings=True,
    )
    ga.run()
    best, _, _ = ga.best_solution()
    sorties = order_sorties(inst, repair(inst, pairs, best))
    return PlanResult.from_plan(
        "ga",
        Status.HEURISTIC,
        inst,
        sorties,
        runtime_s=time.perf_counter() - t0,
        reason=f"{ga.generations_completed} generations",
    )
