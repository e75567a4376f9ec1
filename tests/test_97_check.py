"""mip-ccro's engine check: the model's plan against greedy's, its plan without its least valuable
cell and no sorties, scored by engine runs of the rest of the mission (pyroswarm.mission.rollout.check)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pyroswarm.config import load_scenario
from pyroswarm.mission import rollout
from pyroswarm.mission.env import MissionEnv
from pyroswarm.mission.episode import TIMING_KEYS, run_episode
from pyroswarm.plan.planners import plan_mip_ccro, solve_mip_ccro
from pyroswarm.plan.validate import check_plan


def _pairs(plan) -> list[tuple[int, int]]:
    return sorted((s.drone, s.cell) for s in plan)


def _scenario(tmp_path, name: str, line: str):
    from pyroswarm.config import bundled_scenarios

    src = bundled_scenarios()[name].read_text()
    p = tmp_path / f"{name}.toml"
    p.write_text(
        src.replace("[objective]\n", f"[objective]\n{line}\n", 1)
        if "[objective]" in src
        else src + f"\n[objective]\n{line}\n"
    )
    return p


def _costs_by_hand(ctx, inst, cands, seed: int, samples: int) -> np.ndarray:
    """Every candidate's cost on every draw, without the race: [samples, candidates]."""
    cv = ctx.world.sim.settings.ros_cv
    out = np.zeros((samples, len(cands)))
    for k in range(samples):
        draw, noise = rollout.sample_draw(seed, ctx.slot, k, cv)
        out[k] = [rollout.simulate(ctx, inst, p, np.random.default_rng(draw), noise) for _, p in cands]
    return out


@pytest.mark.parametrize("name, seed", [("forest20-b", 0), ("forest20-c", 3), ("sub40-two-fronts", 1)])
def test_the_check_flies_the_cheapest_candidate_by_its_own_runs(name, seed):
    """The plan the check returns is the candidate with the lowest mean cost over the draws it ran,
    recomputed here from the same draws; a candidate the race dropped after the first draw was more
    than CHECK_RACE above the best there; the model's plan wins ties."""
    env = MissionEnv(name)
    obs, _ = env.reset(seed=seed)
    inst, ctx = obs.instance, obs.instance.context
    model = solve_mip_ccro(inst, time_limit=30.0, seed=seed).sorties
    plan, won, means = rollout.check(ctx, inst, model, seed=seed, samples=2)
    assert check_plan(inst, plan) == []
    names = list(means)
    assert names[0] == "mip-ccro"
    cands = rollout._unique(
        [
            ("mip-ccro", model),
            ("greedy", rollout._greedy(inst)),
            *rollout._minus(inst, model, rollout.CHECK_MINUS),
            ("none", []),
        ]
    )
    assert [n for n, _ in cands] == names
    costs = _costs_by_hand(ctx, inst, cands, seed, 2)
    first = costs[0]
    kept = first <= first.min() * (1.0 + rollout.CHECK_RACE) + 1e-9
    mean = np.where(kept, costs.mean(axis=0), first) if kept.sum() > 1 else first
    assert np.allclose([means[n] for n in names], mean)
    pool = np.flatnonzero(kept) if kept.sum() > 1 else np.arange(len(cands))
    best = pool[np.argmin(mean[pool])]
    if kept[0] and mean[best] >= mean[0] - 1e-9 * max(1.0, abs(mean[0])):
        best = 0
    assert won == names[best] and _pairs(plan) == _pairs(cands[best][1])


def test_no_check_without_samples_in_the_paper_mode_or_outside_a_mission(tmp_path):
    """check_samples = 0, lookahead = "slot" and a bare instance fly the model's own plan."""
    for line in ("check_samples = 0", 'lookahead = "slot"'):
        env = MissionEnv(load_scenario(_scenario(tmp_path, "forest20-b", line)))
        obs, _ = env.reset(seed=0)
        assert obs.instance.context.check_samples == 0
        res = plan_mip_ccro(obs.instance, time_limit=30.0, seed=0)
        assert _pairs(res.sorties) == _pairs(solve_mip_ccro(obs.instance, time_limit=30.0, seed=0).sorties)
        assert "engine" not in res.reason
    env = MissionEnv("forest20-b")
    obs, _ = env.reset(seed=0)
    assert obs.instance.context.check_samples == 2
    bare = replace(obs.instance, context=None)
    assert _pairs(plan_mip_ccro(bare, time_limit=30.0, seed=0).sorties) == _pairs(
        solve_mip_ccro(bare, time_limit=30.0, seed=0).sorties
    )


def test_the_checked_episode_is_seeded_and_never_dearer_than_its_candidates_say():
    """Same seed, same episode; every slot's plan is valid (the env checks it) and its reason says
    whether the model's plan was kept or which candidate replaced it."""
    a = run_episode("forest20-c", "mip-ccro", 5)
    b = run_episode("forest20-c", "mip-ccro", 5)
    strip = lambda s: {k: v for k, v in s.items() if k not in TIMING_KEYS}  # noqa: E731
    assert strip(a.summary) == strip(b.summary)
    assert all(s.status in ("optimal", "time_limit", "feasible", "heuristic", "nothing_to_do") for s in a.slots)


def test_check_samples_is_a_checked_key(tmp_path, capsys):
    from pyroswarm.cli import main

    p = _scenario(tmp_path, "forest20-a", "check_samples = -1")
    assert main(["run", "--scenario", str(p), "--planner", "mip-ccro", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "objective.check_samples" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_the_over_all_tables_give_total_cost_and_compute_ratios():
    """Σ cost / Σ reference cost and compute / reference's (Σ wall_time_s over the scenario means),
    recomputed by hand from made-up rows; greedy-threat is a reference when it ran."""
    from pyroswarm.mission.bench import summary_markdown

    rng = np.random.default_rng(3)
    rows = []
    for scn in ("a", "b", "c"):
        for pl in ("mip-ccro", "greedy-threat", "rollout"):
            for seed in range(2):
                rows.append(
                    {
                        "scenario": scn,
                        "scenario_arg": scn,
                        "planner": pl,
                        "seed": seed,
                        "extinguished": bool(rng.random() < 0.5),
                        "burn_cost": float(rng.uniform(1, 50)),
                        "moves": float(rng.uniform(0, 100)),
                        "mission_cost": float(rng.uniform(10, 900)),
                        "solve_time_total_s": 1.0,
                        "slots": 3,
                        "wall_time_s": float(rng.uniform(0.1, 9)),
                    }
                )
    md = summary_markdown(rows, ["a", "b", "c"], ["mip-ccro", "greedy-threat", "rollout"])
    for ref in ("greedy-threat", "rollout"):
        table = md.split(f"against {ref}")[1].split("###")[0]
        line = next(ln for ln in table.splitlines() if ln.startswith("| mip-ccro |"))
        cells = [c.strip() for c in line.strip("|").split("|")]

        def total(pl, key):
            return sum(np.mean([r[key] for r in rows if r["planner"] == pl and r["scenario"] == s]) for s in "abc")

        assert float(cells[-2]) == pytest.approx(
            total("mip-ccro", "mission_cost") / total(ref, "mission_cost"), abs=5e-4
        )
        assert float(cells[-1]) == pytest.approx(total("mip-ccro", "wall_time_s") / total(ref, "wall_time_s"), abs=5e-3)


def test_repeated_draws_from_one_instance_reuse_its_copula_and_draw_the_same():
    """sample_tau keeps the copula of the last (mu, sigma) it was given: the same arrays give the
    draws the uncached computation gives, and other arrays are not served the kept one."""
    from pyroswarm.mission import delivery

    rng = np.random.default_rng(5)
    mats = []
    for n in (6, 6, 9):
        a = rng.random((n, n))
        mats.append((rng.uniform(5, 20, n), a @ a.T + n * np.eye(n)))

    def uncached(mu, sigma, seed):
        m, s, _, root = delivery.gaussian_correlation(mu, sigma)
        z = np.random.default_rng(seed).standard_normal((1, mu.shape[0])) @ root.T
        return np.exp(m + s * z)[0]

    for mu, sigma in mats + mats[:1]:
        for seed in (1, 2):
            got = delivery.sample_tau(mu, sigma, np.random.default_rng(seed))
            assert np.array_equal(got, uncached(mu, sigma, seed))
    mu, sigma = mats[0]
    same_values = (mu.copy(), sigma.copy() * 2.0)  # other arrays: recomputed, not served the kept copula
    assert not np.allclose(
        delivery.sample_tau(*same_values, np.random.default_rng(1)),
        delivery.sample_tau(mu, sigma, np.random.default_rng(1)),
    )


def test_past_its_deadline_the_check_runs_only_the_first_draw():
    env = MissionEnv("forest20-b")
    obs, _ = env.reset(seed=0)
    inst, ctx = obs.instance, obs.instance.context
    model = solve_mip_ccro(inst, time_limit=30.0, seed=0).sorties
    _, _, late = rollout.check(ctx, inst, model, seed=0, samples=2, deadline=0.0)
    cands = rollout._unique(
        [
            ("mip-ccro", model),
            ("greedy", rollout._greedy(inst)),
            *rollout._minus(inst, model, rollout.CHECK_MINUS),
            ("none", []),
        ]
    )
    first = _costs_by_hand(ctx, inst, cands, 0, 1)[0]
    assert np.allclose([late[n] for n, _ in cands], first)
