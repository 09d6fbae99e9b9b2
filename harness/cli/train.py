"""``harness train``: MADDPG with the curriculum, on the point mass or the reduced-order model."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer

from harness.cli.common import (
    MAX_SEED,
    _layer_sizes,
    app,
    check_workers,
    fail,
    parse_teacher_settings,
    tqdm_write,
)
from harness.train.config import MADDPGConfig, TrainConfig, check_target_actor_hidden

_RUN = TrainConfig()  # the options' defaults: one source, the run's configuration


def _train_aircraft(aircraft: Optional[str]) -> str:
    """--aircraft as the run records it: a shipped name as given, a path made absolute (one-line errors)."""
    from harness.airframe.folder import AircraftError, aircraft_folder, is_path

    if aircraft is None:
        return _RUN.aircraft
    try:
        folder = aircraft_folder(aircraft)
    except AircraftError as error:
        fail(f"--aircraft: {error}")
    return str(folder) if is_path(aircraft) else aircraft


def _check_reduced_model(aircraft: str) -> None:
    """The airframe's calibrated reduced-order model must be readable before a run starts."""
    from harness.dynamics.reduced import ModelError, ReducedOrderModel, model_path

    try:
        ReducedOrderModel.load(model_path(aircraft))
    except ModelError as error:
        fail(str(error))


def _randomisation(entries: list[str], backend: str) -> Optional[dict]:
    """--randomise KEY=LO,HI ... (or 'default') as the run's reduced.randomisation (None when not given)."""
    from pydantic import ValidationError

    from harness.train.config import RANDOMISATION_DEFAULT
    from harness.world.scenario import ReducedRandomisation

    if not entries:
        return None
    if backend != "reduced":
        fail("--randomise: draws the reduced-order model's parameters; it needs --backend reduced")
    ranges: dict = {}
    for entry in entries:
        if entry == "default":
            ranges.update(RANDOMISATION_DEFAULT)
            continue
        key, sep, value = entry.partition("=")
        try:
            low, high = (float(v) for v in value.split(","))
        except ValueError:
            fail(f"--randomise {entry!r}: expected KEY=LO,HI (e.g. ay_omega_scale=0.8,1.25) or 'default'")
        if not sep or key not in ReducedRandomisation.model_fields:
            known = ", ".join(ReducedRandomisation.model_fields)
            fail(f"--randomise {entry!r}: unknown key {key!r}; available: {known}")
        ranges[key] = [low, high]
    try:
        return ReducedRandomisation(**ranges).model_dump()
    except ValidationError as error:
        fail(f"--randomise: {error.errors()[0]['msg']}")


@app.command()
def train(
    out: Path = typer.Option(..., "--out", help="Run folder (checkpoints, logs, plots, exported policies)."),
    resume: bool = typer.Option(False, "--resume", help="Continue the run in --out from its last checkpoint."),
    seed: int = typer.Option(_RUN.seed, "--seed", min=0, max=MAX_SEED),
    minutes: float = typer.Option(_RUN.max_minutes, "--minutes", min=0.1,
                                  help="Wall-clock budget of the training: the warm start and the training loop, "
                                       "resumes included (the warm start's rounds run whole). The final "
                                       "evaluation (--final-eval-episodes per level for each exported policy) "
                                       "comes after it."),
    max_env_steps: Optional[int] = typer.Option(
        None, "--max-env-steps", min=1,
        help=f"Step budget (default {_RUN.max_env_steps:,}; on --resume: the run's, unless given): with a generous "
             "--minutes, a run is reproducible bitwise."),
    preset: str = typer.Option(_RUN.preset, "--preset"),
    n_envs: int = typer.Option(_RUN.n_envs, "--n-envs", min=1),
    updates_per_env_step: float = typer.Option(_RUN.updates_per_env_step, "--updates-per-env-step", min=0.0),
    imitation_episodes: int = typer.Option(_RUN.imitation_episodes, "--imitation-episodes", min=0,
                                           help="Scripted demonstrations per level for the warm start; 0: none."),
    target_imitation: bool = typer.Option(_RUN.target_imitation, "--target-imitation/--no-target-imitation",
                                          help="Warm-start the target's actor on the scripted evader too "
                                               "(--no-target-imitation: it starts untrained, as in the paper)."),
    reward_forms: Optional[str] = typer.Option(None, "--reward-forms",
                                     help="paper: section 3.3's reward forms; shaped: the project's earlier ones "
                                          "(the earlier policies'); default paper."),
    target_kinematics: Optional[str] = typer.Option(None, "--target-kinematics",
                                          help="paper: eq. 5's per-axis acceleration limit for the target; "
                                               "norm-clip: the vector's length (the earlier policies'); "
                                               "default paper."),
    promotion: Optional[str] = typer.Option(
        None, "--promotion", help="Curriculum promotion rule: paper (Algorithm 1: 300-episode window at 80 % "
                                  "success after 2 x window episodes in the level; default) or project "
                                  "(1000 episodes and 50 000 steps in the level)."),
    max_level_episodes: Optional[int] = typer.Option(
        None, "--max-level-episodes", min=0, metavar="EPISODES",
        help="Leave a level that is not mastered after this many episodes (a forced promotion, recorded; "
             "default 0: never, as in Algorithm 1)."),
    paper_step_threshold: Optional[bool] = typer.Option(
        None, "--paper-step-threshold/--no-paper-step-threshold",
        help="With --promotion paper: also require Algorithm 1's 2 x 10^6 env steps over the run, as "
             "printed (off by default: the paper's own run left level 0 within 415 000 steps)."),
    target_contact_cost: Optional[float] = typer.Option(
        None, "--target-contact-cost", min=0.0, metavar="COST",
        help=f"The target's penalty for a UAV within r_safe while training (default {_RUN.target_contact_cost:g}, "
             "a departure named in the card; 5 is the paper's single collision term, target_mu_c, cheaper than "
             "a held capture)."),
    freeze_target_after: Optional[int] = typer.Option(
        None, "--freeze-target-after", min=0, metavar="EPISODES",
        help="Stop training the target's actor once the run has this many episodes: the pursuers end with "
             "a best response to a fixed target (a departure named in the card; allowed with --resume)."),
    anchor_weight: float = typer.Option(_RUN.maddpg.anchor_weight, "--anchor-weight", min=0.0,
                                        help="Pursuers' pull towards the scripted teacher's actions on replayed "
                                             "states (0: plain MADDPG actor loss)."),
    target_anchor_weight: float = typer.Option(_RUN.maddpg.target_anchor_weight, "--target-anchor-weight", min=0.0,
                                               help="The same pull for the target (0: its own reward alone)."),
    noise_start: float = typer.Option(_RUN.maddpg.noise_start, "--noise-start", min=0.0,
                                     help="Exploration noise at the start, decayed to noise_end."),
    shared_actor: bool = typer.Option(_RUN.maddpg.shared_pursuer_actor, "--shared-actor/--independent-actors"),
    actor_hidden: Optional[str] = typer.Option(
        None, "--actor-hidden", metavar="SIZES",
        help="Actor hidden layer sizes, comma-separated (default "
             f"{','.join(map(str, _RUN.maddpg.actor_hidden or _RUN.maddpg.hidden))}; Table 2: 128,128; the critics "
             "keep 128,128)."),
    target_actor_hidden: Optional[str] = typer.Option(
        None, "--target-actor-hidden", metavar="SIZES",
        help="The target's actor hidden layers when narrower than --actor-hidden (default "
             f"{','.join(map(str, _RUN.maddpg.target_actor_hidden or ()))} with the default --actor-hidden, Table "
             "2's; with another --actor-hidden: the same as the pursuers')."),
    actor_features: Optional[str] = typer.Option(
        None, "--actor-features", metavar="NAME",
        help="Fixed input features appended to the pursuers' observation (a departure from the paper's "
             f"actor, named in the card): teammates-heading-frame (default {_RUN.maddpg.actor_features}) or "
             "none."),
    teacher: list[str] = typer.Option([], "--teacher", metavar="KEY=VALUE",
                                      help="A scripted teacher setting (repeatable), e.g. chase_speed=29; the "
                                           "keys are ScriptedPursuers' tunables, 'none' switches an optional one off."),
    eval_every: Optional[int] = typer.Option(
        None, "--eval-every", min=0, metavar="EPISODES",
        help="Greedy evaluation on every level each EPISODES training episodes (default "
             f"{_RUN.eval_every_episodes}; 0: none); "
             "the best in the last level becomes maddpg-cl. Training itself is unchanged (allowed with --resume)."),
    last_level_eval_every: Optional[int] = typer.Option(
        None, "--last-level-eval-every", min=0, metavar="EPISODES",
        help="The evaluation interval once in the last level, where maddpg-cl is chosen (default: --eval-every; "
             "allowed with --resume)."),
    eval_episodes: Optional[int] = typer.Option(
        None, "--eval-episodes", min=1, metavar="N",
        help=f"Episodes per level in each periodic evaluation (default {_RUN.eval_episodes}; allowed with --resume)."),
    final_eval_episodes: int = typer.Option(_RUN.final_eval_episodes, "--final-eval-episodes", min=0),
    backend: Optional[str] = typer.Option(
        None, "--backend", help="The dynamics the UAVs train on: pointmass (the paper's) or reduced (the "
                                "reduced-order model calibrated on JSBSim for --aircraft). [default: pointmass]"),
    aircraft: Optional[str] = typer.Option(
        None, "--aircraft", metavar="NAME|PATH",
        help="The airframe of --backend reduced and of JSBSim evaluations: a shipped name or a prepared folder "
             "(harness aircraft prepare). [default: aerosonde-uav]"),
    randomise: list[str] = typer.Option(
        [], "--randomise", metavar="KEY=LO,HI|default",
        help="Draw the reduced-order model's parameters per episode (repeatable): ay_omega_scale, ay_zeta_scale, "
             "ay_delay_add_s, speed_omega_scale, speed_zeta_scale; 'default' for the ranges docs/transfer.md "
             "justifies. Off unless given."),
    observation: Optional[str] = typer.Option(
        None, "--observation", help="What the UAVs observe: paper, or paper+actuator (their last command and the "
                                    "path's achieved acceleration too). [default: paper]"),
    eval_backend: Optional[str] = typer.Option(
        None, "--eval-backend", help="Backend of the evaluations during and after training: pointmass, reduced "
                                     "or jsbsim (on the workers). [default: --backend]"),
    export: Optional[Path] = typer.Option(None, "--export", help="Copy the final policies here (e.g. policies/)."),
    name: str = typer.Option("maddpg-cl", "--name",
                             help="The exported final policy's name (its level snapshots NAME-levelL; for "
                                  "maddpg-cl they stay levelL). May change on --resume."),
    workers: Optional[int] = typer.Option(None, "--workers",
                                          help="Processes for the evaluations' episodes (default: the cores; "
                                               "evaluations smaller than a shard stay in one; figures do not "
                                               "depend on it)."),
) -> None:
    """Train MADDPG with the curriculum; checkpoints every few minutes, --resume after an interrupt."""
    import shlex

    from harness.train.curriculum import curriculum_config
    from harness.train.trainer import Trainer, finish_run

    if preset not in ("paper-data", "paper-table"):
        fail(f"--preset: unknown preset {preset!r}")
    check_workers(workers)
    from typing import get_args

    from harness.world.scenario import RewardForms, TargetKinematics

    if promotion not in (None, "project", "paper"):
        fail(f"--promotion: unknown rule {promotion!r}; available: project, paper")
    if reward_forms not in (None, *get_args(RewardForms)):
        fail(f"--reward-forms: unknown forms {reward_forms!r}; available: {', '.join(get_args(RewardForms))}")
    if target_kinematics not in (None, *get_args(TargetKinematics)):
        fail(f"--target-kinematics: unknown kinematics {target_kinematics!r}; available: "
             f"{', '.join(get_args(TargetKinematics))}")
    recipe = _RUN.maddpg
    if actor_hidden is None:  # the recipe's actors: its widths and its target's
        actor_hidden = ",".join(map(str, recipe.actor_hidden or recipe.hidden))
        if target_actor_hidden is None and recipe.target_actor_hidden is not None:
            default_target = ",".join(map(str, recipe.target_actor_hidden))
        else:
            default_target = None
    else:
        default_target = None
    actor_layers = _layer_sizes(actor_hidden)
    if not actor_layers or min(actor_layers) < 1:
        fail(f"--actor-hidden: expected positive layer sizes separated by commas, got {actor_hidden!r}")
    actor_sizes = None if actor_layers == MADDPGConfig.hidden else actor_layers  # None: same as the critics'
    target_sizes = None
    if target_actor_hidden is not None or default_target is not None:
        target_sizes = _layer_sizes(target_actor_hidden or default_target)
        try:
            check_target_actor_hidden(target_sizes, actor_layers)
        except ValueError as error:
            fail(f"--target-actor-hidden {target_actor_hidden!r} (with --actor-hidden {actor_hidden}): {error}")
        if target_sizes == actor_layers:
            target_sizes = None  # the same layers: the default arithmetic
    teacher_settings = parse_teacher_settings(teacher, base=_RUN.teacher)
    from harness.policies.features import feature_count

    features = _RUN.maddpg.actor_features if actor_features is None else (
        None if actor_features.lower() == "none" else actor_features)
    try:
        feature_count(features)
    except ValueError as error:
        fail(f"--actor-features: {error}")
    command = "harness " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    resumes: list[str] = []
    import re

    from harness.dynamics import BACKENDS
    from harness.world.observation import OBSERVATIONS

    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", name):
        fail(f"--name: {name!r}: a folder name (letters, digits, '.', '_', '-')")
    if backend not in (None, "pointmass", "reduced"):
        fail(f"--backend: {backend!r}: train on pointmass or reduced (JSBSim trains too slowly; evaluate on it "
             "with --eval-backend jsbsim)")
    if eval_backend not in (None, *BACKENDS):
        fail(f"--eval-backend: unknown backend {eval_backend!r}; available: {', '.join(BACKENDS)}")
    if observation not in (None, *OBSERVATIONS):
        fail(f"--observation: unknown layout {observation!r}; available: {', '.join(OBSERVATIONS)}")
    if resume:
        if backend is not None or aircraft is not None or randomise or observation is not None:
            fail("--backend/--aircraft/--randomise/--observation: a resumed run keeps the world recorded in its "
                 "config.json")
        if teacher:
            fail("--teacher: a resumed run keeps the teacher recorded in its config.json")
        if not target_imitation:
            fail("--no-target-imitation: a resumed run keeps the warm start recorded in its config.json")
        if actor_features is not None:
            fail("--actor-features: a resumed run keeps the actors recorded in its config.json")
        if target_actor_hidden is not None:
            fail("--target-actor-hidden: a resumed run keeps the actors recorded in its config.json")
        if target_contact_cost is not None:
            fail("--target-contact-cost: a resumed run keeps the rewards recorded in its config.json")
        if reward_forms is not None or target_kinematics is not None or promotion is not None:
            fail("--reward-forms/--target-kinematics/--promotion: a resumed run keeps the rules recorded in its "
                 "config.json")
        if max_level_episodes is not None or paper_step_threshold is not None:
            fail("--max-level-episodes/--paper-step-threshold: a resumed run keeps the curriculum recorded in its "
                 "config.json")
        config_path = out / "config.json"
        if not config_path.is_file():
            fail(f"{out}: no run to resume (config.json missing)")
        try:
            saved = json.loads(config_path.read_text())
            config = TrainConfig.from_dict(saved["config"])
            resumes = [*saved.get("resumes", []), command]
            command = saved["command"]
        except KeyError as error:
            fail(f"{config_path}: cannot resume: field {error} missing")
        except (ValueError, TypeError) as error:  # JSONDecodeError is a ValueError
            fail(f"{config_path}: cannot resume: {error}")
        config.max_minutes = minutes
        if max_env_steps is not None:
            config.max_env_steps = max_env_steps
        if freeze_target_after is not None:
            config.target_frozen_after_episodes = freeze_target_after
    else:
        from harness.atomic import current_folder

        if current_folder(out / "checkpoint") is not None:
            fail(f"{out}: holds a run already; pass --resume or choose another --out")
        config = TrainConfig(preset=preset, seed=seed, n_envs=n_envs, max_minutes=minutes,
                             max_env_steps=_RUN.max_env_steps if max_env_steps is None else max_env_steps,
                             updates_per_env_step=updates_per_env_step, imitation_episodes=imitation_episodes,
                             target_imitation=target_imitation,
                             target_contact_cost=_RUN.target_contact_cost if target_contact_cost is None
                             else target_contact_cost,
                             reward_forms=reward_forms or "paper", target_kinematics=target_kinematics or "paper",
                             target_frozen_after_episodes=freeze_target_after,
                             final_eval_episodes=final_eval_episodes, teacher=teacher_settings,
                             maddpg=MADDPGConfig(noise_start=noise_start, anchor_weight=anchor_weight,
                                                 target_anchor_weight=target_anchor_weight,
                                                 shared_pursuer_actor=shared_actor,
                                                 actor_hidden=actor_sizes, target_actor_hidden=target_sizes,
                                                 actor_features=features))
        config.curriculum = curriculum_config(promotion or "paper", max_level_episodes or 0,
                                              config.maddpg.buffer_size, bool(paper_step_threshold))
        config.backend = backend or "pointmass"
        config.observation = observation or "paper"
        config.aircraft = _train_aircraft(aircraft)
        config.randomisation = _randomisation(randomise, config.backend)
        if config.backend == "reduced":
            _check_reduced_model(config.aircraft)
    if eval_backend is not None:
        config.eval_backend = eval_backend
    if config.evaluation_backend == "reduced":
        _check_reduced_model(config.aircraft)
    # Periodic evaluations fly fresh seeds on exported copies of the actors and draw nothing from the
    # training RNGs, so their schedule changes which snapshot is kept, never the training itself.
    if eval_every is not None:
        config.eval_every_episodes = eval_every
    if last_level_eval_every is not None:
        config.last_level_eval_every_episodes = last_level_eval_every
    if eval_episodes is not None:
        config.eval_episodes = eval_episodes
    try:
        from harness.rollout.parallel import default_workers

        trainer = Trainer(config, out, command=command, resume=resume, log=lambda m: tqdm_write(m),
                          resumes=resumes, workers=default_workers() if workers is None else workers)
    except (FileExistsError, FileNotFoundError) as error:
        fail(str(error))
    from tqdm import tqdm

    with tqdm(total=int(config.max_minutes * 60), desc="training", unit="s", file=sys.stderr,
              dynamic_ncols=True, initial=int(trainer.wall_before), mininterval=2.0) as bar:
        def progress(status: dict) -> None:
            seconds = min(int(status["wall_s"]), bar.total)
            if seconds > bar.n:
                bar.set_postfix(level=status["level"], episodes=status["episodes"],
                                success=f"{status['success_rate'] * 100:.0f}%", refresh=False)
                bar.update(seconds - bar.n)  # tqdm redraws at most every mininterval

        try:
            trainer.run(progress)
        except KeyboardInterrupt:
            trainer.save_checkpoint()
            typer.echo(f"interrupted; checkpoint saved. Continue with: harness train --out {out} --resume", err=True)
            raise typer.Exit(130) from None
    finish_run(trainer, export=export, log=tqdm_write, name=name)
