"""The pursuers' fixed input features: values, frame invariance, numpy = torch, and the card's checks."""

import numpy as np
import pytest
import torch
import yaml

from harness.policies.actors import PolicyError, load_policy
from harness.policies.features import feature_count, teammates_in_heading_frame, with_features
from harness.world.scenario import load_scenario, resolve_params
from tests.test_policy import write_policy

ARENA = (1000.0, 1000.0)


def observation(own, velocity, mates):
    obs = np.zeros(26, np.float32)
    obs[0:2] = np.asarray(own) / 1000.0
    obs[2:4] = np.asarray(velocity) / 32.0
    obs[4:8] = np.asarray(mates, dtype=float).ravel() / 1000.0
    return obs


def test_a_teammate_ahead_and_one_on_the_left():
    # Flying +x; teammate 1 10 m dead ahead, teammate 2 20 m to the left; L = 50 m.
    obs = observation((500, 500), (20, 0), [(510, 500), (500, 520)])
    f = teammates_in_heading_frame(obs, ARENA, 50.0, np)
    forward, left, near, side = f[0:2], f[2:4], f[4:6], f[6:8]
    np.testing.assert_allclose(forward, [np.tanh(0.2), 0.0], atol=1e-5)
    np.testing.assert_allclose(left, [0.0, np.tanh(0.4)], atol=1e-5)
    np.testing.assert_allclose(near, [0.8, 0.6], atol=1e-5)
    np.testing.assert_allclose(side, [0.0, 0.6], atol=1e-5)  # closeness x sin(bearing): +1 on the left
    far = teammates_in_heading_frame(observation((500, 500), (20, 0), [(600, 500), (500, 300)]), ARENA, 50.0, np)
    assert np.all(far[4:8] == 0.0)  # beyond L: not close


def test_the_features_turn_with_the_uav():
    rng = np.random.default_rng(1)
    own = np.array([400.0, 600.0])
    velocity, offsets = rng.normal(0, 15, 2), rng.normal(0, 25, (2, 2))
    base = teammates_in_heading_frame(observation(own, velocity, own + offsets), ARENA, 50.0, np)
    for angle in (0.7, 2.0, -2.9):
        rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        turned = observation(own, rot @ velocity, own + offsets @ rot.T)
        np.testing.assert_allclose(teammates_in_heading_frame(turned, ARENA, 50.0, np), base, atol=1e-4)


def test_numpy_and_torch_agree_and_names_are_checked():
    obs = np.random.default_rng(2).uniform(0, 1, (7, 3, 26)).astype(np.float32)
    obs[..., 4:8] = obs[..., 0:2].repeat(2, axis=-1) + 0.02  # close teammates, so every feature is live
    a = with_features(obs, "teammates-heading-frame", ARENA, 50.0, np)
    b = with_features(torch.from_numpy(obs), "teammates-heading-frame", ARENA, 50.0, torch).numpy()
    assert a.shape == (7, 3, 34) and np.array_equal(a[..., :26], obs)
    np.testing.assert_allclose(a, b, atol=1e-6)
    assert with_features(obs, None, ARENA, 50.0, np) is obs and feature_count(None) == 0
    with pytest.raises(ValueError, match="unknown actor feature set"):
        feature_count("telepathy")


@pytest.mark.parametrize("spec, message", [
    ({"name": "telepathy", "arena": [1000, 1000], "length_scale": 50}, "unknown actor feature set"),
    ({"name": "teammates-heading-frame", "arena": [2000, 1000], "length_scale": 50}, "arena"),
    ({"name": "teammates-heading-frame", "arena": [1000, 1000], "length_scale": -1}, "length_scale"),
    ({"name": "teammates-heading-frame"}, "expected a mapping"),
])
def test_a_card_with_bad_features_is_refused(tmp_path, spec, message):
    scenario = load_scenario("level0")
    folder = write_policy(tmp_path / "pol", resolve_params(scenario), uav_in=34)
    card = yaml.safe_load((folder / "card.yaml").read_text())
    card["networks"] = {"pursuer": {"features": spec}}
    (folder / "card.yaml").write_text(yaml.safe_dump(card))
    with pytest.raises(PolicyError, match=f"networks.pursuer.features: .*{message}"):
        load_policy(folder, scenario)


def test_a_card_with_features_loads_and_takes_the_observation(tmp_path):
    scenario = load_scenario("level0")
    folder = write_policy(tmp_path / "pol", resolve_params(scenario), uav_in=34)
    card = yaml.safe_load((folder / "card.yaml").read_text())
    card["networks"] = {"pursuer": {"features": {"name": "teammates-heading-frame", "arena": [1000, 1000],
                                                 "length_scale": 50}}}
    (folder / "card.yaml").write_text(yaml.safe_dump(card))
    bundle = load_policy(folder, scenario)
    assert bundle.pursuers.act(np.zeros((4, 3, 26), np.float32)).shape == (4, 3, 2)
