"""Episodes spread over worker processes, with results identical to one process.

A run of N episodes is cut into shards of consecutive episodes; each worker flies its shard with
``run_episodes(..., first_episode=start)``, so every episode keeps its index and its seed, and
episodes do not depend on the batch they fly in: the merged results (episodes, summaries, run
records) are those of a single process, whatever the number of workers. Workers start with
``spawn`` (a fresh interpreter: JSBSim's logger and the BLAS threads are set per process) and load
the policy themselves from its specification, so nothing but plain data crosses processes. Each
worker runs one BLAS thread.
"""

from __future__ import annotations

import contextlib
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable, Optional

MIN_SHARD = {"pointmass": 2000, "reduced": 1000, "jsbsim": 8}  # smaller shards are not worth a process


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def shards(episodes: int, workers: int, backend: str) -> list[tuple[int, int]]:
    """(start, count) of consecutive episodes: a few per worker (for progress), none below MIN_SHARD."""
    smallest = MIN_SHARD.get(backend, 16)
    count = max(1, min(workers * 4, episodes // smallest)) if workers > 1 else 1
    bounds = [round(k * episodes / count) for k in range(count + 1)]
    return [(a, b - a) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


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


def _fly_shard(job: dict) -> dict:
    """In a worker: build the matchup, fly the shard, return plain results (and the record's table)."""
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    from harness.matchup import build_matchup
    from harness.record import StepRecorder
    from harness.rollout import run_episodes

    matchup = build_matchup(job["scenario"], job["policy"], job["settings"], job["target"], job["target_from"])
    hooks = [StepRecorder()] if job["record"] else []
    results = run_episodes(matchup.scenario, matchup.bundle, job["count"], seed=job["seed"], backend=job["backend"],
                           batch=job["batch"], hooks=hooks, first_episode=job["start"])
    return {"start": job["start"], "results": results,
            "table": hooks[0].table() if hooks else None}


def run_parallel(scenario, policy: str, settings: dict, target: Optional[str], target_from: Optional[str],
                 episodes: int, seed: int, backend: str, batch: int, workers: int, record: bool,
                 progress: Optional[Callable[[int], None]] = None):
    """Fly ``episodes`` on ``workers`` processes; (episode results in order, merged record table or None)."""
    import pyarrow as pa

    jobs = [{"scenario": scenario, "policy": policy, "settings": settings, "target": target,
             "target_from": target_from, "count": count, "seed": seed, "backend": backend, "batch": batch,
             "record": record, "start": start} for start, count in shards(episodes, workers, backend)]
    import multiprocessing

    done: dict[int, dict] = {}
    with one_thread_per_worker():
        pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=multiprocessing.get_context("spawn"))
        try:
            futures = [pool.submit(_fly_shard, job) for job in jobs]
            for future in as_completed(futures):
                shard = future.result()
                done[shard["start"]] = shard
                if progress is not None:
                    progress(len(shard["results"]))
        except BaseException:
            # Ctrl-C, SIGTERM or a failed shard: stop the workers now rather than wait for their shards.
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
    ordered = [done[start] for start in sorted(done)]
    results = [r for shard in ordered for r in shard["results"]]
    table = None
    if record:
        tables = [shard["table"] for shard in ordered]
        metadata = {}
        import json

        for t in tables:
            meta = json.loads(t.schema.metadata[b"harness"])
            obstacles = {**metadata.get("obstacles", {}), **meta.get("obstacles", {})}
            metadata = {**meta, "obstacles": obstacles}
        table = pa.concat_tables([t.replace_schema_metadata(None) for t in tables])
        table = table.replace_schema_metadata({b"harness": json.dumps(metadata, allow_nan=False).encode()})
    return results, table
