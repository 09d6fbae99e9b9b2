"""Constant-command turns: fitted radius against V^2 / a_y, per (speed, a_y) point."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from harness.dynamics.pointmass import hold_speed_ax
from harness.metrics import fit_circle
from harness.scenario import WorldParams


def pointmass_turn_sweep(params: WorldParams, speeds: Sequence[float], lateral: Sequence[float],
                         steps: int = 240, settle_steps: int = 20) -> list[dict[str, Any]]:
    """Fly every (speed, a_y) pair with constant commands through the point-mass backend.

    a_x is the constant that holds the speed through the turn (without it the saturation acts on
    |v + a dt| and the UAV speeds up). Commands beyond the limits are clipped and reported.

    Returns
    -------
    list of dict
        Keys ``speed``, ``ay``, ``radius``, ``radius_theory`` (V^2 / a_y), ``radius_error`` (relative),
        ``ax``, ``ay_flown``, ``speed_flown`` and ``saturated``.
    """
    from harness.dynamics.pointmass import PointMassFleet

    points = [(float(v), float(a)) for v in speeds for a in lateral]
    fleet = PointMassFleet(params, len(points))
    pos = np.zeros((len(points), 1, 2))
    vel = np.array([[[v, 0.0]] for v, _ in points])
    ay_cmd = np.array([min(a, params.ay_max) for _, a in points])
    ax_cmd = np.array([hold_speed_ax(v, a, params.dt) for (v, _), a in zip(points, ay_cmd)])
    saturated = [(a > params.ay_max) or (ax < -params.ax_max) or not (params.v_min <= v <= params.v_max)
                 for (v, a), ax in zip(points, ax_cmd)]
    accel = np.stack((np.clip(ax_cmd, -params.ax_max, params.ax_max), ay_cmd), axis=-1)[:, None, :]
    track = np.zeros((steps, len(points), 2))
    active = np.ones(len(points), dtype=bool)
    for k in range(steps):
        pos, vel = fleet.step(pos, vel, accel, active)
        track[k] = pos[:, 0]
    results = []
    for i, (speed, ay) in enumerate(points):
        _, _, radius = fit_circle(track[settle_steps:, i])
        flown_speed = float(np.linalg.norm(vel[i, 0]))
        theory = speed**2 / ay if ay > 0 else float("inf")
        results.append({"speed": speed, "ay": ay, "radius": radius, "radius_theory": theory,
                        "radius_error": (radius - theory) / theory, "ax": float(accel[i, 0, 0]),
                        "ay_flown": float(ay_cmd[i]), "speed_flown": flown_speed, "saturated": bool(saturated[i])})
    return results
