"""The episode runner: every evaluation, cross-play, trainer evaluation and benchmark flies its
episodes through :func:`run_episodes`, and everything that watches a run is a hook on it.

A hook (:class:`EpisodeHook`) is told when episodes start (their initial state is in the world),
after each batched step (the world holds the state at the end of that step, before any finished
environment is restarted), and when an episode ends (the world still holds its final state). The
per-episode results (:class:`EpisodeSummaries`) and the run record (``harness.record.StepRecorder``)
are two such hooks.
"""

from __future__ import annotations

from typing import Any, Callable, Optional, Sequence

import numpy as np

from harness.metrics import SUCCESS_KS
from harness.policy import PolicyBundle, target_policy
from harness.scenario import Scenario
from harness.world import CAUSES, StepResult, VecWorld


class EpisodeHook:
    """Watches a run; override what you need. Hooks must not change the world."""

    def on_reset(self, world: VecWorld, envs: np.ndarray) -> None:
        """Episodes started in ``envs``; the world holds their initial states."""

    def on_step(self, world: VecWorld, result: StepResult) -> None:
        """One batched step was flown; ``result.active`` marks the environments that moved."""

    def on_episode_end(self, world: VecWorld, env: int, episode: int) -> None:
        """Episode ``episode`` ended in environment ``env``; the world holds its final state."""


class EpisodeSummaries(EpisodeHook):
    """One result per episode: the objects written to ``episodes.jsonl``."""

    def __init__(self) -> None:
        self.results: dict[int, dict] = {}
        self._returns_uav: Optional[np.ndarray] = None

    def on_reset(self, world: VecWorld, envs: np.ndarray) -> None:
        if self._returns_uav is None:
            self._returns_uav = np.zeros((world.n_envs, 3))
            self._returns_target = np.zeros(world.n_envs)
            self._target_distance = np.zeros(world.n_envs)  # metres flown by the target: how hard it ran
        self._returns_uav[envs] = 0.0
        self._returns_target[envs] = 0.0
        self._target_distance[envs] = 0.0

    def on_step(self, world: VecWorld, result: StepResult) -> None:
        self._returns_uav += result.reward_uav
        self._returns_target += result.reward_target
        speed = np.linalg.norm(world.target_vel, axis=-1)
        self._target_distance += np.where(result.active, speed * world.params.dt, 0.0)

    def on_episode_end(self, world: VecWorld, env: int, episode: int) -> None:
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
        record["return_pursuers"] = [float(r) for r in self._returns_uav[env]]
        record["return_target"] = float(self._returns_target[env])
        record["target_mean_speed"] = float(self._target_distance[env] / (world.steps[env] * world.params.dt))
        self.results[episode] = record


def run_episodes(scenario: Scenario, bundle: PolicyBundle, episodes: int, seed: Optional[int] = None,
                 backend: Any = "pointmass", batch: int = 256,
                 progress: Optional[Callable[[int], None]] = None,
                 hooks: Sequence[EpisodeHook] = (), first_episode: int = 0) -> list[dict]:
    """Run ``episodes`` episodes; episode j is drawn from seed ``seed + j`` (default: the scenario's).

    ``first_episode`` starts at episode ``first_episode`` instead of 0 (a shard of a larger run: the
    episodes, their seeds and their records are those the whole run would have).

    Each episode runs until its capture run reaches max(K, 10), a collision, or the step limit, so
    that one episode yields success@1, @5 and @10 (the policy does not see K). Results are in episode
    order and do not depend on ``batch``. ``hooks`` watch the run (e.g. ``harness.record.StepRecorder``).

    Returns
    -------
    list of dict
        One record per episode with the keys written to ``episodes.jsonl`` (docs/outputs.md).
    """
    if episodes < 1:
        raise ValueError("episodes must be at least 1")
    end_run = max(scenario.capture_steps, max(SUCCESS_KS))
    world = VecWorld(scenario, min(batch, episodes), backend=backend, end_run=end_run, seed=seed)
    target = target_policy(scenario, bundle)
    summaries = EpisodeSummaries()
    watchers = (summaries, *hooks)
    obs_uav, obs_target = world.reset(first_episode + np.arange(world.n_envs))
    for hook in watchers:
        hook.on_reset(world, np.arange(world.n_envs))
    next_episode = first_episode + world.n_envs
    last_episode = first_episode + episodes
    ended = 0
    while ended < episodes:
        step = world.step(bundle.pursuers.act(obs_uav, world), target.act(obs_target, world))
        for hook in watchers:
            hook.on_step(world, step)
        obs_uav, obs_target = step.obs_uav, step.obs_target
        finished = np.flatnonzero(step.done)
        for env in finished:
            for hook in watchers:
                hook.on_episode_end(world, int(env), int(world.episode_id[env]))
        ended += len(finished)
        if progress is not None and len(finished):
            progress(len(finished))
        restart = finished[: max(last_episode - next_episode, 0)]
        if len(restart):
            ids = np.arange(next_episode, next_episode + len(restart))
            next_episode += len(restart)
            obs_uav, obs_target = world.restart(restart, obs_uav, obs_target, ids)
            for hook in watchers:
                hook.on_reset(world, restart)
    return [summaries.results[j] for j in range(first_episode, last_episode)]
