"""Fixed input features of a pursuer actor, computed from its own observation.

A memoryless MLP fed the paper's observation (absolute positions, world-frame velocity) has to
rebuild a teammate's place *relative to its own heading* before it can turn away from it: a product
of inputs, which ReLU layers fit poorly from the few states where a teammate is close. Without these
features the learned pursuers collided with each other five times as often as the scripted law
they imitate (README, "Shipped policies": the level-3 cross-play of the policies before them, 160
teammate collisions in 1000 episodes against 32, with a stationary target). The feature set below
hands the actor that geometry; it is a parameter-free
function of the observation, so the policy still sees nothing the paper's actor does not (a named
departure in the card: ``networks.<net>.features``).

The same function serves numpy (``harness.policies.actors.MLPActor``) and torch (training, ONNX export):
it uses only operations both spell alike, with ``xp`` the array module.
"""

from __future__ import annotations

from typing import Any

from harness.world.observation import ObservationLayout

# name -> number of features appended to the observation
FEATURE_SETS = {"teammates-heading-frame": 8}


def feature_count(name: str | None) -> int:
    """How many inputs feature set ``name`` adds (0 for None); unknown names raise ValueError."""
    if name is None:
        return 0
    if name not in FEATURE_SETS:
        raise ValueError(f"unknown actor feature set {name!r}; available: {', '.join(FEATURE_SETS)}")
    return FEATURE_SETS[name]


# The pursuer layout's fields before the lasers (their places do not depend on the laser count).
_FIELDS = ObservationLayout.pursuer(laser_count=0).slices


def teammates_in_heading_frame(obs: Any, arena: tuple[float, float], length_scale: float, xp: Any) -> Any:
    """Each teammate's position in the UAV's heading frame, and how close it is.

    Parameters
    ----------
    obs : array (..., 26)
        Pursuer observations: own position / arena, own velocity / V_max, the two teammates'
        positions / arena, ... (the paper's layout).
    arena : (float, float)
        Arena width and height (m): turns the normalised positions back into metres.
    length_scale : float
        L (m): offsets are measured in units of L, and "close" means within L.
    xp : module
        ``numpy`` or ``torch``.

    Returns
    -------
    array (..., 8)
        For teammates j = 1, 2: tanh(forward_j / L), tanh(left_j / L) (along and to the left of the
        own velocity), then closeness_j = max(1 - gap_j / L, 0), then closeness_j * left_j / gap_j
        (closeness times the sine of the teammate's bearing off the nose).
    """
    own = obs[..., _FIELDS["own_position"]]
    velocity = obs[..., _FIELDS["own_velocity"]]
    mates = _FIELDS["teammate_positions"].start
    speed = xp.sqrt(velocity[..., 0:1] ** 2 + velocity[..., 1:2] ** 2) + 1e-9
    hx, hy = velocity[..., 0:1] / speed, velocity[..., 1:2] / speed
    columns_forward, columns_left, columns_near, columns_side = [], [], [], []
    for j in range(2):
        dx = (obs[..., mates + 2 * j:mates + 2 * j + 1] - own[..., 0:1]) * (arena[0] / length_scale)
        dy = (obs[..., mates + 2 * j + 1:mates + 2 * j + 2] - own[..., 1:2]) * (arena[1] / length_scale)
        forward = hx * dx + hy * dy
        left = hx * dy - hy * dx
        gap = xp.sqrt(dx**2 + dy**2) + 1e-9
        near = 1.0 - gap
        near = near * (near > 0)  # max(., 0) in both modules
        columns_forward.append(xp.tanh(forward))
        columns_left.append(xp.tanh(left))
        columns_near.append(near)
        columns_side.append(near * left / gap)
    return _cat(xp, [*columns_forward, *columns_left, *columns_near, *columns_side])


def with_features(obs: Any, name: str | None, arena: tuple[float, float], length_scale: float, xp: Any) -> Any:
    """``obs`` with feature set ``name`` appended on the last axis (``obs`` itself for None)."""
    if name is None:
        return obs
    feature_count(name)
    return _cat(xp, [obs, teammates_in_heading_frame(obs, arena, length_scale, xp)])


def _cat(xp: Any, parts: list) -> Any:
    return xp.cat(parts, dim=-1) if hasattr(xp, "cat") else xp.concatenate(parts, axis=-1)
