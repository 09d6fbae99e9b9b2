"""MADDPG (Lowe et al. 2017) as the paper uses it (Table 2, Algorithm 1), batched for speed.

Decentralised actors act on their own observation; each agent has a centralised critic on all
observations and all actions; target networks follow by soft updates (tau); the target (multirotor)
is trained adversarially with its own reward. The networks of all agents are stacked into batched
weights, so one ``baddbmm`` per layer evaluates every critic (and every actor) at once, and one Adam
step updates everything.

Agents: the three pursuers share one actor by default (``shared_pursuer_actor``; a named departure
from the paper: capture needs all three pursuers, so with three independent actors one actor stuck
circling in place removes the whole success signal); the target has its own. Observations of the
target (23) are zero-padded to the pursuers' size (26) so that the actors stack.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import torch

from harness.policies.features import feature_count, with_features
from harness.train.config import MADDPGConfig, check_target_actor_hidden

N_AGENTS = 4  # uav_0, uav_1, uav_2, target
N_PURSUERS = 3


class StackedMLP(torch.nn.Module):
    """``n`` MLPs of the same shape evaluated together: input (n, B, in) -> (n, B, out).

    Weights are stored as (n, in, out) so that a layer is ``baddbmm(bias, x, weight)``. Initialised
    like ``torch.nn.Linear`` (uniform in +-1/sqrt(fan_in)), each net from the given generator.
    """

    def __init__(self, n: int, sizes: list[int], out_activation: str, generator: torch.Generator,
                 dtype: torch.dtype = torch.float32):
        super().__init__()
        self.n, self.sizes, self.out_activation = n, list(sizes), out_activation
        self.weights = torch.nn.ParameterList()
        self.biases = torch.nn.ParameterList()
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
            bound = 1.0 / math.sqrt(fan_in)
            w = (torch.rand(n, fan_in, fan_out, generator=generator, dtype=dtype) * 2 - 1) * bound
            b = (torch.rand(n, 1, fan_out, generator=generator, dtype=dtype) * 2 - 1) * bound
            self.weights.append(torch.nn.Parameter(w))
            self.biases.append(torch.nn.Parameter(b))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.from_first_layer(torch.baddbmm(self.biases[0], x, self.weights[0]))

    def from_first_layer(self, pre: torch.Tensor) -> torch.Tensor:
        """The rest of the nets, given the first layer's pre-activation (n, B, hidden)."""
        x = pre
        for w, b in zip(self.weights[1:], self.biases[1:]):
            x = torch.baddbmm(b, torch.relu(x), w)
        return torch.tanh(x) if self.out_activation == "tanh" else x

    def forward_one(self, index: int, x: torch.Tensor) -> torch.Tensor:
        """Net ``index`` alone on x (B, in): for nets that see different row counts."""
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = torch.addmm(b[index, 0], x, w[index])
            if k < last:
                x = torch.relu(x)
        return torch.tanh(x) if self.out_activation == "tanh" else x

    def net_state(self, index: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Layer (weight (out, in), bias (out,)) arrays of net ``index``, as torch.nn.Linear stores them."""
        return [(w[index].detach().T.contiguous().cpu().numpy(), b[index, 0].detach().cpu().numpy())
                for w, b in zip(self.weights, self.biases)]


class MADDPG:
    """The learner: stacked actors and critics, their targets, one Adam over everything.

    Parameters
    ----------
    obs_sizes : (int, int)
        Pursuer and target observation sizes (26, 23).
    config : MADDPGConfig
    seed : int
        Seeds the initial weights.
    """

    def __init__(self, obs_sizes: tuple[int, int], config: MADDPGConfig, seed: int = 0,
                 dtype: torch.dtype = torch.float32, arena: tuple[float, float] = (1000.0, 1000.0)):
        self.config, self.dtype, self.arena = config, dtype, (float(arena[0]), float(arena[1]))
        self.uav_obs, self.target_obs = obs_sizes
        self.obs_pad = max(obs_sizes)
        # The actors' input: the padded observation, plus the pursuers' features (zeros for the target).
        self.n_features = feature_count(config.actor_features)
        self.actor_in = self.obs_pad + self.n_features
        self.joint_obs = N_PURSUERS * self.uav_obs + self.target_obs
        gen = torch.Generator().manual_seed(seed)
        h = list(config.hidden)
        ha = list(config.actor_hidden) if config.actor_hidden is not None else h
        self.n_actors = 2 if config.shared_pursuer_actor else N_AGENTS
        # actor k for agent i: pursuers -> 0 (shared) or i; target -> last
        self.actor_of = [0, 0, 0, 1] if config.shared_pursuer_actor else [0, 1, 2, 3]
        self.actors = StackedMLP(self.n_actors, [self.actor_in, *ha, 2], "tanh", gen, dtype)
        self.critics = StackedMLP(N_AGENTS, [self.joint_obs + 2 * N_AGENTS, *h, 1], "linear", gen, dtype)
        self.actors_target = StackedMLP(self.n_actors, [self.actor_in, *ha, 2], "tanh", gen, dtype)
        self.critics_target = StackedMLP(N_AGENTS, [self.joint_obs + 2 * N_AGENTS, *h, 1], "linear", gen, dtype)
        self.target_actor_sizes = self._narrow_target_actor(ha)
        self.actors_target.load_state_dict(self.actors.state_dict())
        self.critics_target.load_state_dict(self.critics.state_dict())
        for p in (*self.actors_target.parameters(), *self.critics_target.parameters()):
            p.requires_grad_(False)
        self.optimizer = torch.optim.Adam(
            [{"params": list(self.actors.parameters()), "lr": config.actor_lr},
             {"params": list(self.critics.parameters()), "lr": config.critic_lr}],
            foreach=True)
        self.updates = 0
        weights = [config.anchor_weight] * N_PURSUERS + [config.target_anchor_weight]
        self._anchor_weights = torch.tensor(weights, dtype=dtype)  # per agent, for the actor loss
        # Per-agent selection of its own action slot, for the actor loss.
        self._own_slot = torch.eye(N_AGENTS, dtype=dtype).view(N_AGENTS, 1, N_AGENTS, 1)

    def _narrow_target_actor(self, pursuer_hidden: list[int]) -> list[int]:
        """Make the target's net in the stacked actors ``target_actor_hidden`` wide; its layer sizes.

        The units beyond those sizes get zero weights and bias and a gradient mask, so Adam never
        moves them (zero gradient, zero moments) and the net computes exactly the narrower MLP.
        """
        wanted = self.config.target_actor_hidden
        sizes = [self.actor_in, *pursuer_hidden, 2]
        if wanted is None:
            return sizes
        wanted = list(wanted)
        check_target_actor_hidden(wanted, pursuer_hidden)
        target, sizes = self.n_actors - 1, [self.actor_in, *wanted, 2]
        with torch.no_grad():
            for k, (w, b) in enumerate(zip(self.actors.weights, self.actors.biases)):
                w_mask, b_mask = torch.ones_like(w), torch.ones_like(b)
                w_mask[target, sizes[k]:, :] = 0.0
                w_mask[target, :, sizes[k + 1]:] = 0.0
                b_mask[target, :, sizes[k + 1]:] = 0.0
                for param, mask in ((w, w_mask), (b, b_mask)):
                    param.mul_(mask)
                    param.register_hook(lambda grad, mask=mask: grad * mask)
        return sizes

    # ---- acting ---------------------------------------------------------------------------------

    def _actor_input(self, obs: torch.Tensor) -> torch.Tensor:
        """obs (B, 4, pad) -> (B, 4, actor_in): the pursuers' features appended, zeros for the target."""
        if not self.n_features:
            return obs
        pursuers = with_features(obs[:, :N_PURSUERS, : self.uav_obs], self.config.actor_features, self.arena,
                                 self.config.actor_feature_length, torch)
        target = torch.cat((obs[:, N_PURSUERS:], obs.new_zeros(obs.shape[0], 1, self.n_features)), dim=-1)
        return torch.cat((pursuers, target), dim=1)

    def feature_spec(self) -> Optional[dict]:
        """What the card records of the pursuers' input features (None without them)."""
        if not self.n_features:
            return None
        return {"name": self.config.actor_features, "arena": list(self.arena),
                "length_scale": self.config.actor_feature_length}

    def _act(self, actors: StackedMLP, obs: torch.Tensor) -> torch.Tensor:
        """obs (B, 4, pad) -> actions (B, 4, 2) through each agent's actor."""
        batch = obs.shape[0]
        obs = self._actor_input(obs)
        if self.config.shared_pursuer_actor:
            # The shared net sees 3B rows, the target's B: two chains rather than padded stacking.
            pursuers = actors.forward_one(0, obs[:, :N_PURSUERS].reshape(batch * N_PURSUERS, self.actor_in))
            target = actors.forward_one(1, obs[:, N_PURSUERS])
            return torch.cat((pursuers.view(batch, N_PURSUERS, 2), target[:, None]), dim=1)
        return actors(obs.transpose(0, 1)).transpose(0, 1)

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions (N, 4, 2) for padded numpy observations (N, 4, pad)."""
        return self._act(self.actors, torch.as_tensor(obs, dtype=self.dtype)).numpy()

    # ---- learning -------------------------------------------------------------------------------

    def _obs_part(self, critics: StackedMLP, joint_obs: torch.Tensor) -> torch.Tensor:
        """First-layer pre-activation from the observations, bias included: one GEMM for all critics."""
        j, h = self.joint_obs, critics.weights[0].shape[2]
        w = critics.weights[0][:, :j].permute(1, 0, 2).reshape(j, N_AGENTS * h)
        out = (joint_obs @ w).view(-1, N_AGENTS, h).transpose(0, 1)
        return out + critics.biases[0]

    def _q(self, critics: StackedMLP, joint_obs: torch.Tensor, actions: torch.Tensor,
           obs_part: torch.Tensor | None = None) -> torch.Tensor:
        """joint_obs (B, J) and actions (4, B, 4, 2) per critic -> Q (4, B).

        The critics' first layer is split: its observation part is shared by every action set fed to
        the same critics (``obs_part``), so the actor loss does not recompute it.
        """
        if obs_part is None:
            obs_part = self._obs_part(critics, joint_obs)
        flat = actions.reshape(N_AGENTS, joint_obs.shape[0], -1)
        pre = torch.baddbmm(obs_part, flat, critics.weights[0][:, self.joint_obs:])
        return critics.from_first_layer(pre)[..., 0]

    def joint(self, obs: torch.Tensor) -> torch.Tensor:
        """(B, 4, pad) -> (B, J): the pursuers' 26 each, then the target's 23."""
        return torch.cat((obs[:, :N_PURSUERS].reshape(obs.shape[0], -1), obs[:, N_PURSUERS, : self.target_obs]), 1)

    def update(self, batch: dict[str, torch.Tensor], train_actor: bool = True,
               train_target_actor: bool = True) -> dict[str, float]:
        """One MADDPG update from a sampled batch.

        ``batch``: obs, next_obs (B, 4, pad); actions (B, 4, 2); rewards (B, 4); done (B,) (1 where
        the episode terminated, not where it was truncated); optionally expert (B, 4, 2), the
        teacher's actions at ``obs``, for the anchor term. With ``train_actor`` False only the critics
        learn (the warm-up after imitation, so that the first actor steps follow a fitted critic). With
        ``train_target_actor`` False the target's actor is left as it is (at levels where the target
        cannot move its actions change nothing, and its actor would drift on noise).
        """
        cfg = self.config
        obs, next_obs, actions = batch["obs"], batch["next_obs"], batch["actions"]
        joint, next_joint = self.joint(obs), self.joint(next_obs)
        with torch.no_grad():
            next_actions = self._act(self.actors_target, next_obs)
            q_next = self._q(self.critics_target, next_joint, next_actions.expand(N_AGENTS, *next_actions.shape))
            y = cfg.reward_scale * batch["rewards"].T + cfg.gamma * (1.0 - batch["done"])[None] * q_next
        obs_part = self._obs_part(self.critics, joint)
        q = self._q(self.critics, joint, actions.expand(N_AGENTS, *actions.shape), obs_part)
        critic_loss = ((q - y) ** 2).mean(dim=1).sum()

        if train_actor:
            own = self._act(self.actors, obs)  # (B, 4, 2)
            mixed = actions[None] * (1.0 - self._own_slot) + own[None] * self._own_slot  # (4, B, 4, 2)
            for p in self.critics.parameters():
                p.requires_grad_(False)
            q_own = self._q(self.critics, joint, mixed, obs_part.detach())
            if "expert" in batch and bool((self._anchor_weights > 0).any()):
                scale = q_own.abs().mean(dim=1).detach().clamp_min(1e-3)
                imitation = ((own - batch["expert"]) ** 2).mean(dim=(0, 2))  # (4,)
                per_agent = -q_own.mean(dim=1) / scale + self._anchor_weights * imitation
            else:
                per_agent = -q_own.mean(dim=1)
            actor_loss = per_agent[:N_PURSUERS].sum() + (per_agent[N_PURSUERS] if train_target_actor else 0.0)
            for p in self.critics.parameters():
                p.requires_grad_(True)
        else:
            actor_loss = torch.zeros((), dtype=self.dtype)

        self.optimizer.zero_grad(set_to_none=True)
        (critic_loss + actor_loss).backward()
        if cfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(self.actors.parameters(), cfg.grad_clip, foreach=True)
            torch.nn.utils.clip_grad_norm_(self.critics.parameters(), cfg.grad_clip, foreach=True)
        self.optimizer.step()
        self.soft_update()
        self.updates += 1
        return {"critic_loss": critic_loss.detach(), "actor_loss": actor_loss.detach()}

    @torch.no_grad()
    def soft_update(self) -> None:
        tau = self.config.tau
        for net, target in ((self.actors, self.actors_target), (self.critics, self.critics_target)):
            torch._foreach_lerp_(list(target.parameters()), list(net.parameters()), tau)

    def behaviour_clone(self, obs: torch.Tensor, actions: torch.Tensor, epochs: int, batch_size: int,
                        generator: torch.Generator, lr: float = 1e-3, clone_target: bool = True) -> float:
        """Fit the actors to demonstrations (obs (n, 4, pad), actions (n, 4, 2)) by mean squared error.

        The imitation warm start (a named departure: the paper lists imitation as future work). The
        learning rate follows a cosine from ``lr`` to zero over the epochs (the last steps refine the
        fit instead of jittering around it). With ``clone_target`` False only the pursuers are fitted
        and the target's actor keeps its initial weights (its loss term is left out, so Adam never
        moves it). Returns the final epoch's loss over the fitted agents; target actors are synced
        afterwards.
        """
        fitted = slice(None) if clone_target else slice(0, N_PURSUERS)
        optimizer = torch.optim.Adam(self.actors.parameters(), lr=lr)
        steps = epochs * math.ceil(obs.shape[0] / batch_size)
        schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, max(steps, 1))
        loss_value = float("nan")
        for _ in range(epochs):
            order = torch.randperm(obs.shape[0], generator=generator)
            total, count = 0.0, 0
            for start in range(0, obs.shape[0], batch_size):
                idx = order[start:start + batch_size]
                loss = ((self._act(self.actors, obs[idx])[:, fitted] - actions[idx][:, fitted]) ** 2).mean()
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
                schedule.step()
                total, count = total + float(loss.detach()) * len(idx), count + len(idx)
            loss_value = total / count
        self.actors_target.load_state_dict(self.actors.state_dict())
        return loss_value

    # ---- state ----------------------------------------------------------------------------------

    def tensors(self) -> dict[str, torch.Tensor]:
        """Every tensor of the learner, optimizer moments included, for a checkpoint."""
        out = {}
        for name, module in self._modules():
            for key, value in module.state_dict().items():
                out[f"{name}.{key}"] = value.detach().clone()
        for k, p in enumerate(p for group in self.optimizer.param_groups for p in group["params"]):
            state = self.optimizer.state.get(p, {})
            for key in ("exp_avg", "exp_avg_sq", "step"):
                if key in state:
                    out[f"adam.{k}.{key}"] = state[key].detach().clone().reshape(-1) if key == "step" \
                        else state[key].detach().clone()
        return out

    def _modules(self) -> list[tuple[str, StackedMLP]]:
        return [("actors", self.actors), ("critics", self.critics), ("actors_target", self.actors_target),
                ("critics_target", self.critics_target)]

    def load_tensors(self, tensors: dict[str, torch.Tensor]) -> None:
        for name, module in self._modules():
            module.load_state_dict({key[len(name) + 1:]: value for key, value in tensors.items()
                                    if key.startswith(name + ".")})
        for k, p in enumerate(p for group in self.optimizer.param_groups for p in group["params"]):
            if f"adam.{k}.exp_avg" in tensors:
                self.optimizer.state[p] = {"step": tensors[f"adam.{k}.step"].reshape(()).clone(),
                                           "exp_avg": tensors[f"adam.{k}.exp_avg"].clone(),
                                           "exp_avg_sq": tensors[f"adam.{k}.exp_avg_sq"].clone()}

    def actor_nets(self) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
        """The actors to ship: {"pursuer": layers} (or uav_0..2) and {"target": layers}."""
        if self.config.shared_pursuer_actor:
            nets = {"pursuer": self.actors.net_state(0)}
        else:
            nets = {f"uav_{i}": self.actors.net_state(i) for i in range(N_PURSUERS)}
        sizes = self.target_actor_sizes
        sizes = [self.target_obs, *sizes[1:]]  # the padding's columns (and any narrowed units) are dropped
        nets["target"] = [(w[: sizes[k + 1], : sizes[k]].copy(), b[: sizes[k + 1]].copy())
                          for k, (w, b) in enumerate(self.actors.net_state(self.n_actors - 1))]
        return nets


@dataclass
class ReplayBuffer:
    """Preallocated ring buffer of joint transitions (float32)."""

    capacity: int
    obs_pad: int
    generator: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))

    def __post_init__(self) -> None:
        c = self.capacity
        self.obs = np.zeros((c, N_AGENTS, self.obs_pad), np.float32)
        self.next_obs = np.zeros((c, N_AGENTS, self.obs_pad), np.float32)
        self.actions = np.zeros((c, N_AGENTS, 2), np.float32)
        self.rewards = np.zeros((c, N_AGENTS), np.float32)
        self.done = np.zeros(c, np.float32)
        self.expert = np.zeros((c, N_AGENTS, 2), np.float32)  # the scripted teacher's actions at obs
        self.size = 0
        self.cursor = 0

    FIELDS = ("obs", "next_obs", "actions", "rewards", "done", "expert")

    def add(self, obs, actions, rewards, next_obs, done, expert) -> None:
        """Append transitions; ``expert`` holds the teacher's actions at ``obs`` (the anchor's labels)."""
        n = len(obs)
        idx = (self.cursor + np.arange(n)) % self.capacity
        self.obs[idx], self.actions[idx], self.rewards[idx] = obs, actions, rewards
        self.next_obs[idx], self.done[idx] = next_obs, done
        self.expert[idx] = expert
        self.cursor = int((self.cursor + n) % self.capacity)
        self.size = int(min(self.size + n, self.capacity))

    def sample(self, batch_size: int, dtype: torch.dtype = torch.float32) -> dict[str, torch.Tensor]:
        idx = self.generator.integers(0, self.size, size=batch_size)
        return {name: torch.as_tensor(getattr(self, name)[idx], dtype=dtype) for name in self.FIELDS}

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name)[: self.size] for name in self.FIELDS}

    def load_arrays(self, arrays: dict[str, np.ndarray], cursor: int) -> None:
        n = len(arrays["done"])
        for name, value in arrays.items():
            getattr(self, name)[:n] = value
        self.size, self.cursor = n, cursor
