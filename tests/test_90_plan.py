"""The slot planners: exact optimum by brute force, the validator on every planner, the chance constraint."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from pyroswarm.errors import InputError
from pyroswarm.plan.instance import DeliveryModel, Weights, build_instance
from pyroswarm.plan.planners import PLANNERS, get_planner, plain_mip_cap
from pyroswarm.plan.result import Sortie, Status, order_sorties, score
from pyroswarm.plan.validate import check_plan
from pyroswarm.predict.export import ConvexSurrogate

N_CH = 25
# small random predictors as numpy surrogates, so that planning is tested without PyTorch, as it runs
# (`test_the_stored_surrogates_are_the_seeded_networks` rebuilds them where torch is installed)
SURROGATES = Path(__file__).parent / "data" / "surrogates"


def _seeded_network(seed: int, hidden_u: int, hidden_z: int, layers: int, quench_lowers: bool):
    import torch

    from pyroswarm.predict.model import SpreadModel
    from pyroswarm.predict.picnn import ConvPICNN

    torch.manual_seed(seed)
    net = ConvPICNN(N_CH, 1, hidden_u=hidden_u, hidden_z=hidden_z, layers=layers)
    if quench_lowers:
        with torch.no_grad():
            for w in net.wy:
                w.weight.copy_(-w.weight.abs())  # quenching lowers the predicted burn, as a trained SQ does
    net.eval()
    return ConvexSurrogate.from_model(SpreadModel("sq", net, {}))


STORED = {"plan-small.npz": (0, 6, 3, 2, True), "plan-deep.npz": (1, 5, 4, 3, False)}


@pytest.fixture(scope="module")
def surrogate():
    return ConvexSurrogate.load(SURROGATES / "plan-small.npz")


def test_the_stored_surrogates_are_the_seeded_networks(tmp_path):
    pytest.importorskip("torch")
    for name, args in STORED.items():
        _seeded_network(*args).save(tmp_path / name)
        want, got = np.load(SURROGATES / name), np.load(tmp_path / name)
        assert sorted(want.files) == sorted(got.files)
        for key in want.files:
            np.testing.assert_array_equal(want[key], got[key], err_msg=f"{name}: {key}")


def random_instance(
    rng, surrogate, *, size=8, fires=(2, 5), drones=(1, 3), bases=(1, 2), slot=30.0, burn=1.0, future=False
):
    """A random slot; with `future`, the default objective's linear terms too (a random value of the
    future per cell, some 0, and quenched cells counted as burned)."""
    burning = np.zeros((size, size), dtype=bool)
    k = int(rng.integers(*fires, endpoint=True))
    centre = rng.integers(2, size - 2, size=2)
    for _ in range(k):
        r, c = np.clip(centre + rng.integers(-2, 3, size=2), 0, size - 1)
        burning[r, c] = True
    intensity = rng.uniform(100, 12000, size=(size, size))
    corners = np.array([[0, 0], [size - 1, size - 1], [0, size - 1], [size - 1, 0]])
    nb = int(rng.integers(*bases, endpoint=True))
    base_rc = corners[rng.permutation(4)[:nb]]
    nd = int(rng.integers(*drones, endpoint=True))
    drone_base = rng.integers(0, nb, size=nd)
    battery = rng.uniform(0.3, 1.0, size=nd)
    available = rng.random(nd) < 0.9
    x = rng.normal(size=(N_CH, size, size))
    cells = np.flatnonzero(burning.reshape(-1))
    ep = surrogate.epigraph(x, cells)
    fut = qv = None
    if future:
        fut = np.where(rng.random(cells.size) < 0.3, 0.0, rng.uniform(0.0, 5.0, cells.size))
        qv = np.ones(cells.size)
    return build_instance(
        burning,
        intensity,
        100.0,
        base_rc,
        tuple("ABCD"[:nb]),
        drone_base,
        battery,
        available,
        slot_minutes=slot,
        speed_m_per_min=300.0,
        battery_range_m=6000.0,
        kw_per_drop=4000.0,
        safe_distance_m=150.0,
        risk=0.1,
        delivery=DeliveryModel(3.0, 0.5, 200.0),
        weights=Weights(burn=burn, base=0.3, move=0.0005),
        epigraph=ep,
        future=fut,
        quenched_value=qv,
    )


def brute_force(inst):
    usable = list(zip(*np.nonzero(inst.usable()), strict=True))
    best = None
    for bits in itertools.product((0, 1), repeat=len(usable)):
        pairs = [(int(l), int(i)) for (i, l), on in zip(usable, bits, strict=True) if on]
        sorties = order_sorties(inst, pairs)
        if check_plan(inst, sorties, chance=True):
            continue
        obj = score(inst, sorties).objective
        if best is None or obj < best - 1e-12:
            best = obj
    return best, len(usable)


def tiny_cases(rng, surrogate, count, burns=(1.0, 30.0, 300.0), future=None):
    """count tiny random slots (1-12 usable (cell, drone) pairs) with their brute-force optimum, as
    (k, inst, best); the value-of-the-future terms on every second one unless `future` is given."""
    k = 0
    while k < count:
        inst = random_instance(
            rng,
            surrogate,
            fires=(2, 4),
            drones=(1, 3),
            burn=float(rng.choice(burns)),
            future=k % 2 == 1 if future is None else future,
        )
        best, n = brute_force(inst)
        if n == 0 or n > 12:
            continue
        yield k, inst, best
        k += 1


def test_mip_ccro_matches_brute_force(surrogate):
    """The optimum over every subset of (cell, drone) pairs that passes the validator (whole cells
    only), with the paper's objective and with the value of the future."""
    rng = np.random.default_rng(7)
    flying = 0
    for _, inst, best in tiny_cases(rng, surrogate, 20):
        res = get_planner("mip-ccro")(inst, time_limit=30, gap=0.0)
        assert not check_plan(inst, res.sorties, chance=True)
        assert res.objective == pytest.approx(best, rel=1e-6, abs=1e-7), (res, best)
        flying += bool(res.sorties)
    assert flying >= 8  # most optima do fly drones: the check is not only of empty plans


@pytest.mark.slow
def test_every_planner_passes_the_validator(surrogate):
    """1000 fixed-seed random instances, every planner (about 35 ms an instance for all of them)."""
    from pyroswarm.plan.ga import plan_ga

    rng = np.random.default_rng(11)
    for k in range(1000):
        inst = random_instance(rng, surrogate, fires=(0, 6), drones=(0, 4), future=k % 2 == 1)
        for name in ("greedy", "none", "mip-ccro", "benders"):
            res = PLANNERS[name](inst, time_limit=20)
            assert check_plan(inst, res.sorties, chance=True) == [], (k, name)
        res = plan_ga(inst, time_limit=20, generations=5, population=16, seed=k)
        assert check_plan(inst, res.sorties, chance=True) == [], (k, "ga")
        res = PLANNERS["mip"](inst, time_limit=20)
        assert check_plan(inst, res.sorties, chance=False, sortie_cap=plain_mip_cap(inst)) == [], (k, "mip")


def test_chance_constraint_holds_under_several_distributions(surrogate):
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(40):
        inst = random_instance(rng, surrogate, fires=(4, 6), drones=(2, 4), slot=30.0, burn=200.0)
        res = PLANNERS["mip-ccro"](inst, time_limit=20)
        root = np.linalg.cholesky(inst.sigma)
        n = 20000
        draws = {
            "gaussian": rng.standard_normal((n, inst.n_cells)),
            "rademacher": rng.choice([-1.0, 1.0], size=(n, inst.n_cells)),
            "exponential": rng.exponential(1.0, size=(n, inst.n_cells)) - 1.0,
        }
        for name, eps in draws.items():
            tau = inst.mu + eps @ root.T  # mean mu, covariance Sigma
            for l in {s.drone for s in res.sorties}:
                mine = sorted((s for s in res.sorties if s.drone == l), key=lambda s: s.order)
                cells = [s.cell for s in mine]
                d = inst.dist_m[cells, mine[0].base]
                fly = (2 * d.sum() - inst.dist_m[mine[-1].cell, mine[0].base]) / inst.speed_m_per_min
                ok = (fly + tau[:, cells].sum(axis=1) <= inst.slot_minutes).mean()
                assert ok >= 1 - inst.risk, (name, ok)
                checked += 1
    assert checked > 20


def test_validator_catches_violations(surrogate):
    rng = np.random.default_rng(5)
    inst = random_instance(rng, surrogate, fires=(4, 4), drones=(2, 2), bases=(1, 1))
    inst.available[:] = True
    i = 0
    bad = check_plan(inst, [Sortie(0, 0, i, 0), Sortie(0, 0, i, 1)])
    assert any("twice" in b for b in bad)
    bad = check_plan(inst, [Sortie(0, 0, i, 0)] * 1 + [Sortie(1, 0, i, 0)] * int(inst.drops_needed[i]))
    assert any("drops" in b for b in bad)
    bad = check_plan(inst, [Sortie(0, 0, i, 3)])
    assert any("orders" in b for b in bad)
    inst.available[1] = False
    assert any("unavailable" in b for b in check_plan(inst, [Sortie(1, 0, i, 0)]))


def test_nothing_to_do_cases(surrogate):
    rng = np.random.default_rng(9)
    inst = random_instance(rng, surrogate, fires=(0, 0))
    for name in PLANNERS:
        res = PLANNERS[name](inst)
        assert res.status == Status.NOTHING_TO_DO and res.sorties == []
    inst = random_instance(rng, surrogate, drones=(0, 0))
    res = PLANNERS["mip-ccro"](inst)
    assert res.status == Status.NOTHING_TO_DO and "no drone" in res.reason
    with pytest.raises(InputError, match="did you mean 'mip-ccro'"):
        get_planner("mip_ccro")


def test_ga_is_seeded_and_never_beats_the_optimum(surrogate):
    from pyroswarm.plan.ga import plan_ga

    rng = np.random.default_rng(21)
    for _ in range(5):
        inst = random_instance(rng, surrogate, fires=(3, 5), drones=(2, 3), burn=50.0)
        a = plan_ga(inst, time_limit=60, seed=3, generations=15)
        b = plan_ga(inst, time_limit=60, seed=3, generations=15)
        assert a.sorties == b.sorties and a.objective == b.objective
        opt = PLANNERS["mip-ccro"](inst, time_limit=30, gap=0.0)
        assert a.objective >= opt.objective - 1e-6


@pytest.mark.slow
def test_benders_equals_mip_ccro(surrogate):
    rng = np.random.default_rng(31)
    done = 0
    while done < 20:
        inst = random_instance(
            rng,
            surrogate,
            fires=(3, 6),
            drones=(2, 5),
            bases=(2, 4),
            burn=float(rng.choice([5.0, 50.0, 300.0])),
            future=done % 2 == 1,
        )
        if not inst.usable().any():
            continue
        mono = PLANNERS["mip-ccro"](inst, time_limit=30, gap=0.0)
        dec = PLANNERS["benders"](inst, time_limit=60, gap=0.0)
        assert dec.objective == pytest.approx(mono.objective, rel=1e-6, abs=1e-7)
        assert check_plan(inst, dec.sorties, chance=True) == []
        done += 1


def test_relaxation_cuts_bound_the_slot_value_at_every_base_set(surrogate):
    """Benders' cuts from the continuous relaxation: v + g'(b - b_bar) <= Q(b) (the MIP's burn + move part
    with exactly the bases b allowed) for every b in {0,1}^J, at several b_bar; tight at b_bar for the LP."""
    from pyroswarm.plan.benders import lp_cut
    from pyroswarm.plan.scip import relaxation_cut, solve_slot

    rng = np.random.default_rng(77)
    checked = nonzero = 0
    while checked < 6:
        inst = random_instance(rng, surrogate, fires=(4, 7), drones=(3, 5), bases=(3, 4), burn=50.0)
        if not inst.usable().any() or inst.base_safe.sum() < 2:
            continue
        safe = np.flatnonzero(inst.base_safe)
        subsets = [
            np.isin(np.arange(inst.n_bases), s) for r in range(len(safe) + 1) for s in itertools.combinations(safe, r)
        ]
        q = []
        for b in subsets:
            res = solve_slot(inst, "q", fixed_bases=b, gap=0.0)
            q.append(res.burn + res.move)
        for b_bar in subsets:
            a0, a = lp_cut(inst, b_bar)
            v, g = relaxation_cut(inst, b_bar.astype(float))
            assert v <= q[[s.tobytes() for s in subsets].index(b_bar.tobytes())] + 1e-6
            nonzero += int(np.any(g != 0))
            for b, qb in zip(subsets, q, strict=True):
                assert a0 + a @ b <= qb + 1e-6 * max(1.0, abs(qb))
        checked += 1
    assert nonzero >= 6  # the cuts carry slopes, not only levels


def test_epigraph_batches_and_one_cell_changes_match_single_passes(surrogate, monkeypatch):
    """Epigraph.value on many q at once (columns), and its one-cell changes (both ways: sparse and
    dense columns), against one q at a time, on 2- and 3-layer nets (test_70_export checks the
    single pass against the network)."""
    from pyroswarm.predict import export

    deep = ConvexSurrogate.load(SURROGATES / "plan-deep.npz")
    rng = np.random.default_rng(5)
    checked = 0
    for sur in (surrogate, deep):
        for _ in range(10):
            inst = random_instance(rng, sur, size=10, fires=(3, 9))
            ep = inst.epigraph
            q = rng.random((inst.n_cells, 6))
            q[:, 0] = 0.0
            got = ep.value(q)
            want = np.array([ep.value(q[:, c]) for c in range(q.shape[1])])
            np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)
            assert ep.value(q[:, 3]) == pytest.approx(want[3], rel=1e-10, abs=1e-10)
            # one-cell changes, propagated as sparse and as dense columns, against whole forward passes
            cells = rng.integers(0, inst.n_cells, size=8)
            values = rng.random(8)
            for dense in (0, 10**9):
                monkeypatch.setattr(export, "DENSE_CHANGES", dense)
                base, delta = ep.changes(q[:, 1], cells, values)
                assert base == pytest.approx(ep.value(q[:, 1]), rel=1e-10, abs=1e-10)
                for c, (i, v) in enumerate(zip(cells, values, strict=True)):
                    q2 = q[:, 1].copy()
                    q2[i] = v
                    assert base + delta[c] == pytest.approx(ep.value(q2), rel=1e-10, abs=1e-9)
            checked += 1
    assert checked == 20 and int(deep.layers) == 3


def test_local_search_feasibility_tests_agree_with_the_planners(surrogate):
    """The local search's incremental C1/C6 test (add a cell) against `fits`, which recomputes both
    from scratch, on random drone sets that do and do not fit."""
    from pyroswarm.plan.local import _Drone, _fits_add
    from pyroswarm.plan.local import fits as _fits

    rng = np.random.default_rng(9)
    seen = {True: 0, False: 0}
    for _ in range(60):
        inst = random_instance(rng, surrogate, size=12, fires=(8, 14), drones=(1, 3), slot=float(rng.choice([20, 40])))
        usable = inst.usable()
        for l in np.flatnonzero(usable.any(axis=0)):
            cells = np.flatnonzero(usable[:, l])
            mine = [int(c) for c in rng.choice(cells, size=int(rng.integers(0, min(4, cells.size) + 1)), replace=False)]
            dr = _Drone(inst, int(l), mine, usable[:, l])
            cand = np.array([c for c in cells if c not in mine], dtype=np.int64)
            if cand.size == 0:
                continue
            want = [_fits(inst, int(l), [*mine, int(c)]) for c in cand]
            assert _fits_add(inst, dr, cand).tolist() == want
            assert dr.can_add[cand].tolist() == want
            for v in want:
                seen[v] += 1
    assert seen[True] > 50 and seen[False] > 50  # both outcomes are exercised


def test_whole_cell_rule_in_validator_score_and_heuristics(surrogate):
    """C4 is all-or-nothing: the validator rejects a partly bombed cell, score counts no quench for
    it, and greedy, the GA's repair and the local search only ever plan whole cells."""
    from pyroswarm.plan.ga import repair
    from pyroswarm.plan.local import improve_plan, whole_cells
    from pyroswarm.plan.planners import plan_greedy

    rng = np.random.default_rng(5)
    partial = 0
    for k in range(200):
        inst = random_instance(rng, surrogate, size=10, fires=(3, 8), drones=(2, 6), burn=30.0, future=k % 2 == 0)
        usable = inst.usable()
        genome = rng.random(int(usable.sum())) < 0.6
        greedy = [(s.drone, s.cell) for s in plan_greedy(inst).sorties]
        for sorties in (
            plan_greedy(inst).sorties,
            order_sorties(inst, repair(inst, np.argwhere(usable), genome)),
            order_sorties(inst, improve_plan(inst, greedy)),
        ):
            drops = np.bincount([s.cell for s in sorties], minlength=inst.n_cells)
            assert np.all((drops == 0) | (drops == inst.drops_needed)), k
        # a plan with one drop short on a cell needing two
        two = [i for i in range(inst.n_cells) if inst.drops_needed[i] == 2 and usable[i].sum() >= 1]
        if two:
            i = two[0]
            l = int(np.flatnonzero(usable[i])[0])
            one = [Sortie(l, int(inst.drone_base[l]), i, 0)]
            assert any("whole-cell" in e for e in check_plan(inst, one))
            assert score(inst, one).burn == pytest.approx(score(inst, []).burn)
            assert whole_cells(inst, [(l, i)]) == []
            partial += 1
    assert partial > 20


def test_future_terms_enter_the_objective_as_documented(surrogate):
    """burn = omega_1 (C_t+1(y) + quenched_value'y + future'(1 - y)): a quenched cell's future is saved."""
    from pyroswarm.plan.planners import plan_greedy

    rng = np.random.default_rng(13)
    checked = 0
    while checked < 20:
        inst = random_instance(rng, surrogate, fires=(3, 6), drones=(2, 4), burn=3.0, future=True)
        plan = plan_greedy(inst)
        if not plan.sorties:
            continue
        drops = np.bincount([s.cell for s in plan.sorties], minlength=inst.n_cells)
        y = (drops >= inst.drops_needed).astype(float)
        want = 3.0 * (inst.epigraph.value(y) + y.sum() + inst.future @ (1.0 - y))
        assert plan.burn == pytest.approx(want, rel=1e-10)
        assert plan.predicted_burn == pytest.approx(inst.epigraph.value(y), rel=1e-10)
        checked += 1


def test_local_search_never_worsens_and_stays_feasible(surrogate):
    from pyroswarm.plan.local import improve_plan
    from pyroswarm.plan.planners import plan_greedy

    rng = np.random.default_rng(21)
    better = 0
    for k in range(300):
        big = k % 3 == 0
        inst = random_instance(
            rng,
            surrogate,
            size=12 if big else 8,
            fires=(4, 14) if big else (0, 6),
            drones=(2, 6) if big else (0, 4),
            burn=float(rng.choice([1.0, 30.0, 300.0])),
            future=k % 2 == 1,
        )
        start = plan_greedy(inst)
        pairs = improve_plan(inst, [(s.drone, s.cell) for s in start.sorties])
        assert pairs == improve_plan(inst, [(s.drone, s.cell) for s in start.sorties])  # deterministic
        sorties = order_sorties(inst, pairs)
        assert check_plan(inst, sorties, chance=True) == [], k
        obj = score(inst, sorties).objective
        assert obj <= start.objective + 1e-9 * max(1.0, abs(start.objective)), k
        better += obj < start.objective - 1e-9
    assert better > 50  # it does move


def test_local_search_finds_the_brute_force_optimum(surrogate):
    """On tiny instances the local search from greedy's plan reaches the enumerated optimum (measured:
    39 of 40 with whole cells, greedy alone 21 of 40)."""
    from pyroswarm.plan.local import improve_plan
    from pyroswarm.plan.planners import plan_greedy

    rng = np.random.default_rng(7)
    hit = greedy_hit = 0
    for _, inst, best in tiny_cases(rng, surrogate, 40):
        start = plan_greedy(inst)
        obj = score(inst, order_sorties(inst, improve_plan(inst, [(s.drone, s.cell) for s in start.sorties])))
        tol = 1e-9 * max(1.0, abs(best))
        hit += obj.objective <= best + tol
        greedy_hit += start.objective <= best + tol
    assert hit >= 36 and greedy_hit < hit


def test_warm_start_is_a_complete_solution_scip_accepts(surrogate):
    """SCIP 10 drops a partial solution when most variables are unset, which silently lost greedy's
    start on 100-cell slots. The start is now complete: SCIP takes it as is, at its exact objective."""
    import pyscipopt

    from pyroswarm.plan.planners import plan_greedy
    from pyroswarm.plan.scip import _build, _warm_start

    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(30):
        inst = random_instance(rng, surrogate, size=12, fires=(6, 14), drones=(2, 6), burn=30.0)
        plan = plan_greedy(inst)
        if not plan.sorties:
            continue
        m = pyscipopt.Model()
        m.hideOutput()
        x, b, _, aux = _build(pyscipopt, m, inst, chance=True, sortie_cap=None, fixed_bases=None)
        assert _warm_start(m, inst, x, b, aux, [(s.drone, s.cell) for s in plan.sorties], None)
        m.presolve()  # the stored candidate is checked and becomes the incumbent here
        assert m.getNSols() >= 1
        assert m.getPrimalbound() == pytest.approx(plan.objective, rel=1e-7)
        checked += 1
    assert checked >= 20


def test_y_dive_returns_valid_whole_cell_plans(surrogate):
    """The dive after the root (`scip._y_dive`): the slot model with y fixed at the root LP's integral
    values, solved for x. Its plans pass the validator, and they keep every cell the LP put out."""
    import pyscipopt

    from pyroswarm.plan.scip import _build, _set_params, _y_dive

    rng = np.random.default_rng(19)
    plans = 0
    for k in range(40):
        inst = random_instance(
            rng, surrogate, size=12, fires=(8, 16), drones=(4, 8), bases=(2, 3), burn=30.0, future=True
        )
        m = pyscipopt.Model()
        m.hideOutput()
        _set_params(m, 20.0, 1e-3, 0, None)
        x, b, _, aux = _build(pyscipopt, m, inst, chance=True, sortie_cap=None, fixed_bases=None)
        if not aux["y"]:
            continue
        m.setParam("limits/nodes", 1)
        m.optimize()  # on these small slots the root often closes the gap: the dive is tested anyway
        try:
            ones = [i for i, v in aux["y"].items() if v.getLPSol() > 1 - 1e-6]
        except Exception:  # noqa: BLE001 - no root LP (solved in presolve)
            continue
        plan = _y_dive(
            pyscipopt, inst, aux, chance=True, sortie_cap=None, fixed_bases=None, time_limit=20.0, gap=1e-3, params=None
        )
        if plan is None:
            continue
        sorties = order_sorties(inst, plan)
        assert check_plan(inst, sorties) == [], k
        drops = np.bincount([s.cell for s in sorties], minlength=inst.n_cells)
        assert all(drops[i] == inst.drops_needed[i] for i in ones), k
        plans += 1
    assert plans >= 3


def _all_patterns(inst, cls):
    """Every feasible pattern of every drone class (tiny instances only)."""
    from pyroswarm.plan.local import fits

    cols = []
    for k, c in enumerate(cls):
        cells = [int(i) for i in c.cells]
        for r in range(1, len(cells) + 1):
            for pat in itertools.combinations(cells, r):
                if fits(inst, c.drones[0], list(pat)):
                    cols.append((k, tuple(sorted(pat))))
    return cols


def _classes_and_patterns(inst):
    """(usable, drone classes, every feasible pattern of each) as pattern_plan sees a tiny instance."""
    from pyroswarm.plan.patterns import _Class, drone_classes

    usable = inst.usable() & (inst.usable().sum(axis=1) >= inst.drops_needed)[:, None]
    cls = [_Class(inst, ls, np.flatnonzero(usable[:, ls[0]])) for ls in drone_classes(inst, usable)]
    return usable, cls, _all_patterns(inst, cls)


def test_the_search_for_a_class_too_big_to_enumerate_prices_exactly(surrogate):
    """`_Class.search` (pricing past the enumeration cap) against brute force over every feasible
    pattern (checked one by one with `fits`): the same largest profit, and as its columns the most
    profitable patterns above rho among those of cells that pay (a cell that does not pay, taken out,
    leaves a better pattern)."""
    from pyroswarm.plan.pattern_classes import COLUMNS

    rng = np.random.default_rng(41)
    checked = deep = 0
    for _ in range(40):
        inst = random_instance(rng, surrogate, size=10, fires=(5, 9), drones=(1, 3), bases=(1, 2), slot=60.0)
        _, cls, cols = _classes_and_patterns(inst)
        for k, c in enumerate(cls):
            pats = [pat for kk, pat in cols if kk == k]
            if not pats:
                continue
            for _ in range(3):
                profit = rng.normal(0.5, 1.0, len(c.cells)) * rng.uniform(1.0, 50.0)
                value = dict(zip((int(i) for i in c.cells), profit, strict=True))
                val = np.array([sum(value[i] for i in pat) for pat in pats])
                rho = float(rng.uniform(0.0, max(val.max(), 0.0) + 1.0))
                found, best = c.search(profit, rho, 10**6)
                assert best == pytest.approx(max(0.0, val.max()), abs=1e-9)
                paying = np.array([all(value[i] > 1e-9 for i in pat) for pat in pats])
                want = sorted(val[(val > rho + 1e-7) & paying], reverse=True)[:COLUMNS]
                got = sorted((sum(value[i] for i in pat) for pat in found), reverse=True)
                assert got == pytest.approx(want, abs=1e-9)
                assert all(tuple(sorted(p)) in set(pats) for p in found)
                checked += 1
                deep += max((len(p) for p in found), default=0) >= 3
    assert checked >= 60 and deep >= 10
    # Bigger classes, where the robust slot time (not the battery) decides what fits, against their
    # enumeration (the same walk, without what the search carries from level to level)
    timed = 0
    for _ in range(4):
        c, pattern = _one_class(_far_slot(rng, surrogate, [[0, 0]], np.zeros(6)))
        enumerated = set(pattern)
        for _ in range(3):
            profit = rng.normal(0.5, 1.0, len(c.cells)) * 10.0
            val = c.inc @ profit
            rho = float(np.quantile(val, 0.999))
            found, best = c.search(profit, rho, 10**6)
            assert best == pytest.approx(max(0.0, val.max()), abs=1e-9)
            assert found and all(p in enumerated for p in found)
            timed += max(len(p) for p in found) >= 4
    assert timed >= 6


def test_pattern_master_over_every_pattern_is_the_exact_optimum(surrogate):
    """The drone-pattern integer program (`plan.patterns.solve_columns`) over every feasible pattern
    of every class equals the brute-force optimum: the covering rows, the class rows and the trimming
    of surplus drops lose nothing and allow nothing infeasible."""
    from pyroswarm.plan.patterns import solve_columns

    rng = np.random.default_rng(31)
    flying = 0
    for _, inst, best in tiny_cases(rng, surrogate, 15):
        usable, cls, cols = _classes_and_patterns(inst)
        pairs = solve_columns(inst, cls, cols, [], time_limit=30.0) if cols else []
        sorties = order_sorties(inst, pairs)
        assert check_plan(inst, sorties, chance=True) == []
        assert score(inst, sorties).objective == pytest.approx(best, rel=1e-6, abs=1e-7)
        flying += bool(pairs)
    assert flying >= 5


def test_the_integer_program_in_a_thread_gives_the_same_optimum_and_stops_cleanly(surrogate):
    """`_Background` runs solve_columns in a thread (SCIP without the GIL): over every pattern it
    reaches the brute-force optimum as in the caller's thread; stopped at once, it returns a valid
    plan (its start, or better) and raises nothing."""
    import time

    from pyroswarm.plan.patterns import _Background, solve_columns

    rng = np.random.default_rng(31)
    ran = stopped = 0
    for _, inst, best in tiny_cases(rng, surrogate, 15):
        usable, cls, cols = _classes_and_patterns(inst)
        if not cols:
            continue
        job = _Background(solve_columns, inst, cls, cols, [], time_limit=30.0)
        assert score(inst, order_sorties(inst, job.join())).objective == pytest.approx(best, rel=1e-6, abs=1e-7)
        job = _Background(solve_columns, inst, cls, cols, [], time_limit=30.0)
        while "model" not in job.holder and not job.done():
            time.sleep(0.0005)
        job.stop()
        sorties = order_sorties(inst, job.join())
        assert check_plan(inst, sorties, chance=True) == []
        assert score(inst, sorties).objective >= best - 1e-6 * max(1.0, abs(best))
        ran += 1
        stopped += bool(job.holder.get("stopped"))
    assert ran >= 5 and stopped >= 1  # some were interrupted mid-solve


def test_the_root_integer_program_stops_only_at_a_plan_as_good_as_asked(surrogate):
    """solve_columns(stop_at=v) may stop early, but only at a plan whose slot objective is at most v
    (SCIP sees the objective without its constant): asked for the optimum
    it returns the optimum, asked for halfway between doing nothing and the optimum, at least that."""
    from pyroswarm.plan.patterns import solve_columns

    rng = np.random.default_rng(31)
    checked = 0
    for _, inst, best in tiny_cases(rng, surrogate, 15):
        usable, cls, cols = _classes_and_patterns(inst)
        empty = score(inst, []).objective
        if not cols or best >= empty - 1e-6:
            continue  # nothing to fly, or flying does not pay
        for ask in (best, 0.5 * (best + empty)):
            pairs = solve_columns(inst, cls, cols, [], time_limit=30.0, stop_at=ask)
            got = score(inst, order_sorties(inst, pairs)).objective
            assert got <= ask + 1e-6 * abs(ask) and got >= best - 1e-6 * abs(best)
        checked += 1
    assert checked >= 3


def test_drone_classes_group_only_interchangeable_drones(surrogate):
    from pyroswarm.plan.patterns import drone_classes

    rng = np.random.default_rng(5)
    for _ in range(50):
        inst = random_instance(rng, surrogate, size=10, fires=(3, 10), drones=(2, 8), bases=(1, 3))
        inst.battery[: inst.n_drones // 2] = 1.0  # some equal batteries, so classes have several drones
        usable = inst.usable()
        groups = drone_classes(inst, usable)
        flat = sorted(l for g in groups for l in g)
        assert flat == sorted(int(l) for l in np.flatnonzero(usable.any(axis=0)))
        for g in groups:
            for l in g[1:]:
                assert inst.drone_base[l] == inst.drone_base[g[0]] and inst.battery[l] == inst.battery[g[0]]
                assert inst.time_left[l] == inst.time_left[g[0]] and (usable[:, l] == usable[:, g[0]]).all()


def test_pattern_plan_is_feasible_and_never_worse_than_its_start(surrogate):
    """On larger random slots (where the per-drone model's bound is weak), the pattern plan passes
    the validator, is whole-cell, respects fixed bases, and is never worse than the start; it does
    improve some."""
    from pyroswarm.plan.feasibility import polished_start
    from pyroswarm.plan.local import whole_cells
    from pyroswarm.plan.patterns import pattern_plan

    rng = np.random.default_rng(12)
    better = 0
    for k in range(40):
        inst = random_instance(
            rng,
            surrogate,
            size=14,
            fires=(10, 24),
            drones=(4, 10),
            bases=(2, 3),
            burn=float(rng.choice([30.0, 300.0])),
            future=True,
            slot=float(rng.choice([20.0, 30.0])),
        )
        inst.battery[:] = 1.0  # interchangeable drones per base, as at a mission's start
        start = [(s.drone, s.cell) for s in polished_start(inst)]
        fixed = None
        if k % 4 == 3:
            fixed = np.zeros(inst.n_bases, dtype=bool)
            fixed[0] = True
            start = whole_cells(inst, [(l, i) for l, i in start if fixed[inst.drone_base[l]]])
        pairs = pattern_plan(inst, start, time_limit=5.0, fixed_bases=fixed).pairs
        sorties = order_sorties(inst, pairs)
        assert check_plan(inst, sorties, chance=True) == [], k
        if fixed is not None:
            assert all(fixed[s.base] for s in sorties)
        before = score(inst, order_sorties(inst, start)).objective
        after = score(inst, sorties).objective
        assert after <= before + 1e-9 * max(1.0, abs(before)), k
        better += after < before - 1e-6 * abs(before)
    assert better >= 3


def test_pattern_bound_is_valid_and_mip_ccro_reports_it(surrogate):
    """The drone patterns' Lagrangian bound never exceeds the brute-force optimum (exact pricing and
    the greedy classes' knapsack bound both), and mip-ccro's dual bound is at most its objective."""
    from pyroswarm.plan import pattern_classes, patterns
    from pyroswarm.plan.feasibility import polished_start
    from pyroswarm.plan.patterns import pattern_plan

    rng = np.random.default_rng(23)
    finite = 0
    cap, search_cap = patterns.ENUMERATE_CAP, pattern_classes.SEARCH_CAP
    try:
        for k, inst, best in tiny_cases(rng, surrogate, 24, burns=(30.0, 300.0), future=True):
            # every third case: classes enumerated; then priced by `_Class.search`; then by greedy
            # constructions with the knapsack bound
            patterns.ENUMERATE_CAP = cap if k % 3 == 0 else 0
            pattern_classes.SEARCH_CAP = search_cap if k % 3 != 2 else 0
            start = [(s.drone, s.cell) for s in polished_start(inst)]
            info = pattern_plan(inst, start, time_limit=10.0, gap=0.0)
            assert info.bound <= best + 1e-6 * max(1.0, abs(best)), (info, best)
            finite += bool(np.isfinite(info.bound))
            res = get_planner("mip-ccro")(inst, time_limit=10, gap=1e-3)
            assert res.dual_bound is None or res.dual_bound <= res.objective + 1e-6 * max(1.0, abs(res.objective))
    finally:
        patterns.ENUMERATE_CAP, pattern_classes.SEARCH_CAP = cap, search_cap
    assert finite >= 14  # the others: no cell enough drones can reach, so no pattern and no bound


def test_a_base_flying_few_of_its_drones_pays_its_whole_cost_in_the_bound(surrogate, monkeypatch):
    """One base of 12 drones, two cells of one drop each: the pattern LP used to open the base by the
    share of its drones it flew (2/12 of its cost in the bound), so the root could not prove the plan
    and the slot went to SCIP's per-drone model. The base rows (cuts: a base's drops on a cell at most
    ceil(g) times b) make the root's bound the optimum; without them it is lower by most of the base."""
    from pyroswarm.plan import patterns
    from pyroswarm.plan.feasibility import polished_start
    from pyroswarm.plan.patterns import pattern_plan

    burning = np.zeros((6, 6), dtype=bool)
    burning[2, 3] = burning[3, 3] = True
    intensity = np.full((6, 6), 1000.0)  # one drop a cell
    cells = np.flatnonzero(burning.reshape(-1))
    ep = surrogate.epigraph(np.random.default_rng(5).normal(size=(N_CH, 6, 6)), cells)
    inst = build_instance(
        burning,
        intensity,
        100.0,
        np.array([[0, 0]]),
        ("A",),
        np.zeros(12, dtype=np.int64),
        np.ones(12),
        np.ones(12, dtype=bool),
        slot_minutes=30.0,
        speed_m_per_min=300.0,
        battery_range_m=6000.0,
        kw_per_drop=4000.0,
        safe_distance_m=150.0,
        risk=0.1,
        delivery=DeliveryModel(3.0, 0.5, 200.0),
        weights=Weights(burn=50.0, base=5.0, move=0.0005),
        epigraph=ep,
        future=np.full(2, 3.0),
        quenched_value=np.ones(2),
    )
    from pyroswarm.plan.scip import solve_slot

    best = solve_slot(inst, "mip-ccro", time_limit=30.0, gap=1e-9, patterns=False).objective  # the per-drone model
    start = [(s.drone, s.cell) for s in polished_start(inst)]
    info = pattern_plan(inst, start, time_limit=10.0, gap=1e-6)
    obj = score(inst, order_sorties(inst, info.pairs)).objective
    assert obj == pytest.approx(best, rel=1e-9) and 0 < len(info.pairs) <= 2  # the base is open
    assert info.proven and info.nodes == 0 and info.bound == pytest.approx(best, rel=1e-6)
    monkeypatch.setattr(patterns._Master, "_separate", lambda self, x, room: 0)
    weak = pattern_plan(inst, start, time_limit=10.0, gap=1e-6)
    assert weak.lp < best - 0.5 * 5.0  # the root LP pays at most 2/12 of the base's 5.0


def _stopped_after_first_branching(inst, start):
    """pattern_plan with its clock run out once the root and its two children are generated, and no
    integer program over the columns (so its best plan is the start, and only the nodes' bounds
    stand for the rest of the search); and what each `generate` returned."""
    import time as real

    from pyroswarm.plan import patterns

    calls = {"n": 0}
    generate, columns = patterns._Master.generate, patterns.solve_columns

    class Clock:
        @staticmethod
        def perf_counter():
            return real.perf_counter() + (1e9 if calls["n"] >= 3 else 0.0)

    outs = []

    def counted(self, *a, **k):
        out = generate(self, *a, **k)
        calls["n"] += 1
        outs.append(out)
        return out

    saved = patterns.time
    patterns.time, patterns._Master.generate = Clock, counted
    patterns.solve_columns = lambda inst, cls, cols, start, **_: list(start)
    try:
        return patterns.pattern_plan(inst, start, time_limit=20.0, gap=1e-4), outs
    finally:
        patterns.time, patterns._Master.generate, patterns.solve_columns = saved, generate, columns


@pytest.mark.slow
def test_branch_and_price_optimum_agrees_with_the_per_drone_model(surrogate):
    """Where the drone-pattern branch and price proves its plan within a gap of 1e-4, the per-drone
    SCIP model alone, solved to 1e-6, agrees within that gap; and the patterns' bound never exceeds
    its optimum. Mid-size slots, too big to enumerate by brute force. (Not 1e-6 for the patterns: with
    y integral, fractional pattern counts can still mix flights a little shorter than any whole
    assignment, about 0.1 units of move cost here, and there is no branching on patterns.) Also,
    stopped by the clock mid-search, the bound counts the node waiting to be plunged into."""
    from pyroswarm.plan.feasibility import polished_start
    from pyroswarm.plan.patterns import pattern_plan
    from pyroswarm.plan.scip import solve_slot

    rng = np.random.default_rng(41)
    proven = nodes = fixed = 0
    for _ in range(12):
        inst = random_instance(
            rng, surrogate, size=12, fires=(8, 14), drones=(4, 7), bases=(2, 3), burn=300.0, future=True, slot=20.0
        )
        inst.battery[:] = 1.0
        start = [(s.drone, s.cell) for s in polished_start(inst)]
        info = pattern_plan(inst, start, time_limit=20.0, gap=1e-4)
        pairs = info.pairs
        ref = solve_slot(inst, "mip-ccro", chance=True, time_limit=60.0, gap=1e-6, patterns=False)
        obj = score(inst, order_sorties(inst, pairs)).objective
        assert info.bound <= ref.objective + 1e-6 * max(1.0, abs(ref.objective))
        if info.proven:
            assert ref.objective * (1 - 2e-6) - 1e-6 <= obj <= ref.objective * (1 + 1e-4) + 1e-6
            proven += 1
            nodes += info.nodes
            fixed += info.fixed
    assert proven >= 8 and nodes >= 1 and fixed >= 1  # most are proven, some needed branching, cells fixed
    # Stopped by the clock after the first branching, the better child waiting to be plunged into:
    # the bound still holds, and it is at most the bound of each child still open.
    rng = np.random.default_rng(7)
    open_children = 0
    for _ in range(8):
        inst = random_instance(
            rng, surrogate, size=16, fires=(18, 26), drones=(6, 9), bases=(2, 3), burn=300.0, future=True, slot=20.0
        )
        inst.battery[:] = 1.0
        start = [(s.drone, s.cell) for s in polished_start(inst)]
        short, outs = _stopped_after_first_branching(inst, start)
        ref = solve_slot(inst, "mip-ccro", chance=True, time_limit=60.0, gap=1e-6, patterns=False)
        assert short.bound <= ref.objective + 1e-6 * max(1.0, abs(ref.objective))
        for child in outs[1:3]:
            y = child["y"]
            if y is not None and ((y > 1e-6) & (y < 1 - 1e-6)).any():
                assert short.bound <= max(outs[0]["bound"], child["bound"]) + 1e-9 * abs(short.bound)
                open_children += 1
    assert open_children >= 2


def _far_fire(rng):
    """30 burning cells at random in the half of a 10x10 grid away from its corner (0, 0)."""
    burning = np.zeros((10, 10), dtype=bool)
    far = np.flatnonzero(np.add.outer(np.arange(10), np.arange(10)) >= 5)
    burning.reshape(-1)[rng.choice(far, 30, replace=False)] = True
    return burning


def _far_slot(rng, surrogate, base_rc, drone_base, future=False):
    """A slot of `_far_fire`'s 30 cells with bases at base_rc and full drones of drone_base, with time
    (40 min, 600 m/min) and battery (20 km) for several cells a sortie; with `future`, a random value
    of the future per cell and quenched cells counted as burned."""
    burning = _far_fire(rng)
    intensity = rng.uniform(1000.0, 13000.0, (10, 10))
    cells = np.flatnonzero(burning.reshape(-1))
    ep = surrogate.epigraph(rng.normal(size=(N_CH, 10, 10)), cells)
    extra = dict(future=rng.uniform(0.0, 5.0, len(cells)), quenched_value=np.ones(len(cells))) if future else {}
    n = len(drone_base)
    return build_instance(
        burning,
        intensity,
        100.0,
        np.asarray(base_rc),
        tuple("ABCD"[: len(base_rc)]),
        np.asarray(drone_base, dtype=np.int64),
        np.ones(n),
        np.ones(n, dtype=bool),
        slot_minutes=40.0,
        speed_m_per_min=600.0,
        battery_range_m=20000.0,
        kw_per_drop=4000.0,
        safe_distance_m=150.0,
        risk=0.1,
        delivery=DeliveryModel(3.0, 0.5, 200.0),
        weights=Weights(burn=50.0, base=5.0, move=0.0005),
        epigraph=ep,
        **extra,
    )


def _one_class(inst):
    """The one drone class of a one-base slot, enumerated, and its patterns (sorted cell ids) by row."""
    from pyroswarm.plan.patterns import _Class, drone_classes

    usable = inst.coverable(inst.usable())
    (drones,) = drone_classes(inst, usable)
    c = _Class(inst, drones, np.flatnonzero(usable[:, drones[0]]))
    assert c.enumerate(10**6)
    ptr, idx = c.inc.indptr, c.inc.indices
    return c, [tuple(sorted(int(i) for i in c.cells[idx[ptr[p] : ptr[p + 1]]])) for p in range(c.inc.shape[0])]


def test_partial_pricing_loses_nothing(surrogate, monkeypatch):
    """A class of more than 4 x HOT patterns is priced first over the HOT that paid best (`_Class.price`):
    rounds priced so give no bound, and a node ends only on a round priced in full, so the branch
    and price proves the same optimum, with a bound no higher, as with every round priced in full.
    Slots of 30 burning cells near two bases, drones with time for several cells a sortie."""
    from pyroswarm.plan import pattern_classes, patterns
    from pyroswarm.plan.feasibility import polished_start
    from pyroswarm.plan.patterns import pattern_plan

    found = []
    top = patterns._Class._top

    def counted(self, inc, val, rho, rows=None):
        out = top(self, inc, val, rho, rows)
        found.append(rows is not None and bool(out))  # a round priced in part
        return out

    monkeypatch.setattr(patterns._Class, "_top", counted)
    rng = np.random.default_rng(17)
    compared = partial = 0
    for _ in range(10):
        inst = _far_slot(rng, surrogate, [[0, 0], [0, 9]], np.repeat([0, 1], 6), future=True)
        start = [(s.drone, s.cell) for s in polished_start(inst)]
        monkeypatch.setattr(pattern_classes, "HOT", 10**9)  # never partial
        full = pattern_plan(inst, start, time_limit=20.0, gap=1e-6)
        monkeypatch.setattr(pattern_classes, "HOT", 30)
        found.clear()
        part = pattern_plan(inst, start, time_limit=20.0, gap=1e-6)
        obj = [score(inst, order_sorties(inst, r.pairs)).objective for r in (full, part)]
        assert check_plan(inst, order_sorties(inst, part.pairs), chance=True) == []
        assert part.bound <= obj[0] + 1e-6 * abs(obj[0]) and full.bound <= obj[1] + 1e-6 * abs(obj[1])
        if full.proven and part.proven:
            assert obj[1] == pytest.approx(obj[0], rel=3e-6)
            compared += 1
        partial += sum(found)
    assert compared >= 8 and partial >= 10  # most proven both ways; rounds priced in part


def test_each_branching_splits_the_whole_ys_of_its_node_in_two():
    """`_branch`, brute force over every 0/1 y of small nodes (random drops, cells fixed at random,
    random whole group bounds, a random fractional y): each whole y the node holds is in exactly one
    child, and the fractional y in neither, whether the branching is on a group's count or on a
    cell."""
    import itertools

    from pyroswarm.plan.patterns import _branch, need_groups

    rng = np.random.default_rng(8)
    on_counts = on_cells = 0
    for _ in range(300):
        n = int(rng.integers(2, 9))
        need = rng.integers(1, 4, n)
        groups = need_groups(need)
        # (one group per shared drop count, holding exactly the cells that share it)
        assert all(len(set(need[g].tolist())) == 1 for g in groups)
        assert sorted(i for g in groups for i in g.tolist()) == [i for i in range(n) if (need == need[i]).sum() >= 2]
        fixed = rng.random(n) < 0.3
        lo = np.where(fixed, rng.integers(0, 2, n), 0).astype(float)
        hi = np.where(fixed, lo, 1.0)
        gl = np.array([float(rng.integers(0, len(g) + 1)) if rng.random() < 0.3 else -np.inf for g in groups])
        gu = np.array([float(rng.integers(0, len(g) + 1)) if rng.random() < 0.3 else np.inf for g in groups])
        yc = np.where(fixed, lo, rng.random(n))
        if not ((yc > 1e-6) & (yc < 1 - 1e-6)).any():
            continue

        def holds(z, lo, hi, grp, groups=groups):
            return bool(
                (z >= lo).all()
                and (z <= hi).all()
                and all(grp[0][k] - 1e-9 <= z[g].sum() <= grp[1][k] + 1e-9 for k, g in enumerate(groups))
            )

        kids = _branch(yc, lo, hi, (gl.copy(), gu.copy()), groups, need)
        assert len(kids) == 2
        if any((k[2][0] != gl).any() or (k[2][1] != gu).any() for k in kids):
            on_counts += 1
        else:
            on_cells += 1
        for z in itertools.product((0.0, 1.0), repeat=n):
            z = np.array(z)
            inside = [holds(z, *kid) for kid in kids]
            assert sum(inside) == int(holds(z, lo, hi, (gl, gu))), (z, yc)
        assert not any(holds(yc, *kid) for kid in kids)
    assert on_counts >= 100 and on_cells >= 20, (on_counts, on_cells)


def _tight_slot(rng, surrogate, *, size: int, fires: tuple[int, int], drones: tuple[int, int], slot: float):
    """A random slot of 1-2 bases with full batteries whose cells need at least 1-4 drops each (drawn):
    tight packings, and several cells sharing a drop count."""
    inst = random_instance(
        rng, surrogate, size=size, fires=fires, drones=drones, bases=(1, 2), burn=300.0, future=True, slot=slot
    )
    inst.battery[:] = 1.0
    inst.drops_needed[:] = np.maximum(inst.drops_needed, rng.integers(1, 5, inst.n_cells))
    return inst


@pytest.mark.slow
def test_the_root_y_dive_gives_plans_and_leaves_the_bound_valid(surrogate, monkeypatch):
    """With the y-dive run at once (not a quarter of the way in) and SCIP over the root's columns
    giving back its start (so that plans come from the tree and the dive), from no plan at all, on
    slots whose cells need 1-4 drops (so several cells share a drop count, and the counts get
    branched): the plan passes the validator, the bound never exceeds the per-drone model's optimum
    (solved to 1e-6), a proven plan is within the gap of it, and the dive reaches a leaf on some
    slots (6 of 12 when written). (These slots branch little; the count branching's rule is checked
    by brute force in `test_each_branching_splits_the_whole_ys_of_its_node_in_two`.)"""
    from pyroswarm.plan import patterns
    from pyroswarm.plan.scip import solve_slot

    columns = patterns.solve_columns

    def leaves_only(inst, cls, cols, start, **kw):
        return columns(inst, cls, cols, start, **kw) if kw.get("fixed_y") is not None else list(start)

    monkeypatch.setattr(patterns, "Y_DIVE_AT", 0.0)
    monkeypatch.setattr(patterns, "solve_columns", leaves_only)
    rng = np.random.default_rng(43)
    proven = dived = nodes = 0
    for _ in range(12):
        inst = _tight_slot(rng, surrogate, size=14, fires=(14, 22), drones=(6, 10), slot=25.0)
        info = patterns.pattern_plan(inst, [], time_limit=20.0, gap=1e-4)
        sorties = order_sorties(inst, info.pairs)
        assert check_plan(inst, sorties, chance=True) == []
        ref = solve_slot(inst, "mip-ccro", chance=True, time_limit=60.0, gap=1e-6, patterns=False)
        obj = score(inst, sorties).objective
        assert info.bound <= ref.objective + 1e-6 * max(1.0, abs(ref.objective))
        if info.proven:
            assert obj <= ref.objective * (1 + 1e-4) + 1e-6
            proven += 1
        dived += info.y_dives
        nodes += info.nodes
    assert proven >= 8 and dived >= 4 and nodes >= 10, (proven, dived, nodes)


def test_partial_pricing_returns_the_best_of_the_patterns_it_keeps(surrogate, monkeypatch):
    """`_Class.price` on a class of more than 4 x HOT patterns: a full pricing that finds columns keeps
    the HOT patterns of largest profit; the next pricing returns the COLUMNS best of those that price
    out, with no bound (None), or, when none does, what a full pricing returns."""
    from pyroswarm.plan import pattern_classes
    from pyroswarm.plan.pattern_classes import COLUMNS

    monkeypatch.setattr(pattern_classes, "HOT", 30)
    rng = np.random.default_rng(3)
    inst = _far_slot(rng, surrogate, [[0, 0]], np.zeros(6))
    c, pattern = _one_class(inst)
    assert c.inc.shape[0] > 4 * 30
    kinds = set()
    for _ in range(40):
        pi = np.zeros(inst.n_cells)
        pi[c.cells] = rng.uniform(0.0, 3.0, len(c.cells)) * float(c.move.max())
        val = c.inc @ (pi[c.cells] - c.move)
        rho = float(rng.uniform(0.5, 1.0) * val.max())
        hot = None if c.hot is None else c.hot[0].copy()
        pats, best = c.price(pi, rho)
        exact = [pattern[p] for p in np.argsort(-val, kind="stable") if val[p] > rho + 1e-7][:COLUMNS]
        if hot is not None and (val[hot] > rho + 1e-7).any():
            want = [pattern[p] for p in hot[np.argsort(-val[hot], kind="stable")] if val[p] > rho + 1e-7][:COLUMNS]
            assert best is None and sorted(pats) == sorted(want)
            kinds.add("part")
        else:
            assert best == pytest.approx(max(0.0, val.max())) and sorted(pats) == sorted(exact)
            kinds.add("full")
            if exact:  # the HOT best of this pricing kept for the next
                assert sorted(val[c.hot[0]]) == pytest.approx(sorted(val)[-30:])
    assert kinds == {"part", "full"}


def test_the_leaf_dive_gives_valid_plans_for_its_y_and_restores_the_master(surrogate):
    """`_Master.dive` at a fixed y (the cells of mip-ccro's optimum, and those grown cell by cell, at
    random, while the LP still covers them without slack, which makes tight packings): a plan that
    passes the validator and puts out exactly those cells, never below the LP at that y; on the
    optimal y it most often reaches the optimum. After it the master's LP at that y is no higher
    than before (the lower bounds it set on columns are released). Cells need 1-4 drops, so that the
    LP's pattern counts come out fractional at some of these y; there the dive runs again with its
    first ceiling made to fail, which sends it to the floor (a column's upper bound), and the plan,
    if any, is checked the same way, and every column's bounds are back at [0, inf) after."""
    import time

    from pyroswarm.plan.patterns import _Class, _deal, _Master, drone_classes

    rng = np.random.default_rng(5)
    plans = at_optimum = fractional = floors = floored = 0
    for _ in range(40):
        inst = _tight_slot(rng, surrogate, size=16, fires=(18, 26), drones=(10, 16), slot=30.0)
        ref = PLANNERS["mip-ccro"](inst, time_limit=60.0, gap=1e-6)
        opt = sorted({s.cell for s in ref.sorties})
        if not opt:
            continue
        usable = inst.coverable(inst.usable())
        cls = [_Class(inst, ls, np.flatnonzero(usable[:, ls[0]])) for ls in drone_classes(inst, usable)]
        for c in cls:
            assert c.enumerate(10**6)
        cand = np.flatnonzero(usable.any(axis=1))
        master = _Master(inst, cls, cand, None, penalty=1e6)
        for k, c in enumerate(cls):
            for i in c.cells:
                master.add(k, (int(i),))

        def lp(y, master=master, cand=cand):
            return master.generate(y[cand], y[cand], time.perf_counter() + 30.0, full=True)

        grown = np.zeros(inst.n_cells)
        grown[opt] = 1.0
        for i in rng.permutation(cand):
            if not grown[i]:
                grown[i] = 1.0
                grown[i] = float(lp(grown)["slack"] <= 1e-6)
        for cells in (opt, sorted(np.flatnonzero(grown).tolist())):
            y = np.zeros(inst.n_cells)
            y[cells] = 1.0
            before = lp(y)
            lam = before["lam"]
            whole = not (np.abs(lam - np.round(lam)) > 1e-6).any()
            used = master.dive(y, time.perf_counter() + 30.0)
            if used is None:
                continue
            fractional += not whole  # a dive that made fractional counts whole
            sorties = order_sorties(inst, _deal(inst, cls, used))
            assert check_plan(inst, sorties, chance=True) == []
            assert sorted({s.cell for s in sorties}) == cells
            obj = score(inst, sorties).objective
            assert obj >= before["lp"] - 1e-6 * max(1.0, abs(obj))
            plans += 1
            if cells is opt:
                at_optimum += obj <= ref.objective * (1 + 1e-6) + 1e-6
            assert lp(y)["lp"] <= before["lp"] + 1e-7 * max(1.0, abs(before["lp"]))
            if whole:
                continue
            # Again with the first ceiling made to fail (its LP reported as needing a slack), so that
            # the dive takes the floor: a valid plan of those cells or none, and every column's bounds
            # back at [0, inf) after.
            calls = [0]

            def failing(*args, real=master.generate, calls=calls, **kw):
                out = real(*args, **kw)
                calls[0] += 1
                return dict(out, slack=1.0) if calls[0] == 2 else out

            master.generate = failing
            try:
                used = master.dive(y, time.perf_counter() + 30.0)
            finally:
                del master.generate
            floors += calls[0] >= 3
            if used is not None:
                sorties = order_sorties(inst, _deal(inst, cls, used))
                assert check_plan(inst, sorties, chance=True) == []
                assert sorted({s.cell for s in sorties}) == cells
                floored += calls[0] >= 3
            model = master.h.getLp()
            assert (np.asarray(model.col_lower_)[master.n0 :] == 0.0).all()
            assert (np.asarray(model.col_upper_)[master.n0 :] >= 1e30).all()
    assert plans >= 40 and at_optimum >= 16 and fractional >= 3, (plans, at_optimum, fractional)
    assert floors >= 2 and floored >= 1, (floors, floored)  # 3 and 3 when written
