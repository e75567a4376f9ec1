"""Where sweeps run (`bench`, `dataset`): a process pool on this machine, or Ray, on this machine or a
cluster (docs/missions.md, "Sweeps on a Ray cluster").

Each task carries its own seed, so a task's result does not depend on which worker ran it or when:
both backends give the same results, in task order. Ray is an optional dependency
(`pip install 'pyroswarm[ray]'`); it is imported only when asked for.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from pyroswarm.errors import InputError

BACKENDS = ("process", "ray")
_SIGTERM = 15  # its number on every platform Python runs on


def check_backend(backend: str, address: str | None) -> None:
    """Bad --backend/--address values, before any work starts."""
    if backend not in BACKENDS:
        raise InputError(f"--backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    if address is not None and backend != "ray":
        raise InputError(f"--address is for --backend ray (got --backend {backend})")
    if address is not None and not address.strip():
        raise InputError("--address: expected 'auto' or HOST:PORT, got an empty string")
    if backend == "ray":
        _ray()
        if address is not None and address != "auto":
            _reachable(address)


def _reachable(address: str) -> None:
    """HOST:PORT (or ray://HOST:PORT) must accept a TCP connection: Ray itself retries an unreachable
    address for minutes before it gives up."""
    import socket

    hostport = address.split("://", 1)[-1]
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise InputError(f"--address: expected 'auto' or HOST:PORT, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=5.0).close()
    except OSError as exc:
        raise InputError(f"--address {address}: no Ray cluster answers there ({exc.strerror or exc})") from None


def _ray():
    try:
        import ray
    except ImportError:
        raise InputError("--backend ray needs Ray, which is not installed: pip install 'pyroswarm[ray]'") from None
    return ray


def run_tasks(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    backend: str = "process",
    workers: int | None = None,
    address: str | None = None,
    on_result: Callable[[int, Any], None] | None = None,
) -> list:
    """fn(task) for every task, results in task order; on_result(k, result) as task k finishes.
    fn must be a module-level function (workers import it by name).

    backend "process": a pool of `workers` processes (default: the CPU count; 1 runs here, in order).
    backend "ray": address None starts a local Ray with `workers` CPUs for this call and stops it
    after; "auto" or HOST:PORT joins a running cluster, which decides how many tasks run at once.
    On any exception, Ctrl-C included, tasks not yet started are cancelled before it propagates."""
    check_backend(backend, address)
    results: list = [None] * len(tasks)

    def done(k: int, value) -> None:
        results[k] = value
        if on_result is not None:
            on_result(k, value)

    if backend == "ray":
        _run_ray(fn, tasks, workers, address, done)
        return results
    workers = workers or os.cpu_count() or 1
    if workers == 1 or len(tasks) <= 1:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):  # as in a pool worker (one_blas_thread)
            for k, t in enumerate(tasks):
                done(k, fn(t))
        return results
    pool = ProcessPoolExecutor(max_workers=min(workers, len(tasks)), initializer=_worker_start, initargs=(os.getpid(),))
    try:
        futs = {pool.submit(fn, t): k for k, t in enumerate(tasks)}
        for f in as_completed(futs):
            done(futs[f], f.result())
    except BaseException:
        # Ctrl-C, SIGTERM or a task's error: drop the queued tasks and end the running ones now.
        # The executor has no public way to stop a running task, so its worker processes are
        # terminated from its process table (a private attribute, read defensively).
        procs = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)
        raise
    pool.shutdown()
    return results


def _worker_start(parent: int | None = None) -> None:
    """A pool worker's start: Ctrl-C is the parent's to handle (it ends the workers), so a worker
    ignores SIGINT and prints no traceback of its own, and dies at once on the parent's SIGTERM (the
    handler it inherits from the CLI would wait for Python code to run, which inside a SCIP solve
    takes seconds) and on SIGHUP; it dies with its parent (`parent`, its pid), even one killed outright
    (kill -9), which otherwise leaves it running for minutes, holding the parent's stdout open;
    numpy's BLAS on one thread."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "SIGHUP"):
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
    if parent is not None:
        die_with_parent(parent)
    one_blas_thread()


_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(parent: int, poll_s: float = 0.5) -> None:
    """End this process when the process `parent` (its parent at its start) ends, however it ends.
    Linux: the kernel sends SIGKILL (prctl PR_SET_PDEATHSIG); elsewhere a daemon thread watches for
    the parent pid to change, every `poll_s` seconds."""
    import signal

    if _pdeathsig(signal.SIGKILL):
        if os.getppid() != parent:  # the parent died before the request took
            os._exit(1)
        return
    import threading

    def watch() -> None:
        import time

        while os.getppid() == parent:
            time.sleep(poll_s)
        os._exit(1)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, daemon=True, name="pyroswarm-parent-watch").start()


def _pdeathsig(sig: int) -> bool:
    """prctl(PR_SET_PDEATHSIG, sig) through libc; False where that is not available."""
    import sys

    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def one_blas_thread() -> None:
    """A pool worker's start: numpy's BLAS on one thread. Workers already take every core; a BLAS
    that also threads over all of them oversubscribes the machine, and on this project's 2-core
    machine a 300x300 eigendecomposition (delivery times of a big fire) then took 0.56 s instead of
    0.018 s. Ray's workers get the same from Ray (OMP_NUM_THREADS=1)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")


def _run_ray(fn, tasks, workers, address, done) -> None:
    ray = _ray()
    started = False
    if not ray.is_initialized():
        kept = _handlers()
        try:
            if address is None:
                ray.init(num_cpus=workers or os.cpu_count() or 1, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=address, log_to_driver=False)
        except ConnectionError as exc:
            raise InputError(f"--address {address}: cannot join a Ray cluster there ({exc})") from None
        except SystemExit as exc:
            # ray.init's own SIGTERM handler (sys.exit(15)) took a SIGTERM before ours was back: the
            # interrupt all the same
            if exc.code != _SIGTERM:
                raise
            if ray.is_initialized():
                ray.shutdown()
            raise KeyboardInterrupt from None
        finally:
            _restore(kept)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(fn)
        refs = {remote.remote(t): k for k, t in enumerate(tasks)}
        pending = list(refs)
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for r in ready:
                    try:
                        value = ray.get(r)
                    except ray.exceptions.RayTaskError as exc:  # the task's own exception, as in a pool
                        if isinstance(getattr(exc, "cause", None), Exception):
                            raise exc.cause from None
                        raise
                    done(refs[r], value)
        except BaseException:
            # A local Ray is shut down below, its workers with it. Cancelling them first, as on a
            # cluster we only joined, could abort the whole process: Ray's core fails a check when a
            # task it is cancelling completes at that moment (SIGABRT, exit -6).
            if not started:
                for r in pending:
                    ray.cancel(r, force=True)
            raise
    finally:
        if started:
            ray.shutdown()


def _handlers() -> dict:
    """The SIGINT, SIGTERM and SIGHUP handlers now (main thread only: None elsewhere)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return {}
    sigs = [getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n)]
    return {s: signal.getsignal(s) for s in sigs}


def _restore(handlers: dict) -> None:
    """Put back handlers `_handlers` saw. ray.init makes SIGTERM a sys.exit(15) of its own, which
    skipped the command's clean-up and exited 15 (or -6, from Ray's core at exit) instead of 130."""
    import signal

    for sig, h in handlers.items():
        if h is not None and signal.getsignal(sig) is not h:
            signal.signal(sig, h)
