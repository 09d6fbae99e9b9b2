"""What a fixed-wing dynamics backend is: :class:`FixedWingBackend`, the sub-step sampling of
6-DoF backends, the backends' names, batches and telemetry columns."""

from __future__ import annotations

from typing import TYPE_CHECKING, Optional, Protocol, Sequence, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    pass

BACKENDS = ("pointmass", "jsbsim", "reduced", "continuous", "ideal")

# Per-aircraft quantities a 6-DoF backend reports after each step (float arrays (N, 3), SI units and
# degrees); the run record stores them as columns of the same names. A backend without attitude
# (the point mass) reports none of them.
# Environments stepped at once when a command is not told (results do not depend on it). JSBSim's
# aircraft are memory-bound: an FDM that the others have pushed out of the cache flies its first
# frames slower, and beyond ~48 environments (144 FDMs) the cache misses outgrow what a larger batch
# saves in the world's per-step overhead (`harness bench jsbsim --envs N`).
DEFAULT_BATCH = {"pointmass": 256, "reduced": 256, "jsbsim": 48, "continuous": 256, "ideal": 256}


def default_batch(backend: str) -> int:
    """The batch (environments stepped at once) a run on ``backend`` uses unless told otherwise."""
    return DEFAULT_BATCH.get(backend, 256)


TELEMETRY_COLUMNS = ("altitude_m", "altitude_error_m", "airspeed", "bank_deg", "roll_deg", "pitch_deg",
                     "load_factor", "sideslip_deg", "alpha_deg", "stall_margin_deg")


@runtime_checkable
class FixedWingBackend(Protocol):
    """What the world needs from a fixed-wing dynamics backend.

    Arrays: N environments, 3 UAVs. ``accel`` holds (a_x, a_y) in m/s^2 in the trajectory frame
    (along the velocity, and its left normal: a positive a_y turns left), already limited.
    """

    name: str
    upset: np.ndarray  # (N, 3) bool after each step: aircraft that departed controlled flight
    upset_reason: np.ndarray  # (N, 3) str: why ('' where none): stall, bank, pitch, altitude, non-finite state

    def reset(self, env_index: np.ndarray, pos: np.ndarray, vel: np.ndarray,
              seeds: Optional[Sequence[int]] = None) -> None:
        """Start the UAVs of ``env_index`` at arena positions and velocities (len(env_index), 3, 2);
        ``seeds`` are each new episode's seed (for turbulence)."""

    def step(self, pos: np.ndarray, vel: np.ndarray, accel: np.ndarray,
             active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance the ``active`` environments by one decision step; returns new (pos, vel) arrays."""

    def telemetry(self) -> dict[str, np.ndarray]:
        """The latest state beyond position and velocity: ``TELEMETRY_COLUMNS`` -> (N, 3) floats and
        ``saturated`` -> (N, 3) comma-joined limiter flags; empty for a backend without them."""


@runtime_checkable
class SubstepSampling(Protocol):
    """A backend that can also report states inside a decision step (JSBSim: its frames), for sinks
    that show more than the decision steps (the MAVLink stream at 10 Hz)."""

    def sample_substeps(self, rate_hz: float) -> None:
        """From now on, keep the state every 1 / ``rate_hz`` s of each step (0 stops)."""

    def substeps(self) -> dict:
        """The last step's samples: {(env, uav): [(seconds into the step, state dict), ...]}, the
        state as ``FlyingAircraft.read`` gives it; the last sample is the step's end."""
