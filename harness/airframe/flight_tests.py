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

import numpy as np

from harness.airframe.design import (
    ENGINE_LAG_MIN_S,
    SPEED_CHECK_STEP,
    alpha_secant,
    feedforward_slopes,
    gains_xml,
    longitudinal_tracking,
)
from harness.airframe.model import G, measured_ay


def step_metrics(t: np.ndarray, y: np.ndarray, start: float, target: float, band: float = 0.05) -> dict:
    """Metrics of a step from ``start`` to ``target`` sampled at times ``t`` (from the step).

    ``rise_time_s``: 10-90 % of the step; ``overshoot_pct``: beyond the target, % of the step;
    ``settling_time_s``: last time outside +-``band`` of the step around the target;
    ``equivalent_lag_s``: T_eq = integral of (1 - (y - start) / (target - start)) dt, the delay a
    pure time shift would need to leave the same area (for a first-order lag, its time constant).
    """
    size = target - start
    if abs(size) < 1e-12:
        raise ValueError("a step needs target != start")
    x = (np.asarray(y, dtype=float) - start) / size  # 0 -> 1
    t = np.asarray(t, dtype=float)
    reached_10 = np.flatnonzero(x >= 0.1)
    reached_90 = np.flatnonzero(x >= 0.9)
    rise = float(t[reached_90[0]] - t[reached_10[0]]) if len(reached_90) and len(reached_10) else math.inf
    outside = np.flatnonzero(np.abs(x - 1.0) > band)
    settling = float(t[outside[-1] + 1]) if len(outside) and outside[-1] + 1 < len(t) else (
        0.0 if not len(outside) else math.inf)
    lag = float(np.sum((1.0 - x[:-1]) * np.diff(t)))
    return {"rise_time_s": rise, "overshoot_pct": float(max(0.0, (x.max() - 1.0) * 100.0)),
            "settling_time_s": settling, "equivalent_lag_s": lag}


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


def coordinated_ay(bank_deg: np.ndarray) -> np.ndarray:
    """The lateral acceleration of a coordinated level turn at each bank: g tan(bank)."""
    return G * np.tan(np.radians(bank_deg))


def reversal_bound(settings, speed: float, ay: float = 10.0, window_s: float = 4.0, home=None, root=None) -> dict:
    """The airframe's physical bound on an a_y reversal from +``ay`` to -``ay`` (m/s^2, positive right).

    The aircraft settles in the autopilot's +``ay`` turn; then the autopilot lets go, the aileron goes
    to full deflection against the bank (rudder, elevator and throttle at their trim settings) and the
    a_y a perfectly coordinated turn would have at each instant, g tan(bank), is taken as the
    response, held at -``ay`` once the bank gets there. Its ``step_metrics`` over ``window_s`` say how
    fast any autopilot could reverse on this airframe with this roll authority.
    """
    return _roll_bound(settings, speed, ay, -ay, window_s, home, root)


def step_bound(settings, speed: float, ay: float = 10.0, window_s: float = 4.0, home=None, root=None) -> dict:
    """The airframe's physical bound on a 0 -> ``ay`` step (m/s^2, positive right), as
    :func:`reversal_bound` from wings-level flight: full aileron into the turn, the response the
    coordinated turn's g tan(bank), held at ``ay`` once the bank gets there."""
    return _roll_bound(settings, speed, 0.0, ay, window_s, home, root)


def _roll_bound(settings, speed: float, before: float, after: float, window_s: float, home, root) -> dict:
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
    for name in ("throttle", "elevator", "rudder"):  # the trim path holds the surfaces where they are
        fdm[f"fcs/{name}-cmd-norm"] = fdm[f"ap/{name}-servo"]
    fdm["fcs/pitch-trim-cmd-norm"] = 0.0
    fdm["ap/engage"] = 0
    right = after > before
    fdm["fcs/aileron-cmd-norm"] = 1.0 if right else -1.0
    target_bank = math.degrees(math.atan(after / G))
    banks, reached = [], False
    for _ in range(int(window_s * rate)):
        fdm.run()
        bank = math.degrees(fdm["attitude/phi-rad"])
        reached = reached or (bank >= target_bank if right else bank <= target_bank)
        banks.append(target_bank if reached else bank)
    t = np.arange(1, len(banks) + 1) / rate
    return step_metrics(t, coordinated_ay(np.array(banks)), before, after)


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


def flown_checks(settings, loops, speeds, home=None, root=None, feedforward: dict | None = None) -> list[dict]:
    """For each loop with a command of its own and each design speed: the flown small-step response
    (the stepped flight minus its unstepped twin, both after ``CHECK_SETTLE_S`` at the trim command)
    against the linear design's, and whether they agree (rise time within 25 %, overshoot within 10
    points). ``loops`` are the design's ``LoopDesign`` objects (with their step systems).

    The speed and altitude predictions are the design's gains on the airframe's model at the step's own
    amplitude: the angle-of-attack column as the secant over the alpha excursion the step flew
    (``alpha_excursion_deg``, :func:`harness.airframe.design.alpha_secant`), the feed-forward's slopes
    from ``feedforward`` (the design's tables). The design is made on the secant over a degree, what the
    policies' turns and speed changes move alpha by; a 0.3 m/s speed step moves it by hundredths of a
    degree, where an airframe with a bend in its lift table (the c172p at 30 m/s) flies its tangent.
    """
    from harness.airframe.model import linearise, load_aircraft, trim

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
            system = design.step_system
            if name in ("speed", "altitude"):
                gains = by_key[("speed", float(speed))].gains
                fdm = load_aircraft(settings.aircraft, root=root)
                fdm["ap/engage"] = 0
                trim(fdm, speed, aircraft=settings.aircraft)
                lin, _ = alpha_secant(fdm, linearise(fdm), delta_deg=max(excursion, 1e-3))
                lag = gains.get("engine_lag_s", 0.0)
                system = longitudinal_tracking(
                    lin, gains, feedforward_slopes(feedforward, speed) if feedforward is not None else None,
                    lag if lag >= ENGINE_LAG_MIN_S else 0.0)[name]
            predicted = predicted_step(system, seconds, settings.rate_hz)
            agrees = (abs(flown["rise_time_s"] - predicted["rise_time_s"]) <= RISE_TOLERANCE * predicted["rise_time_s"]
                      and abs(flown["overshoot_pct"] - predicted["overshoot_pct"]) <= OVERSHOOT_TOLERANCE_PCT)
            rows.append({"loop": name, "speed": float(speed), "command": command, "step": size,
                         "alpha_excursion_deg": excursion, "predicted": predicted, "flown": flown,
                         "agrees": bool(agrees)})
    return rows


def lateral_figures(settings, speeds, ay: float = 10.0, home=None, root=None) -> list[dict]:
    """The figures of merit of a_y tracking per speed: the 0 -> ``ay`` step and the +``ay`` -> -``ay``
    reversal as flown, and the airframe's bounds on both (``step_bound``, ``reversal_bound``)."""
    return [{"speed": float(speed), "step": ay_step_figures(settings, speed, 0.0, ay, home=home, root=root),
             "reversal": ay_step_figures(settings, speed, ay, -ay, home=home, root=root),
             "step_bound": step_bound(settings, speed, ay, home=home, root=root),
             "reversal_bound": reversal_bound(settings, speed, ay, home=home, root=root)} for speed in speeds]


def fly_design(design: dict, command: str, settings=None) -> dict:
    """Fly the design's gains in JSBSim (a copy of the aircraft with the new gains file) and return
    the ``flown`` section of design.json: ``checks`` (small steps of each commanded loop at the
    lowest and highest design speeds, flown beside the linear prediction, ``agrees``), ``lateral``
    (the a_y figures of merit at every design speed) and ``all_agree``."""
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
    return {"rate_hz": settings.rate_hz, "checks": checks, "all_agree": all(c["agrees"] for c in checks),
            "lateral": lateral}
