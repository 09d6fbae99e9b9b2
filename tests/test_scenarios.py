import subprocess
import sys

import pytest

from harness.world.scenario import ScenarioError, load_scenario, resolve_params, shipped_scenarios

GOOD_STATE = """
initial_state:
  uav_0: {x: 120.0, y: 80.0, heading_deg: 45.0, speed: 20.0}
  uav_1: {x: 150.0, y: 80.0, heading_deg: 45.0, speed: 20.0}
  uav_2: {x: 180.0, y: 80.0, heading_deg: 45.0, speed: 20.0}
  target: {x: 500.0, y: 500.0, heading_deg: 0.0, speed: 0.0}
"""

MALFORMED = {
    "unknown_top_key.yaml": ("preset: paper-data\nlevl: 1\n", "levl: unknown key"),
    "bad_preset.yaml": ("preset: paper-book\n", "preset:"),
    "level_too_high.yaml": ("level: 4\n", "level:"),
    "negative_capture_steps.yaml": ("capture_steps: 0\n", "capture_steps:"),
    "string_seed.yaml": ("seed: abc\n", "seed:"),
    "unknown_param.yaml": ("params: {a_y_max: 10}\n", "params.a_y_max: unknown key"),
    "negative_param.yaml": ("params: {laser_range: -5}\n", "params.laser_range:"),
    "inconsistent_speeds.yaml": ("params: {v_min: 40}\n", "v_min"),
    "bad_reward.yaml": ("params: {rewards: {mu_x: 1}}\n", "params.rewards.mu_x: unknown key"),
    "bad_behaviour.yaml": ("target: {behaviour: flee}\n", "target.behaviour:"),
    "missing_vehicle.yaml": ("initial_state:\n  uav_0: {x: 1, y: 1, speed: 20}\n", "initial_state.uav_1: Field required"),
    "outside_arena.yaml": (GOOD_STATE.replace("x: 500.0", "x: 1500.0"), "initial_state.target"),
    "uav_too_slow.yaml": (GOOD_STATE.replace("heading_deg: 45.0, speed: 20.0}\n  uav_1", "heading_deg: 45.0, speed: 5.0}\n  uav_1"),
                          "initial_state.uav_0.speed"),
    "obstacle_no_radius.yaml": ("obstacles:\n  - {x: 300.0, y: 300.0}\n", "obstacles.0.radius: Field required"),
    "obstacle_zero_radius.yaml": ("obstacles:\n  - {x: 300.0, y: 300.0, radius: 0}\n", "obstacles.0.radius:"),
    "not_a_mapping.yaml": ("- level: 1\n", "expected a mapping"),
    "broken_yaml.yaml": ("level: [1, 2\n", "invalid YAML"),
    "target_too_fast.yaml": (GOOD_STATE.replace("heading_deg: 0.0, speed: 0.0", "heading_deg: 0.0, speed: 5.0"),
                             "initial_state.target.speed"),
}


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_malformed_file_gives_one_line_naming_file_and_field(tmp_path, name):
    text, expected = MALFORMED[name]
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path) + ": ")
    assert expected in message


def test_cli_check_exit_code_and_single_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("level: 9\n")
    proc = subprocess.run([sys.executable, "-m", "harness.cli", "scenario", "check", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and str(path) in proc.stderr and "level" in proc.stderr


def test_every_shipped_scenario_loads():
    names = {p.stem for p in shipped_scenarios()}
    for level in range(4):
        assert f"level{level}" in names and f"level{level}-table" in names
    for path in shipped_scenarios():
        assert load_scenario(path).name == path.stem


def test_presets_and_levels_resolve_as_the_paper_says():
    data = resolve_params(load_scenario("level3"))
    table = resolve_params(load_scenario("level3-table"))
    assert (data.ay_max, data.laser_range, data.obstacle_radius_min, data.obstacle_radius_max) == (10, 200, 40, 80)
    assert (table.ay_max, table.laser_range, table.obstacle_radius_min, table.obstacle_radius_max) == (2.5, 160, 50, 100)
    assert (data.max_steps, data.target_speed_max, data.obstacle_count, data.capture_radius) == (160, 15, 4, 100)
    assert table.turn_radius_min == pytest.approx(160.0) and data.turn_radius_min == pytest.approx(40.0)


def test_overrides_apply_over_preset_and_level():
    scenario = load_scenario({"level": 2, "params": {"max_steps": 50, "rewards": {"mu_comp": 10}}})
    params = resolve_params(scenario)
    assert params.max_steps == 50 and params.rewards.mu_comp == 10 and params.rewards.mu_c == 60
    assert params.target_speed_max == 10


@pytest.mark.parametrize("data, key", [
    ({"levle": 2}, "levle"),
    ({"params": {"max_step": 50}}, "params.max_step"),
    ({"params": {"rewards": {"mu": 1}}}, "params.rewards.mu"),
    ({"jsbsim": {"wind": {"east": 3}}}, "jsbsim.wind.east"),
    ({"target": {"behavior": "evader"}}, "target.behavior"),
])
def test_schema_rejects_unknown_keys(data, key):
    from harness.world.scenario import ScenarioError, scenario_json_schema

    schema = scenario_json_schema()
    assert schema["additionalProperties"] is False
    assert {"preset", "level", "seed", "capture_steps", "initial_state", "obstacles", "target"} <= set(schema["properties"])
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        load_scenario(data)
