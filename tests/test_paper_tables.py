"""Every number of the paper's Tables 1-3 and section 3.3, as the harness resolves it, per preset.

One table per source, written from the paper; each preset either equals it or names its departure
(the departure and its evidence are in docs/rules.md, "Departures from the paper"). Changing any
number in ``harness.world.scenario``, ``harness.train.config`` or ``harness.train.curriculum`` fails
here.
"""

from __future__ import annotations

import dataclasses

import pytest

from harness.world.scenario import RewardParams, load_scenario, resolve_params

PRESETS = ("paper-table", "paper-data")

# Table 1 as printed: arena, time step, vehicles, sensors, safety.
TABLE1 = {
    "arena_width": 1000.0, "arena_height": 1000.0, "dt": 0.5,
    "v_min": 20.0, "v_max": 32.0, "ax_max": 2.4, "ay_max": 2.5,
    "target_accel_max": 3.0, "laser_count": 16, "laser_range": 160.0, "safe_radius": 10.0,
    "obstacle_radius_min": 50.0, "obstacle_radius_max": 100.0,
}
# Where the paper-data preset departs from Table 1, and the evidence (paper-data/README.md).
TABLE1_DEPARTURES = {
    "paper-table": {},
    "paper-data": {
        "ay_max": 10.0,  # the logged trajectories turn 0.257 rad a step at 20 m/s: 10 m/s^2
        "laser_range": 200.0,  # not in the data; the variant runs set 200 and 150 as changes
        "obstacle_radius_min": 40.0, "obstacle_radius_max": 80.0,  # the logged obstacles' radii
    },
}

# Table 3: max steps, target max speed (m/s), obstacles, target initial range (m), UAV initial range
# (m), capture radius (m), per level.
TABLE3_COLUMNS = ("max_steps", "target_speed_max", "obstacle_count", "target_init_range", "uav_init_range",
                  "capture_radius")
TABLE3 = {
    0: (100, 0.0, 0, 40.0, 640.0, 120.0),
    1: (120, 0.0, 0, 320.0, 800.0, 112.0),
    2: (140, 10.0, 4, 640.0, 800.0, 104.0),
    3: (160, 15.0, 4, 920.0, 920.0, 100.0),
}
TABLE3_DEPARTURES = {
    "paper-table": {},
    # The text says level 1 introduces the obstacles and the level-1 trajectory has 4.
    "paper-data": {1: {"obstacle_count": 4}},
}

# Section 3.3: reward coefficients (pursuers, then the target) and the terminal reward's discount.
SECTION_3_3 = {"mu_c": 60.0, "mu_d": 0.1, "mu_dd": 0.1, "mu_enc": 0.1, "mu_t": 0.3, "mu_suc": 0.5,
               "mu_comp": 80.0, "target_mu_cap": 1.0, "target_mu_cen": 1.0, "target_mu_c": 5.0,
               "gamma": 0.99}

# Table 2 (and Table 1's exploration range): the learner's hyper-parameters.
TABLE2 = {"hidden": (128, 128), "batch_size": 256, "buffer_size": 1_000_000, "gamma": 0.99, "tau": 0.01,
          "actor_lr": 1e-4, "critic_lr": 4e-4, "noise_start": 0.75, "noise_end": 0.01}
# The trainer's documented departures from Table 2 (docs/training.md, "Departures"): its recipe.
TRAINER_DEPARTURES = {"noise_start": 0.2, "anchor_weight": 0.5, "actor_hidden": (256, 256),
                      "target_actor_hidden": (128, 128), "actor_features": "teammates-heading-frame"}


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("level", sorted(TABLE3))
def test_table_1_and_3_at_every_level_of_both_presets(preset, level):
    params = resolve_params(load_scenario({"preset": preset, "level": level}))
    expected = {**TABLE1, **TABLE1_DEPARTURES[preset]}
    expected.update(dict(zip(TABLE3_COLUMNS, TABLE3[level])))
    expected.update(TABLE3_DEPARTURES[preset].get(level, {}))
    resolved = {key: getattr(params, key) for key in expected}
    assert resolved == expected
    assert all(type(resolved[key]) is type(value) for key, value in expected.items())  # 4 is not 4.0
    # The shipped scenario files are these same numbers.
    shipped = resolve_params(load_scenario(f"level{level}" + ("-table" if preset == "paper-table" else "")))
    assert shipped == params


@pytest.mark.parametrize("preset", PRESETS)
def test_section_3_3_rewards_and_forms(preset):
    rewards = resolve_params(load_scenario({"preset": preset, "level": 3})).rewards
    assert {key: getattr(rewards, key) for key in SECTION_3_3} == SECTION_3_3
    assert rewards.forms == "paper" and rewards.target_mu_contact is None  # the paper's single collision term
    assert RewardParams() == rewards


@pytest.mark.parametrize("preset", PRESETS)
def test_section_3_rules_the_world_applies(preset):
    """Section 3's explicit rules that are numbers: 3 fixed-wing UAVs and 1 target, the world's paper
    target kinematics (per-axis, eq. 5), success at K = 1, 5 and 10, no triangle requirement."""
    from harness.world.observation import ObservationLayout
    from harness.world.scenario import AGENT_NAMES, UAV_NAMES

    scenario = load_scenario({"preset": preset, "level": 0})
    params = resolve_params(scenario)
    assert len(UAV_NAMES) == 3 and len(AGENT_NAMES) == 4
    assert params.target_kinematics == "paper"
    assert scenario.capture_steps == 10
    pursuer, target = ObservationLayout.pursuer(params.laser_count), ObservationLayout.target(params.laser_count)
    assert (pursuer.size, target.size) == (26, 23)


def test_table_2_and_the_trainers_departures():
    from harness.train.config import MADDPGConfig, TrainConfig

    table = MADDPGConfig()
    assert {key: getattr(table, key) for key in TABLE2} == TABLE2
    assert table.anchor_weight == 0.0 and table.actor_hidden is None  # the plain MADDPG actor
    recipe = TrainConfig().maddpg
    departed = {f.name for f in dataclasses.fields(MADDPGConfig) if getattr(recipe, f.name) != getattr(table, f.name)}
    assert departed == set(TRAINER_DEPARTURES)
    assert {key: getattr(recipe, key) for key in TRAINER_DEPARTURES} == TRAINER_DEPARTURES
    # The terminal reward's discount of the training levels is the learner's gamma (one value).
    assert recipe.gamma == SECTION_3_3["gamma"]


def test_algorithm_1_promotion_is_the_default():
    from harness.train.config import TrainConfig

    curriculum = TrainConfig().curriculum
    assert (curriculum.rule, curriculum.max_episodes, curriculum.levels) == ("paper", 0, (0, 1, 2, 3))
    assert curriculum.buffer_size == TABLE2["buffer_size"]
