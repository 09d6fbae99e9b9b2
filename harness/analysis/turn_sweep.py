"""Constant-command turns: fitted radius against V^2 / a_y, per (speed, a_y) point."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from harness.airframe.model import coordinated_bank_deg, measured_ay
from harness.analysis.metrics import fit_circle
from harness.dynamics.pointmass import hold_speed_ax
from harness.world.scenario import WorldParams


def pointmass_turn_sweep(params: WorldParams, speeds: Sequence[float], lateral: Sequence[float],
                         steps: int = 240, settle_steps: int = 20, fleet=None) -> list[dict[str, Any]]:
    """Fly every (speed, a_y) pair with constant commands through the point-mass backend (or
    ``fleet(n)``, a function building another 2-D backend for n points: the reduced-order one).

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
    fleet = PointMassFleet(params, len(points)) if fleet is None else fleet(len(points))
    pos = np.zeros((len(points), 1, 2))
    vel = np.array([[[v, 0.0]] for v, _ in points])
    fleet.reset(np.arange(len(points)), pos, vel)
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


def jsbsim_turn_sweep(settings, speeds: Sequence[float], lateral: Sequence[float], hold_s: float = 60.0,
                      fit_s: float = 20.0, step_s: float = 10.0, home=None) -> list[dict[str, Any]]:
    """Fly every (speed, a_y) pair through one JSBSim aircraft and its autopilot.

    Each point starts trimmed in level flight at ``speed`` and holds a_y with the airspeed reference
    pinned at ``speed`` (the point mass would speed up in a turn with a_x = 0; the sweep asks for a
    steady turn at the given speed). After ``hold_s`` seconds the last ``fit_s`` seconds are fitted
    with a circle and averaged. The first ``step_s`` seconds give the a_y step response of the ground
    track's lateral acceleration (the autopilot's feedback, the point mass's a_y):
    ``harness.airframe.flight_tests.step_metrics`` and the largest sideslip.

    Returns
    -------
    list of dict
        Keys ``speed``, ``ay``, ``radius``, ``radius_theory`` (V^2 / a_y), ``radius_error`` (relative),
        ``bank_deg`` (bank of the lift vector about the velocity), ``bank_theory_deg`` (atan(a_y / g)),
        ``roll_deg`` (Euler roll), ``load_factor`` (|specific force| / g), ``load_factor_theory``
        (1 / cos(bank_deg)), ``sideslip_deg``, ``altitude_error_m`` (largest |h - h_c| over the fit
        window), ``speed_flown``, ``alpha_deg``, ``stall_margin_deg``, ``rise_time_s``,
        ``overshoot_pct``, ``settling_time_s``, ``equivalent_lag_s`` (T_eq) and ``max_sideslip_deg``
        of the a_y step, ``saturated`` (autopilot limits that clipped during the fit window).
    """
    import math

    from harness.airframe.flight_tests import step_metrics
    from harness.dynamics.jsbsim_fleet import FlyingAircraft
    from harness.world.geodetic import ArenaFrame
    from harness.world.scenario import HomePosition

    frame = ArenaFrame.from_home(home if home is not None else HomePosition())
    craft = FlyingAircraft(settings, frame)
    rate = settings.rate_hz
    results = []
    for speed in speeds:
        for ay in lateral:
            craft.start(0.0, 0.0, 90.0, float(speed))
            craft.v_min = craft.v_max = float(speed)  # hold the speed through the turn
            frames = int(round(hold_s * rate))
            fit_from = frames - int(round(fit_s * rate))
            step_frames = int(round(step_s * rate))
            track, ay_trace, beta_trace, samples, saturated = [], [], [], [], set()
            craft.command(0.0, float(ay), hold_s)
            for k in range(frames):
                craft.advance(1)
                if k < step_frames:
                    ay_trace.append(abs(measured_ay(craft.fdm)))  # the ground track's a_y, every frame
                    beta_trace.append(abs(craft.fdm["aero/beta-deg"]))
                if k >= fit_from:
                    state = craft.read()
                    track.append((state["x"], state["y"]))
                    samples.append(state)
                    saturated.update(state["saturated"])
            _, _, radius = fit_circle(np.array(track))
            mean = {key: float(np.mean([s[key] for s in samples]))
                    for key in ("bank_deg", "roll_deg", "load_factor", "sideslip_deg", "airspeed", "alpha_deg")}
            altitude_error = max(abs(s["altitude"] - frame.altitude_m) for s in samples)
            theory = speed**2 / ay
            step = step_metrics(np.arange(1, len(ay_trace) + 1) / rate, np.array(ay_trace), 0.0, abs(ay))
            bank = abs(mean["bank_deg"])
            results.append({
                "speed": float(speed), "ay": float(ay), "radius": float(radius), "radius_theory": theory,
                "radius_error": (radius - theory) / theory, "bank_deg": bank,
                "bank_theory_deg": coordinated_bank_deg(ay), "roll_deg": abs(mean["roll_deg"]),
                "load_factor": mean["load_factor"], "load_factor_theory": 1.0 / math.cos(math.radians(bank)),
                "sideslip_deg": mean["sideslip_deg"], "altitude_error_m": float(altitude_error),
                "speed_flown": mean["airspeed"], "alpha_deg": mean["alpha_deg"],
                "stall_margin_deg": craft.stall_alpha_deg - mean["alpha_deg"], **step,
                "max_sideslip_deg": float(max(beta_trace)),
                "saturated": sorted(saturated)})
    return results
