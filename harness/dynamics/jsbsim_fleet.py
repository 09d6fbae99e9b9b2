"""Fixed-wing dynamics backend: JSBSim 6-DoF aircraft flown by the acceleration-tracking autopilot.

Each UAV is one ``jsbsim.FGFDMExec`` with the airframe from ``aircraft/<name>/``; the autopilot's
control laws are a JSBSim system (``Systems/autopilot.xml``) that runs inside the C++ step, so Python
only writes the commands once per decision step and reads the state back at its end.

Frame convention: ``harness.geodetic`` maps arena metres to geodetic degrees about the scenario's
``home``, and the UAVs fly at ``home.altitude_m``; arena headings are counter-clockwise from +x
(east), JSBSim's psi clockwise from north: psi = 90 deg - heading. A positive arena a_y turns left
(counter-clockwise), which is a negative (left-wing-down) bank.

Command mapping: the point mass's speed update v' = sat(|v + (a_x t + a_y n) dt|) is kept as the
airspeed reference: each decision the reference ramps from its value to the point mass's next
speed (``ap/speed-cmd-mps`` and ``ap/speed-rate-cmd-mps2``), a_y is the lateral-acceleration
command, and the altitude command is home's.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from harness.airframe import FT, STALL_ALPHA_DEG, TrimError, load_aircraft, trim
from harness.dynamics import TELEMETRY_COLUMNS
from harness.dynamics.pointmass import next_speed
from harness.geodetic import ArenaFrame, compass_heading_deg
from harness.scenario import HomePosition, JSBSimSettings, WorldParams, frames_per_step

PREROLL_FRAMES = 15  # frames flown on the trim path so the servo lags settle before engaging


def velocity_bank_deg(phi: float, theta: float, psi: float, alpha: float, beta: float) -> float:
    """Bank of the lift vector about the velocity (wind-axis bank mu, deg) from Euler angles (rad).

    In a steady coordinated level turn mu = atan(a_y / g) and the load factor is 1 / cos(mu); the
    Euler roll differs from mu by a degree or so at high angle of attack.
    """
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    # Work in the heading frame (psi drops out): columns of the body-to-level rotation for yaw 0.
    bx, by, bz = (ct, 0.0, -st), (sf * st, cf, sf * ct), (cf * st, -sf, cf * ct)
    x_wind = [ca * cb * bx[j] + sb * by[j] + sa * cb * bz[j] for j in range(3)]
    z_wind = [-sa * bx[j] + ca * bz[j] for j in range(3)]
    # Level lateral axis: down x x_wind, normalised; the vertical-plane normal: x_wind x y_level.
    y_level = [-x_wind[1], x_wind[0], 0.0]
    norm = math.hypot(y_level[0], y_level[1]) or 1e-12
    y_level = [y_level[0] / norm, y_level[1] / norm, 0.0]
    z_level = [x_wind[1] * y_level[2] - x_wind[2] * y_level[1], x_wind[2] * y_level[0] - x_wind[0] * y_level[2],
               x_wind[0] * y_level[1] - x_wind[1] * y_level[0]]
    along_y = sum(z_wind[j] * y_level[j] for j in range(3))
    along_z = sum(z_wind[j] * z_level[j] for j in range(3))
    return math.degrees(math.atan2(-along_y, along_z))


# Properties read back after each decision step.
STATE_PROPERTIES = ("position/lat-geod-deg", "position/long-gc-deg", "position/h-sl-ft", "velocities/v-east-fps",
                    "velocities/v-north-fps", "velocities/vt-fps", "attitude/phi-rad", "attitude/theta-rad",
                    "attitude/psi-rad", "aero/alpha-rad", "aero/beta-rad", "accelerations/Nx", "accelerations/Ny",
                    "accelerations/Nz", "ap/ay-mps2")
SATURATION_PROPERTIES = ("ap/saturated/bank", "ap/saturated/aileron", "ap/saturated/rudder", "ap/saturated/throttle",
                         "ap/saturated/elevator", "ap/saturated/pitch")


class FlyingAircraft:
    """One JSBSim aircraft with its autopilot: start it trimmed, command it, read it back."""

    def __init__(self, settings: JSBSimSettings, frame: ArenaFrame, params: Optional[WorldParams] = None,
                 root=None):
        self.settings = settings
        self.frame = frame
        self.root = root  # the aircraft folder's parent; None: the project's aircraft/
        self.altitude_m = frame.altitude_m
        self.dt = 1.0 / settings.rate_hz
        self.fdm = None  # loaded afresh by each start()
        self.stall_alpha_deg = STALL_ALPHA_DEG.get(settings.aircraft, math.inf)
        self.v_min = params.v_min if params is not None else 18.0
        self.v_max = params.v_max if params is not None else 35.0
        self.speed_ref = 0.0

    def start(self, x: float, y: float, heading_deg: float, speed: float, seed: int = 0) -> None:
        """Trim in level flight at ``speed`` and place the aircraft at arena (x, y), heading ``heading_deg``.

        The aircraft is trimmed a few frames behind the point and flown there on the trim path while the
        servo lags settle; then the autopilot engages, and wind and turbulence are switched on.
        """
        # A fresh FDM per flight: a reused one carries filter and integrator history across run_ic
        # (measured: returns differing in the 4th digit), so an episode would depend on what its
        # batch slot flew before. Loading costs ~4 ms.
        self.fdm = load_aircraft(self.settings.aircraft, dt=self.dt, root=self.root)
        fdm, s = self.fdm, self.settings
        fdm["ap/engage"] = 0
        for name in ("atmosphere/wind-north-fps", "atmosphere/wind-east-fps", "atmosphere/wind-down-fps"):
            fdm[name] = 0.0
        fdm["atmosphere/turb-type"] = 0
        fdm["simulation/randomseed"] = int(seed) % (2**31 - 1)
        lead = PREROLL_FRAMES * self.dt * speed
        heading = math.radians(heading_deg)
        lat, lon = self.frame.to_geodetic(x - lead * math.cos(heading), y - lead * math.sin(heading))
        try:
            trim(fdm, speed, 0.0, altitude=self.altitude_m, heading_deg=compass_heading_deg(heading_deg),
                 lat_deg=lat, lon_deg=lon, aircraft=s.aircraft)
        except TrimError as error:
            raise TrimError(f"{s.aircraft}: {error}") from None
        self.speed_ref = speed
        self.command(0.0, 0.0)
        fdm["ap/altitude-cmd-m"] = self.altitude_m
        fdm["ap/limit/bank-deg"] = s.bank_limit_deg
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

    def command(self, ax: float, ay: float, duration: float = 0.5) -> None:
        """Arena-frame (a_x, a_y) for the next ``duration`` seconds, as the point mass reads them."""
        fdm = self.fdm
        v = self.speed_ref
        target = next_speed(v, ax, ay, duration, self.v_min, self.v_max)
        fdm["ap/speed-cmd-mps"] = v
        fdm["ap/speed-rate-cmd-mps2"] = (target - v) / duration
        fdm["ap/ramp-start-sec"] = fdm["simulation/sim-time-sec"]
        fdm["ap/ay-cmd-mps2"] = -ay  # arena: positive turns left; aircraft: positive banks right
        self._next_speed_ref = target

    def advance(self, frames: int) -> None:
        run = self.fdm.run
        for _ in range(frames):
            run()
        self.speed_ref = self._next_speed_ref

    def read(self) -> dict:
        """The state in SI and arena terms."""
        fdm = self.fdm
        lat, lon, h_ft, ve, vn, vt, phi, theta, psi, alpha, beta, nx, ny, nz, ay = (fdm[p] for p in STATE_PROPERTIES)
        x, y = self.frame.to_arena(lat, lon)
        return {"x": x, "y": y, "vx": ve * FT, "vy": vn * FT, "airspeed": vt * FT, "altitude": h_ft * FT,
                "roll_deg": math.degrees(phi), "pitch_deg": math.degrees(theta), "alpha_deg": math.degrees(alpha),
                "sideslip_deg": math.degrees(beta), "bank_deg": velocity_bank_deg(phi, theta, psi, alpha, beta),
                "load_factor": math.sqrt(nx * nx + ny * ny + nz * nz), "ay_measured": -ay,
                "saturated": [name.rsplit("/", 1)[1] for name in SATURATION_PROPERTIES if fdm[name] > 0.5]}

    def upset(self, state: dict) -> Optional[str]:
        """Why this state ends the flight (stall, bank, pitch, altitude, non-finite), or None."""
        limits = self.settings.upset
        values = (state["x"], state["y"], state["altitude"], state["airspeed"], state["roll_deg"], state["pitch_deg"])
        if not all(math.isfinite(v) for v in values):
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
        self.aircraft = [[FlyingAircraft(settings, frame, params) for _ in range(n_uavs)] for _ in range(n_envs)]
        self.upset = np.zeros((n_envs, n_uavs), dtype=bool)
        self.upset_reason = np.full((n_envs, n_uavs), "", dtype=object)
        self._telemetry = {name: np.full((n_envs, n_uavs), np.nan) for name in TELEMETRY_COLUMNS}
        self._saturated = np.full((n_envs, n_uavs), "", dtype=object)
        self._sample_every = 0  # frames between sub-step samples (0: none)
        self._substeps: dict = {}

    def sample_substeps(self, rate_hz: float) -> None:
        """Keep the state every 1 / ``rate_hz`` s inside each step (rounded to whole frames); reading
        the state between frames does not change the flight."""
        self._sample_every = max(1, round(self.settings.rate_hz / rate_hz)) if rate_hz > 0 else 0

    def substeps(self) -> dict:
        return self._substeps

    def telemetry(self) -> dict[str, np.ndarray]:
        return {**{name: values.copy() for name, values in self._telemetry.items()},
                "saturated": self._saturated.copy()}

    def _store(self, env: int, i: int, state: dict) -> None:
        craft, t = self.aircraft[env][i], self._telemetry
        t["altitude_m"][env, i] = state["altitude"]
        t["altitude_error_m"][env, i] = state["altitude"] - craft.altitude_m
        t["airspeed"][env, i] = state["airspeed"]
        for name in ("bank_deg", "roll_deg", "pitch_deg", "load_factor", "sideslip_deg", "alpha_deg"):
            t[name][env, i] = state[name]
        t["stall_margin_deg"][env, i] = craft.stall_alpha_deg - state["alpha_deg"]
        self._saturated[env, i] = ",".join(state["saturated"])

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
                self._store(env, i, craft.read())
            self.upset[env] = False
            self.upset_reason[env] = ""

    def step(self, pos: np.ndarray, vel: np.ndarray, accel: np.ndarray,
             active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        new_pos, new_vel = pos.copy(), vel.copy()
        duration = self.params.dt
        self._substeps = {}
        for env in np.flatnonzero(active):
            for i, craft in enumerate(self.aircraft[env]):
                craft.command(float(accel[env, i, 0]), float(accel[env, i, 1]), duration)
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
                state = craft.read()
                self._store(env, i, state)
                new_pos[env, i] = (state["x"], state["y"])
                new_vel[env, i] = (state["vx"], state["vy"])
                reason = craft.upset(state)
                self.upset[env, i] = reason is not None
                self.upset_reason[env, i] = reason or ""
                if reason == "non-finite state":
                    new_pos[env, i], new_vel[env, i] = pos[env, i], vel[env, i]
        return new_pos, new_vel
