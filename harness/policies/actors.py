"""Policies: scripted baselines and learned actors loaded from a policy folder.

A policy acts on a batch: pursuers map ``obs_uav`` (N, 3, 26) to actions (N, 3, 2), the target maps
``obs_target`` (N, 23) to (N, 2), all in [-1, 1]. Every policy also receives the world, read-only;
only the scripted evader looks at it (the target's observation gives the UAVs' distances, not their
bearings, so a scripted flight needs the positions).

A learned policy folder holds ``card.yaml`` and ``actors.safetensors``. The card's ``actors`` maps each
agent to a network in the file (the three pursuers may share one); ``observation`` and ``action``
give the layouts the actors were trained on, checked against the scenario before anything runs.
No pickle is ever loaded: safetensors holds plain tensors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Optional, Protocol

import numpy as np
import yaml

from harness.dynamics.pointmass import hold_speed_ax
from harness.policies.errors import PolicyError
from harness.policies.features import feature_count, with_features
from harness.world.observation import OBSERVATIONS, ObservationLayout, pursuer_layout, target_layout
from harness.world.rules import N_UAVS, laser_directions, target_observation_layout, uav_observation_layout
from harness.world.scenario import TARGET_NAME, UAV_NAMES, Scenario, WorldParams, resolve_params


class PursuerPolicy(Protocol):
    def act(self, obs_uav: np.ndarray, world: Any) -> np.ndarray: ...


class TargetPolicy(Protocol):
    def act(self, obs_target: np.ndarray, world: Any) -> np.ndarray: ...


# --------------------------------------------------------------------------------------------------
# Scripted baselines
# --------------------------------------------------------------------------------------------------

@dataclass
class ScriptedPursuers:
    """Fly to a counter-clockwise orbit around the target and brake; avoid what the lasers see.

    Guidance is a Lyapunov vector field onto the orbit (radius ``orbit_radius``, by default 1.05 times
    the tightest turn V_min^2 / a_y_max: the tighter the orbit, the better it follows a moving
    target; with ``paper-table`` limits it lies outside the capture radius, as it must), plus four
    repulsions, each answering a failure cause measured on the world. ``orbit_exponent`` n shapes the
    field: with x = (d / r)^n the unit vector is ``-(x - 1)/(x + 1)`` inwards and ``2 sqrt(x)/(x + 1)``
    along the orbit. n = 2 is the classic field; a larger n points more inwards outside the orbit
    (at 100 m from the target, 46 deg off the line of sight for n = 2, 30 deg for n = 3), which
    matters against a fleeing target: the UAV sees only where the target is, not how fast it goes,
    and a pursuer at V_min stops closing on a target fleeing at 15 m/s where 20 cos(angle) = 15:
    about 110 m behind it for n = 2 (outside the capture radius), 80 m for n = 3. With
    ``orbit_steep_from`` s (m) the field is the classic one within s of the orbit centre and steepens
    with exponent n beyond it, x = (d / r)^2 (d / s)^(n - 2): the approach changes, the flight on and
    near the orbit does not.

    - obstacles and walls: short readings of the forward-looking beams push back, and any forward
      beam shorter than ``slow_range`` commands V_min (the tightest turn);
    - walls, again: a target near a wall or in a corner cannot be circled inside the arena, so the
      orbit centre moves up to ``max_shift`` inwards (no more: the orbit must still clear the target);
    - the target: a learned evader rams UAVs to end an episode it is losing, so a heading whose
      straight line passes within ``cone_miss`` of a target closer than ``cone_range`` is pushed
      sideways (a collision cone), and a target closer than ``target_range`` pushes straight back;
    - teammates closer than ``teammate_range``.

    The heading error is turned into a lateral acceleration over ``turn_time``, and speed is held
    at V_min within ``approach_distance`` of the target (a turn with a_x = 0 speeds the point mass
    up, so braking is commanded explicitly). ``chase_speed`` (off by default) flies that speed
    instead from ``approach_distance`` in to 1.5 orbit radii when nothing is ahead: braked to V_min
    (20 m/s) 180 m out, a pursuer closes on a fleeing 15 m/s target at 5 m/s at best, which is why
    level 3 times out.

    Observations only (the target's position is the UAV's own plus the goal distance and bearing;
    arena size and limits come from the parameters): the same law flies any backend, and a
    memoryless network can imitate it.
    """

    params: WorldParams
    orbit_radius: Optional[float] = None
    avoid_range: float = 90.0
    avoid_gain: float = 2.5
    slow_range: float = 150.0
    wall_margin: float = 35.0
    max_shift: float = 25.0
    target_range: float = 30.0
    target_gain: float = 3.0
    cone_range: float = 100.0
    cone_miss: float = 25.0
    cone_gain: float = 4.0
    teammate_range: float = 45.0
    teammate_gain: float = 2.0
    turn_time: float = 0.5
    cruise_speed: float = 28.0
    approach_distance: float = 180.0
    chase_speed: Optional[float] = None
    orbit_exponent: float = 2.0
    orbit_steep_from: Optional[float] = None

    def __post_init__(self) -> None:
        if self.orbit_radius is None:
            self.orbit_radius = 1.05 * self.params.turn_radius_min
        self._layout = pursuer_layout(self.params)
        self._beams = laser_directions(self.params.laser_count)

    def act(self, obs_uav: np.ndarray, world: Any = None) -> np.ndarray:
        p = self.params
        obs = np.asarray(obs_uav, dtype=float)
        arena = np.array([p.arena_width, p.arena_height])
        seen = self._layout.decode(obs, p)
        pos, vel, lasers = seen["own_position"], seen["own_velocity"], seen["lasers"]
        distance, bearing = seen["goal_distance_bearing"][..., 0], seen["goal_distance_bearing"][..., 1]
        mates = seen["teammate_positions"].reshape(*obs.shape[:-1], 2, 2)
        to_target = np.stack((np.cos(bearing), np.sin(bearing)), axis=-1)  # unit UAV -> target

        # Orbit centre: the target, moved inwards when the orbit would cross a wall.
        target_pos = pos + distance[..., None] * to_target
        reach = self.orbit_radius + self.wall_margin
        shift = np.maximum(reach - target_pos, 0.0) - np.maximum(target_pos - (arena - reach), 0.0)
        length = np.maximum(np.linalg.norm(shift, axis=-1, keepdims=True), 1e-9)
        centre = target_pos + shift * np.minimum(1.0, self.max_shift / length)

        # Vector field onto the orbit: inward far away, tangential (CCW) on the circle.
        offset = pos - centre
        radius = np.maximum(np.linalg.norm(offset, axis=-1), 1e-6)
        away = offset / radius[..., None]
        tangent = np.stack((-away[..., 1], away[..., 0]), axis=-1)
        radial, along = orbit_field(radius, self.orbit_radius, self.orbit_exponent, self.orbit_steep_from)
        desired = radial[..., None] * away + along[..., None] * tangent

        # Repulsion from obstacles and walls seen by the forward-looking beams.
        speed = np.maximum(np.linalg.norm(vel, axis=-1), 1e-6)
        heading = vel / speed[..., None]
        forward = (heading[..., 0:1] * self._beams[:, 0] + heading[..., 1:2] * self._beams[:, 1]) > -0.3
        closeness = np.clip((self.avoid_range - lasers) / self.avoid_range, 0.0, 1.0) ** 2 * forward
        desired -= self.avoid_gain * (closeness[..., None] * self._beams).sum(axis=-2)

        # The target: a collision cone on the current heading, and a push straight back when close.
        left = heading[..., 0] * to_target[..., 1] - heading[..., 1] * to_target[..., 0]  # > 0: target on the left
        miss = distance * np.abs(left)
        threat = ((heading * to_target).sum(axis=-1) > 0.0) & (distance < self.cone_range) & (miss < self.cone_miss)
        right_of_heading = np.stack((heading[..., 1], -heading[..., 0]), axis=-1)
        dodge = np.where((left > 0.0)[..., None], right_of_heading, -right_of_heading)
        desired += (self.cone_gain * threat * (1.0 - miss / self.cone_miss))[..., None] * dodge
        too_close = np.clip((self.target_range - distance) / self.target_range, 0.0, 1.0) ** 2
        desired -= (self.target_gain * too_close)[..., None] * to_target

        # Repulsion from teammates that are too close.
        delta = pos[..., None, :] - mates  # (N, 3, 2, 2)
        gap = np.maximum(np.linalg.norm(delta, axis=-1), 1e-6)
        push = np.clip((self.teammate_range - gap) / self.teammate_range, 0.0, 1.0) ** 2
        desired += self.teammate_gain * ((push / gap)[..., None] * delta).sum(axis=-2)

        # Heading error -> lateral acceleration; speed -> longitudinal.
        cross = heading[..., 0] * desired[..., 1] - heading[..., 1] * desired[..., 0]
        dot = (heading * desired).sum(axis=-1)
        error = np.arctan2(cross, dot)
        a_y = np.clip(speed * error / self.turn_time, -p.ay_max, p.ay_max)
        obstacle_ahead = np.where(forward, lasers, np.inf).min(axis=-1) < self.slow_range
        v_target = np.where((distance > self.approach_distance) & ~obstacle_ahead, self.cruise_speed, p.v_min)
        if self.chase_speed is not None:
            chasing = (distance > 1.5 * self.orbit_radius) & (distance <= self.approach_distance) & ~obstacle_ahead
            v_target = np.where(chasing, self.chase_speed, v_target)
        # Hold speed through the turn (a turn with a_x = 0 speeds the point mass up), then correct it.
        a_x = np.clip(hold_speed_ax(speed, a_y, p.dt) + (v_target - speed) / p.dt, -p.ax_max, p.ax_max)
        return np.stack((a_x / p.ax_max, a_y / p.ay_max), axis=-1)


def orbit_field(distance: np.ndarray, orbit_radius: float, exponent: float = 2.0,
                steep_from: Optional[float] = None) -> tuple[np.ndarray, np.ndarray]:
    """The unit guidance vector onto a counter-clockwise orbit, as (inward, along-orbit) components.

    Parameters
    ----------
    distance : array
        Distances from the orbit centre (m).
    orbit_radius : float
        r (m): on it the field is purely tangential.
    exponent : float
        n, with x = (d / r)^n: inward -(x - 1)/(x + 1), along 2 sqrt(x)/(x + 1) (n = 2: the classic
        Lyapunov field).
    steep_from : float, optional
        s (m): the classic field within s, x = (d / r)^2 (d / s)^(n - 2) beyond it.

    Returns
    -------
    radial, along : arrays
        Components along the outward radius (negative: inwards) and along the CCW tangent.
    """
    if exponent == 2.0 and steep_from is None:
        # The classic field in the arithmetic it always had: the same labels to the last bit, so
        # that a run trained with it still reproduces bitwise.
        d2, r2 = distance**2, orbit_radius**2
        return -(d2 - r2) / (d2 + r2), 2.0 * distance * orbit_radius / (d2 + r2)
    if steep_from is None:
        x = (distance / orbit_radius) ** exponent
    else:
        x = (distance / orbit_radius) ** 2 * (np.maximum(distance, steep_from) / steep_from) ** (exponent - 2.0)
    return -(x - 1.0) / (x + 1.0), 2.0 * np.sqrt(x) / (x + 1.0)


def scripted_pursuer_settings() -> dict:
    """The tunables of :class:`ScriptedPursuers` and their defaults (a training config records them)."""
    return {f.name: f.default for f in fields(ScriptedPursuers) if f.name != "params"}


@dataclass
class ScriptedEvader:
    """Flee from the UAVs (inverse-square weighted) and away from what the target's lasers see."""

    params: WorldParams
    avoid_range: float = 80.0
    avoid_gain: float = 3.0

    def __post_init__(self) -> None:
        self._layout = target_layout(self.params)
        self._beams = laser_directions(self.params.laser_count)

    def act(self, obs_target: np.ndarray, world: Any) -> np.ndarray:
        p = self.params
        if p.target_speed_max <= 0.0 or p.target_accel_max <= 0.0:
            return np.zeros((len(obs_target), 2))
        delta = world.target_pos[:, None, :] - world.uav_pos  # (N, 3, 2)
        dist2 = np.maximum((delta**2).sum(-1), 1.0)
        flee = (delta / dist2[..., None]).sum(axis=1)
        flee /= np.maximum(np.linalg.norm(flee, axis=-1, keepdims=True), 1e-12)
        lasers = self._layout.decode(obs_target, p)["lasers"]
        closeness = np.clip((self.avoid_range - lasers) / self.avoid_range, 0.0, 1.0) ** 2
        desired = flee - self.avoid_gain * (closeness[..., None] * self._beams).sum(axis=-2)
        norm = np.maximum(np.linalg.norm(desired, axis=-1, keepdims=True), 1e-12)
        desired_vel = desired / norm * p.target_speed_max
        accel = (desired_vel - world.target_vel) / p.dt
        return np.clip(accel / p.target_accel_max, -1.0, 1.0)


class Stationary:
    """Zero acceleration (the target keeps its initial velocity, at rest by default)."""

    def act(self, obs: np.ndarray, world: Any = None) -> np.ndarray:
        return np.zeros(obs.shape[:-1] + (2,))


# --------------------------------------------------------------------------------------------------
# Learned actors
# --------------------------------------------------------------------------------------------------

# The activations a card may name (networks.<net>.hidden_activation / output_activation), in numpy.
HIDDEN_ACTIVATIONS = {"relu": lambda h: np.maximum(h, 0.0), "tanh": np.tanh}
OUTPUT_ACTIVATIONS = {"tanh": np.tanh, "identity": lambda h: h}  # identity: the world clips to [-1, 1]


def mlp_forward(x: np.ndarray, weights: list[np.ndarray], biases: list[np.ndarray], hidden: str = "relu",
                output: str = "tanh") -> np.ndarray:
    """The actors' network in numpy: ``hidden`` activations (ReLU by default) between the layers,
    ``output`` (tanh by default) after the last; ``weights[k]`` is (out, in).

    Each row is its own (1, in) @ (in, out) product in one stacked ``matmul``: BLAS rounds the rows of
    a matrix product differently by their place in its blocks (measured: OpenBLAS's Haswell kernel on
    an AMD EPYC gives two roundings in alternating groups of six rows and a third for the last rows),
    so a row's action would depend on how many rows the batch has and where it sits. One row per
    product gives every row the same arithmetic, so results do not depend on the batch.
    """
    h = x[:, None, :]
    for k, (w, b) in enumerate(zip(weights, biases)):
        h = np.matmul(h, w.T) + b
        h = HIDDEN_ACTIVATIONS[hidden](h) if k < len(weights) - 1 else OUTPUT_ACTIVATIONS[output](h)
    return h[:, 0, :]


@dataclass
class MLPActor:
    """A feed-forward actor evaluated with numpy (float32): ``hidden_activation`` between the layers,
    ``output_activation`` after the last (the card's; ReLU and tanh by default)."""

    weights: list[np.ndarray]
    biases: list[np.ndarray]
    # Input features appended to the observation first (harness.policies.features; the card's
    # networks.<net>.features: name, arena, length_scale), or None.
    features: Optional[dict] = None
    hidden_activation: str = "relu"
    output_activation: str = "tanh"

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        h = np.asarray(obs, dtype=np.float32)
        if self.features is not None:
            f = self.features
            h = with_features(h, f["name"], tuple(f["arena"]), f["length_scale"], np).astype(np.float32)
        return mlp_forward(h, self.weights, self.biases, self.hidden_activation, self.output_activation)

    @property
    def input_size(self) -> int:
        """The observation size it takes (its first layer's, less the features it computes)."""
        return self.weights[0].shape[1] - (feature_count(self.features["name"]) if self.features else 0)

    @property
    def layers(self) -> list[int]:
        """Its layer widths as a card writes them: the first layer's inputs, then each layer's outputs."""
        return [int(self.weights[0].shape[1])] + [int(w.shape[0]) for w in self.weights]


@dataclass
class LearnedPursuers:
    actors: list[MLPActor]  # one per UAV, possibly the same object

    def act(self, obs_uav: np.ndarray, world: Any = None) -> np.ndarray:
        return np.stack([self.actors[i](obs_uav[:, i]) for i in range(N_UAVS)], axis=1)


@dataclass
class LearnedTarget:
    actor: MLPActor

    def act(self, obs_target: np.ndarray, world: Any = None) -> np.ndarray:
        return self.actor(obs_target)


@dataclass
class PolicyBundle:
    """What flies an episode: the pursuers, and the target's own actor when the bundle has one."""

    name: str
    pursuers: PursuerPolicy
    target: Optional[TargetPolicy]
    card: dict = field(default_factory=dict)


MAX_CARD_BYTES = 1 << 20  # a card is a page of YAML; anything larger is refused before parsing


def load_actor(tensors: dict[str, np.ndarray], prefix: str, source: Path) -> MLPActor:
    """The layers ``<prefix>.<k>.weight`` (out, in) and ``.bias`` (out,) of one actor, checked: shapes
    that chain, two actions out, finite values."""
    weights, biases = [], []
    k = 0
    while f"{prefix}.{k}.weight" in tensors:
        name = f"{prefix}.{k}"
        if f"{name}.bias" not in tensors:
            raise PolicyError(f"{source}: tensor {name}.bias missing")
        w, b = tensors[f"{name}.weight"], tensors[f"{name}.bias"]
        if w.ndim != 2:
            raise PolicyError(f"{source}: tensor {name}.weight: expected 2 dimensions (out, in), got shape {w.shape}")
        if b.shape != (w.shape[0],):
            raise PolicyError(f"{source}: tensor {name}.bias: expected shape ({w.shape[0]},), got {b.shape}")
        if not (np.issubdtype(w.dtype, np.floating) and np.issubdtype(b.dtype, np.floating)):
            raise PolicyError(f"{source}: tensors of {name}: expected floating-point values")
        if not (np.isfinite(w).all() and np.isfinite(b).all()):
            raise PolicyError(f"{source}: tensors of {name}: NaN or infinite values")
        weights.append(w.astype(np.float32))
        biases.append(b.astype(np.float32))
        k += 1
    if not weights:
        raise PolicyError(f"{source}: no tensors named '{prefix}.0.weight' for actor {prefix!r}"
                          f"{_naming_hint(tensors, prefix)}")
    if f"{prefix}.{k + 1}.weight" in tensors:
        raise PolicyError(f"{source}: actor {prefix!r} has layers {prefix}.0..{k - 1}, then a gap at {prefix}.{k}"
                          f"{_naming_hint(tensors, prefix)}")
    for k in range(1, len(weights)):
        if weights[k].shape[1] != weights[k - 1].shape[0]:
            raise PolicyError(f"{source}: actor {prefix!r} layer {k} takes {weights[k].shape[1]} inputs "
                              f"but layer {k - 1} gives {weights[k - 1].shape[0]}")
    if weights[-1].shape[0] != 2:
        raise PolicyError(f"{source}: actor {prefix!r} gives {weights[-1].shape[0]} outputs; an action is 2")
    return MLPActor(weights, biases)


def _naming_hint(tensors: dict, prefix: str) -> str:
    """A hint for tensors named as torch's ``nn.Sequential`` names them: Linear layers at 0, 2, 4 with
    the activations between them (``pursuer.0``, ``pursuer.2``), or under a module's own name
    (``net.0.weight``, or plain ``0.weight``)."""
    import re

    groups: dict[str, set[int]] = {}
    for name in tensors:
        if match := re.fullmatch(r"(?:(.+)\.)?(\d+)\.weight", name):
            groups.setdefault(match.group(1) or "", set()).add(int(match.group(2)))
    candidates = [groups[prefix]] if prefix in groups else list(groups.values())
    for indices in candidates:
        ordered = sorted(indices)
        if len(ordered) >= 2 and ordered != list(range(len(ordered))):
            return (f"; the tensors look like a torch nn.Sequential state_dict (Linear layers at {ordered}): rename "
                    f"them {prefix}.0, {prefix}.1, ... in order, one per Linear layer (docs/policies.md, the policy "
                    "folder format)")
    return "; tensors are named <network>.<k>.weight and .bias, k = 0, 1, ... (docs/policies.md)"


NETWORK_FIELDS = {"layers", "hidden_activation", "output_activation", "features"}


def check_network_spec(actor: MLPActor, spec: Any, net: str, card_path: Path) -> None:
    """The card's ``networks.<net>`` against the tensors: every field it may hold is read, any other
    refused; ``layers`` must be the tensors' widths, the activations ones the loader runs."""
    where = f"{card_path}: networks.{net}"
    if spec is None:
        return
    if not isinstance(spec, dict):
        raise PolicyError(f"{where}: expected a mapping")
    unknown = sorted(set(spec) - NETWORK_FIELDS)
    if unknown:
        raise PolicyError(f"{where}: unknown field {unknown[0]!r} (the loader reads "
                          f"{', '.join(sorted(NETWORK_FIELDS))})")
    if "layers" in spec and spec["layers"] != actor.layers:
        raise PolicyError(f"{where}.layers: {spec['layers']} disagrees with the tensors' {actor.layers}")
    for key, known in (("hidden_activation", HIDDEN_ACTIVATIONS), ("output_activation", OUTPUT_ACTIVATIONS)):
        if key in spec:
            if spec[key] not in known:
                raise PolicyError(f"{where}.{key}: {spec[key]!r} is not one the harness runs ({', '.join(known)})")
            setattr(actor, key, spec[key])


def read_card(path: Path) -> dict:
    """A policy folder's ``card.yaml`` as a mapping (one-line ``PolicyError`` naming the file otherwise)."""
    card_path = path / "card.yaml"
    if not card_path.is_file():
        raise PolicyError(f"{path}: not a policy folder (no card.yaml)")
    if card_path.stat().st_size > MAX_CARD_BYTES:
        raise PolicyError(f"{card_path}: larger than {MAX_CARD_BYTES} bytes; not a policy card")
    try:
        card = yaml.safe_load(card_path.read_text(encoding="utf-8")) or {}
    except UnicodeDecodeError:
        raise PolicyError(f"{card_path}: not UTF-8 text") from None
    except yaml.YAMLError as error:
        raise PolicyError(f"{card_path}: invalid YAML ({error.__class__.__name__})") from None
    if not isinstance(card, dict):
        raise PolicyError(f"{card_path}: expected a mapping")
    for key, kind in (("name", str), ("action", dict), ("networks", dict), ("actors", dict)):
        if key in card and not isinstance(card[key], kind):
            raise PolicyError(f"{card_path}: {key}: expected a {'mapping' if kind is dict else 'string'}")
    return card


def read_tensors(path: Path) -> dict[str, np.ndarray]:
    """``actors.safetensors`` of a policy folder (plain tensors; never a pickle)."""
    from safetensors.numpy import load_file

    weights_path = path / "actors.safetensors"
    if not weights_path.is_file():
        raise PolicyError(f"{path}: actors.safetensors is missing")
    try:
        return load_file(str(weights_path))
    except Exception as error:  # safetensors raises its own error types for malformed files
        raise PolicyError(f"{weights_path}: not a safetensors file ({str(error).splitlines()[0][:120]})") from None


def expected_layouts(params: WorldParams) -> dict[str, list[list]]:
    return {"uav": [[name, size] for name, size in uav_observation_layout(params)],
            "target": [[name, size] for name, size in target_observation_layout(params)]}


def layout_name(uav_layout) -> Optional[str]:
    """The name (``params.observation``) of a card's UAV observation layout, None if it is neither's."""
    fields = [entry[0] for entry in uav_layout or [] if isinstance(entry, (list, tuple)) and entry]
    for name in OBSERVATIONS:
        if fields == [f for f, _ in ObservationLayout.pursuer(0, name).fields]:
            return name
    return None


def with_policy_observation(scenario: Scenario, spec) -> Scenario:
    """``scenario`` observed as policy ``spec`` needs: a scenario that leaves ``params.observation`` unset
    takes the layout of the policy folder's card (paper+actuator for a transfer policy); one that sets
    it is left as it is, and a policy of another layout is refused when it loads."""
    if scenario.params.observation is not None or not isinstance(spec, (str, Path)) or str(spec) == "scripted":
        return scenario
    folder = Path(spec)
    if not (folder / "card.yaml").is_file():
        return scenario
    try:
        uav = (read_card(folder).get("observation") or {}).get("uav")
    except (PolicyError, AttributeError):
        return scenario  # load_policy says what is wrong with the card
    name = layout_name(uav)
    if name in (None, "paper"):
        return scenario
    return scenario.model_copy(update={"params": scenario.params.model_copy(update={"observation": name})})


def load_policy_dir(path: Path, params: WorldParams) -> PolicyBundle:
    """Load a learned policy folder and check it against the scenario's observation layout."""
    card_path, weights_path = path / "card.yaml", path / "actors.safetensors"
    card = read_card(path)
    expected = expected_layouts(params)
    layout = card.get("observation")
    if layout != expected:
        theirs = layout_name(layout.get("uav") if isinstance(layout, dict) else None)
        if theirs is not None and theirs != params.observation and layout.get("target") == expected["target"]:
            raise PolicyError(f"{card_path}: observation: the policy observes {theirs!r}, the scenario gives "
                              f"params.observation {params.observation!r}")
        raise PolicyError(f"{card_path}: observation: layout {layout} does not match the scenario's {expected}")
    if card.get("action", {}).get("size") != 2:
        raise PolicyError(f"{card_path}: action.size: expected 2")
    actor_map = card.get("actors")
    if not isinstance(actor_map, dict) or not all(name in actor_map for name in UAV_NAMES):
        raise PolicyError(f"{card_path}: actors: must map {', '.join(UAV_NAMES)} (and optionally target) to networks")
    uav_size = sum(size for _, size in uav_observation_layout(params))
    target_size = sum(size for _, size in target_observation_layout(params))
    nets = {str(actor_map[name]) for name in actor_map}
    if not weights_path.is_file() and nets and all((path / f"{net}.onnx").is_file() for net in nets):
        return _onnx_bundle(path, card, actor_map, uav_size, target_size)
    if not weights_path.is_file():
        models = ", ".join(sorted(f"{net}.onnx" for net in nets))
        raise PolicyError(f"{path}: actors.safetensors is missing (nor is there an ONNX model {models} for each "
                          "network the card's actors name)")
    tensors = read_tensors(path)
    cache: dict[str, MLPActor] = {}
    networks = card.get("networks") if isinstance(card.get("networks"), dict) else {}

    def actor(name: str, size: int) -> MLPActor:
        net = str(actor_map[name])
        if net not in cache:
            cache[net] = load_actor(tensors, net, weights_path)
            check_network_spec(cache[net], networks.get(net), net, card_path)
            spec = (networks.get(net) or {}).get("features")
            if spec is not None:
                cache[net].features = check_feature_spec(spec, params, f"{card_path}: networks.{net}.features")
        if cache[net].input_size != size:
            raise PolicyError(f"{weights_path}: actor {net!r} for {name} takes {cache[net].input_size} inputs, "
                              f"the scenario's observation has {size}")
        return cache[net]

    pursuers = LearnedPursuers([actor(name, uav_size) for name in UAV_NAMES])
    target = LearnedTarget(actor(TARGET_NAME, target_size)) if TARGET_NAME in actor_map else None
    used = {f"{net}.{k}.{part}" for net, a in cache.items() for k in range(len(a.weights))
            for part in ("weight", "bias")}
    ignored = sorted(set(tensors) - used)
    if ignored:
        more = f" (and {len(ignored) - 1} more)" if len(ignored) > 1 else ""
        raise PolicyError(f"{weights_path}: tensor {ignored[0]!r}{more} belongs to no network the card's actors name "
                          f"({', '.join(sorted(cache))}); the loader would ignore it")
    return PolicyBundle(name=str(card.get("name", path.name)), pursuers=pursuers, target=target, card=card)


def _onnx_bundle(path: Path, card: dict, actor_map: dict, uav_size: int, target_size: int) -> PolicyBundle:
    """A policy folder whose networks are ``<net>.onnx`` models (``harness.policies.onnx_actor``)."""
    from harness.policies.onnx_actor import OnnxActor

    cache: dict[str, Any] = {}

    def actor(name: str, size: int, role: str):
        net = str(actor_map[name])
        if net not in cache:
            cache[net] = OnnxActor(path / f"{net}.onnx", size, role)
        elif cache[net].input_size != size:
            raise PolicyError(f"{path / f'{net}.onnx'}: serves {name}, whose observation has {size} values, "
                              f"and another agent's with {cache[net].input_size}")
        return cache[net]

    pursuers = LearnedPursuers([actor(name, uav_size, "pursuer") for name in UAV_NAMES])
    target = LearnedTarget(actor(TARGET_NAME, target_size, "target")) if TARGET_NAME in actor_map else None
    return PolicyBundle(name=str(card.get("name", path.name)), pursuers=pursuers, target=target, card=card)


def load_onnx_file(path: Path, params: WorldParams) -> PolicyBundle:
    """A bare ``.onnx`` file: the three UAVs' shared actor (observation [N, 26] -> action [N, 2]); the
    target flies the scenario's ``target.behaviour`` (or ``--target``)."""
    from harness.policies.onnx_actor import OnnxActor

    actor = OnnxActor(path, sum(size for _, size in uav_observation_layout(params)), "pursuer")
    return PolicyBundle(name=path.stem, pursuers=LearnedPursuers([actor] * N_UAVS), target=None,
                        card={"name": path.stem, "source": str(path), "format": "onnx"})


def check_feature_spec(spec: Any, params: WorldParams, where: str) -> dict:
    """A card's ``features`` entry, checked: a known set, the scenario's arena, a positive length."""
    if not isinstance(spec, dict) or set(spec) != {"name", "arena", "length_scale"}:
        raise PolicyError(f"{where}: expected a mapping with name, arena and length_scale")
    try:
        feature_count(spec["name"])
    except ValueError as error:
        raise PolicyError(f"{where}: {error}") from None
    arena = spec["arena"]
    if not (isinstance(arena, list) and len(arena) == 2 and all(isinstance(v, (int, float)) for v in arena)):
        raise PolicyError(f"{where}: arena: expected [width, height] in metres")
    if [float(v) for v in arena] != [params.arena_width, params.arena_height]:
        raise PolicyError(f"{where}: arena: trained on a {arena[0]} x {arena[1]} m arena, the scenario's is "
                          f"{params.arena_width} x {params.arena_height} m")
    length = spec["length_scale"]
    if not isinstance(length, (int, float)) or not (length > 0 and math.isfinite(length)):
        raise PolicyError(f"{where}: length_scale: expected a positive number of metres")
    return {"name": spec["name"], "arena": [float(v) for v in arena], "length_scale": float(length)}


def load_policy(spec: str | Path, scenario: Scenario) -> PolicyBundle:
    """``"scripted"`` for the baselines, a policy folder (safetensors or ONNX actors), a bare ``.onnx``
    file, or ``py:MODULE:ATTR`` (``harness.policies.callable``)."""
    params = resolve_params(scenario)
    if str(spec) == "scripted":
        return PolicyBundle("scripted", ScriptedPursuers(params), ScriptedEvader(params))
    if str(spec).startswith("py:"):
        from harness.policies.callable import load_callable

        name, pursuers, target = load_callable(str(spec), params)
        return PolicyBundle(name=name, pursuers=pursuers, target=target, card={"name": name, "source": str(spec)})
    path = Path(spec)
    if path.suffix == ".onnx" and path.is_file():
        return load_onnx_file(path, params)
    if not path.exists():
        from harness.paths import data_dir

        shipped = data_dir("policies") / str(spec)
        if shipped.is_dir():
            path = shipped
        else:
            raise PolicyError(f"{spec}: no such policy folder (and not 'scripted')")
    return load_policy_dir(path, params)


def target_policy(scenario: Scenario, bundle: PolicyBundle) -> TargetPolicy:
    """The target's flyer: the scenario's ``target.behaviour`` decides, the bundle supplies 'learned'."""
    params = resolve_params(scenario)
    behaviour = scenario.target.behaviour
    if behaviour == "stationary":
        return Stationary()
    if behaviour == "evader":
        return ScriptedEvader(params)
    if bundle.target is None:
        raise PolicyError(f"policy {bundle.name!r} has no target actor; fly a scripted target with --target evader "
                          "(or stationary), or set target.behaviour in the scenario")
    return bundle.target
