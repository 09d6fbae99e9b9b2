"""The batched learner against the plain per-agent reference, and the training loop's contracts."""

import numpy as np
import pytest
import torch

from harness.train.curriculum import Curriculum, CurriculumConfig
from harness.train.maddpg import MADDPG, MADDPGConfig, ReplayBuffer
from harness.train.reference import NaiveMADDPG, random_batch


@pytest.mark.parametrize("shared", [True, False])
def test_batched_update_equals_naive_update_in_float64(shared):
    config = MADDPGConfig(hidden=(16, 16), batch_size=32, shared_pursuer_actor=shared, grad_clip=0.5)
    batched = MADDPG((26, 23), config, seed=3, dtype=torch.float64)
    naive = NaiveMADDPG(batched)
    gen = torch.Generator().manual_seed(1)
    for _ in range(5):
        batch = random_batch(batched, config.batch_size, gen)
        batched.update(batch)
        naive.update(batch)
    for k in range(batched.n_actors):
        in_size = 23 if k == batched.n_actors - 1 else 26
        for layer, (w, b) in enumerate(zip(batched.actors.weights, batched.actors.biases)):
            linear = naive.actors[k][2 * layer]
            rows = in_size if layer == 0 else w.shape[1]
            torch.testing.assert_close(w[k, :rows].T, linear.weight.detach(), rtol=1e-9, atol=1e-11)
            torch.testing.assert_close(b[k, 0], linear.bias.detach(), rtol=1e-9, atol=1e-11)
    for i in range(4):
        for layer, w in enumerate(batched.critics.weights):
            torch.testing.assert_close(w[i].T, naive.critics[i][2 * layer].weight.detach(), rtol=1e-9, atol=1e-11)
        for layer, w in enumerate(batched.critics_target.weights):
            torch.testing.assert_close(w[i].T, naive.critics_target[i][2 * layer].weight.detach(), rtol=1e-9,
                                       atol=1e-11)
    # Something did change: the comparison is not between two untouched copies.
    fresh = MADDPG((26, 23), config, seed=3, dtype=torch.float64)
    assert not torch.allclose(fresh.critics.weights[0], batched.critics.weights[0])


def test_target_padding_columns_stay_zero_in_effect():
    config = MADDPGConfig(hidden=(8, 8), batch_size=16)
    learner = MADDPG((26, 23), config, seed=0)
    gen = torch.Generator().manual_seed(0)
    before = learner.actors.weights[0][1, 23:].clone()
    for _ in range(3):
        learner.update(random_batch(learner, 16, gen))
    torch.testing.assert_close(learner.actors.weights[0][1, 23:], before)  # padding inputs are always zero


def test_anchor_pulls_the_pursuers_to_the_teacher_and_a_frozen_target_stays():
    config = MADDPGConfig(hidden=(16, 16), batch_size=64, actor_lr=1e-2, anchor_weight=10.0)
    learner = MADDPG((26, 23), config, seed=0)
    gen = torch.Generator().manual_seed(0)
    batch = random_batch(learner, 64, gen)
    batch["expert"] = torch.full((64, 4, 2), 0.5)
    target_before = [w[1].clone() for w in learner.actors.weights]
    gap = lambda: float((learner._act(learner.actors, batch["obs"])[:, :3] - 0.5).abs().mean())  # noqa: E731
    start = gap()
    for _ in range(60):
        learner.update(batch, train_target_actor=False)
    assert gap() < 0.3 * start  # the pursuers moved to the teacher's action
    for before, w in zip(target_before, learner.actors.weights):
        torch.testing.assert_close(w[1], before)  # the target's actor was left alone


@pytest.mark.parametrize("clone_target", [True, False])
def test_behaviour_clone_fits_the_target_only_when_asked(clone_target):
    learner = MADDPG((26, 23), MADDPGConfig(hidden=(16, 16)), seed=0)
    gen = torch.Generator().manual_seed(0)
    obs = random_batch(learner, 256, gen)["obs"]
    actions = torch.full((256, 4, 2), 0.5)
    target_before = [w[1].clone() for w in learner.actors.weights]
    gap = lambda: (learner._act(learner.actors, obs) - 0.5).abs().mean(dim=(0, 2))  # noqa: E731
    start = gap()
    learner.behaviour_clone(obs, actions, epochs=60, batch_size=64, generator=gen, clone_target=clone_target)
    assert (gap()[:3] < 0.5 * start[:3]).all()  # the pursuers learned the demonstration
    if clone_target:
        assert gap()[3] < 0.5 * start[3]
    else:
        for before, w in zip(target_before, learner.actors.weights):
            assert torch.equal(w[1], before)  # the target's actor kept its initial weights exactly


@pytest.mark.parametrize("shared", [True, False])
def test_a_narrower_target_actor_learns_as_that_mlp_and_exports_its_own_shapes(shared):
    config = MADDPGConfig(hidden=(16, 16), actor_hidden=(24, 20), target_actor_hidden=(8, 6), batch_size=32,
                          shared_pursuer_actor=shared, actor_lr=1e-2)
    learner = MADDPG((26, 23), config, seed=0)
    gen = torch.Generator().manual_seed(0)
    batch = random_batch(learner, 32, gen)
    learner.behaviour_clone(batch["obs"], torch.full((32, 4, 2), 0.5), epochs=3, batch_size=16, generator=gen)
    start = [w.detach().clone() for w in learner.actors.weights]
    for _ in range(5):
        learner.update(random_batch(learner, 32, gen))
    t = learner.n_actors - 1
    w, b = learner.actors.weights, learner.actors.biases
    extra_units = [w[0][t, :, 8:], b[0][t, :, 8:], w[1][t, 8:], w[1][t, :, 6:], b[1][t, :, 6:], w[2][t, 6:]]
    assert not any(part.any() for part in extra_units)  # still exactly zero after cloning and updates
    assert not torch.equal(start[0][t], learner.actors.weights[0][t])  # the target did learn
    nets = learner.actor_nets()
    assert [w.shape for w, _ in nets["target"]] == [(8, 23), (6, 8), (2, 6)]
    pursuer = nets["pursuer"] if shared else nets["uav_0"]
    assert [w.shape for w, _ in pursuer] == [(24, 26), (20, 24), (2, 20)]
    # The exported narrow net gives the stacked learner's target actions.
    obs = batch["obs"]
    x = obs[:, 3, :23].numpy()
    for k, (w, b) in enumerate(nets["target"]):
        x = x @ w.T + b
        x = np.maximum(x, 0.0) if k < 2 else np.tanh(x)
    np.testing.assert_allclose(x, learner.act(obs.numpy())[:, 3], atol=1e-5)
    with pytest.raises(ValueError, match="target_actor_hidden"):
        MADDPG((26, 23), MADDPGConfig(actor_hidden=(24, 20), target_actor_hidden=(32, 6)), seed=0)


def test_replay_buffer_wraps_around():
    buffer = ReplayBuffer(5, 4, np.random.default_rng(0))
    for k in range(3):
        obs = np.full((2, 4, 4), k, np.float32)
        buffer.add(obs, np.zeros((2, 4, 2)), np.full((2, 4), k), obs + 1, np.zeros(2), np.full((2, 4, 2), k))
    assert buffer.size == 5 and buffer.cursor == 1
    assert buffer.rewards[0, 0] == 2 and buffer.rewards[1, 0] == 0
    assert buffer.expert[0, 0, 0] == 2 and buffer.expert[1, 0, 0] == 0  # labels travel with their states
    sample = buffer.sample(7)
    assert sample["obs"].shape == (7, 4, 4)


def test_curriculum_dual_condition():
    cur = Curriculum(CurriculumConfig(rule="project", window=10, threshold=0.8, min_episodes=20, min_steps=1000,
                                      max_episodes=100))
    assert not cur.record([True] * 15, 5000)  # window full and rate 1.0, but only 15 episodes
    assert cur.record([True] * 5, 10)  # 20 episodes, enough steps
    assert cur.level == 1 and cur.history == [(0, 20, 5010, False)]
    assert not cur.record([True] * 30, 500)  # not enough steps in the new level
    cur.record([False] * 3, 600)
    assert cur.success_rate == pytest.approx(0.7) and cur.level == 1
    assert not cur.record([False] * 66, 10_000)  # 99 episodes, far below the threshold
    assert cur.record([False], 10) and cur.history[-1] == (1, 100, 11_110, True)  # forced at max_episodes
