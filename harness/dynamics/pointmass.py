"""The paper's fixed-wing point mass: trajectory-frame acceleration with speed saturation.

v(t+1) = sat[V_min, V_max](v(t) + (a_x t_hat + a_y n_hat) dt)   (eq. 7: magnitude saturated, direction kept)
p(t+1) = p(t) + v(t+1) dt                                          (eq. 8)

t_hat is the unit velocity, n_hat = t_hat rotated +90 deg: a positive a_y turns left (counter-clockwise;
the paper's section 2.1 turns right, a departure listed in docs/rules.md).
"""

from __future__ import annotations

import numpy as np

from harness.world.scenario import WorldParams


def trajectory_frame(vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangent and left normal of velocities ``vel`` (..., 2)."""
    speed = np.sqrt(vel[..., 0] ** 2 + vel[..., 1] ** 2)
    tangent = vel / np.maximum(speed, 1e-12)[..., None]
    normal = np.stack((-tangent[..., 1], tangent[..., 0]), axis=-1)
    return tangent, normal


def hold_speed_ax(speed, ay, dt: float):
    """The a_x that keeps |v + (a_x t + a_y n) dt| = v in the point-mass update (works on arrays)."""
    return (np.sqrt(np.maximum(np.square(speed) - np.square(np.multiply(ay, dt)), 0.0)) - speed) / dt


def next_speed(speed, ax, ay, dt: float, v_min: float, v_max: float):
    """The speed after one step of the point-mass update: sat[V_min, V_max](|v + (a_x t + a_y n) dt|)
    (floats or arrays).

    The JSBSim fleet and the reduced-order backend ramp their airspeed reference to this value, so
    every backend flies the same rule.
    """
    value = np.clip(np.hypot(np.add(speed, np.multiply(ax, dt)), np.multiply(ay, dt)), v_min, v_max)
    return float(value) if np.ndim(value) == 0 else value


def pointmass_step(pos: np.ndarray, vel: np.ndarray, accel: np.ndarray, params: WorldParams,
                   dt: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Advance point masses by one step.

    Parameters
    ----------
    pos, vel : ndarray, shape (..., 2)
        Arena-frame position (m) and velocity (m/s).
    accel : ndarray, shape (..., 2)
        (a_x, a_y) in m/s^2 in the trajectory frame, already limited by the caller.
    params : WorldParams
        Supplies V_min, V_max and dt.

    Returns
    -------
    pos, vel : ndarray
        The new position and velocity (new arrays).
    """
    dt = params.dt if dt is None else dt
    tangent, normal = trajectory_frame(vel)
    new_vel = vel + (accel[..., 0:1] * tangent + accel[..., 1:2] * normal) * dt
    speed = np.sqrt(new_vel[..., 0] ** 2 + new_vel[..., 1] ** 2)
    scale = np.clip(speed, params.v_min, params.v_max) / np.maximum(speed, 1e-12)
    new_vel = new_vel * scale[..., None]
    return pos + new_vel * dt, new_vel


class PointMassFleet:
    """Fixed-wing dynamics backend: the paper's point mass, stateless beyond position and velocity."""

    name = "pointmass"

    def __init__(self, params: WorldParams, n_envs: int):
        self.params = params
        self.n_envs = n_envs
        self.upset = np.zeros((n_envs, 3), dtype=bool)  # a point mass never departs
        self.upset_reason = np.full((n_envs, 3), "", dtype=object)

    def reset(self, env_index: np.ndarray, pos: np.ndarray, vel: np.ndarray, seeds=None) -> None:
        """Nothing to do: the point mass holds no state of its own."""

    def step(self, pos: np.ndarray, vel: np.ndarray, accel: np.ndarray,
             active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return pointmass_step(pos, vel, accel, self.params)

    def telemetry(self) -> dict[str, np.ndarray]:
        """No attitude, altitude or airspeed: the point mass is 2-D."""
        return {}
