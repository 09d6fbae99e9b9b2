"""Sim-to-sim validation: the same episodes on the point mass and on JSBSim, paired, with the
coordinated-turn assumptions checked on the aircraft's record (``harness validate``).

For every scenario, every backend flies the same episode seeds (so the same initial states and
obstacles), recorded; the paired outcomes give the success difference with a paired interval and
the exact McNemar test (the outcomes are paired: an unpaired two-proportion test is the wrong one);
the JSBSim run record gives how the aircraft tracked the point mass's commands and whether its turns
were the coordinated turns the paper assumes. Sinks read the records only.
"""

from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from harness.airframe.model import coordinated_bank_deg, coordinated_roll_deg
from harness.analysis.metrics import SUCCESS_KS

# The loss budget's chain, from the paper's model to the 6-DoF aircraft: each step's paired difference
# on the same episodes is what that step of realism costs (docs/validation.md, "The loss budget").
BUDGET_CHAIN = ("pointmass", "continuous", "ideal", "reduced", "jsbsim")
BUDGET_STEPS = {
    ("pointmass", "continuous"): "the paper's discrete update (the command held and integrated at 60 Hz)",
    ("continuous", "ideal"): "the airframe's roll authority (a coordinated turn whose bank moves time-optimally "
                             "within the measured roll rate and acceleration)",
    ("ideal", "reduced"): "the autopilot (the aircraft-plus-autopilot a_y and speed response, calibrated on JSBSim)",
    ("reduced", "jsbsim"): "the rest of the 6-DoF aircraft (what the reduced-order model leaves out)",
    ("ideal", "jsbsim"): "the autopilot and the rest of the 6-DoF aircraft",
    ("continuous", "reduced"): "the airframe's roll authority and the autopilot (no roll authority measured)",
    ("continuous", "jsbsim"): "the airframe's roll authority, the autopilot and the rest of the 6-DoF aircraft",
}
PARITY_POINTS = 5.0  # |success difference| allowed, percentage points
BANK_TOLERANCE_DEG = 2.0
LOAD_TOLERANCE = 0.03


def newcombe_paired_interval(both: int, b_only: int, a_only: int, neither: int,
                             confidence: float = 0.95) -> tuple[float, float]:
    """Newcombe's hybrid score interval (method 10 of his 1998 paper on paired data) for the paired
    difference rate(b) - rate(a).

    The Wilson intervals of the two rates, combined with the phi correlation of the 2 x 2 table (0
    where a margin is empty), its numerator AD - BC reduced by n/2 where it exceeds that and taken
    as 0 between 0 and n/2 (Newcombe's correction; without it a table with no discordant pair has
    phi = 1 and an interval of width 0, which would read as parity from six concordant episodes); it
    stays inside [-1, 1] and holds its coverage at small n, where Wald's does not.
    """
    from harness.analysis.metrics import wilson_interval

    n = both + b_only + a_only + neither
    if n == 0:
        return -1.0, 1.0
    p1, p2 = (both + b_only) / n, (both + a_only) / n
    l1, u1 = wilson_interval(both + b_only, n, confidence)
    l2, u2 = wilson_interval(both + a_only, n, confidence)
    margins = (both + b_only) * (a_only + neither) * (both + a_only) * (b_only + neither)
    excess = both * neither - b_only * a_only
    excess = excess - n / 2.0 if excess > n / 2.0 else (excess if excess < 0 else 0.0)
    phi = excess / math.sqrt(margins) if margins else 0.0
    theta = p1 - p2
    low = theta - math.sqrt(max((p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2, 0.0))
    high = theta + math.sqrt(max((u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2, 0.0))
    return max(low, -1.0), min(high, 1.0)


def parity_verdict(ci_low: float, ci_high: float, margin_points: float = PARITY_POINTS) -> str:
    """Equivalence from the paired 95 % interval of the difference: 'holds' when it lies inside
    +-margin, 'fails' when it lies wholly outside, 'inconclusive' otherwise (a McNemar p >= 0.05 is
    absence of evidence, never agreement)."""
    margin = margin_points / 100.0
    if -margin <= ci_low and ci_high <= margin:
        return "holds"
    if ci_low > margin or ci_high < -margin:
        return "fails"
    return "inconclusive"


def paired_success(a: Sequence[dict], b: Sequence[dict], k: int,
                   names: tuple[str, str] = ("pointmass", "jsbsim")) -> dict:
    """Paired outcomes of the same episodes on two backends, ``a`` and ``b`` (named by ``names``).

    ``a``, ``b``: the backends' names; ``n``: the pairs counted; ``both``, ``a_only``, ``b_only``,
    ``neither``: the counts; ``difference`` = rate(b) - rate(a); ``ci_low``/``ci_high``: Newcombe's
    hybrid score 95 % interval for the paired difference (:func:`newcombe_paired_interval`);
    ``mcnemar_p``: exact McNemar test (two-sided binomial test of the discordant pairs, 1 when
    none); ``parity``: :func:`parity_verdict` of the interval. The point mass vs JSBSim pair also
    keeps the keys ``pointmass_only`` and ``jsbsim_only``.

    Copies of one episode are not a sample: the counts and statistics are over the distinct pairs
    (the first of each set of copies). Where every pair is a copy of one (a fixed initial state and
    no random element), ``deterministic`` is true, ``difference`` is that episode's, and the
    interval, p-value and parity verdict are None.
    """
    from scipy.stats import binomtest

    from harness.analysis.metrics import episode_fingerprint

    if [e["seed"] for e in a] != [e["seed"] for e in b]:
        raise ValueError("paired episodes must have the same seeds in the same order")
    first: dict = {}
    for x, y in zip(a, b):
        first.setdefault((episode_fingerprint(x), episode_fingerprint(y)), (x, y))
    pairs = list(first.values())
    key = f"success@{k}"
    both = sum(x[key] and y[key] for x, y in pairs)
    a_only = sum(x[key] and not y[key] for x, y in pairs)
    b_only = sum(y[key] and not x[key] for x, y in pairs)
    n = len(pairs)
    neither = n - both - a_only - b_only
    out = {"a": names[0], "b": names[1], "n": n, "deterministic": n == 1 and len(a) > 1,
           "both": both, "a_only": a_only, "b_only": b_only, "neither": neither}
    if names == ("pointmass", "jsbsim"):
        out.update(pointmass_only=a_only, jsbsim_only=b_only)
    out["difference"] = (b_only - a_only) / n if n else 0.0
    if n <= 1:  # one episode (or copies of one): nothing to infer from
        out.update(ci_low=None, ci_high=None, mcnemar_p=None, parity=None)
        return out
    discordant = a_only + b_only
    p = binomtest(b_only, discordant, 0.5).pvalue if discordant else 1.0
    low, high = newcombe_paired_interval(both, b_only, a_only, neither)
    out.update(ci_low=low, ci_high=high, mcnemar_p=float(p), parity=parity_verdict(low, high))
    return out


def tracking(frame) -> dict:
    """How the aircraft flew the commands, from a JSBSim run record (a pandas frame of its rows).

    Over the UAV rows with a command: ``ay`` and ``ax`` (commanded vs achieved: ``rms_error``,
    ``bias``, ``best_lag_steps`` aligning achieved to commanded); ``bank`` against atan(a_y/g) and
    ``load_factor`` against 1/cos(bank), in steady segments (the a_y command constant within
    ``STEADY_TOLERANCE`` over >= 3 steps, the last of them) and in all steps; ``speed_error`` and
    ``altitude_error`` (RMS); ``stall_margin_deg`` (minimum, 5th percentile); ``saturated_fraction``;
    ``ay_at_limit_fraction``
    and ``ay_reversal_fraction`` (the commands' share at the a_y limit and of sign reversals).
    """
    flown, previous = commanded_rows(frame)
    out: dict = {"steps": int(len(flown))}
    for axis in ("ay", "ax"):
        out[axis] = command_tracking(flown, axis)
    # The aircraft bank is positive right; the arena's a_y positive left: a left turn banks negative.
    ay = flown["ay_achieved"].to_numpy()
    bank = flown["bank_deg"].to_numpy()
    expected_bank = coordinated_roll_deg(ay)
    load = flown["load_factor"].to_numpy()
    expected_load = 1.0 / np.cos(np.radians(bank))
    steady = _steady(flown)
    out["bank"] = {
        "steady_median_abs_error_deg": _median_abs(bank - expected_bank, steady),
        "all_median_abs_error_deg": _median_abs(bank - expected_bank, np.ones_like(steady)),
        "steady_steps": int(steady.sum()),
    }
    out["load_factor"] = {
        "steady_median_abs_error": _median_abs(load - expected_load, steady),
        "all_median_abs_error": _median_abs(load - expected_load, np.ones_like(steady)),
    }
    out["speed_error_rms"] = float(np.sqrt(np.nanmean((flown["airspeed"] - flown["speed"]) ** 2)))
    out["altitude_error_rms_m"] = float(np.sqrt(np.nanmean(flown["altitude_error_m"] ** 2)))
    margin = flown["stall_margin_deg"].to_numpy()
    out["stall_margin_deg"] = {"min": float(np.nanmin(margin)), "p5": float(np.nanpercentile(margin, 5))}
    out["saturated_fraction"] = float((flown["saturated"].fillna("") != "").mean())
    limit = np.abs(flown["ay_cmd"].to_numpy()) >= 0.999 * np.nanmax(np.abs(flown["ay_cmd"].to_numpy()))
    out["ay_at_limit_fraction"] = float(limit.mean())
    reversal = np.sign(previous) * np.sign(flown["ay_cmd"].to_numpy()) < 0
    out["ay_reversal_fraction"] = float(reversal.mean())
    return out


def command_tracking(flown, axis: str = "ay") -> dict:
    """How the step-mean achieved ``axis`` (``ay`` or ``ax``) follows its command over commanded rows
    (:func:`commanded_rows`): ``rms_error``, ``bias`` (achieved minus commanded) and ``best_lag_steps``."""
    cmd, ach = flown[f"{axis}_cmd"].to_numpy(), flown[f"{axis}_achieved"].to_numpy()
    ok = np.isfinite(ach)
    return {"rms_error": float(np.sqrt(np.mean((ach[ok] - cmd[ok]) ** 2))), "bias": float(np.mean(ach[ok] - cmd[ok])),
            "best_lag_steps": _best_lag(flown, axis)}


def commanded_rows(frame):
    """A record's UAV rows that carry a command, sorted by episode, vehicle and step, and each one's
    previous a_y command in its episode (NaN on the first): what the tracking and style figures read."""
    uavs = frame[frame["vehicle"] != "target"].sort_values(["episode", "vehicle", "step"])
    flown = uavs[uavs["ay_cmd"].notna()]
    previous = uavs.groupby(["episode", "vehicle"], observed=True)["ay_cmd"].shift(1).loc[flown.index].to_numpy()
    return flown, previous


def flight_style(scenario, folder: Path) -> dict:
    """How a policy flies on one backend, from its run in ``folder`` (episodes.jsonl and steps.parquet).

    ``ay_command_p95`` (m/s^2, of |a_y| commanded) and ``bank_needed_p95_deg`` (atan(|a_y|/g) of the
    achieved a_y: the bank a coordinated turn of it needs, comparable across backends), the share of
    steps that reverse the a_y command's sign by more than a_y_max (``hard_reversal_fraction``), the
    obstacles' clearance (per episode the least distance from a UAV to an obstacle surface, its
    ``median`` and ``p10`` over the episodes, m; the obstacles are redrawn from each episode's seed;
    null without obstacles), and the steps to success (``median`` over the successful episodes).
    """
    import pandas as pd

    from harness.world.scenario import resolve_params

    params = resolve_params(scenario)
    frame = pd.read_parquet(folder / "steps.parquet")
    flown, previous = commanded_rows(frame)
    uavs = frame[frame["vehicle"] != "target"]
    ay_cmd, ay = flown["ay_cmd"].to_numpy(), flown["ay_achieved"].to_numpy()
    hard = (np.sign(previous) * np.sign(ay_cmd) < 0) & (np.abs(ay_cmd - previous) > params.ay_max)
    episodes = read_episodes(folder)
    least = obstacle_clearances(scenario, episodes, uavs)
    clearance = None if least is None else {"median": float(np.median(least)), "p10": float(np.percentile(least, 10))}
    successes = [e["steps"] for e in episodes if e["outcome"] == "success"]
    return {"ay_command_p95": float(np.nanpercentile(np.abs(ay_cmd), 95)),
            "bank_needed_p95_deg": coordinated_bank_deg(np.nanpercentile(np.abs(ay[np.isfinite(ay)]), 95)),
            "hard_reversal_fraction": float(hard.mean()), "obstacle_clearance_m": clearance,
            "steps_to_success": {"median": float(np.median(successes)) if successes else None}}


def obstacle_clearances(scenario, episodes: list[dict], uavs) -> Optional[list[float]]:
    """Per episode, the least distance (m) from a UAV's recorded position to an obstacle's surface, the
    obstacles redrawn from the episode's seed as the world drew them; None for a scenario without any."""
    from harness.world.proximity import obstacle_gaps
    from harness.world.rules import VecWorld
    from harness.world.scenario import resolve_params

    if resolve_params(scenario).obstacle_count == 0 and not scenario.obstacles:
        return None
    world = VecWorld(scenario, len(episodes), seed=0)
    world.reset(episode_ids=[e["seed"] for e in episodes])  # episode j's geometry is drawn from its seed alone
    least = []
    for env, episode in enumerate(episodes):
        points = uavs.loc[uavs["episode"] == episode["episode"], ["x", "y"]].to_numpy()
        least.append(float(obstacle_gaps(points[None], world.obstacles[env][None]).min()))  # the world's rule
    return least


STEADY_TOLERANCE = 0.5  # m/s^2: a learned policy's command is never exactly constant


def _steady(flown) -> np.ndarray:
    """Rows whose a_y command is within ``STEADY_TOLERANCE`` of the two before it (the same vehicle
    and episode): the last step of a steady segment of >= 3 steps."""
    groups = flown.groupby(["episode", "vehicle"], observed=True)["ay_cmd"]
    same1 = ((flown["ay_cmd"] - groups.shift(1)).abs() <= STEADY_TOLERANCE).to_numpy()
    same2 = ((flown["ay_cmd"] - groups.shift(2)).abs() <= STEADY_TOLERANCE).to_numpy()
    return same1 & same2


def _median_abs(values: np.ndarray, mask: np.ndarray) -> Optional[float]:
    chosen = np.abs(values[mask & np.isfinite(values)])
    return float(np.median(chosen)) if len(chosen) else None


def _best_lag(flown, axis: str, max_lag: int = 4) -> int:
    """The shift (in decision steps) of the achieved series that best matches the command."""
    errors = []
    for lag in range(max_lag + 1):
        shifted = flown.groupby(["episode", "vehicle"], observed=True)[f"{axis}_achieved"].shift(-lag)
        diff = (shifted - flown[f"{axis}_cmd"]).to_numpy()
        errors.append(np.nanmean(diff**2))
    return int(np.nanargmin(errors))


def parity_row(name: str, paired: dict, k: int) -> dict:
    """The success-parity check of one pair at one k: the equivalence rule, or the deterministic
    episode stated (``verdict``: holds, fails, inconclusive or deterministic)."""
    check = f"{name}: success parity (success@{k}, {paired['b']} - {paired['a']})"
    threshold = f"95 % paired interval inside +-{PARITY_POINTS:g} points"
    if paired["parity"] is None:
        return {"check": check, "threshold": threshold, "holds": None, "verdict": "deterministic",
                "measured": f"{paired['difference'] * 100:+.0f} points on one distinct episode "
                            f"(copies of it: no interval)"}
    return {"check": check, "threshold": threshold,
            "measured": f"{paired['difference'] * 100:+.1f} points [{paired['ci_low'] * 100:+.1f}, "
                        f"{paired['ci_high'] * 100:+.1f}] over {paired['n']} episodes, McNemar p = "
                        f"{paired['mcnemar_p']:.3g}",
            "holds": {"holds": True, "fails": False}.get(paired["parity"]), "verdict": paired["parity"]}


def verdicts(scenarios: list[dict], sweep: Optional[list[dict]] = None) -> list[dict]:
    """The report's checks: {check, threshold, measured, holds} (holds None where no threshold
    applies: the measurement is stated, not judged)."""
    rows = []
    for entry in scenarios:
        name, track = entry["scenario"], entry.get("tracking")
        for pair_key in ("paired", "paired_reduced"):
            for k in SUCCESS_KS:
                if pair_key in entry:
                    rows.append(parity_row(name, entry[pair_key][f"success@{k}"], k))
        if track is not None:
            bank = track["bank"]["steady_median_abs_error_deg"]
            load = track["load_factor"]["steady_median_abs_error"]
            rows.append(
                {
                    "check": f"{name}: coordinated turn, bank vs atan(a_y/g) in steady turns",
                    "threshold": f"median abs(error) <= {BANK_TOLERANCE_DEG:g} deg",
                    "measured": "no steady segment" if bank is None else f"{bank:.2f} deg",
                    "holds": None if bank is None else bool(bank <= BANK_TOLERANCE_DEG),
                }
            )
            rows.append(
                {
                    "check": f"{name}: coordinated turn, load factor vs 1/cos(bank) in steady turns",
                    "threshold": f"median abs(error) <= {LOAD_TOLERANCE:g}",
                    "measured": "no steady segment" if load is None else f"{load:.3f}",
                    "holds": None if load is None else bool(load <= LOAD_TOLERANCE),
                }
            )
            rows.append(
                {
                    "check": f"{name}: transient a_y tracking (step means)",
                    "threshold": "stated, not judged",
                    "measured": f"RMS error {track['ay']['rms_error']:.2f} m/s^2, bias {track['ay']['bias']:+.2f}, "
                    f"best lag {track['ay']['best_lag_steps']} steps",
                    "holds": None,
                }
            )
            rows.append(
                {
                    "check": f"{name}: stall margin",
                    "threshold": "> 0 deg at every step",
                    "measured": f"min {track['stall_margin_deg']['min']:.2f} deg",
                    "holds": bool(track["stall_margin_deg"]["min"] > 0.0),
                }
            )
    for point in sweep or []:
        rows.append(
            {
                "check": f"turn radius at {point['speed']:g} m/s, a_y {point['ay']:g} m/s^2",
                "threshold": "within 5 % of V^2/a_y",
                "measured": f"{point['radius_error'] * 100:+.2f} %",
                "holds": bool(abs(point["radius_error"]) <= 0.05),
            }
        )
    return rows


def fly_backend(
    scenario,
    bundle,
    episodes: int,
    seed: int,
    backend: str,
    folder: Path,
    progress=None,
    policy: str = "scripted",
    workers: int = 1,
    ray: Optional[str] = None,
    resume: bool = False,
    target_from: Optional[str] = None,
) -> dict:
    """One scenario on one backend, recorded (``target_from``: the policy folder whose learned target
    flies, None for the bundle's own): writes episodes.jsonl, steps.parquet, summary.json
    (as ``harness evaluate --record`` does) and returns (summary, episodes). ``policy`` is the
    bundle's specification ('scripted' or its folder): workers (``workers`` > 1, or Ray) load it
    themselves. The folder is a resumable run (``harness.rollout.runs``): ``resume`` continues it.

    Raises
    ------
    harness.rollout.runs.RunError
        ``resume`` and the folder holds another run; or episodes failed twice (the message says which).
    """
    import time

    from harness.analysis.metrics import run_header, summarise
    from harness.atomic import write_json
    from harness.rollout.runs import RunError, RunSpec, check_resume, finish_folder, fly_run

    spec = RunSpec(scenario, policy, backend, seed, target_from=target_from, record=True)
    identity = spec.identity("validate", episodes, bundle.name)
    folder.mkdir(parents=True, exist_ok=True)
    if resume and (folder / "run.json").exists():
        check_resume(folder, identity)
    else:
        resume = False  # nothing of this part flew yet
    start = time.perf_counter()
    outcome = fly_run(spec, episodes, folder, workers, ray, resume, identity, progress=progress)
    if outcome.errors:
        first = outcome.errors[0]
        raise RunError(f"{folder}: {sum(len(e['episodes']) for e in outcome.errors)} episodes failed twice (first: "
                       f"episode {first['episodes'][0]}: {first['error']}); fly them with --resume")
    summary = {
        **run_header(scenario, bundle.name, backend, seed),
        **summarise(outcome.results, time.perf_counter() - start),
        "record": "steps.parquet",
    }
    finish_folder(folder, outcome, bundle.name)
    write_json(folder / "summary.json", summary)
    return {"summary": summary, "episodes": outcome.results}


def backends_for(scenario) -> tuple[str, ...]:
    """The backends of the loss budget's chain (``BUDGET_CHAIN``) the scenario's airframe has the data
    for, in its order: the point mass, the point mass in continuous time, the ideal aircraft (where
    airframe.json has the roll authority), the reduced-order model (where the aircraft has one) and JSBSim."""
    from harness.airframe.facts import read_facts, roll_authority
    from harness.dynamics.reduced import model_path

    aircraft = scenario.jsbsim.aircraft
    present = {"pointmass", "continuous", "jsbsim"}
    if read_facts(aircraft).get("roll_authority"):
        roll_authority(aircraft)  # a malformed table is refused here, before anything flies
        present.add("ideal")
    if model_path(aircraft).is_file():
        present.add("reduced")
    return tuple(b for b in BUDGET_CHAIN if b in present)


def loss_budget(flown: dict[str, list[dict]]) -> dict:
    """The loss budget of one scenario: per consecutive pair of the chain's backends flown (``flown``:
    backend -> its episodes, the same seeds on each), the paired success difference at each k with its
    Newcombe interval (``steps``: ``from``, ``to``, ``meaning``, ``success@k`` = :func:`paired_success`
    with ``a`` the step's start), and the whole, point mass to JSBSim (``total``). Where no episode is a
    copy of another (every backend's episodes distinct, so each pair's counts are over the same
    episodes) the steps add up to the total exactly, each episode's outcome telescoping; each has its
    own interval."""
    chain = [b for b in BUDGET_CHAIN if b in flown]
    steps = []
    for a, b in zip(chain, chain[1:]):
        steps.append({"from": a, "to": b, "meaning": BUDGET_STEPS.get((a, b), f"{a} to {b}"),
                      **{f"success@{k}": paired_success(flown[a], flown[b], k, names=(a, b)) for k in SUCCESS_KS}})
    total = {f"success@{k}": paired_success(flown[chain[0]], flown[chain[-1]], k, names=(chain[0], chain[-1]))
             for k in SUCCESS_KS}
    return {"chain": chain, "steps": steps, "total": total}


def envelope_verdicts(envelope: list[dict], ay_max: float) -> list[dict]:
    """The turn envelope: a_y_max reachable in a steady level turn at every speed, with stall margin."""
    rows = []
    need = coordinated_bank_deg(ay_max)
    for row in envelope:
        rows.append(
            {
                "check": f"turn envelope at {row['speed']:g} m/s: a_y_max {ay_max:g} m/s^2 reachable",
                "threshold": f"largest trimmed bank >= {need:.1f} deg and stall margin > 0",
                "measured": f"largest bank {row['max_bank_deg']:g} deg, stall margin {row['stall_margin_deg']:.1f} deg"
                            if row["max_bank_deg"] > 0 else "no steady turn trims at this speed",
                "holds": bool(row["max_bank_deg"] >= need and row["stall_margin_deg"] > 0),
            }
        )
    return rows


def envelope_exceedance_verdict(scenario: str, exceeded: list[str]) -> dict:
    """A scenario's envelope against the airframe's measured one (``airframe.json``), as checked before
    flying: holds when nothing was exceeded; lists what was (flown with --allow-envelope-exceedance)."""
    return {"check": f"{scenario}: its envelope inside the airframe's (level trim at V_min and V_max, a_y_max "
                     "within the steepest steady bank)",
            "threshold": "no exceedance (harness.airframe.envelope)",
            "measured": "; ".join(exceeded) if exceeded else "none",
            "holds": not exceeded}


TURN_SWEEP_AY = (2.5, 10.0)  # m/s^2: Table 1's a_y_max and the paper-data preset's
STEP_SAMPLE_HZ = 10.0  # the turn sweep's step responses, as the report plots them


def validation_episodes(matchups: list, episodes: int, sweeps: Sequence[tuple[str, Sequence]] = ()) -> int:
    """Episodes :func:`validate` flies: every backend of every scenario, and each sweep's values."""
    flown = sum(len(backends_for(scenario)) for scenario, _ in matchups)
    return episodes * (flown + sum(len(values) for _, values in sweeps))


def turn_sweep_steps(scenario, rows: list[dict]) -> list[dict]:
    """The turn sweep's a_y step responses flown again from level flight, sampled at
    ``STEP_SAMPLE_HZ`` (the last sample of each interval), for the report's plot."""
    from harness.airframe.flight_tests import fly_step

    stride = max(1, round(scenario.jsbsim.rate_hz / STEP_SAMPLE_HZ))
    steps = []
    for point in rows:
        trace = fly_step(scenario.jsbsim, point["speed"], "ay", 0.0, point["ay"], 6.0, settle_s=0.0,
                         home=scenario.home)
        steps.append({"speed": point["speed"], "ay": point["ay"], "t": trace.t[stride - 1::stride].round(4).tolist(),
                      "ay_flown": trace.ay[stride - 1::stride].round(4).tolist()})
    return steps


def validate(
    matchups: list,
    episodes: int,
    seed: Optional[int],
    out: Path,
    progress=None,
    turn_sweep: bool = True,
    sweeps: Sequence[tuple[str, Sequence]] = (),
    paper_data: Optional[Path] = None,
    policy: str = "scripted",
    workers: int = 1,
    ray: Optional[str] = None,
    resume: bool = False,
    target_from: Optional[str] = None,
) -> dict:
    """Everything ``harness validate`` does, for Python callers: the summary (DIR/summary.json's content).

    Parameters
    ----------
    matchups : list of (Scenario, PolicyBundle)
        The scenarios (each with its pursuers and target) to fly on every backend of
        :func:`backends_for`, the same episode seeds on each.
    episodes, seed : int, int or None
        Episodes per scenario and backend; the base seed (None: each scenario's own).
    out : Path
        The validation folder: DIR/<scenario>/<backend>/{episodes.jsonl, summary.json, steps.parquet}.
    progress : callable, optional
        Called with the number of episodes just finished (:func:`validation_episodes` in all).
    turn_sweep : bool
        Fly the JSBSim turn sweep (the scenario's V_min, middle and V_max, ``harness.airframe.envelope.
        sweep_speeds``, x ``TURN_SWEEP_AY``) on the first scenario's airframe, its step responses and the
        turn envelope at ``harness.airframe.envelope.envelope_speeds`` (the airframe's measured speeds in
        the scenario's range), with their verdicts.
    sweeps : sequence of (key, values)
        Robustness sweeps of the first scenario on JSBSim (``harness.analysis.sweep.sweep``).
    paper_data : Path, optional
        The paper's published data: read (and refused, :class:`PaperDataError`) before anything
        flies; the paper-check table joins the summary.
    policy, workers, ray, resume, target_from
        As :func:`fly_backend` (``target_from``: every scenario's and sweep's learned target from that
        policy folder, the common opponent of a comparison).

    Returns
    -------
    dict
        ``policy``, ``episodes``, ``seed``, ``scenarios``, ``turn_sweep``, ``verdicts`` and, as
        asked, ``envelope``, ``turn_sweep_steps``, ``sweeps``, ``paper_check`` (docs/validation.md).
    """
    from harness.analysis import paper_check
    from harness.rollout.parallel import WorkerPool

    data = paper_check.read_paper_data(Path(paper_data)) if paper_data is not None else None
    first = matchups[0][0]
    rows = None
    if turn_sweep:
        from harness.airframe.envelope import sweep_speeds
        from harness.analysis.turn_sweep import jsbsim_turn_sweep

        rows = jsbsim_turn_sweep(first.jsbsim, sweep_speeds(first), list(TURN_SWEEP_AY), home=first.home)
    with WorkerPool(workers) if workers > 1 and ray is None else contextlib.nullcontext():
        summary = _validate(matchups, episodes, seed, out, progress, rows, policy, workers, ray, resume, target_from)
        if turn_sweep:
            from harness.airframe.envelope import envelope_speeds
            from harness.airframe.model import turn_envelope
            from harness.world.scenario import resolve_params

            envelope = turn_envelope(first.jsbsim.aircraft, envelope_speeds(first))
            summary["verdicts"] += envelope_verdicts(envelope, resolve_params(first).ay_max)
            from harness.atomic import null_if_not_finite

            summary["envelope"] = null_if_not_finite(envelope)  # no steady turn at a speed: null, strict JSON
            # strict JSON: a step that never reaches 90 % (an airframe that cannot turn that hard) has no rise time
            from harness.atomic import null_if_not_finite

            summary["turn_sweep_steps"] = null_if_not_finite(turn_sweep_steps(first, rows))
        if sweeps:
            from harness.analysis.sweep import sweep

            summary["sweeps"] = [sweep(first, policy, key, values, episodes, first.seed if seed is None else seed,
                                       "jsbsim", progress=progress, workers=workers, target_from=target_from)
                                 for key, values in sweeps]
    if data is not None:
        summary["paper_check"] = paper_check.check(Path(paper_data), paper_check.harness_measurements(
            policy, episodes, episodes), data=data)
    return summary


TRACKING_COLUMNS = ["episode", "step", "vehicle", "ax_cmd", "ay_cmd", "ax_achieved", "ay_achieved"]


def _validate(matchups, episodes, seed, out, progress, sweep, policy, workers, ray, resume, target_from=None) -> dict:
    import pandas as pd

    entries = []
    for scenario, bundle in matchups:
        base_seed = scenario.seed if seed is None else seed
        flown = {
            backend: fly_backend(
                scenario, bundle, episodes, base_seed, backend, out / scenario.name / backend, progress, policy,
                workers, ray, resume, target_from
            )
            for backend in backends_for(scenario)
        }
        paired = {
            f"success@{k}": paired_success(flown["pointmass"]["episodes"], flown["jsbsim"]["episodes"], k)
            for k in SUCCESS_KS
        }
        frame = pd.read_parquet(out / scenario.name / "jsbsim" / "steps.parquet")
        aircraft_tracking = tracking(frame)
        from harness.analysis.replay import replay

        open_loop = replay(out / scenario.name / "pointmass" / "steps.parquet", "jsbsim", scenario)
        entries.append(
            {
                "scenario": scenario.name,
                "seed": base_seed,
                "level": scenario.level,
                "backends": {b: flown[b]["summary"] for b in flown},
                "paired": paired,
                **(
                    {
                        "paired_reduced": {
                            f"success@{k}": paired_success(flown["reduced"]["episodes"], flown["jsbsim"]["episodes"], k,
                                           names=("reduced", "jsbsim"))
                            for k in SUCCESS_KS
                        }
                    }
                    if "reduced" in flown
                    else {}
                ),
                "budget": loss_budget({b: flown[b]["episodes"] for b in flown}),
                "tracking": aircraft_tracking,
                # the a_y tracking on every backend, the same episodes: how far each is from the commands
                "ay_tracking": {b: aircraft_tracking["ay"] if b == "jsbsim" else command_tracking(commanded_rows(
                    pd.read_parquet(out / scenario.name / b / "steps.parquet", columns=TRACKING_COLUMNS))[0])
                    for b in flown},
                "style": {b: flight_style(scenario, out / scenario.name / b) for b in flown},
                "open_loop": open_loop,
            }
        )
    policy = matchups[0][1].name if matchups else None
    return {
        "policy": policy,
        "episodes": episodes,
        "seed": seed,
        "scenarios": entries,
        "budget": {entry["scenario"]: entry["budget"] for entry in entries},
        "turn_sweep": sweep or [],
        "verdicts": verdicts(entries, sweep),
    }


def read_episodes(folder: Path) -> list[dict]:
    """A finished run's episodes (its folder's episodes.jsonl, read as a resume reads it), in episode order."""
    from harness.rollout.runs import read_journal

    return [entry for _, entry in sorted(read_journal(folder).items())]


def compare_policies(summaries: dict[str, dict], labels: Sequence[str], out: Path) -> dict:
    """Several policies' validations of the same scenarios and episodes, side by side.

    ``summaries``: each policy's validation summary (its folder ``out/<label>``). Returns ``policies``
    (the labels, the first the reference), ``episodes``, ``seed``, ``success`` (per scenario, policy and
    backend: success@k with its interval), ``parity`` (per scenario and policy: the paired JSBSim-minus-
    point-mass difference at each k and its verdict), ``comparison`` (per scenario, each later policy
    against the first on the same episodes, per backend flown by both: ``paired_success`` with the first
    as ``a``), ``budget`` (per scenario and policy, its loss budget: :func:`loss_budget`), ``sweeps``
    (each robustness sweep: its ``scenario``, ``backend``, ``key``, ``values``, ``episodes`` and per
    policy the success@k at each value) and ``validations`` (the summaries). The CLI adds ``opponent``
    (what every policy flew against: ``kind``, ``target_policy``, ``name``).
    """
    reference = labels[0]
    success: dict = {}
    parity: dict = {}
    style: dict = {}
    comparison: dict = {}
    budget: dict = {}
    for entry in summaries[reference]["scenarios"]:
        scenario = entry["scenario"]
        success[scenario], parity[scenario], style[scenario], comparison[scenario] = {}, {}, {}, []
        for label in labels:
            mine = next(e for e in summaries[label]["scenarios"] if e["scenario"] == scenario)
            success[scenario][label] = {backend: {f"success@{k}": mine["backends"][backend][f"success@{k}"]
                                                  for k in SUCCESS_KS} for backend in mine["backends"]}
            parity[scenario][label] = {f"success@{k}": mine["paired"][f"success@{k}"] for k in SUCCESS_KS}
            style[scenario][label] = mine.get("style", {})
            if "budget" in mine:
                budget.setdefault(scenario, {})[label] = mine["budget"]
        first = next(e for e in summaries[reference]["scenarios"] if e["scenario"] == scenario)
        for label in labels[1:]:
            other = next(e for e in summaries[label]["scenarios"] if e["scenario"] == scenario)
            row: dict = {"a": reference, "b": label}
            for backend in first["backends"]:
                if backend not in other["backends"]:
                    continue
                a = read_episodes(out / reference / scenario / backend)
                b = read_episodes(out / label / scenario / backend)
                row[backend] = {f"success@{k}": paired_success(a, b, k, names=(reference, label)) for k in SUCCESS_KS}
            comparison[scenario].append(row)
    sweeps = []  # the robustness sweeps (the same keys and values for every policy), side by side
    for k, first_sweep in enumerate(summaries[reference].get("sweeps", [])):
        sweeps.append({**{key: first_sweep[key] for key in ("scenario", "backend", "key", "values", "episodes")},
                       "policies": {label: [{f"success@{j}": row[f"success@{j}"] for j in SUCCESS_KS}
                                            for row in summaries[label]["sweeps"][k]["results"]]
                                    for label in labels}})
    any_summary = summaries[reference]
    return {"policies": list(labels), "episodes": any_summary["episodes"], "seed": any_summary["seed"],
            "success": success, "parity": parity, "style": style, "comparison": comparison, "budget": budget,
            "sweeps": sweeps, "validations": summaries}
