"""SIGTERM, SIGINT and SIGHUP at any moment of a command: exit 130 within 2 s, and the output folder
either as it was (absent, or the earlier complete output) or complete, never half written, with no
staging folder left beside it. Pool workers die with their parent, even one killed outright."""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc; POSIX signals")

SIGNALS = {"SIGTERM": signal.SIGTERM, "SIGINT": signal.SIGINT, "SIGHUP": signal.SIGHUP}
RUNS_CSV = "ignition,weather,seed\n" + "".join(f"{821 + (k * 7) % 40},Weather.csv,{k}\n" for k in range(120))


def _args(command: str, out: Path) -> list[str]:
    """The command line of each command probed (each takes a second or two of work)."""
    if command == "simulate":
        runs = out.parent / "runs.csv"
        runs.write_text(RUNS_CSV)
        return [
            "simulate",
            "--instance",
            "Sub40x40",
            "--hours",
            "24",
            "--hold-weather",
            "--runs",
            str(runs),
            "--out",
            str(out),
        ]
    if command == "run":
        return ["run", "--scenario", "sub40-two-fronts", "--planner", "greedy", "--out", str(out)]
    return [
        "bench",
        "--scenarios",
        "forest20-a",
        "--planners",
        "greedy",
        "--seeds",
        "6",
        "--workers",
        "2",
        "--out",
        str(out),
    ]


def _complete(command: str, out: Path) -> bool:
    """Does `out` hold the command's whole output?"""
    names = {p.name for p in out.iterdir()}
    if command == "simulate":
        grids = list((out / "Grids").glob("Grids*/ForestGrid*.csv")) if (out / "Grids").is_dir() else []
        return "simulate.json" in names and len(grids) == 120 * 25
    if command == "run":
        return {"summary.json", "slots.csv", "sorties.csv", "episode.geojson"} <= names
    return {"episodes.csv", "summary.csv", "table1.md"} <= names and len(
        (out / "episodes.csv").read_text().splitlines()
    ) == 7


def _tree(folder: Path) -> dict[str, str]:
    """Every file under folder: relative path -> digest of its bytes."""
    return {
        str(p.relative_to(folder)): hashlib.sha1(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def earlier(tmp_path_factory):
    """command -> a complete output of that command, made once, to copy in as the earlier result."""
    made = {}
    for command in ("simulate", "run", "bench"):
        base = tmp_path_factory.mktemp(f"earlier-{command}")
        out = base / "out"
        done = subprocess.run(
            [sys.executable, "-m", "pyroswarm", *_args(command, out)], capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 0 and _complete(command, out), done.stderr
        made[command] = out
    return made


def _default_signals() -> None:
    """The child gets the signals as a terminal's foreground job does (a test runner in the
    background, or under nohup, would hand it SIGINT or SIGHUP ignored)."""
    for s in SIGNALS.values():
        signal.signal(s, signal.SIG_DFL)


def _caught(pid: int, sig: int) -> bool:
    """Has process pid a handler of its own for sig (/proc's SigCgt mask)?"""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("SigCgt:"):
                return bool(int(line.split()[1], 16) >> (sig - 1) & 1)
    except OSError:
        pass
    return False


SCRIPT = Path(sys.executable).with_name("pyroswarm")  # the console script pip made ([project.scripts])


class Child:
    """A pyroswarm command in a child process (`python -m pyroswarm`, or the console script), its
    stderr read as it comes."""

    def __init__(self, args: list[str], script: bool = False):
        start = [str(SCRIPT)] if script else [sys.executable, "-m", "pyroswarm"]
        self.p = subprocess.Popen(
            [*start, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, preexec_fn=_default_signals
        )
        self.lines: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.p.stderr:
            self.lines.append(line)

    def wait_for(self, ready, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        while not ready():
            assert self.p.poll() is None, "the command ended before the moment probed: " + "".join(self.lines)
            assert time.monotonic() < deadline, "the moment probed never came: " + "".join(self.lines)
            time.sleep(0.002)

    def signal_and_wait(self, sig: int) -> tuple[int, float, str]:
        """Send sig; (exit code, seconds from the signal to the exit, stderr)."""
        sent = time.perf_counter()
        self.p.send_signal(sig)
        try:
            code = self.p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.p.kill()
            raise
        took = time.perf_counter() - sent
        self.reader.join(timeout=5)
        return code, took, "".join(self.lines)


def _check_outputs(command: str, out: Path, before: dict | None, err: str) -> None:
    """out as it was (absent, or `before`'s files) or complete; nothing hidden left beside it, but
    for the journal of episodes an interrupted bench keeps for the same command to resume from."""
    if out.exists():
        now = _tree(out)
        assert now == before or _complete(command, out), f"half-written output: {sorted(now)[:8]}"
    else:
        assert before is None, "the earlier output is gone"
    hidden = [p.name for p in out.parent.iterdir() if p.name.startswith(".")]
    kept = [h for h in hidden if command == "bench" and h == f".{out.name}.pyroswarm-bench"]
    assert sorted(hidden) == sorted(kept), f"staging left beside --out: {hidden}"


def _handled(pid: int, sig: int) -> bool:
    """Has the command put in its handling of sig? SIGINT has Python's own handler from the start,
    before any of pyroswarm runs: the command's SIGTERM handler, put in with the SIGHUP one as its first
    step, tells that the command has started."""
    return _caught(pid, signal.SIGTERM if sig == signal.SIGINT else sig)


def _moment_work(child: Child, command: str, out: Path):
    """Once the command is busy with its work (it has told of its first step, or read its inputs)."""
    if command == "run":
        return lambda: any("slot 0," in line for line in child.lines)
    if command == "bench":
        return lambda: any(line.startswith("bench: 1/") for line in child.lines)
    start = time.monotonic()
    return lambda: _caught(child.p.pid, signal.SIGTERM) and time.monotonic() - start > 0.35


def _moment_writing(child: Child, out: Path):
    """50 ms after the staged output folder (hidden, beside --out) appeared: in the midst of its files."""
    seen: list[float] = []

    def ready() -> bool:
        if not seen and any(p.name.startswith(".") and "staging" in p.name for p in out.parent.iterdir()):
            seen.append(time.monotonic())
        return bool(seen) and time.monotonic() - seen[0] > 0.05

    return ready


PROBES = [
    pytest.param(c, s, m, id=f"{c}-{s}-{m}")
    for m in ("start", "ready", "work")
    for c in ("simulate", "run", "bench")
    for s in SIGNALS
] + [
    pytest.param("simulate", "SIGTERM", "writing", id="simulate-SIGTERM-writing"),
    pytest.param("run", "SIGHUP", "writing", id="run-SIGHUP-writing"),
    pytest.param("bench", "SIGINT", "writing", id="bench-SIGINT-writing"),
]


@pytest.mark.slow
@pytest.mark.parametrize(("command", "signame", "moment"), PROBES)
def test_a_signal_at_any_moment_exits_130_within_2_s_and_keeps_outputs_whole(
    command, signame, moment, tmp_path, earlier
):
    """start: 20 ms after the start, while Python itself may still be starting (the one window where the
    system's default applies: the process dies by the signal before any of pyroswarm runs); ready: the
    moment the command's handler is in place; work: during the simulation, the slots, the episodes;
    writing: while the staged output is being written."""
    sig = SIGNALS[signame]
    out = tmp_path / "out"
    before = None
    if moment in ("work", "writing"):
        shutil.copytree(earlier[command], out)
        before = _tree(out)
    child = Child(_args(command, out))
    if moment == "start":
        time.sleep(0.02)
    elif moment == "ready":
        child.wait_for(lambda: _handled(child.p.pid, sig))
    elif moment == "work":
        child.wait_for(_moment_work(child, command, out))
    else:
        child.wait_for(_moment_writing(child, out))
    handled = _handled(child.p.pid, sig)
    code, took, err = child.signal_and_wait(sig)
    if moment == "writing" and code == 0:
        assert _complete(command, out)  # it finished before the signal came
    elif handled:
        assert code == 130, err
        assert err.strip().splitlines()[-1] == "pyroswarm: interrupted" and "Traceback" not in err
    else:  # Python was still starting: the signal's default (for SIGINT a KeyboardInterrupt, exit 1)
        assert code in (130, -sig, 1 if sig == signal.SIGINT else -sig), err
    assert took < 2.0, err
    _check_outputs(command, out, before, err)


@pytest.mark.skipif(not SCRIPT.exists(), reason="no console script beside the interpreter")
@pytest.mark.parametrize(("signame", "moment"), [("SIGTERM", "work"), ("SIGHUP", "ready"), ("SIGINT", "work")])
def test_the_console_script_handles_signals_as_python_m_does(signame, moment, tmp_path):
    sig = SIGNALS[signame]
    out = tmp_path / "out"
    child = Child(_args("run", out), script=True)
    child.wait_for((lambda: _handled(child.p.pid, sig)) if moment == "ready" else _moment_work(child, "run", out))
    code, took, err = child.signal_and_wait(sig)
    assert code == 130 and took < 2.0, err
    assert err.strip().splitlines()[-1] == "pyroswarm: interrupted"
    _check_outputs("run", out, None, err)


def test_a_hangup_already_ignored_stays_ignored(tmp_path):
    """Under nohup SIGHUP is ignored on purpose: the command keeps it so and runs to its end."""
    out = tmp_path / "out"

    def ignore_hup() -> None:
        _default_signals()
        signal.signal(signal.SIGHUP, signal.SIG_IGN)

    p = subprocess.Popen(
        [sys.executable, "-m", "pyroswarm", *_args("run", out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=ignore_hup,
    )
    deadline = time.monotonic() + 30
    while not _caught(p.pid, signal.SIGTERM) and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.005)
    assert not _caught(p.pid, signal.SIGHUP)
    p.send_signal(signal.SIGHUP)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    assert _complete("run", out)


def test_a_hangup_after_the_terminal_is_gone_exits_130(tmp_path):
    """The terminal closes (its writes now fail with EIO), then SIGHUP: the progress bar's clean-up on
    the way out must not turn the interrupt into an I/O error (it exited 1 with a traceback)."""
    import pty
    import select

    master, slave = pty.openpty()
    out = tmp_path / "out"
    p = subprocess.Popen(
        [sys.executable, "-m", "pyroswarm", *_args("run", out)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=slave,
        preexec_fn=_default_signals,
    )
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + 30
    try:  # until the bar shows a slot (it redraws ten times a second, so not every slot is drawn)
        while b"greedy: slot" not in seen and time.monotonic() < deadline and p.poll() is None:
            if select.select([master], [], [], 0.05)[0]:
                seen += os.read(master, 4096)
    finally:
        os.close(master)  # the terminal hangs up
    assert b"greedy: slot" in seen and p.poll() is None, seen[-500:]
    sent = time.perf_counter()
    p.send_signal(signal.SIGHUP)
    code = p.wait(timeout=20)
    assert code == 130 and time.perf_counter() - sent < 2.0
    _check_outputs("run", out, None, "")


def _children(pid: int) -> list[int]:
    try:
        import psutil

        return [c.pid for c in psutil.Process(pid).children()]
    except ImportError:
        found = []
        for d in Path("/proc").iterdir():
            if d.name.isdigit():
                try:
                    stat = (d / "stat").read_text()
                except OSError:
                    continue
                if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                    found.append(int(d.name))
        return found


def _running(pid: int) -> bool:
    """Alive and not a zombie waiting for its new parent to reap it."""
    try:
        return "State:\tZ" not in Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False


@pytest.mark.parametrize("command", ["bench", "dataset"])
def test_pool_workers_die_with_a_parent_killed_outright(command, tmp_path):
    """kill -9 of the parent gives it no chance to end its workers: they end themselves (the kernel's
    parent-death signal), within a few seconds, instead of running on for minutes."""
    out = tmp_path / "out"
    if command == "bench":
        args = [
            "bench",
            "--scenarios",
            "forest20-a",
            "--planners",
            "mip-ccro",
            "--seeds",
            "40",
            "--workers",
            "2",
            "--out",
            str(out),
        ]
    else:
        args = ["dataset", "--environments", "40", "--fires", "4", "--workers", "2", "--out", str(out / "d.npz")]
    p = subprocess.Popen(
        [sys.executable, "-m", "pyroswarm", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        preexec_fn=_default_signals,
    )
    deadline = time.monotonic() + 60
    workers: list[int] = []
    while len(workers) < 2 and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.1)
        workers = _children(p.pid)
    assert len(workers) >= 2, p.stderr.read().decode() if p.poll() is not None else "no workers seen"
    time.sleep(0.5)  # inside their tasks
    p.kill()
    p.wait()
    deadline = time.monotonic() + 5
    while any(_running(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    alive = [w for w in workers if _running(w)]
    for w in alive:
        os.kill(w, signal.SIGKILL)
    assert alive == []


def test_the_parent_watch_ends_a_worker_where_the_kernel_does_not():
    """Where prctl(PR_SET_PDEATHSIG) is not to be had, a worker's watch thread sees its parent's pid
    change and ends it."""
    code = (
        "import os, time\n"
        "from pyroswarm import parallel\n"
        "parallel._pdeathsig = lambda sig: False  # as on a platform without prctl\n"
        "pid = os.fork()\n"
        "if pid == 0:\n"
        "    parallel.die_with_parent(os.getppid(), poll_s=0.05)\n"
        "    time.sleep(60)\n"
        "    os._exit(0)\n"
        "print(pid, flush=True)\n"
        "time.sleep(60)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    worker = int(p.stdout.readline())
    time.sleep(0.3)
    assert _running(worker)  # the watch leaves it alone while its parent lives
    p.kill()
    p.wait()
    deadline = time.monotonic() + 5
    while _running(worker) and time.monotonic() < deadline:
        time.sleep(0.02)
    alive = _running(worker)
    if alive:
        os.kill(worker, signal.SIGKILL)
    assert not alive


@pytest.mark.slow
def test_ray_bench_exits_130_on_sigterm(tmp_path):
    """ray.init puts in a SIGTERM handler of its own (sys.exit(15)); the command keeps its own, so
    SIGTERM ends a Ray bench as any other: 130, within 2 s, no output."""
    pytest.importorskip("ray")
    out = tmp_path / "out"
    child = Child(
        [
            "bench",
            "--scenarios",
            "forest20-a",
            "--planners",
            "greedy",
            "--seeds",
            "30",
            "--workers",
            "2",
            "--backend",
            "ray",
            "--out",
            str(out),
        ]
    )
    child.wait_for(lambda: any(line.startswith("bench: ") for line in child.lines), timeout=120)
    code, took, err = child.signal_and_wait(signal.SIGTERM)
    assert code == 130 and took < 2.0, err
    assert err.strip().splitlines()[-1] == "pyroswarm: interrupted"
    _check_outputs("bench", out, None, err)
