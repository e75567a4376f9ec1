"""The Gymnasium environment pyroswarm/FireSwarm-v0: Gymnasium's own checker, seeding, the mapping
between actions and plans, and registration on `import pyroswarm`."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest

import pyroswarm  # noqa: F401  (registers the environment)
from pyroswarm.errors import InputError
from pyroswarm.mission.episode import run_episode
from pyroswarm.mission.gym import ENV_ID, FireSwarmEnv, PlannerPolicy

BUNDLED = (
    "forest20-a",
    "forest20-b",
    "forest20-c",
    "forest20-d",
    "sub40-east-wind",
    "sub40-two-fronts",
    "patchy100-eight-fires",
    "worcester-vt-lf",
)


def _random_scenarios(tmp_path, n=2, seed=31):
    from pyroswarm.mission.suite import write_suite

    return [str(p) for p in write_suite(n, seed, tmp_path / "suite")]


def test_passes_gymnasiums_checker_with_warnings_as_errors(tmp_path):
    """Every bundled scenario (one base, one fire, 300 cells) and random ones, render included."""
    from gymnasium.utils.env_checker import check_env

    for scenario in [*BUNDLED, *_random_scenarios(tmp_path)]:
        env = gymnasium.make(ENV_ID, scenario=scenario, render_mode="rgb_array")
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped, skip_render_check=False)
        frame = env.unwrapped.render()
        assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8, scenario


def test_stable_baselines3_takes_the_env_as_it_is():
    """SB3's own checker raises nothing, and PPO and MaskablePPO train on the env with no wrapper."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("sb3_contrib")
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (its advice to flatten 2-D observations: MultiInputPolicy does)
        check_env(FireSwarmEnv("forest20-b"))
    env = gymnasium.make(ENV_ID, scenario="forest20-b")
    PPO("MultiInputPolicy", env, n_steps=8, batch_size=8, seed=0, device="cpu").learn(16)
    MaskablePPO("MultiInputPolicy", env.unwrapped, n_steps=8, batch_size=8, seed=0, device="cpu").learn(16)


def test_the_flat_action_and_its_masks_line_up():
    env = FireSwarmEnv("forest20-a", max_targets=8, sorties_per_drone=3)
    obs, _ = env.reset(seed=1)
    n, s, k = env.n_drones, 3, 8
    assert env.action_space.shape == (n * s,) and np.all(env.action_space.nvec == k + 1)
    masks = env.action_masks()
    assert masks.dtype == bool and masks.shape == (n * s * (k + 1),)
    per = masks.reshape(n, s, k + 1)
    for l in range(n):
        for m in range(s):
            assert np.array_equal(per[l, m], obs["action_mask"][l].astype(bool))
    # entry l * s + m of the flat action is choice m of drone l: flat and [drones, sorties] agree
    rng = np.random.default_rng(0)
    a = rng.integers(0, k + 1, size=(n, s))
    assert env.sorties(a.reshape(-1)) == env.sorties(a)


def test_the_registered_env_is_limited_to_its_scenarios_horizon():
    from pyroswarm.config import load_scenario

    for name in ("forest20-a", "sub40-east-wind"):
        env = gymnasium.make(ENV_ID, scenario=name)
        assert env.spec.max_episode_steps == load_scenario(name).general.horizon_slots


def test_reward_parts_in_info_add_up_and_the_penalty_counts_dropped_choices():
    env = FireSwarmEnv("forest20-a", max_targets=8, sorties_per_drone=3, invalid_penalty=2.5)
    ref = FireSwarmEnv("forest20-a", max_targets=8, sorties_per_drone=3)
    rng = np.random.default_rng(3)
    start = env.reset(seed=4)[1]["burn_cost"]
    ref.reset(seed=4)
    done, burned = False, 0.0
    while not done:
        a = rng.integers(0, 9, size=env.action_space.shape)
        _, r, term, trunc, info = env.step(a)
        _, r0, *_ = ref.step(a)
        assert info["burn"] + info["bases"] + info["moves"] == pytest.approx(-r0)
        assert r == pytest.approx(r0 - 2.5 * info["dropped"])
        assert info["invalid_penalty"] == 2.5 * info["dropped"]
        burned += info["burn_added"]
        done = term or trunc
    assert burned == pytest.approx(info["burn_cost"] - start)


def test_planner_features_change_nothing_but_the_time():
    """Without planner features the same actions fly the same episode; the planner's instance,
    computed when asked, is the full one."""
    a, b = FireSwarmEnv("forest20-d"), FireSwarmEnv("forest20-d", planner_features=True)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    rng = np.random.default_rng(5)
    done = False
    while not done:
        assert all(np.array_equal(oa[k], ob[k]) for k in oa)
        assert a.mission.obs.instance.future is None and b.mission.obs.instance.future is not None
        full = a.instance
        assert np.array_equal(full.future, b.instance.future) and np.array_equal(full.cells, b.instance.cells)
        act = rng.integers(0, a.k + 1, size=a.action_space.shape)
        oa, ra, ta, tra, _ = a.step(act)
        ob, rb, tb, trb, _ = b.step(act)
        assert (ra, ta, tra) == (rb, tb, trb)
        done = ta or tra


def test_render_draws_bases_and_sorties():
    from pyroswarm.mission.gym import BASE_RGB, SORTIE_RGB

    env = FireSwarmEnv("forest20-a", render_mode="rgb_array", sorties_per_drone=8)
    env.reset(seed=0)
    policy = PlannerPolicy(env, "greedy")
    before = env.render()
    assert (before == BASE_RGB).all(axis=2).sum() >= len(env.mission.world.base_rc)
    env.step(policy())
    assert env._paths and (env.render() == SORTIE_RGB).all(axis=2).any()


def test_registration_works_whichever_is_imported_first():
    for first, second in (("pyroswarm", "gymnasium"), ("gymnasium", "pyroswarm")):
        code = (
            f"import {first}, {second}\n"
            f"env = gymnasium.make('{ENV_ID}', scenario='forest20-c')\n"
            f"print(env.reset(seed=1)[1]['episode_seed'])"
        )
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        assert out.strip() == "1", (first, second)
    # Gymnasium's own way without importing pyroswarm: the module named in the id
    code = (
        f"import gymnasium\nenv = gymnasium.make('pyroswarm:{ENV_ID}', scenario='forest20-c')\n"
        f"print(env.reset(seed=1)[1]['episode_seed'])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "1"


def test_seeding_follows_gymnasium():
    env = FireSwarmEnv("forest20-c")
    a, info_a = env.reset(seed=7)
    assert info_a["episode_seed"] == 7
    b, _ = env.reset(seed=7)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    seeds = [env.reset()[1]["episode_seed"] for _ in range(3)]
    assert len(set(seeds)) == 3  # without a seed, the next episodes differ...
    env2 = FireSwarmEnv("forest20-c")
    env2.reset(seed=7)
    assert [env2.reset()[1]["episode_seed"] for _ in range(3)] == seeds  # ...and follow from the first seed


def test_a_planner_as_policy_replays_the_planners_episode():
    """With room for every sortie, a planner's actions fly exactly the episode `pyroswarm run` flies."""
    env = FireSwarmEnv("forest20-a", sorties_per_drone=16)
    obs, _ = env.reset(seed=2)
    policy = PlannerPolicy(env, "greedy")
    done, total, dropped = False, 0.0, 0
    while not done:
        obs, reward, term, trunc, info = env.step(policy(obs))
        total += reward
        dropped += info["dropped"]
        done = term or trunc
    ref = run_episode("forest20-a", "greedy", 2).summary
    assert dropped == 0
    assert info["burn_cost"] == pytest.approx(ref["burn_cost"])
    assert -total == pytest.approx(ref["mission_cost"], rel=1e-9)


def test_masked_repeated_and_empty_choices_are_dropped_and_counted():
    env = FireSwarmEnv("forest20-a", max_targets=8, sorties_per_drone=3)
    obs, _ = env.reset(seed=1)
    mask, n_targets = obs["action_mask"], int(obs["target_mask"].sum())
    k = env.action_space.nvec[0] - 1  # "no sortie"
    action = np.full((env.n_drones, 3), k)
    good = [(l, t) for l in range(mask.shape[0]) for t in range(n_targets) if mask[l, t]]
    l, t = good[0]
    action[l] = [t, t, k]  # the repeat is dropped
    if n_targets < 8:
        action[(l + 1) % mask.shape[0], 0] = 7  # an empty target slot
    sorties, dropped = env.sorties(action)
    assert [(s.drone, s.cell) for s in sorties] == [(l, int(env._listed[t]))]
    assert dropped == 1 + (n_targets < 8)
    with pytest.raises(InputError, match="action shape"):
        env.sorties(np.zeros((2, 2), dtype=np.int64))


def test_observation_lists_the_nearest_cells_first():
    env = FireSwarmEnv("sub40-two-fronts", max_targets=5)
    obs, _ = env.reset(seed=0)
    inst = env.instance
    assert inst.n_cells > 5 and obs["target_mask"].sum() == 5
    km = obs["targets"][:, 4]
    assert np.all(np.diff(km) >= 0)
    safe = np.flatnonzero(inst.base_safe)
    assert km[-1] <= np.sort(inst.dist_m[:, safe].min(axis=1))[5] / 1000.0 + 1e-6
    fire = obs["fire"]
    for row, col in obs["targets"][:, :2].astype(int):
        assert fire[row, col] == 1  # each listed cell is burning


def test_the_example_training_loop_runs(capsys):
    """examples/gym_cem.py, the loop docs/missions.md shows, on one tiny iteration."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "gym_cem.py"
    spec = importlib.util.spec_from_file_location("gym_cem", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(["--scenario", "forest20-c", "--iterations", "1", "--population", "2", "--episodes", "1"])
    out = capsys.readouterr().out
    assert "random (masked)" in out and "greedy planner" in out and "CEM final mean" in out


@pytest.mark.slow
def test_the_maskable_ppo_example_trains_and_compares(capsys):
    """examples/sb3_maskable_ppo.py for a few hundred steps: it trains, and prints the three policies."""
    pytest.importorskip("sb3_contrib")
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "sb3_maskable_ppo.py"
    spec = importlib.util.spec_from_file_location("sb3_maskable_ppo", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(["--scenario", "forest20-c", "--timesteps", "256", "--n-steps", "64", "--episodes", "1"])
    assert set(out) == {"random (masked)", "greedy planner", "MaskablePPO (256 steps)"}
    assert all(np.isfinite(v) and v <= 0 for v in out.values())  # a return is minus a cost
    assert "MaskablePPO (256 steps)" in capsys.readouterr().out


def test_random_scenarios_vary_by_seed_and_keep_the_spaces():
    env = FireSwarmEnv("random")
    first, info1 = env.reset(seed=11)
    _, info2 = env.reset(seed=12)
    again, info3 = env.reset(seed=11)
    assert info1["scenario"] != info2["scenario"] and info1["scenario"] == info3["scenario"]
    assert all(np.array_equal(first[k], again[k]) for k in first)
    assert env.observation_space.contains(first)
    for _ in range(2):
        obs, *_ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
    # a fleet smaller than the spaces': its rows past the fleet only allow "no sortie"
    n = env.mission.obs.instance.n_drones
    assert n < env.n_drones and np.all(obs["action_mask"][n:, :-1] == 0) and np.all(obs["drones"][n:] == 0)


def test_reset_options_scenario_and_ignition_and_nothing_else():
    env = FireSwarmEnv("random")
    _, info = env.reset(seed=1, options={"scenario": "forest20-a"})
    assert info["scenario"] == "forest20-a"
    assert env.reset(seed=1)[1]["scenario"] != "forest20-a"  # an option holds for its episode only
    small = FireSwarmEnv("forest20-a")
    with pytest.raises(InputError, match="unknown option"):
        small.reset(options={"scenaro": "forest20-b"})
    with pytest.raises(InputError, match="does not fit"):
        small.reset(options={"scenario": "sub40-east-wind"})
    lsc = small.mission.world.landscape
    bases = {int(r) * lsc.cols + int(c) for r, c in small.mission.world.base_rc}
    cell = int([i for i in np.flatnonzero(lsc.burnable) if int(i) not in bases][-1]) + 1
    base = min(bases) + 1
    with pytest.raises(InputError, match="holds a base"):
        small.reset(options={"ignition": [base]})
    obs, _ = small.reset(seed=0, options={"ignition": cell})
    r, c = lsc.rc(cell)
    assert obs["fire"][r, c] != 0  # the fire started there
    with pytest.raises(InputError, match="non-fuel|out of range"):
        small.reset(options={"ignition": [lsc.n_cells + 1]})


def test_random_ignition_draws_by_the_resets_seed():
    def started(env, seed):
        env.reset(seed=seed)
        return set(np.flatnonzero(env.mission.state.ignited_at[0, 1:-1, 1:-1].reshape(-1) == 0) + 1)

    env = FireSwarmEnv("forest20-a", random_ignition=True)
    a, b, c = started(env, 3), started(env, 4), started(env, 3)
    assert a != b and a == c
    fixed = FireSwarmEnv("forest20-a")
    scenario = set(fixed.mission.world.ignitions)
    assert started(fixed, 3) == started(fixed, 4) == scenario and len(a) == len(scenario)
