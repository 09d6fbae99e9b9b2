"""Training loop contracts: resume is exact, logs and plots are written, a short run learns."""

import csv
import json
import sys

import numpy as np
import pytest
import torch
import yaml
from typer.testing import CliRunner

from harness.cli import app
from harness.policies.actors import scripted_pursuer_settings
from harness.train.curriculum import CurriculumConfig
from harness.train.maddpg import MADDPGConfig
from harness.train.trainer import TrainConfig, Trainer, evaluate_policy_folder, finish_run, level_scenario
from harness.world.scenario import resolve_params


def tiny_config(**overrides) -> TrainConfig:
    # The scripted defaults as teacher, no contact cost, one evaluation interval: small runs that do not
    # depend on the shipped recipe's options.
    base = dict(teacher=scripted_pursuer_settings(), target_contact_cost=None, last_level_eval_every_episodes=None,
                n_envs=8, warmup_env_steps=0, max_env_steps=640, max_minutes=10.0, imitation_episodes=16,
                imitation_epochs=2, imitation_rounds=2, critic_warmup_updates=5, eval_every_episodes=0, checkpoint_minutes=100.0,
                final_eval_episodes=0, threads=1, updates_per_env_step=0.125,
                maddpg=MADDPGConfig(hidden=(16, 16), batch_size=32, buffer_size=4000, anchor_weight=1.0),
                curriculum=CurriculumConfig(rule="project", window=10, threshold=0.5, min_episodes=10,
                                            min_steps=100))
    base.update(overrides)
    return TrainConfig(**base)


def csv_without_wall(path):
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    wall = rows[0].index("wall_s")
    return [r[:wall] + r[wall + 1:] for r in rows]


def test_resume_continues_bitwise(tmp_path):
    straight = Trainer(tiny_config(), tmp_path / "a")
    straight.run()
    first = Trainer(tiny_config(max_env_steps=320), tmp_path / "b")
    first.run()
    resumed = Trainer(tiny_config(), tmp_path / "b", resume=True)
    assert resumed.env_steps == 320
    resumed.run()
    a, b = straight.learner.tensors(), resumed.learner.tensors()
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].numpy().tobytes() == b[key].numpy().tobytes(), key
    assert csv_without_wall(tmp_path / "a" / "episodes.csv") == csv_without_wall(tmp_path / "b" / "episodes.csv")
    assert len(csv_without_wall(tmp_path / "a" / "episodes.csv")) > 5


def test_periodic_evaluations_choose_snapshots_without_changing_the_training(tmp_path):
    quiet = Trainer(tiny_config(imitation_episodes=0), tmp_path / "a")  # no warm start: not what is tested
    quiet.run()
    watched = Trainer(tiny_config(imitation_episodes=0, eval_every_episodes=3, eval_episodes=4), tmp_path / "b")
    watched.run()
    with open(tmp_path / "b" / "evaluations.csv", newline="") as handle:
        assert len(list(csv.reader(handle))) > 3  # header and several evaluations
    a, b = quiet.learner.tensors(), watched.learner.tensors()
    for key in a:
        assert a[key].numpy().tobytes() == b[key].numpy().tobytes(), key
    assert csv_without_wall(tmp_path / "a" / "episodes.csv") == csv_without_wall(tmp_path / "b" / "episodes.csv")


def test_the_last_level_has_its_own_evaluation_interval(tmp_path):
    curriculum = CurriculumConfig(levels=(0, 1), window=10, threshold=0.0, min_episodes=10, min_steps=50,
                                  max_episodes=10, rule="project")
    trainer = Trainer(tiny_config(curriculum=curriculum, max_env_steps=1200, eval_every_episodes=1000,
                                  last_level_eval_every_episodes=4, imitation_episodes=0,
                                  eval_episodes=2), tmp_path / "run")
    trainer.run()
    with open(tmp_path / "run" / "evaluations.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    promoted_after = trainer.curriculum.history[0][1]
    assert trainer.curriculum.final and trainer.episodes > promoted_after + 12
    # No evaluation in level 0 (every 1000), then one each 4 episodes in level 1, the last level.
    assert rows and {row["level"] for row in rows} == {"1"}
    assert len(rows) >= (trainer.episodes - promoted_after) // 4 - 1
    assert (tmp_path / "run" / "policies" / "maddpg-cl" / "card.yaml").is_file()


def test_train_cli_sets_the_evaluation_schedule(tmp_path, monkeypatch):
    run = tmp_path / "run"
    args = ["train", "--out", str(run), "--minutes", "0.1", "--n-envs", "4", "--imitation-episodes", "0",
            "--final-eval-episodes", "0", "--max-env-steps", "8", "--eval-every", "500", "--eval-episodes", "300",
            "--last-level-eval-every", "20"]
    result = _invoke_as_typed(monkeypatch, args)
    assert result.exit_code == 0, result.output
    saved = json.loads((run / "config.json").read_text())["config"]
    assert (saved["eval_every_episodes"], saved["eval_episodes"], saved["last_level_eval_every_episodes"]) == (500, 300, 20)
    result = _invoke_as_typed(monkeypatch, ["train", "--out", str(run), "--resume", "--minutes", "0.1",
                                            "--max-env-steps", "16", "--eval-every", "250", "--last-level-eval-every", "10"])
    assert result.exit_code == 0, result.output
    saved = json.loads((run / "config.json").read_text())["config"]
    assert (saved["eval_every_episodes"], saved["eval_episodes"], saved["last_level_eval_every_episodes"]) == (250, 300, 10)


def test_a_new_run_refuses_an_existing_folder(tmp_path):
    Trainer(tiny_config(max_env_steps=16), tmp_path / "r").run()
    with pytest.raises(FileExistsError):
        Trainer(tiny_config(), tmp_path / "r")


def test_finish_run_plots_evaluates_and_exports(tmp_path):
    config = tiny_config(final_eval_episodes=8, maddpg=MADDPGConfig(hidden=(16, 16), actor_hidden=(24, 20),
                                                                    batch_size=32, buffer_size=4000))
    trainer = Trainer(config, tmp_path / "run")
    trainer.run()
    finish_run(trainer, export=tmp_path / "shipped", log=lambda m: None)
    assert (tmp_path / "run" / "training.png").stat().st_size > 10_000
    assert (tmp_path / "shipped" / "maddpg-cl" / "training.png").read_bytes() == \
        (tmp_path / "run" / "training.png").read_bytes()
    assert (tmp_path / "shipped" / "maddpg-cl" / "evaluations.csv").is_file()
    card = yaml.safe_load((tmp_path / "shipped" / "maddpg-cl" / "card.yaml").read_text())
    assert card["training"]["seed"] == 0 and card["training"]["episodes_per_level"]
    assert set(card["evaluation"]["levels"]) == {"level0", "level1", "level2", "level3"}
    assert card["evaluation"]["levels"]["level3"]["success@10"]["n"] == 8
    assert card["networks"]["pursuer"]["layers"] == [26, 24, 20, 2]  # actor_hidden, not the critics' 16x16
    result = CliRunner().invoke(app, ["policy", "info", str(tmp_path / "shipped" / "maddpg-cl")])
    assert result.exit_code == 0 and "episodes_per_level" in result.stdout
    result = CliRunner().invoke(app, ["policy", "export-onnx", str(tmp_path / "shipped" / "maddpg-cl"),
                                      "--out", str(tmp_path / "onnx")])
    assert result.exit_code == 0, result.output
    import onnx
    from onnx.reference import ReferenceEvaluator

    from harness.policies.actors import load_policy
    from harness.world.scenario import load_scenario

    model = onnx.load(tmp_path / "onnx" / "pursuer.onnx")
    onnx.checker.check_model(model)
    obs = np.random.default_rng(0).uniform(-1, 1, (5, 26)).astype(np.float32)
    bundle = load_policy(tmp_path / "shipped" / "maddpg-cl", load_scenario("level0"))
    (onnx_actions,) = ReferenceEvaluator(model).run(None, {"observation": obs})
    np.testing.assert_allclose(onnx_actions, bundle.pursuers.actors[0](obs), atol=1e-5)


def test_short_training_beats_the_untrained_policy(tmp_path):
    """A one-minute run at level 0 must fly better than the same learner before training."""
    config = tiny_config(max_env_steps=6400, n_envs=32, imitation_episodes=200, imitation_epochs=6, imitation_rounds=3,
                         critic_warmup_updates=200, maddpg=MADDPGConfig(hidden=(64, 64), anchor_weight=1.0),
                         curriculum=CurriculumConfig(levels=(0,)))
    untrained = Trainer(config, tmp_path / "untrained")
    untrained.export(tmp_path / "untrained" / "policies" / "maddpg-cl")
    trained = Trainer(config, tmp_path / "trained")
    trained.run()
    trained.export(tmp_path / "trained" / "policies" / "maddpg-cl")
    before = evaluate_policy_folder(tmp_path / "untrained" / "policies" / "maddpg-cl", config, 100)
    after = evaluate_policy_folder(tmp_path / "trained" / "policies" / "maddpg-cl", config, 100)
    rate_before = before["levels"]["level0"]["success@10"]["rate"]
    rate_after = after["levels"]["level0"]["success@10"]["rate"]
    assert rate_after > rate_before + 0.3, (rate_before, rate_after)


def test_config_round_trips_through_json():
    import json

    config = tiny_config(teacher={"turn_time": 0.7}, maddpg=MADDPGConfig(hidden=(16, 16), actor_hidden=(32, 32, 8)))
    again = TrainConfig.from_dict(json.loads(json.dumps(config.to_dict())))
    assert again == config and again.maddpg.actor_hidden == (32, 32, 8)


@pytest.mark.parametrize("sizes", ["", "256,x", "0,128", "-4"])
def test_train_cli_refuses_bad_actor_sizes(tmp_path, sizes):
    result = CliRunner().invoke(app, ["train", "--out", str(tmp_path / "r"), "--actor-hidden", sizes])
    assert result.exit_code == 2 and "--actor-hidden" in result.stderr
    assert not (tmp_path / "r").exists()


def test_no_target_imitation_leaves_the_target_actor_untrained(tmp_path):
    fresh = Trainer(tiny_config(target_imitation=False), tmp_path / "fresh").learner.actors.weights
    trainer = Trainer(tiny_config(target_imitation=False), tmp_path / "run")
    trainer.warm_start()
    for before, after in zip(fresh, trainer.learner.actors.weights):
        assert torch.equal(after[-1], before[-1])  # the target: as initialised
        assert not torch.equal(after[0], before[0])  # the pursuers: cloned
    assert json.loads((tmp_path / "run" / "config.json").read_text())["config"]["target_imitation"] is False
    result = CliRunner().invoke(app, ["train", "--out", str(tmp_path / "run"), "--resume", "--no-target-imitation"])
    assert result.exit_code == 2 and "keeps the warm start" in result.stderr


def test_train_cli_refuses_to_resume_nothing(tmp_path):
    result = CliRunner().invoke(app, ["train", "--out", str(tmp_path / "none"), "--resume"])
    assert result.exit_code == 2 and "no run to resume" in result.stderr


def test_train_cli_refuses_to_resume_a_config_without_its_teacher(tmp_path):
    # A run written before the teacher's settings were recorded must not resume on today's defaults.
    config = TrainConfig().to_dict()
    del config["teacher"]
    (tmp_path / "config.json").write_text(json.dumps({"config": config, "command": "harness train"}))
    result = CliRunner().invoke(app, ["train", "--out", str(tmp_path), "--resume"])
    assert result.exit_code == 2
    assert "config.json" in result.stderr and "'teacher' missing" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    (tmp_path / "config.json").write_text("{not json")
    result = CliRunner().invoke(app, ["train", "--out", str(tmp_path), "--resume"])
    assert result.exit_code == 2 and "cannot resume" in result.stderr


def test_train_cli_teacher_settings_are_the_full_set_and_bad_ones_are_refused(tmp_path):
    from harness.cli.common import parse_teacher_settings
    from harness.policies.actors import scripted_pursuer_settings

    settings = parse_teacher_settings(["chase_speed=29", "turn_time=0.75"])
    assert settings == {**scripted_pursuer_settings(), "chase_speed": 29.0, "turn_time": 0.75}
    assert parse_teacher_settings(["chase_speed=none"])["chase_speed"] is None
    for bad, message in ((["chase"], "KEY=VALUE"), (["warp_speed=3"], "KEY=VALUE"),
                         (["turn_time=-1"], "positive number"), (["cruise_speed=none"], "positive number"),
                         (["chase_speed=fast"], "positive number or none")):
        result = CliRunner().invoke(app, ["train", "--out", str(tmp_path / "run"), "--teacher", *bad])
        assert result.exit_code == 2 and message in result.stderr and "--teacher" in result.stderr, bad
        assert len(result.stderr.strip().splitlines()) == 1
        assert not (tmp_path / "run").exists()
    result = CliRunner().invoke(app, ["train", "--out", str(tmp_path / "run"), "--resume", "--teacher", "chase_speed=29"])
    assert result.exit_code == 2 and "keeps the teacher" in result.stderr


def test_actor_features_reach_the_card_numpy_and_onnx(tmp_path):
    """With --actor-features the learner, the loaded folder and the ONNX export compute the same actor."""
    config = tiny_config(final_eval_episodes=4, maddpg=MADDPGConfig(
        hidden=(16, 16), batch_size=32, buffer_size=4000, actor_features="teammates-heading-frame"))
    trainer = Trainer(config, tmp_path / "run")
    trainer.run()
    finish_run(trainer, export=tmp_path / "shipped", log=lambda m: None)
    folder = tmp_path / "shipped" / "maddpg-cl"
    card = yaml.safe_load((folder / "card.yaml").read_text())
    assert card["networks"]["pursuer"]["layers"][0] == 26 + 8
    assert card["networks"]["pursuer"]["features"] == {"name": "teammates-heading-frame",
                                                       "arena": [1000.0, 1000.0], "length_scale": 50.0}
    assert card["networks"]["target"]["layers"][0] == 23 and "features" not in card["networks"]["target"]
    from harness.policies.actors import load_policy
    from harness.world.scenario import load_scenario

    bundle = load_policy(folder, load_scenario("level0"))
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (5, 26)).astype(np.float32)
    obs[:, 4:8] = obs[:, 0:2].repeat(2, axis=1) + rng.uniform(-0.03, 0.03, (5, 4))  # teammates within 50 m
    padded = np.zeros((5, 4, 26), np.float32)
    padded[:, :3] = obs[:, None]
    learner_actions = trainer.learner.act(padded)[:, 0]
    np.testing.assert_allclose(bundle.pursuers.actors[0](obs), learner_actions, atol=1e-5)
    result = CliRunner().invoke(app, ["policy", "export-onnx", str(folder), "--out", str(tmp_path / "onnx")])
    assert result.exit_code == 0, result.output
    import onnx
    from onnx.reference import ReferenceEvaluator

    (onnx_actions,) = ReferenceEvaluator(onnx.load(tmp_path / "onnx" / "pursuer.onnx")).run(None, {"observation": obs})
    np.testing.assert_allclose(onnx_actions, learner_actions, atol=1e-5)


def test_target_contact_cost_reaches_the_training_world_and_config(tmp_path):
    """--target-contact-cost prices a UAV strike in the rewards the run trains on, and is recorded."""
    plain = Trainer(tiny_config(max_env_steps=16), tmp_path / "plain")
    assert plain.world.params.rewards.target_mu_contact is None
    result = CliRunner().invoke(app, ["train", "--out", str(tmp_path / "run"), "--minutes", "0.1", "--n-envs", "4",
                                      "--imitation-episodes", "0", "--max-env-steps", "8", "--final-eval-episodes",
                                      "0", "--target-contact-cost", "20"])
    assert result.exit_code == 0, result.output
    saved = json.loads((tmp_path / "run" / "config.json").read_text())
    assert saved["config"]["target_contact_cost"] == 20.0
    resumed = Trainer(TrainConfig.from_dict(saved["config"]), tmp_path / "run", resume=True)
    assert resumed.world.params.rewards.target_mu_contact == 20.0
    assert resumed.world.params.rewards.target_mu_c == plain.world.params.rewards.target_mu_c  # walls unchanged
    card = yaml.safe_load((tmp_path / "run" / "policies" / "maddpg-cl" / "card.yaml").read_text())
    assert card["training"]["config"]["target_contact_cost"] == 20.0
    result = CliRunner().invoke(app, ["train", "--out", str(tmp_path / "run"), "--resume", "--target-contact-cost", "9"])
    assert result.exit_code == 2 and "keeps the rewards" in result.stderr
    result = CliRunner().invoke(app, ["train", "--out", str(tmp_path / "bad"), "--target-contact-cost", "-1"])
    assert result.exit_code == 2 and "--target-contact-cost" in result.stderr


def _actor_weights(trainer: Trainer) -> dict[str, list[np.ndarray]]:
    return {name: [w.copy() for w, _ in layers] for name, layers in trainer.learner.actor_nets().items()}


def test_a_frozen_target_keeps_its_actor_while_the_pursuers_learn(tmp_path):
    """target_frozen_after_episodes: from that episode on the target's actor is not updated."""
    common = dict(max_env_steps=240, imitation_episodes=0, curriculum=CurriculumConfig(levels=(3,)))
    initial = _actor_weights(Trainer(tiny_config(**common), tmp_path / "init"))
    runs = {}
    for name, frozen in (("learning", None), ("frozen", 0)):
        trainer = Trainer(tiny_config(target_frozen_after_episodes=frozen, **common), tmp_path / name)
        trainer.run()
        assert trainer.learner.updates > 0
        runs[name] = _actor_weights(trainer)
    for name, weights in runs.items():
        pursuers = [key for key in weights if key != "target"]
        assert any(not np.array_equal(a, b) for key in pursuers for a, b in zip(weights[key], initial[key])), name
    assert any(not np.array_equal(a, b) for a, b in zip(runs["learning"]["target"], initial["target"]))
    assert all(np.array_equal(a, b) for a, b in zip(runs["frozen"]["target"], initial["target"]))


def _invoke_as_typed(monkeypatch, args: list[str]):
    """Run the CLI with sys.argv as a shell would set it (the trainer records its command from there)."""
    monkeypatch.setattr(sys, "argv", ["harness", *args])
    return CliRunner().invoke(app, args)


def test_freeze_target_after_on_resume_is_recorded_and_old_configs_still_resume(tmp_path, monkeypatch):
    run = tmp_path / "run"
    base = ["train", "--out", str(run), "--minutes", "0.1", "--n-envs", "4", "--imitation-episodes", "0",
            "--final-eval-episodes", "0"]
    result = _invoke_as_typed(monkeypatch, [*base, "--max-env-steps", "8"])
    assert result.exit_code == 0, result.output
    saved = json.loads((run / "config.json").read_text())
    assert saved["resumes"] == [] and saved["config"]["target_frozen_after_episodes"] is None
    result = _invoke_as_typed(monkeypatch, ["train", "--out", str(run), "--resume", "--minutes", "0.1",
                                            "--max-env-steps", "16", "--freeze-target-after", "5"])
    assert result.exit_code == 0, result.output
    saved = json.loads((run / "config.json").read_text())
    assert saved["config"]["target_frozen_after_episodes"] == 5
    assert saved["command"].startswith("harness train --out") and "--resume" not in saved["command"]
    assert len(saved["resumes"]) == 1 and "--freeze-target-after 5" in saved["resumes"][0]
    card = yaml.safe_load((run / "policies" / "maddpg-cl" / "card.yaml").read_text())
    assert card["training"]["resumes"] == saved["resumes"]
    assert card["training"]["config"]["target_frozen_after_episodes"] == 5
    # A run recorded before the field existed resumes as it trained (the target learning throughout);
    # any other missing field is still refused.
    older = dict(saved["config"])
    del older["target_frozen_after_episodes"]
    assert TrainConfig.from_dict(older).target_frozen_after_episodes is None
    # A new run trains under the paper's rules; one recorded before the rules were a setting trained
    # under the project's shaped rewards and norm-clipped target, and resumes under them.
    assert saved["config"]["reward_forms"] == "paper" and saved["config"]["target_kinematics"] == "paper"
    del older["reward_forms"], older["target_kinematics"]
    resumed = TrainConfig.from_dict(older)
    assert (resumed.reward_forms, resumed.target_kinematics) == ("shaped", "norm-clip")
    params = resolve_params(level_scenario(resumed, 2))
    assert (params.rewards.forms, params.target_kinematics) == ("shaped", "norm-clip")
    del older["teacher"]
    with pytest.raises(ValueError, match="teacher"):
        TrainConfig.from_dict(older)


def test_target_actor_hidden_trains_ships_and_loads_a_narrower_target(tmp_path):
    from harness.policies.actors import load_policy
    from harness.world.scenario import load_scenario

    run = tmp_path / "run"
    args = ["train", "--out", str(run), "--minutes", "0.1", "--n-envs", "4", "--imitation-episodes", "0",
            "--max-env-steps", "8", "--final-eval-episodes", "0", "--actor-hidden", "24,20"]
    result = CliRunner().invoke(app, [*args, "--target-actor-hidden", "8,6"])
    assert result.exit_code == 0, result.output
    folder = run / "policies" / "maddpg-cl"
    card = yaml.safe_load((folder / "card.yaml").read_text())
    assert card["networks"]["target"]["layers"] == [23, 8, 6, 2]
    assert card["networks"]["pursuer"]["layers"][1:] == [24, 20, 2]
    assert card["training"]["config"]["maddpg"]["target_actor_hidden"] == [8, 6]
    bundle = load_policy(folder, load_scenario("level3"))
    assert bundle.target.act(np.zeros((2, 23)), None).shape == (2, 2)
    result = CliRunner().invoke(app, ["train", "--out", str(run), "--resume", "--target-actor-hidden", "8,6"])
    assert result.exit_code == 2 and "keeps the actors" in result.stderr
    for bad in ("32,6", "8", "a,b"):
        result = CliRunner().invoke(app, [*args[:2], str(tmp_path / "bad"), *args[3:], "--target-actor-hidden", bad])
        assert result.exit_code == 2 and "--target-actor-hidden" in result.stderr, bad


def test_the_papers_promotion_rule_is_algorithm_1_and_never_forced():
    """The curriculum `harness train` builds (its own function, used here): by default the paper's
    rule, no forced promotion at any episode count; the step threshold as printed only on request."""
    import dataclasses

    from harness.train.config import TrainConfig
    from harness.train.curriculum import Curriculum, curriculum_config

    built = curriculum_config()
    assert (built.rule, built.max_episodes, built.run_steps_min) == ("paper", 0, 0)
    assert TrainConfig().curriculum == built  # the dataclass default is what the CLI builds
    paper = Curriculum(dataclasses.replace(built, window=10, threshold=0.8))
    assert not paper.record([True] * 19, 1900)  # 19 episodes < 2 x window
    assert paper.record([True], 100) and paper.level == 1  # 20 episodes, the window at 100 %
    assert not paper.record([False] * 100_000, 10**7) and paper.level == 1  # never forced
    assert paper.history == [(0, 20, 2000, False)]

    printed = Curriculum(dataclasses.replace(curriculum_config(buffer_size=1000, paper_step_threshold=True),
                                             window=10, threshold=0.8))
    assert printed.config.run_steps_min == 2000
    assert not printed.record([True] * 20, 1999)  # 20 episodes, but 1999 run steps < 2 x buffer_size
    assert printed.record([True], 1) and printed.level == 1  # 2000 steps
    assert printed.record([True] * 20, 20) and printed.level == 2  # the steps count the whole run

    forced = Curriculum(dataclasses.replace(curriculum_config(max_level_episodes=30), window=10))
    assert not forced.record([False] * 29, 29) and forced.record([False], 1) and forced.history[-1][3]
    project = Curriculum(dataclasses.replace(curriculum_config("project"), window=10, threshold=0.8,
                                             min_episodes=30, min_steps=10))
    assert not project.record([True] * 29, 29 * 100) and project.record([True], 100)
    with pytest.raises(ValueError, match="curriculum rule"):
        Curriculum(dataclasses.replace(built, rule="steps"))


def test_a_config_recorded_before_the_step_threshold_was_a_setting_resumes_as_it_ran():
    from harness.train.config import TrainConfig

    data = TrainConfig().to_dict()
    for rule, expected in (("paper", 2 * data["curriculum"]["buffer_size"]), ("project", 0)):
        old = {**data, "curriculum": {k: v for k, v in data["curriculum"].items() if k != "run_steps_min"}}
        old["curriculum"]["rule"] = rule
        assert TrainConfig.from_dict(old).curriculum.run_steps_min == expected


def test_final_evaluation_sharded_over_two_worker_processes_gives_the_one_process_figures(tmp_path, monkeypatch):
    """The final evaluation large enough to be cut into shards (the shard floor lowered here so that
    16 episodes make four) flies on two spawned workers: its scenarios cross processes, and the card's
    figures are those of one process."""
    import harness.rollout.parallel

    trainer = Trainer(tiny_config(max_env_steps=16), tmp_path / "run")
    trainer.run()
    trainer.export(tmp_path / "policy")
    monkeypatch.setitem(harness.rollout.parallel.MIN_SHARD, "pointmass", 4)
    assert len(harness.rollout.parallel.shards(16, 2, "pointmass")) == 4
    one = evaluate_policy_folder(tmp_path / "policy", trainer.config, 16, workers=1)
    two = evaluate_policy_folder(tmp_path / "policy", trainer.config, 16, workers=2)
    assert one == two and one["levels"]["level3"]["success@10"]["n"] == 16


def test_a_crash_between_the_checkpoint_swaps_renames_still_resumes_bitwise(tmp_path):
    """The swap moves the old checkpoint aside before the new one takes its name: a crash there
    leaves only checkpoint.old, which --resume reads (and keeps until a new checkpoint replaces it)."""
    straight = Trainer(tiny_config(), tmp_path / "a")
    straight.run()
    first = Trainer(tiny_config(max_env_steps=320), tmp_path / "b")
    first.run()
    (tmp_path / "b" / "checkpoint").rename(tmp_path / "b" / "checkpoint.old")
    (tmp_path / "b" / "checkpoint.tmp").mkdir()  # a half-written next checkpoint is never read
    with pytest.raises(FileExistsError):
        Trainer(tiny_config(), tmp_path / "b")  # a new run does not take it for an empty folder
    resumed = Trainer(tiny_config(), tmp_path / "b", resume=True)
    assert resumed.env_steps == 320
    resumed.run()
    assert (tmp_path / "b" / "checkpoint" / "state.json").is_file() and not (tmp_path / "b" / "checkpoint.old").exists()
    a, b = straight.learner.tensors(), resumed.learner.tensors()
    for key in a:
        assert a[key].numpy().tobytes() == b[key].numpy().tobytes(), key


def test_atomic_writes_flush_the_file_before_the_rename(tmp_path, monkeypatch):
    import harness.atomic

    synced = []
    real = harness.atomic.fsync_path
    monkeypatch.setattr(harness.atomic, "fsync_path", lambda p: (synced.append(p.name), real(p)))
    harness.atomic.write_text(tmp_path / "x.json", "{}")
    assert synced[0].startswith(".x.json.") and synced[-1] == tmp_path.name
    assert (tmp_path / "x.json").read_text() == "{}"
