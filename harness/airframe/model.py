"""One JSBSim aircraft from ``aircraft/<name>/``: load it, trim it, read its turn envelope.

JSBSim works in imperial units; everything here takes and returns SI (m, m/s, deg, kg).
The autopilot design and the JSBSim fleet both build on these functions; this module imports
neither.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from harness.airframe.facts import stall_alpha_deg
from harness.airframe.folder import AircraftError, AircraftRef, aircraft_folder, folder_name, jsbsim_paths
from harness.errors import InputError

FT = 0.3048
G = 9.80665


def coordinated_bank_deg(ay):
    """The bank (deg) of a coordinated level turn at the lateral acceleration ``ay`` (m/s^2), same sign:
    atan(a_y / g), the one place the harness writes it."""
    import numpy as np

    value = np.degrees(np.arctan(np.asarray(ay, dtype=float) / G))
    return float(value) if np.ndim(value) == 0 else value


def coordinated_ay(bank_deg):
    """The lateral acceleration (m/s^2) of a coordinated level turn at the bank ``bank_deg``: g tan(bank)."""
    import numpy as np

    value = G * np.tan(np.radians(np.asarray(bank_deg, dtype=float)))
    return float(value) if np.ndim(value) == 0 else value


def coordinated_roll_deg(ay):
    """The bank of a coordinated level turn at the arena's lateral acceleration ``ay`` (m/s^2,
    positive left), in the aircraft's convention (positive right wing down): -atan(a_y / g). What
    the point mass's accelerations imply for an attitude, and what JSBSim's bank is checked against."""
    import numpy as np

    return -np.asarray(coordinated_bank_deg(ay))


GROUND_TRACK_AY_PROPERTIES = ("velocities/u-fps", "velocities/v-fps", "velocities/w-fps", "accelerations/Nx",
                              "accelerations/Ny", "accelerations/Nz", "attitude/phi-rad", "attitude/theta-rad",
                              "velocities/vg-fps")


def ground_track_ay(u_fps: float, v_fps: float, w_fps: float, nx: float, ny: float, nz: float, phi: float,
                    theta: float, vg_fps: float) -> float:
    """Lateral acceleration of the ground track (m/s^2, positive to the right, the aircraft's
    convention): the horizontal inertial acceleration perpendicular to the ground velocity,
    (v_N a_E - v_E a_N) / V_g, the quantity the point mass's a_y means.

    Gravity is vertical, so the horizontal acceleration is the specific force's, g (Nx, Ny, -Nz) in
    body axes; the numerator is the vertical component of v x a, which a rotation keeps, so with the
    body-axis velocity (u, v, w relative to the earth) it is d . (v x a), d = (-sin theta,
    sin phi cos theta, cos phi cos theta) the local down axis in body axes. The autopilot's own
    measurement (``ap/ay-mps2`` in ``Systems/autopilot.xml``) is the same formula, evaluated inside
    the frame at the a_y integral's half rate (and before JSBSim updates the accelerations, so a frame
    behind them); this one reads a state whole. Arguments as ``GROUND_TRACK_AY_PROPERTIES`` holds them."""
    st, ct, sf, cf = math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi)
    numerator = st * (v_fps * nz + w_fps * ny) + ct * (sf * (w_fps * nx + u_fps * nz) + cf * (u_fps * ny - v_fps * nx))
    return G * numerator / max(vg_fps, 1.0)


def measured_ay(fdm) -> float:
    """``ground_track_ay`` of an FDM's current state (m/s^2, positive to the right)."""
    return ground_track_ay(*(fdm[name] for name in GROUND_TRACK_AY_PROPERTIES))


@contextlib.contextmanager
def stdout_to_stderr():
    """JSBSim's C++ messages (load errors among them) go to stdout; send them to stderr instead, so
    that a command's stdout (``--json``) stays clean."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


@contextlib.contextmanager
def quiet_stdout():
    """Silence stdout: JSBSim's turn trim prints to it whatever the debug level (through Python's
    sys.stdout in the jsbsim module, and to file descriptor 1 from C++)."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        os.dup2(saved, 1)
        os.close(devnull)
        os.close(saved)


class TrimError(InputError, RuntimeError):
    """JSBSim could not trim the aircraft at the requested condition."""


@dataclass
class TrimPoint:
    speed: float  # true airspeed, m/s
    bank_deg: float
    trimmed: bool
    alpha_deg: float = math.nan
    beta_deg: float = math.nan
    pitch_deg: float = math.nan
    throttle: float = math.nan
    elevator: float = math.nan  # normalised, elevator command + pitch trim
    aileron: float = math.nan
    rudder: float = math.nan
    load_factor: float = math.nan
    stall_margin_deg: float = math.nan

    def to_dict(self) -> dict:
        return asdict(self)


def load_aircraft(name: AircraftRef = "aerosonde-uav", dt: float = 1.0 / 120.0, root=None):
    """A fresh ``jsbsim.FGFDMExec`` with an airframe loaded (quiet): ``name`` is a shipped name or a
    path to an aircraft folder (:func:`harness.airframe.folder.aircraft_folder`); with ``root``, the
    folder ``root/name`` (a working copy)."""
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    import jsbsim

    if root is not None:  # a working copy: root/<the folder's name>
        folder = Path(root) / folder_name(name)
        if not (folder / f"{folder.name}.xml").is_file():
            raise AircraftError(f"aircraft {name!r}: no {folder.name}.xml in {folder}")
    else:
        folder = aircraft_folder(name)
    paths = jsbsim_paths(folder)
    model = folder / f"{paths.name}.xml"
    with stdout_to_stderr():
        fdm = jsbsim.FGFDMExec(str(paths.aircraft_path.parent), None)
        fdm.set_debug_level(0)
        fdm.set_aircraft_path(str(paths.aircraft_path))
        fdm.set_engine_path(str(paths.engine_path))
        fdm.set_systems_path(str(paths.systems_path))
        # FCS components (pid, lag filters, integrators, actuators) take the time step when they are
        # built: set it before loading, or they run at JSBSim's default 1/120 s whatever the model's rate.
        fdm.set_dt(dt)
        try:
            loaded = fdm.load_model(paths.name)
        except Exception as error:  # JSBSim raises BaseError subclasses on malformed XML
            text = str(error).strip()
            reason = text.splitlines()[0] if text else error.__class__.__name__
            raise AircraftError(f"aircraft {name!r}: JSBSim cannot load {model}: {reason}") from None
    if not loaded:
        raise AircraftError(f"aircraft {name!r}: JSBSim cannot load {model} (see its messages on stderr)")
    start_engines(fdm)
    return fdm


def start_engines(fdm) -> list[int]:
    """Start every engine that is not running, as JSBSim does for an aircraft in flight
    (``FGPropulsion::InitRunning``, what ``propulsion/set-running`` calls: a piston's mixture full
    and magnetos on, a turbine or turboprop lit and spooled; an electric motor needs nothing but is
    marked running). Returns the engines started."""
    propulsion, started = fdm.get_propulsion(), []
    for index in range(propulsion.get_num_engines()):
        if fdm[f"propulsion/engine[{index}]/set-running"] < 0.5:
            propulsion.init_running(index)  # FGPropulsion::InitRunning: mixture, magnetos, then running
            started.append(index)
    return started


def trim(fdm, speed: float, bank_deg: float = 0.0, altitude: float = 300.0, heading_deg: float = 0.0,
         lat_deg: float = 40.0, lon_deg: float = -105.0, aircraft: str = "aerosonde-uav") -> TrimPoint:
    """Trim in level flight (bank 0) or in a steady level turn at ``bank_deg``.

    Raises
    ------
    TrimError
        When JSBSim's trim does not converge.
    AircraftError
        When JSBSim cannot initialise the model at all.
    """
    import jsbsim

    fdm["ic/h-sl-ft"] = altitude / FT
    fdm["ic/vt-fps"] = speed / FT
    fdm["ic/psi-true-deg"] = heading_deg
    fdm["ic/phi-deg"] = bank_deg
    fdm["ic/lat-geod-deg"] = lat_deg
    fdm["ic/long-gc-deg"] = lon_deg
    try:
        fdm.run_ic()
    except Exception as error:  # JSBSim's LogExceptionError: e.g. a property only FlightGear defines
        reason = str(error).strip().splitlines()[-1] if str(error).strip() else type(error).__name__
        raise AircraftError(f"aircraft {aircraft}: JSBSim cannot initialise it ({reason}); `harness aircraft "
                            "prepare` makes a flyable folder of it") from None
    try:
        with quiet_stdout():
            fdm["simulation/do_simple_trim"] = 1 if abs(bank_deg) < 1e-9 else 5
    except jsbsim.TrimFailureError as error:
        raise TrimError(f"trim failed at {speed:g} m/s, bank {bank_deg:g} deg") from error
    alpha = fdm["aero/alpha-deg"]
    return TrimPoint(speed=speed, bank_deg=bank_deg, trimmed=True, alpha_deg=alpha, beta_deg=fdm["aero/beta-deg"],
                     pitch_deg=fdm["attitude/theta-deg"], throttle=fdm["fcs/throttle-cmd-norm"],
                     elevator=fdm["fcs/pitch-trim-cmd-norm"] + fdm["fcs/elevator-cmd-norm"],
                     aileron=fdm["fcs/aileron-cmd-norm"], rudder=fdm["fcs/rudder-cmd-norm"],
                     load_factor=fdm["accelerations/Nz"],
                     stall_margin_deg=stall_alpha_deg(aircraft) - alpha)


# JSBSim's WGS-84 ellipsoid (FGInertial), ft: initial positions are given to it in its own earth axes.
JSBSIM_SEMIMAJOR_FT = 20925646.32546
JSBSIM_SEMIMINOR_FT = 20855486.5951
TRIM_CONTROLS = ("fcs/throttle-cmd-norm", "fcs/elevator-cmd-norm", "fcs/pitch-trim-cmd-norm", "fcs/aileron-cmd-norm",
                 "fcs/rudder-cmd-norm")


@dataclass(frozen=True)
class LevelTrim:
    """A trimmed level flight as initial conditions: body velocity relative to the earth (ft/s, body
    axes), roll and pitch (rad) and the controls the trim found (``TRIM_CONTROLS``). Wherever and on
    whatever heading it is placed, it flies the same trimmed flight."""

    u_fps: float
    v_fps: float
    w_fps: float
    phi_rad: float
    theta_rad: float
    controls: tuple

    @classmethod
    def of(cls, fdm) -> "LevelTrim":
        """The trimmed state of ``fdm`` (just after ``trim``)."""
        return cls(fdm["velocities/u-fps"], fdm["velocities/v-fps"], fdm["velocities/w-fps"], fdm["attitude/phi-rad"],
                   fdm["attitude/theta-rad"], tuple((name, fdm[name]) for name in TRIM_CONTROLS))


_LEVEL_TRIMS: dict = {}


def level_trim(aircraft: str, speed: float, altitude: float, lat_deg: float, lon_deg: float, dt: float,
               root=None) -> LevelTrim:
    """JSBSim's trim in level flight at ``speed`` and ``altitude``, heading north at (``lat_deg``,
    ``lon_deg``), in a fresh FDM, computed once per process and condition.

    The trim point does not depend on where or on which heading it is flown (the earth's rotation
    and the change of gravity over an arena move it far below the trim's own tolerance), so every
    start at one condition reuses one trim: the same initial state whatever was flown before.

    Raises
    ------
    TrimError
        When JSBSim's trim does not converge.
    """
    key = (aircraft, None if root is None else str(root), float(speed), float(altitude), float(lat_deg),
           float(lon_deg), float(dt))
    if key not in _LEVEL_TRIMS:
        fdm = load_aircraft(aircraft, dt=dt, root=root)
        fdm["ap/engage"] = 0
        trim(fdm, speed, 0.0, altitude=altitude, heading_deg=0.0, lat_deg=lat_deg, lon_deg=lon_deg, aircraft=aircraft)
        _LEVEL_TRIMS[key] = LevelTrim.of(fdm)
    return _LEVEL_TRIMS[key]


def earth_position_ft(lat_deg: float, lon_deg: float, altitude_m: float) -> tuple[float, float, float]:
    """JSBSim's earth-centred earth-fixed position (ft) of geodetic (``lat_deg``, ``lon_deg``) at
    ``altitude_m`` above sea level as JSBSim measures it (``position/h-sl-ft``: the distance from
    the earth's centre less the ellipsoid's radius in the same direction).

    The point lies on the ellipsoid's normal at that latitude, so its geodetic latitude is
    ``lat_deg``; the height along the normal is found by a few fixed-point steps.
    """
    a, b = JSBSIM_SEMIMAJOR_FT, JSBSIM_SEMIMINOR_FT
    e2 = 1.0 - (b / a) ** 2
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = a / math.sqrt(1.0 - e2 * math.sin(lat) ** 2)
    target = altitude_m / FT
    height = target
    for _ in range(4):
        x = (n + height) * math.cos(lat) * math.cos(lon)
        y = (n + height) * math.cos(lat) * math.sin(lon)
        z = (n * (1.0 - e2) + height) * math.sin(lat)
        radius = math.sqrt(x * x + y * y + z * z)
        cos_geocentric2 = (x * x + y * y) / (radius * radius)
        sea_level = b / math.sqrt(1.0 - e2 * cos_geocentric2)
        height += target - (radius - sea_level)
    return x, y, z


def initial_conditions_xml(state: LevelTrim, lat_deg: float, lon_deg: float, altitude_m: float,
                           heading_deg: float) -> str:
    """A JSBSim initialization file (version 2) placing ``state`` at a position and compass heading.

    Version 2 gives the position in earth axes, the attitude as Euler angles and the velocity in
    body axes, each set whole: the resulting state does not depend on the initial conditions the
    FDM held before (setting ``ic/*`` properties one by one does, at the last digit)."""
    x, y, z = earth_position_ft(lat_deg, lon_deg, altitude_m)
    psi = math.radians(heading_deg)
    return ('<?xml version="1.0"?>\n<initialize name="start" version="2.0">\n'
            f'  <position frame="ECEF"> <x unit="FT"> {x!r} </x> <y unit="FT"> {y!r} </y> <z unit="FT"> {z!r} </z>'
            ' </position>\n'
            f'  <orientation unit="RAD" frame="LOCAL"> <roll> {state.phi_rad!r} </roll> <pitch> {state.theta_rad!r}'
            f' </pitch> <yaw> {psi!r} </yaw> </orientation>\n'
            f'  <velocity unit="FT/SEC" frame="BODY"> <x> {state.u_fps!r} </x> <y> {state.v_fps!r} </y>'
            f' <z> {state.w_fps!r} </z> </velocity>\n'
            '  <attitude_rate unit="RAD/SEC" frame="BODY"> <roll> 0 </roll> <pitch> 0 </pitch> <yaw> 0 </yaw>'
            ' </attitude_rate>\n</initialize>\n')


def trim_grid(aircraft: str, speeds: Sequence[float], banks: Sequence[float]) -> list[TrimPoint]:
    """Trim every (speed, bank) pair in a fresh FDM; failures are returned with ``trimmed`` False."""
    points = []
    for speed in speeds:
        for bank in banks:
            try:
                points.append(trim(load_aircraft(aircraft), speed, bank, aircraft=aircraft))
            except TrimError:
                points.append(TrimPoint(speed=speed, bank_deg=bank, trimmed=False))
    return points


def turn_envelope(aircraft: str, speeds: Sequence[float], bank_step: float = 1.0,
                  max_bank: float = 80.0) -> list[dict]:
    """The largest steady level-turn bank that trims at each speed, with its load factor and R_min.

    Banks are tried upward in ``bank_step`` steps until trim fails; R_min = V^2 / (g tan(bank)).
    """
    rows = []
    for speed in speeds:
        best: Optional[TrimPoint] = None
        bank = bank_step
        while bank <= max_bank + 1e-9:
            try:
                best = trim(load_aircraft(aircraft), speed, bank, aircraft=aircraft)
            except TrimError:
                break
            bank += bank_step
        if best is None:
            rows.append({"speed": speed, "max_bank_deg": 0.0, "load_factor": 1.0, "radius_min": math.inf,
                         "alpha_deg": math.nan, "stall_margin_deg": math.nan})
            continue
        radius = speed**2 / coordinated_ay(best.bank_deg)
        rows.append({"speed": speed, "max_bank_deg": best.bank_deg, "load_factor": best.load_factor,
                     "radius_min": radius, "alpha_deg": best.alpha_deg, "stall_margin_deg": best.stall_margin_deg})
    return rows


@dataclass
class Linearisation:
    """JSBSim's linear model about the current (trimmed) state, as ``jsbsim.FGLinearization`` gives it:
    12 states (Vt, alpha, theta, q, beta, phi, p, psi, r, lat, lon, alt; ft, rad, s) and 4 inputs
    (throttle, aileron, elevator, rudder; normalised)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    x_names: list
    u_names: list
    alpha_rad: float = 0.0  # the trim's angle of attack (the body and wind axes differ by it)

    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)


def linearise(fdm) -> Linearisation:
    """Linearise a trimmed FDM (takes ~0.1 s)."""
    import jsbsim

    with quiet_stdout():
        lin = jsbsim.FGLinearization(fdm)
    A, B, C, D = (np.asarray(m, dtype=float) for m in lin.state_space)
    return Linearisation(A, B, C, D, list(lin.x_names), list(lin.u_names), float(fdm["aero/alpha-rad"]))


def dynamic_modes(lin: Linearisation) -> dict[str, complex]:
    """Name the classic modes from the eigenvalues: the fastest real one is the roll subsidence, the
    faster oscillation the short period or Dutch roll (told apart by their eigenvectors), the slow
    oscillation the phugoid, the slow real one the spiral."""
    values, vectors = np.linalg.eig(lin.A)
    index = {name: k for k, name in enumerate(lin.x_names)}
    lateral = [index[n] for n in ("Beta", "Phi", "P", "R")]
    longitudinal = [index[n] for n in ("Vt", "Alpha", "Theta", "Q")]
    modes: dict[str, complex] = {}
    oscillatory = [k for k in range(len(values)) if values[k].imag > 1e-6]
    for k in oscillatory:
        weight = np.abs(vectors[:, k])
        if weight[lateral].max() > weight[longitudinal].max():
            modes.setdefault("dutch_roll", values[k])
        elif abs(values[k]) > 1.0:
            modes["short_period"] = values[k]
        else:
            modes["phugoid"] = values[k]
    real = sorted((values[k] for k in range(len(values)) if abs(values[k].imag) < 1e-9 and abs(values[k]) > 1e-6),
                  key=lambda v: v.real)
    if real:
        modes["roll"] = real[0]
        modes["spiral"] = real[-1]
    return modes
