"""Training data on instance folders given by path (crops of real landscapes) and with quench history."""

from __future__ import annotations

import numpy as np
import pytest

from pyroswarm.data.episodes import (
    DataSettings,
    build_environment,
    crop,
    environment_specs,
    generate_environment,
    history_quench,
)
from pyroswarm.errors import InputError
from pyroswarm.fire import FireSimulator, load_instance, read_weather
from pyroswarm.fire.engine import EngineSettings
from pyroswarm.fire.landscape import bundled_instance_dir

FOLDER = str(bundled_instance_dir("Sub40x40"))  # a folder by path is read as a real instance would be


def test_crop_takes_the_window_and_clips_at_the_edge():
    lsc = load_instance("Sub40x40")
    part = crop(lsc, 5, 7, 10, 12)
    assert (part.rows, part.cols) == (10, 12)
    grid = lsc.slope_pct.reshape(lsc.rows, lsc.cols)
    assert np.array_equal(part.slope_pct.reshape(10, 12), grid[5:15, 7:19])
    assert np.array_equal(part.fuel.reshape(10, 12), lsc.fuel.reshape(lsc.rows, lsc.cols)[5:15, 7:19])
    edge = crop(lsc, 35, 30, 10, 20)
    assert (edge.rows, edge.cols) == (5, 10)
    # the crop burns as its part of the whole grid does while the fire stays inside it
    w = read_weather(lsc.resolve("Weathers/Weather7.csv"))
    ign = int(np.flatnonzero(part.burnable)[60]) + 1
    r, c = part.rc(ign)
    small = FireSimulator(part).run_states([ign], w, 2)[0]
    big = FireSimulator(lsc).run_states([lsc.cell_id(r + 5, c + 7)], w, 2)[0]
    assert small[-1].astype(bool).sum() > 1
    assert np.array_equal(small, big[:, 5:15, 7:19])


def test_folders_by_path_give_cropped_environments_around_fuel():
    settings = DataSettings(
        environments=3, fires=2, quench_variants=1, mix=1.0, instances=(), real=(FOLDER,), window=16
    )
    specs = environment_specs(settings, seed=4)
    lsc = load_instance(FOLDER)
    for spec in specs:
        assert spec.landscape == FOLDER and (spec.rows, spec.cols) == (16, 16)
        assert 0 <= spec.row0 <= lsc.rows - 16 and 0 <= spec.col0 <= lsc.cols - 16
        part, weather = build_environment(spec)
        assert part.burnable.any() and weather.n_rows > 0
    assert len({(s.row0, s.col0) for s in specs}) > 1  # crops are drawn, not fixed
    env = generate_environment(specs[0], settings, EngineSettings())
    assert env["land"].shape == (8, 16, 16) and env["y"].shape[1:] == (16, 16)
    assert environment_specs(settings, seed=4) == specs
    whole = environment_specs(DataSettings(environments=1, mix=1.0, instances=(), real=(FOLDER,), window=0), 4)
    assert whole[0].rows == 0 and build_environment(whole[0])[0].rows == lsc.rows


def test_history_quench_puts_out_a_few_burning_cells_per_fire():
    lsc = load_instance("Sub40x40")
    sim = FireSimulator(lsc)
    ign = [int(c) + 1 for c in np.flatnonzero(lsc.burnable)[[300, 700, 1100]]]
    st = sim.start(ign, read_weather(lsc.resolve("Weathers/Weather7.csv")))
    for _ in range(3):
        sim.step(st)
    rng = np.random.default_rng(0)
    assert not history_quench(st, 0.0, rng).any()
    burning = st.burning()
    counts = np.zeros(st.batch, dtype=int)
    for _ in range(20):
        mask = history_quench(st, 1.0, rng)
        assert not (mask & ~burning).any()
        assert (mask.sum(axis=(1, 2)) <= 0.3 * burning.sum(axis=(1, 2))).all()
        counts += mask.sum(axis=(1, 2))
    assert (counts[burning.sum(axis=(1, 2)) >= 10] > 0).all()
    few = sim.start(ign, read_weather(lsc.resolve("Weathers/Weather7.csv")))  # one burning cell each
    assert not history_quench(few, 1.0, rng).any()


def test_history_gives_pairs_that_start_from_quenched_cells():
    spec = environment_specs(DataSettings(environments=1, mix=1.0, instances=("Sub40x40",)), seed=11)[0]

    def saved_at_t(history):
        env = generate_environment(
            spec, DataSettings(environments=1, fires=6, quench_variants=0, history=history), EngineSettings()
        )
        burned = env["state"][:, 1] > 0.5  # burned or quenched at t
        return int((burned & ~env["y0"]).sum())  # quenched: in the burned channel, 0 in the target

    assert saved_at_t(0.0) == 0
    assert saved_at_t(1.0) > 0


@pytest.mark.parametrize("kw", [{"window": -1}, {"history": 1.5}, {"history": -0.1}])
def test_bad_settings_are_input_errors(kw):
    with pytest.raises(InputError):
        DataSettings(**kw)


def test_a_cell_put_out_earlier_is_shown_as_a_cell_without_fuel():
    """features(): at QUENCHED cells every channel but QUENCHED_KEEPS is 0 and those keep their values;
    every other cell has the features it had before the quench was encoded."""
    from pyroswarm.data import features as F
    from pyroswarm.fire.engine import BURNING, QUENCHED
    from pyroswarm.fire.weather import constant_weather

    lsc = load_instance("Sub20x20")
    sim = FireSimulator(lsc)
    state = sim.start([[95, 210]], constant_weather(20.0, 270.0, 92.0, 80.0))
    for _ in range(3):
        sim.step(state)
    burning = state.cells() == BURNING
    out = np.zeros_like(burning)
    out[0, np.nonzero(burning[0])[0][:2], np.nonzero(burning[0])[1][:2]] = True
    sim.quench(state, out)
    sim.step(state)
    q = state.cells()[0] == QUENCHED
    assert q.any()
    x = F.features(sim, state)[0]
    lc = F.landscape_channels(lsc)
    wc = F.weather_channels(sim, state.weather[0], state.period)
    raw = F.assemble(F.state_channels(state, sim.settings.period_minutes), lc, wc[None])[0]
    keep = [F.CHANNELS.index(c) for c in F.QUENCHED_KEEPS]
    zero = [k for k in range(F.N_CHANNELS) if k not in keep]
    assert np.all(x[zero][:, q] == 0) and np.array_equal(x[keep][:, q], raw[keep][:, q])
    assert raw[F.CHANNELS.index("burned")][q].all()  # what it was: a burned-out cell with fuel
    assert np.array_equal(x[:, ~q], raw[:, ~q])
