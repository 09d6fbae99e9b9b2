"""The episode runner: every evaluation, cross-play, trainer evaluation and benchmark flies its
episodes through :func:`run_episodes`, and everything that watches a run is a hook on it.

A hook (:class:`EpisodeHook`) is told when episodes start (their initial state is in the world),
after each batched step (the world holds the state at the end of that step, before any finished
environment is restarted), and when an episode ends (the world still holds its final state). The
per-episode results (:class:`EpisodeSummaries`) and the run record (``harness.sinks.record.StepRecorder``)
are two such hooks.
"""

from __future__ import annotations

from typing import Any, Callable, Optional, Sequence

import numpy as np

from harness.analysis.metrics import SUCCESS_KS
from harness.policies.actors import PolicyBundle, target_policy
from harness.world.rules import CAUSES, StepResult, VecWorld
from harness.world.scenario import Scenario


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
                 hooks: Sequence[EpisodeHook] = (), first_episode: int = 0,
                 episode_ids: Optional[Sequence[int]] = None,
                 on_results: Optional[Callable[[list[dict]], None]] = None) -> list[dict]:
    """Run ``episodes`` episodes; episode j is drawn from seed ``seed + j`` (default: the scenario's).

    ``first_episode`` starts at episode ``first_episode`` instead of 0, and ``episode_ids`` (which
    then replaces ``episodes`` and ``first_episode``) flies exactly those episodes: a shard of a
    larger run, or the episodes an interrupted run still lacks. The episodes, their seeds and their
    records are those the whole run would have. ``on_results`` is called after each step with the
    results of the episodes that ended in it (the journal of a resumable run).

    Each episode runs until its capture run reaches max(K, 10), a collision, or the step limit, so
    that one episode yields success@1, @5 and @10 (the policy does not see K). Results are in episode
    order and do not depend on ``batch``. ``hooks`` watch the run (e.g. ``harness.sinks.record.StepRecorder``).

    Returns
    -------
    list of dict
        One record per episode with the keys written to ``episodes.jsonl`` (docs/outputs.md).
    """
    ids = np.asarray(episode_ids if episode_ids is not None else range(first_episode, first_episode + episodes),
                     dtype=np.int64)
    episodes = len(ids)
    if episodes < 1:
        raise ValueError("episodes must be at least 1")
    end_run = max(scenario.capture_steps, max(SUCCESS_KS))
    world = VecWorld(scenario, min(batch, episodes), backend=backend, end_run=end_run, seed=seed)
    target = target_policy(scenario, bundle)
    summaries = EpisodeSummaries()
    watchers = (summaries, *hooks)
    obs_uav, obs_target = world.reset(ids[: world.n_envs])
    reset_policy = getattr(bundle.pursuers, "reset", None)  # a stateful policy clears the rows that restart
    if reset_policy is not None:
        reset_policy(np.arange(world.n_envs))
    for hook in watchers:
        hook.on_reset(world, np.arange(world.n_envs))
    next_index = world.n_envs  # into ids: the next episode to start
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
        if len(finished):
            if on_results is not None:
                on_results([summaries.results[int(world.episode_id[env])] for env in finished])
            if progress is not None:
                progress(len(finished))
        restart = finished[: max(episodes - next_index, 0)]
        if len(restart):
            starting = ids[next_index: next_index + len(restart)]
            next_index += len(restart)
            obs_uav, obs_target = world.restart(restart, obs_uav, obs_target, starting)
            if reset_policy is not None:
                reset_policy(restart)
            for hook in watchers:
                hook.on_reset(world, restart)
    return [summaries.results[int(j)] for j in ids]
