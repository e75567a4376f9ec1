"""A bench never loses its episodes: each is on disk as it finishes, a report that fails is a warning
naming the file, an interrupted or failed bench resumes from where it stopped, and the interval
arithmetic never gives a bound on the wrong side of its share."""

from __future__ import annotations

import csv
import sys
import textwrap

import pytest

from pyroswarm.cli import main
from pyroswarm.mission.bench import wilson

BENCH = ["bench", "--scenarios", "forest20-c", "--planners", "none", "--workers", "1"]


@pytest.mark.parametrize("n", range(1, 61))
def test_every_wilson_interval_holds_its_share(n):
    for k in range(n + 1):
        share, lo, hi = wilson(k, n)
        assert 0.0 <= lo <= share <= hi <= 1.0, (k, n, lo, share, hi)


def test_an_all_contained_bench_writes_its_report(tmp_path, capsys):
    """6/6 episodes contained gave a Wilson bound 1e-16 below the share, and matplotlib's refusal of
    the negative error bar lost the whole bench."""
    out = tmp_path / "b"
    assert (
        main(
            [
                "bench",
                "--scenarios",
                "forest20-a",
                "--planners",
                "greedy",
                "--seeds",
                "6",
                "--workers",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    ), capsys.readouterr().err
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert len(rows) == 6 and all(r["extinguished"] == "True" for r in rows)
    assert "<svg" in (out / "report.html").read_text()


def test_a_failing_report_is_a_warning_and_the_episodes_are_kept(tmp_path, capsys, monkeypatch):
    import pyroswarm.report.bench as report

    def broken(*a, **k):
        raise ValueError("a chart that cannot be drawn")

    monkeypatch.setattr(report, "bench_html", broken)
    out = tmp_path / "b"
    assert main(BENCH + ["--seeds", "2", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: report.html not written (ValueError: a chart that cannot be drawn)" in err
    assert len(list(csv.DictReader((out / "episodes.csv").open()))) == 2
    assert (out / "table1.md").exists() and not (out / "report.html").exists()


PLUGIN = '''
import os
from pyroswarm.plan.planners import get_planner

LOG = os.environ["PYROSWARM_TEST_LOG"]


def flaky(instance, *, time_limit, gap, seed):
    """none's plan, logged by episode seed; stops the bench (as Ctrl-C does) in the episode whose seed
    the environment names (a planner that raises only fails its own episode)."""
    episode = instance.context.seed
    with open(LOG, "a") as fh:
        fh.write(f"{episode}\\n")
    if str(episode) == os.environ.get("PYROSWARM_TEST_FAIL"):
        raise KeyboardInterrupt
    return get_planner("none")(instance, time_limit=time_limit, gap=gap, seed=seed)
'''


@pytest.fixture
def flaky(tmp_path, monkeypatch):
    (tmp_path / "flaky_planner.py").write_text(textwrap.dedent(PLUGIN))
    monkeypatch.syspath_prepend(str(tmp_path))
    log = tmp_path / "calls.log"
    monkeypatch.setenv("PYROSWARM_TEST_LOG", str(log))
    yield log
    sys.modules.pop("flaky_planner", None)


def _episodes_seen(log) -> set[int]:
    return {int(x) for x in log.read_text().split()} if log.exists() else set()


def _stopped_bench(tmp_path, monkeypatch, seeds: int, fail: int) -> list[str]:
    """Run a bench of the flaky planner that is interrupted in episode `fail`; its argv, to run it again."""
    argv = [
        "bench",
        "--scenarios",
        "forest20-c",
        "--planners",
        "flaky_planner:flaky",
        "--seeds",
        str(seeds),
        "--workers",
        "1",
        "--out",
        str(tmp_path / "b"),
    ]
    monkeypatch.setenv("PYROSWARM_TEST_FAIL", str(fail))
    assert main(argv) == 130
    return argv


def test_a_bench_that_stops_keeps_its_episodes_and_resumes(flaky, tmp_path, capsys, monkeypatch):
    out = tmp_path / "b"
    argv = _stopped_bench(tmp_path, monkeypatch, 4, 2)
    err = capsys.readouterr().err
    journal = tmp_path / ".b.pyroswarm-bench" / "episodes.csv"
    assert "2 of 4 episodes are kept in" in err and str(journal) in err, err
    assert [r["seed"] for r in csv.DictReader(journal.open())] == ["0", "1"]
    assert not out.exists()
    seen = _episodes_seen(flaky)
    monkeypatch.delenv("PYROSWARM_TEST_FAIL")
    flaky.unlink()
    assert main(argv) == 0
    assert "resuming" in capsys.readouterr().err
    assert _episodes_seen(flaky) == {2, 3} and seen >= {0, 1}  # the two kept episodes were not run again
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert [r["seed"] for r in rows] == ["0", "1", "2", "3"]
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".b")) == []  # journal gone


def test_the_journal_of_another_bench_is_not_resumed(flaky, tmp_path, capsys, monkeypatch):
    out = tmp_path / "b"
    base = [
        "bench",
        "--scenarios",
        "forest20-c",
        "--planners",
        "flaky_planner:flaky",
        "--workers",
        "1",
        "--out",
        str(out),
    ]
    monkeypatch.setenv("PYROSWARM_TEST_FAIL", "1")
    assert main(base + ["--seeds", "3"]) == 130
    monkeypatch.delenv("PYROSWARM_TEST_FAIL")
    flaky.unlink()
    assert main(base + ["--seeds", "2", "--time-limit", "20"]) == 0  # another command: starts afresh
    assert "resuming" not in capsys.readouterr().err
    assert _episodes_seen(flaky) == {0, 1}


def test_a_journal_row_cut_short_by_a_kill_is_run_again(flaky, tmp_path, capsys, monkeypatch):
    out = tmp_path / "b"
    argv = _stopped_bench(tmp_path, monkeypatch, 3, 2)
    journal = tmp_path / ".b.pyroswarm-bench" / "episodes.csv"
    text = journal.read_text()
    journal.write_text(text[: len(text) - 25])  # the last row half-written
    monkeypatch.delenv("PYROSWARM_TEST_FAIL")
    flaky.unlink()
    assert main(argv) == 0
    assert _episodes_seen(flaky) == {1, 2}
    assert [r["seed"] for r in csv.DictReader((out / "episodes.csv").open())] == ["0", "1", "2"]


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--planners", "none,none"], "--planners: none given more than once"),
        (["--planners", "none,greedy,none"], "--planners: none given more than once"),
        (["--scenarios", "forest20-c,forest20-c"], "--scenarios: forest20-c given more than once"),
        (["--seed", str(2**32 - 2), "--seeds", "3"], "runs seeds up to 4294967296, past the largest seed"),
    ],
)
def test_bench_arguments_that_would_count_wrong(extra, fragment, tmp_path, capsys):
    argv = ["bench", "--scenarios", "forest20-c", "--planners", "none", "--seeds", "1", "--out", str(tmp_path / "b")]
    for k in range(0, len(extra), 2):
        if extra[k] in argv:
            argv[argv.index(extra[k]) + 1] = extra[k + 1]
        else:
            argv += extra[k : k + 2]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []
