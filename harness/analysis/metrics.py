"""Metrics over episode results and trajectories: success@k with Wilson intervals, turn-circle fits."""

from __future__ import annotations

import json
from collections import Counter
from typing import Iterable, Sequence

import numpy as np

from harness.world.rules import FAILURE_CAUSES

SUCCESS_KS = (1, 5, 10)
# The paper's success@1 / @5 / @10 per curriculum level (its evaluation CSVs count the same).
PAPER_SUCCESS = {0: (0.986, 0.970, 0.951), 1: (0.860, 0.839, 0.794), 2: (0.840, 0.821, 0.752), 3: (0.805, 0.754, 0.692)}


def run_header(scenario, policy_name: str, backend: str, seed: int) -> dict:
    """The keys every run summary starts with: what was flown, under which rules (docs/outputs.md)."""
    from harness.world.scenario import resolve_params

    params = resolve_params(scenario)
    return {"scenario": scenario.name, "preset": scenario.preset, "level": scenario.level, "policy": policy_name,
            "target": scenario.target.behaviour, "backend": backend, "seed": seed,
            "capture_steps": scenario.capture_steps, "target_kinematics": params.target_kinematics,
            "reward_forms": params.rewards.forms}


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (scipy's ``binomtest``)."""
    if n == 0:
        return 0.0, 1.0
    from scipy.stats import binomtest  # imported here: workers that only fly episodes start faster

    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def success_rate(successes: int, n: int) -> dict[str, float | int]:
    low, high = wilson_interval(successes, n)
    return {"rate": successes / n if n else 0.0, "ci_low": low, "ci_high": high, "n": int(n)}


def episode_fingerprint(episode: dict) -> str:
    """An episode's results without its index and seed: copies of one episode share it (their
    returns agree to the last digit), different episodes practically never do."""
    return json.dumps({k: v for k, v in episode.items() if k not in ("episode", "seed")}, sort_keys=True)


def distinct_episodes(episodes: Sequence[dict]) -> int:
    """How many different episodes a run flew: a scenario with a fixed initial state and no random
    element (no laser noise, no turbulence) flies copies of one."""
    return len({episode_fingerprint(e) for e in episodes})


def summarise(episodes: Sequence[dict], wall_time_s: float) -> dict:
    """The ``summary.json`` of an evaluation (keys documented in README, "Output files")."""
    n = len(episodes)
    summary: dict = {"episodes": n, "distinct_episodes": distinct_episodes(episodes)}
    for k in SUCCESS_KS:
        summary[f"success@{k}"] = success_rate(sum(bool(e[f"success@{k}"]) for e in episodes), n)
    causes = Counter(e["failure_cause"] for e in episodes if e["failure_cause"] is not None)
    summary["failure_causes"] = {cause: int(causes.get(cause, 0)) for cause in FAILURE_CAUSES}
    summary["outcome"] = {"success": sum(e["outcome"] == "success" for e in episodes),
                          "failure": sum(e["outcome"] == "failure" for e in episodes)}
    summary["mean_steps"] = float(np.mean([e["steps"] for e in episodes])) if n else 0.0
    # How hard the target ran (m/s, mean over episodes).
    summary["mean_target_speed"] = float(np.mean([e["target_mean_speed"] for e in episodes])) if n else 0.0
    summary["wall_time_s"] = float(wall_time_s)
    summary["episodes_per_s"] = float(n / wall_time_s) if wall_time_s > 0 else float("inf")
    return summary


def fit_circle(points: Iterable[Sequence[float]]) -> tuple[float, float, float]:
    """Least-squares circle through 2-D points (Kasa's algebraic fit). Returns (cx, cy, radius).

    Solves x^2 + y^2 = 2 a x + 2 b y + c in the least-squares sense; radius = sqrt(c + a^2 + b^2).
    """
    xy = np.asarray(points, dtype=float)
    if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) < 3:
        raise ValueError("fit_circle needs at least three 2-D points")
    centre = xy.mean(axis=0)  # centring keeps the normal equations well conditioned
    x, y = (xy - centre).T
    design = np.column_stack((2.0 * x, 2.0 * y, np.ones_like(x)))
    (a, b, c), *_ = np.linalg.lstsq(design, x**2 + y**2, rcond=None)
    return float(a + centre[0]), float(b + centre[1]), float(np.sqrt(c + a**2 + b**2))
