"""Sweeps on a process pool and on Ray: the same results, the same errors."""

from __future__ import annotations

import csv
import sys

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.errors import InputError
from pyroswarm.parallel import check_backend, run_tasks


def _square_seeded(task):
    """A task whose result depends only on its own seed, as bench and dataset tasks do."""
    k, seed = task
    return k, float(np.random.default_rng(seed).normal())


def _fails(task):
    if task == 2:
        raise InputError("task 2: bad input")
    return task


def _rows(path):
    """episodes.csv without its timing columns."""
    return [
        {k: v for k, v in r.items() if not k.startswith("solve_time") and k != "wall_time_s"}
        for r in csv.DictReader(path.open())
    ]


def test_process_backend_keeps_task_order_and_reports_each_result():
    tasks = [(k, 100 + k) for k in range(9)]
    seen = []
    out = run_tasks(_square_seeded, tasks, workers=2, on_result=lambda k, v: seen.append(k))
    assert out == [_square_seeded(t) for t in tasks]
    assert sorted(seen) == list(range(9))


def test_a_task_error_reaches_the_caller_as_itself():
    with pytest.raises(InputError, match="task 2"):
        run_tasks(_fails, [0, 1, 2, 3], workers=2)


def test_backend_arguments_are_checked(monkeypatch):
    with pytest.raises(InputError, match="--backend"):
        check_backend("dask", None)
    with pytest.raises(InputError, match="--address is for --backend ray"):
        check_backend("process", "auto")
    monkeypatch.setitem(sys.modules, "ray", None)  # Ray not installed
    with pytest.raises(InputError, match=r"pip install 'pyroswarm\[ray\]'"):
        check_backend("ray", None)


def test_cli_rejects_an_unreachable_ray_address_at_once(tmp_path, capsys):
    pytest.importorskip("ray")
    code = main(
        [
            "bench",
            "--scenarios",
            "forest20-c",
            "--planners",
            "none",
            "--seeds",
            "1",
            "--backend",
            "ray",
            "--address",
            "127.0.0.1:1",
            "--out",
            str(tmp_path / "b"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "--address 127.0.0.1:1" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "b").exists()


@pytest.mark.slow
def test_ray_and_process_benches_give_the_same_episodes(tmp_path):
    """A local 2-CPU Ray, started and stopped by the run, against the process pool."""
    pytest.importorskip("ray")
    args = [
        "bench",
        "--scenarios",
        "forest20-c,sub40-east-wind",
        "--planners",
        "mip-ccro,greedy",
        "--seeds",
        "2",
        "--workers",
        "2",
    ]
    assert main(args + ["--out", str(tmp_path / "proc")]) == 0
    assert main(args + ["--backend", "ray", "--out", str(tmp_path / "ray")]) == 0
    a, b = _rows(tmp_path / "proc" / "episodes.csv"), _rows(tmp_path / "ray" / "episodes.csv")
    assert len(a) == 8 and a == b
    import ray

    assert not ray.is_initialized()  # the run's own Ray is stopped after it


@pytest.mark.slow
def test_ray_dataset_equals_the_process_dataset():
    pytest.importorskip("ray")
    from pyroswarm.data.dataset import make_dataset
    from pyroswarm.data.episodes import DataSettings

    settings = DataSettings(environments=3, fires=2, quench_variants=1)
    a = make_dataset(settings, seed=5, workers=2)
    b = make_dataset(settings, seed=5, workers=2, backend="ray")
    assert len(a.envs) == len(b.envs) == 3
    for ea, eb in zip(a.envs, b.envs, strict=True):
        assert ea.keys() == eb.keys()
        for k in ea:
            assert np.array_equal(np.asarray(ea[k]), np.asarray(eb[k])), k
