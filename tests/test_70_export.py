"""The numpy surrogate equals the torch network; its LP epigraph is exact where the planner needs it."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from pyroswarm.predict.export import ConvexSurrogate, conv
from pyroswarm.predict.model import SpreadModel
from pyroswarm.predict.picnn import ConvPICNN


@pytest.fixture(scope="module")
def net_and_surrogate():
    torch.manual_seed(3)
    net = ConvPICNN(24, 1, hidden_u=12, hidden_z=6, layers=3)
    with torch.no_grad():  # make the gates and biases lively, as after training
        for p in net.parameters():
            p.add_(torch.randn_like(p) * 0.3)
    net.project()
    net.eval()
    return net, ConvexSurrogate.from_model(SpreadModel("sq", net, {}))


def test_numpy_conv_equals_torch():
    rng = np.random.default_rng(0)
    w, x, b = rng.normal(size=(5, 3, 3, 3)), rng.normal(size=(3, 7, 9)), rng.normal(size=5)
    want = torch.nn.functional.conv2d(torch.from_numpy(x[None]), torch.from_numpy(w), torch.from_numpy(b), padding=1)
    assert np.allclose(conv(w, x, b), want[0].numpy(), atol=1e-12)


def test_surrogate_equals_forward_pass(net_and_surrogate, tmp_path):
    net, sur = net_and_surrogate
    rng = np.random.default_rng(1)
    sur.save(tmp_path / "s.npz")
    back = ConvexSurrogate.load(tmp_path / "s.npz")
    net64 = copy.deepcopy(net).double()
    for _ in range(5):
        x = rng.normal(size=(24, 15, 18)).astype(np.float32)
        q = (rng.random((15, 18)) * (rng.random((15, 18)) < 0.2)).astype(np.float32)
        with torch.no_grad():  # float64 torch, so the comparison is not float32 rounding
            z, _ = net64(torch.from_numpy(x[None]).double(), torch.from_numpy(q[None, None]).double())
        assert np.abs(back.evaluate(x, q) - z[0].numpy()).max() < 1e-6


def test_epigraph_value_equals_network_and_is_an_lp_epigraph(net_and_surrogate):
    _, sur = net_and_surrogate
    rng = np.random.default_rng(2)
    x = rng.normal(size=(24, 20, 20))
    cells = rng.choice(400, size=12, replace=False)
    value = rng.uniform(0.5, 2.0, 400)
    ep = sur.epigraph(x, cells, value)
    assert (ep.a_vals >= 0).all()  # monotone in z: the minimizing LP is exact
    assert (ep.obj >= 0).all() and ep.n_z < 3 * 400 * 6  # only the receptive field, not the map
    for _ in range(20):
        q = rng.random(12) * (rng.random(12) < 0.7)
        qmap = np.zeros(400)
        qmap[cells] = q
        full = float((sur.evaluate(x, qmap.reshape(20, 20)).reshape(-1) * value).sum())
        assert ep.value(q) == pytest.approx(full, rel=1e-9, abs=1e-9)


def test_epigraph_feasible_points_bound_the_value(net_and_surrogate):
    """Any z satisfying the constraints gives an objective >= the network's value (the LP's minimum)."""
    _, sur = net_and_surrogate
    rng = np.random.default_rng(3)
    x = rng.normal(size=(24, 12, 12))
    cells = np.array([30, 31, 77])
    ep = sur.epigraph(x, cells)
    q = np.array([0.5, 1.0, 0.0])
    # build a feasible z: the tight z plus slack, propagated so later layers stay feasible
    z = np.zeros(ep.n_z)
    rhs = ep.c.copy()
    np.add.at(rhs, ep.b_rows, ep.b_vals * q[ep.b_cols])
    for layer in range(int(ep.z_layer.max()) + 1):
        rows = np.flatnonzero(ep.z_layer == layer)
        acc = np.zeros(ep.n_z)
        np.add.at(acc, ep.a_rows, ep.a_vals * z[ep.a_cols])
        z[rows] = np.maximum(0.0, rhs[rows] + acc[rows]) + rng.uniform(0, 0.1, rows.size)
    assert ep.const + ep.obj @ z >= ep.value(q) - 1e-12


def _lp_minimum(ep, lin, cost, lo, hi):
    """min over q in [lo, hi] of C(q) + (lin + cost) q, the epigraph as an LP (scipy's HiGHS)."""
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix, hstack

    nq, nz = len(lo), ep.n_z
    # z - A z - B q >= c, written as -(..) <= -c
    a = coo_matrix((ep.a_vals, (ep.a_rows, ep.a_cols)), shape=(nz, nz)).toarray()
    b = coo_matrix((ep.b_vals, (ep.b_rows, ep.b_cols)), shape=(nz, nq)).toarray()
    a_ub = hstack([coo_matrix(b), coo_matrix(a - np.eye(nz))]) if nz else np.zeros((0, nq))
    res = linprog(
        np.concatenate([lin + cost, ep.obj]),
        A_ub=a_ub,
        b_ub=-ep.c,
        bounds=list(zip(lo, hi, strict=True)) + [(0, None)] * nz,
        method="highs",
    )
    assert res.status == 0
    return res.fun + ep.const


def test_reduced_epigraph_is_the_same_function_and_the_same_lp(net_and_surrogate):
    """`Epigraph.reduced` over a box: the same burn cost at every point of it (corners and inside),
    fewer units, still an exact epigraph (A >= 0, obj >= 0), and the same LP minimum with a linear
    cost added; at a fixed q it is a constant."""
    _, sur = net_and_surrogate
    rng = np.random.default_rng(4)
    x = rng.normal(size=(24, 16, 16))
    cells = rng.choice(256, size=14, replace=False)
    ep = sur.epigraph(x, cells, rng.uniform(0.5, 2.0, 256))
    for _ in range(4):
        hi = (rng.random(14) < 0.7).astype(float)
        lo = np.where(rng.random(14) < 0.2, hi, 0.0)  # some cells fixed at their upper bound
        red, lin = ep.reduced(lo, hi)
        assert red.n_z < ep.n_z
        assert (red.a_vals >= 0).all() and (red.obj >= -1e-12).all()
        for _ in range(10):
            q = lo + (hi - lo) * np.where(rng.random(14) < 0.5, rng.random(14), rng.random(14) < 0.5)
            assert red.value(q) + lin @ q == pytest.approx(ep.value(q), rel=1e-10, abs=1e-10)
        cost = rng.normal(0, 2.0, 14)
        assert _lp_minimum(red, lin, cost, lo, hi) == pytest.approx(
            _lp_minimum(ep, np.zeros(14), cost, lo, hi), rel=1e-7, abs=1e-7
        )
    fixed = (rng.random(14) < 0.5).astype(float)
    red, lin = ep.reduced(fixed, fixed)
    assert red.n_z == 0 and red.const + lin @ fixed == pytest.approx(ep.value(fixed), rel=1e-10)


def test_planner_side_does_not_import_torch():
    """Planning and missions run on the numpy surrogate: a whole episode with mip-ccro, the Gymnasium
    environment and the simulator, in a fresh interpreter, never load torch (nor `simulate` SCIP)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import pyroswarm.plan, pyroswarm.mission.env, pyroswarm.mission.gym\n"
        "from pyroswarm.mission.episode import run_episode\n"
        "run_episode('forest20-c', 'mip-ccro', 1)\n"
        "print(sorted(m for m in ('torch', 'pygad') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    code = (
        "import sys\nfrom pyroswarm.cli import main\n"
        "main(['simulate', '--instance', 'Sub20x20', '--hours', '2', '--ignition', '95', '--out', sys.argv[1]])\n"
        "print(sorted(m for m in ('torch', 'pyscipopt', 'pygad', 'gymnasium', 'ray') if m in sys.modules))\n"
    )
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([sys.executable, "-c", code, tmp], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_shipped_sq_model_surrogate_matches_torch_float32():
    from pyroswarm.data.episodes import random_quench
    from pyroswarm.data.features import features
    from pyroswarm.fire import FireSimulator, load_instance, read_weather
    from pyroswarm.predict.model import load_model

    model = load_model("sq")
    sur = ConvexSurrogate.from_model(model)
    lsc = load_instance("Sub40x40")
    sim = FireSimulator(lsc)
    st = sim.start([1065, 820], read_weather(lsc.resolve("Weathers/Weather90.csv")))
    for _ in range(4):
        sim.step(st)
    x = features(sim, st)
    q = random_quench(st, 4000.0, np.random.default_rng(0))
    p = model.predict(x, q)
    for b in range(2):
        assert np.abs(sur.evaluate(x[b], q[b]) - p[b]).max() < 1e-6
        burning = np.flatnonzero(st.burning()[b])
        ep = sur.epigraph(x[b], burning)
        assert ep.value(q[b].reshape(-1)[burning]) == pytest.approx(float(p[b].sum()), abs=1e-4)
