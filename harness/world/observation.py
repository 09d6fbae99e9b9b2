"""The observation layouts, declared once: which quantities an agent observes, in which order, how
each is normalised (the encoder the world uses) and turned back into metres and m/s (the decoder
the scripted policies use), with the bounds of the env's spaces. The policy cards record the layout
by name and size; the actors' fixed features read their inputs through it.

Pursuer (26 with 16 lasers): own position / arena, own velocity / V_max, the two teammates'
positions / arena (in index order), distance to the target / diagonal and its bearing / pi, the
lasers / L_sensor; with ``params.observation: paper+actuator`` (not the paper's) four more: the UAV's
last command (a_x, a_y) and the last step's mean acceleration, (v(t) - v(t-1)) / dt along v(t-1) and
its left normal (the run record's ax/ay_achieved), each / (ax_max, ay_max), so that an aircraft's lag
behind its commands can be seen.
Target (23): own position / arena, own velocity / V_max, its lasers / L_sensor,
the three UAVs' distances / diagonal.

Two departures from the paper's text (docs/rules.md, "Departures from the paper"): the paper lists
the target's observation as own, enemy (the UAV distances), lasers, and normalises positions by L;
here the lasers come before the distances, and positions are divided by (W, H), the same numbers on
its square arena.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

# name -> how the world normalises it: "arena" (positions, divided by (W, H)), or the physical scale
# the quantity is multiplied by the reciprocal of ("v_max", "goal" = (diagonal, pi), "laser_range",
# "diagonal"), and the bounds of the normalised value in the env's spaces. Positions may stray
# slightly past the arena before a wall collision ends the episode, so their bounds are loose.
FIELDS: dict[str, tuple[str, tuple[float, float]]] = {
    "own_position": ("arena", (-0.5, 1.5)),
    "own_velocity": ("v_max", (-1.0, 1.0)),
    "teammate_positions": ("arena", (-0.5, 1.5)),
    "goal_distance_bearing": ("goal", (-1.0, 1.5)),
    "lasers": ("laser_range", (0.0, 1.0)),
    "uav_distances": ("diagonal", (0.0, 1.5)),
    # paper+actuator: (a_x, a_y) / (ax_max, ay_max); the achieved acceleration of an aircraft can exceed
    # its command's limits for a moment (a JSBSim reversal's overshoot)
    "last_command": ("accel", (-1.0, 1.0)),
    "achieved_acceleration": ("accel", (-2.0, 2.0)),
}
OBSERVATIONS = ("paper", "paper+actuator")  # the layouts params.observation names


@dataclass(frozen=True)
class ObservationLayout:
    """An ordered list of (field, size); :meth:`encode` and :meth:`decode` apply the fields' scales.

    Build it with :meth:`pursuer` or :meth:`target` (``laser_count`` beams).
    """

    fields: tuple[tuple[str, int], ...]

    @classmethod
    def pursuer(cls, laser_count: int, observation: str = "paper") -> "ObservationLayout":
        if observation not in OBSERVATIONS:
            raise ValueError(f"unknown observation {observation!r}; available: {', '.join(OBSERVATIONS)}")
        actuator = (("last_command", 2), ("achieved_acceleration", 2)) if observation == "paper+actuator" else ()
        return cls((("own_position", 2), ("own_velocity", 2), ("teammate_positions", 4),
                    ("goal_distance_bearing", 2), ("lasers", laser_count), *actuator))

    @classmethod
    def target(cls, laser_count: int) -> "ObservationLayout":
        return cls((("own_position", 2), ("own_velocity", 2), ("lasers", laser_count), ("uav_distances", 3)))

    @property
    def size(self) -> int:
        return sum(size for _, size in self.fields)

    @property
    def slices(self) -> dict[str, slice]:
        out, start = {}, 0
        for name, size in self.fields:
            out[name] = slice(start, start + size)
            start += size
        return out

    def as_list(self) -> list[tuple[str, int]]:
        return list(self.fields)

    def scale(self, name: str, params: Any) -> np.ndarray:
        """The physical value of a normalised 1 for each column of field ``name`` (m, m/s, rad)."""
        kind, _ = FIELDS[name]
        size = dict(self.fields)[name]
        if kind == "arena":
            return np.tile(np.array([params.arena_width, params.arena_height]), size // 2)
        if kind == "goal":
            return np.array([params.diagonal, np.pi])
        if kind == "accel":
            return np.array([params.ax_max, params.ay_max])
        return np.full(size, float(getattr(params, kind)))

    def encode(self, params: Any, **parts: np.ndarray) -> np.ndarray:
        """The observation from its fields in physical units (each (..., size)), float32.

        Positions are divided by the arena's size; every other field is multiplied by the reciprocal
        of its scale (the world's arithmetic, so that observations are bitwise what they were).
        """
        if set(parts) != {name for name, _ in self.fields}:
            raise ValueError(f"observation fields {sorted(parts)} != the layout's {[n for n, _ in self.fields]}")
        columns = []
        for name, _ in self.fields:
            scale = self.scale(name, params)
            columns.append(parts[name] / scale if FIELDS[name][0] == "arena" else parts[name] * (1.0 / scale))
        return np.concatenate(columns, axis=-1).astype(np.float32)

    def decode(self, obs: Any, params: Any) -> dict[str, np.ndarray]:
        """Each field of ``obs`` (..., size) back in physical units (float64)."""
        obs = np.asarray(obs, dtype=float)
        return {name: obs[..., piece] * self.scale(name, params) for name, piece in self.slices.items()}

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the normalised observation, float32: the env's Box."""
        low = np.concatenate([np.full(size, FIELDS[name][1][0]) for name, size in self.fields]).astype(np.float32)
        high = np.concatenate([np.full(size, FIELDS[name][1][1]) for name, size in self.fields]).astype(np.float32)
        return low, high


def pursuer_layout(params: Any) -> ObservationLayout:
    return ObservationLayout.pursuer(params.laser_count, getattr(params, "observation", "paper"))


def target_layout(params: Any) -> ObservationLayout:
    return ObservationLayout.target(params.laser_count)
