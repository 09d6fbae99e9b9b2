"""The paper's claims against its own published data and the harness's measurements (``harness
paper-check DIR``).

DIR is the folder of the paper's published files (``evaluate/level{L}-{K}-{N}.csv``, ``result.xlsx``
with one logged trajectory per level, the variant runs under ``Additional Data and Analysis``).
Every figure in the table is computed from those files or measured by the harness; where the data
do not settle a parameter the table says so and shows the shipped policy at each candidate value.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from harness.airframe.model import coordinated_bank_deg
from harness.analysis.metrics import PAPER_SUCCESS
from harness.errors import InputError

TABLE3_STEPS = (100, 120, 140, 160)
TABLE3_TARGET_SPEED = (0.0, 0.0, 10.0, 15.0)


class PaperDataError(InputError):
    """A folder that is not the paper's published data (one line naming the missing file)."""


def evaluation_rates(folder: Path) -> dict[tuple[int, int], float]:
    """(level, k) -> success rate (%) counted from ``evaluate/level{L}-{K}-{N}.csv`` (env_done True)."""
    rates = {}
    for path in sorted((folder / "evaluate").glob("level*-*-*.csv")):
        match = re.fullmatch(r"level(\d)-(\d+)-(\d+)\.csv", path.name)
        if not match:
            continue
        with open(path, newline="") as handle:
            rows = list(csv.DictReader(handle))
        done = sum(row["env_done"].strip() == "True" for row in rows)
        rates[(int(match.group(1)), int(match.group(2)))] = 100.0 * done / len(rows)
    return rates


def trajectories(folder: Path) -> dict[int, dict]:
    """Per level: pursuer positions and velocities (steps, 3, 2), the target's positions (steps, 2),
    obstacle radii (from the column names), from ``result.xlsx``."""
    import openpyxl

    book = openpyxl.load_workbook(folder / "result.xlsx", read_only=True, data_only=True)
    out = {}
    for level in range(4):
        rows = list(book[f"Level{level}"].iter_rows(values_only=True))
        header = list(rows[0])
        data = np.array([[np.nan if v is None or isinstance(v, str) else float(v) for v in r[:len(header)]]
                         for r in rows[1:]], float)
        col = {name: k for k, name in enumerate(header) if name}
        filled = ~np.isnan(data[:, col["x_agent0"]])
        data = data[filled]
        pos = np.stack([data[:, [col[f"x_agent{i}"], col[f"y_agent{i}"]]] for i in range(3)], axis=1)
        vel = np.stack([data[:, [col[f"vx_agent{i}"], col[f"vy_agent{i}"]]] for i in range(3)], axis=1)
        target = data[:, [col["x_agent3"], col["y_agent3"]]]
        target_vel = data[:, [col["vx_agent3"], col["vy_agent3"]]]
        radii = sorted(float(name.rsplit("_", 1)[1]) for name in header if name and name.startswith("Ox_"))
        out[level] = {"pos": pos, "vel": vel, "target": target, "target_vel": target_vel, "radii": radii,
                      "rows": len(data)}
    return out


def variant_parameters(folder: Path) -> list[dict]:
    """The ``parameter_3`` rows of the variant runs (the environment settings they ran with)."""
    import openpyxl

    rows = []
    for path in sorted((folder / "Additional Data and Analysis" / "change parameters").glob("*.xlsx")):
        book = openpyxl.load_workbook(path, read_only=True, data_only=True)
        if "parameter" not in book.sheetnames:
            continue
        values = list(book["parameter"].iter_rows(values_only=True))
        rows.append({"file": path.name, "rows": [[v for v in r if v is not None] for r in values if any(r)]})
    return rows


def _reachable(v: np.ndarray, v_next: np.ndarray, ay_max: float, ax_max: float = 2.4, dt: float = 0.5,
               v_min: float = 20.0, v_max: float = 32.0, tol: float = 1e-6) -> np.ndarray:
    """Whether some (a_x, a_y) within the limits turns v into v_next under the point-mass update
    v' = sat[V_min, V_max](|v + a dt|) along v + a dt. With v + a dt = lam * unit(v_next), lam is
    |v_next| unless the speed saturated (then any lam <= V_min, or >= V_max); a_y = lam sin(d) / dt
    and a_x = (lam cos(d) - |v|) / dt, d the angle between v and v_next."""
    speed, speed_next = np.linalg.norm(v, axis=-1), np.linalg.norm(v_next, axis=-1)
    cos_d = (v * v_next).sum(-1) / (speed * speed_next)
    sin_d = np.sqrt(np.maximum(1.0 - cos_d ** 2, 0.0))
    lo = np.where(speed_next >= v_max - tol, v_max, np.where(speed_next <= v_min + tol, 0.0, speed_next))
    hi = np.where(speed_next <= v_min + tol, v_min, np.where(speed_next >= v_max - tol, np.inf, speed_next))
    with np.errstate(divide="ignore", invalid="ignore"):
        hi = np.minimum(hi, np.where(sin_d > 0, ay_max * dt / sin_d, np.inf))
        lo = np.maximum(lo, np.where(cos_d > 0, (speed - ax_max * dt) / cos_d, np.inf))
        hi = np.minimum(hi, np.where(cos_d > 0, (speed + ax_max * dt) / cos_d, -np.inf))
    return lo <= hi * (1 + 1e-9) + tol


def fit_logged_target(logs: dict, levels: tuple[int, ...] = (2, 3), dt: float = 0.5) -> dict:
    """The position update the logged target follows, fitted on the levels where it moves.

    Least squares of each step's displacement p(t+1) - p(t) on the logged velocities before and after
    the step: p(t+1) - p(t) = (c_0 v(t) + c_1 v(t+1)) dt. Returns the coefficients, the residuals of
    the fit and of the rounded rule (1, 2) (rms, median and largest, m, over all steps, and the
    number of steps the rounded rule misses by more than 0.1 m), and those of the paper's update
    (0, 1) for comparison.
    """
    from harness.world.rules import LOGGED_NEW_VELOCITY_WEIGHT

    rows, targets, steps = [], [], []
    for level in levels:
        pos, vel = logs[level]["target"], logs[level]["target_vel"]
        step = pos[1:] - pos[:-1]
        rows.append(np.stack([vel[:-1], vel[1:]], axis=-1).reshape(-1, 2) * dt)  # per axis: (v(t), v(t+1)) dt
        targets.append(step.reshape(-1))
        steps.append((vel[:-1], vel[1:], step))
    a, b = np.concatenate(rows), np.concatenate(targets)
    coef, *_ = np.linalg.lstsq(a, b, rcond=None)

    def residuals(c0: float, c1: float) -> dict:
        errors = np.concatenate([np.linalg.norm(d - (c0 * v0 + c1 * v1) * dt, axis=-1) for v0, v1, d in steps])
        return {"rms_m": float(np.sqrt((errors ** 2).mean())), "median_m": float(np.median(errors)),
                "max_m": float(errors.max()), "steps_over_0.1_m": int((errors > 0.1).sum()), "steps": int(errors.size)}

    return {"levels": list(levels), "coefficients": [float(c) for c in coef], "fit": residuals(*coef),
            "rule": [1.0, LOGGED_NEW_VELOCITY_WEIGHT], "rule_residual": residuals(1.0, LOGGED_NEW_VELOCITY_WEIGHT),
            "paper_residual": residuals(0.0, 1.0)}


def read_paper_data(folder: Path) -> tuple[dict, dict]:
    """The published figures :func:`check` reads: (success rates of ``evaluate/``, the logged
    trajectories of ``result.xlsx``), read whole so that a bad folder is refused before any work.

    Raises
    ------
    PaperDataError
        A file missing, unreadable or without the sheets, columns or rows the check reads (one line
        naming the folder and what is wrong).
    """
    import zipfile

    folder = Path(folder)
    if not folder.is_dir():
        raise PaperDataError(f"{folder}: no such folder (the paper's published data)")
    for needed in ("result.xlsx", "evaluate"):
        if not (folder / needed).exists():
            raise PaperDataError(f"{folder}: no {needed}; not the paper's published data folder")
    try:
        rates = evaluation_rates(folder)
    except (OSError, UnicodeDecodeError, csv.Error, KeyError, AttributeError, ZeroDivisionError) as error:
        raise PaperDataError(f"{folder / 'evaluate'}: not the paper's evaluation logs ({_why(error)})") from None
    missing = [f"level{level}-{k}-*.csv" for level in range(4) for k in (1, 5, 10) if (level, k) not in rates]
    if missing:
        raise PaperDataError(f"{folder / 'evaluate'}: no {missing[0]} (the paper's evaluation logs: levels 0-3 "
                             "at K = 1, 5, 10)")
    from openpyxl.utils.exceptions import InvalidFileException

    try:
        logs = trajectories(folder)
    except (OSError, zipfile.BadZipFile, InvalidFileException, KeyError, ValueError, IndexError,
            TypeError) as error:
        raise PaperDataError(f"{folder / 'result.xlsx'}: not the paper's trajectory workbook ({_why(error)})") from None
    if any(log["rows"] < 2 for log in logs.values()):
        raise PaperDataError(f"{folder / 'result.xlsx'}: a level's sheet holds fewer than two logged steps")
    return rates, logs


def _why(error: Exception) -> str:
    text = str(error).strip().splitlines()[0] if str(error).strip() else ""
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def check(folder: Path, measure: Optional[Callable[[str, dict], dict]] = None,
          data: Optional[tuple[dict, dict]] = None) -> dict:
    """The claims table: ``{"claims": [{"claim", "paper", "data", "harness", "verdict"}, ...]}``.

    ``measure(kind, options)`` supplies the harness's own figures (success rates of the shipped
    policy per level, on a backend or at a laser range; :func:`harness_measurements`); without it
    those cells say "not measured". ``data``: what :func:`read_paper_data` read from ``folder``.
    """
    folder = Path(folder)
    rates, logs = read_paper_data(folder) if data is None else data
    claims = []

    # Lateral acceleration the logged pursuer flights need, from their heading changes.
    needed = []
    for level, log in logs.items():
        heading = np.unwrap(np.arctan2(log["vel"][..., 1], log["vel"][..., 0]), axis=0)
        speed = np.linalg.norm(log["vel"], axis=-1)
        needed.append(np.abs(np.diff(heading, axis=0)) / 0.5 * speed[1:])
    ay = np.concatenate([n.ravel() for n in needed])
    ay_max, ay_p99 = float(ay.max()), float(np.percentile(ay, 99))
    bank = coordinated_bank_deg(ay_max)
    turn = measure("turn", {"speed": 20.0, "ay": 10.0}) if measure is not None else None
    claims.append({"claim": "a_y_max (Table 1) and its coordinated turn (14.3 deg, n 1.03)",
                   "paper": "2.5 m/s^2: bank 14.3 deg, n 1.03",
                   "data": f"logged turns need up to {ay_max:.2f} m/s^2 (99th percentile {ay_p99:.2f}): bank "
                           f"{bank:.1f} deg, n {1 / math.cos(math.radians(bank)):.2f}",
                   "harness": "preset paper-data flies a_y_max 10 m/s^2" + (
                       "" if turn is None else f"; JSBSim's steady 10 m/s^2 turn at 20 m/s: bank "
                       f"{turn['bank_deg']:.2f} deg (atan {turn['bank_theory_deg']:.2f}), n {turn['load_factor']:.3f} "
                       f"(1/cos {turn['load_factor_theory']:.3f}), radius {turn['radius']:.1f} m "
                       f"(V^2/a_y {turn['radius_theory']:.1f}); envelope R_min {turn['radius_min']:.1f} m"),
                   "verdict": "contradicted by the data" if ay_max > 2.5 * 1.5 else "consistent"})
    speeds = np.concatenate([np.linalg.norm(log["vel"], axis=-1).ravel() for log in logs.values()])
    claims.append({"claim": "minimum turn radius", "paper": "160 m (V_min^2 / 2.5)",
                   "data": f"{speeds.min() ** 2 / ay_max:.1f} m (V_min {speeds.min():.2f} m/s at the largest a_y)",
                   "harness": "40 m (paper-data preset)" + (
                       "" if turn is None else f"; JSBSim's envelope at 20 m/s: {turn['radius_min']:.1f} m"),
                   "verdict": "contradicted by the data"})
    radii = sorted(r for log in logs.values() for r in log["radii"])
    claims.append({"claim": "obstacle radii", "paper": "50-100 m",
                   "data": f"{radii[0]:.1f}-{radii[-1]:.1f} m over the four logged levels",
                   "harness": "40-80 m (paper-data preset)",
                   "verdict": "contradicted by the data" if radii[0] < 50 else "consistent"})
    lengths = [log["rows"] - 1 for log in logs.values()]
    claims.append({"claim": "maximum steps per level (Table 3; the text says 200 for level 3)",
                   "paper": " / ".join(str(s) for s in TABLE3_STEPS),
                   "data": " / ".join(str(n) for n in lengths) + " steps in the logged trajectories",
                   "harness": " / ".join(str(s) for s in TABLE3_STEPS) + " (Table 3)",
                   "verdict": "the logs do not settle it (a logged episode may end early)"})
    laser = {"claim": "laser range", "paper": "160 m (Table 1)",
             "data": "not in the main run's sheets; the two variant runs list L_sensor among the settings they "
                     "changed (200 and 150 m)", "harness": "not measured", "verdict": "not settled by the data"}
    if measure is not None:
        cells = [f"L {value:g} m: {measure('laser', {'laser_range': value})['success@10']:.1f} %"
                 for value in (150.0, 160.0, 200.0)]
        laser["harness"] = "shipped policy, level 3 success@10: " + ", ".join(cells)
    claims.append(laser)
    # Logged pursuers against the point-mass equations, measured from positions: is there a command
    # within the limits that the update turns into each logged step?
    residual, infeasible, steps = 0.0, {"paper-table": 0, "paper-data": 0}, 0
    for log in logs.values():
        pos, vel = log["pos"], log["vel"]
        residual = max(residual, float(np.abs(pos[1:] - pos[:-1] - vel[1:] * 0.5).max()))
        implied = (pos[1:] - pos[:-1]) / 0.5  # v(t+1) as the positions say
        steps += implied[1:].shape[0] * implied.shape[1]
        for preset, ay_limit in (("paper-table", 2.5), ("paper-data", 10.0)):
            infeasible[preset] += int((~_reachable(implied[:-1], implied[1:], ay_limit)).sum())
    claims.append({"claim": "pursuers follow the point-mass update p(t+1) = p(t) + v(t+1) dt within the limits",
                   "paper": "eqs. 5-8, a_x 2.4, a_y 2.5 m/s^2, 20-32 m/s",
                   "data": f"largest position residual {residual:.2e} m; steps no command within the limits "
                           f"reaches (from positions): {infeasible['paper-table']} of {steps} with a_y_max 2.5, "
                           f"{infeasible['paper-data']} with a_y_max 10",
                   "harness": "the point mass replays them exactly (tests/test_paper_data.py)",
                   "verdict": "consistent with a_y_max 10, not 2.5" if infeasible["paper-data"] == 0 < infeasible[
                       "paper-table"] else "see the counts"})
    # Logged targets against their level's limits, from positions.
    for level, log in logs.items():
        if level < 2:
            continue
        implied = (log["target"][1:] - log["target"][:-1]) / 0.5
        sp = np.linalg.norm(implied, axis=-1)[1:]
        accel = np.abs((implied[1:] - implied[:-1]) / 0.5)
        limit = TABLE3_TARGET_SPEED[level]
        columns = np.linalg.norm(log["target_vel"], axis=-1)[1:]
        claims.append({"claim": f"level {level} target within its limits (speed {limit:g} m/s, 3 m/s^2 per axis)",
                       "paper": f"V_tar_max {limit:g} m/s, a_tar_max 3 m/s^2",
                       "data": f"speed from positions max {sp.max():.2f}, median {np.median(sp):.2f} m/s (the "
                               f"velocity columns say max {columns.max():.2f}, median {np.median(columns):.2f}); "
                               f"acceleration per axis max {accel.max():.2f} m/s^2",
                       "harness": "the world enforces both (the paper's per-axis rule by default)",
                       "verdict": "consistent" if sp.max() <= limit + 0.05 and accel.max() <= 3.05 else
                                  "the logged target exceeds its limits"})
    # The update the logged target positions follow, and what the shipped pursuers score against it.
    fitted = fit_logged_target(logs)
    rule, paper_rule = fitted["rule_residual"], fitted["paper_residual"]
    against = "not measured"
    if measure is not None:
        cells = []
        for level in (2, 3):
            m = measure("success", {"level": level, "backend": "pointmass", "target_kinematics": "logged"})
            cells.append(f"level {level}: {m['success@1']:.1f} / {m['success@5']:.1f} / {m['success@10']:.1f}")
        against = ("shipped policy against a target moved that way (params.target_kinematics: logged), "
                   "success@1 / @5 / @10 (%): " + "; ".join(cells) + f" ({m['episodes']} episodes a level; "
                   "the paper's table: level 2 84.0 / 82.1 / 75.2, level 3 80.5 / 75.4 / 69.2)")
    c0, c1 = fitted["coefficients"]
    claims.append({"claim": "the logged target's position update (levels 2-3)",
                   "paper": "p(t+1) = p(t) + v(t+1) dt (as the UAVs')",
                   "data": f"least squares p(t+1) - p(t) = ({c0:.3f} v(t) + {c1:.3f} v(t+1)) dt, rms residual "
                           f"{fitted['fit']['rms_m']:.3f} m; the rule (v(t) + 2 v(t+1)) dt: median "
                           f"{rule['median_m']:.3f} m, rms {rule['rms_m']:.3f} m, {rule['steps_over_0.1_m']} of "
                           f"{rule['steps']} steps off by more than 0.1 m (largest {rule['max_m']:.2f} m); the paper's "
                           f"update: rms {paper_rule['rms_m']:.2f} m, largest {paper_rule['max_m']:.2f} m",
                   "harness": against,
                   "verdict": ("the logged target moves about three times as far as its velocity: "
                               "p(t+1) = p(t) + (v(t) + 2 v(t+1)) dt")
                   if rule["median_m"] < 0.01 and paper_rule["rms_m"] > 10 * rule["rms_m"] else "see the fit"})
    # Success rates.
    for level in range(4):
        data = " / ".join(f"{rates.get((level, k), math.nan):.1f}" for k in (1, 5, 10))
        harness = "not measured"
        paper = [100 * v for v in PAPER_SUCCESS[level]]
        matches = all(abs(rates.get((level, k), math.nan) - paper[i]) < 0.05 for i, k in enumerate((1, 5, 10)))
        verdict = "the CSVs match the paper" if matches else "the CSVs differ from the paper"
        if measure is not None:
            parts = []
            for backend in ("pointmass", "jsbsim"):
                m = measure("success", {"level": level, "backend": backend})
                parts.append(f"{backend} {m['success@1']:.1f} / {m['success@5']:.1f} / {m['success@10']:.1f} "
                             f"({m['episodes']} episodes)")
            harness = "shipped policy: " + "; ".join(parts)
        claims.append({"claim": f"level {level} success@1 / @5 / @10 (%)",
                       "paper": " / ".join(f"{100 * v:.1f}" for v in PAPER_SUCCESS[level]), "data": data,
                       "harness": harness, "verdict": verdict})
    return {"folder": str(folder), "claims": claims}


def harness_measurements(policy: str, episodes: int, jsbsim_episodes: int) -> Callable[[str, dict], dict]:
    """The harness's own figures for :func:`check`: the policy's success per level and backend
    (seeds 10^6 L; ``episodes`` on the point mass, ``jsbsim_episodes`` on JSBSim), at level 3 with
    another laser range, and one steady JSBSim turn beside the airframe's envelope."""
    from harness.analysis.metrics import summarise
    from harness.policies.actors import load_policy, with_policy_observation
    from harness.rollout.runner import run_episodes
    from harness.world.scenario import load_scenario

    def measure(kind: str, options: dict) -> dict:
        if kind == "turn":  # one steady JSBSim turn and the airframe's envelope at that speed
            from harness.airframe.model import turn_envelope
            from harness.analysis.turn_sweep import jsbsim_turn_sweep

            scenario = load_scenario("level0")
            (point,) = jsbsim_turn_sweep(scenario.jsbsim, [options["speed"]], [options["ay"]], home=scenario.home)
            (envelope,) = turn_envelope(scenario.jsbsim.aircraft, [options["speed"]])
            return {**point, "radius_min": envelope["radius_min"]}
        if kind == "laser":
            scenario = load_scenario({"name": "level3", "level": 3, "params": {"laser_range": options["laser_range"]}})
            n, backend, level = episodes, "pointmass", 3
        else:
            level, backend = options["level"], options["backend"]
            scenario = load_scenario(f"level{level}")
            if "target_kinematics" in options:  # the same level with another target update
                scenario = load_scenario({**scenario.model_dump(exclude_none=True),
                                          "params": {**scenario.params.model_dump(exclude_none=True),
                                                     "target_kinematics": options["target_kinematics"]}})
            n = episodes if backend == "pointmass" else jsbsim_episodes
        scenario = with_policy_observation(scenario, policy)  # a transfer policy's layout, as every command
        summary = summarise(run_episodes(scenario, load_policy(policy, scenario), n, seed=1_000_000 * level,
                                         backend=backend), 1.0)
        return {"episodes": n, **{f"success@{k}": summary[f"success@{k}"]["rate"] * 100 for k in (1, 5, 10)}}

    return measure


def claims_markdown(result: dict) -> str:
    lines = ["| claim | paper | data | harness | verdict |", "|---|---|---|---|---|"]
    for c in result["claims"]:
        lines.append("| " + " | ".join(str(c[k]).replace("|", "/") for k in ("claim", "paper", "data", "harness",
                                                                              "verdict")) + " |")
    return "\n".join(lines) + "\n"
