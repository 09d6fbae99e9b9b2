"""Fixed-wing dynamics backends for the loss budget: the point mass in continuous time, and the ideal
aircraft of an airframe.

``continuous``: the paper's point mass with each decision's command held and integrated over
``SUBSTEPS`` substeps (60 Hz, the JSBSim fleet's rate) instead of the paper's one explicit update:
the heading turns at a_y / V throughout the step, and the speed ramps to the point mass's next speed
sat[V_min, V_max](|v + (a_x t + a_y n) dt|) as every other backend's airspeed reference does. What
it changes against ``pointmass`` is the paper's discrete update alone.

``ideal``: the same, with the bank of a perfectly coordinated turn as its only state: the bank follows
the command's, atan(a_y,c / g), time-optimally within the airframe's measured roll authority (the
peak rate and acceleration of its full-aileron coordinated roll, ``airframe.json``'s
``roll_authority``, interpolated on airspeed), and a_y = g tan(bank) at every instant: the lift
tilts with the bank at once, the turn is never uncoordinated. No autopilot on that airframe can roll
faster (``harness.airframe.flight_tests.time_optimal_roll`` flies the same bound in JSBSim), so what
it loses against ``continuous`` is the airframe's roll authority, and what an autopilot loses
against it is the autopilot's (and the rest of the 6-DoF aircraft's).

Signs: the arena's a_y is positive left (counter-clockwise), and so is the bank here.
"""

from __future__ import annotations

import numpy as np

from harness.dynamics.pointmass import next_speed
from harness.world.scenario import WorldParams

SUBSTEPS = 30  # per 0.5 s decision: 60 Hz


def _turn(vel: np.ndarray, speed: np.ndarray, ay: np.ndarray, h: float) -> np.ndarray:
    """The velocity after ``h`` seconds turning at ``ay`` (positive left), its magnitude set to ``speed``."""
    heading = np.arctan2(vel[..., 1], vel[..., 0]) + ay / np.maximum(speed, 1e-9) * h
    return np.stack((np.cos(heading), np.sin(heading)), axis=-1) * speed[..., None]


class ContinuousPointMassFleet:
    """The point mass with the step's command held and integrated at 60 Hz (no state of its own)."""

    name = "continuous"

    def __init__(self, params: WorldParams, n_envs: int, n_uavs: int = 3):
        self.params = params
        self.upset = np.zeros((n_envs, n_uavs), dtype=bool)  # a point mass does not depart
        self.upset_reason = np.full((n_envs, n_uavs), "", dtype=object)

    def reset(self, env_index: np.ndarray, pos: np.ndarray, vel: np.ndarray, seeds=None) -> None:
        """Nothing to do: no state beyond position and velocity."""

    def telemetry(self) -> dict[str, np.ndarray]:
        return {}

    def lateral(self, ay_cmd: np.ndarray, speed: np.ndarray, h: float) -> np.ndarray:
        """The path's a_y over the next substep: the command, held."""
        return ay_cmd

    def step(self, pos: np.ndarray, vel: np.ndarray, accel: np.ndarray,
             active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, dt = self.params, self.params.dt
        h = dt / SUBSTEPS
        pos, vel = pos.copy(), vel.copy()
        ax_cmd, ay_cmd = accel[..., 0], accel[..., 1]
        start = np.sqrt((vel ** 2).sum(-1))
        rate = (next_speed(start, ax_cmd, ay_cmd, dt, p.v_min, p.v_max) - start) / dt
        for k in range(SUBSTEPS):
            speed = start + rate * (k + 1) * h
            ay = self.lateral(ay_cmd, speed, h)
            turned = _turn(vel, speed, ay, h)
            pos = pos + 0.5 * (vel + turned) * h  # the trapezoid: second order along the arc
            vel = turned
        return pos, vel


def time_optimal_bank(bank: np.ndarray, rate: np.ndarray, target: np.ndarray, rate_max: np.ndarray,
                      accel_max: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """One step of ``h`` seconds of a bank driven time-optimally to ``target`` (rad) within
    |rate| <= ``rate_max`` (rad/s) and |rate'| <= ``accel_max`` (rad/s^2): the rate is steered by at most
    accel_max h toward the largest from which the bank can still stop at the target, the braking curve
    of this discrete update (rate first, then bank): w with w h + w^2 / (2 a) - w h / 2 <= |e|, i.e.
    w = a (sqrt(h^2 / 4 + 2 |e| / a) - h / 2) (sqrt(2 a |e|) as h -> 0), capped at rate_max and at |e| / h
    (an overshoot, where the rate is not a whole number of steps' acceleration, stays below a h^2).
    Returns the new bank and rate."""
    error = target - bank
    braking = accel_max * (np.sqrt(0.25 * h * h + 2.0 * np.abs(error) / accel_max) - 0.5 * h)
    wanted = np.sign(error) * np.minimum(np.minimum(rate_max, braking), np.abs(error) / h)
    rate = rate + np.clip(wanted - rate, -accel_max * h, accel_max * h)
    return bank + rate * h, rate


class IdealAircraftFleet(ContinuousPointMassFleet):
    """The ideal aircraft of one airframe: a coordinated-turn point mass whose bank follows the
    command's bank time-optimally within the airframe's roll authority. State per UAV: bank and its
    rate (rad, rad/s; positive left, as the arena's a_y)."""

    name = "ideal"

    def __init__(self, params: WorldParams, n_envs: int, authority: list[dict], n_uavs: int = 3):
        super().__init__(params, n_envs, n_uavs)
        self.speeds = np.array([row["speed"] for row in authority])
        self.rate_max = np.radians([row["roll_rate_deg_s"] for row in authority])
        self.accel_max = np.radians([row["roll_accel_deg_s2"] for row in authority])
        self.bank = np.zeros((n_envs, n_uavs))
        self.bank_rate = np.zeros((n_envs, n_uavs))

    def reset(self, env_index: np.ndarray, pos: np.ndarray, vel: np.ndarray, seeds=None) -> None:
        """Start wings level (straight flight, as every backend starts)."""
        index = np.asarray(env_index)
        self.bank[index] = 0.0
        self.bank_rate[index] = 0.0

    def lateral(self, ay_cmd: np.ndarray, speed: np.ndarray, h: float) -> np.ndarray:
        """Move the bank a substep toward atan(a_y,c / g); the path's a_y is g tan(bank)."""
        from harness.airframe.model import coordinated_ay, coordinated_bank_deg

        target = np.radians(coordinated_bank_deg(ay_cmd))
        rate_max = np.interp(speed, self.speeds, self.rate_max)
        accel_max = np.interp(speed, self.speeds, self.accel_max)
        bank, rate = time_optimal_bank(self._bank, self._rate, target, rate_max, accel_max, h)
        self._bank, self._rate = bank, rate
        return coordinated_ay(np.degrees(bank))

    def step(self, pos: np.ndarray, vel: np.ndarray, accel: np.ndarray,
             active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._bank, self._rate = self.bank.copy(), self.bank_rate.copy()
        pos, vel = super().step(pos, vel, accel, active)
        keep = active[:, None]
        self.bank = np.where(keep, self._bank, self.bank)
        self.bank_rate = np.where(keep, self._rate, self.bank_rate)
        return pos, vel


def load_ideal_fleet(params: WorldParams, n_envs: int, aircraft: str, n_uavs: int = 3) -> IdealAircraftFleet:
    """The ideal aircraft of ``aircraft`` (a shipped name or a folder), its roll authority read from the
    folder's airframe.json (:class:`harness.airframe.folder.AircraftError` naming the file when absent)."""
    from harness.airframe.facts import roll_authority

    return IdealAircraftFleet(params, n_envs, roll_authority(aircraft), n_uavs=n_uavs)
