"""The run record: what happened at every step of every episode, one row per (episode, step, vehicle).

Written by :class:`StepRecorder`, a hook on the episode runner (``harness.rollout.runner``), as Parquet
(``steps.parquet``); metrics, reports, MAVLink and rerun read this one table. :data:`COLUMNS`
declares every column once (name, type, unit, meaning); ``docs/record.md`` prints the same table.

Rows: step 0 is the initial state; an episode's last row is its final state (never the next
episode's first). Rows are sorted by episode, step and vehicle (``uav_0``..``uav_2``, ``target``)
and do not depend on the batch size the episodes were flown in. Columns a backend does not have
(the point mass has no attitude; the kinematic target none of the aircraft's) are null.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Optional

import numpy as np

from harness.dynamics import TELEMETRY_COLUMNS
from harness.errors import InputError
from harness.rollout.runner import EpisodeHook
from harness.world.rules import CAUSE, CAUSES, N_UAVS, StepResult, VecWorld, path_acceleration
from harness.world.scenario import AGENT_NAMES

SCHEMA = "harness-record/1"  # in the file's metadata; readers refuse another
VEHICLES = AGENT_NAMES  # uav_0, uav_1, uav_2, target
EVENTS = ("",) + CAUSES[1:]  # '' or what ended the episode at that step for that vehicle

# name, Arrow type, unit, meaning
COLUMNS: tuple[tuple[str, str, str, str], ...] = (
    ("episode", "int64", "", "episode index in the run (seed = run seed + episode)"),
    ("seed", "int64", "", "the seed the episode was drawn from"),
    ("step", "int32", "", "decision step; 0 is the initial state"),
    ("time_s", "float64", "s", "step x dt"),
    ("vehicle", "string", "", "uav_0, uav_1, uav_2 or target"),
    ("x", "float64", "m", "arena position, east of the arena origin"),
    ("y", "float64", "m", "arena position, north of the arena origin"),
    ("vx", "float64", "m/s", "velocity east"),
    ("vy", "float64", "m/s", "velocity north"),
    ("speed", "float64", "m/s", "|v|"),
    ("heading_deg", "float64", "deg", "direction of v, counter-clockwise from +x (east); null at rest"),
    ("ax_cmd", "float64", "m/s^2", "commanded a_x as the world applied it (scaled and clipped) over the step "
                                   "that ended here; UAVs: along the velocity; target: world-frame east"),
    ("ay_cmd", "float64", "m/s^2", "commanded a_y likewise; UAVs: the velocity's left normal (turn); "
                                   "target: world-frame north; null at step 0"),
    ("ax_achieved", "float64", "m/s^2", "(v(t) - v(t-1)) / dt along v(t-1): the step's mean acceleration in the "
                                        "trajectory frame of the previous velocity; null at step 0 or at rest"),
    ("ay_achieved", "float64", "m/s^2", "the same along the left normal of v(t-1): the path's lateral acceleration"),
    ("capture", "bool", "", "this step was a capture step (all UAVs within r_cap, no collision)"),
    ("event", "string", "", "'' or what ended the episode at this step for this vehicle: success and timeout for "
                            "all four; obstacle, wall, teammate, target, upset for the UAVs involved (the target "
                            "row says target when a UAV struck it)"),
    ("altitude_m", "float64", "m", "JSBSim: height above sea level"),
    ("altitude_error_m", "float64", "m", "JSBSim: altitude minus the held home altitude"),
    ("airspeed", "float64", "m/s", "JSBSim: true airspeed"),
    ("bank_deg", "float64", "deg", "JSBSim: bank of the lift vector about the velocity (sets the turn)"),
    ("roll_deg", "float64", "deg", "JSBSim: Euler roll (positive right wing down)"),
    ("pitch_deg", "float64", "deg", "JSBSim: Euler pitch"),
    ("load_factor", "float64", "g", "JSBSim: |specific force| / g"),
    ("sideslip_deg", "float64", "deg", "JSBSim: sideslip angle"),
    ("alpha_deg", "float64", "deg", "JSBSim: angle of attack"),
    ("stall_margin_deg", "float64", "deg", "JSBSim: the airframe's stall angle minus alpha"),
    ("saturated", "string", "", "JSBSim: comma-joined autopilot limits that clipped (bank, aileron, rudder, "
                                "throttle, elevator, pitch), '' if none"),
    ("upset", "string", "", "JSBSim: why the aircraft departed (stall, bank, pitch, altitude, non-finite state) "
                            "or ''"),
)
COLUMN_NAMES = tuple(c[0] for c in COLUMNS)
_FLOATS = [c[0] for c in COLUMNS if c[1] == "float64"]


class RecordError(InputError):
    """A file that is not a run record this harness can read (one-line message naming the file)."""


class StepRecorder(EpisodeHook):
    """Collects the run record while the runner flies; :meth:`table` and :meth:`write` give it.

    Each step keeps only copies of the world's raw arrays; speeds, headings, achieved accelerations
    and the columns' layout are computed once, over the whole run, in :meth:`table`.
    """

    def __init__(self) -> None:
        self._steps: list[dict[str, np.ndarray]] = []
        self._started = False
        self.metadata: dict = {}

    # ---- hooks ----------------------------------------------------------------------------------

    def on_reset(self, world: VecWorld, envs: np.ndarray) -> None:
        if not self._started:
            self._started = True
            scenario, home, p = world.scenario, world.scenario.home, world.params
            self.metadata = {"schema": SCHEMA, "scenario": scenario.name, "backend": world.backend.name,
                             "dt": p.dt, "base_seed": world.seed,
                             "home": {"lat_deg": home.lat_deg, "lon_deg": home.lon_deg,
                                      "altitude_m": home.altitude_m},
                             "arena": [p.arena_width, p.arena_height], "capture_radius": p.capture_radius,
                             "safe_radius": p.safe_radius}
        envs = np.asarray(envs)
        n = len(envs)
        obstacles = self.metadata.setdefault("obstacles", {})
        for env in envs:  # each episode's obstacles (x, y, radius), for the sinks that draw the arena
            obstacles[str(int(world.episode_id[env]))] = world.obstacles[env].round(6).tolist()
        self._keep(world, envs, np.full((n, N_UAVS + 1, 2), np.nan), np.zeros(n, dtype=bool),
                   np.zeros((n, N_UAVS + 1), dtype=np.int8))

    def on_step(self, world: VecWorld, result: StepResult) -> None:
        envs = np.flatnonzero(result.active)
        if not len(envs):
            return
        cmd = np.concatenate((result.uav_accel[envs], result.target_accel[envs][:, None]), axis=1)
        events = np.zeros((len(envs), N_UAVS + 1), dtype=np.int8)
        done = result.done[envs]
        if done.any():
            cause = result.cause[envs]
            everyone = done & ((cause == CAUSE["success"]) | (cause == CAUSE["timeout"]))
            events[everyone] = cause[everyone, None]
            crash = done & ~everyone
            events[crash, :N_UAVS] = result.uav_cause[envs][crash]
            events[crash & result.target_hit[envs], N_UAVS] = CAUSE["target"]
        self._keep(world, envs, cmd, result.capture[envs], events)

    def _keep(self, world: VecWorld, envs: np.ndarray, cmd: np.ndarray, capture: np.ndarray,
              events: np.ndarray) -> None:
        row = {"episode": world.episode_id[envs], "step": world.steps[envs],
               "uav_pos": world.uav_pos[envs], "uav_vel": world.uav_vel[envs],
               "target_pos": world.target_pos[envs], "target_vel": world.target_vel[envs],
               "cmd": cmd, "capture": capture, "event": events}
        telemetry = world.backend.telemetry()
        if telemetry:
            row.update({name: values[envs] for name, values in telemetry.items()})
            row["upset"] = world.backend.upset_reason[envs]
        self._steps.append(row)

    # ---- output ---------------------------------------------------------------------------------

    def _columns(self, steps: list[dict[str, np.ndarray]], dt: float, base_seed: int) -> dict[str, np.ndarray]:
        """Every column as a flat array in row order (episode, step, vehicle); NaN / None for null."""
        if not steps:
            raise ValueError("nothing recorded")
        keys = steps[0].keys()
        raw = {key: np.concatenate([row[key] for row in steps]) for key in keys}
        order = np.lexsort((raw["step"], raw["episode"]))  # one entry per (episode, step)
        raw = {key: values[order] for key, values in raw.items()}
        n, v = len(order), N_UAVS + 1
        pos = np.concatenate((raw["uav_pos"], raw["target_pos"][:, None]), axis=1)  # (n, 4, 2)
        vel = np.concatenate((raw["uav_vel"], raw["target_vel"][:, None]), axis=1)
        speed = np.sqrt(vel[..., 0] ** 2 + vel[..., 1] ** 2)
        # The step's mean acceleration in the trajectory frame of the previous velocity (the world's
        # path_acceleration, what the paper+actuator observation shows): one definition for both
        # backends and for the target. Entries are sorted by episode then step, so the previous state
        # of an entry is the one before it in the same episode.
        prev = np.roll(vel, 1, axis=0)
        prev_speed = np.roll(speed, 1, axis=0)
        has_prev = (raw["step"] > 0)[:, None] & (prev_speed > 1e-9)
        achieved = path_acceleration(prev, vel, dt)
        along = np.where(has_prev, achieved[..., 0], np.nan)
        left = np.where(has_prev, achieved[..., 1], np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            heading = np.where(speed > 1e-9, np.degrees(np.arctan2(vel[..., 1], vel[..., 0])), np.nan)
        columns = {"episode": np.repeat(raw["episode"], v), "seed": np.repeat(raw["episode"] + base_seed, v),
                   "step": np.repeat(raw["step"], v).astype(np.int32), "time_s": np.repeat(raw["step"] * dt, v),
                   "vehicle": np.tile(np.arange(v, dtype=np.int8), n),
                   "x": pos[..., 0], "y": pos[..., 1], "vx": vel[..., 0], "vy": vel[..., 1], "speed": speed,
                   "heading_deg": heading, "ax_cmd": raw["cmd"][..., 0], "ay_cmd": raw["cmd"][..., 1],
                   "ax_achieved": along, "ay_achieved": left, "capture": np.repeat(raw["capture"], v),
                   "event": raw["event"]}
        for name in TELEMETRY_COLUMNS:
            if name in raw:
                values = np.full((n, v), np.nan)
                values[:, :N_UAVS] = raw[name]
                columns[name] = values
            else:
                columns[name] = None  # null throughout: this backend has no such quantity
        for name in ("saturated", "upset"):
            if name in raw:  # a 6-DoF backend: its UAVs have flags ('' when none); the target has none
                values = np.full((n, v), None, dtype=object)
                values[:, :N_UAVS] = raw[name]
                columns[name] = values
            else:
                columns[name] = None  # null throughout
        return {name: (values.reshape(-1) if values is not None else None) for name, values in columns.items()}

    def table(self):
        """The record as a ``pyarrow.Table``, rows sorted by episode, step, vehicle."""
        return self._table(self._steps, self.metadata)

    def take(self, episodes) -> "object":
        """The rows of ``episodes`` (ended episodes) as a table, forgotten here: a run's journal
        writes finished episodes as it goes while the others are still being recorded."""
        wanted = np.asarray(sorted(episodes), dtype=np.int64)
        taken, kept = [], []
        for row in self._steps:
            mine = np.isin(row["episode"], wanted)
            if mine.all():
                taken.append(row)
            elif not mine.any():
                kept.append(row)
            else:
                taken.append({key: values[mine] for key, values in row.items()})
                kept.append({key: values[~mine] for key, values in row.items()})
        self._steps = kept
        obstacles = self.metadata.get("obstacles", {})
        metadata = {**self.metadata, "obstacles": {str(e): obstacles[str(e)] for e in wanted.tolist()}}
        for e in wanted.tolist():
            obstacles.pop(str(e), None)
        return self._table(taken, metadata)

    def _table(self, steps: list[dict[str, np.ndarray]], metadata: dict):
        import pyarrow as pa

        columns = self._columns(steps, metadata["dt"], metadata["base_seed"])
        rows = len(columns["episode"])
        schema = record_schema()
        arrays = []
        for (name, kind, _, _), column in zip(COLUMNS, schema):
            values = columns[name]
            if name in ("vehicle", "event"):
                labels = VEHICLES if name == "vehicle" else EVENTS
                arrays.append(pa.DictionaryArray.from_arrays(pa.array(values, pa.int8()), pa.array(labels)))
            elif values is None:
                arrays.append(pa.nulls(rows, column.type))
            elif kind == "string":
                arrays.append(pa.array(values.tolist(), column.type))
            else:  # float64: NaN -> null
                arrays.append(pa.array(values, column.type, from_pandas=kind == "float64"))
        table = pa.Table.from_arrays(arrays, schema=schema)
        return table.replace_schema_metadata({b"harness": json.dumps(metadata, allow_nan=False).encode()})

    def write(self, path: Path) -> None:
        """Write the record as Parquet, atomically."""
        write_table(self.table(), path)


def record_schema():
    """The run record's Arrow schema (without metadata): what :class:`StepRecorder` tables have."""
    import pyarrow as pa

    types = {"int64": pa.int64(), "int32": pa.int32(), "bool": pa.bool_(), "float64": pa.float64(),
             "string": pa.string()}
    fields = []
    for name, kind, _, _ in COLUMNS:
        if name in ("vehicle", "event"):
            fields.append(pa.field(name, pa.dictionary(pa.int8(), pa.string())))
        else:
            fields.append(pa.field(name, types.get(kind, pa.string())))
    return pa.schema(fields)


def merge_tables(tables: list):
    """One run record from the records of disjoint sets of episodes (shards, a run's journal parts):
    rows sorted by episode (then step and vehicle, as each part is), the obstacles of every episode
    in the metadata in episode order; the same table a single recorder would have given."""

    if not tables:
        raise ValueError("no records to merge")
    metadata = merge_metadata([json.loads(table.schema.metadata[b"harness"]) for table in tables])
    merged = in_episode_order([t.replace_schema_metadata(None) for t in tables]).combine_chunks()
    return merged.replace_schema_metadata({b"harness": json.dumps(metadata, allow_nan=False).encode()})


def merge_metadata(metadatas: list[dict]) -> dict:
    """The metadata of a record merged from parts: the last part's, with every part's obstacles
    (each part's own episodes) in episode order."""
    obstacles: dict = {}
    for meta in metadatas:
        obstacles.update(meta.get("obstacles", {}))
    metadata = dict(metadatas[-1]) if metadatas else {}
    metadata["obstacles"] = {key: obstacles[key] for key in sorted(obstacles, key=int)}
    return metadata


def in_episode_order(tables: list):
    """Tables of disjoint episodes (each in episode, step, vehicle order) as one, sorted by episode;
    the sort is stable, so each episode's rows keep their order."""
    import pyarrow as pa
    import pyarrow.compute as pc

    merged = pa.concat_tables(tables)
    return merged.take(pc.sort_indices(merged["episode"])) if len(tables) > 1 else merged


def write_table(table, path: Path, policy: Optional[str] = None) -> None:
    """Write a run record's table as Parquet, atomically (``policy``: the name the metadata gets)."""
    import pyarrow.parquet as pq

    from harness.atomic import atomic_path

    if policy is not None:
        metadata = {**json.loads(table.schema.metadata[b"harness"]), "policy": policy}
        table = table.replace_schema_metadata({b"harness": json.dumps(metadata, allow_nan=False).encode()})
    with atomic_path(Path(path)) as tmp:
        # Dictionary pages only for the two label columns: for floats they cost 3x the write time.
        pq.write_table(table, tmp, use_dictionary=["vehicle", "event"], write_statistics=False)


MAX_STEP = 1_000_000  # decision steps in one episode a reader accepts (a paper episode has at most 160)


def _check_types(schema, path: Path) -> None:
    """Each column of the kind the record declares: integers where integers belong, numbers where
    numbers, text (or labels) where text."""
    import pyarrow as pa

    for name, kind, _, _ in COLUMNS:
        t = schema.field(name).type
        if pa.types.is_null(t):
            continue  # null throughout (a backend without that quantity)
        if pa.types.is_dictionary(t):
            t = t.value_type
        ok = {"int64": pa.types.is_integer(t), "int32": pa.types.is_integer(t), "bool": pa.types.is_boolean(t),
              "float64": pa.types.is_floating(t) or pa.types.is_integer(t),
              "string": pa.types.is_string(t) or pa.types.is_large_string(t)}[kind]
        if not ok:
            raise RecordError(f"{path}: column {name!r} holds {t}, expected {kind}")


def _check_metadata(metadata: dict, path: Path) -> None:
    """What the sinks read from the metadata: a positive finite dt, the home position, the arena."""
    dt = metadata.get("dt")
    if not isinstance(dt, (int, float)) or isinstance(dt, bool) or not math.isfinite(dt) or dt <= 0:
        raise RecordError(f"{path}: metadata field 'dt' is {dt!r}, expected a positive number of seconds")
    home = metadata.get("home")
    if not isinstance(home, dict) or not all(
            isinstance(home.get(k), (int, float)) and not isinstance(home.get(k), bool) and math.isfinite(home[k])
            for k in ("lat_deg", "lon_deg", "altitude_m")):
        raise RecordError(f"{path}: metadata field 'home' missing or not lat_deg, lon_deg, altitude_m numbers")
    if not (-90.0 <= home["lat_deg"] <= 90.0 and -180.0 <= home["lon_deg"] <= 180.0):
        raise RecordError(f"{path}: metadata field 'home' is not a position on Earth ({home})")
    arena = metadata.get("arena")
    if not (isinstance(arena, list) and len(arena) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0 for v in arena)):
        raise RecordError(f"{path}: metadata field 'arena' is {arena!r}, expected [width, height] in metres")


def _check_values(table, path: Path) -> None:
    """Rows the sinks can draw: known vehicles, episode and step indices in range, finite positions,
    velocities and times."""
    import pyarrow.compute as pc

    if table.num_rows == 0:
        return
    vehicles = set(pc.unique(table["vehicle"].cast("string")).to_pylist())
    unknown = sorted(str(v) for v in vehicles - set(VEHICLES))
    if unknown:
        raise RecordError(f"{path}: column 'vehicle' holds {unknown[0]!r}; expected {', '.join(VEHICLES)}")
    for name, low, high in (("episode", 0, 2**53), ("step", 0, MAX_STEP)):
        column = table[name]
        if column.null_count:
            raise RecordError(f"{path}: column {name!r} has empty entries")
        lo, hi = pc.min(column).as_py(), pc.max(column).as_py()
        if lo < low or hi > high:
            raise RecordError(f"{path}: column {name!r} holds {lo if lo < low else hi}, expected {low} to {high}")
    for name in ("x", "y", "vx", "vy", "time_s"):
        column = table[name].cast("double")
        if column.null_count or not pc.all(pc.is_finite(column)).as_py():
            raise RecordError(f"{path}: column {name!r} holds empty, NaN or infinite values")


def read_record(path: Path, first: Optional[int] = None):
    """A run record written by :class:`StepRecorder`: (``pyarrow.Table``, metadata dict).

    ``first``: only the rows of the record's first ``first`` episodes (by index) are read, for the
    sinks that show a few (a viewer), whatever the record's size.

    Raises
    ------
    RecordError
        One line naming the file and field: unreadable, not Parquet, another schema, a column of the
        wrong kind, metadata without dt, home or arena, or rows that cannot be drawn (an unknown
        vehicle, NaN or infinite positions, indices out of range).
    """
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    path = Path(path)
    try:
        schema = pq.read_schema(path)
    except (OSError, pa.ArrowException) as error:
        raise RecordError(f"{path}: not a readable Parquet run record ({error.__class__.__name__})") from None
    raw = (schema.metadata or {}).get(b"harness")
    try:
        metadata = json.loads(raw) if raw is not None else {}
    except ValueError:
        metadata = {}
    if not isinstance(metadata, dict) or metadata.get("schema") != SCHEMA:
        schema_name = metadata.get("schema") if isinstance(metadata, dict) else None
        raise RecordError(f"{path}: schema {schema_name!r} is not {SCHEMA!r} (written by another harness?)")
    missing = [name for name in COLUMN_NAMES if name not in schema.names]
    if missing:
        raise RecordError(f"{path}: column {missing[0]!r} missing")
    _check_types(schema, path)
    _check_metadata(metadata, path)
    try:
        if first is None:
            table = pq.read_table(path)
        else:
            ids = pc.unique(pq.read_table(path, columns=["episode"])["episode"]).to_numpy()
            wanted = np.sort(ids)[:first]
            table = pq.read_table(path, filters=[("episode", "in", wanted.tolist())]) if len(wanted) else \
                schema.empty_table()
    except (OSError, pa.ArrowException) as error:
        raise RecordError(f"{path}: not a readable Parquet run record ({error.__class__.__name__})") from None
    _check_values(table, path)
    return table, metadata
