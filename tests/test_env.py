import json

import numpy as np
from pettingzoo.test import parallel_api_test

import harness
from harness.policies.actors import load_policy
from harness.rollout.runner import run_episodes
from harness.world.scenario import load_scenario


def test_parallel_api_level3():
    parallel_api_test(harness.make_env("level3", seed=1), num_cycles=200)


def test_parallel_api_fixed_geometry_from_a_loaded_scenario():
    parallel_api_test(harness.make_env(load_scenario("pinch-gap")), num_cycles=100)


def test_agents_and_spaces():
    env = harness.make_env("level1")
    assert env.possible_agents == ["uav_0", "uav_1", "uav_2", "target"]
    assert env.observation_space("uav_0").shape == (26,)
    assert env.observation_space("target").shape == (23,)
    assert env.action_space("uav_2").shape == (2,)
    obs, infos = env.reset(seed=5)
    assert all(env.observation_space(a).contains(obs[a]) for a in env.agents)


def test_episode_ends_for_all_agents_with_a_cause():
    env = harness.make_env("level0", seed=3)
    env.reset()
    for _ in range(200):
        actions = {a: np.array([0.0, 1.0], np.float32) for a in env.agents}  # everyone circles
        obs, rewards, term, trunc, infos = env.step(actions)
        if not env.agents:
            break
    assert not env.agents
    cause = infos["uav_0"]["cause"]
    assert cause in {"timeout", "teammate", "target", "wall", "success"}
    assert trunc["uav_0"] == (cause == "timeout") and term["uav_0"] == (cause != "timeout")


def test_same_seed_same_episode_bitwise():
    def roll(seed):
        env = harness.make_env("level3")
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(0)
        trace = [np.concatenate(list(obs.values()))]
        while env.agents:
            obs, rewards, *_ = env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
            trace.append(np.concatenate(list(obs.values()) + [np.array(list(rewards.values()), np.float32)]))
        return np.concatenate(trace)

    a, b, c = roll(11), roll(11), roll(12)
    assert a.tobytes() == b.tobytes()
    assert a.shape != c.shape or a.tobytes() != c.tobytes()


def test_evaluation_is_bitwise_deterministic_and_batch_independent():
    scenario = load_scenario("level3")
    bundle = load_policy("scripted", scenario)
    first = run_episodes(scenario, bundle, 24, seed=100, batch=8)
    again = run_episodes(scenario, bundle, 24, seed=100, batch=8)
    other_batch = run_episodes(scenario, bundle, 24, seed=100, batch=24)
    assert json.dumps(first) == json.dumps(again) == json.dumps(other_batch)
    assert json.dumps(first) != json.dumps(run_episodes(scenario, bundle, 24, seed=101, batch=8))


def test_episode_replays_alone_from_its_seed():
    scenario = load_scenario("level2")
    bundle = load_policy("scripted", scenario)
    many = run_episodes(scenario, bundle, 6, seed=40)
    alone = run_episodes(scenario, bundle, 1, seed=many[4]["seed"])
    assert {**alone[0], "episode": 4} == many[4]
