import re

import numpy as np
import pytest
import yaml
from safetensors.numpy import load_file, save_file

from harness.policies.actors import (
    PolicyError,
    ScriptedEvader,
    ScriptedPursuers,
    expected_layouts,
    load_policy,
    orbit_field,
    target_policy,
)
from harness.rollout.runner import run_episodes
from harness.world.scenario import load_scenario, resolve_params


def write_policy(folder, params, uav_in=26, target_in=23, layout=None):
    rng = np.random.default_rng(0)
    tensors = {}
    for name, size in (("pursuer", uav_in), ("target", target_in)):
        tensors[f"{name}.0.weight"] = rng.normal(0, 0.1, (16, size)).astype(np.float32)
        tensors[f"{name}.0.bias"] = np.zeros(16, np.float32)
        tensors[f"{name}.1.weight"] = rng.normal(0, 0.1, (2, 16)).astype(np.float32)
        tensors[f"{name}.1.bias"] = np.zeros(2, np.float32)
    folder.mkdir()
    save_file(tensors, str(folder / "actors.safetensors"))
    card = {"name": "random-test", "observation": layout or expected_layouts(params), "action": {"size": 2},
            "actors": {"uav_0": "pursuer", "uav_1": "pursuer", "uav_2": "pursuer", "target": "target"}}
    (folder / "card.yaml").write_text(yaml.safe_dump(card))
    return folder


def test_learned_policy_folder_runs_episodes(tmp_path):
    scenario = load_scenario("level2")
    folder = write_policy(tmp_path / "pol", resolve_params(scenario))
    bundle = load_policy(folder, scenario)
    assert bundle.name == "random-test" and bundle.target is not None
    results = run_episodes(scenario, bundle, 4, seed=3)
    assert len(results) == 4
    obs = np.zeros((5, 3, 26), np.float32)
    actions = bundle.pursuers.act(obs)
    assert actions.shape == (5, 3, 2) and np.all(np.abs(actions) <= 1.0)


def test_scenario_behaviour_overrides_the_learned_target(tmp_path):
    scenario = load_scenario({"level": 3, "target": {"behaviour": "evader"}})
    bundle = load_policy(write_policy(tmp_path / "pol", resolve_params(scenario)), scenario)
    assert isinstance(target_policy(scenario, bundle), ScriptedEvader)


def test_layout_mismatch_is_refused(tmp_path):
    scenario = load_scenario("level0")
    params = resolve_params(scenario)
    layout = expected_layouts(params)
    layout["uav"][-1] = ["lasers", 8]
    folder = write_policy(tmp_path / "pol", params, layout=layout)
    with pytest.raises(PolicyError, match="observation"):
        load_policy(folder, scenario)


def test_weight_shape_mismatch_is_refused(tmp_path):
    scenario = load_scenario("level0")
    folder = write_policy(tmp_path / "pol", resolve_params(scenario), uav_in=30)
    with pytest.raises(PolicyError, match="takes 30 inputs"):
        load_policy(folder, scenario)


def test_folder_without_card_is_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(PolicyError, match="no card.yaml"):
        load_policy(tmp_path / "empty", load_scenario("level0"))


def test_chase_speed_keeps_the_pursuers_fast_between_approach_and_orbit():
    # Three UAVs flying straight at a target 120 m ahead, nothing else in sight (open lasers).
    params = resolve_params(load_scenario({"preset": "paper-data", "level": 3}))
    obs = np.zeros((1, 3, 26))
    obs[..., 0:2] = 0.5
    obs[..., 2:4] = [20.0 / params.v_max, 0.0]  # heading east at V_min
    obs[..., 4:8] = [0.1, 0.1, 0.9, 0.9]  # teammates far away
    obs[..., 8] = 120.0 / params.diagonal  # target 120 m east: inside approach_distance, outside the orbit
    obs[..., 10:] = 1.0
    braked = ScriptedPursuers(params).act(obs)
    chasing = ScriptedPursuers(params, chase_speed=29.0).act(obs)
    assert (braked[..., 0] <= 0.05).all()  # held at V_min
    assert (chasing[..., 0] > 0.5).all()  # speeding up towards 29 m/s
    np.testing.assert_allclose(chasing[..., 1], braked[..., 1])  # steering unchanged
    obs[..., 8] = 40.0 / params.diagonal  # on the orbit: both brake
    np.testing.assert_allclose(ScriptedPursuers(params, chase_speed=29.0).act(obs), ScriptedPursuers(params).act(obs))


def _flying_the_classic_field(params, distance):
    """One UAV (teammates far, lasers open) flying the classic field's direction, the target due east."""
    radial, along = orbit_field(np.array(distance), 1.05 * params.turn_radius_min)
    obs = np.zeros((1, 3, 26))
    obs[..., 0:2] = 0.5
    obs[..., 2:4] = 20.0 * np.array([-radial, -along]) / params.v_max  # the UAV is west: away = -x, CCW = -y
    obs[..., 4:8] = [0.1, 0.1, 0.9, 0.9]
    obs[..., 8] = distance / params.diagonal
    obs[..., 10:] = 1.0
    return obs


def test_orbit_field_is_unit_and_the_closing_distances_the_docs_quote():
    params = resolve_params(load_scenario({"preset": "paper-data", "level": 3}))
    radius = 1.05 * params.turn_radius_min
    d = np.linspace(1.0, 400.0, 4000)
    for exponent, steep_from in ((2.0, None), (3.0, None), (5.0, 70.0)):
        radial, along = orbit_field(d, radius, exponent, steep_from)
        np.testing.assert_allclose(radial**2 + along**2, 1.0)
    np.testing.assert_allclose(orbit_field(np.array(radius), radius), (0.0, 1.0), atol=1e-12)

    def off_sight_deg(distance, exponent):
        radial, along = orbit_field(np.array(distance), radius, exponent)
        return np.degrees(np.arctan2(along, -radial))

    assert round(float(off_sight_deg(100.0, 2.0))) == 46 and round(float(off_sight_deg(100.0, 3.0))) == 30
    for exponent, low, high in ((2.0, 100.0, 120.0), (3.0, 70.0, 90.0)):
        # where a pursuer at V_min (20 m/s) stops closing on a target fleeing at 15 m/s
        closing = 20.0 * np.cos(np.radians(off_sight_deg(d, exponent))) - 15.0
        stop = d[np.flatnonzero(closing > 0)[0]]
        assert low < stop < high, (exponent, stop)


def test_a_steeper_orbit_field_points_the_pursuer_closer_to_the_target():
    params = resolve_params(load_scenario({"preset": "paper-data", "level": 3}))
    obs = _flying_the_classic_field(params, 110.0)
    on_field = ScriptedPursuers(params).act(obs)
    steeper = ScriptedPursuers(params, orbit_exponent=3.0).act(obs)
    np.testing.assert_allclose(on_field[..., 1], 0.0, atol=1e-9)  # already on its own field: no turn
    assert (steeper[..., 1] > 0.5).all()  # n = 3 turns left, towards the line of sight


def test_orbit_steep_from_keeps_the_classic_field_near_the_orbit():
    params = resolve_params(load_scenario({"preset": "paper-data", "level": 3}))
    classic = ScriptedPursuers(params)
    blended = ScriptedPursuers(params, orbit_exponent=5.0, orbit_steep_from=70.0)
    steep = ScriptedPursuers(params, orbit_exponent=5.0)
    near, far = _flying_the_classic_field(params, 60.0), _flying_the_classic_field(params, 150.0)
    np.testing.assert_allclose(classic.act(near)[..., 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(blended.act(near), classic.act(near), atol=1e-12)  # inside 70 m: the classic field
    assert (steep.act(near)[..., 1] > 0.5).all()  # the plain n = 5 field differs there
    assert (blended.act(far)[..., 1] > 0.5).all()  # 150 m out: steeper, turning towards the target


def test_an_actor_row_gets_the_same_action_wherever_it_sits_in_the_batch():
    """BLAS rounds a matrix product's rows by their place in its blocks; the actor must not."""
    bundle = load_policy("policies/maddpg-cl", load_scenario("level3"))
    actor = bundle.pursuers.actors[0]
    rng = np.random.default_rng(5)
    obs = rng.uniform(-1, 1, (97, actor.input_size)).astype(np.float32)
    alone = np.concatenate([actor(obs[i:i + 1]) for i in range(len(obs))])
    assert np.array_equal(actor(obs), alone)
    for start in (1, 6, 13, 60):
        assert np.array_equal(actor(obs[start:]), alone[start:]), start


def _with_card(folder, **networks):
    card = yaml.safe_load((folder / "card.yaml").read_text())
    card["networks"] = networks
    (folder / "card.yaml").write_text(yaml.safe_dump(card))
    return folder


@pytest.mark.parametrize("networks, needle", [
    ({"pursuer": {"layers": [26, 64, 2]}}, "networks.pursuer.layers: [26, 64, 2] disagrees with the tensors' [26, 16, 2]"),
    ({"pursuer": {"hidden_activation": "gelu"}}, "networks.pursuer.hidden_activation: 'gelu' is not one the harness runs"),
    ({"target": {"output_activation": "sigmoid"}}, "networks.target.output_activation: 'sigmoid' is not one"),
    ({"pursuer": {"dropout": 0.1}}, "networks.pursuer: unknown field 'dropout'"),
    ({"pursuer": ["relu"]}, "networks.pursuer: expected a mapping"),
])
def test_a_card_that_disagrees_with_its_tensors_is_refused_in_one_line(tmp_path, networks, needle):
    scenario = load_scenario("level1")
    folder = _with_card(write_policy(tmp_path / "pol", resolve_params(scenario)), **networks)
    with pytest.raises(PolicyError, match=re.escape(needle)) as error:
        load_policy(folder, scenario)
    assert "\n" not in str(error.value)


def test_the_cards_activations_are_the_ones_flown(tmp_path):
    scenario = load_scenario("level1")
    folder = write_policy(tmp_path / "pol", resolve_params(scenario))
    obs = np.random.default_rng(2).uniform(-1, 1, (7, 3, 26)).astype(np.float32)
    relu = load_policy(folder, scenario).pursuers.act(obs)
    _with_card(folder, pursuer={"layers": [26, 16, 2], "hidden_activation": "tanh", "output_activation": "tanh"})
    actor = load_policy(folder, scenario).pursuers.actors[0]
    w0, b0, w1, b1 = actor.weights[0], actor.biases[0], actor.weights[1], actor.biases[1]
    expected = np.tanh(np.tanh(obs @ w0.T + b0) @ w1.T + b1)
    np.testing.assert_allclose(actor(obs.reshape(21, 26)).reshape(7, 3, 2), expected, atol=1e-6)
    assert not np.allclose(expected, relu)


def test_tensors_no_actor_uses_and_torch_sequential_names_are_refused_with_a_hint(tmp_path):
    scenario = load_scenario("level1")
    folder = write_policy(tmp_path / "pol", resolve_params(scenario))
    tensors = dict(load_file(str(folder / "actors.safetensors")))
    save_file({**tensors, "critic.0.weight": np.zeros((1, 3), np.float32)}, str(folder / "actors.safetensors"))
    with pytest.raises(PolicyError, match=r"tensor 'critic.0.weight' belongs to no network the card's actors name"):
        load_policy(folder, scenario)
    # torch's nn.Sequential(Linear, ReLU, Linear, Tanh).state_dict(): Linear layers at 0 and 2
    sequential = {name.replace("pursuer.1.", "pursuer.2."): value for name, value in tensors.items()}
    save_file(sequential, str(folder / "actors.safetensors"))
    with pytest.raises(PolicyError, match=r"a gap at pursuer.1; the tensors look like a torch nn.Sequential "
                                          r"state_dict \(Linear layers at \[0, 2\]\): rename them pursuer.0, pursuer.1"):
        load_policy(folder, scenario)
    bare = {name.replace("pursuer.1.", "2.").replace("pursuer.0.", "0."): value for name, value in tensors.items()}
    save_file(bare, str(folder / "actors.safetensors"))  # a Sequential saved on its own: 0.weight, 2.weight
    with pytest.raises(PolicyError, match=r"no tensors named 'pursuer.0.weight' for actor 'pursuer'; the tensors "
                                          r"look like a torch nn.Sequential state_dict"):
        load_policy(folder, scenario)


def test_policy_check_runs_the_loaders_checks_alone(tmp_path):
    from typer.testing import CliRunner

    from harness.cli import app

    scenario = load_scenario("level1")
    folder = write_policy(tmp_path / "pol", resolve_params(scenario))
    result = CliRunner().invoke(app, ["policy", "check", str(folder)])
    assert result.exit_code == 0 and "uav_0: numpy MLP [26, 16, 2], relu hidden, tanh output" in result.stdout
    _with_card(folder, pursuer={"layers": [26, 8, 2]})
    result = CliRunner().invoke(app, ["policy", "check", str(folder)])
    assert result.exit_code == 2 and "disagrees with the tensors' [26, 16, 2]" in result.stderr
    assert result.stderr.count("\n") == 1
