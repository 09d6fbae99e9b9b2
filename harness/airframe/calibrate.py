"""Calibrate the reduced-order backend on JSBSim: ``harness calibrate --aircraft NAME``.

For each airspeed of the design grid the aircraft and its autopilot fly steps of lateral
acceleration (0 -> 5, 0 -> 10 and +10 -> -10 m/s^2) and of airspeed (+-2 m/s) through the same
``FlyingAircraft`` the JSBSim backend uses (``harness.airframe.flight_tests``). A second-order
response with a dead time (natural frequency, damping, delay: the lowest order that shows the
overshoot the flights have) is fitted to each channel by least squares on the frame-by-frame
traces, normalised per step. The tables go to ``aircraft/<name>/design/reduced-order.json``, which
``backend="reduced"`` (``harness.dynamics.reduced``) reads.

``prediction_errors`` measures the model where it matters, on recorded policy episodes (a JSBSim
run record): the position error after one decision step and after 2 s, each prediction started
from the recorded state with the commands the aircraft were given, beside the paper's point mass.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from harness.dynamics.reduced import MODEL_FILE, SCHEMA, ReducedOrderFleet, ReducedOrderModel

CAL_SPEEDS = (20.0, 24.0, 28.0, 32.0)
AY_STEPS = ((0.0, 5.0), (0.0, 10.0), (10.0, -10.0))
SPEED_STEPS = (2.0, -2.0)


def second_order_response(t: np.ndarray, omega: float, zeta: float, delay: float, h: float) -> np.ndarray:
    """Unit-step response of w^2 / (s^2 + 2 z w s + w^2) e^(-d s), integrated as the backend does
    (semi-implicit Euler at step ``h``), sampled at ``t``."""
    n = int(np.ceil(t[-1] / h)) + 1
    y, rate, out = 0.0, 0.0, np.empty(n)
    for k in range(n):
        u = min(max((k * h + h - delay) / h, 0.0), 1.0)  # the step arrives within a substep: smooth in the delay
        rate += (omega ** 2 * (u - y) - 2.0 * zeta * omega * rate) * h
        y += rate * h
        out[k] = y
    return np.interp(t, np.arange(1, n + 1) * h, out)


def fit_second_order(traces: Sequence[tuple[np.ndarray, np.ndarray]], h: float) -> dict:
    """Least-squares (omega, zeta, delay) for normalised step traces [(t, x)] (x: 0 -> 1)."""
    from scipy.optimize import least_squares

    def residuals(theta):
        omega, zeta, delay = theta
        return np.concatenate([second_order_response(t, omega, zeta, delay, h) - x for t, x in traces])

    best = None
    for omega0 in (3.0, 6.0, 12.0):
        for zeta0 in (0.5, 0.9):
            fit = least_squares(residuals, x0=(omega0, zeta0, 0.05), bounds=((0.2, 0.05, 0.0), (60.0, 3.0, 0.5)))
            if best is None or fit.cost < best.cost:
                best = fit
    omega, zeta, delay = (float(v) for v in best.x)
    rms = float(np.sqrt(np.mean(best.fun ** 2)))
    return {"omega": omega, "zeta": zeta, "delay_s": delay, "rms": rms}


def calibrate(aircraft: str = "aerosonde-uav", speeds: Sequence[float] = CAL_SPEEDS, settings=None) -> dict:
    """Fly the calibration steps at each speed and fit both channels; the reduced-order.json content."""
    from harness.airframe.flight_tests import fly_step
    from harness.world.scenario import JSBSimSettings

    settings = settings or JSBSimSettings(aircraft=aircraft)
    h = 0.5 / 20  # the backend's integration step (harness.dynamics.reduced.SUBSTEPS)
    model = {"speeds": [float(v) for v in speeds], "ay": {}, "speed": {}}
    fits = []
    for speed in speeds:
        ay_traces = []
        for before, after in AY_STEPS:
            trace = fly_step(settings, speed, "ay", before, after, duration_s=5.0, settle_s=8.0 if before else 0.0)
            ay_traces.append((trace.t, (trace.ay - before) / (after - before)))
        speed_traces = []
        for step in SPEED_STEPS:
            trace = fly_step(settings, speed, "speed", 0.0, step, duration_s=10.0, settle_s=0.0)
            speed_traces.append((trace.t, (trace.airspeed - speed) / step))
        ay_fit, speed_fit = fit_second_order(ay_traces, h), fit_second_order(speed_traces, h)
        fits.append({"speed": float(speed), "ay_rms": ay_fit["rms"], "speed_rms": speed_fit["rms"]})
        for channel, fit in (("ay", ay_fit), ("speed", speed_fit)):
            for key in ("omega", "zeta", "delay_s"):
                model[channel].setdefault(key, []).append(fit[key])
    return {"schema": SCHEMA, "aircraft": aircraft, "rate_hz": settings.rate_hz,
            "method": "second-order response with dead time per channel, least squares on normalised JSBSim "
                      "steps (a_y 0->5, 0->10, 10->-10 m/s^2; airspeed +-2 m/s) at each speed",
            "model": model, "fit": fits}


def write_model(data: dict, aircraft: str) -> Path:
    from harness.atomic import write_json
    from harness.paths import data_dir

    path = data_dir("aircraft") / aircraft / "design" / MODEL_FILE
    write_json(path, data)
    return path


def prediction_errors(record_path: Path, model: ReducedOrderModel, params, horizon_steps: int = 4) -> dict:
    """Position error (m) of the reduced model and of the point mass against a recorded JSBSim run.

    For every UAV and step of the record, each model starts from the recorded position and velocity
    (the reduced model with the lateral-acceleration and speed states of a run along the recorded
    commands) and flies the recorded commands: the error after one step and after ``horizon_steps``
    (2 s). Returns median and 90th percentile of each.
    """
    from harness.dynamics.pointmass import pointmass_step
    from harness.sinks.record import read_record

    table, _ = read_record(record_path)
    frame = table.to_pandas()
    frame = frame[frame["vehicle"] != "target"].sort_values(["episode", "vehicle", "step"])
    out: dict[str, dict] = {"reduced": {}, "pointmass": {}}
    errors: dict[str, dict[int, list]] = {name: {1: [], horizon_steps: []} for name in ("reduced", "pointmass")}
    for _, track in frame.groupby(["episode", "vehicle"], observed=True):
        pos = track[["x", "y"]].to_numpy()
        vel = track[["vx", "vy"]].to_numpy()
        cmd = track[["ax_cmd", "ay_cmd"]].to_numpy()[1:]  # the command flown into each step
        n = len(pos) - 1
        if n < 1:
            continue
        # Reduced model states along the recorded commands, re-anchored to the recorded state each step.
        fleet = ReducedOrderFleet(params, n, model, n_uavs=1)
        fleet.reset(np.arange(n), pos[:n, None], vel[:n, None])
        anchor = ReducedOrderFleet(params, 1, model, n_uavs=1)
        anchor.reset(np.arange(1), pos[:1, None], vel[:1, None])
        states = []
        for k in range(n):
            states.append((anchor.ay[0, 0], anchor.ay_rate[0, 0], anchor.speed_rate[0, 0], anchor.prev_ay_cmd[0, 0],
                           anchor.ref[0, 0], anchor.prev_ref_rate[0, 0]))
            anchor.step(pos[k][None, None], vel[k][None, None], cmd[k][None, None], np.ones(1, dtype=bool))
        for name, values in zip(("ay", "ay_rate", "speed_rate", "prev_ay_cmd", "ref", "prev_ref_rate"),
                                np.array(states).T):
            getattr(fleet, name)[:, 0] = values
        p_red, v_red = pos[:n, None].copy(), vel[:n, None].copy()
        p_pm, v_pm = pos[:n, None].copy(), vel[:n, None].copy()
        for j in range(1, horizon_steps + 1):
            live = np.arange(n) + j <= n
            idx = np.minimum(np.arange(n) + j - 1, n - 1)
            step_cmd = cmd[idx][:, None]
            p_red, v_red = fleet.step(p_red, v_red, step_cmd, live)
            p_pm, v_pm = pointmass_step(p_pm, v_pm, step_cmd, params)
            if j in (1, horizon_steps):
                truth = pos[np.minimum(np.arange(n) + j, n)]
                errors["reduced"][j] += list(np.hypot(*(p_red[live, 0] - truth[live]).T))
                errors["pointmass"][j] += list(np.hypot(*(p_pm[live, 0] - truth[live]).T))
    for name in out:
        for j, label in ((1, "one_step"), (horizon_steps, f"{horizon_steps * params.dt:g}_s")):
            values = np.array(errors[name][j])
            out[name][label] = {"median_m": float(np.median(values)), "p90_m": float(np.percentile(values, 90)),
                                "n": int(len(values))}
    return out
