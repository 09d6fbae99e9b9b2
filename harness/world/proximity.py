"""The world's one proximity rule: what counts as a collision with a wall, an obstacle or another
vehicle (within r_safe). The world applies it at every step; the scenario check applies it to an
explicit start, so that a start the check accepts is one the world does not end at its first step."""

from __future__ import annotations

from typing import Any

import numpy as np


def near_walls_or_obstacles(pos: np.ndarray, obstacles: np.ndarray, params: Any
                            ) -> tuple[np.ndarray, np.ndarray]:
    """Which points lie within r_safe of a wall, and which within r_safe of an obstacle surface.

    ``pos`` (N, A, 2) for A vehicles per environment, ``obstacles`` (N, M, 3); returns two (N, A) bool
    arrays. The one proximity rule of the world: UAV collisions and the target's refused moves.
    """
    r_safe = params.safe_radius
    hit_wall = ((pos[..., 0] < r_safe) | (pos[..., 0] > params.arena_width - r_safe)
                | (pos[..., 1] < r_safe) | (pos[..., 1] > params.arena_height - r_safe))
    if obstacles.shape[1] == 0:
        return hit_wall, np.zeros_like(hit_wall)
    return hit_wall, (obstacle_gaps(pos, obstacles) < r_safe).any(axis=2)


def obstacle_gaps(pos: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Each point's distance to each obstacle's surface (negative inside): ``pos`` (N, A, 2), ``obstacles``
    (N, M, 3) as (x, y, radius); returns (N, A, M)."""
    return np.sqrt(((pos[:, :, None, :] - obstacles[:, None, :, :2]) ** 2).sum(-1)) - obstacles[:, None, :, 2]


def pairs_within(pos: np.ndarray, radius: float) -> np.ndarray:
    """Which pairs of the A vehicles of each environment are closer than ``radius``: (N, A, A) bool,
    False on the diagonal. ``pos`` (N, A, 2)."""
    delta = pos[:, :, None, :] - pos[:, None, :, :]
    pair = np.sqrt((delta ** 2).sum(-1)) + np.eye(pos.shape[1]) * 1e9
    return pair < radius


def start_collisions(pos: np.ndarray, names: list[str], obstacles: np.ndarray, params: Any) -> list[str]:
    """The collisions of one start (``pos`` (A, 2) for the vehicles ``names``, ``obstacles`` (M, 3)),
    by the world's rule: one message per collision, naming the vehicle and what it is within r_safe of
    (a wall, ``obstacles.k``, or another vehicle), walls and obstacles first, then pairs."""
    r_safe = params.safe_radius
    hit_wall, hit_obstacle = near_walls_or_obstacles(pos[None], obstacles[None], params)
    close = pairs_within(pos[None], r_safe)[0]
    found = []
    for i, name in enumerate(names):
        x, y = pos[i]
        if hit_wall[0, i]:
            wall = min(x, params.arena_width - x, y, params.arena_height - y)
            found.append(f"initial_state.{name}: starts {wall:g} m from a wall, inside r_safe ({r_safe:g} m)")
        if hit_obstacle[0, i]:
            gaps = np.hypot(x - obstacles[:, 0], y - obstacles[:, 1]) - obstacles[:, 2]
            k = int(np.argmax(gaps < r_safe))
            found.append(f"initial_state.{name}: starts {gaps[k]:g} m from the surface of obstacles.{k}, "
                         f"inside r_safe ({r_safe:g} m)")
    for i, a in enumerate(names):
        for j in range(i + 1, len(names)):
            if close[i, j]:
                gap = float(np.hypot(*(pos[j] - pos[i])))
                found.append(f"initial_state.{names[j]}: starts {gap:g} m from {a}, inside r_safe ({r_safe:g} m)")
    return found
