"""Open-loop replay: a recorded run's commands flown through another backend, no policy in the loop.

From each recorded episode's initial state, every UAV flies the commands it was given (``ax_cmd``,
``ay_cmd`` of the run record) on the chosen backend; the divergence of its path from the recorded
one, against time, separates what the dynamics change from how a closed loop adapts to it. Obstacles,
collisions and the target play no part: the paths are flown to the recorded episode's length.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np


def replay(record_path: Path, backend: str = "jsbsim", scenario=None, batch: int = 64, workers: int = 1,
           paths: Optional[list] = None) -> dict:
    """Replay ``record_path`` (a run record) on ``backend``; divergence statistics per step.

    Chunks of ``batch`` episodes fly on ``workers`` processes (the statistics do not depend on
    either: every episode flies alone from its own seed, and medians and percentiles do not depend
    on the order of the samples). A list given as ``paths`` receives each chunk's flown paths.

    Returns ``{"record", "backend", "episodes", "time_s", "position_divergence_m": {"median", "p90"},
    "heading_divergence_deg": {"median", "p90"}, "median_exceeds": {"safe_radius_s",
    "capture_radius_s"}}``: per time (s since the start, every decision step) over all UAVs of all
    episodes still flying; the times at which the median position divergence first exceeds the
    record's r_safe and capture radius (null if never).
    """
    from harness.rollout.parallel import MIN_SHARD, execute
    from harness.sinks.record import read_record
    from harness.world.scenario import Scenario, resolve_params

    table, metadata = read_record(record_path)
    frame = table.to_pandas()
    frame = frame[frame["vehicle"] != "target"].sort_values(["episode", "step", "vehicle"])
    scenario = scenario or Scenario()
    params = resolve_params(scenario)
    episodes = sorted(frame["episode"].unique())
    lengths = frame.groupby("episode")["step"].max().to_dict()
    horizon = int(max(lengths.values()))
    by_episode = {e: g for e, g in frame.groupby("episode")}
    if workers > 1:  # chunks small enough that every worker has some, none below a shard's worth
        batch = max(MIN_SHARD.get(backend, 16), min(batch, -(-len(episodes) // (2 * workers))))
    jobs = []
    for start in range(0, len(episodes), batch):
        chunk = episodes[start:start + batch]
        n = len(chunk)
        # (n, steps + 1, 3, 2) recorded positions and velocities, (n, steps + 1, 3, 2) commands
        pos_rec = np.full((n, horizon + 1, 3, 2), np.nan)
        vel_rec = np.full((n, horizon + 1, 3, 2), np.nan)
        cmd = np.zeros((n, horizon + 1, 3, 2))
        for i, episode in enumerate(chunk):
            rows = by_episode[episode]
            steps = rows["step"].to_numpy()
            uav = rows["vehicle"].cat.codes.to_numpy() if hasattr(rows["vehicle"], "cat") else \
                rows["vehicle"].map({"uav_0": 0, "uav_1": 1, "uav_2": 2}).to_numpy()
            pos_rec[i, steps, uav] = rows[["x", "y"]].to_numpy()
            vel_rec[i, steps, uav] = rows[["vx", "vy"]].to_numpy()
            cmd[i, steps, uav] = np.nan_to_num(rows[["ax_cmd", "ay_cmd"]].to_numpy())
        jobs.append({"episodes": [int(e) for e in chunk], "backend": backend, "scenario": scenario,
                     "paths": paths is not None,
                     "pos_rec": pos_rec, "vel_rec": vel_rec, "cmd": cmd,
                     "length": np.array([lengths[e] for e in chunk])})
    divergence = [[] for _ in range(horizon + 1)]
    heading = [[] for _ in range(horizon + 1)]
    from harness.errors import InputError

    for job, outcome in execute(replay_chunk, jobs, workers, fatal=(InputError,)):
        if isinstance(outcome, BaseException):
            raise outcome
        for k in range(horizon + 1):
            divergence[k] += outcome["divergence"][k]
            heading[k] += outcome["heading"][k]
        if paths is not None:  # the flown paths, for the rerun sink (flown_frame)
            paths.append(outcome)
    steps = [k for k in range(1, horizon + 1) if divergence[k]]
    median = [float(np.median(divergence[k])) for k in steps]
    dt = metadata.get("dt", params.dt)
    times = [k * dt for k in steps]

    def first_above(limit: float) -> Optional[float]:
        above = [t for t, m in zip(times, median) if m > limit]
        return above[0] if above else None

    return {"record": str(record_path), "source_backend": metadata.get("backend"), "backend": backend,
            "episodes": len(episodes), "time_s": times,
            "position_divergence_m": {"median": median,
                                      "p90": [float(np.percentile(divergence[k], 90)) for k in steps]},
            "heading_divergence_deg": {"median": [float(np.median(heading[k])) for k in steps],
                                       "p90": [float(np.percentile(heading[k], 90)) for k in steps]},
            "median_exceeds": {"safe_radius_s": first_above(metadata.get("safe_radius", params.safe_radius)),
                               "capture_radius_s": first_above(metadata.get("capture_radius", params.capture_radius))}}


def replay_chunk(job: dict, progress=None) -> dict:
    """Fly one chunk of recorded episodes open loop (in any process); per step, the UAVs' position
    (m) and heading (deg) divergences from the record."""
    from harness.dynamics import make_backend
    from harness.world.scenario import resolve_params

    pos_rec, vel_rec, cmd, length = job["pos_rec"], job["vel_rec"], job["cmd"], job["length"]
    n, horizon = pos_rec.shape[0], pos_rec.shape[1] - 1
    fleet = make_backend(job["backend"], resolve_params(job["scenario"]), n, job["scenario"])
    pos, vel = pos_rec[:, 0].copy(), vel_rec[:, 0].copy()
    fleet.reset(np.arange(n), pos, vel, seeds=job["episodes"])
    divergence = [[] for _ in range(horizon + 1)]
    heading = [[] for _ in range(horizon + 1)]
    keep = job.get("paths", False)
    flown = {"x": np.full((n, horizon + 1, 3), np.nan), "y": np.full((n, horizon + 1, 3), np.nan),
             "vx": np.full((n, horizon + 1, 3), np.nan), "vy": np.full((n, horizon + 1, 3), np.nan)} if keep else {}
    if keep:
        flown["x"][:, 0], flown["y"][:, 0] = pos[..., 0], pos[..., 1]
        flown["vx"][:, 0], flown["vy"][:, 0] = vel[..., 0], vel[..., 1]
    for k in range(1, horizon + 1):
        active = length >= k
        if not active.any():
            break
        pos, vel = fleet.step(pos, vel, cmd[:, k], active)
        if keep:
            for name, values in (("x", pos[..., 0]), ("y", pos[..., 1]), ("vx", vel[..., 0]), ("vy", vel[..., 1])):
                flown[name][active, k] = values[active]
            for name, values in fleet.telemetry().items():
                if name in ("altitude_m", "roll_deg", "pitch_deg", "bank_deg", "load_factor", "airspeed"):
                    flown.setdefault(name, np.full((n, horizon + 1, 3), np.nan))[active, k] = values[active]
        gap = np.hypot(*(pos[active] - pos_rec[active, k]).reshape(-1, 2).T)
        divergence[k] += [float(g) for g in gap]
        a = np.arctan2(vel[active, ..., 1], vel[active, ..., 0])
        b = np.arctan2(vel_rec[active, k, ..., 1], vel_rec[active, k, ..., 0])
        heading[k] += [float(h) for h in np.degrees(np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)).reshape(-1)]
    if progress is not None:
        progress(n)
    return {"divergence": divergence, "heading": heading, "episodes": job["episodes"], "length": length,
            "flown": flown}


def flown_frame(chunks: list[dict], dt: float):
    """The replayed paths as run-record rows (a pandas frame with the record's columns; what the
    replay does not have is null), for the rerun sink."""
    import pandas as pd

    from harness.sinks.record import COLUMN_NAMES

    rows = []
    for chunk in chunks:
        for i, episode in enumerate(chunk["episodes"]):
            steps = np.arange(int(chunk["length"][i]) + 1)
            for uav in range(3):
                part = {name: values[i, steps, uav] for name, values in chunk["flown"].items()}
                part.update(episode=episode, step=steps, time_s=steps * dt, vehicle=f"uav_{uav}")
                part["speed"] = np.hypot(part["vx"], part["vy"])
                part["heading_deg"] = np.degrees(np.arctan2(part["vy"], part["vx"]))
                rows.append(pd.DataFrame(part))
    frame = pd.concat(rows, ignore_index=True)
    for name in COLUMN_NAMES:
        if name not in frame:
            frame[name] = "" if name == "event" else (False if name == "capture" else np.nan)
    frame["seed"] = frame["episode"]
    return frame[list(COLUMN_NAMES)].sort_values(["episode", "step", "vehicle"], kind="stable")


def plot_replay(result: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    t = result["time_s"]
    for ax, key, unit in ((axes[0], "position_divergence_m", "m"), (axes[1], "heading_divergence_deg", "deg")):
        ax.plot(t, result[key]["median"], label="median")
        ax.plot(t, result[key]["p90"], label="90th percentile")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(unit)
        ax.legend(fontsize=8)
    axes[0].set_title(f"open loop on {result['backend']}: position divergence")
    axes[1].set_title("heading divergence")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
