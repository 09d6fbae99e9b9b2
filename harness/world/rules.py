"""The paper's world, written once and vectorised over a batch of environments.

This module owns every rule: initial geometry, multirotor target kinematics, lasers, observations,
collisions with their causes, the capture counter and success, and the rewards of section 3.3.
The fixed-wing motion is delegated to a dynamics backend (``harness.dynamics.FixedWingBackend``):
the world hands it (a_x, a_y) in m/s^2 in the trajectory frame, shape (N, 3, 2), and reads back
positions, velocities and ``upset`` (aircraft that departed controlled flight end their episode
with the cause "upset"; a collision in the same step takes precedence). The point mass and the
JSBSim fleet differ only there; everything the metrics read comes from here.

Arrays: N environments, 3 UAVs, M obstacles (the same M in every environment of a world).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from harness.world.observation import pursuer_layout, target_layout
from harness.world.proximity import near_walls_or_obstacles, pairs_within
from harness.world.scenario import AGENT_NAMES, Scenario, ScenarioError, WorldParams, resolve_params

N_UAVS = 3
_TEAMMATES = np.array([[j for j in range(N_UAVS) if j != i] for i in range(N_UAVS)])  # (3, 2)

# Why an episode ended: "success" is the capture run reaching the world's ``end_run``; the rest are
# failures. Whether an episode is a success at the scenario's K is ``VecWorld.success``.
CAUSES = ("none", "success", "obstacle", "wall", "teammate", "target", "timeout", "upset")
CAUSE = {name: code for code, name in enumerate(CAUSES)}
FAILURE_CAUSES = CAUSES[2:]


# --------------------------------------------------------------------------------------------------
# Observation layout: declared once, used by the env's spaces, the policies and the policy cards.
# --------------------------------------------------------------------------------------------------

def uav_observation_layout(params: WorldParams) -> list[tuple[str, int]]:
    """Fixed-wing observation (26 with 16 lasers), in order (``harness.world.observation``)."""
    return pursuer_layout(params).as_list()


def target_observation_layout(params: WorldParams) -> list[tuple[str, int]]:
    """Target observation (23 with 16 lasers), in order (``harness.world.observation``)."""
    return target_layout(params).as_list()


def observation_bounds(params: WorldParams) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    uav = pursuer_layout(params).bounds()
    target = target_layout(params).bounds()
    return {name: (target if name == "target" else uav) for name in AGENT_NAMES}


# --------------------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------------------

def laser_directions(count: int) -> np.ndarray:
    """World-frame unit beams at angles 2 pi k / count, k = 0 along +x. Shape (count, 2)."""
    angles = 2.0 * np.pi * np.arange(count) / count
    return np.stack((np.cos(angles), np.sin(angles)), axis=-1)


def laser_ranges(pos: np.ndarray, obstacles: np.ndarray, params: WorldParams,
                 directions: Optional[np.ndarray] = None) -> np.ndarray:
    """Beam readings in metres.

    Each beam reads min(L, distance to the first obstacle surface or arena wall along it); a beam
    that starts inside an obstacle or outside the arena reads 0.

    Parameters
    ----------
    pos : ndarray, shape (N, A, 2)
        Sensor positions of A agents in N environments.
    obstacles : ndarray, shape (N, M, 3)
        Circle centres and radii (x, y, r); M may be 0.
    params : WorldParams
    directions : ndarray, shape (B, 2), optional
        Beam directions; defaults to ``laser_directions(params.laser_count)``.

    Returns
    -------
    ndarray, shape (N, A, B)
    """
    if directions is None:
        directions = laser_directions(params.laser_count)
    n_env, n_agent = pos.shape[:2]
    width, height = params.arena_width, params.arena_height
    # Walls: along a beam with ux > 0 the wall x = W is hit after (W - x) / ux, with ux < 0 the wall
    # x = 0 after x / |ux|; likewise in y. Both are affine in x (or y): offset + x * slope per beam.
    x = pos[..., 0:1]  # (N, A, 1)
    y = pos[..., 1:2]
    inv_x = 1.0 / np.maximum(np.abs(directions[:, 0]), 1e-12)
    inv_y = 1.0 / np.maximum(np.abs(directions[:, 1]), 1e-12)
    pos_x, pos_y = directions[:, 0] > 0.0, directions[:, 1] > 0.0
    tx = np.where(pos_x, width * inv_x, 0.0) + x * np.where(pos_x, -inv_x, inv_x)
    ty = np.where(pos_y, height * inv_y, 0.0) + y * np.where(pos_y, -inv_y, inv_y)
    reading = np.minimum(np.minimum(tx, ty), params.laser_range)  # (N, A, B)
    outside = (x < 0.0) | (x > width) | (y < 0.0) | (y > height)  # (N, A, 1)
    if obstacles.shape[1] > 0:
        rel = obstacles[:, None, :, :2] - pos[:, :, None, :]  # (N, A, M, 2)
        centre_sq = rel[..., 0] ** 2 + rel[..., 1] ** 2
        radius = obstacles[:, None, :, 2]
        c2 = centre_sq - radius**2  # < 0: the sensor is inside the obstacle
        outside = outside | (c2 < 0.0).any(axis=2)[..., None]
        # Only obstacles whose surface lies within range can be hit: solve the beams for those pairs.
        near = (c2 >= 0.0) & (centre_sq < (params.laser_range + radius) ** 2)
        env_i, agent_i, obst_i = np.nonzero(near)
        if len(env_i):
            r = rel[env_i, agent_i, obst_i]  # (K, 2)
            # Distance along the beam to the closest approach. Elementwise, not a matmul, so results
            # do not depend on how many rows the batch has (BLAS kernels round differently).
            b = r[:, 0:1] * directions[:, 0] + r[:, 1:2] * directions[:, 1]  # (K, B)
            disc = b * b - c2[env_i, agent_i, obst_i][:, None]
            with np.errstate(invalid="ignore"):
                hit = b - np.sqrt(disc)  # NaN where the beam misses
            hit = np.where(b > 0.0, hit, np.nan)  # the circle lies behind the sensor
            # np.nonzero runs in C order, so the rows of one sensor are contiguous: reduce each run.
            sensor = env_i * n_agent + agent_i
            starts = np.flatnonzero(np.r_[True, sensor[1:] != sensor[:-1]])
            closest = np.fmin.reduceat(hit, starts, axis=0)  # fmin ignores the NaN misses
            flat = reading.reshape(n_env * n_agent, -1)
            flat[sensor[starts]] = np.fmin(flat[sensor[starts]], closest)
            reading = flat.reshape(reading.shape)
    return np.where(outside, 0.0, np.maximum(reading, 0.0))


def triangle_area(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Unsigned areas of triangles with vertices (..., 2)."""
    return 0.5 * np.abs((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
                        - (c[..., 0] - a[..., 0]) * (b[..., 1] - a[..., 1]))


def encirclement_ratio(uav_pos: np.ndarray, target_pos: np.ndarray) -> np.ndarray:
    """S0 / (S1 + S2 + S3): the UAV triangle's area over the three target-UAV-UAV areas.

    1 when the target lies inside (or on) the UAVs' triangle, below 1 outside; 0 when degenerate.
    Shapes (N, 3, 2) and (N, 2) -> (N,).
    """
    p0, p1, p2 = uav_pos[:, 0], uav_pos[:, 1], uav_pos[:, 2]
    s0 = triangle_area(p0, p1, p2)
    parts = triangle_area(target_pos, p1, p2) + triangle_area(p0, target_pos, p2) + triangle_area(p0, p1, target_pos)
    return np.where(parts > 1e-9, s0 / np.maximum(parts, 1e-9), 0.0)


def closing_rate(distance: np.ndarray, prev_distance: np.ndarray, params: WorldParams) -> np.ndarray:
    """r_dd: how far each pursuer closed on the target this step, per V_max dt (N, 3)."""
    return (prev_distance - distance) / (params.v_max * params.dt)


def target_inside(uav_pos: np.ndarray, target_pos: np.ndarray) -> np.ndarray:
    return encirclement_ratio(uav_pos, target_pos) >= 1.0 - 1e-9


# --------------------------------------------------------------------------------------------------
# Multirotor target: kinematic in both backends (the paper models it so)
# --------------------------------------------------------------------------------------------------

def clip_norm(vectors: np.ndarray, limit: float) -> np.ndarray:
    norm = np.sqrt(vectors[..., 0] ** 2 + vectors[..., 1] ** 2)
    scale = np.where(norm > limit, limit / np.maximum(norm, 1e-12), 1.0)
    return vectors * scale[..., None]


def target_acceleration(action: np.ndarray, params: WorldParams) -> np.ndarray:
    """The target's world-frame acceleration (N, 2) from actions in [-1, 1].

    ``paper`` and ``logged`` kinematics (eq. 5): each axis limited to a_tar_max, as for the fixed
    wing's two axes; ``norm-clip``: the vector's length limited to a_tar_max (the project's earlier
    rule). ``logged`` differs from ``paper`` in the position update (:func:`target_step`).
    """
    accel = np.clip(action, -1.0, 1.0) * params.target_accel_max
    if params.target_kinematics == "norm-clip":
        accel = clip_norm(accel, params.target_accel_max)
    return accel


LOGGED_NEW_VELOCITY_WEIGHT = 2.0  # the logged target's weight of v(t+1) against v(t)'s 1 (see target_step)


def target_step(pos: np.ndarray, vel: np.ndarray, action: np.ndarray, obstacles: np.ndarray,
                params: WorldParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """World-frame acceleration (``target_acceleration``), speed |v| <= V_tar_max.

    A move that would bring the target within r_safe of an obstacle surface or a wall is refused:
    the target stays put and stops (it is a multirotor), and the step counts as a target collision.
    Returns (pos, vel, blocked, accel): accel as applied.
    """
    accel = target_acceleration(action, params)
    new_vel = clip_norm(vel + accel * params.dt, params.target_speed_max)
    if params.target_kinematics == "logged":
        # The update the paper's logged target positions follow (result.xlsx, levels 2-3; fitted by
        # harness.analysis.paper_check.fit_logged_target): p(t+1) = p(t) + (v(t) + 2 v(t+1)) dt, about
        # three times the distance its velocity covers.
        new_pos = pos + (vel + LOGGED_NEW_VELOCITY_WEIGHT * new_vel) * params.dt
    else:
        new_pos = pos + new_vel * params.dt
    hit_wall, hit_obstacle = near_walls_or_obstacles(new_pos[:, None, :], obstacles, params)
    blocked = (hit_wall | hit_obstacle)[:, 0]
    moving = ~blocked[:, None]
    return np.where(moving, new_pos, pos), np.where(moving, new_vel, 0.0), blocked, accel


# --------------------------------------------------------------------------------------------------
# Initial geometry
# --------------------------------------------------------------------------------------------------

@dataclass
class InitialGeometry:
    """Initial states of n episodes."""

    uav_pos: np.ndarray  # (n, 3, 2)
    uav_vel: np.ndarray  # (n, 3, 2)
    target_pos: np.ndarray  # (n, 2)
    target_vel: np.ndarray  # (n, 2)
    obstacles: np.ndarray  # (n, M, 3)


def _heading_velocity(heading_deg: float, speed: float) -> np.ndarray:
    heading = np.deg2rad(heading_deg)
    return np.array([speed * np.cos(heading), speed * np.sin(heading)])


class GeometryError(ScenarioError):
    """A scenario whose initial geometry cannot be drawn (obstacles that do not fit, say)."""


class GeometrySampler:
    """Draws initial geometry for many episodes at once, each from its own generator.

    The scenario's fixed parts (``initial_state``, ``obstacles``) are used as given; the rest is
    drawn from the level. Drawn vehicles start at V_min with uniform headings (as in the published
    trajectories), the target at rest, positions uniform in the level's centred squares (Table 3's
    "initial range"). Drawn geometry keeps every vehicle ``r_safe + obstacle_clearance`` from the
    other vehicles and from obstacle surfaces, obstacles ``2 r_safe + obstacle_clearance`` apart and
    ``r_safe + obstacle_clearance`` inside the walls, so no episode starts in a collision.

    Rejection sampling, vectorised: every attempt takes one fixed-size block of uniforms from each
    pending episode's generator (so an episode's draw does not depend on the others in the batch),
    holding ``vehicle_block`` vehicle candidates and ``obstacle_block`` obstacle configurations; the
    first valid vehicle candidate and the first obstacle configuration valid with it are kept.
    """

    def __init__(self, scenario: Scenario, params: WorldParams, vehicle_block: int = 8, obstacle_block: int = 16):
        self.params = params
        self.name = scenario.name or "scenario"
        self.vehicle_block = vehicle_block
        self.obstacle_block = obstacle_block
        self.fixed_state = None
        if scenario.initial_state is not None:
            states = [getattr(scenario.initial_state, name) for name in AGENT_NAMES]
            self.fixed_state = (np.array([[s.x, s.y] for s in states[:N_UAVS]]),
                                np.array([_heading_velocity(s.heading_deg, s.speed) for s in states[:N_UAVS]]),
                                np.array([states[N_UAVS].x, states[N_UAVS].y]),
                                _heading_velocity(states[N_UAVS].heading_deg, states[N_UAVS].speed))
        self.fixed_obstacles = None
        if scenario.obstacles is not None:
            self.fixed_obstacles = np.array([[o.x, o.y, o.radius] for o in scenario.obstacles], float).reshape(-1, 3)
        self.obstacle_count = (len(self.fixed_obstacles) if self.fixed_obstacles is not None
                               else params.obstacle_count)
        self._vehicle_size = vehicle_block * (2 + 2 * N_UAVS + N_UAVS)
        self._obstacle_size = obstacle_block * params.obstacle_count * 3

    def _square(self, unit: np.ndarray, side: float) -> np.ndarray:
        p = self.params
        centre = np.array([p.arena_width, p.arena_height]) / 2.0
        half = np.minimum(side / 2.0, centre - p.safe_radius)
        return centre + (2.0 * unit - 1.0) * half

    def _vehicles(self, unit: np.ndarray):
        """Candidates from uniforms (P, vehicle_size) -> positions, headings and validity (P, T)."""
        p, count = self.params, len(unit)
        block = self.vehicle_block
        u = unit.reshape(count, block, -1)
        target = self._square(u[..., 0:2], p.target_init_range)  # (P, T, 2)
        uavs = self._square(u[..., 2:8].reshape(count, block, N_UAVS, 2), p.uav_init_range)
        headings = 2.0 * np.pi * u[..., 8:11]
        vehicles = np.concatenate((uavs, target[:, :, None]), axis=2)  # (P, T, 4, 2)
        gaps = np.sqrt(((vehicles[:, :, :, None] - vehicles[:, :, None]) ** 2).sum(-1)) + np.eye(4) * 1e9
        valid = gaps.min(axis=(2, 3)) >= p.safe_radius + p.obstacle_clearance
        return uavs, headings, target, valid

    def _obstacles(self, unit: np.ndarray, vehicles: np.ndarray):
        """Configurations from uniforms (P, obstacle_size) around vehicles (P, 4, 2) -> (P, T, M, 3), valid (P, T)."""
        p, count, m = self.params, len(unit), self.params.obstacle_count
        u = unit.reshape(count, self.obstacle_block, m, 3)
        r_safe, clearance = p.safe_radius, p.obstacle_clearance
        radius = p.obstacle_radius_min + u[..., 0] * (p.obstacle_radius_max - p.obstacle_radius_min)
        margin = radius + r_safe + clearance  # the whole obstacle, plus a flyable gap, inside the walls
        span = np.array([p.arena_width, p.arena_height]) - 2.0 * margin[..., None]
        centre = margin[..., None] + u[..., 1:3] * span  # (P, T, M, 2)
        valid = (span > 0.0).all(axis=(2, 3))
        vehicle_gap = (np.sqrt(((centre[:, :, :, None] - vehicles[:, None, None]) ** 2).sum(-1))
                       - radius[..., None])  # (P, T, M, 4)
        valid &= (vehicle_gap >= r_safe + clearance).all(axis=(2, 3))
        pair_gap = (np.sqrt(((centre[:, :, :, None] - centre[:, :, None]) ** 2).sum(-1))
                    - radius[..., :, None] - radius[..., None, :] + np.eye(m) * 1e9)
        valid &= (pair_gap >= 2.0 * r_safe + clearance).all(axis=(2, 3))
        return np.concatenate((centre, radius[..., None]), axis=-1), valid

    def draw(self, rngs: Sequence[np.random.Generator], max_attempts: int = 500) -> InitialGeometry:
        n, p = len(rngs), self.params
        out = InitialGeometry(np.zeros((n, N_UAVS, 2)), np.zeros((n, N_UAVS, 2)), np.zeros((n, 2)),
                              np.zeros((n, 2)), np.zeros((n, self.obstacle_count, 3)))
        if self.fixed_state is not None:
            out.uav_pos[:], out.uav_vel[:], out.target_pos[:], out.target_vel[:] = self.fixed_state
        if self.fixed_obstacles is not None:
            out.obstacles[:] = self.fixed_obstacles
        draw_vehicles = self.fixed_state is None
        draw_obstacles = self.fixed_obstacles is None and p.obstacle_count > 0
        if not (draw_vehicles or draw_obstacles):
            return out
        pending = np.arange(n)
        for _ in range(max_attempts):
            unit = np.stack([rngs[i].random(self._vehicle_size + self._obstacle_size) for i in pending])
            ok = np.ones(len(pending), dtype=bool)
            if draw_vehicles:
                uavs, headings, target, valid = self._vehicles(unit[:, : self._vehicle_size])
                first = valid.argmax(axis=1)
                ok &= valid.any(axis=1)
                rows = np.arange(len(pending))
                uav_pos, target_pos = uavs[rows, first], target[rows, first]
                heading = headings[rows, first]
                uav_vel = p.v_min * np.stack((np.cos(heading), np.sin(heading)), axis=-1)
            else:
                uav_pos, uav_vel, target_pos = out.uav_pos[pending], out.uav_vel[pending], out.target_pos[pending]
            if draw_obstacles:
                vehicles = np.concatenate((uav_pos, target_pos[:, None]), axis=1)
                configs, valid = self._obstacles(unit[:, self._vehicle_size:], vehicles)
                ok &= valid.any(axis=1)
                obstacles = configs[np.arange(len(pending)), valid.argmax(axis=1)]
            done = pending[ok]
            if draw_vehicles:
                out.uav_pos[done], out.uav_vel[done], out.target_pos[done] = uav_pos[ok], uav_vel[ok], target_pos[ok]
                out.target_vel[done] = 0.0
            if draw_obstacles:
                out.obstacles[done] = obstacles[ok]
            pending = pending[~ok]
            if not len(pending):
                return out
        raise GeometryError(f"scenario {self.name!r}: could not draw a collision-free initial geometry in "
                            f"{max_attempts} attempts; loosen params.obstacle_count, the obstacle radii or "
                            "obstacle_clearance")


# --------------------------------------------------------------------------------------------------
# The batched world
# --------------------------------------------------------------------------------------------------

@dataclass
class StepResult:
    """What one batched step produced. Shapes: N envs, 3 UAVs."""

    obs_uav: np.ndarray  # (N, 3, 26) float32
    obs_target: np.ndarray  # (N, 23) float32
    reward_uav: np.ndarray  # (N, 3)
    reward_target: np.ndarray  # (N,)
    done: np.ndarray  # (N,) bool: the episode ended at this step
    cause: np.ndarray  # (N,) int: CAUSES code of what ended the episode, 0 while running
    capture: np.ndarray  # (N,) bool: this step was a capture step
    capture_run: np.ndarray  # (N,) int: consecutive capture steps so far
    active: np.ndarray  # (N,) bool: the env was running at the start of this step
    uav_cause: np.ndarray  # (N, 3) int: each UAV's own CAUSES code at this step (collision or upset), 0 if none
    target_hit: np.ndarray  # (N,) bool: a UAV came within r_safe of the target (its collision too)
    uav_accel: np.ndarray  # (N, 3, 2) m/s^2: (a_x, a_y) as applied, after scaling and clipping
    target_accel: np.ndarray  # (N, 2) m/s^2: the target's world-frame acceleration as applied

    @property
    def truncated(self) -> np.ndarray:
        """Ended by the step limit: the state still has a future (bootstrap from it)."""
        return self.done & (self.cause == CAUSE["timeout"])

    @property
    def terminated(self) -> np.ndarray:
        """Ended by success or a collision: no future beyond this step."""
        return self.done & (self.cause != CAUSE["timeout"])


class VecWorld:
    """N environments of one scenario stepped at once.

    Parameters
    ----------
    scenario : Scenario
    n_envs : int
    backend : str or backend object
        ``"pointmass"`` (default), ``"jsbsim"``, or a ``harness.dynamics.FixedWingBackend``.
    end_run : int, optional
        Consecutive capture steps after which an episode ends. Defaults to the scenario's K; an
        evaluation sets it to max(K, 10) so one episode yields success@1/5/10 at once. The episode's
        outcome (``success``) is always judged at the scenario's K.
    seed : int, optional
        Base seed; defaults to the scenario's. Episode ``j`` is drawn from seed ``seed + j`` alone, so
        results do not depend on the batch size and any episode replays as episode 0 of its seed.
    """

    def __init__(self, scenario: Scenario, n_envs: int, backend="pointmass", end_run: Optional[int] = None,
                 seed: Optional[int] = None):
        self.scenario = scenario
        self.params = resolve_params(scenario)
        self.n_envs = int(n_envs)
        self.capture_steps = scenario.capture_steps
        self.end_run = max(int(end_run), 1) if end_run is not None else self.capture_steps
        self.seed = scenario.seed if seed is None else int(seed)
        from harness.dynamics import make_backend

        self.backend = make_backend(backend, self.params, self.n_envs, scenario)
        self.directions = laser_directions(self.params.laser_count)
        self._uav_layout, self._target_layout = pursuer_layout(self.params), target_layout(self.params)
        self.sampler = GeometrySampler(scenario, self.params)
        n = self.n_envs
        m = self.sampler.obstacle_count
        self.uav_pos = np.zeros((n, N_UAVS, 2))
        self.uav_vel = np.zeros((n, N_UAVS, 2))
        self.target_pos = np.zeros((n, 2))
        self.target_vel = np.zeros((n, 2))
        self.obstacles = np.zeros((n, m, 3))
        self.steps = np.zeros(n, dtype=np.int64)
        self.capture_run = np.zeros(n, dtype=np.int64)
        self.best_run = np.zeros(n, dtype=np.int64)
        self.success = np.zeros(n, dtype=bool)
        self.done = np.ones(n, dtype=bool)
        self.cause = np.zeros(n, dtype=np.int64)
        self.episode_id = np.full(n, -1, dtype=np.int64)
        self.prev_distance = np.zeros((n, N_UAVS))
        self.next_episode = 0
        self._noise_rngs: list = [None] * n
        self._command_queue = np.zeros((n, self.params.command_delay_steps, N_UAVS, 2))
        # paper+actuator's fields (m/s^2, trajectory frame): the last command and the path's mean
        # acceleration over the last step; zero at the start (steady straight flight)
        self.last_command = np.zeros((n, N_UAVS, 2))
        self.achieved = np.zeros((n, N_UAVS, 2))

    # ---- reset ----------------------------------------------------------------------------------

    def episode_seed(self, episode: int) -> int:
        return self.seed + episode

    def reset(self, episode_ids: Optional[Sequence[int]] = None) -> tuple[np.ndarray, np.ndarray]:
        """Start every environment; env i gets episode ``episode_ids[i]`` (default 0..N-1)."""
        self.next_episode = 0
        return self.reset_envs(np.ones(self.n_envs, dtype=bool), episode_ids)

    def reset_envs(self, mask: np.ndarray, episode_ids: Optional[Sequence[int]] = None
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Start new episodes where ``mask`` is true, in index order; returns those envs' observations."""
        index = np.flatnonzero(mask)
        if episode_ids is None:
            episode_ids = np.arange(self.next_episode, self.next_episode + len(index))
        episode_ids = np.asarray(episode_ids, dtype=np.int64)
        if len(episode_ids) != len(index):
            raise ValueError(f"{len(index)} environments to reset but {len(episode_ids)} episode ids")
        if len(index):
            seeds = [self.episode_seed(int(e)) for e in episode_ids]
            geometry = self.sampler.draw([np.random.default_rng(seed) for seed in seeds])
            self.uav_pos[index] = geometry.uav_pos
            self.uav_vel[index] = geometry.uav_vel
            self.target_pos[index] = geometry.target_pos
            self.target_vel[index] = geometry.target_vel
            self.obstacles[index] = geometry.obstacles
            self.next_episode = max(self.next_episode, int(episode_ids.max()) + 1)
            self.episode_id[index] = episode_ids
            self.steps[index] = 0
            self.capture_run[index] = 0
            self.best_run[index] = 0
            self.success[index] = False
            self.done[index] = False
            self.cause[index] = 0
            self.prev_distance[index] = self._target_distances()[index]
            if self.params.laser_noise_m > 0.0:
                for env, seed in zip(index, seeds):
                    self._noise_rngs[env] = np.random.default_rng([seed, 1])  # apart from the geometry's stream
            if self.params.command_delay_steps > 0:
                self._command_queue[index] = 0.0
            self.last_command[index] = 0.0
            self.achieved[index] = 0.0
            self.backend.reset(index, self.uav_pos[index], self.uav_vel[index], seeds=seeds)
        return self.observe(index)

    def restart(self, envs: np.ndarray, obs_uav: np.ndarray, obs_target: np.ndarray,
                episode_ids: Optional[Sequence[int]] = None) -> tuple[np.ndarray, np.ndarray]:
        """Start new episodes in ``envs``; return copies of the batch's observations with theirs in."""
        mask = np.zeros(self.n_envs, dtype=bool)
        mask[envs] = True
        new_uav, new_target = self.reset_envs(mask, episode_ids)
        obs_uav, obs_target = obs_uav.copy(), obs_target.copy()
        obs_uav[mask], obs_target[mask] = new_uav, new_target
        return obs_uav, obs_target

    # ---- observations ---------------------------------------------------------------------------

    def _target_distances(self) -> np.ndarray:
        delta = self.target_pos[:, None, :] - self.uav_pos
        return np.sqrt(delta[..., 0] ** 2 + delta[..., 1] ** 2)

    def observe(self, index: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray]:
        """(obs_uav (n, 3, 26), obs_target (n, 23)), float32, normalised as in docs/rules.md.

        For all environments, or those in ``index``.
        """
        p = self.params
        sel = slice(None) if index is None else index
        uav_pos, uav_vel = self.uav_pos[sel], self.uav_vel[sel]
        target_pos, target_vel = self.target_pos[sel], self.target_vel[sel]
        all_pos = np.concatenate((uav_pos, target_pos[:, None]), axis=1)  # (n, 4, 2)
        lasers = laser_ranges(all_pos, self.obstacles[sel], p, self.directions)
        if p.laser_noise_m > 0.0:
            # One generator per environment, seeded by its episode: the noise does not depend on the batch.
            envs = np.arange(self.n_envs)[sel]
            noise = np.stack([self._noise_rngs[e].normal(0.0, p.laser_noise_m, lasers.shape[1:]) for e in envs])
            lasers = np.clip(lasers + noise, 0.0, p.laser_range)
        delta = target_pos[:, None, :] - uav_pos
        distance = np.sqrt(delta[..., 0] ** 2 + delta[..., 1] ** 2)
        bearing = np.arctan2(delta[..., 1], delta[..., 0])
        actuator = {} if p.observation == "paper" else {"last_command": self.last_command[sel],
                                                         "achieved_acceleration": self.achieved[sel]}
        obs_uav = self._uav_layout.encode(
            p, own_position=uav_pos, own_velocity=uav_vel,
            teammate_positions=uav_pos[:, _TEAMMATES].reshape(-1, N_UAVS, 4),  # the other two, in index order
            goal_distance_bearing=np.stack((distance, bearing), axis=-1), lasers=lasers[:, :N_UAVS], **actuator)
        obs_target = self._target_layout.encode(p, own_position=target_pos, own_velocity=target_vel,
                                                lasers=lasers[:, N_UAVS], uav_distances=distance)
        return obs_uav, obs_target

    # ---- rules ----------------------------------------------------------------------------------

    def collisions(self) -> np.ndarray:
        """Per-UAV collision cause codes (N, 3): 0 none, else the first of obstacle, wall, teammate, target."""
        p = self.params
        r_safe = p.safe_radius
        pos = self.uav_pos
        codes = np.zeros(pos.shape[:2], dtype=np.int64)
        hit_target = self.target_contact(self._target_distances())
        hit_teammate = pairs_within(pos, r_safe).any(axis=2)
        hit_wall, hit_obstacle = near_walls_or_obstacles(pos, self.obstacles, p)
        # Highest priority last so it wins.
        codes[hit_target] = CAUSE["target"]
        codes[hit_teammate] = CAUSE["teammate"]
        codes[hit_wall] = CAUSE["wall"]
        codes[hit_obstacle] = CAUSE["obstacle"]
        return codes

    def target_contact(self, distance: np.ndarray) -> np.ndarray:
        """UAVs within r_safe of the target (N, 3): a collision for the UAV and for the target."""
        return distance < self.params.safe_radius

    def capture_condition(self, distance: np.ndarray) -> np.ndarray:
        """A capture step: all three UAVs within r_cap (and, if asked, the target inside their triangle)."""
        capture = (distance <= self.params.capture_radius).all(axis=1)
        if self.scenario.require_enclosure:
            capture &= target_inside(self.uav_pos, self.target_pos)
        return capture

    def dense_pursuer_reward(self, distance: np.ndarray, prev_distance: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Per-step pursuer reward (N, 3): distance, closing, encirclement, time and in-range terms.

        ``paper`` forms (section 3.3): mu_d (1 - clip(2 d / D, 0, 1)) + mu_dd r_dd + mu_enc S0/(S1+S2+S3)
        - mu_t + mu_suc [d <= r_cap], with D the arena diagonal and r_dd = (d(t-1) - d(t)) / (V_max dt)
        the closing rate. ``shaped`` forms: the distance as a penalty -mu_d d / D and the time
        penalty as a ramp -mu_t t / T_max; the other terms alike.
        """
        p, r = self.params, self.params.rewards
        ratio = encirclement_ratio(self.uav_pos, self.target_pos)[:, None]
        in_range = distance <= p.capture_radius
        shared = r.mu_dd * closing_rate(distance, prev_distance, p) + r.mu_enc * ratio + r.mu_suc * in_range
        if r.forms == "paper":
            return shared + r.mu_d * (1.0 - np.clip(2.0 * distance / p.diagonal, 0.0, 1.0)) - r.mu_t
        return shared - r.mu_d * distance / p.diagonal - r.mu_t * (steps / p.max_steps)[:, None]

    def terminal_reward(self, dense: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """R_final = gamma^T R_sparse + (1 - gamma^T) / (1 - gamma) R_dense, T the steps left to the horizon.

        Ending at success is credited as if the capture were held to the horizon, with the completion
        bonus paid there (README, "Resolved ambiguities").
        """
        gamma = self.params.rewards.gamma
        remaining = np.maximum(self.params.max_steps - steps, 0)[:, None]
        discount = gamma ** remaining
        return discount * self.params.rewards.mu_comp + (1.0 - discount) / (1.0 - gamma) * dense

    def target_reward(self, distance: np.ndarray, prev_distance: np.ndarray, capture: np.ndarray,
                      blocked: np.ndarray) -> np.ndarray:
        """Per-step target reward (N,).

        ``paper`` forms (section 3.3): mu_cen (1 - clip(2 d_centre / D, 0, 1)) - mu_cap r_cap - mu_c
        [collision], with d_centre the target's distance to the arena centre and r_cap the mean over
        the pursuers of their closing rate r_dd (the encirclement tendency). ``shaped`` forms: mu_cen
        min(1, mean d / (2 r_cap)) (its spread from the pursuers) - mu_cap [capture step] - mu_c
        [collision].

        The target's collision is a refused move (``blocked``) or a UAV within r_safe of it: a
        multirotor struck by a fixed wing is lost too, so ramming a pursuer to end a losing episode
        costs it ``target_mu_c``, or ``target_mu_contact`` where that is set (a departure: under the
        paper's coefficients a collision is cheaper than a capture held to success).
        """
        r, p = self.params.rewards, self.params
        contact = self.target_contact(distance).any(axis=1)
        contact_cost = r.target_mu_c if r.target_mu_contact is None else r.target_mu_contact
        # One collision penalty a step, the larger that applies (with one price: mu_c if either).
        penalty = np.maximum(r.target_mu_c * blocked, contact_cost * contact)
        if r.forms == "paper":
            centre = np.array([p.arena_width, p.arena_height]) / 2.0
            d_centre = np.sqrt(((self.target_pos - centre) ** 2).sum(-1))
            r_cen = 1.0 - np.clip(2.0 * d_centre / p.diagonal, 0.0, 1.0)
            r_cap = closing_rate(distance, prev_distance, p).mean(axis=1)
            return r.target_mu_cen * r_cen - r.target_mu_cap * r_cap - penalty
        spread = np.minimum(distance.mean(axis=1) / (2.0 * p.capture_radius), 1.0)
        return r.target_mu_cen * spread - r.target_mu_cap * capture - penalty

    # ---- step -----------------------------------------------------------------------------------

    def step(self, uav_action: np.ndarray, target_action: np.ndarray) -> StepResult:
        """Advance every running environment by one decision step (dt).

        ``uav_action`` (N, 3, 2) and ``target_action`` (N, 2) are in [-1, 1] (clipped here). Finished
        environments stay frozen until ``reset_envs``.
        """
        p = self.params
        active = ~self.done
        uav_action = np.clip(np.asarray(uav_action, dtype=float).reshape(self.n_envs, N_UAVS, 2), -1.0, 1.0)
        target_action = np.asarray(target_action, dtype=float).reshape(self.n_envs, 2)
        accel = uav_action * np.array([p.ax_max, p.ay_max])
        if p.command_delay_steps > 0:
            # The command applied is the one given command_delay_steps decisions ago.
            queued = self._command_queue
            accel, queued[:, :-1], queued[:, -1] = queued[:, 0].copy(), queued[:, 1:].copy(), accel
            accel = np.where(active[:, None, None], accel, 0.0)
        new_pos, new_vel = self.backend.step(self.uav_pos, self.uav_vel, accel, active)
        new_tpos, new_tvel, blocked, target_accel = target_step(self.target_pos, self.target_vel, target_action,
                                                                self.obstacles, p)
        keep = active[:, None, None]
        if p.observation != "paper":
            self.achieved = np.where(keep, path_acceleration(self.uav_vel, new_vel, p.dt), self.achieved)
            self.last_command = np.where(keep, uav_action * np.array([p.ax_max, p.ay_max]), self.last_command)
        self.uav_pos = np.where(keep, new_pos, self.uav_pos)
        self.uav_vel = np.where(keep, new_vel, self.uav_vel)
        self.target_pos = np.where(active[:, None], new_tpos, self.target_pos)
        self.target_vel = np.where(active[:, None], new_tvel, self.target_vel)
        self.steps = self.steps + active

        distance = self._target_distances()
        uav_codes = self.collisions()
        uav_codes = np.where((uav_codes == 0) & self.backend.upset & active[:, None], CAUSE["upset"], uav_codes)
        collided = uav_codes > 0
        crash = collided.any(axis=1)
        # The env's failure cause: the highest-priority cause among its UAVs (obstacle < wall < ...).
        cause_of_crash = np.where(collided, uav_codes, len(CAUSES)).min(axis=1)
        capture = self.capture_condition(distance) & ~crash & active
        self.capture_run = np.where(capture, self.capture_run + 1, 0)
        self.best_run = np.maximum(self.best_run, self.capture_run)
        reached_k = capture & (self.capture_run >= self.capture_steps) & ~self.success
        self.success |= reached_k
        ended_run = capture & (self.capture_run >= self.end_run)
        timeout = (self.steps >= p.max_steps) & ~crash & ~ended_run

        dense = self.dense_pursuer_reward(distance, self.prev_distance, self.steps)
        reward_uav = dense - p.rewards.mu_c * collided
        reward_uav = np.where(reached_k[:, None], dense + self.terminal_reward(dense, self.steps), reward_uav)
        reward_target = self.target_reward(distance, self.prev_distance, capture, blocked)
        reward_uav = np.where(active[:, None], reward_uav, 0.0)
        reward_target = np.where(active, reward_target, 0.0)
        self.prev_distance = np.where(active[:, None], distance, self.prev_distance)

        done_now = active & (crash | ended_run | timeout)
        cause = np.zeros(self.n_envs, dtype=np.int64)
        cause[done_now & timeout] = CAUSE["timeout"]
        cause[done_now & crash] = cause_of_crash[done_now & crash]
        cause[done_now & ended_run] = CAUSE["success"]
        self.cause = np.where(done_now, cause, self.cause)
        self.done = self.done | done_now
        obs_uav, obs_target = self.observe()
        return StepResult(obs_uav, obs_target, reward_uav, reward_target, done_now, cause, capture,
                          self.capture_run.copy(), active, np.where(active[:, None], uav_codes, 0),
                          self.target_contact(distance).any(axis=1) & active, accel, target_accel)


def path_acceleration(vel_before: np.ndarray, vel_after: np.ndarray, dt: float) -> np.ndarray:
    """The step's mean acceleration in the trajectory frame of the earlier velocity, (..., 2) m/s^2:
    (v(t) - v(t-1)) / dt along v(t-1) and along its left normal. The point mass's update is
    v(t) = v(t-1) + (a_x t + a_y n) dt, so there it is the command exactly (where the speed limits do not
    bite); an aircraft's lags behind it. The run record's ax_achieved and ay_achieved are the same
    quantity. NaN where v(t-1) is zero."""
    delta = (vel_after - vel_before) / dt
    speed = np.sqrt((vel_before ** 2).sum(-1))
    with np.errstate(invalid="ignore", divide="ignore"):
        tx, ty = vel_before[..., 0] / speed, vel_before[..., 1] / speed
    return np.stack((delta[..., 0] * tx + delta[..., 1] * ty, -delta[..., 0] * ty + delta[..., 1] * tx), axis=-1)


def check_buildable(scenario: Scenario, episodes: int = 8, backend: Optional[str] = None) -> None:
    """Build what an evaluation of ``scenario`` would build, and raise what it would raise: the
    initial geometry of a few episodes (``GeometryError``), the JSBSim airframe it names and its
    roll authority where airframe.json has one, or where ``backend`` is the ideal aircraft, which
    needs it (``harness.airframe.model.AircraftError``)."""
    VecWorld(scenario, episodes).reset()
    from harness.airframe.facts import read_facts, roll_authority
    from harness.airframe.model import load_aircraft

    load_aircraft(scenario.jsbsim.aircraft, dt=1.0 / scenario.jsbsim.rate_hz)
    if backend == "ideal" or "roll_authority" in read_facts(scenario.jsbsim.aircraft):
        roll_authority(scenario.jsbsim.aircraft)
