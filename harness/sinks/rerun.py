"""rerun recordings (.rrd) of run records: arena, obstacles, capture circle, paths, poses, time series.

A sink of the run record (``harness.sinks.record``), like the MAVLink stream: it reads tables, never the
world or a backend. Each run (a record: one evaluation, or one backend of a validation) gets its own
root entity, so the runs of a validation lie in the same 3-D space, side by side in the entity tree
and overlaid in the view. Everything is logged in columns (``send_columns``, one call per entity per
episode) on a ``sim_time`` timeline (seconds since the episode's start).

Entities under ``/{run}``: ``arena`` (the walls, static), and per episode ``episode_{e}/``:
``obstacles`` (cylinders, static), ``capture_circle`` (a flat ellipsoid of the capture radius about
the target), ``events`` (text: what ended the episode, for whom), ``capture_run`` (consecutive
capture steps), and per vehicle ``{vehicle}/`` the position (``Points3D``), ``path`` (the whole
track, static), ``pose`` (``Transform3D``: position and attitude; JSBSim's roll, pitch and ground
track where recorded, else level flight with the coordinated-turn bank atan(a_y / g)) with a
``body`` box, and ``series/{quantity}`` scalars: ``ay_cmd``, ``ay_achieved``, ``ax_cmd``,
``ax_achieved``, ``speed``, and on JSBSim ``bank_deg``, ``load_factor``, ``altitude_m``.
Coordinates: arena metres, x east, y north, z up (height above home).
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

SERIES = ("ay_cmd", "ay_achieved", "ax_cmd", "ax_achieved", "speed", "bank_deg", "load_factor", "altitude_m")
MAX_EPISODES = 20  # a recording of the first episodes; a viewer slows with tens of thousands of entities
OBSTACLE_HEIGHT_M = 60.0


def _quaternions(heading_deg: np.ndarray, pitch_deg: np.ndarray, roll_deg: np.ndarray) -> np.ndarray:
    """xyzw quaternions of body (x forward, y left, z up) to arena axes (x east, y north, z up):
    heading counter-clockwise from east, pitch nose up, roll right wing down."""
    from scipy.spatial.transform import Rotation

    angles = np.column_stack((np.radians(heading_deg), -np.radians(pitch_deg), np.radians(roll_deg)))
    return Rotation.from_euler("ZYX", np.nan_to_num(angles)).as_quat()


def write_rrd(path: Path, runs: dict, max_episodes: int = MAX_EPISODES, application: str = "harness") -> dict:
    """Write ``runs`` ({name: (record table, metadata)}) to ``path``; returns what was logged."""
    import pandas as pd
    import rerun as rr

    recording = rr.RecordingStream(application, recording_id=f"{application}-{Path(path).stem}")
    recording.save(str(path))
    recording.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    logged = {"runs": list(runs), "episodes": 0, "entities": 0}
    for name, (table, metadata) in runs.items():
        root = f"/{name}"
        width, height = metadata.get("arena", [1000.0, 1000.0])
        walls = [[0, 0, 0], [width, 0, 0], [width, height, 0], [0, height, 0], [0, 0, 0]]
        recording.log(f"{root}/arena", rr.LineStrips3D([walls], colors=[[160, 160, 160]]), static=True)
        frame = table if isinstance(table, pd.DataFrame) else table.to_pandas()  # a record, or rows like one
        home_altitude = metadata.get("home", {}).get("altitude_m", 0.0)
        for episode in sorted(frame["episode"].unique())[:max_episodes]:
            logged["entities"] += _log_episode(recording, rr, f"{root}/episode_{int(episode)}",
                                               frame[frame["episode"] == episode], metadata, home_altitude)
            logged["episodes"] += 1
    recording.send_blueprint(_blueprint(list(runs)))
    recording.flush()
    recording.disconnect()
    return logged


def _blueprint(names: list[str]):
    """The layout the viewer opens with: the first episode of every run in 3-D, and its lateral
    accelerations (commanded and achieved), bank and speed against time. Everything else is in the
    entity tree, one click away."""
    import rerun.blueprint as rrb

    first = [f"+ /{name}/arena" for name in names] + [f"+ /{name}/episode_0/**" for name in names]
    series = {q: [f"+ /{name}/episode_0/uav_0/series/{q}" for name in names] for q in SERIES}
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="episode 0", origin="/", contents=first),
            rrb.Vertical(
                rrb.TimeSeriesView(name="uav_0 a_y commanded (m/s^2)", contents=series["ay_cmd"]),
                rrb.TimeSeriesView(name="uav_0 a_y achieved (m/s^2)", contents=series["ay_achieved"]),
                rrb.TimeSeriesView(name="uav_0 bank (deg)", contents=series["bank_deg"]),
                rrb.TimeSeriesView(name="uav_0 speed (m/s)", contents=series["speed"]),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="expanded"),
        collapse_panels=True,
    )


def _log_episode(recording, rr, base: str, rows, metadata: dict, home_altitude: float) -> int:
    """One episode's entities (see the module docstring); returns how many were logged."""
    from harness.airframe.model import coordinated_roll_deg

    count = 0
    episode = str(int(rows["episode"].iloc[0]))
    obstacles = metadata.get("obstacles", {}).get(episode, [])
    if obstacles:
        o = np.asarray(obstacles, dtype=float)
        recording.log(f"{base}/obstacles", rr.Cylinders3D(
            lengths=np.full(len(o), OBSTACLE_HEIGHT_M), radii=o[:, 2],
            centers=np.column_stack((o[:, 0], o[:, 1], np.full(len(o), OBSTACLE_HEIGHT_M / 2))),
            colors=[[200, 80, 60]]), static=True)
        count += 1
    capture_radius = float(metadata.get("capture_radius", 0.0))
    for vehicle, group in rows.groupby("vehicle", observed=True):
        group = group.sort_values("step")
        vehicle = str(vehicle)
        t = group["time_s"].to_numpy(dtype=float)
        time = [rr.TimeColumn("sim_time", duration=t)]
        x, y = group["x"].to_numpy(dtype=float), group["y"].to_numpy(dtype=float)
        altitude = group["altitude_m"].to_numpy(dtype=float)
        z = np.nan_to_num(altitude - home_altitude) if not np.isnan(altitude).all() else np.zeros_like(x)
        positions = np.column_stack((x, y, z))
        entity = f"{base}/{vehicle}"
        recording.send_columns(entity, indexes=time, columns=rr.Points3D.columns(positions=positions))
        recording.log(f"{entity}/path", rr.LineStrips3D([positions]), static=True)
        heading = np.nan_to_num(group["heading_deg"].to_numpy(dtype=float))
        roll = group["roll_deg"].to_numpy(dtype=float)
        pitch = group["pitch_deg"].to_numpy(dtype=float)
        if np.isnan(roll).all():  # no attitude recorded: level flight, coordinated-turn bank (UAVs)
            ay = np.nan_to_num(group["ay_achieved"].to_numpy(dtype=float))
            roll = coordinated_roll_deg(ay) if vehicle != "target" else np.zeros_like(x)
            pitch = np.zeros_like(x)
        recording.send_columns(f"{entity}/pose", indexes=time, columns=rr.Transform3D.columns(
            translation=positions, quaternion=_quaternions(heading, pitch, roll)))
        half = [1.5, 1.0, 0.3] if vehicle != "target" else [0.6, 0.6, 0.3]
        recording.log(f"{entity}/pose/body", rr.Boxes3D(half_sizes=[[5 * h for h in half]]), static=True)
        count += 4
        for quantity in SERIES:
            values = group[quantity].to_numpy(dtype=float)
            keep = ~np.isnan(values)
            if not keep.any():
                continue
            when = [rr.TimeColumn("sim_time", duration=t[keep])]
            recording.send_columns(f"{entity}/series/{quantity}", indexes=when,
                                   columns=rr.Scalars.columns(scalars=values[keep]))
            count += 1
        if vehicle == "target":
            if capture_radius > 0:
                recording.send_columns(f"{base}/capture_circle", indexes=time, columns=rr.Ellipsoids3D.columns(
                    centers=positions, half_sizes=np.tile([capture_radius, capture_radius, 0.5], (len(x), 1))))
                count += 1
            capture = group["capture"].to_numpy(dtype=bool)
            run = np.zeros(len(capture))
            for k in range(len(capture)):
                run[k] = (run[k - 1] + 1 if k else 1) if capture[k] else 0
            recording.send_columns(f"{base}/capture_run", indexes=time, columns=rr.Scalars.columns(scalars=run))
            count += 1
    events = rows[rows["event"] != ""].sort_values(["step", "vehicle"])
    if len(events):
        texts = [f"{v}: {e}" for v, e in zip(events["vehicle"].astype(str), events["event"].astype(str))]
        when = [rr.TimeColumn("sim_time", duration=events["time_s"].to_numpy())]
        recording.send_columns(f"{base}/events", indexes=when, columns=rr.TextLog.columns(text=texts))
        count += 1
    return count


def open_viewer(path: Path) -> Optional[str]:
    """Open the rerun viewer on ``path`` if this machine can show one; None, or why it cannot."""
    import os
    import shutil
    import subprocess
    import sys

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or sys.platform in ("darwin", "win32")):
        return "no display: open the file with 'rerun FILE' where there is one"
    viewer = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    if viewer is None:
        return "the rerun viewer is not installed"
    subprocess.Popen([viewer, str(path)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return None
