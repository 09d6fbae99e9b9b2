"""Fixed-wing dynamics backend: a point mass with the airframe-plus-autopilot response, calibrated
on JSBSim (``harness calibrate``).

The JSBSim aircraft do not fly a commanded acceleration at once: the path's lateral acceleration
follows the command like a second-order system with a dead time (roll-in, lift build-up), and the
airspeed follows its reference likewise. This backend flies exactly that, in continuous time
within each decision step, on the point mass's kinematics:

    a_y'' = w_y^2 (a_y,c(t - d_y) - a_y) - 2 z_y w_y a_y'      (the path's lateral acceleration)
    V''   = w_v^2 (V_ref(t - d_v) - V) - 2 z_v w_v V'         (the speed)
    v' = V' t_hat + a_y n_hat,   p' = v

with the airspeed reference ramped over each step to the point mass's next speed
sat[V_min, V_max](|v + (a_x t + a_y n) dt|), as the JSBSim fleet ramps it. The parameters are
tables on airspeed, read from ``aircraft/<name>/design/reduced-order.json``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from harness.dynamics.pointmass import next_speed
from harness.errors import InputError
from harness.world.scenario import WorldParams

MODEL_FILE = "reduced-order.json"
SCHEMA = "harness-reduced-order/1"
SUBSTEPS = 20  # integration substeps per 0.5 s decision: 25 ms, a tenth of the fastest lag fitted


class ModelError(InputError):
    """A missing or unreadable reduced-order model file (one line naming it)."""


@dataclass
class ReducedOrderModel:
    """Per-channel second-order-plus-dead-time parameters, tables on airspeed (m/s)."""

    speeds: list[float]
    ay: dict  # {"omega": [...], "zeta": [...], "delay_s": [...]}
    speed: dict  # the same keys, for the airspeed's response to its reference

    def at(self, channel: str, airspeed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        table = getattr(self, channel)
        return tuple(np.interp(airspeed, self.speeds, table[key]) for key in ("omega", "zeta", "delay_s"))

    @classmethod
    def load(cls, path: Path) -> "ReducedOrderModel":
        """Read a calibrated model; ``ValueError`` with a one-line message naming the file otherwise."""
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            raise ModelError(f"{path}: not a readable reduced-order model ({error.__class__.__name__}); "
                             "run `harness calibrate`") from None
        if not isinstance(data, dict) or data.get("schema") != SCHEMA:
            raise ModelError(f"{path}: schema is not {SCHEMA!r}; run `harness calibrate`")
        model = data["model"]
        return cls(speeds=[float(v) for v in model["speeds"]], ay=model["ay"], speed=model["speed"])

    def to_dict(self) -> dict:
        return {"speeds": self.speeds, "ay": self.ay, "speed": self.speed}


def model_path(aircraft: str) -> Path:
    """The calibrated model file of an airframe (a shipped name or a path): ``FOLDER/design/`` holds it."""
    from harness.airframe.folder import aircraft_folder

    return aircraft_folder(aircraft) / "design" / MODEL_FILE


class ReducedOrderFleet:
    """The backend: point masses whose a_y and airspeed answer their commands as the calibrated
    aircraft-plus-autopilot does. State per UAV beyond position and velocity: a_y and its rate, the
    speed's rate, the previous step's commands (for the dead times), the speed reference."""

    name = "reduced"

    def __init__(self, params: WorldParams, n_envs: int, model: ReducedOrderModel, n_uavs: int = 3,
                 randomisation=None):
        self.params = params
        self.model = model
        self.randomisation = randomisation  # a ReducedRandomisation, or None: the calibrated model itself
        self.n_envs = n_envs
        self.upset = np.zeros((n_envs, n_uavs), dtype=bool)  # a point mass does not depart
        self.upset_reason = np.full((n_envs, n_uavs), "", dtype=object)
        shape = (n_envs, n_uavs)
        self.ay = np.zeros(shape)  # the path's lateral acceleration, m/s^2 (positive left)
        self.ay_rate = np.zeros(shape)
        self.speed_rate = np.zeros(shape)  # d|v|/dt
        self.prev_ay_cmd = np.zeros(shape)
        self.ref = np.zeros(shape)  # the airspeed reference at the start of the step
        self.prev_ref_rate = np.zeros(shape)
        # This episode's parameters relative to the model's (randomisation): multipliers of a_y's and the
        # speed's omega and zeta, seconds added to a_y's dead time; 1, 1, 1, 1 and 0 without it.
        self.draws = np.tile(np.array([1.0, 1.0, 0.0, 1.0, 1.0]), (n_envs, n_uavs, 1))

    def reset(self, env_index: np.ndarray, pos: np.ndarray, vel: np.ndarray, seeds=None) -> None:
        """Start in steady straight flight: no lateral acceleration, the reference at the speed."""
        index = np.asarray(env_index)
        for array in (self.ay, self.ay_rate, self.speed_rate, self.prev_ay_cmd, self.prev_ref_rate):
            array[index] = 0.0
        self.ref[index] = np.sqrt((vel ** 2).sum(-1))
        if self.randomisation is not None:
            if seeds is None:
                raise ValueError("a randomised reduced-order fleet needs each episode's seed")
            r = self.randomisation
            ranges = np.array([r.ay_omega_scale, r.ay_zeta_scale, r.ay_delay_add_s, r.speed_omega_scale,
                               r.speed_zeta_scale])
            for env, seed in zip(index, seeds):
                # A stream of its own per episode (apart from the geometry's and the lasers' noise).
                rng = np.random.default_rng([int(seed), 3])
                self.draws[env] = ranges[:, 0] + (ranges[:, 1] - ranges[:, 0]) * rng.random((self.draws.shape[1], 5))

    def telemetry(self) -> dict[str, np.ndarray]:
        return {}

    STATE = ("ay", "ay_rate", "speed_rate", "prev_ay_cmd", "ref", "prev_ref_rate", "draws")

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Everything the next step depends on beyond positions and velocities (a training checkpoint)."""
        return {name: getattr(self, name).copy() for name in self.STATE}

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        for name in self.STATE:
            setattr(self, name, np.array(arrays[name], dtype=float))

    def step(self, pos: np.ndarray, vel: np.ndarray, accel: np.ndarray,
             active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, dt = self.params, self.params.dt
        h = dt / SUBSTEPS
        pos, vel = pos.copy(), vel.copy()
        ax_cmd, ay_cmd = accel[..., 0], accel[..., 1]
        # The speed reference ramps to the point mass's next speed over the step (as in the JSBSim fleet).
        target = next_speed(self.ref, ax_cmd, ay_cmd, dt, p.v_min, p.v_max)
        ref_rate = (target - self.ref) / dt
        speed = np.sqrt((vel ** 2).sum(-1))
        w_y, z_y, d_y = self.model.at("ay", speed)
        w_v, z_v, d_v = self.model.at("speed", speed)
        if self.randomisation is not None:
            draws = self.draws
            w_y, z_y, w_v, z_v = w_y * draws[..., 0], z_y * draws[..., 1], w_v * draws[..., 3], z_v * draws[..., 4]
            d_y = np.clip(d_y + draws[..., 2], 0.0, 0.999 * dt)  # the command's dead time stays within a step
        ay, ay_rate, speed_rate = self.ay.copy(), self.ay_rate.copy(), self.speed_rate.copy()
        for k in range(SUBSTEPS):
            t = k * h
            # The command, its dead time ago (arriving within a substep, so the delay needs no rounding).
            arrived = np.clip((t + h - d_y) / h, 0.0, 1.0)
            cmd = self.prev_ay_cmd + (ay_cmd - self.prev_ay_cmd) * arrived
            ay_rate = ay_rate + (w_y ** 2 * (cmd - ay) - 2.0 * z_y * w_y * ay_rate) * h
            ay = ay + ay_rate * h
            # The reference ramp, its dead time ago (the previous step's ramp ended at self.ref).
            late = t - d_v
            ref = self.ref + np.where(late >= 0.0, ref_rate, self.prev_ref_rate) * late
            speed_rate = speed_rate + (w_v ** 2 * (ref - speed) - 2.0 * z_v * w_v * speed_rate) * h
            tangent = vel / np.maximum(speed, 1e-9)[..., None]
            normal = np.stack((-tangent[..., 1], tangent[..., 0]), axis=-1)
            vel = vel + (speed_rate[..., None] * tangent + ay[..., None] * normal) * h
            speed = np.sqrt((vel ** 2).sum(-1))
            pos = pos + vel * h
        keep = active[:, None]
        self.ay = np.where(keep, ay, self.ay)
        self.ay_rate = np.where(keep, ay_rate, self.ay_rate)
        self.speed_rate = np.where(keep, speed_rate, self.speed_rate)
        self.prev_ay_cmd = np.where(keep, ay_cmd, self.prev_ay_cmd)
        self.prev_ref_rate = np.where(keep, ref_rate, self.prev_ref_rate)
        self.ref = np.where(keep, target, self.ref)
        return pos, vel


def load_fleet(params: WorldParams, n_envs: int, aircraft: str, path: Optional[Path] = None,
               n_uavs: int = 3, randomisation=None) -> ReducedOrderFleet:
    """The backend for ``aircraft``, its model read from the aircraft folder (or ``path``); with
    ``randomisation`` (a scenario's ``reduced.randomisation``), its parameters drawn per episode."""
    return ReducedOrderFleet(params, n_envs, ReducedOrderModel.load(path or model_path(aircraft)), n_uavs=n_uavs,
                             randomisation=randomisation)
