"""Autopilot loop design with python-control, from JSBSim's own linearisation.

Method (and why): successive loop closure (Beard & McLain, ch. 6), the structure ArduPilot and PX4
fly, with each law shaped for the large, fast commands a policy gives: the roll law (PD, its zero near
the roll mode and its rate gain raised by bisection to the margins, keeping a reserve of phase for
the aileron-rudder interconnect) saturates the aileron toward a new bank and brakes as late as the
servo allows; the rudder law tracks the coordinated yaw rate (LQR on the lateral model with the roll
loop closed and a sideslip integrator) with an interconnect chosen on the linear model; the a_y
integral corrects the bank feed-forward against a reference model; the speed and altitude share one
LQR servo. Gains are scheduled on airspeed; each loop is checked on the full linearised lateral or
longitudinal model with the servo lag and one sample of delay, by ``margins`` below (a SISO frequency
response on a dense grid) with the loop broken at its actuator input (the roll and rudder laws each
with the other closed); a design that misses GM >= 6 dB or PM >= 45 deg is redone with a lower gain
or a higher command cost.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import control
import numpy as np

from harness.airframe.model import FT, G, Linearisation, TrimError, linearise

SERVO_TAU = 0.05  # s, first-order servo lag
SAMPLE_DELAY = 1.0 / 60.0  # s, one control sample at 60 Hz
# The a_y integral updates every AY_INTEGRAL_FRAMES frames (its channel's execrate in
# Systems/autopilot.xml, tested): held between updates, it lags by half its period on average.
AY_INTEGRAL_FRAMES = 2
AY_INTEGRAL_HOLD_DELAY = AY_INTEGRAL_FRAMES * SAMPLE_DELAY / 2.0  # s
MIN_GAIN_MARGIN_DB = 6.0
MIN_PHASE_MARGIN_DEG = 45.0

LATERAL_STATES = ("Beta", "Phi", "P", "R")


@dataclass
class LoopDesign:
    loop: str
    speed: float
    gains: dict
    gain_margin_db: float
    phase_margin_deg: float
    bandwidth_rad_s: float
    rise_time_s: float
    overshoot_pct: float
    # The loop broken at its actuator (for Bode plots) and the command response (for step plots).
    loop_system: object = field(default=None, repr=False, compare=False)
    step_system: object = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        return {"loop": self.loop, "speed": self.speed, "gain_margin_db": self.gain_margin_db,
                "phase_margin_deg": self.phase_margin_deg, "bandwidth_rad_s": self.bandwidth_rad_s,
                "rise_time_s": self.rise_time_s, "overshoot_pct": self.overshoot_pct, "gains": self.gains}


def actuator(tau: float = SERVO_TAU, delay: float = SAMPLE_DELAY) -> control.TransferFunction:
    """Servo lag times a second-order Pade approximation of the sample delay."""
    num, den = control.pade(delay, 2)
    return control.tf([1.0], [tau, 1.0]) * control.tf(num, den)


def lateral_model(lin: Linearisation) -> control.StateSpace:
    """States beta, phi, p, r (rad, rad/s); inputs aileron, rudder (normalised); outputs the states."""
    idx = [lin.x_names.index(n) for n in LATERAL_STATES]
    inputs = [lin.u_names.index("DaCmd"), lin.u_names.index("DrCmd")]
    return control.ss(lin.A[np.ix_(idx, idx)], lin.B[np.ix_(idx, inputs)], np.eye(4), np.zeros((4, 2)))


def roll_mode(lin: Linearisation) -> tuple[float, float]:
    """The roll's dominant model p' = -a1 p + a2 da from the lateral model: (a1 in 1/s, a2 in rad/s^2
    per unit aileron). a2 / a1 is the steady roll rate of full aileron, 1 / a1 the roll mode's lag."""
    model = lateral_model(lin)
    i_p = LATERAL_STATES.index("P")
    return float(-model.A[i_p, i_p]), float(model.B[i_p, 0])


ROLL_ZERO_MULTIPLES = (1.0, 1.25, 1.5, 1.75, 2.0, 2.5)  # the law's zero kp / kd, in units of 1 / roll_stop_lag
# Phase the roll law keeps above MIN_PHASE_MARGIN_DEG with the rudder held: the aileron-rudder
# interconnect takes phase from the roll loop, and the sideslip design may use this much. Flown on
# aerosonde-uav (0 -> 10 m/s^2 step and reversal, 20-32 m/s): with no reserve the margins allowed
# k_da 0.15-0.25, the full-aileron roll slipped 3-4 deg, the alpha it cost delayed the a_y (step 1.14-1.30x
# its bound, 16-31 % overshoot); with 10 deg, k_da 0.5-0.75, 1.3-2.2 deg, 1.03-1.06x, 8-11 %.
ROLL_PM_RESERVE_DEG = 10.0


def roll_stop_lag(lin: Linearisation) -> float:
    """The lag (s) a roll at full rate is stopped with: the servo's, the roll mode's (1 / a1) and one
    sample. Full aileron reversed at (kd / kp) p from the target brakes a roll over about this time."""
    a1, _ = roll_mode(lin)
    return SERVO_TAU + 1.0 / a1 + SAMPLE_DELAY


def _roll_loop(plant: control.StateSpace, kp: float, kd: float) -> control.StateSpace:
    i_phi, i_p = LATERAL_STATES.index("Phi"), LATERAL_STATES.index("P")
    gain = np.zeros((1, 4))
    gain[0, i_phi], gain[0, i_p] = kp, kd
    return control.series(plant, control.ss([], [], [], gain))


def _meets(loop, w=None, reserve_deg: float = 0.0) -> bool:
    gm_db, pm, _ = margins(loop, w)
    return gm_db >= MIN_GAIN_MARGIN_DB and pm >= MIN_PHASE_MARGIN_DEG + reserve_deg


COARSE_W = np.logspace(-2, 3, 4000)  # rad/s: the gain searches' grid (each result re-checked on margins' own)


def design_roll(lin: Linearisation, speed: float, zero_multiples=ROLL_ZERO_MULTIPLES,
                reserve_deg: float = ROLL_PM_RESERVE_DEG) -> LoopDesign:
    """PD roll-attitude law da = kp (phi_c - phi) - kd p with its zero kp / kd near the roll mode.

    A large bank change saturates the aileron toward the target until phi_c - phi = (1 + kd p) / kp,
    then brakes: a time-optimal roll (bang-bang with one switch, Workman's proximate time-optimal
    servomechanism in its linear form) switches where the servo, the roll mode and a sample stop
    the roll (``roll_stop_lag``), so the zero z = kp / kd is tried at ``zero_multiples`` of
    1 / roll_stop_lag. At each the rate gain kd is raised by bisection until the loop, broken at the
    aileron command on the full lateral model (rudder held) with the servo lag and one sample of
    delay, just meets GM >= 6 dB and PM >= 45 + ``reserve_deg`` deg (``ROLL_PM_RESERVE_DEG``: the phase
    the aileron-rudder interconnect will take); the pair with the largest kp is kept: the
    narrowest band in which the aileron leaves saturation, hence the latest braking the margins allow.
    (The previous law, kd from pole placement at 12 rad/s and zeta 0.8 and kd = 0 wherever the roll
    damping exceeded it, braked from 14-35 deg before the target, a time constant of 0.11-0.2 s.)
    """
    model = lateral_model(lin)
    i_phi = LATERAL_STATES.index("Phi")
    plant = control.ss(model.A, model.B[:, [0]], model.C, model.D[:, [0]]) * actuator()
    stop = roll_stop_lag(lin)
    best = None
    for multiple in zero_multiples:
        z = multiple / stop
        low, high = 0.0, 0.05
        while _meets(_roll_loop(plant, z * high, high), COARSE_W, reserve_deg) and high < 100.0:
            low, high = high, high * 2.0
        for _ in range(30):
            mid = 0.5 * (low + high)
            low, high = (mid, high) if _meets(_roll_loop(plant, z * mid, mid), COARSE_W, reserve_deg) else (low, mid)
        kd = low
        for _ in range(100):  # the full grid's verdict (the coarse one's bisection is within a few per cent)
            if kd <= 0 or _meets(_roll_loop(plant, z * kd, kd), None, reserve_deg):
                break
            kd *= 0.98
        else:
            kd = 0.0
        if kd > 0 and (best is None or z * kd > best[0]):
            best = (z * kd, kd, multiple)
    if best is None:
        raise RuntimeError(f"no roll law meets the margins at {speed} m/s")
    kp, kd, multiple = best
    loop = _roll_loop(plant, kp, kd)
    gm_db, pm, _ = margins(loop)
    feedback_gain = np.zeros((1, 4))
    feedback_gain[0, i_phi], feedback_gain[0, LATERAL_STATES.index("P")] = kp, kd
    closed = control.feedback(plant, control.ss([], [], [], feedback_gain))  # phi_c enters scaled by kp
    phi_response = control.ss2tf(closed)[i_phi, 0] * kp
    rise, overshoot = step_figures(phi_response, 4.0)
    return LoopDesign("roll", speed, {"kp": float(kp), "kd": float(kd), "zero_rad_s": float(kp / kd),
                                      "stop_lag_s": float(stop), "zero_multiple": float(multiple)},
                      gm_db, pm, float(control.bandwidth(phi_response)), rise, overshoot, loop, phi_response)


def coordinated_yaw_rate_row(lin: Linearisation, speed: float) -> np.ndarray:
    """The linearised yaw rate of a coordinated roll and turn over (beta, phi, p, r): p tan(alpha) +
    (g / V) phi cos(theta) / cos(alpha), autopilot.xml's ap/r-coordinated-rad_sec at level trim
    (theta = alpha)."""
    row = np.zeros(4)
    row[LATERAL_STATES.index("P")] = np.tan(lin.alpha_rad)
    row[LATERAL_STATES.index("Phi")] = G / speed
    return row


def rudder_feedback(lin: Linearisation, speed: float, roll_gains: dict, yaw_gains: dict) -> np.ndarray:
    """The rudder law as a state feedback dr = -K x over (beta, phi, p, r, int(beta)) with phi_c = 0:
    k_beta beta + k_int int(beta) + k_r (r - r_coordinated) + k_da da_c, da_c = -(kp phi + kd p)."""
    k = np.zeros(5)
    k[0] = yaw_gains["k_beta"]
    k[4] = yaw_gains["k_int"]
    k[3] = yaw_gains["k_r"]
    k[:4] -= yaw_gains["k_r"] * coordinated_yaw_rate_row(lin, speed)
    k[LATERAL_STATES.index("Phi")] -= yaw_gains["k_da"] * roll_gains["kp"]
    k[LATERAL_STATES.index("P")] -= yaw_gains["k_da"] * roll_gains["kd"]
    return k


def lateral_with_actuators(lin: Linearisation) -> tuple[np.ndarray, np.ndarray, int]:
    """The lateral model (beta, phi, p, r) with the integral of beta appended and an actuator (servo lag
    and delay) on each of aileron and rudder, open: (A, the actuators' feed matrix, the state count
    before the actuators)."""
    model = lateral_model(lin)
    a_aug = np.zeros((5, 5))
    a_aug[:4, :4] = model.A
    a_aug[4, 0] = 1.0
    b_aug = np.vstack((model.B, np.zeros((1, 2))))
    return _with_actuators(a_aug, b_aug)


def lateral_laws(lin: Linearisation, speed: float, roll_gains: dict, yaw_gains: dict):
    """The lateral model (beta, phi, p, r, int(beta)) with both actuators appended and the roll and
    rudder laws closed: (A, B from phi_c, the actuator feed matrix, the plant's state count). phi_c
    enters the aileron command as kp phi_c, and the rudder through the interconnect as k_da kp phi_c."""
    a, feed, n = lateral_with_actuators(lin)
    aileron = np.zeros(a.shape[0])
    aileron[LATERAL_STATES.index("Phi")] = -roll_gains["kp"]
    aileron[LATERAL_STATES.index("P")] = -roll_gains["kd"]
    rudder = np.zeros(a.shape[0])
    rudder[:5] = -rudder_feedback(lin, speed, roll_gains, yaw_gains)
    closed = a + feed[:, [0]] @ aileron[None, :] + feed[:, [1]] @ rudder[None, :]
    b = feed[:, [0]] * roll_gains["kp"] - feed[:, [1]] * yaw_gains["k_da"] * roll_gains["kp"]
    return closed, b, feed, n


def sideslip_response(lin: Linearisation, speed: float, roll_gains: dict, yaw_gains: dict,
                      bank_rad: float = 1.0) -> float:
    """Peak |beta| (rad) of a full-aileron roll on the linear lateral model, the rudder law closed and
    fed the same aileron through the interconnect, until the bank reaches ``bank_rad``: the sideslip
    of a large bank change, which a roll law saturates the aileron for."""
    a, feed, n = lateral_with_actuators(lin)
    k = rudder_feedback(lin, speed, roll_gains, {**yaw_gains, "k_da": 0.0})
    rudder = np.zeros(a.shape[0])
    rudder[:5] = -k
    closed = a + feed[:, [1]] @ rudder[None, :]
    b = feed[:, [0]] - feed[:, [1]] * yaw_gains["k_da"]
    c = np.zeros((2, closed.shape[0]))
    c[0, 0], c[1, LATERAL_STATES.index("Phi")] = 1.0, 1.0
    t = np.linspace(0.0, 2.0, 2001)
    beta, phi = np.squeeze(control.step_response(control.ss(closed, b, c, np.zeros((2, 1))), t).outputs)
    inside = np.abs(phi) <= bank_rad
    return float(np.abs(beta[inside]).max())


ARI_GRID = np.round(np.arange(0.0, 2.0 + 1e-9, 0.05), 2)  # the interconnect gains tried


def design_sideslip(lin: Linearisation, speed: float, roll: LoopDesign, beta_deg: float = 2.0,
                    integral_deg_s: float = 2.0, rate_deg_s: float = 10.0, rudder: float = 0.5,
                    max_tries: int = 30) -> LoopDesign:
    """Rudder law dr = -(k_beta beta + k_int int(beta) + k_r (r - r_coordinated) + k_da da_c).

    r_coordinated = p tan(alpha) + (g / V) sin(phi) cos(theta) / cos(alpha) is the yaw rate that rolls
    the aircraft about its velocity and turns it at the bank's rate: the rate terms track it instead
    of damping r (a yaw damper on r resists every turn, and the roll slips). k_beta, k_int and k_r
    come from LQR (python-control ``lqr``) on the lateral model with the roll loop closed, an integrator
    of beta appended and the yaw rate weighed as its departure from r_coordinated; Bryson's rule for
    the weights (``beta_deg`` of sideslip, ``integral_deg_s`` of its integral, ``rate_deg_s`` of yaw
    rate, ``rudder`` of rudder cost the same). The LQR's own phi and p gains are replaced by the
    structure above, which the flight code computes in full (nonlinear) form. k_da, the
    aileron-rudder interconnect (Stevens & Lewis), feeds the aileron command to the rudder against
    the aileron's and the roll rate's yaw: the value on ``ARI_GRID`` with the smallest peak sideslip
    of a full-aileron roll on the linear model (``sideslip_response``). Over the rudder costs and
    ``ARI_GRID`` the pair with the smallest such sideslip is kept among those that meet GM >= 6 dB
    and PM >= 45 deg both with the loop broken at the rudder command and with the roll law broken at
    the aileron command, the other law closed (servos and delay included): the interconnect couples
    the two loops and takes phase from both.
    (Flown on aerosonde-uav, the 0 -> 10 m/s^2 step and its reversal: the previous law, an LQR yaw
    damper with p and phi terms, slipped 3.3-7.4 and 4.3-10.6 deg; the coordinated yaw rate and the
    interconnect hold it within about 1.5.)
    """
    model = lateral_model(lin)
    i_beta, i_phi, i_p, i_r = (LATERAL_STATES.index(n) for n in LATERAL_STATES)
    roll_gain = np.zeros((1, 4))
    roll_gain[0, i_phi], roll_gain[0, i_p] = roll.gains["kp"], roll.gains["kd"]
    a = model.A - model.B[:, [0]] @ roll_gain  # aileron closes the roll loop
    a_aug = np.zeros((5, 5))
    a_aug[:4, :4] = a
    a_aug[4, i_beta] = 1.0
    b_aug = np.vstack((model.B[:, [1]], [[0.0]]))
    weights = np.zeros(5)
    weights[i_beta] = 1.0 / np.radians(beta_deg) ** 2
    weights[4] = 1.0 / np.radians(integral_deg_s) ** 2
    coordinated = np.zeros(5)
    coordinated[i_r] = 1.0
    coordinated[:4] -= coordinated_yaw_rate_row(lin, speed)
    q = np.diag(weights) + np.outer(coordinated, coordinated) / np.radians(rate_deg_s) ** 2
    plant = control.ss(a_aug, b_aug, np.eye(5), np.zeros((5, 1))) * actuator()
    rudder_cost = 1.0 / rudder**2
    best = None  # (peak sideslip, rudder cost, gains)
    for _ in range(max_tries):
        gain = np.asarray(control.lqr(a_aug, b_aug, q, np.array([[rudder_cost]]))[0])
        base = {"k_beta": float(gain[0, i_beta]), "k_int": float(gain[0, 4]), "k_r": float(gain[0, i_r])}
        for k_da in ARI_GRID:
            gains = {**base, "k_da": float(k_da)}
            feedback = rudder_feedback(lin, speed, roll.gains, gains)[None, :]
            loop = control.series(plant, control.ss([], [], [], feedback))
            if not _meets(loop, COARSE_W):
                break  # the interconnect only takes margin away: larger k_da miss too
            if min(aileron_margins(lin, speed, roll, gains, COARSE_W)[i] - bound for i, bound in
                   enumerate((MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG))) < 0.0:
                break
            peak = sideslip_response(lin, speed, roll.gains, gains)
            if best is None or peak < best[0] - 1e-12:
                best = (peak, gains)
        rudder_cost *= 1.4
    if best is None:
        raise RuntimeError(f"no rudder law meets the margins at {speed} m/s")
    gains = best[1]
    loop = control.series(plant, control.ss([], [], [], rudder_feedback(lin, speed, roll.gains, gains)[None, :]))
    gm_db, pm, _ = margins(loop)
    # the full grid's verdict on both loops (the search read the coarse grid): step the interconnect down
    # until both hold
    while gains["k_da"] > 0.0 and not (
            gm_db >= MIN_GAIN_MARGIN_DB and pm >= MIN_PHASE_MARGIN_DEG
            and min(a - b for a, b in zip(aileron_margins(lin, speed, roll, gains),
                                          (MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG))) >= 0.0):
        gains = {**gains, "k_da": round(gains["k_da"] - 0.05, 2)}
        loop = control.series(plant, control.ss([], [], [], rudder_feedback(lin, speed, roll.gains, gains)[None, :]))
        gm_db, pm, _ = margins(loop)
    # Step of a sideslip command entering the integrator (int(beta - beta_c)), servo lag neglected.
    k = rudder_feedback(lin, speed, roll.gains, gains)[None, :]
    reference = np.zeros((5, 1))
    reference[4, 0] = -1.0
    tracking = control.ss(a_aug - b_aug @ k, reference, np.eye(5)[[i_beta]], [[0.0]])
    rise, overshoot = step_figures(tracking, 10.0)
    # the linear model's peak |beta| (rad) in a full-aileron roll up to 1 rad of bank, with this law
    gains["full_aileron_peak_sideslip_rad"] = sideslip_response(lin, speed, roll.gains, gains)
    return LoopDesign("sideslip", speed, gains, gm_db, pm, float(control.bandwidth(tracking)), rise, overshoot,
                      loop, tracking)


def aileron_margins(lin: Linearisation, speed: float, roll: LoopDesign, yaw_gains: dict,
                    w: np.ndarray | None = None) -> tuple[float, float]:
    """GM (dB) and PM (deg) of the roll law broken at the aileron command with the rudder law closed."""
    a, feed, n = lateral_with_actuators(lin)
    rudder = np.zeros(a.shape[0])
    rudder[:5] = -rudder_feedback(lin, speed, roll.gains, yaw_gains)
    a = a + feed[:, [1]] @ rudder[None, :]
    k = np.zeros((1, a.shape[0]))
    k[0, LATERAL_STATES.index("Phi")], k[0, LATERAL_STATES.index("P")] = roll.gains["kp"], roll.gains["kd"]
    gm_db, pm, _ = margins(control.ss(a, feed[:, [0]], k, [[0.0]]), w)
    return gm_db, pm


# --------------------------------------------------------------------------------------------------
# Margins from the frequency response (robust at the model orders of the outer loops, where
# transfer-function algebra loses precision)
# --------------------------------------------------------------------------------------------------

def siso_frequency_response(system, w: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """H(jw) of a SISO system at the frequencies ``w`` (rad/s): C (jw I - A)^-1 B + D, solved for all
    frequencies at once in chunks (python-control's own evaluation, one solve per frequency in Python
    without slycot, took 0.2 s a call on 30,000 points; the designs' gain searches make hundreds)."""
    sys = control.ss(system)
    a, b, c, d = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if a.shape[0] == 0:
        return np.full(len(w), complex(d[0, 0]))
    eye = np.eye(a.shape[0])
    out = np.empty(len(w), dtype=complex)
    for start in range(0, len(w), chunk):
        s = 1j * np.asarray(w[start:start + chunk])[:, None, None]
        x = np.linalg.solve(s * eye - a, np.broadcast_to(b, (len(s),) + b.shape))
        out[start:start + chunk] = (c @ x)[:, 0, 0] + d[0, 0]
    return out


def margins(loop: control.StateSpace, w: np.ndarray | None = None) -> tuple[float, float, float]:
    """Upper gain margin (dB), phase margin (deg) and crossover frequency (rad/s) of a SISO loop.

    Read off the loop's frequency response on a dense log grid: the phase margin at the gain
    crossover nearest to instability, the gain margin at the -180 deg crossings where |L| < 1 (how
    much the gain may rise). Closed-loop stability is checked separately by the callers.
    """
    w = np.logspace(-3, 3, 30000) if w is None else w
    response = siso_frequency_response(loop, w)
    mag, phase = np.abs(response), np.degrees(np.unwrap(np.angle(response)))
    pm, crossover = float("inf"), float("nan")
    for k in np.flatnonzero((mag[:-1] - 1.0) * (mag[1:] - 1.0) < 0):
        distance = (phase[k] + 180.0) % 360.0
        distance = distance - 360.0 if distance > 180.0 else distance
        if abs(distance) < abs(pm):
            pm, crossover = float(distance), float(w[k])
    gm = float("inf")
    for k in np.flatnonzero(np.diff(np.floor((phase + 180.0) / 360.0)) != 0):
        if mag[k] < 1.0:
            gm = min(gm, float(-20.0 * np.log10(mag[k])))
    return gm, pm, crossover


def _with_actuators(a: np.ndarray, b: np.ndarray, lags: Sequence[float] = ()) -> tuple[np.ndarray, np.ndarray, int]:
    """Append one actuator (servo lag + delay) per input column, in series with a first-order lag
    of ``lags[j]`` s where given and positive (an engine's thrust response): returns the augmented
    A, the matrix that feeds the actuator inputs, and the plant's state count."""
    n, m = a.shape[0], b.shape[1]
    acts = []
    for j in range(m):
        lag = lags[j] if j < len(lags) else 0.0
        tf = actuator() if lag <= 0.0 else actuator() * control.tf([1.0], [lag, 1.0])
        acts.append(control.tf2ss(tf))
    total = n + sum(act.nstates for act in acts)
    big = np.zeros((total, total))
    feed = np.zeros((total, m))
    big[:n, :n] = a
    start = n
    for j, act in enumerate(acts):
        s = slice(start, start + act.nstates)
        big[s, s] = act.A
        big[:n, s] += b[:, [j]] @ act.C
        feed[s, j] = act.B[:, 0]
        start += act.nstates
    return big, feed, n


# --------------------------------------------------------------------------------------------------
# Lateral acceleration: bank feed-forward atan(a_y / g) plus an integral correction
# --------------------------------------------------------------------------------------------------
def lateral_closed_loop(lin: Linearisation, speed: float, roll: LoopDesign,
                        sideslip: LoopDesign) -> control.StateSpace:
    """phi_c -> a_y with the roll and rudder laws closed through their actuators.

    a_y is the lateral acceleration of the ground track the autopilot feeds back, V times the course
    rate: V (beta' + r cos(alpha) - p sin(alpha)) in level flight, the wind axes' yaw rate (a roll
    about the body's x axis at incidence swings the sideslip without turning the path; the body's
    yaw rate alone first swings against a roll-in, adverse yaw).
    States: beta, phi, p, r, int(beta), then the actuators.
    """
    a, b, _, _ = lateral_laws(lin, speed, roll.gains, sideslip.gains)
    i_beta, _, i_p, i_r = range(4)
    c = speed * a[[i_beta], :]  # V (beta' ...
    c[0, i_r] += speed * np.cos(lin.alpha_rad)  # ... + r cos(alpha) ...
    c[0, i_p] -= speed * np.sin(lin.alpha_rad)  # ... - p sin(alpha))
    return control.ss(a, b, c, speed * b[[i_beta], :])


AY_HOLD_ROLL_RATE = 1.0  # rad/s: the a_y integral holds while |p| exceeds it (autopilot.xml's trigger)
# s: the turn compensation's bank is phi + lead p, so that the lift builds with the bank. Flown on
# aerosonde-uav (0 -> 10 m/s^2 step against its time-optimal bound, 20-32 m/s): 0.1 s 1.08-1.16x and
# 8-11 % overshoot, 0.2 s 1.06-1.14x and 3-5 %, 0.3 s a lightly damped pitch oscillation at 28 m/s (44 %).
TURN_COMPENSATION_LEAD_S = 0.2


def equivalent_lag(system: control.StateSpace, horizon: float = 10.0) -> float:
    """T_eq of a stable system's step response normalised by its DC gain: the integral of (1 - y / y_ss)."""
    t = np.linspace(0.0, horizon, 20001)
    y = np.squeeze(control.step_response(system, t).outputs)
    final = float(np.squeeze(control.dcgain(system)))
    from scipy.integrate import trapezoid

    return float(trapezoid(1.0 - y / final, t))


def design_lateral_accel(lin: Linearisation, speed: float, roll: LoopDesign, sideslip: LoopDesign,
                         start: float = 1.0, min_scale: float = 0.05) -> LoopDesign:
    """Integral correction of the bank command: phi_c = atan(a_y,c / g) + k_i int(M a_y,c - a_y).

    Integral only: the feed-forward already gives the bank of a coordinated turn, the integrator
    removes what the roll law and the lift leave. It integrates against a reference model M of the
    command, a first-order lag with the feed-forward path's own equivalent lag (``ay_ref_c1`` =
    1 / T_eq of (a_y / phi_c) / g): the lag any bank change has is then no error (integrating it wound
    the integral up by degrees of bank on every large step, which then overshot for seconds). The
    flight code also holds it while the aircraft rolls faster than ``AY_HOLD_ROLL_RATE`` (the large
    steps a policy commands; a small step, as the flown check's, stays linear).
    A proportional term was tried and rejected: the yaw rate answers the roll loop within 0.1 s
    (adverse yaw and the rudder's response), and any phi_c gain on it destabilises the loop. k_i starts
    at ``start`` / DC gain (crossover near 1 rad/s) and is lowered by 20 % until GM >= 6 dB and
    PM >= 45 deg with the loop broken at phi_c and the closed loop stable. The integral runs at half
    rate in the flight code: its hold, half the update period, is a delay in series with it
    (``AY_INTEGRAL_HOLD_DELAY``).
    """
    plant = lateral_closed_loop(lin, speed, roll, sideslip)
    dc = float(np.squeeze(control.dcgain(plant)))
    hold = control.ss(control.tf(*control.pade(AY_INTEGRAL_HOLD_DELAY, 2)))  # the integral's update rate
    ref_lag = equivalent_lag(plant)
    reference = control.ss(control.tf([1.0], [ref_lag, 1.0]))

    def integral(ki: float) -> control.StateSpace:
        return control.series(control.ss([[0.0]], [[1.0]], [[ki]], [[0.0]]), hold)

    scale = start
    while True:
        ki = scale / dc
        loop = control.series(integral(ki), plant)
        gm_db, pm, _ = margins(loop)
        stable = np.linalg.eigvals(control.feedback(loop, 1).A).real.max() < 0
        if (stable and gm_db >= MIN_GAIN_MARGIN_DB and pm >= MIN_PHASE_MARGIN_DEG) or scale * 0.8 < min_scale:
            break
        scale *= 0.8
    tracking = two_degree_tracking(plant, integral(ki), reference, 1.0 / G)
    rise, overshoot = step_figures(tracking, 10.0)
    return LoopDesign("lateral_accel", speed, {"ki": float(ki), "dc_gain": dc, "ay_ref_c1": float(1.0 / ref_lag),
                                               "hold_roll_rate": AY_HOLD_ROLL_RATE,
                                               "turn_compensation_lead_s": TURN_COMPENSATION_LEAD_S},
                      gm_db, pm, float(control.bandwidth(tracking)), rise, overshoot, loop, tracking)


def two_degree_tracking(plant, controller, reference, feedforward: float) -> control.StateSpace:
    """The command response of u = feedforward r + C (M r - y), y = G u, as one minimal state space
    (a_y / a_y,c = G (feedforward + C M) / (1 + G C); built from its parts rather than as a product,
    which would hold the integrator twice and no finite DC gain). C must have no direct feed-through."""
    g, c, m = (control.ss(x) for x in (plant, controller, reference))
    if abs(float(c.D[0, 0])) > 0.0:
        raise ValueError("the controller must have no direct feed-through")
    ng, nc, nm = g.nstates, c.nstates, m.nstates
    a = np.zeros((ng + nc + nm, ng + nc + nm))
    b = np.zeros((ng + nc + nm, 1))
    # u = f r + Cc xc; e = Cm xm + Dm r - Cg xg - Dg u
    u_x = np.hstack((np.zeros((1, ng)), c.C, np.zeros((1, nm))))
    u_r = np.array([[feedforward]])
    e_x = np.hstack((-g.C, np.zeros((1, nc)), m.C)) - g.D @ u_x
    e_r = m.D - g.D @ u_r
    a[:ng] = np.hstack((g.A, np.zeros((ng, nc + nm)))) + g.B @ u_x
    b[:ng] = g.B @ u_r
    a[ng:ng + nc] = np.hstack((np.zeros((nc, ng)), c.A, np.zeros((nc, nm)))) + c.B @ e_x
    b[ng:ng + nc] = c.B @ e_r
    a[ng + nc:, ng + nc:] = m.A
    b[ng + nc:] = m.B
    y_x = np.hstack((g.C, np.zeros((1, nc + nm)))) + g.D @ u_x
    return control.ss(a, b, y_x, g.D @ u_r)


def step_figures(system, horizon: float) -> tuple[float, float]:
    """10-90 % rise time (s) and overshoot (% of the final value) of a unit step, python-control's
    ``step_info`` (the one definition of both for every linear design)."""
    info = control.step_info(system, T=np.linspace(0.0, horizon, 4001))
    return float(info["RiseTime"]), float(info["Overshoot"])


# --------------------------------------------------------------------------------------------------
# Longitudinal: speed and altitude by throttle and elevator together (a TECS-like coupled law)
# --------------------------------------------------------------------------------------------------

LONGITUDINAL_STATES = ("Vt", "Alpha", "Theta", "Q", "Alt")
LONGITUDINAL_AUGMENTED = ("speed", "alpha", "theta", "q", "altitude", "speed_integral", "altitude_integral")


def longitudinal_model(lin: Linearisation) -> control.StateSpace:
    """States V (m/s), alpha, theta (rad), q (rad/s), h (m); inputs throttle, elevator (normalised)."""
    idx = [lin.x_names.index(n) for n in LONGITUDINAL_STATES]
    inputs = [lin.u_names.index("ThtlCmd"), lin.u_names.index("DeCmd")]
    scale = np.diag([FT, 1.0, 1.0, 1.0, FT])  # JSBSim's ft and ft/s to SI
    a = scale @ lin.A[np.ix_(idx, idx)] @ np.linalg.inv(scale)
    b = scale @ lin.B[np.ix_(idx, inputs)]
    return control.ss(a, b, np.eye(5), np.zeros((5, 2)))


def _servo_model(lin: Linearisation) -> tuple[np.ndarray, np.ndarray]:
    """The longitudinal model with the speed and altitude errors' integrators appended (A, B)."""
    model = longitudinal_model(lin)
    a = np.zeros((7, 7))
    a[:5, :5] = model.A
    a[5, 0] = 1.0
    a[6, 4] = 1.0
    return a, np.vstack((model.B, np.zeros((2, 2))))


def design_longitudinal(lin: Linearisation, speed: float, speed_err: float = 0.5, altitude_err: float = 1.0,
                        speed_int: float = 1.0, altitude_int: float = 2.0, rate_err_deg_s: float = 10.0,
                        throttle: float = 0.3, elevator: float = 0.1, max_tries: int = 30,
                        feedforward_slopes: dict | None = None, engine_lag_s: float = 0.0) -> list[LoopDesign]:
    """One LQR servo for speed and altitude: [throttle, elevator] = u_trim - K x.

    x = (V - V_c, alpha - alpha_ff, theta - theta_ff, q, h - h_c, int(V - V_c), int(h - h_c)).
    This is the TECS idea in state-feedback form: throttle and elevator act together on total
    energy (speed and height) and its distribution, so a speed command does not cost height and a
    climb does not cost speed. LQR because the coupling (thrust changes pitch, pitch trades speed for
    height) has no single-loop model; Bryson's rule for the weights (``speed_err`` m/s, ``altitude_err``
    m, their integrals in m s, ``rate_err_deg_s`` of pitch rate, and ``throttle``/``elevator`` of
    command cost the same). The integrators remove the feed-forward's error. Margins are checked per
    actuator with the loop broken there and the other closed, servo lag and delay included (and the
    engine's thrust lag ``engine_lag_s`` on the throttle, a first order: JSBSim's linearisation
    takes the thrust as instantaneous, a piston's propeller is not); while they miss, the command
    costs are raised by 40 %.
    """
    a, b = _servo_model(lin)
    q = np.diag([1 / speed_err**2, 0.0, 0.0, 1 / np.radians(rate_err_deg_s) ** 2, 1 / altitude_err**2,
                 1 / speed_int**2, 1 / altitude_int**2])
    r = np.diag([1 / throttle**2, 1 / elevator**2])
    aa, feed, n = _with_actuators(a, b, (engine_lag_s, 0.0))
    for _ in range(max_tries):
        gain = np.asarray(control.lqr(a, b, q, r)[0])
        results = []
        for channel in range(2):
            other = 1 - channel
            closed = aa - feed[:, [other]] @ np.hstack((gain[[other]], np.zeros((1, aa.shape[0] - n))))
            k_row = np.hstack((gain[[channel]], np.zeros((1, aa.shape[0] - n))))
            loop = control.ss(closed, feed[:, [channel]], k_row, [[0.0]])
            results.append((*margins(loop), loop))
        ok = all(gm >= MIN_GAIN_MARGIN_DB and pm >= MIN_PHASE_MARGIN_DEG for gm, pm, _, _ in results)
        if ok:
            break
        r = r * 1.4
    gains = {f"k_{u}_{x}": float(gain[i, j]) for i, u in enumerate(("throttle", "elevator"))
             for j, x in enumerate(LONGITUDINAL_AUGMENTED)}
    tracking = longitudinal_tracking(lin, gains, feedforward_slopes, engine_lag_s)
    for name, system in tracking.items():
        if np.linalg.eigvals(system.A).real.max() >= 0:
            raise RuntimeError(f"longitudinal design unstable at {speed} m/s")
    designs = []
    for name, (gm_db, pm, _, loop) in (("speed", results[0]), ("altitude", results[1])):
        rise, overshoot = step_figures(tracking[name], 30.0)
        designs.append(LoopDesign(name, speed, gains if name == "speed" else {}, gm_db, pm,
                                  float(control.bandwidth(tracking[name])), rise, overshoot, loop, tracking[name]))
    return designs


def longitudinal_tracking(lin: Linearisation, gains: dict, feedforward_slopes: dict | None = None,
                          engine_lag_s: float = 0.0) -> dict[str, control.StateSpace]:
    """The speed and altitude command responses (1 m/s, 1 m) of the servo ``gains`` (``k_<throttle|elevator>_<state>``,
    as :func:`design_longitudinal` writes them) on the model ``lin``, actuators and the thrust lag
    ``engine_lag_s`` included; with ``feedforward_slopes`` the trim feed-forward follows the speed
    reference as the flight's tables do."""
    a, b = _servo_model(lin)
    aa, feed, n = _with_actuators(a, b, (engine_lag_s, 0.0))
    gain = np.array([[gains[f"k_{u}_{x}"] for x in LONGITUDINAL_AUGMENTED] for u in ("throttle", "elevator")])
    full = aa - feed @ np.hstack((gain, np.zeros((2, aa.shape[0] - n))))
    systems = {}
    # Step responses: a 1 m/s speed command and a 1 m altitude command, entering the integrators.
    for name, index in (("speed", 5), ("altitude", 6)):
        ref = np.zeros((aa.shape[0], 1))
        ref[index, 0] = -1.0  # the integrator integrates x - x_c
        state = 0 if name == "speed" else 4
        # Proportional paths see (x - x_c) too: -K[:, state] x_c enters through the actuators.
        ref -= feed @ (-gain[:, [state]])
        if name == "speed" and feedforward_slopes is not None:
            # The trim feed-forward follows the speed reference: du_ff/dV_c directly, and the alpha and
            # theta the proportional paths compare with move by their trims' slopes (x_ref(V_c)).
            s = feedforward_slopes
            ref += feed @ (np.array([[s["throttle"]], [s["elevator"]]])
                           + gain[:, [1]] * s["alpha_rad"] + gain[:, [2]] * s["theta_rad"])
        out = np.zeros((1, aa.shape[0]))
        out[0, state] = 1.0
        systems[name] = control.ss(full, ref, out, [[0.0]])
    return systems


# --------------------------------------------------------------------------------------------------
# Feed-forward from trims, the whole design, and the gains file the flight code reads
# --------------------------------------------------------------------------------------------------

SPEED_REFERENCE_FPS = "ap/speed-ref-fps"  # the airspeed reference (autopilot.xml's ap/speed-ref-mps), ft/s
FEEDFORWARD_SPEEDS = (18.0, 20.0, 22.0, 24.0, 26.0, 28.0, 30.0, 32.0, 34.0, 35.0)  # feedforward_speeds(20..32)


def feedforward_speeds(speeds) -> tuple[float, ...]:
    """The feed-forward tables' speeds for a design grid: from 0.9 x its lowest speed in steps of a sixth
    of its span, and 1.1 x its highest (floored to a whole m/s) last, so that the tables cover the
    speeds a scenario's limits let the aircraft stray to. (20, ..., 32) gives 18, 20, ..., 34, 35."""
    low, high = min(speeds), max(speeds)
    step = (high - low) / 6.0
    end = float(np.floor(1.1 * high))
    grid = [float(round(v, 6)) for v in np.arange(0.9 * low, end - 1e-9, step)]
    return tuple(grid + [end])
FEEDFORWARD_BANKS = (0.0, 20.0, 35.0, 45.0)
DESIGN_SPEEDS = (20.0, 24.0, 28.0, 32.0)


@contextlib.contextmanager
def design_copy(aircraft: str):
    """A temporary copy of ``aircraft/<name>/`` whose gains file is neutral (zeros).

    The design trims and linearises with the autopilot disengaged, so the gains do not matter, but
    JSBSim must load the model: a copy keeps the design independent of the file it is about to
    replace (which may be missing or stale), and leaves that file untouched until the end.
    """
    from harness.airframe.folder import aircraft_folder

    source = aircraft_folder(aircraft)
    with tempfile.TemporaryDirectory(prefix="harness-design-") as tmp:
        shutil.copytree(source, Path(tmp) / source.name)
        (Path(tmp) / source.name / "Systems" / "autopilot-gains.xml").write_text(neutral_gains_xml())
        yield Path(tmp)


def neutral_gains_xml() -> str:
    """A gains file with every property the laws read, all zero."""
    keys = (["roll-kp", "roll-kd", "yaw-k-beta", "yaw-k-int", "yaw-k-r", "yaw-k-da", "ay-ki", "ay-ref-c1",
             "ay-hold-roll-rate", "turn-lead-s"]
            + [f"{u}-{x.replace('_', '-')}" for u in ("throttle", "elevator") for x in LONGITUDINAL_AUGMENTED])
    zeros = [0.0, 0.0]
    feedforward = {"speeds": [20.0, 32.0], "throttle_per_ax": zeros,
                   **{k: {"level": zeros, "per_load": zeros} for k in ("throttle", "elevator", "alpha_rad",
                                                                       "theta_rad")}}
    design = {"speeds": [20.0, 32.0], "schedule": {k: zeros for k in keys}, "feedforward": feedforward}
    return gains_xml(design, "neutral gains (zeros)")


def feedforward_tables(aircraft: str, speeds=FEEDFORWARD_SPEEDS, banks=FEEDFORWARD_BANKS, root=None,
                       required=None) -> dict:
    """Trim values as a + b (n - 1) per speed (n = 1 / cos(bank)): the turn compensation.

    For throttle, elevator, alpha and theta, a least-squares line through the level and turning
    trims at each speed (banks that fail to trim are left out). Also the throttle per m/s^2 of
    acceleration, 1 / (dV'/d throttle) from the level linearisation. With ``required`` (the design
    speeds), a speed outside them where the airframe does not trim is left out of the tables.
    """
    from harness.airframe.model import load_aircraft, trim

    rows = {k: {"level": [], "per_load": []} for k in ("throttle", "elevator", "alpha_rad", "theta_rad")}
    per_ax, kept = [], []
    for speed in speeds:
        samples = []
        for bank in banks:
            try:
                fdm = load_aircraft(aircraft, root=root)
                point = trim(fdm, speed, bank, aircraft=aircraft)
            except TrimError:
                continue
            if bank == 0.0:
                model = longitudinal_model(linearise(fdm))
                level_per_ax = 1.0 / float(model.B[0, 0])
            samples.append((1.0 / np.cos(np.radians(bank)) - 1.0, point))
        if len(samples) < 2 or samples[0][0] != 0.0:
            if required is not None and not any(abs(speed - v) < 1e-9 for v in required):
                continue  # outside what the airframe trims: the tables stop at the last speed that does
            raise TrimError(f"{aircraft}: too few trims at {speed} m/s for the feed-forward")
        kept.append(float(speed))
        per_ax.append(level_per_ax)
        x = np.array([s[0] for s in samples])
        for key, values in (("throttle", [s[1].throttle for s in samples]),
                            ("elevator", [s[1].elevator for s in samples]),
                            ("alpha_rad", [np.radians(s[1].alpha_deg) for s in samples]),
                            ("theta_rad", [np.radians(s[1].pitch_deg) for s in samples])):
            slope, intercept = np.polyfit(x, np.asarray(values), 1)
            rows[key]["level"].append(float(intercept))
            rows[key]["per_load"].append(float(slope))
    if len(kept) < 2:
        raise TrimError(f"{aircraft}: too few speeds trim for the feed-forward tables ({', '.join(map(str, kept))})")
    return {"speeds": kept, **rows, "throttle_per_ax": per_ax}


SPEED_CHECK_STEP = 0.3  # m/s, the speed loop's flown check (flight_tests.CHECKS) and its prediction


def feedforward_slopes(feedforward: dict, speed: float, step: float = SPEED_CHECK_STEP) -> dict:
    """d/dV of the level trim feed-forward (throttle, elevator, alpha, theta) at ``speed``, per m/s, as the
    flight reads it: JSBSim's tables interpolate linearly, so a step from ``speed`` to ``speed + step``
    moves along the table's segment there, and the slope is that secant. (Not the central gradient: near
    a minimum-power speed the segments on either side differ; on a J3Cub at 20 m/s the throttle's slope
    is -0.009 per m/s above and -0.029 below, and the central -0.019 predicted a speed step's overshoot
    15 points too high.)"""
    speeds = np.asarray(feedforward["speeds"])
    return {key: float((np.interp(speed + step, speeds, feedforward[key]["level"])
                        - np.interp(speed, speeds, feedforward[key]["level"])) / step)
            for key in ("throttle", "elevator", "alpha_rad", "theta_rad")}


ALPHA_SECANT_DEG = 1.0  # deg, the angle-of-attack excursion the loops' derivatives are averaged over
ALPHA_SECANT_MIN_CHANGE = 0.05  # relative: a secant closer than this to the tangent leaves JSBSim's model as it is


def alpha_secant(fdm, lin: Linearisation, delta_deg: float = ALPHA_SECANT_DEG) -> tuple[Linearisation, float]:
    """JSBSim's linearisation with its angle-of-attack column taken as the secant over +-``delta_deg``.

    JSBSim's linearisation differentiates over a tiny perturbation, so its lift and pitching-moment
    slopes are those of the aero table's segment at the trim's alpha. Stock airframes tabulate CL(alpha)
    in segments of 0.5-1 deg whose slopes differ by up to 2x (the t6texan2 at 60 m/s trims 0.3 deg
    above a breakpoint: dCL/dalpha 10 per rad over the segment there, 4.5 over the next); a 1 m
    altitude step moves alpha by about a degree, and a design on the tangent then predicted its climb
    30 % faster than the aircraft flew it. The column is re-measured here from the airframe's own
    accelerations (``fdm.run_ic`` at the trim with alpha +-``delta_deg``, speed and height held, the
    pitch attitude's share removed; the rows of Vt, alpha and q; theta and height are kinematic and keep
    JSBSim's). Where the secant
    differs from the tangent by less than ``ALPHA_SECANT_MIN_CHANGE`` in the lift and moment slopes (an airframe whose
    aerodynamics are linear there, as the aerosonde-uav's are), JSBSim's model is returned unchanged.
    Returns the model and the largest relative change. The FDM is left at its trim's initial conditions.
    """
    index = {name: k for k, name in enumerate(lin.x_names)}
    rows = [index["Vt"], index["Alpha"], index["Q"]]
    column = index["Alpha"]
    held = {"ic/vt-fps": fdm["velocities/vt-fps"], "ic/alpha-rad": fdm["aero/alpha-rad"],
            "ic/theta-rad": fdm["attitude/theta-rad"], "ic/h-sl-ft": fdm["position/h-sl-ft"],
            "ic/beta-rad": 0.0, "ic/phi-rad": 0.0, "ic/p-rad_sec": 0.0, "ic/q-rad_sec": 0.0, "ic/r-rad_sec": 0.0}

    def derivatives(change: float) -> np.ndarray:
        for key, value in held.items():
            fdm[key] = value
        fdm["ic/alpha-rad"] = held["ic/alpha-rad"] + change
        # run_ic until the accelerations repeat: the first runs see the jump from the last state as an
        # alpha rate (the J3Cub's lift and moment read it, through a two-step history)
        last = None
        for _ in range(10):
            fdm.run_ic()
            u, w = fdm["velocities/u-fps"], fdm["velocities/w-fps"]
            udot, wdot = fdm["accelerations/udot-ft_sec2"], fdm["accelerations/wdot-ft_sec2"]
            speed_sq = u * u + w * w
            rates = np.array([(u * udot + w * wdot) / np.sqrt(speed_sq), (u * wdot - w * udot) / speed_sq,
                              fdm["accelerations/qdot-rad_sec2"]])
            if last is not None and np.array_equal(rates, last):
                break
            last = rates
        # JSBSim's initial conditions hold the flight path when alpha is set, so theta moved with it:
        # take its effect out with the linearisation's own theta column (gravity, linear over a degree).
        return rates - lin.A[rows, index["Theta"]] * (fdm["attitude/theta-rad"] - held["ic/theta-rad"])

    def slope(h: float) -> np.ndarray:
        return (derivatives(h) - derivatives(-h)) / (2.0 * h)

    h = np.radians(delta_deg)
    # The secant's excess over the same measurement's tangent (h / 100) is what the excursion adds;
    # added to JSBSim's tangent it leaves whatever else JSBSim's linearisation takes into account
    # (its alpha-rate terms, a propeller's rpm) as JSBSim has it.
    excess = slope(h) - slope(h / 100.0)
    derivatives(0.0)  # back at the trim's initial conditions
    tangent = lin.A[rows, column]
    # the change in the lift and moment slopes (alpha and q rows; the Vt row's drag-minus-gravity slope
    # can sit near 0, where a relative change says nothing)
    change = float(np.max(np.abs(excess[1:]) / np.maximum(np.abs(tangent[1:]), 1e-9)))
    if change < ALPHA_SECANT_MIN_CHANGE:
        return lin, change
    a = lin.A.copy()
    a[rows, column] = tangent + excess
    return Linearisation(a, lin.B, lin.C, lin.D, lin.x_names, lin.u_names, lin.alpha_rad), change


def design_speed(aircraft: str, speed: float, root=None, feedforward: dict | None = None,
                 roll_reserve_deg: float = ROLL_PM_RESERVE_DEG) -> list[LoopDesign]:
    """Every loop at one trimmed speed, inner to outer (``feedforward``: the trim tables, whose
    slopes with the speed reference enter the speed loop's predicted response)."""
    from harness.airframe.model import load_aircraft, trim

    fdm = load_aircraft(aircraft, root=root)
    trim(fdm, speed, aircraft=aircraft)
    lin, _ = alpha_secant(fdm, linearise(fdm))
    roll = design_roll(lin, speed, reserve_deg=roll_reserve_deg)
    sideslip = design_sideslip(lin, speed, roll)
    # the roll law's margins with the rudder law closed (its interconnect included) are the roll loop's
    gm_db, pm = aileron_margins(lin, speed, roll, sideslip.gains)
    roll.gains["rudder_open_margins"] = [roll.gain_margin_db, roll.phase_margin_deg]
    roll.gain_margin_db, roll.phase_margin_deg = min(gm_db, roll.gain_margin_db), min(pm, roll.phase_margin_deg)
    lateral = design_lateral_accel(lin, speed, roll, sideslip)
    slopes = feedforward_slopes(feedforward, speed) if feedforward is not None else None
    lag = thrust_lag(aircraft, speed, root=root)
    longitudinal = design_longitudinal(lin, speed, feedforward_slopes=slopes,
                                       engine_lag_s=lag if lag >= ENGINE_LAG_MIN_S else 0.0)
    longitudinal[0].gains["engine_lag_s"] = lag  # measured; in the design when >= ENGINE_LAG_MIN_S
    return [roll, sideslip, lateral, *longitudinal]


ENGINE_LAG_MIN_S = SERVO_TAU  # a thrust lag shorter than the servo's is left out of the design


THRUST_LAG_GRID = np.round(np.arange(0.0, 5.0 + 1e-9, 0.01), 2)  # s, the first-order lags tried


def thrust_lag(aircraft: str, speed: float, root=None, step: float = 0.1, window_s: float = 8.0) -> float:
    """The equivalent lag (s) of the airframe's thrust after a throttle step from level trim at ``speed``.

    The stepped flight (every engine's throttle moved by ``step``, the autopilot off, the surfaces at
    their trim) minus its unstepped twin gives dT(t) and dV(t) over ``window_s``; the twin removes
    what the engines do on their own after a trim (a turboprop's governor settles for seconds, the
    DHC6's thrust moving by hundreds of lbf without any step). A least-squares fit
    dT = k (1 - exp(-t / tau)) + c dV over a grid of tau (``THRUST_LAG_GRID``) separates the
    throttle's share from the propeller's thrust falling as the aircraft speeds up (c of the
    opposite sign to k, or 0: dV grows with the integral of dT, so a free c would fit the lag
    itself); the lag returned is the equivalent lag of the throttle's share, integral of
    (1 - (dT - c dV) / k) dt (for a first order, its tau; a turboprop's delayed rise counts whole).
    0 for a thrust that follows the throttle at once (an electric motor), about 1 s for a piston
    engine turning its propeller up, 3-4 s for the DHC6's turboprops.
    """
    from harness.airframe.model import load_aircraft, trim

    dt = 1.0 / 60.0

    def fly(change: float) -> tuple[np.ndarray, np.ndarray]:
        fdm = load_aircraft(aircraft, dt=dt, root=root)
        fdm["ap/engage"] = 0
        trim(fdm, speed, aircraft=aircraft)
        throttle = fdm["fcs/throttle-cmd-norm"]
        if throttle + abs(change) > 1.0:
            change = -change
        for engine in range(fdm.get_propulsion().get_num_engines()):
            fdm[f"fcs/throttle-cmd-norm[{engine}]"] = throttle + change
        rows = []
        for _ in range(int(round(window_s / dt))):
            fdm.run()
            rows.append((fdm["forces/fbx-prop-lbs"], fdm["velocities/vt-fps"]))
        return np.asarray(rows).T

    (thrust, airspeed), (thrust0, airspeed0) = fly(step), fly(0.0)
    d_thrust, d_speed = thrust - thrust0, airspeed - airspeed0
    if np.abs(d_thrust).max() < 1e-9:
        return 0.0
    t = np.arange(1, len(d_thrust) + 1) * dt
    best, fit = np.inf, (1.0, 0.0)
    for tau in THRUST_LAG_GRID:
        shape = np.ones_like(t) if tau == 0.0 else 1.0 - np.exp(-t / tau)
        basis = np.column_stack((shape, d_speed))
        coef, *_ = np.linalg.lstsq(basis, d_thrust, rcond=None)
        if coef[1] * np.sign(coef[0]) > 0.0:  # a thrust that grows with speed is the lag read as c dV: c = 0
            basis = shape[:, None]
            coef = np.append(np.linalg.lstsq(basis, d_thrust, rcond=None)[0], 0.0)
        residual = float(np.sum((basis @ coef[: basis.shape[1]] - d_thrust) ** 2))
        if residual < best:
            best, fit = residual, (float(coef[0]), float(coef[1]))
    k, c = fit
    if abs(k) < 1e-9:
        return 0.0
    response = (d_thrust - c * d_speed) / k  # the throttle's own share, 0 -> 1
    return float(round(max(np.sum(1.0 - response) * dt, 0.0), 4))  # to 0.1 ms: no rounding noise of a zero lag


def design_aircraft(aircraft: str, speeds=DESIGN_SPEEDS, roll_reserve_deg: float = ROLL_PM_RESERVE_DEG) -> dict:
    """The full design: loops per speed, the gain schedule and the feed-forward tables."""
    with design_copy(aircraft) as root:
        feedforward = feedforward_tables(aircraft, speeds=feedforward_speeds(speeds), root=root, required=speeds)
        loops = [loop for speed in speeds for loop in design_speed(aircraft, float(speed), root, feedforward,
                                                                   roll_reserve_deg)]
    schedule: dict[str, list[float]] = {}
    for loop in loops:
        for key, value in _schedule_entries(loop).items():
            schedule.setdefault(key, []).append(value)
    return {"aircraft": aircraft, "speeds": [float(v) for v in speeds], "loops": loops, "schedule": schedule,
            "feedforward": feedforward,
            "method": {"servo_tau_s": SERVO_TAU, "sample_delay_s": SAMPLE_DELAY,
                       "ay_integral_hold_delay_s": AY_INTEGRAL_HOLD_DELAY,
                       "min_gain_margin_db": MIN_GAIN_MARGIN_DB, "min_phase_margin_deg": MIN_PHASE_MARGIN_DEG}}


def _schedule_entries(loop: LoopDesign) -> dict[str, float]:
    g = loop.gains
    if loop.loop == "roll":
        return {"roll-kp": g["kp"], "roll-kd": g["kd"]}
    if loop.loop == "sideslip":
        return {"yaw-k-beta": g["k_beta"], "yaw-k-int": g["k_int"], "yaw-k-r": g["k_r"], "yaw-k-da": g["k_da"]}
    if loop.loop == "lateral_accel":
        return {"ay-ki": g["ki"], "ay-ref-c1": g["ay_ref_c1"], "ay-hold-roll-rate": g["hold_roll_rate"],
                "turn-lead-s": g["turn_compensation_lead_s"]}
    if loop.loop == "speed":
        return {f"{u}-{x.replace('_', '-')}": g[f"k_{u}_{x}"] for u in ("throttle", "elevator")
                for x in LONGITUDINAL_AUGMENTED}
    return {}


def _table(name: str, fps: list[float], values: list[float], on: str = "velocities/vt-fps") -> str:
    rows = "\n".join(f"            {v:10.4f}  {y: .8g}" for v, y in zip(fps, values))
    return (f'    <fcs_function name="{name}">\n      <function>\n        <table>\n'
            f'          <independentVar lookup="row">{on}</independentVar>\n'
            f'          <tableData>\n{rows}\n          </tableData>\n        </table>\n      </function>\n'
            f'    </fcs_function>\n')


def gains_xml(design: dict, command: str) -> str:
    command = command.replace("--", "")  # XML comments may not hold a double hyphen
    """The JSBSim system file with the gain schedule and the feed-forward, tables on airspeed.

    JSBSim clamps a table outside its breakpoints, so gains hold their end values beyond the grid.
    """
    fps = [v / FT for v in design["speeds"]]
    parts = [f'<?xml version="1.0"?>\n<!-- Written by `{command}` from python-control designs on JSBSim\'s '
             f'linearisation; do not edit.\n     Gains scheduled on true airspeed (breakpoints in ft/s = '
             f'{", ".join(f"{v:g}" for v in design["speeds"])} m/s). -->\n<system name="autopilot-gains">\n'
             f'  <!-- The schedule moves with airspeed only: evaluated once per 0.5 s decision at 60 Hz. -->\n'
             f'  <channel name="gain schedule" execrate="30">\n']
    for key, values in design["schedule"].items():
        parts.append(_table(f"ap/gain/{key}", fps, values))
    parts.append('  </channel>\n'
                 '  <!-- The trim tables at 5 Hz at 60 Hz (the speed reference moves slowly); the turn compensation\n'
                 '       on them every frame, in the next channel. -->\n'
                 '  <channel name="feed-forward" execrate="12">\n'
                 f'    <!-- The tables look up the airspeed reference (autopilot.xml) in ft/s. -->\n'
                 f'    <fcs_function name="{SPEED_REFERENCE_FPS}">\n      <function> <quotient> <property> '
                 f'ap/speed-ref-mps </property> <value> 0.3048 </value> </quotient> </function>\n'
                 f'    </fcs_function>\n')
    ff = design["feedforward"]
    ff_fps = [v / FT for v in ff["speeds"]]
    for key in ("throttle", "elevator", "alpha_rad", "theta_rad"):
        name = key.replace("_", "-")
        # On the speed reference: a feed-forward of the command, not a feedback of the airspeed
        # (on the airspeed the tables' slopes would close a speed loop the design does not have).
        parts.append(_table(f"ap/ff/{name}-level", ff_fps, ff[key]["level"], on=SPEED_REFERENCE_FPS))
        parts.append(_table(f"ap/ff/{name}-per-load", ff_fps, ff[key]["per_load"], on=SPEED_REFERENCE_FPS))
    parts.append(_table("ap/ff/throttle-per-ax", ff_fps, ff["throttle_per_ax"], on=SPEED_REFERENCE_FPS))
    parts.append("  </channel>\n"
                 "  <!-- Turn compensation, every frame:\n"
                 "       value(V, n) = level(V) + per_load(V) (1 / cos(phi_lead) - 1),\n"
                 "       phi_lead = phi + ap/gain/turn-lead-s p, so that the lift builds with the bank, not after it\n"
                 "       (at 5 Hz the path's a_y lagged the bank by up to 0.2 s more). -->\n"
                 '  <channel name="turn compensation">\n')
    for key in ("throttle", "elevator", "alpha_rad", "theta_rad"):
        name = key.replace("_", "-")
        parts.append(
            f'    <fcs_function name="ap/ff/{name}">\n      <function>\n        <sum>\n'
            f'          <property> ap/ff/{name}-level </property>\n'
            f'          <product>\n            <property> ap/ff/{name}-per-load </property>\n'
            f'            <difference>\n              <quotient> <value> 1 </value> <cos> <sum> <property> '
            f'attitude/phi-rad </property> <product> <property> ap/gain/turn-lead-s </property> <property> '
            f'velocities/p-rad_sec </property> </product> </sum> </cos> </quotient>\n              <value> 1 </value>\n'
            f'            </difference>\n          </product>\n        </sum>\n      </function>\n'
            f'    </fcs_function>\n')
    parts.append("  </channel>\n</system>\n")
    return "".join(parts)
