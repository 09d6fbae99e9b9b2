"""Write an autopilot design: the gains file the flight code reads, design.json, a Markdown report.

Layout under ``aircraft/<name>/``::

    Systems/autopilot-gains.xml   gain schedule and feed-forward tables (JSBSim system, read at load)
    design/design.json            per loop and speed: loop, speed, gain_margin_db, phase_margin_deg,
                                  bandwidth_rad_s, rise_time_s, overshoot_pct, gains; and ``flown``:
                                  the same design flown in JSBSim (small steps beside the linear
                                  prediction, the a_y figures of merit, the airframe's reversal bound)
    design/design.md              the report: method, margins table, plots
    design/bode.png, step.png     loop Bode plots (broken at each actuator) and command step responses

Everything is written to a temporary folder first and moved into place at the end, so a failed
design leaves the previous files untouched.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from harness.airframe.design import (
    MIN_GAIN_MARGIN_DB,
    MIN_PHASE_MARGIN_DEG,
    SAMPLE_DELAY,
    SERVO_TAU,
    gains_xml,
    siso_frequency_response,
)

LOOP_TITLES = {
    "roll": "Roll attitude (aileron; PD with its zero near the roll mode, gain at the margins)",
    "sideslip": "Sideslip (rudder; coordinated yaw rate, LQR with a sideslip integrator, interconnect)",
    "lateral_accel": "Lateral acceleration (bank command; atan(a_y/g) feed-forward + integral on a reference model)",
    "speed": "Speed (throttle; coupled LQR servo, broken at the throttle)",
    "altitude": "Altitude (elevator; coupled LQR servo, broken at the elevator)",
}


def design_json(design: dict) -> dict:
    data = {"aircraft": design["aircraft"], "speeds": design["speeds"], "method": design["method"],
            "all_margins_met": all_margins_met(design),
            "loops": [loop.to_dict() for loop in design["loops"]]}
    if "flown" in design:
        data["flown"] = design["flown"]
    from harness.atomic import null_if_not_finite

    return null_if_not_finite(data)  # a flown step that never settles has no settling time: null


def flown_agrees(design: dict) -> bool:
    """Every flown small step agrees with the design's prediction (False when none was flown)."""
    checks = design.get("flown", {}).get("checks", [])
    return bool(checks) and all(check["agrees"] for check in checks)


def all_margins_met(design: dict) -> bool:
    return all(loop.gain_margin_db >= MIN_GAIN_MARGIN_DB and loop.phase_margin_deg >= MIN_PHASE_MARGIN_DEG
               for loop in design["loops"])


def _plots(design: dict, folder: Path) -> None:
    import control
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(loop.loop for loop in design["loops"]))
    w = np.logspace(-2, 3, 2000)
    fig, axes = plt.subplots(2, len(names), figsize=(4 * len(names), 6), sharex=True)
    for col, name in enumerate(names):
        for loop in (d for d in design["loops"] if d.loop == name):
            response = siso_frequency_response(loop.loop_system, w)
            axes[0, col].semilogx(w, 20 * np.log10(np.abs(response)), label=f"{loop.speed:g} m/s")
            axes[1, col].semilogx(w, np.degrees(np.unwrap(np.angle(response))))
        axes[0, col].axhline(0.0, color="grey", lw=0.5)
        axes[1, col].axhline(-180.0, color="grey", lw=0.5)
        axes[0, col].set_title(name, fontsize=10)
        axes[1, col].set_xlabel("rad/s")
        axes[0, col].legend(fontsize=7)
    axes[0, 0].set_ylabel("|L| (dB)")
    axes[1, 0].set_ylabel("phase (deg)")
    fig.suptitle("Loop transfer functions, broken at the actuator (servo lag and one-sample delay included)")
    fig.tight_layout()
    fig.savefig(folder / "bode.png", dpi=110)
    plt.close(fig)

    horizons = {"roll": 3.0, "sideslip": 10.0, "lateral_accel": 5.0, "speed": 15.0, "altitude": 15.0}
    fig, axes = plt.subplots(1, len(names), figsize=(4 * len(names), 3.2))
    for col, name in enumerate(names):
        t = np.linspace(0.0, horizons.get(name, 10.0), 1500)
        for loop in (d for d in design["loops"] if d.loop == name):
            y = np.squeeze(control.step_response(loop.step_system, t).outputs)
            axes[col].plot(t, y, label=f"{loop.speed:g} m/s")
        axes[col].set_title(name, fontsize=10)
        axes[col].set_xlabel("s")
        axes[col].legend(fontsize=7)
    fig.suptitle("Unit command step responses (linear models)")
    fig.tight_layout()
    fig.savefig(folder / "step.png", dpi=110)
    plt.close(fig)


def _flown_markdown(flown: dict) -> list[str]:
    lines = ["## As designed and as flown", "",
             "The written gains flown in JSBSim at the backend's rate (`harness/airframe/flight_tests.py`): a "
             "small step of each loop's own command, its 10-90 % rise time, overshoot and settling (5 %) against "
             "the linear design's prediction sampled the same way; they agree when the rise time is within "
             "25 % and the overshoot within 10 points.", "",
             "| loop | speed | step | rise predicted / flown (s) | overshoot predicted / flown (%) | "
             "settling predicted / flown (s) | agrees |", "|---|---:|---:|---|---|---|:-:|"]
    for c in flown["checks"]:
        p, f = c["predicted"], c["flown"]
        lines.append(f"| {c['loop']} | {c['speed']:g} | {c['step']:g} | {p['rise_time_s']:.2f} / "
                     f"{f['rise_time_s']:.2f} | {p['overshoot_pct']:.0f} / {f['overshoot_pct']:.0f} | "
                     f"{p['settling_time_s']:.2f} / "
                     f"{f['settling_time_s']:.2f} | {'yes' if c['agrees'] else 'NO'} |")
    lines += ["", "Lateral acceleration of the ground track, as flown: the equivalent lag T_eq = integral of "
              "(1 - y/y_final) dt of a 0 -> 10 m/s^2 step and of a +10 -> -10 reversal, the largest sideslip "
              "during each, and the airframe's bounds on both: the time-optimal coordinated roll (full aileron "
              "toward the new bank, full aileron against it from the switch that stops the bank on target, "
              "rudder and elevator by the autopilot's laws), a_y = g tan(bank) of a level coordinated turn at "
              "each instant. flown / bound is how far the autopilot is from what the roll authority allows; "
              "below 1 the flown path beat the level-turn relation by keeping its load factor through the "
              "roll (a_y = n g sin(bank) with n > 1/cos(bank)), which the bound does not:", "",
              "| speed (m/s) | step T_eq (s) | step bound (s) | step / bound | step overshoot (%) | "
              "step max beta (deg) | reversal T_eq (s) | reversal bound (s) | reversal / bound | "
              "reversal max beta (deg) |", "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for row in flown["lateral"]:
        st, rv, sb, rb = row["step"], row["reversal"], row["step_bound"], row["reversal_bound"]
        lines.append(f"| {row['speed']:g} | {st['equivalent_lag_s']:.3f} | {sb['equivalent_lag_s']:.3f} | "
                     f"{st['equivalent_lag_s'] / sb['equivalent_lag_s']:.2f} | {st['overshoot_pct']:.0f} | "
                     f"{st['max_sideslip_deg']:.1f} | {rv['equivalent_lag_s']:.3f} | {rb['equivalent_lag_s']:.3f} | "
                     f"{rv['equivalent_lag_s'] / rb['equivalent_lag_s']:.2f} | {rv['max_sideslip_deg']:.1f} |")
    authority = flown.get("roll_authority")
    if authority:
        lines += ["", "Roll authority (a full-aileron coordinated roll from level flight; `airframe.json` "
                  "`roll_authority`, what the ideal aircraft of `harness validate`'s budget rolls with):", "",
                  "| speed (m/s) | roll rate (deg/s) | time constant (s) | roll acceleration (deg/s^2) |",
                  "|---:|---:|---:|---:|"]
        lines += [f"| {r['speed']:g} | {r['roll_rate_deg_s']:.0f} | {r['time_constant_s']:.3f} | "
                  f"{r['roll_accel_deg_s2']:.0f} |" for r in authority]
    return lines + [""]


def design_markdown(design: dict, command: str) -> str:
    lines = [f"# Autopilot design: {design['aircraft']}", "",
             f"Written by `{command}`. Trimmed and linearised with JSBSim (`FGLinearization`) at "
             f"{', '.join(f'{v:g}' for v in design['speeds'])} m/s; loops designed with python-control; every "
             f"loop checked with a {SERVO_TAU * 1000:.0f} ms first-order servo lag and a "
             f"{SAMPLE_DELAY * 1000:.1f} ms sample delay (2nd-order Pade) against GM >= {MIN_GAIN_MARGIN_DB:g} dB "
             f"and PM >= {MIN_PHASE_MARGIN_DEG:g} deg, with the loop broken at its actuator input.", "",
             "## Structure and methods", "",
             "- **Roll** (aileron): da = kp (phi_c - phi) - kd p, its zero kp / kd at a multiple of 1 / (the "
             "lag a full-rate roll is stopped with: servo + roll mode + one sample) and kd raised until the "
             "margins just hold (with a reserve of phase for the interconnect): a large bank change saturates "
             "the aileron toward the target and brakes on the line phi_c - phi = (kd / kp) p, as late as the "
             "margins allow.",
             "- **Sideslip** (rudder): dr = -(k_beta beta + k_int int(beta) + k_r (r - r_c) + k_da da_c), r_c = "
             "p tan(alpha) + (g/V) sin(phi) cos(theta) / cos(alpha) the yaw rate of a roll about the velocity "
             "and of the coordinated turn; k_beta, k_int, k_r by LQR on the lateral model with the roll loop "
             "closed and an integrator of sideslip appended (Bryson weights); k_da, the aileron-rudder "
             "interconnect, the value with the least sideslip in a full-aileron roll on the linear model among "
             "those that keep both loops' margins.",
             "- **Lateral acceleration**: bank command atan(a_y,c / g) as feed-forward plus an integral of "
             "(M a_y,c - a_y), M a first-order reference model with the feed-forward path's own equivalent lag, "
             "a_y the ground track's lateral acceleration (the horizontal specific force perpendicular to the "
             "ground velocity; V (r + beta') in the linear model); integral only. The integrator holds while "
             "the aircraft rolls faster than the design's hold rate, and while the bank limit clips and the "
             "error pushes further into it.",
             "- **Speed and altitude** (throttle and elevator together): one LQR servo with speed and altitude "
             "integrators, the TECS idea in state-feedback form; feed-forward of throttle, elevator, alpha "
             "and theta from trims, with turn compensation a + b (1/cos(phi + T p) - 1) fitted on level and "
             "turning trims (every frame, T the design's lead), the pitch-rate terms on q less the coordinated "
             "turn's Omega sin(phi) cos(theta), and a throttle-per-acceleration term for the a_x command.",
             "", "`bandwidth_rad_s` is the closed-loop -3 dB bandwidth of each loop's command response.", "",
             "## Margins at every grid point", "",
             "| loop | speed (m/s) | GM (dB) | PM (deg) | bandwidth (rad/s) | rise (s) | overshoot (%) | met |",
             "|---|---:|---:|---:|---:|---:|---:|:-:|"]
    for loop in design["loops"]:
        met = loop.gain_margin_db >= MIN_GAIN_MARGIN_DB and loop.phase_margin_deg >= MIN_PHASE_MARGIN_DEG
        lines.append(f"| {loop.loop} | {loop.speed:g} | {loop.gain_margin_db:.1f} | {loop.phase_margin_deg:.1f} | "
                     f"{loop.bandwidth_rad_s:.2f} | {loop.rise_time_s:.2f} | {loop.overshoot_pct:.1f} | "
                     f"{'yes' if met else 'NO'} |")
    lines += ["", f"All margins met: **{'yes' if all_margins_met(design) else 'no'}**.", ""]
    if "flown" in design:
        lines += _flown_markdown(design["flown"])
    lines += [
              "## Plots", "", "![Bode plots of every loop](bode.png)", "", "![Command step responses](step.png)", "",
              "## Files", "",
              "- `../Systems/autopilot-gains.xml`: the gain schedule (tables on airspeed, clamped beyond the grid) "
              "and the feed-forward tables; `../Systems/autopilot.xml` holds the control laws and reads them.",
              "- `design.json`: these figures, machine-readable.", ""]
    return "\n".join(lines)


def write_design(design: dict, aircraft_folder: Path, command: str) -> dict[str, Path]:
    """Write the gains file, design.json, design.md and plots; all or nothing."""
    aircraft_folder = Path(aircraft_folder)
    targets = {"gains": aircraft_folder / "Systems" / "autopilot-gains.xml",
               "design_json": aircraft_folder / "design" / "design.json",
               "report": aircraft_folder / "design" / "design.md",
               "bode": aircraft_folder / "design" / "bode.png",
               "step": aircraft_folder / "design" / "step.png"}
    with tempfile.TemporaryDirectory(prefix=".design-", dir=aircraft_folder) as tmp:
        staging = Path(tmp)
        (staging / "autopilot-gains.xml").write_text(gains_xml(design, command), encoding="utf-8")
        (staging / "design.json").write_text(json.dumps(design_json(design), indent=2) + "\n", encoding="utf-8")
        (staging / "design.md").write_text(design_markdown(design, command), encoding="utf-8")
        _plots(design, staging)
        for key, target in targets.items():
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staging / target.name, target)
    return targets
