"""Throughput benchmarks (``harness bench ...``). Figures, never assertions: tests do not time."""

from __future__ import annotations

import os
import time
from typing import Sequence

import numpy as np

from harness.scenario import Scenario
from harness.world import VecWorld


def pin_to_one_core() -> int | None:
    """Run on a single CPU so that figures mean 'one core'; returns the core used (None if unsupported)."""
    try:
        core = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {core})
        return core
    except (AttributeError, OSError):
        return None


def bench_world(scenario: Scenario, batches: Sequence[int] = (1, 64, 256, 1024), min_seconds: float = 1.0,
                seed: int = 0) -> list[dict]:
    """Env-steps/s of the point-mass world at each batch size, random actions, with auto-reset.

    Counts every env step (observations, lasers, collisions, capture and rewards included; the
    resets of finished episodes included too). Random actions crash often, so episodes are shorter
    than a trained policy's and resets weigh more: ``mean_episode_steps`` says how much.
    """
    rows = []
    for batch in batches:
        world = VecWorld(scenario, batch, seed=seed)
        world.reset()
        rng = np.random.default_rng(seed)
        pool = 64
        uav_actions = rng.uniform(-1.0, 1.0, size=(pool, batch, 3, 2))
        target_actions = rng.uniform(-1.0, 1.0, size=(pool, batch, 2))
        steps = episodes = 0
        start = time.perf_counter()
        while True:
            for k in range(pool):
                result = world.step(uav_actions[k], target_actions[k])
                if result.done.any():
                    episodes += int(result.done.sum())
                    world.reset_envs(result.done)
            steps += pool * batch
            elapsed = time.perf_counter() - start
            if elapsed >= min_seconds:
                break
        rows.append({"batch": batch, "env_steps_per_s": steps / elapsed, "env_steps": steps,
                     "seconds": elapsed, "mean_episode_steps": steps / max(episodes, 1)})
    return rows
