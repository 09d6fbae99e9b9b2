"""The autopilot as flown: step responses measured in JSBSim, in the terms the design predicts.

Each test starts one aircraft trimmed in level flight (through ``FlyingAircraft``, exactly as the
JSBSim backend flies it), steps one command and samples the response every frame. The design
(``harness.airframe.design``) predicts the same responses on its linear model; comparing the two
is how a design is known to be the one that flies.

The lateral acceleration measured is the ground track's (``harness.airframe.model.measured_ay``: the
horizontal inertial acceleration perpendicular to the ground velocity, positive to the right), the
quantity the point mass's a_y means, computed every frame from the state (the autopilot's own
measurement, ``ap/ay-mps2``, is the same quantity but updates at the a_y integral's half rate).
"""

from __future__ import annotations

import math
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from harness.airframe.design import (
    ENGINE_LAG_MIN_S,
    SPEED_CHECK_STEP,
    alpha_secant,
    feedforward_slopes,
    gains_xml,
    longitudinal_tracking,
)
from harness.airframe.model import coordinated_ay, coordinated_bank_deg, measured_ay


def step_metrics(t: np.ndarray, y: np.ndarray, start: float, target: float, band: float = 0.05) -> dict:
    """Metrics of a step from ``start`` to ``target`` sampled at times ``t`` (from the step).

    ``rise_time_s``: 10-90 % of the step; ``overshoot_pct``: beyond the target, % of the step;
    ``settling_time_s``: the end of the last excursion outside +-``band`` of the step around the target
    (python-control's ``step_info`` on the normalised response, the definition the linear designs'
    figures use too: ``harness.airframe.design.step_figures``); ``equivalent_lag_s``: T_eq = integral
    of (1 - (y - start) / (target - start)) dt, the delay a pure time shift would need to leave the
    same area (for a first-order lag, its time constant). A response that never reaches 90 % has an
    infinite rise and settling time.
    """
    import control

    size = target - start
    if abs(size) < 1e-12:
        raise ValueError("a step needs target != start")
    x = (np.asarray(y, dtype=float) - start) / size  # 0 -> 1
    t = np.asarray(t, dtype=float)
    lag = float(np.sum((1.0 - x[:-1]) * np.diff(t)))
    overshoot = float(max(0.0, (x.max() - 1.0) * 100.0))
    if not (x >= 0.9).any():
        return {"rise_time_s": math.inf, "overshoot_pct": overshoot, "settling_time_s": math.inf,
                "equivalent_lag_s": lag}
    info = control.step_info(x, T=t, yfinal=1.0, SettlingTimeThreshold=band)
    settled = np.abs(x - 1.0) <= band
    settling = float(info["SettlingTime"]) if settled[-1] else math.inf  # still outside at the end: never
    return {"rise_time_s": float(info["RiseTime"]), "overshoot_pct": overshoot, "settling_time_s": settling,
            "equivalent_lag_s": lag}


@dataclass
class StepTrace:
    """A flown step: time from the step (s), and per frame the trajectory's a_y (m/s^2, positive
    right), sideslip and bank (deg), airspeed (m/s), altitude (m), angle of attack (deg)."""

    t: np.ndarray
    ay: np.ndarray
    sideslip_deg: np.ndarray
    bank_deg: np.ndarray
    airspeed: np.ndarray
    altitude: np.ndarray
    alpha_deg: np.ndarray


def fly_step(settings, speed: float, command: str, before: float, after: float, duration_s: float = 6.0,
             settle_s: float = 8.0, home=None, root=None) -> StepTrace:
    """Fly one command step through the backend's aircraft and autopilot.

    ``command`` is ``ay`` (lateral acceleration, m/s^2, positive right, the speed held), ``speed``
    (airspeed reference, m/s) or ``altitude`` (m above the trim altitude). The aircraft trims level at
    ``speed``, flies ``settle_s`` at ``before``, then ``duration_s`` at ``after``. ``root``: the
    aircraft folder's parent (default: the project's ``aircraft/``).
    """
    from harness.dynamics.jsbsim_fleet import FlyingAircraft
    from harness.world.geodetic import ArenaFrame
    from harness.world.scenario import HomePosition

    frame = ArenaFrame.from_home(home if home is not None else HomePosition())
    craft = FlyingAircraft(settings, frame, root=root)
    craft.start(0.0, 0.0, 90.0, float(speed))
    fdm = craft.fdm
    craft.v_min = craft.v_max = float(speed)  # hold the speed: the step tests one loop at a time
    rate = settings.rate_hz

    def apply(value: float, seconds: float) -> None:
        if command == "ay":
            craft.command(0.0, -value, seconds)  # arena a_y is positive left
        else:
            craft.command(0.0, 0.0, seconds)
            if command == "speed":
                fdm["ap/speed-cmd-mps"] = speed + value
                fdm["ap/speed-rate-cmd-mps2"] = 0.0
            elif command == "altitude":
                fdm["ap/altitude-cmd-m"] = frame.altitude_m + value
            else:
                raise ValueError(f"unknown command {command!r}: ay, speed or altitude")

    if settle_s > 0:
        apply(before, settle_s)
        for _ in range(int(round(settle_s * rate))):
            fdm.run()
    apply(after, duration_s)
    frames = int(round(duration_s * rate))
    rows = np.zeros((frames, 6))
    for k in range(frames):
        fdm.run()
        state = craft.read()
        rows[k] = (measured_ay(fdm), state["sideslip_deg"], state["bank_deg"], state["airspeed"], state["altitude"],
                   fdm["aero/alpha-deg"])
    t = np.arange(1, frames + 1) / rate
    return StepTrace(t, *rows.T)


def ay_step_figures(settings, speed: float, before: float, after: float, duration_s: float = 6.0,
                    home=None, root=None) -> dict:
    """The lateral-acceleration figures of merit of one flown a_y step: ``step_metrics`` of the
    trajectory's a_y plus the largest |sideslip| during the step."""
    trace = fly_step(settings, speed, "ay", before, after, duration_s, settle_s=8.0 if before else 0.0, home=home,
                     root=root)
    figures = step_metrics(trace.t, trace.ay, before, after)
    figures["max_sideslip_deg"] = float(np.abs(trace.sideslip_deg).max())
    return figures




def reversal_bound(settings, speed: float, ay: float = 10.0, window_s: float = 4.0, home=None, root=None) -> dict:
    """The airframe's bound on an a_y reversal from +``ay`` to -``ay`` (m/s^2, positive right): the
    fastest coordinated roll its aileron allows (:func:`time_optimal_roll`), from the autopilot's
    +``ay`` turn. Its ``step_metrics`` over ``window_s`` say how fast any autopilot could reverse."""
    return time_optimal_roll(settings, speed, ay, -ay, window_s, home, root)[0]


def step_bound(settings, speed: float, ay: float = 10.0, window_s: float = 4.0, home=None, root=None) -> dict:
    """The airframe's bound on a 0 -> ``ay`` step (m/s^2, positive right), as :func:`reversal_bound`
    from wings-level flight."""
    return time_optimal_roll(settings, speed, 0.0, ay, window_s, home, root)[0]


def _bank_after_full_aileron(settings, speed: float, before: float, after: float, switch_frame: int,
                             window_s: float, home, root) -> tuple[np.ndarray, np.ndarray, Optional[int]]:
    """Fly the aircraft at ``before`` (the autopilot's turn, or 1 s level), then full aileron toward
    ``after`` for ``switch_frame`` frames and full aileron against it until the bank stops: every law
    but the roll's engaged (the rudder coordinating, the elevator holding the height), the a_y command
    ``after``. Returns the time from the first full-aileron frame, the lift's bank (deg, the velocity
    bank of ``FlyingAircraft.read``), one sample a frame over ``window_s``, and the frame at which the
    bank stopped (None if it did not within the window); after it the roll law flies again, and what
    it does is none of the bound's."""
    from harness.dynamics.jsbsim_fleet import FlyingAircraft
    from harness.world.geodetic import ArenaFrame
    from harness.world.scenario import HomePosition

    frame = ArenaFrame.from_home(home if home is not None else HomePosition())
    craft = FlyingAircraft(settings, frame, root=root)
    craft.start(0.0, 0.0, 90.0, float(speed))
    craft.v_min = craft.v_max = float(speed)
    fdm, rate = craft.fdm, settings.rate_hz
    craft.command(0.0, -before, 8.0)  # the arena's a_y is positive left
    for _ in range(int((8.0 if before else 1.0) * rate)):
        fdm.run()
    craft.command(0.0, -after, window_s)
    sign = 1.0 if after > before else -1.0
    banks, stop = [], None
    for k in range(int(round(window_s * rate))):
        braking = k >= switch_frame
        fdm["ap/aileron-test-bias"] = 0.0 if stop is not None else (-100.0 if braking else 100.0) * sign
        fdm.run()
        banks.append(craft.read()["bank_deg"])
        if braking and stop is None and len(banks) > 1 and (banks[-1] - banks[-2]) * sign <= 0.0:
            stop = k  # the bank has stopped: the roll law takes over
    return np.arange(1, len(banks) + 1) / rate, np.array(banks), stop


def time_optimal_roll(settings, speed: float, before: float, after: float, window_s: float = 4.0, home=None,
                      root=None) -> tuple[dict, dict]:
    """The fastest coordinated roll from the a_y ``before`` to ``after`` (m/s^2) the airframe's aileron
    allows, and the a_y figures of merit it would give.

    Bang-bang with one switch, the time-optimal control of a rate- and acceleration-limited roll:
    full aileron toward the new bank, then full aileron against it from the earliest switch frame
    (found by bisection over whole frames) at which the bank still reaches atan(after / g) before it
    stops; the servo, the roll mode and the airframe's yaw are flown by JSBSim, the rudder and elevator
    by the autopilot's own laws (coordinated: with the rudder held at its trim, the adverse sideslip's
    dihedral effect slowed the aerosonde-uav's roll by 20-30 %, and a coordinating autopilot beat
    that "bound"). The response is the a_y of a level coordinated turn at the lift's bank, g tan(bank),
    up to the frame the bank reaches the target and held at ``after`` from then on: the path's own
    a_y also waits for the lift, which this bound does not. A bank that cannot reach the target in
    ``window_s`` (beyond the airframe's authority) is bounded by full aileron throughout.
    Returns the ``step_metrics`` of that response over ``window_s`` and
    ``{"switch_s", "stop_bank_deg"}`` (the bank where the roll stopped, at or just past the target).
    """
    target = coordinated_bank_deg(after)
    sign = 1.0 if after > before else -1.0
    frames = int(round(window_s * settings.rate_hz))

    def fly(switch: int):
        t, banks, stop = _bank_after_full_aileron(settings, speed, before, after, switch, window_s, home, root)
        flown = banks[: (stop if stop is not None else len(banks) - 1) + 1]
        return bool((flown * sign >= target * sign).any()), t, banks, stop

    low, high = 0, frames  # reaches(high): full aileron all the way, if anything reaches
    reached, t, banks, stop = fly(high)
    if reached:
        while high - low > 1:
            mid = (low + high) // 2
            if fly(mid)[0]:
                high = mid
            else:
                low = mid
        reached, t, banks, stop = fly(high)
    held = banks.copy()
    hits = np.flatnonzero(banks * sign >= target * sign)
    if reached and len(hits):
        held[hits[0]:] = target
    figures = step_metrics(t, coordinated_ay(held), before, after)
    return figures, {"switch_s": float(high / settings.rate_hz),
                     "stop_bank_deg": float(banks[stop]) if stop is not None else float(banks[-1])}


def roll_authority(settings, speed: float, window_s: float = 1.5, bank_limit_deg: float = 75.0, home=None,
                   root=None) -> dict:
    """The airframe's coordinated roll authority at ``speed``, from a full-aileron roll out of level
    flight (the rudder and elevator laws engaged, as :func:`time_optimal_roll` flies it): the peak rate
    of the lift's bank before it first passes ``bank_limit_deg`` (``roll_rate_deg_s``), the time it
    takes to reach 63 % of it (``time_constant_s``, the servo's and the roll mode's lag together) and
    the roll acceleration that reaches the peak rate in that time (``roll_accel_deg_s2`` = rate / time
    constant): what an ideal aircraft of this airframe rolls with (``harness.dynamics.ideal``)."""
    frames = int(round(window_s * settings.rate_hz))
    t, banks, _ = _bank_after_full_aileron(settings, speed, 0.0, 10.0, frames, window_s, home, root)
    beyond = np.flatnonzero(banks > bank_limit_deg)
    end = int(beyond[0]) if len(beyond) else len(banks)  # before the roll goes on past the limit (and wraps)
    rate = np.gradient(banks[:end], t[:end])
    peak = float(rate.max())
    tau = float(t[np.argmax(rate >= 0.63 * peak)])
    return {"speed": float(speed), "roll_rate_deg_s": peak, "time_constant_s": tau, "roll_accel_deg_s2": peak / tau}


# Small steps compared with the design's linear prediction: (loop, command, size, seconds). Small
# enough that no limit clips (at 32 m/s a 1 m/s speed step already saturates the throttle).
CHECKS = (("lateral_accel", "ay", 0.5, 8.0), ("speed", "speed", SPEED_CHECK_STEP, 30.0),
          ("altitude", "altitude", 1.0, 30.0))
# Each check flies CHECK_SETTLE_S at the trim command first, then twice from there: once with the step
# and once without; the step response is the difference. Engaging the autopilot on a trim that its
# feed-forward tables do not reproduce exactly starts a transient of its own (on a J3Cub at 20 m/s a
# lightly damped speed/height oscillation, larger than a 0.3 m/s step); the unstepped twin
# carries the same transient, so the difference is the small-signal response the design predicts.
CHECK_SETTLE_S = 10.0
RISE_TOLERANCE = 0.25  # relative
OVERSHOOT_TOLERANCE_PCT = 10.0  # points


def predicted_step(system, seconds: float, rate_hz: int) -> dict:
    """``step_metrics`` of a linear design's unit-step response, sampled as the flight is."""
    import control

    t = np.arange(1, int(round(seconds * rate_hz)) + 1) / rate_hz
    y = np.squeeze(control.step_response(system, np.concatenate(([0.0], t))).outputs)[1:]
    return step_metrics(t, y, 0.0, 1.0)


def _longitudinal_prediction(settings, speed: float, name: str, gains: dict, feedforward, root,
                             excursion_deg: Optional[float]):
    """The speed or altitude command response (``name``) of the design's ``gains`` on the airframe's model
    at ``speed``, the angle-of-attack column the secant over +-``excursion_deg`` (None: the design's
    own secant, ``ALPHA_SECANT_DEG``)."""
    from harness.airframe.model import linearise, load_aircraft, trim

    fdm = load_aircraft(settings.aircraft, root=root)
    fdm["ap/engage"] = 0
    trim(fdm, speed, aircraft=settings.aircraft)
    lin = linearise(fdm)
    lin, _ = alpha_secant(fdm, lin) if excursion_deg is None else alpha_secant(fdm, lin,
                                                                               delta_deg=max(excursion_deg, 1e-3))
    lag = gains.get("engine_lag_s", 0.0)
    return longitudinal_tracking(lin, gains, feedforward_slopes(feedforward, speed) if feedforward is not None
                                 else None, lag if lag >= ENGINE_LAG_MIN_S else 0.0)[name]


def _alpha_excursion_deg(system, seconds: float, size: float) -> float:
    """The largest |alpha| (deg) of a longitudinal tracking system's step of ``size`` (its state 1 is alpha)."""
    import control

    alpha = control.ss(system.A, system.B, np.eye(system.A.shape[0])[[1]], [[0.0]])
    t = np.linspace(0.0, seconds, 3001)
    return float(np.degrees(np.abs(np.squeeze(control.step_response(alpha, t).outputs)).max()) * abs(size))


def flown_checks(settings, loops, speeds, home=None, root=None, feedforward: dict | None = None) -> list[dict]:
    """For each loop with a command of its own and each design speed: the flown small-step response
    (the stepped flight minus its unstepped twin, both after ``CHECK_SETTLE_S`` at the trim command)
    against the linear design's prediction, and whether they agree (rise time within 25 %, overshoot
    within 10 points). ``loops`` are the design's ``LoopDesign`` objects (with their step systems).

    The predictions are a priori: nothing of the flight they judge enters them. For the lateral loop it
    is the design's own step system; for speed and altitude, the design's gains on the airframe's model
    with the angle-of-attack column the secant over the alpha excursion that model itself predicts for
    the step (``predicted_alpha_excursion_deg``; :func:`harness.airframe.design.alpha_secant`; the
    design is made on the secant over a degree, what the policies' turns and speed changes move alpha
    by, while a 0.3 m/s speed step moves it by hundredths of a degree, where an airframe with a bend in
    its lift table flies its tangent), the feed-forward's slopes from ``feedforward`` (the design's
    tables). Beside each, as a diagnosis only, ``corrected``: the same prediction at the alpha
    excursion the flight showed (``alpha_excursion_deg``).
    """
    by_key = {(loop.loop, loop.speed): loop for loop in loops}
    rows = []
    for speed in speeds:
        for name, command, size, seconds in CHECKS:
            design = by_key[(name, float(speed))]
            trace = fly_step(settings, speed, command, 0.0, size, seconds, settle_s=CHECK_SETTLE_S, home=home,
                             root=root)
            twin = fly_step(settings, speed, command, 0.0, 0.0, seconds, settle_s=CHECK_SETTLE_S, home=home, root=root)
            measured = {"ay": trace.ay - twin.ay, "speed": trace.airspeed - twin.airspeed,
                        "altitude": trace.altitude - twin.altitude}
            excursion = float(np.max(np.abs(trace.alpha_deg - twin.alpha_deg)))
            flown = step_metrics(trace.t, measured[command], 0.0, size)
            row = {"loop": name, "speed": float(speed), "command": command, "step": size,
                   "alpha_excursion_deg": excursion}
            if name in ("speed", "altitude"):
                gains = by_key[("speed", float(speed))].gains
                model = _longitudinal_prediction(settings, speed, name, gains, feedforward, root, None)
                expected = _alpha_excursion_deg(model, seconds, size)
                system = _longitudinal_prediction(settings, speed, name, gains, feedforward, root, expected)
                corrected = _longitudinal_prediction(settings, speed, name, gains, feedforward, root, excursion)
                row["predicted_alpha_excursion_deg"] = expected
                row["corrected"] = predicted_step(corrected, seconds, settings.rate_hz)
            else:
                system = design.step_system
            predicted = predicted_step(system, seconds, settings.rate_hz)
            agrees = (abs(flown["rise_time_s"] - predicted["rise_time_s"]) <= RISE_TOLERANCE * predicted["rise_time_s"]
                      and abs(flown["overshoot_pct"] - predicted["overshoot_pct"]) <= OVERSHOOT_TOLERANCE_PCT)
            rows.append({**row, "predicted": predicted, "flown": flown, "agrees": bool(agrees)})
    return rows


def lateral_figures(settings, speeds, ay: float = 10.0, home=None, root=None) -> list[dict]:
    """The figures of merit of a_y tracking per speed: the 0 -> ``ay`` step and the +``ay`` -> -``ay``
    reversal as flown, the airframe's bounds on both (``step_bound``, ``reversal_bound``: the
    time-optimal coordinated roll), and each flown T_eq over its bound's (``step_ratio``,
    ``reversal_ratio``)."""
    rows = []
    for speed in speeds:
        row = {"speed": float(speed), "step": ay_step_figures(settings, speed, 0.0, ay, home=home, root=root),
               "reversal": ay_step_figures(settings, speed, ay, -ay, home=home, root=root),
               "step_bound": step_bound(settings, speed, ay, home=home, root=root),
               "reversal_bound": reversal_bound(settings, speed, ay, home=home, root=root)}
        for name in ("step", "reversal"):
            row[f"{name}_ratio"] = row[name]["equivalent_lag_s"] / row[f"{name}_bound"]["equivalent_lag_s"]
        rows.append(row)
    return rows


def fly_design(design: dict, command: str, settings=None) -> dict:
    """Fly the design's gains in JSBSim (a copy of the aircraft with the new gains file) and return
    the ``flown`` section of design.json: ``checks`` (small steps of each commanded loop at the
    lowest and highest design speeds, flown beside the linear prediction, ``agrees``), ``lateral``
    (the a_y figures of merit at every design speed), ``roll_authority`` (per design speed, the
    coordinated full-aileron roll: ``roll_authority``; ``aircraft prepare`` copies it into
    airframe.json) and ``all_agree``."""
    from harness.airframe.folder import aircraft_folder
    from harness.world.scenario import JSBSimSettings

    aircraft = design["aircraft"]
    settings = settings or JSBSimSettings(aircraft=aircraft)
    source = aircraft_folder(aircraft)
    with tempfile.TemporaryDirectory(prefix="harness-fly-") as tmp:
        shutil.copytree(source, Path(tmp) / source.name)
        (Path(tmp) / source.name / "Systems" / "autopilot-gains.xml").write_text(gains_xml(design, command))
        speeds = design["speeds"]
        checks = flown_checks(settings, design["loops"], (speeds[0], speeds[-1]), root=Path(tmp),
                              feedforward=design["feedforward"])
        lateral = lateral_figures(settings, speeds, root=Path(tmp))
        authority = [roll_authority(settings, speed, root=Path(tmp)) for speed in speeds]
    return {"rate_hz": settings.rate_hz, "checks": checks, "all_agree": all(c["agrees"] for c in checks),
            "lateral": lateral, "roll_authority": authority}
