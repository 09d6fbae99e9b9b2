"""The plain per-agent MADDPG update, written the way the original MADDPG code is organised: the
reference the batched learner (``harness.train.maddpg``) is tested and benchmarked against."""

from __future__ import annotations


class NaiveMADDPG:
    """The same update written the plain way: one torch.nn module and one Adam per network.

    The reference for ``harness.train.maddpg.MADDPG``: a test checks in float64 that both reach the
    same parameters, and ``harness bench learner`` times both. Initialised by copying the batched
    learner.
    """

    def __init__(self, batched):
        import torch

        from harness.policies.export import torch_mlp

        self.torch = torch
        self.config = batched.config
        self.uav_obs, self.target_obs = batched.uav_obs, batched.target_obs
        self.actor_of = batched.actor_of
        dtype = batched.dtype

        def mlp_from(stack, index, in_size, out_act):
            # The batched net's layers, the first trimmed to the agent's own observation (no padding).
            layers = stack.net_state(index)
            layers[0] = (layers[0][0][:, :in_size], layers[0][1])
            return torch_mlp(layers, out_act, dtype=dtype)

        n_actors = batched.n_actors
        sizes = [self.uav_obs] * (n_actors - 1) + [self.target_obs]
        self.actors = [mlp_from(batched.actors, k, sizes[k], "tanh") for k in range(n_actors)]
        self.actors_target = [mlp_from(batched.actors_target, k, sizes[k], "tanh") for k in range(n_actors)]
        joint = batched.critics.sizes[0]
        self.critics = [mlp_from(batched.critics, i, joint, "linear") for i in range(4)]
        self.critics_target = [mlp_from(batched.critics_target, i, joint, "linear") for i in range(4)]
        cfg = self.config
        self.actor_opts = [torch.optim.Adam(a.parameters(), lr=cfg.actor_lr) for a in self.actors]
        self.critic_opts = [torch.optim.Adam(c.parameters(), lr=cfg.critic_lr) for c in self.critics]

    def _obs_of(self, obs, i):
        return obs[:, i, : (self.target_obs if i == 3 else self.uav_obs)]

    def _joint(self, obs):
        return self.torch.cat([self._obs_of(obs, i) for i in range(4)], dim=1)

    def update(self, batch):
        """Agent by agent, as the original MADDPG code is organised (OpenAI's ``maddpg``): each agent's
        critic and actor have their own loss, backward pass and optimizer, and each agent's update
        evaluates the target actors it needs. Steps are applied after every agent's gradients are in,
        so the result equals the batched update (the test compares them in float64)."""
        torch, cfg = self.torch, self.config
        obs, next_obs, actions = batch["obs"], batch["next_obs"], batch["actions"]
        joint, next_joint = self._joint(obs), self._joint(next_obs)
        flat_actions = actions.reshape(len(actions), -1)
        for opt in self.actor_opts + self.critic_opts:
            opt.zero_grad(set_to_none=True)
        for i in range(4):
            critic = self.critics[i]
            with torch.no_grad():
                next_act = torch.cat([self.actors_target[self.actor_of[j]](self._obs_of(next_obs, j))
                                      for j in range(4)], 1)
                q_next = self.critics_target[i](torch.cat((next_joint, next_act), 1))[:, 0]
                y = cfg.reward_scale * batch["rewards"][:, i] + cfg.gamma * (1 - batch["done"]) * q_next
            q = critic(torch.cat((joint, flat_actions), 1))[:, 0]
            ((q - y) ** 2).mean().backward()
            own = self.actors[self.actor_of[i]](self._obs_of(obs, i))
            mixed = [actions[:, j] if j != i else own for j in range(4)]
            for p in critic.parameters():
                p.requires_grad_(False)
            (-critic(torch.cat([joint] + mixed, 1))[:, 0].mean()).backward()
            for p in critic.parameters():
                p.requires_grad_(True)
        if cfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_([p for a in self.actors for p in a.parameters()], cfg.grad_clip)
            torch.nn.utils.clip_grad_norm_([p for c in self.critics for p in c.parameters()], cfg.grad_clip)
        for opt in self.actor_opts + self.critic_opts:
            opt.step()
        with torch.no_grad():
            for nets, targets in ((self.actors, self.actors_target), (self.critics, self.critics_target)):
                for net, target in zip(nets, targets):
                    for p, tp in zip(net.parameters(), target.parameters()):
                        tp.lerp_(p, cfg.tau)


def random_batch(learner, batch_size: int, generator):
    """A replay-like batch of random tensors in the learner's shapes (for benchmarks and tests)."""
    import torch

    def rand(*shape):
        return torch.rand(*shape, generator=generator, dtype=learner.dtype) * 2 - 1

    obs, next_obs = rand(batch_size, 4, learner.obs_pad), rand(batch_size, 4, learner.obs_pad)
    obs[:, 3, learner.target_obs:] = 0.0  # the target's padding is always zero
    next_obs[:, 3, learner.target_obs:] = 0.0
    return {"obs": obs, "next_obs": next_obs, "actions": rand(batch_size, 4, 2), "rewards": rand(batch_size, 4),
            "done": (torch.rand(batch_size, generator=generator) < 0.05).to(learner.dtype)}
