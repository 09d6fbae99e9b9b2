"""A training run's configuration, as dataclasses without torch: the learner's hyperparameters
(:class:`MADDPGConfig`, Table 2 where the paper gives them) and the run's (:class:`TrainConfig`:
budget, warm start, rules, evaluations, curriculum). ``harness train``'s options take their
defaults from here; a run saves them whole in config.json and in every policy card.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Optional

from harness.policies.actors import scripted_pursuer_settings
from harness.train.curriculum import CurriculumConfig


@dataclass
class MADDPGConfig:
    """Hyperparameters (Table 2 where the paper gives them)."""

    hidden: tuple[int, int] = (128, 128)
    # Actor hidden layers when they differ from the critics' (None: ``hidden``, as in Table 2).
    actor_hidden: Optional[tuple[int, ...]] = None
    # The target's actor layers when they differ from the pursuers' (None: the same). Each no wider
    # than the pursuers' layer: the target's net lives in the same stacked weights, its extra units
    # held at zero (their weights start at zero and their gradients are masked).
    target_actor_hidden: Optional[tuple[int, ...]] = None
    batch_size: int = 256
    buffer_size: int = 1_000_000
    gamma: float = 0.99
    tau: float = 0.01
    actor_lr: float = 1e-4
    critic_lr: float = 4e-4
    noise_start: float = 0.75
    noise_end: float = 0.01
    shared_pursuer_actor: bool = True
    reward_scale: float = 0.1  # rewards times this in the critic's targets (the +80 / -60 terms dominate otherwise)
    grad_clip: float = 1.0
    # Anchor to the scripted teacher (TD3+BC style, a departure from the paper; 0 turns it off):
    # actor loss = -Q / mean|Q| + w_i * |mu_i(s) - teacher_i(s)|^2 on the sampled states, where the
    # teacher's action at each stored state is kept in the replay buffer ("expert"). Sampled states
    # are those the learning actors visit, so this goes on doing what DAgger does for the whole run.
    # anchor_weight is w for the pursuers, target_anchor_weight for the target (0: the target is
    # trained by its own reward alone after the warm start, as in the paper).
    anchor_weight: float = 0.0
    target_anchor_weight: float = 0.0
    # Fixed input features appended to the pursuers' observation (harness.policies.features; None: the
    # paper's observation alone). A departure from the paper's actor, named in the card.
    actor_features: Optional[str] = None
    actor_feature_length: float = 50.0  # m: the features' length scale L

    def to_dict(self) -> dict:
        data = asdict(self)
        data["hidden"] = list(self.hidden)
        data["actor_hidden"] = None if self.actor_hidden is None else list(self.actor_hidden)
        data["target_actor_hidden"] = None if self.target_actor_hidden is None else list(self.target_actor_hidden)
        return data


def check_target_actor_hidden(target_hidden, pursuer_hidden) -> None:
    """Raise ``ValueError`` unless the target's actor layers fit inside the pursuers' (as many layers,
    each from 1 to the pursuers' width): the target's net lives in the same stacked weights."""
    target_hidden, pursuer_hidden = list(target_hidden), list(pursuer_hidden)
    if len(target_hidden) != len(pursuer_hidden) or any(not 1 <= t <= a for t, a in zip(target_hidden, pursuer_hidden)):
        raise ValueError(f"target_actor_hidden {target_hidden}: needs {len(pursuer_hidden)} layers, each from 1 "
                         f"to the pursuers' {pursuer_hidden}")


# The teacher of the shipped run: the scripted pursuers with a steeper orbit field beyond 70 m of the
# orbit centre (docs/scripted.md).
RECIPE_TEACHER = {"orbit_exponent": 5.0, "orbit_steep_from": 70.0}


# `harness train --randomise default`: the reduced-order model's parameters per episode within these
# ranges (docs/transfer.md, "Randomisation", says where they come from: the calibration's spread across
# speeds and across the prepared airframes, and the dead time the fit leaves out).
RANDOMISATION_DEFAULT = {"ay_omega_scale": [0.75, 1.25], "ay_zeta_scale": [0.7, 1.5], "ay_delay_add_s": [0.0, 0.2],
                         "speed_omega_scale": [0.6, 1.4], "speed_zeta_scale": [0.6, 1.4]}


@dataclass
class TrainConfig:
    """Everything a run needs; saved as config.json and in each policy card."""

    preset: str = "paper-data"
    capture_steps: int = 10
    seed: int = 0
    n_envs: int = 64
    updates_per_env_step: float = 0.125
    warmup_env_steps: int = 20_000
    max_env_steps: int = 700_000
    max_minutes: float = 75.0
    noise_decay_env_steps: int = 4_000_000  # exploration decays geometrically to noise_end over this many
    imitation_episodes: int = 1000  # scripted demonstrations per level and round for the warm start (0: none)
    imitation_epochs: int = 16
    imitation_rounds: int = 3  # DAgger rounds (1: plain behaviour cloning)
    critic_warmup_updates: int = 4000  # critic-only updates after the warm start
    # The warm start also clones the scripted evader into the target's actor. False: the target's
    # actor starts from its random initialisation, as in the paper, and learns from its own reward
    # alone (the DAgger rounds still fly the evader, so the pursuers learn on a fleeing target).
    target_imitation: bool = True
    # The target's penalty for a UAV within r_safe in the training levels' rewards (None: the paper's
    # single collision term, target_mu_c = 5). A departure named in the card: at 5 a collision costs
    # the target less than a capture held to success (5 to 10), so a learned target learns to ram.
    target_contact_cost: Optional[float] = 20.0
    # The world's rules the run trains under: the paper's reward forms and target kinematics (section
    # 3.3, eq. 5), or the project's earlier ones ("shaped", "norm-clip"; the earlier policies'), so a
    # run's rewards stay what they were when the defaults change.
    reward_forms: str = "paper"
    target_kinematics: str = "paper"
    # The dynamics the UAVs fly while training: the point mass (the paper's) or the reduced-order model
    # calibrated on JSBSim for ``aircraft`` (its design/reduced-order.json), whose parameters
    # ``randomisation`` (a scenario's reduced.randomisation, None: off) draws per episode.
    backend: str = "pointmass"
    aircraft: str = "aerosonde-uav"
    randomisation: Optional[dict] = None
    # What the UAVs observe (params.observation): the paper's layout or paper+actuator (docs/transfer.md).
    observation: str = "paper"
    # The backend of the evaluations during and after training (None: ``backend``); jsbsim flies on the workers.
    eval_backend: Optional[str] = None
    # The run's episode count after which the target's actor stops learning (None: it learns
    # throughout, as in the paper's Algorithm 1). A departure named in the card: from there the
    # pursuers train against one fixed target, a best response to it (cross-play against other
    # targets shows what that is worth). It may be set on --resume, to end a run with that phase.
    target_frozen_after_episodes: Optional[int] = None
    eval_every_episodes: int = 500
    # The evaluation interval once in the last level, where maddpg-cl is chosen (None: eval_every_episodes).
    # The last level's figure moves quickly between evaluations, so a finer schedule there looks at
    # more snapshots; evaluations never change the training.
    last_level_eval_every_episodes: Optional[int] = 20
    eval_episodes: int = 1000
    checkpoint_minutes: float = 5.0
    final_eval_episodes: int = 1000
    threads: int = 2
    # The scripted pursuers' settings (the teacher of the warm start and the anchor), recorded in full
    # so that a run's config.json still describes its teacher after the defaults change.
    teacher: dict = field(default_factory=lambda: {**scripted_pursuer_settings(), **RECIPE_TEACHER})
    # The trainer's recipe on top of the learner's Table 1/2 values (the shipped policies'): Gaussian
    # exploration from 0.2 rather than Table 1's epsilon 0.75 (after the warm start a policy flies
    # well and large noise ends its episodes in collisions), the pursuers' pull towards the scripted
    # teacher, a 256x256 pursuer actor with the teammate features (the target's actor 128x128, Table
    # 2's). `harness train`'s defaults are these (docs/training.md, "Departures from the paper").
    maddpg: MADDPGConfig = field(default_factory=lambda: MADDPGConfig(
        noise_start=0.2, anchor_weight=0.5, actor_hidden=(256, 256), target_actor_hidden=(128, 128),
        actor_features="teammates-heading-frame"))
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)

    def to_dict(self) -> dict:
        data = asdict(self)
        data["maddpg"] = self.maddpg.to_dict()
        data["curriculum"] = self.curriculum.to_dict()
        return data

    @classmethod
    def from_dict(cls, data: dict) -> "TrainConfig":
        """The inverse of ``to_dict``. Raises ``ValueError`` naming the first missing or unknown field."""
        data = dict(data)
        for name, value in FIELDS_ABSENT_DEFAULTS.items():
            data.setdefault(name, value)
        missing = sorted(f.name for f in fields(cls) if f.name not in data)
        unknown = sorted(set(data) - {f.name for f in fields(cls)})
        if missing:
            # A run written before a field was recorded (e.g. `teacher`) would resume with today's
            # defaults, not the settings it trained with.
            raise ValueError(f"config field {missing[0]!r} missing (written by an older harness?)")
        if unknown:
            raise ValueError(f"config field {unknown[0]!r} unknown")
        maddpg = dict(data.pop("maddpg"))
        maddpg["hidden"] = tuple(maddpg["hidden"])
        for key in ("actor_hidden", "target_actor_hidden"):  # absent from older runs: None, the same layers
            if maddpg.get(key) is not None:
                maddpg[key] = tuple(maddpg[key])
        curriculum = dict(data.pop("curriculum"))
        curriculum["levels"] = tuple(curriculum["levels"])
        if "run_steps_min" not in curriculum:  # recorded before it was a setting: the rule as it ran then
            paper = curriculum.get("rule") == "paper"
            curriculum["run_steps_min"] = 2 * curriculum.get("buffer_size", 1_000_000) if paper else 0
        return cls(**data, maddpg=MADDPGConfig(**maddpg), curriculum=CurriculumConfig(**curriculum))

    @property
    def evaluation_backend(self) -> str:
        return self.eval_backend or self.backend

    def noise(self, env_steps: int) -> float:
        cfg = self.maddpg
        if self.noise_decay_env_steps <= 0:
            return cfg.noise_end
        frac = min(env_steps / self.noise_decay_env_steps, 1.0)
        return float(cfg.noise_start * (cfg.noise_end / cfg.noise_start) ** frac)


# Fields added after runs were recorded, with the value that means what an older run did, so it resumes
# exactly as it trained; any other missing field is refused (see TrainConfig.from_dict).
FIELDS_ABSENT_DEFAULTS = {"target_frozen_after_episodes": None, "last_level_eval_every_episodes": None,
                          "reward_forms": "shaped", "target_kinematics": "norm-clip", "backend": "pointmass",
                          "aircraft": "aerosonde-uav", "randomisation": None, "observation": "paper",
                          "eval_backend": None}
