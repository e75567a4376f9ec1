"""Training data: dihedral equivariance with the engine, seeded generation, files, grids as data."""

from __future__ import annotations

import numpy as np
import pytest

from pyroswarm.data import augment
from pyroswarm.data.dataset import batches, load_dataset, make_dataset
from pyroswarm.data.episodes import DataSettings, random_quench
from pyroswarm.data.features import CHANNELS, N_CHANNELS, features, target
from pyroswarm.data.grids import grids_dataset
from pyroswarm.errors import InputError
from pyroswarm.fire import FireSimulator, constant_weather, generate_patchy, load_instance, read_weather
from pyroswarm.fire.engine import BURNING, QUENCHED, drops_needed
from pyroswarm.fire.runs import RunSpec, write_run_outputs


def _cases():
    sub = load_instance("Sub20x20")  # real terrain: slope and aspect must turn with the grid
    yield sub, read_weather(sub.resolve("Weathers/Weather12.csv")), 230
    pat = generate_patchy(24, 31, np.random.default_rng(2), relief_m=60, nonfuel_fraction=0.1)  # not square
    yield pat, constant_weather(22, 300, 91, 80), int(np.flatnonzero(pat.burnable)[300]) + 1


@pytest.mark.parametrize("k", range(8))
def test_transform_then_simulate_equals_simulate_then_transform(k):
    for lsc, w, ign in _cases():
        lsc.check_ignition(ign)
        base = FireSimulator(lsc).run_states([ign], w, 8)[0]
        lk, wk = augment.transform_landscape(lsc, k), augment.transform_weather(w, k)
        ik = augment.transform_cell(ign, lsc.rows, lsc.cols, k)
        moved = FireSimulator(lk).run_states([ik], wk, 8)[0]
        assert np.array_equal(moved, augment.transform_maps(base, k))
        assert base[-1].astype(bool).sum() > 5


@pytest.mark.parametrize("k", range(8))
def test_feature_transform_matches_features_of_transformed_fire(k):
    for lsc, w, ign in _cases():
        sim = FireSimulator(lsc)
        st = sim.start([ign], w)
        for _ in range(3):
            sim.step(st)
        lk = augment.transform_landscape(lsc, k)
        simk = FireSimulator(lk)
        stk = simk.start([augment.transform_cell(ign, lsc.rows, lsc.cols, k)], augment.transform_weather(w, k))
        for _ in range(3):
            simk.step(stk)
        f, fk = features(sim, st), features(simk, stk)
        assert f.shape[1] == N_CHANNELS
        assert np.allclose(augment.transform_features(f, k), fk, atol=1e-5)


@pytest.mark.parametrize("k", range(8))
def test_a_nodata_mask_turns_with_the_grid(k):
    from dataclasses import replace

    lsc = generate_patchy(5, 7, np.random.default_rng(0), nonfuel_fraction=0.0)
    mask = np.zeros(lsc.n_cells, dtype=bool)
    mask[[0, 3, 12]] = True
    lk = augment.transform_landscape(replace(lsc, nodata=mask), k)
    assert np.array_equal(lk.nodata.reshape(lk.rows, lk.cols), augment.transform_maps(mask.reshape(5, 7), k))


def test_transforms_form_the_dihedral_group():
    a = np.arange(12.0).reshape(3, 4)
    seen = {augment.transform_maps(a, k).tobytes() + bytes(augment.transform_maps(a, k).shape) for k in range(8)}
    assert len(seen) == 8
    assert augment.transform_azimuth(0.0, 1) == 270.0 and augment.transform_azimuth(90.0, 4) == 270.0


def test_random_quench_only_on_burning_cells():
    lsc = load_instance("Sub40x40")
    sim = FireSimulator(lsc)
    st = sim.start([1065, 820, 1300], read_weather(lsc.resolve("Weathers/Weather204.csv")))
    for _ in range(4):
        sim.step(st)
    q = random_quench(st, 4000.0, np.random.default_rng(0))
    burning = st.burning()
    assert (q[~burning] == 0).all() and (q > 0).any() and (q <= 1).all()
    need = drops_needed(st.intensity(), 4000.0)
    drops = q * need
    assert np.allclose(drops, np.round(drops))  # whole drops
    sim.quench(st, q >= 1)
    assert (st.cells()[q >= 1] == QUENCHED).all() and not target(st)[q >= 1].any()


def test_dataset_is_seeded_and_round_trips(tmp_path):
    settings = DataSettings(environments=4, fires=2, quench_variants=1)
    a = make_dataset(settings, seed=11, workers=1)
    b = make_dataset(settings, seed=11, workers=2)
    c = make_dataset(settings, seed=12, workers=1)
    assert a.n_pairs == b.n_pairs > 0
    for ea, eb in zip(a.envs, b.envs, strict=True):
        for key in ("state", "q", "y", "weather"):
            assert np.array_equal(ea[key], eb[key])
    assert a.meta["specs"] != c.meta["specs"]
    a.save(tmp_path / "d.npz")
    back = load_dataset(tmp_path / "d.npz")
    assert back.meta == a.meta and back.n_pairs == a.n_pairs
    x, q, y, y0, v = next(batches(back, 8))
    assert x.shape[1] == len(CHANNELS) and q.shape == y.shape == y0.shape == v.shape
    # a quenched pair: the quenched cells are 0 at t+1; unquenched pairs have q = 0
    env = back.envs[0]
    full = env["q"] >= 1
    assert not env["y"][full].any()
    (tmp_path / "bad.npz").write_bytes(b"not a dataset")
    with pytest.raises(InputError, match="bad.npz: not a pyroswarm dataset"):
        load_dataset(tmp_path / "bad.npz")


def test_grids_folder_as_data(tmp_path):
    lsc = load_instance("Sub20x20")
    specs = [RunSpec(359, "Weathers/Weather5.csv", 0), RunSpec(124, "Weathers/Weather77.csv", 1)]
    ws = [read_weather(lsc.resolve(s.weather)) for s in specs]
    sim = FireSimulator(lsc)
    states = sim.run_states([s.ignition for s in specs], ws, 8)
    write_run_outputs(tmp_path, states, {})
    runs = tmp_path / "runs.csv"
    runs.write_text("ignition,weather\n" + "".join(f"{s.ignition},{s.weather}\n" for s in specs))
    ds = grids_dataset(lsc, runs, tmp_path)
    assert len(ds.envs) == 2 and ds.n_pairs == 16
    for k, env in enumerate(ds.envs):
        burned = (states[k] == 1) | (states[k] == 2)
        assert np.array_equal(env["y"], burned[1:]) and np.array_equal(env["y0"], burned[:-1])
        rebuilt = env["state"][:, 0].astype(bool)
        assert (rebuilt <= burned[:-1]).all()
        # the engine's burning cells are burning in the rebuilt state too, unless they burned out early
        assert (rebuilt | ~(states[k][:-1] == BURNING)).mean() > 0.99
    # the same runs as the Cell2Fire binary numbers its files: ForestGrid00 the ignition, NN the state
    # after NN + 1 periods, no file for 1 period: the pairs are those from hour 2 on
    import shutil

    c2f = tmp_path / "c2f" / "Grids"
    for k in (1, 2):
        (c2f / f"Grids{k}").mkdir(parents=True)
        shutil.copy(tmp_path / "Grids" / f"Grids{k}" / "ForestGrid00.csv", c2f / f"Grids{k}" / "ForestGrid00.csv")
        for h in range(2, 9):
            shutil.copy(
                tmp_path / "Grids" / f"Grids{k}" / f"ForestGrid{h:02d}.csv",
                c2f / f"Grids{k}" / f"ForestGrid{h - 1:02d}.csv",
            )
    c = grids_dataset(lsc, runs, tmp_path / "c2f", numbering="cell2fire")
    assert c.n_pairs == 12 and c.meta["numbering"] == "cell2fire"
    for env, ref in zip(c.envs, ds.envs, strict=True):
        assert env["period"].tolist() == list(range(2, 8))
        for key in ("y", "y0", "weather"):
            assert np.array_equal(env[key], ref[key][2:]), key
        st, rs = env["state"].astype(np.float32), ref["state"][2:].astype(np.float32)
        assert np.array_equal(st[:, [0, 1, 3]], rs[:, [0, 1, 3]])
        # a burning cell's age: where it first burned in the unwritten hour 1, it looks an hour younger
        assert np.all((st[:, 2] == rs[:, 2]) | np.isclose(rs[:, 2] - st[:, 2], 1 / 8, atol=1e-3))
    # read as true hours, the same files would pair hour 0 with hour 2: a different, wrong dataset
    wrong = grids_dataset(lsc, runs, tmp_path / "c2f")
    assert wrong.n_pairs == 14 and not np.array_equal(wrong.envs[0]["y0"][1], ds.envs[0]["y0"][1])
