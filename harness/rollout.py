"""Episode loop: run many episodes of one scenario through the batched world with one policy bundle."""

from __future__ import annotations

from typing import Any, Callable, Optional

import numpy as np

from harness.metrics import SUCCESS_KS
from harness.policy import PolicyBundle, target_policy
from harness.scenario import Scenario
from harness.world import CAUSES, VecWorld


def run_episodes(scenario: Scenario, bundle: PolicyBundle, episodes: int, seed: Optional[int] = None,
                 backend: Any = "pointmass", batch: int = 256,
                 progress: Optional[Callable[[int], None]] = None) -> list[dict]:
    """Run ``episodes`` episodes; episode j is drawn from seed ``seed + j`` (default: the scenario's).

    Each episode runs until its capture run reaches max(K, 10), a collision, or the step limit, so
    that one episode yields success@1, @5 and @10 (the policy does not see K). Results are in episode
    order and do not depend on ``batch``.

    Returns
    -------
    list of dict
        One record per episode with the keys written to ``episodes.jsonl`` (README, "Output files").
    """
    if episodes < 1:
        raise ValueError("episodes must be at least 1")
    end_run = max(scenario.capture_steps, max(SUCCESS_KS))
    world = VecWorld(scenario, min(batch, episodes), backend=backend, end_run=end_run, seed=seed)
    target = target_policy(scenario, bundle)
    obs_uav, obs_target = world.reset(np.arange(world.n_envs))
    next_episode = world.n_envs
    returns_uav = np.zeros((world.n_envs, 3))
    returns_target = np.zeros(world.n_envs)
    target_distance = np.zeros(world.n_envs)  # metres flown by the target: how hard it ran
    results: dict[int, dict] = {}
    while len(results) < episodes:
        uav_action = bundle.pursuers.act(obs_uav, world)
        target_action = target.act(obs_target, world)
        step = world.step(uav_action, target_action)
        returns_uav += step.reward_uav
        returns_target += step.reward_target
        target_distance += np.linalg.norm(world.target_vel, axis=-1) * world.params.dt
        obs_uav, obs_target = step.obs_uav, step.obs_target
        finished = np.flatnonzero(step.done)
        for env in finished:
            episode = int(world.episode_id[env])
            results[episode] = _episode_record(world, env, episode, returns_uav[env], returns_target[env],
                                               target_distance[env])
        if progress is not None and len(finished):
            progress(len(finished))
        restart = finished[: max(episodes - next_episode, 0)]
        if len(restart):
            ids = np.arange(next_episode, next_episode + len(restart))
            next_episode += len(restart)
            obs_uav, obs_target = world.restart(restart, obs_uav, obs_target, ids)
            returns_uav[restart] = 0.0
            returns_target[restart] = 0.0
            target_distance[restart] = 0.0
    return [results[j] for j in range(episodes)]


def _episode_record(world: VecWorld, env: int, episode: int, return_uav: np.ndarray, return_target: float,
                    target_distance: float) -> dict:
    success = bool(world.success[env])
    end_cause = CAUSES[int(world.cause[env])]
    record = {
        "episode": episode,
        "seed": world.episode_seed(episode),
        "outcome": "success" if success else "failure",
        "failure_cause": None if success else end_cause,
        "end_cause": end_cause,
        "steps": int(world.steps[env]),
        "longest_capture_run": int(world.best_run[env]),
    }
    for k in SUCCESS_KS:
        record[f"success@{k}"] = bool(world.best_run[env] >= k)
    record["return_pursuers"] = [float(r) for r in return_uav]
    record["return_target"] = float(return_target)
    record["target_mean_speed"] = float(target_distance / (world.steps[env] * world.params.dt))
    return record
