"""FBP wiring: cffdrs-fire as pyroswarm calls it, against values computed independently."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from pyroswarm.fire.fbp import FBPSettings, cell2fire_ffmc, fbp_rates, length_to_breadth
from pyroswarm.fire.landscape import parse_fuel_name

REFERENCE = Path(__file__).parent / "data" / "cell2fire-reference"


def c2_by_hand(ws: float, ffmc: float, bui: float, m_constant: float) -> dict[str, float]:
    """C-2 on flat ground from the FBP equations (ST-X-3, Forestry Canada 1992), written out here."""
    m = m_constant * (101.0 - ffmc) / (59.5 + ffmc)  # eq. 46
    ff = 91.9 * math.exp(-0.1386 * m) * (1.0 + m**5.31 / 4.93e7)  # eq. 45
    fw = math.exp(0.05039 * ws)  # eq. 53
    isi = 0.208 * fw * ff  # eq. 52
    rsi = 110.0 * (1.0 - math.exp(-0.0282 * isi)) ** 1.5  # eq. 26, C-2: a, b, c = 110, 0.0282, 1.5
    be = math.exp(50.0 * math.log(0.7) * (1.0 / bui - 1.0 / 64.0))  # eq. 54, C-2: q = 0.7, BUI0 = 64
    ros = rsi * be
    sfc = 5.0 * (1.0 - math.exp(-0.0115 * bui))  # eq. 10
    csi = 0.001 * 3.0**1.5 * (460.0 + 25.9 * 120.0) ** 1.5  # eq. 56, CBH = 3 m, FMC = 120 %
    rso = csi / (300.0 * sfc)  # eq. 57
    cfb = 1.0 - math.exp(-0.23 * (ros - rso)) if ros > rso else 0.0  # eq. 58
    tfc = sfc + cfb * 0.8  # eq. 67, CFL = 0.8 kg/m2
    wsv = ws
    lb = 1.0 + 8.729 * (1.0 - math.exp(-0.030 * wsv)) ** 2.155  # eq. 79
    # back fire: ISI with the wind function of the back direction (eq. 75-76)
    bisi = 0.208 * math.exp(-0.05039 * ws) * ff
    bros = 110.0 * (1.0 - math.exp(-0.0282 * bisi)) ** 1.5 * be
    return {"hros": ros, "hfi": 300.0 * tfc * ros, "bros": bros, "fros": (ros + bros) / (2.0 * lb)}


@pytest.mark.parametrize(("ws", "ffmc", "bui"), [(5.0, 85.0, 40.0), (20.0, 90.0, 60.0), (35.0, 93.0, 120.0)])
@pytest.mark.parametrize("match", [True, False])
def test_c2_matches_hand_computed_fbp(ws, ffmc, bui, match):
    code = parse_fuel_name("C-2")[0]
    one = np.ones(1)
    r = fbp_rates(
        np.array([code]),
        50 * one,
        35 * one,
        0.35 * one,
        60 * one,
        0 * one,
        0 * one,
        ws * one,
        270 * one,
        ffmc * one,
        bui * one,
        FBPSettings(match_cell2fire=match),
    )
    want = c2_by_hand(ws, ffmc, bui, 147.2 if match else 250.0 * 59.5 / 101.0)
    for key in ("hros", "bros", "fros", "hfi"):
        assert getattr(r, key)[0] == pytest.approx(want[key], rel=2e-3), key
    assert r.raz_deg[0] == pytest.approx(90.0)  # wind from the west spreads the head east


def test_ffmc_shift_reproduces_cell2fire_moisture():
    ffmc = np.array([80.0, 88.5, 92.0, 95.5])
    shifted = cell2fire_ffmc(ffmc)
    m_c2f = 147.2 * (101 - ffmc) / (59.5 + ffmc)
    m_cffdrs = 250 * 59.5 / 101 * (101 - shifted) / (59.5 + shifted)
    assert np.allclose(m_c2f, m_cffdrs, rtol=1e-12)


def test_length_to_breadth_limits():
    grass, conifer = 14, 2
    assert length_to_breadth(np.array([0.0]), np.array([conifer]))[0] == pytest.approx(1.0)
    assert length_to_breadth(np.array([0.5]), np.array([grass]))[0] == 1.0
    lb = length_to_breadth(np.linspace(0, 60, 13), np.full(13, conifer))
    assert (np.diff(lb) > 0).all() and lb[-1] < 1 + 8.729


def _trace_rows(name):
    with (REFERENCE / f"fbp_trace_{name}_sim0.csv").open() as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("name", ["Sub20x20", "Sub40x40"])
def test_fbp_matches_cell2fire_trace(name):
    """Every row Cell2Fire's FBP printed for its sim 0: the same inputs give the same rates."""
    rows = _trace_rows(name)
    col = lambda k: np.array([float(r[k] or 0) for r in rows])  # noqa: E731
    fuel = np.array([parse_fuel_name(r["fuel_type"])[0] for r in rows])
    r = fbp_rates(
        fuel,
        np.full(len(rows), 50.0),
        np.full(len(rows), 35.0),
        col("gfl"),
        col("cur"),
        col("ps"),
        col("saz_deg"),
        col("ws_kmh"),
        col("waz_deg"),
        col("ffmc"),
        col("bui"),
    )
    for ours, theirs in ((r.hros, "hros"), (r.bros, "bros"), (r.fros, "fros"), (r.hfi, "hfi")):
        assert np.allclose(ours, col(theirs), rtol=6e-5), theirs  # 6 significant digits printed
    # Cell2Fire prints raz as the bearing the wind comes from; pyroswarm's is where the head goes
    diff = (r.raz_deg - col("raz_deg") - 180.0 + 180.0) % 360.0 - 180.0
    assert np.abs(diff).max() < 0.01
