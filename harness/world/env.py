"""PettingZoo ``ParallelEnv`` over one environment of the batched world."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from harness.world.rules import CAUSES, N_UAVS, VecWorld, observation_bounds
from harness.world.scenario import AGENT_NAMES, TARGET_NAME, UAV_NAMES, Scenario, load_scenario


class EncirclementEnv(ParallelEnv):
    """Three fixed-wing pursuers (``uav_0..2``) and a multirotor ``target`` in the paper's arena.

    Actions are in [-1, 1]^2: (a_x, a_y) / (a_x_max, a_y_max) for a UAV (trajectory frame), a world-frame
    acceleration / a_tar_max for the target. All agents finish together: ``terminations`` on success or
    collision, ``truncations`` on the step limit. ``infos[agent]["cause"]`` names what ended the episode.
    """

    metadata = {"name": "fixed_wing_encirclement_v0", "render_modes": []}

    def __init__(self, scenario: Scenario, backend: Any = "pointmass", seed: Optional[int] = None):
        self.scenario = scenario
        self.world = VecWorld(scenario, 1, backend=backend, seed=seed)
        self.params = self.world.params
        self.possible_agents = list(AGENT_NAMES)
        self.agents: list[str] = []
        self._episode = 0
        bounds = observation_bounds(self.params)
        self._observation_spaces = {name: spaces.Box(low, high, dtype=np.float32)
                                    for name, (low, high) in bounds.items()}
        self._action_spaces = {name: spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32) for name in AGENT_NAMES}

    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._action_spaces[agent]

    def _observations(self, obs_uav: np.ndarray, obs_target: np.ndarray) -> dict[str, np.ndarray]:
        obs = {name: obs_uav[0, i] for i, name in enumerate(UAV_NAMES)}
        obs[TARGET_NAME] = obs_target[0]
        # Keep every observation inside its declared space even when a vehicle strays past the arena.
        return {name: np.clip(value, self._observation_spaces[name].low, self._observation_spaces[name].high)
                for name, value in obs.items()}

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        """Start an episode. ``seed`` re-bases the episode sequence: episode 0 of that seed."""
        if seed is not None:
            self.world.seed = int(seed)
            self._episode = 0
        obs_uav, obs_target = self.world.reset_envs(np.ones(1, dtype=bool), [self._episode])
        self._episode += 1
        self.agents = list(self.possible_agents)
        info = {"episode": int(self.world.episode_id[0])}
        return self._observations(obs_uav, obs_target), {name: dict(info) for name in self.agents}

    def step(self, actions: dict[str, np.ndarray]):
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        uav = np.zeros((1, N_UAVS, 2))
        for i, name in enumerate(UAV_NAMES):
            if name in actions:
                uav[0, i] = actions[name]
        target = np.asarray(actions.get(TARGET_NAME, np.zeros(2)), dtype=float).reshape(1, 2)
        result = self.world.step(uav, target)
        obs = self._observations(result.obs_uav, result.obs_target)
        rewards = {name: float(result.reward_uav[0, i]) for i, name in enumerate(UAV_NAMES)}
        rewards[TARGET_NAME] = float(result.reward_target[0])
        done = bool(result.done[0])
        cause = CAUSES[int(result.cause[0])]
        truncated = bool(result.truncated[0])
        terminations = {name: bool(result.terminated[0]) for name in self.agents}
        truncations = {name: truncated for name in self.agents}
        info = {"capture": bool(result.capture[0]), "capture_run": int(result.capture_run[0]),
                "cause": cause if done else None, "success": bool(self.world.success[0])}
        infos = {name: dict(info) for name in self.agents}
        if done:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """Global state: UAV positions and velocities, then the target's (m, m/s)."""
        w = self.world
        return np.concatenate((w.uav_pos[0].ravel(), w.uav_vel[0].ravel(), w.target_pos[0], w.target_vel[0]))

    def close(self) -> None:
        pass


def make_env(scenario: Union[str, Path, Scenario, dict], backend: Any = "pointmass",
             seed: Optional[int] = None) -> EncirclementEnv:
    """A PettingZoo ParallelEnv for ``scenario`` (a YAML path, a shipped name, or a Scenario).

    Parameters
    ----------
    scenario : str, Path, Scenario or dict
    backend : {"pointmass", "jsbsim"} or a dynamics backend object
    seed : int, optional
        Base seed; defaults to the scenario's ``seed``.
    """
    return EncirclementEnv(load_scenario(scenario), backend=backend, seed=seed)
