"""Where shards fly: in this process, on local worker processes, or as tasks on a Ray cluster.

A run of N episodes is cut into shards of consecutive episodes (:func:`shards`); every episode
keeps its index and its seed, and episodes do not depend on the batch they fly in, so the merged
results are those of a single process whatever the number of workers (``harness.rollout.runs``).

:func:`execute` runs a shard function over jobs and yields each job's outcome as it arrives. A job
that fails (the function raised, or its worker process died) is retried once with the episodes it
had not finished; a second failure is yielded as the outcome (an exception, or a dict with
``error``) for the caller to report.

Local workers start with ``spawn`` (a fresh interpreter: JSBSim's logger and the BLAS threads are
set per process), run one BLAS thread each, load the policy themselves from its specification (only
plain data crosses processes), report progress through a queue, and die with the process that
started them. Ray tasks (``ray``: an address, 'auto' or 'local') return their results to this
process, which writes them.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import threading
from typing import Callable, Iterator, Optional

# smaller shards are not worth a process
MIN_SHARD = {"pointmass": 2000, "reduced": 1000, "continuous": 1000, "ideal": 1000, "jsbsim": 4}
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
RETRIES = 1


class ClusterError(RuntimeError):
    """Ray is missing or the cluster cannot be reached; one line naming ``--ray``."""


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def shards(episodes: int, workers: int, backend: str, cluster: bool = False) -> list[tuple[int, int]]:
    """(start, count) of consecutive episodes: a few per worker (for progress and retries), none
    below MIN_SHARD; one shard in one process (or a cluster asked for with one worker)."""
    smallest = MIN_SHARD.get(backend, 16)
    if workers > 1 or cluster:
        count = max(1, min(workers * 2, episodes // smallest))
        if count > workers:
            count -= count % workers  # whole rounds: no worker waits alone on a last shard
    else:
        count = 1
    bounds = [round(k * episodes / count) for k in range(count + 1)]
    return [(a, b - a) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


@contextlib.contextmanager
def one_thread_per_worker():
    """Workers inherit the environment when they start, and read it when numpy loads (the spawned
    interpreter imports the harness before any initializer runs): set one BLAS thread for the
    workers started in this block, and give the parent its own environment back afterwards (two
    processes' spinning BLAS threads on two cores run many times slower than one each)."""
    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    os.environ.update({name: "1" for name in THREAD_VARIABLES})
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


# ---- in a local worker ------------------------------------------------------------------------------

_PROGRESS = None  # the worker's progress queue


def _die_with_parent() -> None:
    """Linux: the kernel kills this worker when the process that started it dies (even by SIGKILL)."""
    try:
        import ctypes
        import signal

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass  # elsewhere the shard's own parent check stops it at its next flush


def _start_worker(queue) -> None:
    global _PROGRESS
    _die_with_parent()
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    _PROGRESS = queue


def _call_in_worker(function: Callable, job: dict, key: int) -> dict:
    if _PROGRESS is not None:
        _PROGRESS.put(("start", key, os.getpid()))  # which process flies which job, should one die
    return function({**job, "worker": True}, progress=_PROGRESS.put if _PROGRESS is not None else None)


# ---- executors -----------------------------------------------------------------------------------------

def execute(function: Callable, jobs: list[dict], workers: int, ray: Optional[str] = None,
            progress: Optional[Callable[[int], None]] = None,
            remaining: Optional[Callable[[dict], list]] = None,
            fatal: tuple[type, ...] = ()) -> Iterator[tuple[dict, object]]:
    """Run ``function(job, progress=...)`` over ``jobs``; yield (job, outcome) as each finishes.

    ``remaining(job)`` gives the episodes a failed job still lacks (its retry flies those; none
    left counts as done). Exceptions of the ``fatal`` types (the input's fault: flying it again
    cannot help) stop the run and propagate. ``workers`` 1 without ``ray`` runs in this process."""
    if ray is not None:
        runner = _execute_ray(function, jobs, ray, progress, remaining, fatal)
    elif workers <= 1 or len(jobs) <= 1:
        runner = _execute_inline(function, jobs, progress, remaining, fatal)
    else:
        runner = _execute_pool(function, jobs, workers, progress, remaining, fatal)
    try:
        for job, outcome in runner:
            if isinstance(outcome, fatal):
                raise outcome
            yield job, outcome
    finally:
        runner.close()  # an interrupted or failed run stops its workers


def _retry(job: dict, remaining, error: Optional[BaseException] = None, fatal: tuple = ()) -> Optional[dict]:
    """The job's retry, or None when it has used its retries or its error is fatal."""
    if job.get("attempt", 0) >= RETRIES or isinstance(error, fatal):
        return None
    left = remaining(job) if remaining is not None else job["episodes"]
    return {**job, "episodes": left, "attempt": job.get("attempt", 0) + 1}


def _execute_inline(function, jobs, progress, remaining, fatal=()):
    queue = list(jobs)
    while queue:
        job = queue.pop(0)
        try:
            yield job, function(job, progress=progress)
        except Exception as error:  # noqa: BLE001 - a shard's failure is reported, not fatal to the run
            again = _retry(job, remaining, error, fatal)
            if again is None:
                yield job, error
            elif again["episodes"]:
                queue.insert(0, again)
            else:
                yield job, {"flown": 0}


class WorkerPool:
    """Local worker processes kept for several runs (validate's backends and levels, a benchmark):
    they start once. :func:`execute` uses the pool of the innermost ``with WorkerPool(n)`` block."""

    current: Optional["WorkerPool"] = None

    def __init__(self, workers: int) -> None:
        import multiprocessing

        self.workers = workers
        self.context = multiprocessing.get_context("spawn")
        self.queue = self.context.Queue()
        self.executor = None
        self.flying: dict[int, int] = {}  # job key -> pid of the worker flying it
        self.progress: Optional[Callable[[int], None]] = None
        self._stop = threading.Event()
        self._reader = threading.Thread(target=self._relay, daemon=True)
        self._reader.start()
        self._outer: Optional[WorkerPool] = None

    def _relay(self) -> None:  # progress from every worker, on one thread of this process
        import queue as queues

        while not self._stop.is_set():
            try:
                message = self.queue.get(timeout=0.1)
            except (queues.Empty, OSError, EOFError, ValueError):
                continue
            if isinstance(message, tuple):
                self.flying[message[1]] = message[2]
            elif self.progress is not None:
                self.progress(message)

    def started(self):
        """The executor, started if it is not running (again, after a worker died)."""
        if self.executor is None:
            from concurrent.futures import ProcessPoolExecutor

            self.executor = ProcessPoolExecutor(max_workers=self.workers, mp_context=self.context,
                                                initializer=_start_worker, initargs=(self.queue,))
        return self.executor

    def stop_workers(self) -> None:
        if self.executor is not None:
            _stop_pool(self.executor)
            self.executor = None

    def close(self) -> None:
        if self.executor is not None:
            self.executor.shutdown()
            self.executor = None
        self._stop.set()
        self._reader.join(timeout=1.0)
        self.queue.close()

    def __enter__(self) -> "WorkerPool":
        self._outer, WorkerPool.current = WorkerPool.current, self
        return self

    def __exit__(self, kind, error, trace) -> None:
        WorkerPool.current = self._outer
        if kind is not None:
            self.stop_workers()  # interrupted or failed: stop the workers now
        self.close()


_KEYS = itertools.count()  # job keys, unique across the runs of a shared pool


def _execute_pool(function, jobs, workers, progress, remaining, fatal=()):
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    shared = WorkerPool.current if WorkerPool.current is not None and WorkerPool.current.workers == workers else None
    owner = shared or WorkerPool(min(workers, len(jobs)))
    owner.progress, flying = progress, owner.flying
    todo = list(jobs)
    pool = None
    try:
        while todo:
            running: dict = {}
            with one_thread_per_worker():  # the workers start at the first submit
                pool = owner.started()

                def submit(job: dict, pool=pool, running=running) -> None:
                    key = next(_KEYS)
                    running[pool.submit(_call_in_worker, function, job, key)] = (key, job)

                for job in todo:
                    submit(job)
                todo = []
                lost: list[tuple[int, dict]] = []
                while running and not lost:
                    finished, _ = wait(running, return_when=FIRST_COMPLETED)
                    for future in finished:
                        key, job = running.pop(future)
                        try:
                            outcome = future.result()
                        except BrokenProcessPool:
                            lost.append((key, job))
                            continue
                        except Exception as error:  # noqa: BLE001 - the job raised: retry it in this pool
                            again = _retry(job, remaining, error, fatal)
                            if again is None:
                                yield job, error
                            elif again["episodes"]:
                                submit(again)
                            else:
                                yield job, {"flown": 0}
                            continue
                        yield job, outcome
            if not lost:
                pool = None
                continue
            # A worker died and took the pool, and every job in flight, with it. Only the job whose
            # worker died counts an attempt (the others fly again as they were), unless that
            # cannot be told; what is left goes to a new pool.
            processes = dict(getattr(pool, "_processes", None) or {})
            lost += list(running.values())
            owner.stop_workers()
            pool = None
            dead = {pid for pid, process in processes.items() if process.exitcode not in (None, 0, -15)}
            culprits = {key for key, _ in lost if flying.get(key) in dead}
            for key, job in lost:
                if culprits and key not in culprits:
                    todo.append(job)
                    continue
                again = _retry(job, remaining)
                if again is None:
                    yield job, RuntimeError("its worker process died")
                elif again["episodes"]:
                    todo.append(again)
                else:
                    yield job, {"flown": 0}
    except BaseException:
        # Ctrl-C, SIGTERM: stop the workers now rather than wait for their shards.
        owner.stop_workers()
        raise
    finally:
        owner.progress = None
        if shared is None:
            owner.close()


def _stop_pool(pool) -> None:
    # Shut down first, then kill, then wait for the pool's manager thread to finish. Once the workers
    # are dead that thread closes the pool's wake-up pipe; concurrent.futures' exit hook writes to
    # every live pool's pipe without a lock, so a thread still closing it at interpreter exit gives
    # "OSError: [Errno 9] Bad file descriptor" after the command's last line (seen in CI on CPython
    # 3.11 after an interrupted evaluate; cpython gh-105829 describes the unlocked call). Joining the
    # thread here leaves the exit hook a closed pipe it skips. A shutdown racing the same close is no
    # error either: the pool is going away.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    try:
        pool.shutdown(wait=False, cancel_futures=True)
    except OSError:
        pass
    for process in processes:
        process.terminate()
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(timeout=10.0)


def connect_ray(address: str):
    """Connect to (or, for 'local', start) a Ray instance; :class:`ClusterError` if it cannot."""
    try:
        import ray
    except ImportError:
        raise ClusterError("--ray: Ray is not installed; pip install 'harness[ray]' (or ray) first") from None
    if ray.is_initialized():
        return ray  # one connection for the whole command (validate flies several runs)
    env = {"env_vars": {**{name: "1" for name in THREAD_VARIABLES}, "JSBSIM_DEBUG": "0"}}
    if address not in ("local", "auto"):
        _probe(address)  # Ray itself retries an unreachable head for minutes
    try:
        if address == "local":
            ray.init(num_cpus=default_workers(), include_dashboard=False, log_to_driver=False, runtime_env=env,
                     configure_logging=False)
        else:
            ray.init(address=address, log_to_driver=False, runtime_env=env, configure_logging=False)
    except Exception as error:  # noqa: BLE001 - Ray raises ConnectionError, RuntimeError, ValueError...
        ray.shutdown()
        text = " ".join(str(error).split())
        reason = text.split(". ")[0].rstrip(".") if text else type(error).__name__
        raise ClusterError(f"--ray: cannot reach a Ray cluster at {address!r} ({reason})") from None
    return ray


def disconnect_ray() -> None:
    """Leave the cluster (a local instance stops) if this process joined one; the command's end."""
    import sys

    ray = sys.modules.get("ray")
    if ray is not None and ray.is_initialized():
        ray.shutdown()


def _probe(address: str, timeout_s: float = 5.0) -> None:
    """A TCP connection to the head's HOST:PORT (or ray://HOST:PORT), or :class:`ClusterError`."""
    import socket

    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ClusterError(f"--ray: expected HOST:PORT, ray://HOST:PORT, auto or local; got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as error:
        raise ClusterError(f"--ray: cannot reach a Ray cluster at {address!r} "
                           f"({error.strerror or type(error).__name__})") from None


def _execute_ray(function, jobs, address, progress, remaining, fatal=()):
    ray = connect_ray(address)
    running: dict = {}
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(_ray_call)
        running = {task.remote(function, {**job, "folder": None}): job for job in jobs}
        while running:
            ready, _ = ray.wait(list(running), num_returns=1)
            job = running.pop(ready[0])
            try:
                outcome = ray.get(ready[0])
            except Exception as error:  # noqa: BLE001 - a task's exception or a lost worker
                cause = getattr(error, "cause", None)  # the task's own exception, inside Ray's
                if isinstance(cause, fatal):
                    yield job, cause
                    continue
                again = _retry(job, remaining)
                if again is None:
                    yield job, RuntimeError(str(error).strip().splitlines()[-1] if str(error).strip() else
                                            type(error).__name__)
                elif again["episodes"]:
                    running[task.remote(function, {**again, "folder": None})] = again
                else:
                    yield job, {"flown": 0}
                continue
            if progress is not None:
                progress(outcome["flown"])
            yield job, outcome
    finally:
        for ref in running:  # interrupted: stop what is still flying
            ray.cancel(ref, force=True)


def _ray_call(function, job):
    """On a Ray worker: the shard's results come back to the driver, which writes them."""
    return function(job)
