"""The training loop: vectorised point-mass world, MADDPG updates, curriculum, checkpoints, logs.

A run lives in one folder:

    config.json            the run's configuration (checked on --resume)
    checkpoint/            learner.safetensors, buffer_*.npy, world.npz, state.json (written atomically)
    episodes.csv           one row per finished training episode
    evaluations.csv        periodic greedy evaluations (all levels)
    training.png           reward and success per level over training (the paper's Figure 9)
    policies/<name>/       exported policies: level snapshots and the final one

Kill it at any moment: ``--resume`` continues from the last checkpoint (losing at most one
checkpoint interval), bitwise as if it had not stopped.
"""

from __future__ import annotations

import csv
import json
import os
import platform
import shutil
import sys
import time
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np
import torch

from harness.analysis.metrics import PAPER_SUCCESS, SUCCESS_KS
from harness.atomic import current_folder, staged_folder, write_json, write_text
from harness.policies.actors import ScriptedEvader, ScriptedPursuers
from harness.train.config import TrainConfig
from harness.train.curriculum import Curriculum
from harness.train.maddpg import MADDPG, N_AGENTS, ReplayBuffer
from harness.world.rules import CAUSES, VecWorld, target_observation_layout, uav_observation_layout
from harness.world.scenario import Scenario, resolve_params

TRAIN_SEED_BASE = 100_000_000  # training episodes use seeds >= this; evaluation seeds below it are fresh
EVAL_SEED_BASE = 50_000_000  # periodic evaluations during training (never used by training episodes)


EPISODE_FIELDS = ["episode", "level", "env_steps", "updates", "wall_s", "steps", "reward_pursuers",
                  "reward_target", "success", "cause", "noise"]
EVAL_FIELDS = ["episode", "level", "env_steps", "wall_s"] + [f"L{lv}_success@{k}" for lv in range(4) for k in (1, 10)]


def level_scenario(config: TrainConfig, level: int, randomise: bool = False) -> Scenario:
    """The scenario a run trains and evaluates on at ``level``: the preset's, under the run's rules,
    its observation layout and airframe; ``randomise``: with the run's reduced-order randomisation
    (training episodes; evaluations fly the calibrated model).

    The terminal reward's discount is the learner's (``MADDPGConfig.gamma``): R_final discounts the
    steps left to the horizon with the critics' gamma, one value for both.
    """
    rewards: dict = {"forms": config.reward_forms, "gamma": config.maddpg.gamma}
    if config.target_contact_cost is not None:
        rewards["target_mu_contact"] = config.target_contact_cost
    params: dict = {"rewards": rewards, "target_kinematics": config.target_kinematics}
    if config.observation != "paper":
        params["observation"] = config.observation
    reduced = {"randomisation": config.randomisation} if randomise and config.randomisation else {}
    return Scenario(preset=config.preset, level=level, capture_steps=config.capture_steps, params=params,
                    jsbsim={"aircraft": config.aircraft}, reduced=reduced)


def machine_description() -> str:
    """CPU model and core count, for policy cards."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, {platform.system()}, torch {torch.__version__}"


class Teacher:
    """The scripted baselines as a labeller: their actions (N, 4, 2) at the given states.

    Used for the imitation warm start and, stored beside every transition, for the anchor term of
    the actor loss. The pursuers' law reads observations only; the evader also reads the world.
    """

    def __init__(self, params, settings: Optional[dict] = None) -> None:
        self.pursuers, self.evader = ScriptedPursuers(params, **(settings or {})), ScriptedEvader(params)

    def __call__(self, obs_uav: np.ndarray, obs_target: np.ndarray, world: VecWorld) -> np.ndarray:
        return np.concatenate((np.clip(self.pursuers.act(obs_uav, world), -1.0, 1.0),
                               np.clip(self.evader.act(obs_target, world), -1.0, 1.0)[:, None]),
                              axis=1).astype(np.float32)


class Trainer:
    """One training run. ``run()`` trains until the time or step budget is spent."""

    def __init__(self, config: TrainConfig, run_dir: Path, command: str = "", resume: bool = False,
                 log: Callable[[str], None] = lambda s: print(s, file=sys.stderr),
                 resumes: Sequence[str] = (), workers: int = 1):
        self.config, self.run_dir, self.command, self.log = config, Path(run_dir), command, log
        self.workers = workers  # processes for the evaluations' episodes: not in the config (no effect on results)
        self.resumes = list(resumes)  # the commands that continued the run, in order (config.json, cards)
        torch.set_num_threads(config.threads)
        self.params = resolve_params(level_scenario(config, 0))
        self.uav_obs = sum(s for _, s in uav_observation_layout(self.params))
        self.target_obs = sum(s for _, s in target_observation_layout(self.params))
        self.learner = MADDPG((self.uav_obs, self.target_obs), config.maddpg, seed=config.seed,
                              arena=(self.params.arena_width, self.params.arena_height))
        self.rng = np.random.default_rng([config.seed, 1])
        self.buffer = ReplayBuffer(config.maddpg.buffer_size, self.learner.obs_pad,
                                   generator=np.random.default_rng([config.seed, 2]))
        self.curriculum = Curriculum(config.curriculum)
        self.env_steps = self.episodes = 0
        self.update_credit = 0.0
        self.wall_before = 0.0  # training seconds of earlier sessions of this run
        self._session_start = time.perf_counter()
        self.best: dict[str, float] = {}  # policy name -> best evaluation score
        self.warm_started = False
        self.world = self._make_world()
        self.returns = np.zeros((config.n_envs, N_AGENTS))
        self.obs = None
        if resume:
            self._load_checkpoint()
            # A resume may change the budget or end with a frozen target: config.json says what runs now.
            write_json(self.run_dir / "config.json",
                         {"config": config.to_dict(), "command": command, "resumes": self.resumes})
        else:
            if current_folder(self.run_dir / "checkpoint") is not None:
                raise FileExistsError(f"{self.run_dir}: holds a run already; pass --resume or another --out")
            self.run_dir.mkdir(parents=True, exist_ok=True)
            write_json(self.run_dir / "config.json",
                         {"config": config.to_dict(), "command": command, "resumes": self.resumes})
            for name, header in (("episodes.csv", EPISODE_FIELDS), ("evaluations.csv", EVAL_FIELDS)):
                with open(self.run_dir / name, "w", newline="") as handle:
                    csv.writer(handle).writerow(header)
            obs_uav, obs_target = self.world.reset()
            self.obs = self._pad(obs_uav, obs_target)

    # ---- helpers --------------------------------------------------------------------------------

    def _make_world(self) -> VecWorld:
        level = self.curriculum.level
        seed = TRAIN_SEED_BASE * (self.config.seed + 1) + 1_000_000 * level
        scenario = level_scenario(self.config, level, randomise=True)
        self.teacher = Teacher(resolve_params(scenario), self.config.teacher)
        return VecWorld(scenario, self.config.n_envs, backend=self.config.backend, seed=seed)

    def _pad(self, obs_uav: np.ndarray, obs_target: np.ndarray) -> np.ndarray:
        out = np.zeros((len(obs_uav), N_AGENTS, self.learner.obs_pad), np.float32)
        out[:, :3] = obs_uav
        out[:, 3, : obs_target.shape[1]] = obs_target
        return out

    @property
    def wall_s(self) -> float:
        return self.wall_before + (time.perf_counter() - self._session_start)

    # ---- warm start -----------------------------------------------------------------------------

    def warm_start(self) -> None:
        """Imitate the scripted baselines (DAgger), prefill the buffer with their flights, warm the critics.

        Round 0 flies the scripted policies and clones them; each later round flies the cloned actors
        and labels the states they reach with the scripted actions (DAgger, Ross et al. 2011), so the
        clone learns to recover from its own mistakes. Only round 0's transitions enter the replay
        buffer (they are the scripted flights, with their rewards).
        """
        cfg = self.config
        if cfg.imitation_episodes <= 0 or self.warm_started:
            self.warm_started = True
            return
        gen = torch.Generator().manual_seed(cfg.seed)
        obs_all, act_all = [], []
        for round_index in range(cfg.imitation_rounds):
            for level in cfg.curriculum.levels:
                obs, act = self._demonstrations(level, round_index, to_buffer=round_index == 0)
                obs_all.append(obs)
                act_all.append(act)
            obs_t = torch.as_tensor(np.concatenate(obs_all))
            act_t = torch.as_tensor(np.concatenate(act_all))
            loss = self.learner.behaviour_clone(obs_t, act_t, cfg.imitation_epochs, 1024, gen,
                                                clone_target=cfg.target_imitation)
            self.log(f"imitation round {round_index}: {len(obs_t)} labelled states, loss {loss:.4f}")
        for _ in range(cfg.critic_warmup_updates):
            self.learner.update(self.buffer.sample(cfg.maddpg.batch_size), train_actor=False)
        self.warm_started = True

    def _demonstrations(self, level: int, round_index: int, to_buffer: bool) -> tuple[np.ndarray, np.ndarray]:
        """Fly ``imitation_episodes`` at ``level``: the scripted policies in round 0, the clone after;
        return the states reached and the scripted actions there."""
        cfg = self.config
        scenario = level_scenario(cfg, level, randomise=True)
        params = resolve_params(scenario)
        seed = TRAIN_SEED_BASE * (cfg.seed + 1) + 900_000_000 + 10_000_000 * round_index + 1_000_000 * level
        world = VecWorld(scenario, min(256, cfg.imitation_episodes), backend=cfg.backend, seed=seed)
        teacher = Teacher(params, cfg.teacher)
        obs_uav, obs_target = world.reset()
        started, finished = world.n_envs, 0
        states, labels = [], []
        while finished < cfg.imitation_episodes:
            expert = teacher(obs_uav, obs_target, world)
            obs = self._pad(obs_uav, obs_target)
            flown = expert if round_index == 0 else np.clip(self.learner.act(obs), -1.0, 1.0)
            if not cfg.target_imitation:
                flown[:, 3] = expert[:, 3]  # the uncloned target actor would fly at random
            step = world.step(flown[:, :3], flown[:, 3])
            live = step.active
            if to_buffer:
                rewards = np.concatenate((step.reward_uav, step.reward_target[:, None]), axis=1)
                self.buffer.add(obs[live], flown[live], rewards[live],
                                self._pad(step.obs_uav, step.obs_target)[live],
                                step.terminated[live].astype(np.float32), expert[live])
            states.append(obs[live])
            labels.append(expert[live].astype(np.float32))
            obs_uav, obs_target = step.obs_uav, step.obs_target
            finished += int(step.done.sum())
            restart = np.flatnonzero(step.done)[: max(cfg.imitation_episodes - started, 0)]
            if len(restart):
                obs_uav, obs_target = world.restart(restart, obs_uav, obs_target)
                started += len(restart)
        return np.concatenate(states), np.concatenate(labels)

    # ---- main loop ------------------------------------------------------------------------------

    def run(self, progress: Optional[Callable[[dict], None]] = None) -> None:
        cfg = self.config
        self._session_start = time.perf_counter()
        if not self.warm_started:
            self.warm_start()
            self.save_checkpoint()
        last_checkpoint = time.perf_counter()
        episodes_file = open(self.run_dir / "episodes.csv", "a", newline="")
        writer = csv.writer(episodes_file)
        try:
            while self.env_steps < cfg.max_env_steps and self.wall_s < cfg.max_minutes * 60:
                self._iteration(writer)
                if progress is not None:
                    progress(self.status())
                if time.perf_counter() - last_checkpoint >= cfg.checkpoint_minutes * 60:
                    episodes_file.flush()
                    self.save_checkpoint()
                    last_checkpoint = time.perf_counter()
        finally:
            episodes_file.close()
        self.save_checkpoint()

    def status(self) -> dict:
        return {"level": self.curriculum.level, "episodes": self.episodes, "env_steps": self.env_steps,
                "updates": self.learner.updates, "success_rate": self.curriculum.success_rate,
                "wall_s": self.wall_s}

    def _iteration(self, writer) -> None:
        cfg = self.config
        world = self.world
        noise = cfg.noise(self.env_steps)
        actions = self.learner.act(self.obs)
        actions = np.clip(actions + noise * self.rng.standard_normal(actions.shape).astype(np.float32), -1.0, 1.0)
        expert = self.teacher(self.obs[:, :3, :self.uav_obs], self.obs[:, 3, :self.target_obs], world)
        step = world.step(actions[:, :3], actions[:, 3])
        rewards = np.concatenate((step.reward_uav, step.reward_target[:, None]), axis=1).astype(np.float32)
        next_obs = self._pad(step.obs_uav, step.obs_target)
        self.buffer.add(self.obs, actions, rewards, next_obs, step.terminated.astype(np.float32), expert)
        self.returns += rewards
        self.env_steps += world.n_envs
        self.obs = next_obs
        done = np.flatnonzero(step.done)
        successes = []
        for env in done:
            self.episodes += 1
            success = bool(world.success[env])
            successes.append(success)
            writer.writerow([self.episodes, self.curriculum.level, self.env_steps, self.learner.updates,
                             f"{self.wall_s:.1f}", int(world.steps[env]), f"{self.returns[env, :3].mean():.3f}",
                             f"{self.returns[env, 3]:.3f}", int(success), CAUSES[int(world.cause[env])],
                             f"{noise:.4f}"])
        promoted = self.curriculum.record(successes, world.n_envs)
        if len(done):
            mask = np.zeros(world.n_envs, bool)
            mask[done] = True
            new_uav, new_target = world.reset_envs(mask)
            self.obs[mask] = self._pad(new_uav, new_target)
            self.returns[mask] = 0.0
        if self.env_steps >= cfg.warmup_env_steps:
            self.update_credit += cfg.updates_per_env_step * world.n_envs
            target_moves = world.params.target_speed_max > 0 and world.params.target_accel_max > 0
            frozen = cfg.target_frozen_after_episodes is not None and self.episodes >= cfg.target_frozen_after_episodes
            train_target = target_moves and not frozen
            while self.update_credit >= 1.0:
                self.learner.update(self.buffer.sample(cfg.maddpg.batch_size), train_target_actor=train_target)
                self.update_credit -= 1.0
        if promoted:
            finished_level = self.curriculum.history[-1][0]
            how = "forced by max_episodes" if self.curriculum.history[-1][3] else "mastered"
            self.log(f"promoted out of level {finished_level} after {self.curriculum.history[-1][1]} episodes ({how})")
            self.export(self.run_dir / "policies" / f"level{finished_level}")
            self.world = self._make_world()
            obs_uav, obs_target = self.world.reset()
            self.obs = self._pad(obs_uav, obs_target)
            self.returns[:] = 0.0
        every = cfg.eval_every_episodes
        if self.curriculum.final and cfg.last_level_eval_every_episodes is not None:
            every = cfg.last_level_eval_every_episodes
        if every > 0 and len(done) and self.episodes // every != (self.episodes - len(done)) // every:
            self.periodic_evaluation()

    # ---- evaluation and export ------------------------------------------------------------------

    def evaluate_levels(self, episodes: int, seed: int) -> dict[int, dict]:
        """Greedy evaluation of the current actors on every level (learned target), seeds from ``seed``."""
        tmp = self.run_dir / "policies" / ".eval"
        self.export(tmp, evaluation=None)
        summaries, _ = fly_levels(tmp, self.config, episodes, {level: seed for level in self.config.curriculum.levels},
                                  self.workers)
        shutil.rmtree(tmp, ignore_errors=True)
        return summaries

    def periodic_evaluation(self) -> None:
        cfg = self.config
        summary = self.evaluate_levels(cfg.eval_episodes, EVAL_SEED_BASE)
        row = [self.episodes, self.curriculum.level, self.env_steps, f"{self.wall_s:.1f}"]
        for level in range(4):
            for k in (1, 10):
                row.append(f"{summary[level][f'success@{k}']['rate']:.4f}" if level in summary else "")
        with open(self.run_dir / "evaluations.csv", "a", newline="") as handle:
            csv.writer(handle).writerow(row)
        level = self.curriculum.level
        rates = {lv: summary[lv]["success@10"]["rate"] for lv in summary}
        self.log(f"eval at episode {self.episodes} (level {level}): "
                 + " ".join(f"L{lv} {r * 100:.1f}%" for lv, r in rates.items()))
        # Keep the best greedy actors: per level while in it, and overall (mean over levels) in the last.
        candidates = {f"level{level}": rates[level]}
        if self.curriculum.final:
            candidates["maddpg-cl"] = float(np.mean(list(rates.values())))
        for name, score in candidates.items():
            if score > self.best.get(name, -1.0):
                self.best[name] = score
                self.export(self.run_dir / "policies" / name,
                            evaluation={f"level{lv}": summary[lv] for lv in summary})

    def export(self, folder: Path, evaluation: Optional[dict] = None) -> None:
        """Write the current actors as a policy folder (card.yaml + actors.safetensors)."""
        from harness.policies.export import write_policy

        history = [{"level": lv, "episodes": ep, "env_steps": st, "forced": bool(forced)}
                   for lv, ep, st, forced in self.curriculum.history]
        history.append({"level": self.curriculum.level, "episodes": self.curriculum.episodes_in_level,
                        "env_steps": self.curriculum.steps_in_level, "current": True})
        training = {"command": self.command, "resumes": self.resumes, "seed": self.config.seed,
                    "wall_time_s": round(self.wall_s, 1), "machine": machine_description(),
                    "threads": self.config.threads,
                    "episodes": self.episodes, "env_steps": self.env_steps, "updates": self.learner.updates,
                    "episodes_per_level": history, "config": self.config.to_dict()}
        nets = self.learner.actor_nets()
        spec = self.learner.feature_spec()
        features = {net: spec for net in nets if net != "target"} if spec is not None else None
        write_policy(folder, nets, self.params, name=folder.name, training=training,
                     evaluation=evaluation, preset=self.config.preset, features=features)

    # ---- checkpoints ----------------------------------------------------------------------------

    def save_checkpoint(self) -> None:
        from safetensors.torch import save_file

        with staged_folder(self.run_dir / "checkpoint") as tmp:
            self._write_checkpoint(tmp, save_file)
        self._truncate_logs(self.episodes)

    def _write_checkpoint(self, tmp: Path, save_file) -> None:
        save_file(self.learner.tensors(), str(tmp / "learner.safetensors"))
        for name, value in self.buffer.arrays().items():
            np.save(tmp / f"buffer_{name}.npy", value)
        w = self.world
        np.savez(tmp / "world.npz", uav_pos=w.uav_pos, uav_vel=w.uav_vel, target_pos=w.target_pos,
                 target_vel=w.target_vel, obstacles=w.obstacles, steps=w.steps, capture_run=w.capture_run,
                 best_run=w.best_run, success=w.success, done=w.done, cause=w.cause, episode_id=w.episode_id,
                 prev_distance=w.prev_distance, next_episode=np.array(w.next_episode), obs=self.obs,
                 returns=self.returns, last_command=w.last_command, achieved=w.achieved,
                 command_queue=w._command_queue,
                 # a backend with a state of its own (the reduced-order model's lags and draws)
                 **{f"backend_{k}": v for k, v in getattr(w.backend, "state_arrays", dict)().items()})
        state = {"env_steps": self.env_steps, "episodes": self.episodes, "updates": self.learner.updates,
                 "update_credit": self.update_credit, "wall_s": self.wall_s, "best": self.best,
                 "warm_started": self.warm_started, "buffer_cursor": self.buffer.cursor,
                 "curriculum": self.curriculum.state(), "rng": self.rng.bit_generator.state,
                 "buffer_rng": self.buffer.generator.bit_generator.state}
        write_json(tmp / "state.json", state)

    def _truncate_logs(self, episodes: int) -> None:
        """On resume, drop log rows written after the checkpoint (they will be produced again)."""
        for name, column in (("episodes.csv", 0), ("evaluations.csv", 0)):
            path = self.run_dir / name
            if not path.exists():
                continue
            with open(path, newline="") as handle:
                rows = list(csv.reader(handle))
            kept = [rows[0]] + [r for r in rows[1:] if r and int(r[column]) <= episodes]
            if len(kept) != len(rows):
                with open(path, "w", newline="") as handle:
                    csv.writer(handle).writerows(kept)

    def _load_checkpoint(self) -> None:
        from safetensors.torch import load_file

        ckpt = current_folder(self.run_dir / "checkpoint")  # checkpoint.old after a crash mid-swap
        if ckpt is None or not (ckpt / "state.json").is_file():
            raise FileNotFoundError(f"{self.run_dir}: no checkpoint to resume from")
        state = json.loads((ckpt / "state.json").read_text())
        self.learner.load_tensors(load_file(str(ckpt / "learner.safetensors")))
        self.learner.updates = state["updates"]
        arrays = {name: np.load(ckpt / f"buffer_{name}.npy", allow_pickle=False) for name in ReplayBuffer.FIELDS}
        self.buffer.load_arrays(arrays, state["buffer_cursor"])
        self.curriculum.load_state(state["curriculum"])
        self.env_steps, self.episodes = state["env_steps"], state["episodes"]
        self.update_credit, self.wall_before = state["update_credit"], state["wall_s"]
        self.best, self.warm_started = state["best"], state["warm_started"]
        self.rng.bit_generator.state = state["rng"]
        self.buffer.generator.bit_generator.state = state["buffer_rng"]
        self.world = self._make_world()
        with np.load(ckpt / "world.npz", allow_pickle=False) as data:
            w = self.world
            for name in ("uav_pos", "uav_vel", "target_pos", "target_vel", "obstacles", "steps", "capture_run",
                         "best_run", "success", "done", "cause", "episode_id", "prev_distance"):
                setattr(w, name, data[name].copy())
            w.next_episode = int(data["next_episode"])
            self.obs, self.returns = data["obs"].copy(), data["returns"].copy()
            if "last_command" in data:  # absent from checkpoints written before the actuator observation
                w.last_command, w.achieved = data["last_command"].copy(), data["achieved"].copy()
                w._command_queue = data["command_queue"].copy()
            backend = {k[len("backend_"):]: data[k] for k in data.files if k.startswith("backend_")}
            if backend:
                w.backend.load_state_arrays(backend)
        self._truncate_logs(self.episodes)


FINAL_EVAL_SEED = 0  # evaluation seeds 0 .. 4 * 10^6: never used by training (>= 10^8) or periodic evals


def fly_levels(folder: Path, config: TrainConfig, episodes: int, seeds: dict[int, int], workers: int = 1,
               ) -> tuple[dict[int, dict], float]:
    """The policy folder flown on each level of ``seeds`` (level -> base seed) under the run's rules,
    learned target, on the run's evaluation backend: ({level: summary}, wall seconds). The levels' episodes share
    ``workers`` processes (the figures do not depend on it); an evaluation must be whole, so episodes
    that failed twice are an error."""
    from harness.analysis.metrics import summarise
    from harness.rollout.runs import RunRequest, RunSpec, fly_runs

    start = time.perf_counter()
    backend = config.evaluation_backend
    outcomes = fly_runs([RunRequest(RunSpec(level_scenario(config, level), str(folder), backend, seed), episodes)
                         for level, seed in seeds.items()], workers=workers)
    wall = time.perf_counter() - start
    summaries = {}
    for level, outcome in zip(seeds, outcomes):
        if outcome.errors:
            raise RuntimeError(f"evaluation of level {level}: {len(outcome.errors[0]['episodes'])} episodes failed "
                               f"twice ({outcome.errors[0]['error']})")
        summaries[level] = summarise(outcome.results, 1.0)
    return summaries, wall


def evaluate_policy_folder(folder: Path, config: TrainConfig, episodes: int, seed: int = FINAL_EVAL_SEED,
                           workers: int = 1) -> dict:
    """success@1/5/10 on every level (learned target), beside the paper's figures; level L from seed
    ``seed + 10^6 L``, the levels' episodes on ``workers`` processes (the figures do not depend on it)."""
    out = {"episodes_per_level": episodes, "seed": seed, "backend": config.evaluation_backend,
           "target_kinematics": config.target_kinematics, "levels": {}}
    seeds = {level: seed + 1_000_000 * level for level in config.curriculum.levels}
    summaries, _ = fly_levels(folder, config, episodes, seeds, workers)
    for level, summary in summaries.items():
        out["levels"][f"level{level}"] = {
            "seed": seeds[level],
            **{f"success@{k}": {key: round(float(v), 4) for key, v in summary[f"success@{k}"].items()}
               for k in SUCCESS_KS},
            "paper": {f"success@{k}": PAPER_SUCCESS[level][i] for i, k in enumerate(SUCCESS_KS)},
            "failure_causes": summary["failure_causes"],
        }
    return out


def export_name(folder: str, name: str = "maddpg-cl") -> str:
    """What a run's policy folder is called when exported under the run's policy ``name``: the final
    policy ``name`` itself, a level snapshot ``NAME-levelL`` (``levelL`` for the default maddpg-cl,
    the shipped point-mass policy's snapshots)."""
    if name == "maddpg-cl":
        return folder
    return name if folder == "maddpg-cl" else f"{name}-{folder}"


def finish_run(trainer: Trainer, export: Optional[Path] = None, log: Callable[[str], None] = print,
               name: str = "maddpg-cl") -> None:
    """Plot, make sure a final policy exists, evaluate every exported policy on fresh seeds, copy out
    (named by :func:`export_name` under ``name``)."""
    import yaml

    from harness.train.plots import plot_training

    run_dir, config = trainer.run_dir, trainer.config
    log(f"wrote {plot_training(run_dir)}")
    policies = run_dir / "policies"
    if "maddpg-cl" not in trainer.best:
        # Never evaluated in the last level: ship the current actors, the card says how far they got
        # (again after a resume: an earlier session's fallback is older than these actors).
        trainer.export(policies / "maddpg-cl")
    for folder in sorted(p for p in policies.iterdir() if p.is_dir() and not p.name.startswith(".")):
        if folder.name == "maddpg-cl":  # the final policy ships with the run's curves (Figure 9) and evaluations
            for file in ("training.png", "evaluations.csv"):
                shutil.copy2(run_dir / file, folder / file)
        if config.final_eval_episodes > 0:
            evaluation = evaluate_policy_folder(folder, config, config.final_eval_episodes, workers=trainer.workers)
            card_path = folder / "card.yaml"
            card = yaml.safe_load(card_path.read_text())
            card["evaluation"] = evaluation
            write_text(card_path, yaml.safe_dump(card, sort_keys=False, width=100))
            rates = " ".join(f"{lv} {v['success@10']['rate'] * 100:.1f}%" for lv, v in evaluation["levels"].items())
            log(f"{folder.name}: success@10 {rates}")
        if export is not None:
            shipped = export_name(folder.name, name)
            target = Path(export) / shipped
            shutil.rmtree(target, ignore_errors=True)
            shutil.copytree(folder, target)
            if shipped != folder.name:  # the card names the policy as its folder does
                card_path = target / "card.yaml"
                card = yaml.safe_load(card_path.read_text())
                card["name"] = shipped
                write_text(card_path, yaml.safe_dump(card, sort_keys=False, width=100))
            log(f"exported {target}")
