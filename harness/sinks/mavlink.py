"""MAVLink 2 from a run record: what a ground station (QGroundControl, MAVProxy) shows of a run.

A sink of the run record (``harness.sinks.record``): it reads the table, never the world or a backend.
One MAVLink system per vehicle (system ids 1-3 the UAVs, 4 the target, component 1), each on its
own connection, with

- HEARTBEAT at 1 Hz of simulated time: MAV_TYPE_FIXED_WING (UAVs) or MAV_TYPE_QUADROTOR (target),
  MAV_AUTOPILOT_GENERIC; armed, MAV_STATE_ACTIVE and custom mode 1 while an episode runs, disarmed,
  MAV_STATE_STANDBY and custom mode 0 in the second between episodes;
- GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD, SYS_STATUS and GPS_RAW_INT at ``rate_hz``;
- NAMED_VALUE_FLOAT ``ax_cmd``, ``ay_cmd``, ``ax_ach``, ``ay_ach`` (m/s^2) at ``rate_hz``;
- STATUSTEXT when an episode starts and ends (with what ended it), and the episode's obstacles and
  capture circle once at its start. STATUSTEXT rather than a MISSION_ITEM_INT fence: a fence is
  uploaded by the ground station through the mission protocol's handshake, which a one-way stream
  cannot hold, and obstacles change every episode; every ground station shows STATUSTEXT.

Positions come from the record's arena metres about the scenario's home (``harness.world.geodetic``).
The record holds decision steps (every ``dt``, 0.5 s in the paper's world); between two steps, a
live JSBSim run sends the aircraft's own states (:class:`SubstepFeed`), anything else is
interpolated linearly (positions, velocities, altitude, roll, pitch); commands hold their step's
value. JSBSim records carry the aircraft's altitude, airspeed, roll and pitch; on the
point mass the vehicles fly level at home's altitude, with the bank of a coordinated turn,
atan(a_y / g), as roll and no pitch (the point mass has no attitude: this is what it implies).

A ``.tlog`` is what was sent: for each message, 8 bytes of big-endian microseconds since the Unix
epoch (a real wall-clock start plus simulated time, never a time in the future), then the raw
message; pymavlink's ``mavutil.mavlink_connection(FILE)`` and ``mavlogdump.py`` read it.
"""

from __future__ import annotations

import hashlib
import math
import struct
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Optional

import numpy as np

from harness.errors import InputError

SYSTEM_IDS = {"uav_0": 1, "uav_1": 2, "uav_2": 3, "target": 4}
COMPONENT_ID = 1
IDLE_S = 1.0  # simulated seconds of disarmed heartbeats between episodes
PARAMETERS = ("DT", "V_MIN", "V_MAX", "AY_MAX", "R_CAP", "R_SAFE")  # answered to PARAM_REQUEST_*
LISTENING = ("udpin:", "udp:", "tcpin:")  # addresses that wait for the ground station to call


class StreamError(InputError):
    """Bad input to the MAVLink sink; one line naming the option or file."""


def _mavlink():
    from pymavlink.dialects.v20 import common  # MAVLink 2 without touching MAVLINK20 in the environment

    return common


MAX_KEY_FILE = 4096  # bytes: a passphrase file, not a device or a large file read whole


def read_signing_key(path: Path) -> bytes:
    """A 32-byte MAVLink 2 signing key: a file of 32 raw bytes, of 64 hex digits, or of a passphrase
    (its SHA-256, as MAVProxy's ``signing setup PASSPHRASE``)."""
    path = Path(path)
    try:
        if not path.is_file():
            raise StreamError(f"--signing-key: {path}: not a regular file (a key is 32 bytes, 64 hex digits or a "
                              "passphrase)")
        if path.stat().st_size > MAX_KEY_FILE:
            raise StreamError(f"--signing-key: {path}: {path.stat().st_size} bytes; a key file holds at most "
                              f"{MAX_KEY_FILE} (32 bytes, 64 hex digits or a passphrase)")
        data = path.read_bytes()
    except OSError as error:
        raise StreamError(f"--signing-key: {path}: cannot be read ({error.strerror or error})") from None
    if len(data) == 32:
        return data
    text = data.strip()
    if not text:
        raise StreamError(f"--signing-key: {path}: empty")
    try:
        if len(text) == 64:
            return bytes.fromhex(text.decode("ascii"))
    except (UnicodeDecodeError, ValueError):
        pass
    return hashlib.sha256(text).digest()


@dataclass
class Sample:
    """One vehicle at one instant, in the units MAVLink wants converted from."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    vx: float  # m/s east
    vy: float  # m/s north
    roll_deg: float
    pitch_deg: float
    yaw_deg: float  # compass, clockwise from north
    airspeed: float
    ax_cmd: float
    ay_cmd: float
    ax_ach: float
    ay_ach: float
    rel_alt_m: float = 0.0  # height above home
    climb_mps: float = 0.0  # vertical speed, up
    rates: tuple = (0.0, 0.0, 0.0)  # body rates p, q, r (rad/s)


class SubstepFeed:
    """A hook on the episode runner: the aircraft's states inside each decision step, from a backend
    that samples them (``harness.dynamics.SubstepSampling``: JSBSim's frames), per vehicle as
    (time since the episode's start, state) for :func:`episode_samples`."""

    def __init__(self) -> None:
        self.samples: dict[str, list] = {}

    def on_reset(self, world, envs) -> None:
        self.samples = {}

    def on_step(self, world, result) -> None:
        from harness.dynamics import SubstepSampling

        if not isinstance(world.backend, SubstepSampling):
            return
        dt = world.params.dt
        for (env, uav), samples in world.backend.substeps().items():
            start = (int(world.steps[env]) - 1) * dt
            self.samples.setdefault(f"uav_{uav}", []).extend((start + t, state) for t, state in samples)

    def on_episode_end(self, world, env, episode) -> None:
        pass


def episode_samples(frame, episode: int, metadata: dict, rate_hz: float,
                    substeps: Optional[dict] = None) -> Iterator[tuple[float, dict]]:
    """(time since the episode's start, {vehicle: Sample}) at ``rate_hz`` for one recorded episode;
    ``substeps`` (a :class:`SubstepFeed`'s samples) replace the interpolation between decision
    steps by the aircraft's own states."""
    from harness.airframe.model import coordinated_roll_deg
    from harness.world.geodetic import ArenaFrame
    from harness.world.scenario import HomePosition

    home = HomePosition(**metadata["home"])
    arena = ArenaFrame.from_home(home)
    rows = frame[frame["episode"] == episode]
    per_vehicle = {}
    for vehicle, group in rows.groupby("vehicle", observed=True):
        group = group.sort_values("step")
        t = group["time_s"].to_numpy()
        columns = {name: group[name].to_numpy(dtype=float) for name in
                   ("x", "y", "vx", "vy", "ax_cmd", "ay_cmd", "ax_achieved", "ay_achieved", "altitude_m",
                    "airspeed", "roll_deg", "pitch_deg")}
        fine = (substeps or {}).get(str(vehicle))
        if fine:  # the aircraft's own states between the decision steps, after the recorded step 0
            names = {"x": "x", "y": "y", "vx": "vx", "vy": "vy", "altitude_m": "altitude", "airspeed": "airspeed",
                     "roll_deg": "roll_deg", "pitch_deg": "pitch_deg"}
            t_fine = np.array([t[0]] + [when for when, _ in fine])
            for column, key in names.items():
                columns[column + "@fine"] = np.array([columns[column][0]] + [state[key] for _, state in fine])
            columns["@t"] = t_fine
        per_vehicle[str(vehicle)] = (t, columns)
    end = max(t[-1] for t, _ in per_vehicle.values())
    times = np.arange(0.0, end + 1e-9, 1.0 / rate_hz)
    interpolated = {}
    for vehicle, (t, c) in per_vehicle.items():
        def lin(name, c=c, t=t):
            if name + "@fine" in c:
                return np.interp(times, c["@t"], c[name + "@fine"])
            values = c[name]
            if np.isnan(values).all():
                return None
            return np.interp(times, t, np.nan_to_num(values))

        def held(name, c=c, t=t):  # a step's command and mean acceleration hold over the step that ends there
            index = np.clip(np.searchsorted(t, times, side="left"), 0, len(t) - 1)
            return np.nan_to_num(c[name][index])

        x, y, vx, vy = lin("x"), lin("y"), lin("vx"), lin("vy")
        ay = held("ay_achieved")
        altitude, roll, pitch, airspeed = lin("altitude_m"), lin("roll_deg"), lin("pitch_deg"), lin("airspeed")
        if altitude is None:  # a point mass: level flight at home's altitude, coordinated-turn bank
            altitude = np.full_like(times, home.altitude_m)
            roll = coordinated_roll_deg(ay) if vehicle != "target" else np.zeros_like(times)
            pitch = np.zeros_like(times)
            airspeed = np.hypot(vx, vy)
        lat, lon = arena.to_geodetic(x, y)
        climb, rates = _climb_and_body_rates(times, altitude, roll, pitch, vx, vy)
        interpolated[vehicle] = (lat, lon, altitude, vx, vy, roll, pitch, airspeed, held("ax_cmd"), held("ay_cmd"),
                                 held("ax_achieved"), ay, climb, rates)
    for k, t in enumerate(times):
        out = {}
        for vehicle, (lat, lon, alt, vx, vy, roll, pitch, airspeed, axc, ayc, axa, aya, climb,
                      rates) in interpolated.items():
            yaw = (90.0 - math.degrees(math.atan2(vy[k], vx[k]))) % 360.0 if math.hypot(vx[k], vy[k]) > 1e-6 else 0.0
            out[vehicle] = Sample(float(lat[k]), float(lon[k]), float(alt[k]), float(vx[k]), float(vy[k]),
                                  float(roll[k]), float(pitch[k]), yaw, float(airspeed[k]), float(axc[k]),
                                  float(ayc[k]), float(axa[k]), float(aya[k]), float(alt[k] - home.altitude_m),
                                  float(climb[k]), tuple(float(r[k]) for r in rates))
        yield float(t), out


def _climb_and_body_rates(times: np.ndarray, altitude: np.ndarray, roll_deg: np.ndarray, pitch_deg: np.ndarray,
                          vx: np.ndarray, vy: np.ndarray) -> tuple[np.ndarray, tuple]:
    """Vertical speed (up) and body rates p, q, r from the sampled states' time derivatives: the
    Euler angle rates (yaw from the ground track) turned into body axes. A JSBSim run's sub-step
    states make them the aircraft's own; a point mass flies level (climb 0, the turn's yaw rate)."""
    if len(times) < 2:
        zero = np.zeros_like(times)
        return zero, (zero, zero, zero)
    phi, theta = np.radians(roll_deg), np.radians(pitch_deg)
    psi = np.unwrap(np.arctan2(vx, vy))  # compass heading of the track, clockwise from north
    climb = np.gradient(altitude, times)
    phi_dot, theta_dot, psi_dot = (np.gradient(a, times) for a in (phi, theta, psi))
    p = phi_dot - psi_dot * np.sin(theta)
    q = theta_dot * np.cos(phi) + psi_dot * np.sin(phi) * np.cos(theta)
    r = -theta_dot * np.sin(phi) + psi_dot * np.cos(phi) * np.cos(theta)
    return climb, (p, q, r)


class Vehicle:
    """One MAVLink system: its encoder (sequence numbers, signing) and its connection."""

    def __init__(self, name: str, connection, key: Optional[bytes], sent: Callable[[bytes, "Vehicle"], None]):
        mavlink = _mavlink()
        self.name = name
        self.system = SYSTEM_IDS[name]
        self.connection = connection
        self._sent = sent
        self.mav = mavlink.MAVLink(self, srcSystem=self.system, srcComponent=COMPONENT_ID)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.link_id = self.system
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = int((max(time.time(), 1420070400) - 1420070400) * 100_000)
        self.inbox = mavlink.MAVLink(None, srcSystem=255, srcComponent=0)  # parses what the ground sends

    def write(self, buffer: bytes) -> None:  # the encoder's file
        if self.connection is not None:
            self.connection.write(bytes(buffer))
        self._sent(bytes(buffer), self)

    def send(self, message) -> None:
        self.mav.send(message)


class MavlinkStream:
    """Sends a run record's episodes as MAVLink (see the module docstring); paces them, answers
    parameter requests, writes the tlog."""

    def __init__(self, url: Optional[str], params: dict, rate_hz: float = 10.0, speed: Optional[float] = 1.0,
                 tlog: Optional[Path] = None, key: Optional[bytes] = None, wall_start_s: Optional[float] = None):
        self.rate_hz = rate_hz
        self.speed = speed  # None: as fast as possible
        self.params = params
        self.sim_time = 0.0  # simulated seconds since the stream began
        self.wall_start = time.time() if wall_start_s is None else wall_start_s
        self._pace_start = time.perf_counter()
        self._tlog = open(tlog, "wb") if tlog is not None else None
        self.sent = 0
        # A connection per system where the address sends (udpout, tcp); one shared by the four where it
        # listens (udpin, tcpin: one port can be bound once).
        shared = open_connection(url, SYSTEM_IDS["uav_0"]) if url and url.startswith(LISTENING) else None
        self.vehicles = {name: Vehicle(name, shared or (open_connection(url, SYSTEM_IDS[name]) if url else None), key,
                                       self._record) for name in SYSTEM_IDS}
        self._last_heartbeat = -math.inf
        self._text_id = 0  # the last multi-chunk STATUSTEXT's id
        self._running = False
        self._boot = time.perf_counter()

    def _record(self, buffer: bytes, vehicle: Vehicle) -> None:
        self.sent += 1
        if self._tlog is not None:
            usec = int((self.wall_start + self.sim_time) * 1e6) & ~3
            self._tlog.write(struct.pack(">Q", usec) + buffer)

    def close(self) -> None:
        if self._tlog is not None:
            self._tlog.close()
            self._tlog = None
        for vehicle in self.vehicles.values():
            if vehicle.connection is not None:
                vehicle.connection.close()

    # ---- what is sent ---------------------------------------------------------------------------

    def _heartbeats(self) -> None:
        m = _mavlink()
        for vehicle in self.vehicles.values():
            kind = m.MAV_TYPE_QUADROTOR if vehicle.name == "target" else m.MAV_TYPE_FIXED_WING
            base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (m.MAV_MODE_FLAG_SAFETY_ARMED if self._running else 0)
            state = m.MAV_STATE_ACTIVE if self._running else m.MAV_STATE_STANDBY
            vehicle.send(m.MAVLink_heartbeat_message(kind, m.MAV_AUTOPILOT_GENERIC, base, 1 if self._running else 0,
                                                     state, 3))
        self._last_heartbeat = self.sim_time

    def _maybe_heartbeat(self) -> None:
        if self.sim_time - self._last_heartbeat >= 1.0 - 1e-9:
            self._heartbeats()

    def text(self, message: str, severity: int = 6, vehicles=None) -> None:
        """STATUSTEXT; a text longer than one message's 50 bytes goes out in MAVLink 2 chunks of one
        ``id`` (``chunk_seq`` 0, 1, ...), which ground stations join; a last chunk of exactly 50 bytes
        is followed by an empty one, so the end is always marked by a NUL."""
        m = _mavlink()
        data = message.encode()
        chunks = [data[i:i + 50] for i in range(0, len(data), 50)] or [b""]
        if len(chunks) > 1 and len(chunks[-1]) == 50:
            chunks.append(b"")
        text_id = 0  # a text in one message needs no id
        if len(chunks) > 1:
            self._text_id = self._text_id % 0xFFFF + 1
            text_id = self._text_id
        for vehicle in (vehicles or self.vehicles.values()):
            for seq, chunk in enumerate(chunks):
                vehicle.send(m.MAVLink_statustext_message(severity, chunk, text_id, seq))

    def _state(self, samples: dict) -> None:
        m = _mavlink()
        boot_ms = int(round(self.sim_time * 1000)) & 0xFFFFFFFF
        for name, s in samples.items():
            vehicle = self.vehicles[name]
            speed = math.hypot(s.vx, s.vy)
            vehicle.send(m.MAVLink_global_position_int_message(
                boot_ms, int(round(s.lat_deg * 1e7)), int(round(s.lon_deg * 1e7)), int(round(s.alt_m * 1000)),
                int(round(s.rel_alt_m * 1000)), int(round(s.vy * 100)), int(round(s.vx * 100)),
                int(round(-s.climb_mps * 100)), int(round(s.yaw_deg * 100)) % 36000))  # vz positive down
            vehicle.send(m.MAVLink_attitude_message(boot_ms, math.radians(s.roll_deg), math.radians(s.pitch_deg),
                                                    math.radians(s.yaw_deg if s.yaw_deg <= 180 else s.yaw_deg - 360),
                                                    *s.rates))
            vehicle.send(m.MAVLink_vfr_hud_message(s.airspeed, speed, int(round(s.yaw_deg)) % 360,
                                                   50 if self._running else 0, s.alt_m, s.climb_mps))
            sensors = m.MAV_SYS_STATUS_SENSOR_GPS | m.MAV_SYS_STATUS_SENSOR_3D_GYRO
            vehicle.send(m.MAVLink_sys_status_message(sensors, sensors, sensors, 0, 12600, -1, -1, 0, 0, 0, 0, 0, 0))
            vehicle.send(m.MAVLink_gps_raw_int_message(
                int((self.wall_start + self.sim_time) * 1e6), 3, int(round(s.lat_deg * 1e7)),
                int(round(s.lon_deg * 1e7)), int(round(s.alt_m * 1000)), 100, 100, int(round(speed * 100)),
                int(round(s.yaw_deg * 100)) % 36000, 12))
            if name != "target":
                for label, value in (("ax_cmd", s.ax_cmd), ("ay_cmd", s.ay_cmd), ("ax_ach", s.ax_ach),
                                     ("ay_ach", s.ay_ach)):
                    vehicle.send(m.MAVLink_named_value_float_message(boot_ms, label.encode(), value))

    def _answer_requests(self) -> None:
        """PARAM_REQUEST_LIST / PARAM_REQUEST_READ from the ground: PARAM_VALUE of the run's parameters."""
        connections = {id(v.connection): v for v in self.vehicles.values() if v.connection is not None}
        for reader in connections.values():
            while True:
                try:
                    data = reader.connection.recv(4096)
                except (OSError, ValueError):
                    data = b""
                if not data:
                    break
                try:
                    messages = reader.inbox.parse_buffer(data) or []
                except Exception:  # noqa: BLE001 - a garbled or foreign packet is ignored
                    messages = []
                for message in messages:
                    kind = message.get_type()
                    if kind not in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ"):
                        continue
                    for vehicle in self.vehicles.values():
                        if vehicle.connection is reader.connection and message.target_system in (0, vehicle.system):
                            self._answer(vehicle, message)

    def _answer(self, vehicle: Vehicle, message) -> None:
        m = _mavlink()
        if message.get_type() == "PARAM_REQUEST_LIST":
            wanted = list(range(len(PARAMETERS)))
        else:
            name = message.param_id.rstrip("\x00") if isinstance(message.param_id, str) else ""
            wanted = [PARAMETERS.index(name)] if name in PARAMETERS else (
                [message.param_index] if 0 <= message.param_index < len(PARAMETERS) else [])
        for index in wanted:
            name = PARAMETERS[index]
            vehicle.send(m.MAVLink_param_value_message(name.encode(), float(self.params[name]),
                                                       m.MAV_PARAM_TYPE_REAL32, len(PARAMETERS), index))

    # ---- pacing ---------------------------------------------------------------------------------

    def _advance(self, seconds: float) -> None:
        self.sim_time += seconds
        if self.speed is not None:
            due = self._pace_start + self.sim_time / self.speed
            while True:
                self._answer_requests()
                left = due - time.perf_counter()
                if left <= 0:
                    break
                time.sleep(min(left, 0.02))
        else:
            self._answer_requests()

    def idle(self, seconds: float = IDLE_S) -> None:
        """Disarmed heartbeats for ``seconds`` of simulated time (between episodes, at the end); the
        first at once when an episode has just ended, as arming is announced at its start (a ground
        station sees the change then, not up to a second later, or never when the stream ends first)."""
        if self._running:
            self._running = False
            self._heartbeats()
        steps = max(1, int(round(seconds * self.rate_hz)))
        for _ in range(steps):
            self._maybe_heartbeat()
            self._advance(1.0 / self.rate_hz)

    def episode(self, frame, episode: int, metadata: dict, substeps: Optional[dict] = None) -> None:
        """Stream one recorded episode (``substeps``: see :func:`episode_samples`)."""
        rows = frame[frame["episode"] == episode]
        seed = int(rows["seed"].iloc[0])
        self._running = True
        self._heartbeats()
        self.text(f"episode {episode} (seed {seed}) starts")
        obstacles = metadata.get("obstacles", {}).get(str(episode), [])
        self.text(f"capture circle r={metadata.get('capture_radius', 0):g} m around the target; "
                  f"{len(obstacles)} obstacles", vehicles=[self.vehicles["target"]])
        for x, y, radius in obstacles:
            self.text(f"obstacle x={x:.0f} y={y:.0f} r={radius:.0f} m", vehicles=[self.vehicles["target"]])
        events = rows[rows["event"] != ""]
        first = True
        for t, samples in episode_samples(frame, episode, metadata, self.rate_hz, substeps):
            if not first:
                self._advance(1.0 / self.rate_hz)
            first = False
            self._maybe_heartbeat()
            self._state(samples)
        causes = {str(v): str(g["event"].iloc[-1]) for v, g in events.groupby("vehicle", observed=True)}
        if causes and set(causes.values()) <= {"success", "timeout"}:
            outcome = next(iter(causes.values()))
        else:  # who ended it, and how: every system says it, whichever a ground station watches
            outcome = ", ".join(f"{v} {c}" for v, c in causes.items() if v != "target" or c != "target")
        self.text(f"episode {episode}: {outcome or 'ended'}", severity=6 if outcome == "success" else 4)
        self.idle()


def open_connection(url: str, system: int):
    """A pymavlink connection for one system; :class:`StreamError` for an address it cannot open."""
    from pymavlink import mavutil

    kinds = ("udpout:", "udpin:", "udp:", "tcp:", "tcpin:", "udpbcast:")
    if not url.startswith(kinds) or ":" not in url.split(":", 1)[1]:
        raise StreamError(f"--mavlink: expected udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT or tcpin:HOST:PORT; "
                          f"got {url!r}")
    host, _, port = url.split(":", 1)[1].rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise StreamError(f"--mavlink: {url!r}: expected HOST:PORT with a port from 1 to 65535")
    import socket

    try:  # a name that does not resolve is refused here, not found out by every send
        socket.getaddrinfo(host, int(port), proto=socket.IPPROTO_UDP if url.startswith("udp") else socket.IPPROTO_TCP)
    except (socket.gaierror, UnicodeError) as error:
        raise StreamError(f"--mavlink: {url!r}: host {host!r} does not resolve ({error})") from None
    try:
        return mavutil.mavlink_connection(url, source_system=system, source_component=COMPONENT_ID)
    except Exception as error:  # noqa: BLE001 - socket errors, name resolution
        raise StreamError(f"--mavlink: {url!r}: cannot connect ({error})") from None


def stream_record(table, metadata: dict, url: Optional[str], rate_hz: float = 10.0, speed: Optional[float] = 1.0,
                  tlog: Optional[Path] = None, key: Optional[bytes] = None, episodes=None,
                  wall_start_s: Optional[float] = None, progress: Optional[Callable[[int], None]] = None) -> dict:
    """Stream every episode of a run record (or ``episodes``); returns counts for the summary."""
    frame = table.to_pandas()
    chosen = sorted(frame["episode"].unique()) if episodes is None else list(episodes)
    return stream_episodes(((frame[frame["episode"] == e], metadata) for e in chosen), url, rate_hz, speed, tlog,
                           key, wall_start_s, progress, params=run_parameters(metadata))


def stream_episodes(episodes, url: Optional[str], rate_hz: float = 10.0, speed: Optional[float] = 1.0,
                    tlog: Optional[Path] = None, key: Optional[bytes] = None, wall_start_s: Optional[float] = None,
                    progress: Optional[Callable[[int], None]] = None, params: Optional[dict] = None) -> dict:
    """Stream episodes as they come: ``episodes`` yields (record rows of one episode as a pandas
    frame, the record's metadata, and optionally the aircraft's sub-step samples), e.g. each
    episode as soon as it has flown."""
    stream = None
    count = 0
    try:
        for frame, metadata, *fine in episodes:
            if stream is None:
                stream = MavlinkStream(url, params or run_parameters(metadata), rate_hz, speed, tlog, key,
                                       wall_start_s)
                stream.idle()
            stream.episode(frame, int(frame["episode"].iloc[0]), metadata, fine[0] if fine else None)
            count += 1
            if progress is not None:
                progress(1)
    finally:
        if stream is not None:
            stream.close()
    return {"episodes": count, "messages": stream.sent if stream else 0,
            "sim_time_s": stream.sim_time if stream else 0.0}


def run_parameters(metadata: dict) -> dict:
    """The parameters answered to PARAM_REQUEST_*: the record's dt, radii, and the scenario's limits."""
    from harness.world.scenario import ScenarioError, load_scenario, resolve_params

    try:
        params = resolve_params(load_scenario(metadata.get("scenario") or "level0"))
    except ScenarioError:
        params = resolve_params(load_scenario("level0"))
    return {"DT": metadata.get("dt", params.dt), "V_MIN": params.v_min, "V_MAX": params.v_max,
            "AY_MAX": params.ay_max, "R_CAP": metadata.get("capture_radius", params.capture_radius),
            "R_SAFE": metadata.get("safe_radius", params.safe_radius)}


def record_duration_s(table, rate_hz: float) -> float:
    """Simulated seconds a stream of the record lasts (for a tlog that ends now)."""
    frame = table.select(["episode", "time_s"]).to_pandas()
    per_episode = frame.groupby("episode")["time_s"].max()
    ticks = sum(int(np.floor(t * rate_hz + 1e-9)) for t in per_episode) / rate_hz
    return IDLE_S * (len(per_episode) + 1) + ticks
