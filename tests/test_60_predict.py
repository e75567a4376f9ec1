"""Spread predictors: convexity by construction, metrics, training, saving."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from pyroswarm.data.dataset import batches, make_dataset
from pyroswarm.data.episodes import DataSettings
from pyroswarm.data.features import N_CHANNELS
from pyroswarm.errors import InputError
from pyroswarm.predict.metrics import Confusion, Scorer
from pyroswarm.predict.model import load_model, split_inputs
from pyroswarm.predict.picnn import ConvPICNN
from pyroswarm.predict.train import evaluate, evaluate_loss, train_model


@pytest.fixture(scope="module")
def tiny_data():
    return make_dataset(DataSettings(environments=6, fires=3, quench_variants=1), seed=3, workers=1)


@pytest.fixture(scope="module")
def trained(tiny_data):
    torch.set_num_threads(2)
    return {
        k: train_model(tiny_data, k, seed=0, max_epochs=5, patience=5, batch_size=16, hidden_u=12, hidden_z=6)
        for k in ("s", "sq")
    }


def midpoint_violations(net: ConvPICNN, x: torch.Tensor, ya: torch.Tensor, yb: torch.Tensor) -> tuple[int, float]:
    """Count (and worst excess of) f((a+b)/2) > (f(a)+f(b))/2 over every cell."""
    net = copy.deepcopy(net).double()
    with torch.no_grad():
        fa, _ = net(x, ya)
        fb, _ = net(x, yb)
        fm, _ = net(x, (ya + yb) / 2)
    excess = fm - (fa + fb) / 2
    return int(excess.numel()), float(excess.max())


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["s", "sq"])
def test_convex_in_the_convex_input_untrained_and_trained(kind, trained, tiny_data):
    gen = torch.Generator().manual_seed(5)
    in_x, in_y = (N_CHANNELS, 1) if kind == "sq" else (N_CHANNELS - 2, 2)
    nets = [ConvPICNN(in_x, in_y), ConvPICNN(in_x, in_y, hidden_z=8, layers=4), trained[kind].net]
    x_real, q_real, *_ = next(batches(tiny_data, 4))
    fx_real, _ = split_inputs(kind, x_real, q_real)
    checked = 0
    for net in nets:
        for trial in range(5):
            x = (
                torch.randn((4, in_x, 16, 16), generator=gen, dtype=torch.float64)
                if trial < 4
                else torch.from_numpy(fx_real).double()
            )
            shape = (x.shape[0], in_y, *x.shape[2:])
            ya = torch.rand(shape, generator=gen, dtype=torch.float64) * 3 - 1
            yb = torch.rand(shape, generator=gen, dtype=torch.float64) * 3 - 1
            n, worst = midpoint_violations(net, x, ya, yb)
            assert worst <= 1e-6, worst
            checked += n
    assert checked >= 10_000


def test_a_nonconvex_net_is_caught():
    """The midpoint check can fail: negative weights on the convex path break convexity."""
    net = ConvPICNN(3, 1, layers=3).double()
    with torch.no_grad():
        for w in net.wz:
            w.weight.copy_(-w.weight.abs() * 5)
    gen = torch.Generator().manual_seed(0)
    x = torch.randn((8, 3, 10, 10), generator=gen, dtype=torch.float64)
    worst = max(
        midpoint_violations(
            net,
            x,
            torch.rand((8, 1, 10, 10), generator=gen, dtype=torch.float64) * 4 - 2,
            torch.rand((8, 1, 10, 10), generator=gen, dtype=torch.float64) * 4 - 2,
        )[1]
        for _ in range(5)
    )
    assert worst > 1e-6


def test_projection_keeps_convex_path_nonnegative():
    net = ConvPICNN(3, 1)
    with torch.no_grad():
        net.wz[0].weight.fill_(-1.0)
    net.project()
    assert all((w.weight >= 0).all() for w in net.wz)


def test_confusion_exact_small_case():
    c = Confusion()
    c.update(np.array([1, 1, 0, 0, 1]), np.array([1, 0, 0, 1, 1]))
    s = c.scores(iou=True)
    assert s == {"sensitivity": 2 / 3, "specificity": 1 / 2, "precision": 2 / 3, "accuracy": 3 / 5, "iou": 2 / 4}


def test_persistence_scores_nothing_on_the_frontier():
    y0 = np.array([[1, 0, 0]], dtype=float)
    y = np.array([[1, 1, 0]], dtype=float)
    sc = Scorer()
    sc.update(y0, y, y0, np.ones_like(y0, dtype=bool))  # predicting Map_t+1 = Map_t
    rep = sc.report()
    assert rep["frontier"]["sensitivity"] == 0.0 and rep["persistence"]["frontier"]["sensitivity"] == 0.0
    assert rep["all"]["accuracy"] == pytest.approx(2 / 3)


def test_training_learns_and_round_trips(trained, tiny_data, tmp_path):
    for kind, model in trained.items():
        scores = evaluate(model, tiny_data)
        assert set(scores) >= {"all", "frontier", "persistence", "burn_cost"}
        torch.manual_seed(0)
        fresh = ConvPICNN(model.net.in_x, model.net.in_y, hidden_u=12, hidden_z=6)
        assert evaluate_loss(model.net, kind, tiny_data) < 0.5 * evaluate_loss(fresh, kind, tiny_data), kind
        model.save(tmp_path / f"{kind}.pt")
        back = load_model(tmp_path / f"{kind}.pt")
        x, q, *_ = next(batches(tiny_data, 4))
        assert np.array_equal(back.predict(x, q), model.predict(x, q))
        assert back.kind == kind and back.meta["seed"] == 0
    with pytest.raises(InputError, match="not a pyroswarm model"):
        (tmp_path / "junk.pt").write_bytes(b"junk")
        load_model(tmp_path / "junk.pt")


def test_same_seed_same_weights(tiny_data):
    a = train_model(tiny_data, "sq", seed=4, max_epochs=1, batch_size=16, hidden_u=8, hidden_z=4)
    b = train_model(tiny_data, "sq", seed=4, max_epochs=1, batch_size=16, hidden_u=8, hidden_z=4)
    c = train_model(tiny_data, "sq", seed=5, max_epochs=1, batch_size=16, hidden_u=8, hidden_z=4)
    sa, sb, sc = (m.net.state_dict() for m in (a, b, c))
    assert all(torch.allclose(sa[k], sb[k], atol=1e-6) for k in sa)  # stated tolerance: 1e-6 per weight
    assert not all(torch.allclose(sa[k], sc[k], atol=1e-6) for k in sa)


def test_epigraph_on_the_window_around_the_fire_equals_the_whole_grids():
    """On a big landscape the epigraph is built on the fire's window: the same burn cost C(q) for any
    quench vector, the same variables, at a fraction of the work."""
    from pyroswarm.data.features import features
    from pyroswarm.fire import FireSimulator, constant_weather, generate_patchy
    from pyroswarm.mission.world import default_surrogate

    lsc = generate_patchy(240, 240, np.random.default_rng(4), nonfuel_fraction=0.05)
    sim = FireSimulator(lsc)
    idx = np.flatnonzero(lsc.burnable.reshape(-1))
    r, c = np.divmod(idx, 240)
    ign = [int(i) + 1 for i in idx[(r >= 110) & (r < 115) & (c >= 110) & (c < 115)][:3]]  # 1-based ids
    st = sim.start([ign], constant_weather(30, 270, 92, 80))
    for _ in range(4):
        sim.step(st)
    sur = default_surrogate()
    x = features(sim, st)[0]
    q = np.flatnonzero(st.burning()[0].reshape(-1))
    full = sur.epigraph(x, q, lsc.value)
    rr, cc = np.nonzero(st.ever_ignited()[0])
    m = sur.window_margin()
    assert (np.ptp(rr) + 2 * m + 1) * (np.ptp(cc) + 2 * m + 1) * 4 < 240 * 240  # the window, not the grid
    near = sur.epigraph_near(x, q, lsc.value, st.ever_ignited()[0])
    assert near.n_z == full.n_z and np.array_equal(np.sort(near.z_cell), np.sort(full.z_cell))
    qs = np.random.default_rng(0).integers(0, 2, (len(q), 6)).astype(float)
    assert np.allclose(
        full.const + full.obj @ full.forward(qs), near.const + near.obj @ near.forward(qs), rtol=0, atol=1e-9
    )
