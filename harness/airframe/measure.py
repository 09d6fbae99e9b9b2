"""Measurements of an airframe for its ``airframe.json`` (``harness.airframe.facts``): the stall
angle from its own lift, where it trims level, its steady turns, its engines."""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from harness.airframe.folder import AircraftError, AircraftRef
from harness.airframe.model import FT, load_aircraft


def alpha_sweep(fdm, speed: float, alphas_deg: Sequence[float], altitude_m: float = 300.0) -> np.ndarray:
    """The airframe's lift coefficient at each angle of attack: JSBSim's aerodynamic force in wind
    axes at initial conditions (wings level, no rotation, the surfaces at their neutral commands)
    over qbar S. What the airframe's own lift says, whatever its tables or functions are."""
    area = fdm["metrics/Sw-sqft"]
    values = []
    for alpha in alphas_deg:
        fdm["ic/h-sl-ft"] = altitude_m / FT
        fdm["ic/vt-fps"] = speed / FT
        fdm["ic/alpha-deg"] = float(alpha)
        fdm["ic/beta-deg"] = 0.0
        fdm["ic/gamma-deg"] = 0.0
        fdm["ic/phi-deg"] = 0.0
        for rate in ("ic/p-rad_sec", "ic/q-rad_sec", "ic/r-rad_sec"):
            fdm[rate] = 0.0
        fdm.run_ic()
        values.append(fdm["forces/fwz-aero-lbs"] / (fdm["aero/qbar-psf"] * area))
    return np.asarray(values, dtype=float)


def stall_from_lift(alphas_deg: Sequence[float], cl: Sequence[float]) -> Optional[tuple[float, float]]:
    """(alpha, CL) at the lift coefficient's first maximum above zero alpha, or None when the lift
    only grows over the sweep (no stall inside it)."""
    alphas, cl = np.asarray(alphas_deg, float), np.asarray(cl, float)
    for k in range(1, len(cl) - 1):
        if alphas[k] > 0.0 and cl[k] >= cl[k - 1] and cl[k] > cl[k + 1]:
            return float(alphas[k]), float(cl[k])
    return None


def measure_stall(aircraft: AircraftRef, speed: float, step_deg: float = 0.25, max_deg: float = 30.0) -> dict:
    """The stall angle of attack of ``aircraft`` from its lift at ``speed`` (a sweep from -4 deg to
    ``max_deg`` in ``step_deg`` steps).

    Raises
    ------
    AircraftError
        The lift has no maximum inside the sweep.
    """
    fdm = load_aircraft(aircraft)
    alphas = np.round(np.arange(-4.0, max_deg + 1e-9, step_deg), 6)
    cl = alpha_sweep(fdm, speed, alphas)
    found = stall_from_lift(alphas, cl)
    if found is None:
        raise AircraftError(f"aircraft {aircraft}: its lift coefficient grows up to {max_deg:g} deg of angle of "
                            "attack; no stall angle inside the sweep")
    alpha, cl_max = found
    return {"alpha_deg": alpha, "cl_max": cl_max, "speed": float(speed), "alphas_deg": alphas.tolist(),
            "cl": [float(c) for c in cl]}
