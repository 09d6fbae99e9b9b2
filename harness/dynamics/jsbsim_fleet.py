"""Fixed-wing dynamics backend: JSBSim 6-DoF aircraft flown by the acceleration-tracking autopilot.

Each UAV is one ``jsbsim.FGFDMExec`` with the airframe from ``aircraft/<name>/``; the autopilot's
control laws are a JSBSim system (``Systems/autopilot.xml``) that runs inside the C++ step, so Python
only writes the commands once per decision step and reads the state back at its end.

Frame convention: ``harness.world.geodetic`` maps arena metres to geodetic degrees about the scenario's
``home``, and the UAVs fly at ``home.altitude_m``; arena headings are counter-clockwise from +x
(east), JSBSim's psi clockwise from north: psi = 90 deg - heading. A positive arena a_y turns left
(counter-clockwise), which is a negative (left-wing-down) bank.

Command mapping: the point mass's speed update v' = sat(|v + (a_x t + a_y n) dt|) is kept as the
airspeed reference: each decision the reference ramps from its value to the point mass's next
speed (``ap/speed-cmd-mps`` and ``ap/speed-rate-cmd-mps2``), a_y is the lateral-acceleration
command, and the altitude command is home's.
"""

from __future__ import annotations

import atexit
import contextlib
import math
import os
import tempfile
from pathlib import Path
from typing import Optional

import numpy as np

from harness.airframe.facts import FACTS_FILE, level_trim_range, stall_alpha_deg
from harness.airframe.folder import AircraftError, aircraft_folder, folder_name
from harness.airframe.model import (
    FT,
    TrimError,
    ground_track_ay,
    initial_conditions_xml,
    level_trim,
    load_aircraft,
)
from harness.dynamics.pointmass import next_speed
from harness.dynamics.protocol import TELEMETRY_COLUMNS
from harness.world.geodetic import ArenaFrame, compass_heading_deg
from harness.world.scenario import HomePosition, JSBSimSettings, WorldParams, frames_per_step

PREROLL_FRAMES = 15  # frames flown on the trim path so the servo lags settle before engaging


def velocity_bank_deg(phi: float, theta: float, psi: float, alpha: float, beta: float) -> float:
    """Bank of the lift vector about the velocity (wind-axis bank mu, deg) from Euler angles (rad).

    In a steady coordinated level turn mu = atan(a_y / g) and the load factor is 1 / cos(mu); the
    Euler roll differs from mu by a degree or so at high angle of attack.
    """
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    # In the heading frame (psi drops out): the wind x axis is ca cb bx + sb by + sa cb bz and the
    # wind z axis -sa bx + ca bz, with bx, by, bz the body axes for yaw 0 (columns of body-to-level).
    xw0 = ca * cb * ct + sb * sf * st + sa * cb * cf * st
    xw1 = sb * cf - sa * cb * sf
    xw2 = -ca * cb * st + sb * sf * ct + sa * cb * cf * ct
    zw0, zw1, zw2 = -sa * ct + ca * cf * st, -ca * sf, sa * st + ca * cf * ct
    # Level lateral axis: down x x_wind, normalised; the vertical-plane normal: x_wind x y_level.
    norm = math.hypot(xw1, xw0) or 1e-12
    yl0, yl1 = -xw1 / norm, xw0 / norm
    along_y = zw0 * yl0 + zw1 * yl1
    along_z = -zw0 * xw2 * yl1 + zw1 * xw2 * yl0 + zw2 * (xw0 * yl1 - xw1 * yl0)
    return math.degrees(math.atan2(-along_y, along_z))


# Properties read back after each decision step.
STATE_PROPERTIES = ("position/lat-geod-deg", "position/long-gc-deg", "position/h-sl-ft", "velocities/v-east-fps",
                    "velocities/v-north-fps", "velocities/vt-fps", "attitude/phi-rad", "attitude/theta-rad",
                    "attitude/psi-rad", "aero/alpha-rad", "aero/beta-rad", "accelerations/Nx", "accelerations/Ny",
                    "accelerations/Nz", "velocities/u-fps", "velocities/v-fps", "velocities/w-fps",
                    "velocities/vg-fps")
RESTORED_PREFIXES = ("ap/", "fcs/", "atmosphere/")  # properties put back to their loaded values at each start
# The autopilot's bank command before its limit, its clipped surface and throttle commands, and the
# limits (Systems/autopilot.xml): read back for the saturation flags.
COMMAND_PROPERTIES = ("ap/bank-cmd-raw-rad", "ap/aileron-cmd-raw", "ap/rudder-cmd-raw", "ap/throttle-cmd-raw",
                      "ap/elevator-cmd-raw", "ap/limit/bank-deg", "ap/limit/pitch-deg")


def saturation_flags(bank_cmd_rad: float, aileron: float, rudder: float, throttle: float, elevator: float,
                     bank_limit_deg: float, pitch_limit_deg: float, pitch_deg: float) -> list[str]:
    """The limits clipping the autopilot's commands (bank, aileron, rudder, throttle, elevator) or
    exceeded (pitch) at this frame, in that order, from the bank command before its limit and the
    other commands after theirs (at a limit: clipped): the conditions the integrator triggers in
    autopilot.xml hold on."""
    flags = []
    if abs(bank_cmd_rad) > math.radians(bank_limit_deg):
        flags.append("bank")
    if abs(aileron) > 0.999:
        flags.append("aileron")
    if abs(rudder) >= 1.0:
        flags.append("rudder")
    if throttle <= 0.0 or throttle >= 1.0:
        flags.append("throttle")
    if abs(elevator) >= 1.0:
        flags.append("elevator")
    if abs(pitch_deg) > pitch_limit_deg:
        flags.append("pitch")
    return flags


def writable_properties(fdm, prefixes=RESTORED_PREFIXES) -> list[str]:
    """The writable properties under ``prefixes`` (JSBSim's catalogue marks them RW)."""
    names = []
    for prefix in prefixes:
        for line in fdm.query_property_catalog(prefix).splitlines():
            name, _, access = line.strip().partition(" ")
            if name.startswith(prefix) and "W" in access:
                names.append(name)
    return names


class _InitialConditionsFile:
    """The process's initialization file, rewritten in place for each start: JSBSim reads it at once
    (``load_ic``), so one file serves every aircraft of the process, and a write into the open file
    spares an open and a close per start (slow on some disks). The file is removed at exit; those of
    processes that ended without (a worker ends with ``os._exit``, a killed run with a signal) are
    removed by the next process that makes one."""

    def __init__(self) -> None:
        folder, user = Path(tempfile.gettempdir()), os.getuid() if hasattr(os, "getuid") else 0
        for stale in folder.glob(f"harness-ic-{user}-*.xml"):
            with contextlib.suppress(ValueError, OSError):
                if not _process_alive(int(stale.stem.rsplit("-", 1)[1])):
                    stale.unlink()
        self.pid = os.getpid()
        self.path = str(folder / f"harness-ic-{user}-{self.pid}.xml")
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o600)
        atexit.register(self._remove)

    def write(self, text: str) -> str:
        data = text.encode()
        os.pwrite(self.fd, data, 0)
        os.ftruncate(self.fd, len(data))
        return self.path

    def _remove(self) -> None:
        if os.getpid() == self.pid:  # not from a forked child: the file is its parent's
            with contextlib.suppress(OSError):
                os.close(self.fd)
                os.unlink(self.path)


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


_IC_FILE: list = []


def initial_conditions_file() -> _InitialConditionsFile:
    """This process's initialization file (made on first use, and anew in a forked child)."""
    if not _IC_FILE or _IC_FILE[0].pid != os.getpid():
        _IC_FILE[:] = [_InitialConditionsFile()]
    return _IC_FILE[0]


class FlyingAircraft:
    """One JSBSim aircraft with its autopilot: start it trimmed, command it, read it back."""

    def __init__(self, settings: JSBSimSettings, frame: ArenaFrame, params: Optional[WorldParams] = None,
                 root=None):
        self.settings = settings
        self.frame = frame
        self.root = root  # the aircraft folder's parent; None: the project's aircraft/
        self.altitude_m = frame.altitude_m
        self.dt = 1.0 / settings.rate_hz
        self.fdm = None  # loaded by the first start(), reset by the next ones
        folder = Path(root) / folder_name(settings.aircraft) if root is not None else aircraft_folder(settings.aircraft)
        self.stall_alpha_deg = stall_alpha_deg(folder)  # measured from the airframe's lift (airframe.json)
        if not math.isfinite(self.stall_alpha_deg):
            raise AircraftError(f"aircraft {settings.aircraft}: no {FACTS_FILE} in {folder} (its stall angle, "
                                "trims and envelope); make a flyable folder with `harness aircraft prepare`")
        # The airspeed reference's bounds: the speeds the airframe holds in level flight (measured),
        # not autopilot.xml's defaults (18-35 m/s), which would clamp a faster airframe's reference.
        self.speed_limits = level_trim_range(folder)
        self.v_min = params.v_min if params is not None else 18.0
        self.v_max = params.v_max if params is not None else 35.0
        self.speed_ref = 0.0

    def start(self, x: float, y: float, heading_deg: float, speed: float, seed: int = 0) -> None:
        """Trim in level flight at ``speed`` and place the aircraft at arena (x, y), heading ``heading_deg``.

        The aircraft is placed a few frames behind the point and flown there on the trim path while
        the servo lags settle; then the autopilot engages, and wind and turbulence are switched on.
        A ``speed`` outside the airframe's level-trim range (airframe.json; flown only with
        ``--allow-envelope-exceedance``) starts at the nearest speed of the range, the one the airspeed
        reference is bounded to as well.
        """
        s = self.settings
        if self.speed_limits is not None:
            speed = min(max(speed, self.speed_limits[0]), self.speed_limits[1])
        try:
            trimmed = level_trim(s.aircraft, speed, self.altitude_m, self.frame.lat0, self.frame.lon0, self.dt,
                                 root=self.root)
        except TrimError as error:
            raise TrimError(f"{s.aircraft}: {error}") from None
        fdm = self._fresh_fdm()
        fdm["simulation/randomseed"] = int(seed) % (2**31 - 1)
        lead = PREROLL_FRAMES * self.dt * speed
        heading = math.radians(heading_deg)
        lat, lon = self.frame.to_geodetic(x - lead * math.cos(heading), y - lead * math.sin(heading))
        fdm.load_ic(initial_conditions_file().write(initial_conditions_xml(trimmed, lat, lon, self.altitude_m,
                                                                          compass_heading_deg(heading_deg))), False)
        for name, value in trimmed.controls:
            fdm[name] = value
        fdm.run_ic()
        self.speed_ref = speed
        self.command(0.0, 0.0)
        fdm["ap/altitude-cmd-m"] = self.altitude_m
        fdm["ap/limit/bank-deg"] = s.bank_limit_deg
        if self.speed_limits is not None:
            fdm["ap/limit/speed-min-mps"], fdm["ap/limit/speed-max-mps"] = self.speed_limits
        for _ in range(PREROLL_FRAMES):
            fdm.run()
        fdm["ap/engage"] = 1
        self.command(0.0, 0.0)
        wind = s.wind
        fdm["atmosphere/wind-north-fps"] = wind.north_mps / FT
        fdm["atmosphere/wind-east-fps"] = wind.east_mps / FT
        fdm["atmosphere/wind-down-fps"] = wind.down_mps / FT
        if wind.turbulence == "milspec":
            fdm["atmosphere/turb-type"] = 3
            fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = wind.turbulence_windspeed_20ft_mps / FT
            fdm["atmosphere/turbulence/milspec/severity"] = wind.turbulence_severity

    def _fresh_fdm(self):
        """The aircraft's FDM as freshly loaded: loaded on the first start, reset on later ones.

        A reset (``reset_to_initial_conditions``) clears JSBSim's filters and integrators but not the
        values properties hold, and some are read before they are written in a frame (the
        autopilot's saturation flags feed its integrator triggers): every writable ``ap/``, ``fcs/``
        and ``atmosphere/`` property that changed goes back to its value after loading, so a flight
        does not depend on the flights before it. A reset does not clear the MIL-spec turbulence
        filters, so with turbulence every start loads the aircraft afresh (a load costs far more than
        a reset: it parses the airframe's files).
        """
        if self.fdm is None or self.settings.wind.turbulence != "none":
            self.fdm = load_aircraft(self.settings.aircraft, dt=self.dt, root=self.root)
            manager = self.fdm.get_property_manager()
            self._loaded_values = [(node, node.get_double_value()) for node in
                                   (manager.get_node(name) for name in writable_properties(self.fdm))]
            self._bind()
        else:
            self.fdm.reset_to_initial_conditions(2)  # 2: without run_ic; the caller sets the state first
            for node, value in self._loaded_values:
                if node.get_double_value() != value:
                    node.set_double_value(value)
        return self.fdm

    def _bind(self) -> None:
        """Property nodes of the freshly loaded FDM: reading and writing through them skips the
        path lookup of ``fdm[name]``."""
        node = self.fdm.get_property_manager().get_node
        self._read_nodes = [node(name) for name in STATE_PROPERTIES + COMMAND_PROPERTIES]
        self._command_nodes = [node(name) for name in ("ap/speed-cmd-mps", "ap/speed-rate-cmd-mps2",
                                                       "ap/ramp-start-sec", "ap/ay-cmd-mps2")]
        self._time_node = node("simulation/sim-time-sec")

    def command(self, ax: float, ay: float, duration: float = 0.5) -> None:
        """Arena-frame (a_x, a_y) for the next ``duration`` seconds, as the point mass reads them."""
        self.command_speed(next_speed(self.speed_ref, ax, ay, duration, self.v_min, self.v_max), ay, duration)

    def command_speed(self, target: float, ay: float, duration: float = 0.5) -> None:
        """The airspeed reference ramped from its value to ``target`` (the point mass's next speed for
        this step's command) over ``duration`` seconds, and the arena-frame lateral acceleration ``ay``."""
        v = self.speed_ref
        speed, rate, ramp_start, ay_cmd = self._command_nodes
        speed.set_double_value(v)
        rate.set_double_value((target - v) / duration)
        ramp_start.set_double_value(self._time_node.get_double_value())
        ay_cmd.set_double_value(-ay)  # arena: positive turns left; aircraft: positive banks right
        self._next_speed_ref = target

    def advance(self, frames: int) -> None:
        run = self.fdm.run
        for _ in range(frames):
            run()
        self.speed_ref = self._next_speed_ref

    def read(self) -> dict:
        """The state in SI and arena terms."""
        return self.state(self.values())

    def values(self) -> list[float]:
        """The raw property values a state is made of (``STATE_PROPERTIES``, ``COMMAND_PROPERTIES``)."""
        return [node.get_double_value() for node in self._read_nodes]

    def kinematics(self, values: list[float]) -> dict:
        """The part of ``state(values)`` a decision step needs (position, velocity, the upset checks)."""
        lat, lon, h_ft, ve, vn, vt, phi, theta, _, alpha = values[:10]
        x, y = self.frame.to_arena(lat, lon)
        return {"x": x, "y": y, "vx": ve * FT, "vy": vn * FT, "airspeed": vt * FT, "altitude": h_ft * FT,
                "roll_deg": math.degrees(phi), "pitch_deg": math.degrees(theta), "alpha_deg": math.degrees(alpha)}

    def state(self, values: list[float]) -> dict:
        """``kinematics`` plus the telemetry: sideslip, bank of the lift vector, load factor, the
        ground track's a_y and the saturated limits."""
        (_, _, _, _, _, _, phi, theta, psi, alpha, beta, nx, ny, nz, u, v, w, vg, bank_cmd, aileron, rudder,
         throttle, elevator, bank_limit, pitch_limit) = values
        state = self.kinematics(values)
        state.update(sideslip_deg=math.degrees(beta), bank_deg=velocity_bank_deg(phi, theta, psi, alpha, beta),
                     load_factor=math.sqrt(nx * nx + ny * ny + nz * nz),
                     ay_measured=-ground_track_ay(u, v, w, nx, ny, nz, phi, theta, vg),
                     saturated=saturation_flags(bank_cmd, aileron, rudder, throttle, elevator, bank_limit,
                                                pitch_limit, state["pitch_deg"]))
        return state

    def upset(self, state: dict) -> Optional[str]:
        """Why this state ends the flight (stall, bank, pitch, altitude, non-finite), or None."""
        limits = self.settings.upset
        # one sum: NaN or infinity in any of them makes it non-finite
        if not math.isfinite(state["x"] + state["y"] + state["altitude"] + state["airspeed"] + state["roll_deg"]
                             + state["pitch_deg"]):
            return "non-finite state"
        if state["alpha_deg"] > self.stall_alpha_deg + limits.stall_margin_deg:
            return "stall"
        if abs(state["roll_deg"]) > limits.bank_deg:
            return "bank"
        if abs(state["pitch_deg"]) > limits.pitch_deg:
            return "pitch"
        if state["altitude"] < self.altitude_m - limits.altitude_floor_m:
            return "altitude"
        return None


# Aircraft of fleets that have ended, by what they were built for: a new fleet (the next shard, the
# next level of a protocol) takes them instead of loading FDMs again. A flight does not depend on
# what its aircraft flew before, so this changes no result.
_IDLE_AIRCRAFT: dict = {}


def _aircraft_key(settings: JSBSimSettings, frame: ArenaFrame, params: WorldParams) -> tuple:
    return settings.model_dump_json(), frame, params.v_min, params.v_max


class JSBSimFleet:
    """The backend the world plugs in: ``n_envs`` x 3 aircraft, advanced by one decision step at a time.

    After each ``step``, ``upset`` (N, 3) marks aircraft that departed (the world ends those episodes
    with the cause 'upset'), ``upset_reason`` names why, and ``telemetry()`` gives per-aircraft
    altitude, airspeed, bank, roll, pitch, load factor, sideslip, angle of attack, stall margin and
    saturation flags for the run record.
    """

    name = "jsbsim"

    def __init__(self, params: WorldParams, n_envs: int, settings: JSBSimSettings,
                 home: Optional[HomePosition] = None, n_uavs: int = 3):
        self.params = params
        self.settings = settings
        self.n_envs = n_envs
        self.frames = frames_per_step(settings.rate_hz, params.dt)
        frame = ArenaFrame.from_home(home if home is not None else HomePosition())
        self._key = _aircraft_key(settings, frame, params)
        idle = _IDLE_AIRCRAFT.setdefault(self._key, [])
        self.aircraft = [[idle.pop() if idle else FlyingAircraft(settings, frame, params) for _ in range(n_uavs)]
                         for _ in range(n_envs)]
        self.upset = np.zeros((n_envs, n_uavs), dtype=bool)
        self.upset_reason = np.full((n_envs, n_uavs), "", dtype=object)
        self._telemetry = {name: np.full((n_envs, n_uavs), np.nan) for name in TELEMETRY_COLUMNS}
        self._saturated = np.full((n_envs, n_uavs), "", dtype=object)
        self._sample_every = 0  # frames between sub-step samples (0: none)
        self._substeps: dict = {}
        # Each aircraft's raw values after its last step; the telemetry is made from them when asked
        # for (only the run record asks), not at every step.
        self._values: dict = {}
        self._stale: set = set()

    def close(self) -> None:
        """Hand the aircraft to the next fleet built for the same settings (done when the fleet goes)."""
        aircraft, self.aircraft = getattr(self, "aircraft", []), []
        _IDLE_AIRCRAFT.setdefault(self._key, []).extend(craft for row in aircraft for craft in row)

    def __del__(self) -> None:
        if getattr(self, "aircraft", None):
            self.close()

    def sample_substeps(self, rate_hz: float) -> None:
        """Keep the state every 1 / ``rate_hz`` s inside each step (rounded to whole frames); reading
        the state between frames does not change the flight."""
        self._sample_every = max(1, round(self.settings.rate_hz / rate_hz)) if rate_hz > 0 else 0

    def substeps(self) -> dict:
        return self._substeps

    def telemetry(self) -> dict[str, np.ndarray]:
        if self._stale:
            keys = sorted(self._stale)
            self._store(np.array([env for env, _ in keys]), np.array([i for _, i in keys]),
                        [self.aircraft[env][i].state(self._values[env, i]) for env, i in keys])
            self._stale.clear()
        return {**{name: values.copy() for name, values in self._telemetry.items()},
                "saturated": self._saturated.copy()}

    def _store(self, envs, uavs, states: list[dict]) -> None:
        """Telemetry of aircraft (``envs[k]``, ``uavs[k]``) from their states, one array write per column."""
        t = self._telemetry
        altitude = np.array([state["altitude"] for state in states])
        alpha = np.array([state["alpha_deg"] for state in states])
        t["altitude_m"][envs, uavs] = altitude
        t["altitude_error_m"][envs, uavs] = altitude - self.aircraft[0][0].altitude_m
        for name in ("airspeed", "bank_deg", "roll_deg", "pitch_deg", "load_factor", "sideslip_deg"):
            t[name][envs, uavs] = [state[name] for state in states]
        t["alpha_deg"][envs, uavs] = alpha
        t["stall_margin_deg"][envs, uavs] = self.aircraft[0][0].stall_alpha_deg - alpha
        self._saturated[envs, uavs] = [",".join(state["saturated"]) for state in states]

    def reset(self, env_index: np.ndarray, pos: np.ndarray, vel: np.ndarray, seeds=None) -> None:
        """Trim and start the aircraft of ``env_index``; turbulence is seeded from each episode's seed,
        so an episode flies the same whatever the batch."""
        for k, env in enumerate(np.asarray(env_index)):
            episode_seed = int(seeds[k]) if seeds is not None else int(env)
            for i, craft in enumerate(self.aircraft[env]):
                speed = float(np.hypot(*vel[k, i]))
                heading = math.degrees(math.atan2(vel[k, i, 1], vel[k, i, 0]))
                craft.start(float(pos[k, i, 0]), float(pos[k, i, 1]), heading, speed,
                            seed=3 * episode_seed + i)
                self._values[int(env), i] = craft.values()
                self._stale.add((int(env), i))
            self.upset[env] = False
            self.upset_reason[env] = ""

    def step(self, pos: np.ndarray, vel: np.ndarray, accel: np.ndarray,
             active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        new_pos, new_vel = pos.copy(), vel.copy()
        duration = self.params.dt
        self._substeps = {}
        envs = np.flatnonzero(active)
        # The point mass's next speed of every active aircraft in one call (elementwise, so each
        # aircraft's value does not depend on the others').
        speeds = np.array([[craft.speed_ref for craft in self.aircraft[env]] for env in envs]).reshape(len(envs), -1)
        targets = next_speed(speeds, accel[envs, :, 0], accel[envs, :, 1], duration, self.params.v_min,
                             self.params.v_max) if len(envs) else speeds
        states, reasons = [], []
        targets, lateral = targets.tolist(), accel[envs, :, 1].tolist()  # Python floats, read once
        for k, env in enumerate(envs):
            for i, craft in enumerate(self.aircraft[env]):
                craft.command_speed(targets[k][i], lateral[k][i], duration)
                if self._sample_every:
                    samples, done = [], 0
                    while done < self.frames:
                        chunk = min(self._sample_every, self.frames - done)
                        craft.advance(chunk)
                        done += chunk
                        samples.append((done * craft.dt, craft.read()))
                    self._substeps[int(env), i] = samples
                else:
                    craft.advance(self.frames)
                values = craft.values()
                self._values[int(env), i] = values
                self._stale.add((int(env), i))
                state = craft.kinematics(values)
                states.append(state)
                reasons.append(craft.upset(state))
        if not states:
            return new_pos, new_vel
        n_uavs = self.upset.shape[1]
        env_of, uav_of = np.repeat(envs, n_uavs), np.tile(np.arange(n_uavs), len(envs))
        new_pos[env_of, uav_of] = [(state["x"], state["y"]) for state in states]
        new_vel[env_of, uav_of] = [(state["vx"], state["vy"]) for state in states]
        self.upset[env_of, uav_of] = [reason is not None for reason in reasons]
        self.upset_reason[env_of, uav_of] = [reason or "" for reason in reasons]
        lost = [k for k, reason in enumerate(reasons) if reason == "non-finite state"]
        if lost:  # a non-finite state keeps the last finite position and velocity
            new_pos[env_of[lost], uav_of[lost]] = pos[env_of[lost], uav_of[lost]]
            new_vel[env_of[lost], uav_of[lost]] = vel[env_of[lost], uav_of[lost]]
        return new_pos, new_vel
