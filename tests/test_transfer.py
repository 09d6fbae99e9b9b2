"""Training for the aircraft (docs/transfer.md): the reduced-order backend in training, its per-episode
randomisation, the paper+actuator observation, and the layout a policy card needs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from harness.cli import app
from harness.train.config import RANDOMISATION_DEFAULT
from harness.train.trainer import Trainer
from harness.world.rules import VecWorld, path_acceleration
from harness.world.scenario import Scenario
from tests.test_training import csv_without_wall, tiny_config

ACTUATOR = {"observation": "paper+actuator"}


def _turning(world: VecWorld, steps: int, ay: float = 0.6, ax: float = 0.25) -> list:
    action = np.zeros((world.n_envs, 3, 2))
    action[..., 0], action[..., 1] = ax, ay
    return [world.step(action, np.zeros((world.n_envs, 2))) for _ in range(steps)]


def test_paper_actuator_observes_the_last_command_and_the_paths_achieved_acceleration():
    """Four more values after the paper's 26, which stay bitwise what they were: the command as given
    (/ (ax_max, ay_max)) and the path's mean acceleration over the step (the run record's ax/ay_achieved),
    which on the point mass is the command exactly and on the reduced-order aircraft lags it."""
    paper, actuator = VecWorld(Scenario(level=1), 4), VecWorld(Scenario(level=1, params=ACTUATOR), 4)
    first_paper, _ = paper.reset()
    first, _ = actuator.reset()
    assert first.shape == (4, 3, 30) and np.array_equal(first[..., :26], first_paper)
    assert not first[..., 26:].any()  # steady straight flight at the start
    ran_paper, ran = _turning(paper, 3)[-1], _turning(actuator, 3)[-1]
    assert np.array_equal(ran.obs_uav[..., :26], ran_paper.obs_uav)
    np.testing.assert_allclose(ran.obs_uav[..., 26:28], np.broadcast_to([0.25, 0.6], (4, 3, 2)), atol=1e-7)
    np.testing.assert_allclose(ran.obs_uav[..., 28:30], ran.obs_uav[..., 26:28], atol=1e-6)  # the point mass: exactly
    lagging = VecWorld(Scenario(level=1, params=ACTUATOR), 4, backend="reduced")
    lagging.reset()
    achieved = np.array([r.obs_uav[..., 29] for r in _turning(lagging, 3)])  # a_y / ay_max after each step
    assert (achieved[0] < 0.8 * 0.6).all() and (achieved[2] > achieved[0]).all()  # rolling in, one step late
    # the point mass's own update, v(t) = v(t-1) + (a_x t + a_y n) dt, read back exactly from velocities
    before = np.array([[18.0, 24.0]])
    t, n = before / 30.0, np.array([[-0.8, 0.6]])
    after = before + (1.5 * t + (-7.0) * n) * 0.5
    np.testing.assert_allclose(path_acceleration(before, after, 0.5), [[1.5, -7.0]], atol=1e-12)


def _positions(world: VecWorld, steps: int) -> list:
    out = []
    for _ in range(steps):
        _turning(world, 1)
        out.append(world.uav_pos.copy())
    return out


def _reduced(n: int, randomisation=None, seed: int = 7) -> VecWorld:
    reduced = {"randomisation": randomisation} if randomisation else {}
    return VecWorld(Scenario(level=1, reduced=reduced), n, backend="reduced", seed=seed)


def test_randomisation_is_drawn_per_episode_seeded_and_off_by_default():
    plain, off = _reduced(4), _reduced(4, randomisation=None)
    plain.reset(), off.reset()
    assert plain.backend.randomisation is None and (plain.backend.draws == [1.0, 1.0, 0.0, 1.0, 1.0]).all()
    wide = _reduced(4, RANDOMISATION_DEFAULT)
    wide.reset()
    draws = wide.backend.draws
    for k, key in enumerate(("ay_omega_scale", "ay_zeta_scale", "ay_delay_add_s", "speed_omega_scale",
                             "speed_zeta_scale")):
        low, high = RANDOMISATION_DEFAULT[key]
        assert (draws[..., k] >= low).all() and (draws[..., k] <= high).all()
    assert len(np.unique(draws[..., 0])) == 12  # each UAV of each episode its own
    one = _reduced(1, RANDOMISATION_DEFAULT)
    one.reset(episode_ids=[2])
    assert np.array_equal(one.backend.draws[0], draws[2])  # episode 2's draw, whatever the batch
    flown = _positions(wide, 4)
    calibrated = _positions(plain, 4)
    assert not np.allclose(flown[-1], calibrated[-1])  # the draws change how the aircraft fly
    again = _reduced(4, RANDOMISATION_DEFAULT)
    again.reset()
    assert all(np.array_equal(a, b) for a, b in zip(_positions(again, 4), flown))


def test_training_on_the_randomised_reduced_model_resumes_bitwise(tmp_path):
    transfer = dict(backend="reduced", randomisation=RANDOMISATION_DEFAULT, observation="paper+actuator",
                    imitation_episodes=8, imitation_rounds=2, max_env_steps=320)
    straight = Trainer(tiny_config(**transfer), tmp_path / "a")
    straight.run()
    first = Trainer(tiny_config(**{**transfer, "max_env_steps": 160}), tmp_path / "b")
    first.run()
    resumed = Trainer(tiny_config(**transfer), tmp_path / "b", resume=True)
    resumed.run()
    a, b = straight.learner.tensors(), resumed.learner.tensors()
    for key in a:
        assert a[key].numpy().tobytes() == b[key].numpy().tobytes(), key
    assert csv_without_wall(tmp_path / "a" / "episodes.csv") == csv_without_wall(tmp_path / "b" / "episodes.csv")
    assert straight.world.backend.name == "reduced" and straight.obs.shape[-1] >= 30
    straight.export(tmp_path / "policy")
    card = yaml.safe_load((tmp_path / "policy" / "card.yaml").read_text())
    assert [f for f, _ in card["observation"]["uav"]][-2:] == ["last_command", "achieved_acceleration"]
    config = card["training"]["config"]
    assert (config["backend"], config["observation"], config["randomisation"]) == \
        ("reduced", "paper+actuator", RANDOMISATION_DEFAULT)


def test_a_policys_layout_is_taken_by_a_scenario_that_leaves_it_open_and_refused_by_one_that_does_not(tmp_path):
    Trainer(tiny_config(max_env_steps=16, observation="paper+actuator", imitation_episodes=0),
            tmp_path / "run").export(tmp_path / "p")
    policy = str(tmp_path / "p")
    runner = CliRunner()
    result = runner.invoke(app, ["evaluate", "level1", "--policy", policy, "--episodes", "2", "--json"])
    assert result.exit_code == 0, result.output
    (tmp_path / "paper.yaml").write_text("level: 1\nparams:\n  observation: paper\n")
    refused = runner.invoke(app, ["evaluate", str(tmp_path / "paper.yaml"), "--policy", policy, "--episodes", "2"])
    assert refused.exit_code == 2 and refused.stderr.count("\n") == 1
    assert "the policy observes 'paper+actuator', the scenario gives params.observation 'paper'" in refused.stderr
    (tmp_path / "actuator.yaml").write_text("level: 1\nparams:\n  observation: paper+actuator\n")
    refused = runner.invoke(app, ["evaluate", str(tmp_path / "actuator.yaml"), "--policy", "policies/maddpg-cl",
                                  "--episodes", "2"])
    assert refused.exit_code == 2 and "the policy observes 'paper'" in refused.stderr


@pytest.mark.parametrize("args, needle", [
    (["--randomise", "default"], "--randomise: draws the reduced-order model's parameters; it needs --backend reduced"),
    (["--backend", "reduced", "--randomise", "ay_omega=0.8,1.2"], "unknown key 'ay_omega'"),
    (["--backend", "reduced", "--randomise", "ay_omega_scale=1.2,0.8"], "needs lo <= hi"),
    (["--backend", "jsbsim"], "--backend: 'jsbsim': train on pointmass or reduced"),
    (["--observation", "lidar"], "--observation: unknown layout 'lidar'"),
    (["--eval-backend", "x"], "--eval-backend: unknown backend 'x'"),
    (["--backend", "reduced", "--aircraft", "nowhere/plane"], "--aircraft: "),
])
def test_train_refuses_a_bad_world_in_one_line(tmp_path, args, needle):
    result = CliRunner().invoke(app, ["train", "--out", str(tmp_path / "run"), "--minutes", "0.1", *args])
    assert result.exit_code == 2 and result.stderr.count("\n") == 1 and needle in result.stderr, result.stderr
    assert not (tmp_path / "run").exists()


def test_a_resumed_run_keeps_its_world(tmp_path):
    run = tmp_path / "run"
    Trainer(tiny_config(max_env_steps=16, backend="reduced", imitation_episodes=0), run).run()
    (run / "config.json").write_text(json.dumps(json.loads((run / "config.json").read_text())))
    result = CliRunner().invoke(app, ["train", "--out", str(run), "--resume", "--observation", "paper+actuator"])
    assert result.exit_code == 2 and "a resumed run keeps the world recorded" in result.stderr


def test_the_env_declares_and_passes_the_api_check_with_the_actuator_observation():
    from pettingzoo.test import parallel_api_test

    import harness

    env = harness.make_env({"level": 2, "params": ACTUATOR}, backend="reduced", seed=3)
    assert env.observation_space("uav_0").shape == (30,) and env.observation_space("target").shape == (23,)
    parallel_api_test(env, num_cycles=60)


def test_a_run_on_the_reduced_model_is_evaluated_on_jsbsim_when_asked(tmp_path):
    from harness.train.curriculum import CurriculumConfig
    from harness.train.trainer import finish_run

    two_levels = CurriculumConfig(levels=(0, 1), rule="project", window=10, threshold=0.5, min_episodes=10,
                                  min_steps=100)
    config = tiny_config(max_env_steps=16, imitation_episodes=0, backend="reduced", eval_backend="jsbsim",
                         final_eval_episodes=2, curriculum=two_levels)
    trainer = Trainer(config, tmp_path / "run")
    trainer.run()
    finish_run(trainer, log=lambda m: None)
    card = yaml.safe_load((tmp_path / "run" / "policies" / "maddpg-cl" / "card.yaml").read_text())
    assert card["evaluation"]["backend"] == "jsbsim" and card["training"]["config"]["eval_backend"] == "jsbsim"
    assert card["evaluation"]["levels"]["level1"]["success@10"]["n"] == 2


def test_the_exported_policies_take_the_runs_name(tmp_path):
    from harness.train.trainer import export_name, finish_run

    assert export_name("maddpg-cl") == "maddpg-cl" and export_name("level2") == "level2"
    assert export_name("maddpg-cl", "maddpg-cl-transfer") == "maddpg-cl-transfer"
    assert export_name("level2", "maddpg-cl-transfer") == "maddpg-cl-transfer-level2"
    trainer = Trainer(tiny_config(max_env_steps=16, imitation_episodes=0), tmp_path / "run")
    trainer.run()
    trainer.export(tmp_path / "run" / "policies" / "level0")
    finish_run(trainer, export=tmp_path / "shipped", log=lambda m: None, name="transfer")
    assert sorted(p.name for p in (tmp_path / "shipped").iterdir()) == ["transfer", "transfer-level0"]
    for folder in ("transfer", "transfer-level0"):
        assert yaml.safe_load((tmp_path / "shipped" / folder / "card.yaml").read_text())["name"] == folder
    bad = CliRunner().invoke(app, ["train", "--out", str(tmp_path / "r"), "--name", "../x"])
    assert bad.exit_code == 2 and "--name: '../x'" in bad.stderr


def test_the_shipped_transfer_policy_says_how_it_was_trained_and_flies_every_backend():
    """policies/maddpg-cl-transfer: its card records the world it trained in (the reduced model,
    randomised, the paper+actuator layout) and its final evaluation's backend; the shipped scenarios
    take its layout, so it flies the point mass, the reduced model and JSBSim from them."""
    from harness.paths import data_dir

    folder = data_dir("policies") / "maddpg-cl-transfer"
    card = yaml.safe_load((folder / "card.yaml").read_text())
    config = card["training"]["config"]
    assert (config["backend"], config["aircraft"], config["observation"]) == ("reduced", "aerosonde-uav",
                                                                               "paper+actuator")
    assert config["randomisation"] == RANDOMISATION_DEFAULT and card["evaluation"]["backend"] == "reduced"
    paper = yaml.safe_load((folder.parent / "maddpg-cl" / "card.yaml").read_text())
    assert card["networks"]["pursuer"]["layers"][0] == paper["networks"]["pursuer"]["layers"][0] + 4  # 4 more values
    assert "--backend reduced" in card["training"]["command"] and card["training"]["machine"]
    assert {f"level{L}" for L in range(4)} <= set(card["evaluation"]["levels"])
    for snapshot in ("maddpg-cl-transfer-level0", "maddpg-cl-transfer-level3"):
        assert yaml.safe_load((folder.parent / snapshot / "card.yaml").read_text())["name"] == snapshot
    runner = CliRunner()
    for backend in ("pointmass", "reduced", "jsbsim"):
        result = runner.invoke(app, ["evaluate", "level1", "--policy", str(folder), "--backend", backend,
                                     "--episodes", "1", "--seed", "1000000", "--json", "--workers", "1"])
        assert result.exit_code == 0, result.output
        assert json.loads(result.stdout)["episodes"] == 1
