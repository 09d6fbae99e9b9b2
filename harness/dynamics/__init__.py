"""Fixed-wing dynamics backends. Each advances the three UAVs of N environments over one decision
step; the world (``harness.world.rules``) owns everything else (target, lasers, collisions, capture,
rewards): ``pointmass`` (the paper's model), ``jsbsim`` (6-DoF aircraft and their autopilot),
``reduced`` (a point mass with the aircraft-plus-autopilot response calibrated on JSBSim), and for the
loss budget ``continuous`` (the point mass in continuous time) and ``ideal`` (the ideal aircraft of an
airframe: a coordinated turn whose bank moves at the airframe's roll authority; ``harness.dynamics.ideal``).

A backend implements :class:`FixedWingBackend`; :func:`make_backend` builds one by name, and
:data:`BACKENDS` lists the names every command accepts.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from harness.dynamics.protocol import (
    BACKENDS,
    DEFAULT_BATCH,
    TELEMETRY_COLUMNS,
    FixedWingBackend,
    SubstepSampling,
    default_batch,
)

if TYPE_CHECKING:
    from harness.world.scenario import Scenario, WorldParams

__all__ = ["BACKENDS", "DEFAULT_BATCH", "TELEMETRY_COLUMNS", "FixedWingBackend", "SubstepSampling", "default_batch",
           "make_backend"]


def make_backend(backend, params: "WorldParams", n_envs: int, scenario: "Scenario") -> FixedWingBackend:
    """A backend by name (one of :data:`BACKENDS`), or an already built backend passed through."""
    if backend == "pointmass":
        from harness.dynamics.pointmass import PointMassFleet

        return PointMassFleet(params, n_envs)
    if backend == "jsbsim":
        from harness.dynamics.jsbsim_fleet import JSBSimFleet

        return JSBSimFleet(params, n_envs, scenario.jsbsim, scenario.home)
    if backend == "reduced":
        from harness.dynamics.reduced import load_fleet

        return load_fleet(params, n_envs, scenario.jsbsim.aircraft,
                          randomisation=scenario.reduced.randomisation)
    if backend == "continuous":
        from harness.dynamics.ideal import ContinuousPointMassFleet

        return ContinuousPointMassFleet(params, n_envs)
    if backend == "ideal":
        from harness.dynamics.ideal import load_ideal_fleet

        return load_ideal_fleet(params, n_envs, scenario.jsbsim.aircraft)
    if isinstance(backend, str):
        raise ValueError(f"unknown backend {backend!r}; available: {', '.join(BACKENDS)}")
    if not isinstance(backend, FixedWingBackend):
        raise TypeError(f"{type(backend).__name__} is not a fixed-wing backend (see harness.dynamics.FixedWingBackend)")
    return backend
