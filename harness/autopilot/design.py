"""Autopilot loop design with python-control, from JSBSim's own linearisation.

Method (and why): successive loop closure (Beard & McLain, ch. 6), the structure ArduPilot and PX4
fly: the innermost loop is designed first, with a bandwidth chosen well inside the servo's, and each
outer loop 5-10 times slower. Gains come from pole placement on the loop's dominant low-order
model (for roll: p' = -a1 p + a2 da, phi' = p), scheduled on airspeed because the surface authority
a2 grows with dynamic pressure; each design is then checked on the full linearised lateral or
longitudinal model with the servo lag and one sample of delay, by python-control's
``stability_margins`` with the loop broken at the actuator input. A design that misses
GM >= 6 dB or PM >= 45 deg is retried at a lower bandwidth.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import control
import numpy as np

from harness.airframe import Linearisation

SERVO_TAU = 0.05  # s, first-order servo lag
SAMPLE_DELAY = 1.0 / 60.0  # s, one control sample at 60 Hz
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

    def to_dict(self) -> dict:
        return asdict(self)


def actuator(tau: float = SERVO_TAU, delay: float = SAMPLE_DELAY) -> control.TransferFunction:
    """Servo lag times a second-order Pade approximation of the sample delay."""
    num, den = control.pade(delay, 2)
    return control.tf([1.0], [tau, 1.0]) * control.tf(num, den)


def lateral_model(lin: Linearisation) -> control.StateSpace:
    """States beta, phi, p, r (rad, rad/s); inputs aileron, rudder (normalised); outputs the states."""
    idx = [lin.x_names.index(n) for n in LATERAL_STATES]
    inputs = [lin.u_names.index("DaCmd"), lin.u_names.index("DrCmd")]
    return control.ss(lin.A[np.ix_(idx, idx)], lin.B[np.ix_(idx, inputs)], np.eye(4), np.zeros((4, 2)))


def _margins(loop: control.LTI) -> tuple[float, float]:
    gm, pm, *_ = control.stability_margins(loop)
    gm_db = float(20 * np.log10(gm)) if np.isfinite(gm) and gm > 0 else float("inf")
    return gm_db, float(pm)


def design_roll(lin: Linearisation, speed: float, omega: float = 12.0, zeta: float = 0.8,
                min_omega: float = 2.0) -> LoopDesign:
    """PD roll-attitude loop with rate feedback: da = kp (phi_c - phi) - kd p.

    Pole placement on p' = -a1 p + a2 da: kp = omega^2 / a2, kd = (2 zeta omega - a1) / a2 (clipped
    at 0: this airframe's own roll damping a1, 16-27 /s, already exceeds 2 zeta omega at most
    speeds, so the rate term is small). The design is checked on the full lateral model (rudder
    held) with servo lag and delay; omega is lowered in 10 % steps until GM >= 6 dB and PM >= 45 deg.
    """
    model = lateral_model(lin)
    i_p, i_phi = LATERAL_STATES.index("P"), LATERAL_STATES.index("Phi")
    a1 = -model.A[i_p, i_p]
    a2 = model.B[i_p, 0]
    plant = control.ss(model.A, model.B[:, [0]], model.C, model.D[:, [0]]) * actuator()
    while omega >= min_omega:
        kp = omega**2 / a2
        kd = max((2 * zeta * omega - a1) / a2, 0.0)
        # Loop broken at the aileron command: L = K * act * G with K y = kp phi + kd p.
        feedback_gain = np.zeros((1, 4))
        feedback_gain[0, i_phi], feedback_gain[0, i_p] = kp, kd
        loop = control.ss2tf(control.series(plant, control.ss([], [], [], feedback_gain)))
        gm_db, pm = _margins(loop)
        if gm_db >= MIN_GAIN_MARGIN_DB and pm >= MIN_PHASE_MARGIN_DEG:
            break
        omega *= 0.9
    closed = control.feedback(plant, control.ss([], [], [], feedback_gain))  # phi_c enters scaled by kp
    phi_response = control.ss2tf(closed)[i_phi, 0] * kp
    info = control.step_info(phi_response, T=np.linspace(0, 4, 2001))
    bandwidth = float(control.bandwidth(phi_response))
    return LoopDesign("roll", speed, {"kp": float(kp), "kd": float(kd), "omega": float(omega), "zeta": zeta},
                      gm_db, pm, bandwidth, float(info["RiseTime"]), float(info["Overshoot"]))


def design_sideslip(lin: Linearisation, speed: float, roll: LoopDesign, beta_deg: float = 2.0,
                    integral_deg_s: float = 2.0, rate_deg_s: float = 20.0, rudder: float = 0.5,
                    max_tries: int = 30) -> LoopDesign:
    """Rudder loop holding sideslip at zero: dr = -(k_beta beta + k_int int(beta) + k_r r).

    LQR (python-control ``lqr``) on the lateral model with the roll loop closed (phi_c = 0) and an
    integrator of beta appended, Bryson's rule for the weights: 1 deg of sideslip, 0.5 deg s of its
    integral, 20 deg/s of yaw rate and 0.3 of rudder cost the same. LQR rather than pole placement
    because the sideslip dynamics couple yaw, roll and side force and have no dominant scalar model.
    The integrator is what holds beta at zero in a steady turn, where the yaw rate term alone
    would oppose the turn. Margins are checked with the loop broken at the rudder command, servo and
    delay included (LQR's own guarantees ignore both); while they miss GM >= 6 dB or PM >= 45 deg the
    rudder's cost is raised by 40 % and the design redone.
    """
    model = lateral_model(lin)
    i_beta, i_phi, i_p, i_r = (LATERAL_STATES.index(n) for n in LATERAL_STATES)
    roll_gain = np.zeros((1, 4))
    roll_gain[0, i_phi], roll_gain[0, i_p] = roll.gains["kp"], roll.gains["kd"]
    a = model.A - model.B[:, [0]] @ roll_gain  # aileron closes the roll loop
    b = model.B[:, [1]]
    # Augment with the integral of beta.
    a_aug = np.zeros((5, 5))
    a_aug[:4, :4] = a
    a_aug[4, i_beta] = 1.0
    b_aug = np.vstack((b, [[0.0]]))
    weights = np.zeros(5)
    weights[i_beta] = 1.0 / np.radians(beta_deg) ** 2
    weights[4] = 1.0 / np.radians(integral_deg_s) ** 2
    weights[i_r] = 1.0 / np.radians(rate_deg_s) ** 2
    plant = control.ss(a_aug, b_aug, np.eye(5), np.zeros((5, 1))) * actuator()
    rudder_cost = 1.0 / rudder**2
    for _ in range(max_tries):
        gain, _, _ = control.lqr(a_aug, b_aug, np.diag(weights), np.array([[rudder_cost]]))
        gain = np.asarray(gain)
        # Loop broken at the rudder command, with the actuator: L = K (sI - A)^-1 B * act.
        loop = control.ss2tf(control.series(plant, control.ss([], [], [], gain)))
        gm_db, pm = _margins(loop)
        if gm_db >= MIN_GAIN_MARGIN_DB and pm >= MIN_PHASE_MARGIN_DEG:
            break
        rudder_cost *= 1.4
    # Step of a sideslip command entering the integrator (int(beta - beta_c)), servo lag neglected.
    reference = np.zeros((5, 1))
    reference[4, 0] = -1.0
    tracking = control.ss(a_aug - b_aug @ gain, reference, np.eye(5)[[i_beta]], [[0.0]])
    info = control.step_info(tracking, T=np.linspace(0, 10, 4001))
    bandwidth = float(control.bandwidth(tracking))
    return LoopDesign("sideslip", speed, {"k_beta": float(gain[0, i_beta]), "k_int": float(gain[0, 4]),
                                          "k_r": float(gain[0, i_r]), "k_phi": float(gain[0, i_phi]),
                                          "k_p": float(gain[0, i_p])},
                      gm_db, pm, bandwidth, float(info["RiseTime"]), float(info["Overshoot"]))
