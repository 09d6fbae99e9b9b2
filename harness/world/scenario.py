"""Scenario files: schema, the paper's parameter presets and curriculum levels.

A scenario YAML names a preset and a curriculum level, may override any parameter of the paper's
Table 1 (vehicles, sensors, arena) or Table 3 (curriculum), and may pin the initial geometry.
``resolve_params`` turns it into one flat, frozen :class:`WorldParams` that the world reads.

Two presets exist because the paper contradicts its own data (docs/rules.md, "Presets"):
``paper-table`` is Table 1 as printed; ``paper-data`` is the run behind the published results.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model, model_validator

from harness.errors import InputError
from harness.paths import data_dir
from harness.world.observation import OBSERVATIONS

PresetName = Literal["paper-data", "paper-table"]
UAV_NAMES = ("uav_0", "uav_1", "uav_2")
TARGET_NAME = "target"
AGENT_NAMES = UAV_NAMES + (TARGET_NAME,)


class ScenarioError(InputError):
    """A scenario file that cannot be used; the message is one line naming file and field."""


RewardForms = Literal["paper", "shaped"]
TargetKinematics = Literal["paper", "norm-clip", "logged"]


class RewardParams(BaseModel):
    """Reward coefficients of the paper's section 3.3 (pursuers first, then the target), and which
    functional forms they multiply: ``paper`` (section 3.3 as written) or ``shaped`` (the project's
    earlier forms, with which the policies before the current ones were trained). ``harness.world.rules``
    states both."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, strict=True)

    forms: RewardForms = Field("paper", description="paper: section 3.3's forms; shaped: the project's earlier ones")
    mu_c: float = Field(60.0, description="pursuer collision penalty")
    mu_d: float = Field(0.1, description="pursuer distance term (paper: reward 1 - clip(2d/D); shaped: penalty d/D)")
    mu_dd: float = Field(0.1, description="pursuer closing-rate reward (per unit of V_max * dt closed)")
    mu_enc: float = Field(0.1, description="pursuer encirclement reward, times S0/(S1+S2+S3)")
    mu_t: float = Field(0.3, description="pursuer time penalty per step (paper: constant; shaped: times t/T_max)")
    mu_suc: float = Field(0.5, description="pursuer reward per step inside the capture radius")
    mu_comp: float = Field(80.0, description="pursuer completion reward (sparse, at success)")
    gamma: float = Field(0.99, gt=0.0, lt=1.0, description="discount used by the terminal reward R_final")
    target_mu_cap: float = Field(1.0, description="target capture term (paper: times the pursuers' mean closing "
                                                  "reward; shaped: per capture step)")
    target_mu_cen: float = Field(1.0, description="target centre term (paper: 1 - clip(2 d_centre/D), its distance "
                                                  "to the arena centre; shaped: its spread from the pursuers)")
    target_mu_c: float = Field(5.0, description="target collision penalty: a refused obstacle or wall move, "
                                                "or a UAV within r_safe")
    target_mu_contact: Optional[float] = Field(
        None, ge=0, description="target penalty for a UAV within r_safe when it differs from target_mu_c "
                                "(a departure from the paper's single collision term; None: target_mu_c)")


class WorldParams(BaseModel):
    """Every number the world uses, resolved from preset, level and overrides. Units: m, s, rad."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, strict=True)

    # Table 1: arena and time
    arena_width: float = Field(1000.0, ge=100, le=100_000)
    arena_height: float = Field(1000.0, ge=100, le=100_000)
    dt: float = Field(0.5, gt=0, le=10)
    # Table 1: fixed-wing UAVs
    v_min: float = Field(20.0, gt=0, le=200)
    v_max: float = Field(32.0, gt=0, le=200)
    ax_max: float = Field(2.4, gt=0, le=100)
    ay_max: float = Field(10.0, gt=0, le=100)
    # Table 1: multirotor target (speed limit comes from Table 3 per level)
    target_accel_max: float = Field(3.0, ge=0, le=100)
    target_speed_max: float = Field(0.0, ge=0, le=200)
    target_kinematics: TargetKinematics = Field(
        "paper", description="paper: eq. 5, each acceleration axis limited to target_accel_max; norm-clip: the "
                             "vector's length (the earlier policies' training rule); logged: as paper, with the "
                             "position update the paper's logged target follows, p += (v(t) + 2 v(t+1)) dt")
    # Table 1: sensing and safety
    laser_count: int = Field(16, ge=1, le=360)
    laser_range: float = Field(200.0, gt=0, le=100_000)
    safe_radius: float = Field(10.0, ge=0, le=1000)
    obstacle_radius_min: float = Field(40.0, gt=0, le=10_000)
    obstacle_radius_max: float = Field(80.0, gt=0, le=10_000)
    # Table 3: curriculum level
    max_steps: int = Field(100, ge=1, le=100_000)
    obstacle_count: int = Field(0, ge=0, le=16)
    target_init_range: float = Field(640.0, gt=0, le=100_000)
    uav_init_range: float = Field(640.0, gt=0, le=100_000)
    capture_radius: float = Field(120.0, gt=0, le=100_000)
    # Resolved ambiguities of the paper (docs/rules.md, "Resolved ambiguities")
    obstacle_clearance: float = Field(
        30.0, ge=0, description="drawn geometry: least gap between a vehicle and an obstacle surface at start"
    )
    # Robustness options (not the paper's: 0 leaves its world as it is)
    laser_noise_m: float = Field(0.0, ge=0, le=1000, description="standard deviation of Gaussian noise on each "
                                                                "laser reading, m (seeded per episode)")
    command_delay_steps: int = Field(0, ge=0, le=10, description="decision steps between a UAV command and its "
                                                                "application (straight flight before the first)")
    # What the UAVs observe (not the paper's where not "paper"): docs/rules.md, "Observations"
    observation: Literal[OBSERVATIONS] = Field(  # the layouts the world encodes (harness.world.observation)
        "paper", description="paper: the paper's 26 values; paper+actuator: those, then the UAV's last command "
                             "(a_x, a_y) and the step's mean acceleration (v(t) - v(t-1)) / dt in the trajectory "
                             "frame of v(t-1), each / (ax_max, ay_max): the aircraft's lag made observable (4 more)")
    rewards: RewardParams = RewardParams()

    @model_validator(mode="after")
    def _consistent(self) -> "WorldParams":
        if self.v_min > self.v_max:
            raise ValueError(f"v_min ({self.v_min}) is above v_max ({self.v_max})")
        if self.obstacle_radius_min > self.obstacle_radius_max:
            raise ValueError("obstacle_radius_min is above obstacle_radius_max")
        return self

    @property
    def diagonal(self) -> float:
        return math.hypot(self.arena_width, self.arena_height)

    @property
    def turn_radius_min(self) -> float:
        """Smallest coordinated-turn radius the point mass can fly: V_min^2 / a_y_max."""
        return self.v_min**2 / self.ay_max


# Table 1 as printed, and the run behind the published data (paper-data/README.md, sheet parameter_3).
PRESETS: dict[str, dict[str, Any]] = {
    "paper-table": {"ay_max": 2.5, "laser_range": 160.0, "obstacle_radius_min": 50.0, "obstacle_radius_max": 100.0},
    "paper-data": {"ay_max": 10.0, "laser_range": 200.0, "obstacle_radius_min": 40.0, "obstacle_radius_max": 80.0},
}

# Table 3: max steps / target max speed / obstacles / target initial range / UAV initial range / capture radius.
# The initial ranges are the sides of squares centred in the arena: 40 / 320 / 640 / 920 m for the target
# (the logged trajectories of result.xlsx start their target inside each: 12 m, 125 m, 305 m and 203 m
# off centre along the larger axis, levels 0-3).
LEVELS: dict[int, dict[str, Any]] = {
    0: {"max_steps": 100, "target_speed_max": 0.0, "obstacle_count": 0, "target_init_range": 40.0,
        "uav_init_range": 640.0, "capture_radius": 120.0},
    1: {"max_steps": 120, "target_speed_max": 0.0, "obstacle_count": 4, "target_init_range": 320.0,
        "uav_init_range": 800.0, "capture_radius": 112.0},
    2: {"max_steps": 140, "target_speed_max": 10.0, "obstacle_count": 4, "target_init_range": 640.0,
        "uav_init_range": 800.0, "capture_radius": 104.0},
    3: {"max_steps": 160, "target_speed_max": 15.0, "obstacle_count": 4, "target_init_range": 920.0,
        "uav_init_range": 920.0, "capture_radius": 100.0},
}

# Where a preset's level departs from the row above. Table 3 prints 0 obstacles at level 1, while the
# text says level 1 introduces them and the level-1 trajectory of result.xlsx has 4: ``paper-table``
# follows the table as printed, ``paper-data`` the text and the data (docs/rules.md, "Departures").
LEVEL_PRESET_OVERRIDES: dict[str, dict[int, dict[str, Any]]] = {
    "paper-table": {1: {"obstacle_count": 0}},
    "paper-data": {},
}


def _optional_model(model: type[BaseModel], name: str) -> type[BaseModel]:
    """The same fields as ``model``, all optional and defaulting to None: an override set."""
    fields: dict[str, Any] = {}
    for field_name, info in model.model_fields.items():
        annotation = info.annotation
        if annotation is RewardParams:
            annotation = RewardOverrides  # nested overrides are partial too
        fields[field_name] = (Optional[annotation], Field(None, description=info.description))
    # Built under the module name it is bound to here, so that pickle (worker processes) finds it.
    config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)
    return create_model(name, __config__=config, __module__=__name__,
                        **fields)


RewardOverrides = _optional_model(RewardParams, "RewardOverrides")
ParamOverrides = _optional_model(WorldParams, "ParamOverrides")


class VehicleState(BaseModel):
    """Initial state of one vehicle: arena-frame metres, heading counter-clockwise from +x."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    x: float
    y: float
    heading_deg: float = 0.0
    speed: float = Field(0.0, ge=0)


class InitialState(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    uav_0: VehicleState
    uav_1: VehicleState
    uav_2: VehicleState
    target: VehicleState


class Obstacle(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    x: float
    y: float
    radius: float = Field(gt=0)


class TargetSpec(BaseModel):
    """Who flies the target: the policy's learned actor, a scripted evader, or nobody."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    behaviour: Literal["learned", "evader", "stationary"] = Field(
        "learned",
        description="learned: the policy bundle's target actor (the scripted bundle's is the evader); "
        "evader: the scripted evader; stationary: zero acceleration",
    )


class HomePosition(BaseModel):
    """Where the arena sits on the earth: its origin (x = 0, y = 0) and the flight altitude."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    lat_deg: float = Field(40.0, ge=-85, le=85)
    lon_deg: float = Field(-105.0, ge=-180, le=180)
    altitude_m: float = Field(300.0, gt=0, le=10_000,
                              description="altitude the UAVs trim at and hold (above sea level)")


class Wind(BaseModel):
    """Steady wind and turbulence, applied after trim (JSBSim wipes wind written before it)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    north_mps: float = Field(0.0, ge=-20, le=20, description="wind blowing towards the north")
    east_mps: float = Field(0.0, ge=-20, le=20, description="wind blowing towards the east")
    down_mps: float = Field(0.0, ge=-5, le=5)
    turbulence: Literal["none", "milspec"] = "none"
    turbulence_severity: int = Field(3, ge=1, le=7, description="MIL-F-8785C probability of exceedance index")
    turbulence_windspeed_20ft_mps: float = Field(5.0, ge=0, le=30)


class UpsetLimits(BaseModel):
    """States that end a JSBSim episode with the cause 'upset'."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    bank_deg: float = Field(75.0, gt=0, le=180)
    pitch_deg: float = Field(40.0, gt=0, le=90)
    altitude_floor_m: float = Field(50.0, ge=0, description="how far below the home altitude a UAV may sink")
    stall_margin_deg: float = Field(0.0, description="angle of attack allowed beyond the airframe's stall angle")


class JSBSimSettings(BaseModel):
    """The JSBSim backend: airframe, rates, frame, wind and upset limits (ignored by the point mass)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    aircraft: str = Field("aerosonde-uav", description="a shipped airframe's name (a folder under aircraft/) or a "
                                                      "path to an aircraft folder (relative: to the scenario file's "
                                                      "folder)")
    rate_hz: int = Field(60, ge=60, le=120, description="JSBSim and autopilot rate inside each decision step")
    wind: Wind = Field(default_factory=Wind)
    upset: UpsetLimits = Field(default_factory=UpsetLimits)
    bank_limit_deg: float = Field(50.0, gt=0, lt=75, description="autopilot bank command limit")

    @model_validator(mode="after")
    def _aircraft_exists(self) -> "JSBSimSettings":
        from harness.airframe.folder import AircraftError, aircraft_folder

        try:
            aircraft_folder(self.aircraft)  # a relative path was made absolute by load_scenario
        except AircraftError as error:
            raise ValueError(f"jsbsim.aircraft: {error}") from None
        return self


Range = Annotated[list[float], Field(min_length=2, max_length=2)]  # [lo, hi]


class ReducedRandomisation(BaseModel):
    """Per-episode draws of the reduced-order model's parameters, each UAV its own, uniform in each range
    (seeded by the episode's seed): the natural frequencies and damping ratios as multipliers of the
    calibrated tables, the dead time as seconds added to it. docs/transfer.md says why these ranges."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    ay_omega_scale: Range = Field([1.0, 1.0], description="a_y natural frequency x U(lo, hi)")
    ay_zeta_scale: Range = Field([1.0, 1.0], description="a_y damping ratio x U(lo, hi)")
    ay_delay_add_s: Range = Field([0.0, 0.0], description="a_y dead time + U(lo, hi) s (the sum kept in [0, dt))")
    speed_omega_scale: Range = Field([1.0, 1.0], description="airspeed natural frequency x U(lo, hi)")
    speed_zeta_scale: Range = Field([1.0, 1.0], description="airspeed damping ratio x U(lo, hi)")

    @model_validator(mode="after")
    def _ordered(self) -> "ReducedRandomisation":
        for name in type(self).model_fields:
            low, high = getattr(self, name)
            if low > high or (name.endswith("_scale") and low <= 0.0):
                raise ValueError(f"{name}: [{low}, {high}] needs lo <= hi" + (" and lo > 0" if name.endswith("_scale")
                                                                             else ""))
        return self


class ReducedSettings(BaseModel):
    """The reduced-order backend (ignored by the others): its model is the airframe's (``jsbsim.aircraft``)
    ``design/reduced-order.json``; ``randomisation`` (off by default) draws its parameters per episode."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    randomisation: Optional[ReducedRandomisation] = None


def frames_per_step(rate_hz: int, dt: float) -> int:
    """JSBSim frames in one decision step; a rate that does not fit a whole number of them is refused."""
    frames = rate_hz * dt
    if abs(frames - round(frames)) > 1e-9:
        raise ValueError(f"jsbsim.rate_hz: {rate_hz} Hz does not fit a whole number of frames in the {dt} s "
                         "decision step")
    return int(round(frames))


class Scenario(BaseModel):
    """One scenario file."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    name: Optional[str] = None
    description: Optional[str] = None
    preset: PresetName = "paper-data"
    level: int = Field(0, ge=0, le=3)
    seed: int = Field(0, ge=0, description="base seed; episode j of a run is drawn from seed + j")
    capture_steps: int = Field(10, ge=1, description="K: consecutive capture steps that make a success")
    require_enclosure: bool = Field(False, description="a capture step also needs the target inside the UAV triangle")
    params: ParamOverrides = Field(default_factory=ParamOverrides)  # type: ignore[valid-type]
    target: TargetSpec = Field(default_factory=TargetSpec)
    initial_state: Optional[InitialState] = None
    obstacles: Optional[list[Obstacle]] = Field(None, max_length=16)
    home: HomePosition = Field(default_factory=HomePosition,
                               description="the arena's origin on the earth and the flight altitude (both backends)")
    jsbsim: JSBSimSettings = Field(default_factory=JSBSimSettings)
    reduced: ReducedSettings = Field(default_factory=ReducedSettings)

    @model_validator(mode="before")
    @classmethod
    def _home_moved(cls, data: Any) -> Any:
        if isinstance(data, dict) and isinstance(data.get("jsbsim"), dict) and "home" in data["jsbsim"]:
            raise ValueError("jsbsim.home: moved to the top-level key 'home' (it places point-mass runs too)")
        return data

    @model_validator(mode="after")
    def _geometry_in_arena(self) -> "Scenario":
        try:
            params = resolve_params(self)
        except ValidationError as error:
            raise ValueError(_one_line(error, prefix="params.")) from None
        width, height = params.arena_width, params.arena_height
        frames_per_step(self.jsbsim.rate_hz, params.dt)
        if self.initial_state is not None:
            for name in AGENT_NAMES:
                state: VehicleState = getattr(self.initial_state, name)
                if not (0.0 <= state.x <= width and 0.0 <= state.y <= height):
                    raise ValueError(f"initial_state.{name}: ({state.x}, {state.y}) lies outside the arena "
                                     f"[0, {width}] x [0, {height}]")
                if name == TARGET_NAME:
                    if state.speed > params.target_speed_max + 1e-9:
                        raise ValueError(f"initial_state.target.speed: {state.speed} exceeds the level's "
                                         f"target_speed_max {params.target_speed_max}")
                elif not (params.v_min - 1e-9 <= state.speed <= params.v_max + 1e-9):
                    raise ValueError(f"initial_state.{name}.speed: {state.speed} is outside "
                                     f"[v_min, v_max] = [{params.v_min}, {params.v_max}]")
        for k, obstacle in enumerate(self.obstacles or []):
            if not (0.0 <= obstacle.x <= width and 0.0 <= obstacle.y <= height):
                raise ValueError(f"obstacles.{k}: centre ({obstacle.x}, {obstacle.y}) lies outside the arena")
        if self.initial_state is not None:
            _check_no_collision_at_start(self, params)
        return self


def _check_no_collision_at_start(scenario: "Scenario", params: WorldParams) -> None:
    """An explicit start must not be a collision (every episode would fail at its first step): each
    vehicle r_safe from the walls, from every obstacle surface (given ones) and from the others."""
    from harness.world.proximity import start_collisions

    states = [getattr(scenario.initial_state, name) for name in AGENT_NAMES]
    pos = np.array([[state.x, state.y] for state in states], dtype=float)
    obstacles = np.array([[o.x, o.y, o.radius] for o in scenario.obstacles or []], dtype=float).reshape(-1, 3)
    found = start_collisions(pos, list(AGENT_NAMES), obstacles, params)
    if found:
        raise ValueError(found[0])


def resolve_params(scenario: Scenario) -> WorldParams:
    """Preset, then the level's Table 3 row, then the scenario's overrides."""
    values: dict[str, Any] = {}
    values.update(PRESETS[scenario.preset])
    values.update(LEVELS[scenario.level])
    values.update(LEVEL_PRESET_OVERRIDES[scenario.preset].get(scenario.level, {}))
    overrides = scenario.params.model_dump(exclude_none=True)
    reward_overrides = overrides.pop("rewards", None) or {}
    values.update(overrides)
    values["rewards"] = RewardParams(**reward_overrides)
    return WorldParams(**values)


def _one_line(error: ValidationError, prefix: str = "") -> str:
    """The first error as 'field.path: message'; whole-model checks already name their field."""
    first = error.errors()[0]
    message = first["msg"].removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        message = "unknown key"
    loc = ".".join(str(part) for part in first["loc"])
    more = len(error.errors()) - 1
    text = f"{prefix}{loc}: {message}" if loc else (f"{prefix.rstrip('.')}: {message}" if prefix else message)
    return text + (f" (and {more} more)" if more else "")


def shipped_scenarios() -> list[Path]:
    return sorted(data_dir("scenarios").glob("*.yaml"))


MAX_SCENARIO_BYTES = 1 << 20  # a scenario is a page of YAML; larger input is refused before parsing


def find_scenario_file(name_or_path: str | Path) -> Path:
    """A path as given, or the bare name of a shipped scenario (``level0`` or ``level0.yaml``).

    Anything with a folder in it is a path: ``/no/such/dir/level0.yaml`` is missing, not the shipped
    ``level0``.
    """
    text = str(name_or_path)
    path = Path(text)
    if path.exists() or "/" in text or "\\" in text:
        if not path.exists():
            raise ScenarioError(f"{text}: no such file")
        return path
    shipped = data_dir("scenarios")
    for candidate in (shipped / text, shipped / f"{text}.yaml"):
        if candidate.is_file():
            return candidate
    raise ScenarioError(f"{text}: no such file, and no shipped scenario of that name")


class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe YAML that refuses a key given twice in one mapping (YAML keeps the last one silently)."""


def _no_duplicate_keys(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _no_duplicate_keys)


def load_scenario(source: Union[str, Path, Scenario, dict]) -> Scenario:
    """Load and validate a scenario from a YAML path, a shipped name, a dict, or pass one through.

    Raises
    ------
    ScenarioError
        With a one-line message naming the file and the offending field.
    """
    if isinstance(source, Scenario):
        return source
    if isinstance(source, dict):
        try:
            return Scenario.model_validate(source)
        except ValidationError as error:
            raise ScenarioError(f"<dict>: {_one_line(error)}") from None
    path = find_scenario_file(source)
    if not path.is_file():
        raise ScenarioError(f"{path}: not a regular file")
    if path.stat().st_size > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"{path}: larger than {MAX_SCENARIO_BYTES} bytes; not a scenario file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: cannot be read ({error.__class__.__name__})") from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(error, "problem", None) or "syntax error"
        raise ScenarioError(f"{path}: invalid YAML{where}: {problem}") from None
    if data is None:
        raise ScenarioError(f"{path}: empty (no keys); a scenario names at least its preset or level")
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: (top level): expected a mapping of keys, got {type(data).__name__}")
    _aircraft_from_file(data, path)
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as error:
        raise ScenarioError(f"{path}: {_one_line(error)}") from None
    if scenario.name is None:
        scenario = scenario.model_copy(update={"name": path.stem})
    return scenario


def _aircraft_from_file(data: dict, path: Path) -> None:
    """A relative ``jsbsim.aircraft`` path is the scenario file's: made absolute against its folder,
    so that the scenario means the same airframe from any working directory and on any worker."""
    from harness.airframe.folder import AircraftError, aircraft_folder, is_path

    jsbsim = data.get("jsbsim")
    aircraft = jsbsim.get("aircraft") if isinstance(jsbsim, dict) else None
    if isinstance(aircraft, str) and is_path(aircraft):
        try:
            jsbsim["aircraft"] = str(aircraft_folder(aircraft, base=path.parent))
        except AircraftError as error:  # named as the file wrote it
            raise ScenarioError(f"{path}: jsbsim.aircraft: {error}") from None


def with_aircraft(scenario: Scenario, reference: str, base: Optional[Path] = None) -> Scenario:
    """``scenario`` flown by another airframe (a shipped name or a path; a relative path from
    ``base``, default the working directory): what ``--aircraft`` does.

    Raises
    ------
    ScenarioError
        No such airframe (one line).
    """
    from harness.airframe.folder import AircraftError, aircraft_folder, is_path

    try:
        folder = aircraft_folder(reference, base)
    except AircraftError as error:
        raise ScenarioError(f"--aircraft: {error}") from None
    name = str(folder) if is_path(reference) else str(reference)
    settings = JSBSimSettings.model_validate({**scenario.jsbsim.model_dump(), "aircraft": name})
    return scenario.model_copy(update={"jsbsim": settings})


def scenario_json_schema() -> dict:
    return Scenario.model_json_schema()
