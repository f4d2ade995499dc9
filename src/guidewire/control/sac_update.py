"""A leaner SAC gradient update: stable-baselines3's ``SAC.train``, bit for bit, with less framework work.

On this task's small networks an update is mostly fixed cost per operation (module calls, distribution
objects and their argument checks, autograd nodes), not arithmetic (README, Training). The mixin
``LeanSACUpdate`` computes the same losses with the same tensor operations in the same order, and skips
work whose result is thrown away:

- the actor loss's backward pass stops at the critics' inputs: SB3 also computes the critics' weight
  gradients there, and the next critic update discards them (``zero_grad`` sets them to ``None``);
- the target networks' Polyak update is two ``torch._foreach_*`` calls instead of two kernels per tensor
  (the same multiply and add per element);
- the networks run as ``F.linear`` / ``F.relu`` calls over the layers' own parameters, and the squashed
  Gaussian's sample and log-probability are the formulas of ``torch.distributions.Normal`` and SB3's
  ``SquashedDiagGaussianDistribution`` written out, without the distribution objects.

Same parameters, optimiser states and random draws as ``SAC.train`` after any number of updates (tested
bit for bit: ``tests/control/test_sac_update.py``). Configurations it does not cover (gSDE, layers other
than ``Linear`` and ``ReLU`` in the heads) fall back to ``SAC.train``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np
import torch
from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN, Actor
from torch import nn
from torch.nn import functional as F

LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))
"""The constant of ``Normal.log_prob``, computed as torch computes it."""


def run_layers(x: torch.Tensor, layers: Sequence[nn.Module]) -> torch.Tensor:
    """``nn.Sequential(*layers)(x)`` without the module calls: the same kernels on the same tensors."""
    for layer in layers:
        if isinstance(layer, nn.Linear):
            x = F.linear(x, layer.weight, layer.bias)
        elif isinstance(layer, nn.ReLU):
            x = F.relu(x)
        else:
            x = layer(x)
    return x


def squashed_gaussian_sample(actor: Actor, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``actor.action_log_prob(obs)``: a reparametrised tanh-Gaussian action and its log-probability.

    The operations of SB3's ``SquashedDiagGaussianDistribution.log_prob_from_params`` and of
    ``torch.distributions.Normal`` (``rsample``, ``log_prob``), in their order.
    """
    features = actor.extract_features(obs, actor.features_extractor)
    latent = run_layers(features, actor.latent_pi)
    mean = F.linear(latent, actor.mu.weight, actor.mu.bias)
    log_std = torch.clamp(F.linear(latent, actor.log_std.weight, actor.log_std.bias), LOG_STD_MIN, LOG_STD_MAX)
    std = torch.ones_like(mean) * log_std.exp()
    gaussian = mean + torch.empty(mean.shape, dtype=mean.dtype, device=mean.device).normal_() * std
    actions = torch.tanh(gaussian)
    log_prob = (-((gaussian - mean) ** 2) / (2 * std**2) - std.log() - LOG_SQRT_2PI).sum(dim=1)
    log_prob -= torch.sum(torch.log(1 - actions**2 + actor.action_dist.epsilon), dim=1)
    return actions, log_prob


def critic_values(critic: ContinuousCritic, obs: torch.Tensor, actions: torch.Tensor) -> list[torch.Tensor]:
    """``critic(obs, actions)``: every Q-network's value, as ``ContinuousCritic.forward`` computes it."""
    with torch.set_grad_enabled(torch.is_grad_enabled() and not critic.share_features_extractor):
        features = critic.extract_features(obs, critic.features_extractor)
    x = torch.cat([features, actions], dim=1)
    return [run_layers(x, q_net) for q_net in critic.q_networks]


@contextmanager
def frozen(params: Sequence[torch.Tensor]) -> Iterator[None]:
    """No gradients into ``params`` inside the block (gradients still flow through them to the inputs)."""
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)


def _plain_layers(modules: Sequence[nn.Module]) -> bool:
    return all(isinstance(m, (nn.Linear, nn.ReLU)) for m in modules)


class LeanSACUpdate:
    """Mixin for stable-baselines3's ``SAC``: ``train`` as ``SAC.train`` computes it, with less overhead."""

    def _lean_update_applies(self) -> bool:
        actor, critic = self.actor, self.critic
        return (not self.use_sde and isinstance(actor.action_dist, SquashedDiagGaussianDistribution)
                and isinstance(actor.log_std, nn.Linear) and _plain_layers(actor.latent_pi)
                and not self.batch_norm_stats
                and all(_plain_layers(q) for q in [*critic.q_networks, *self.critic_target.q_networks]))

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        if not self._lean_update_applies():
            return super().train(gradient_steps, batch_size)
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
        critic_params = list(self.critic.parameters())
        target_params = list(self.critic_target.parameters())
        losses: dict[str, list[float]] = {"ent_coef": [], "actor_loss": [], "critic_loss": [], "ent_coef_loss": []}
        for gradient_step in range(gradient_steps):
            self._one_update(batch_size, critic_params, losses)
            if gradient_step % self.target_update_interval == 0:
                with torch.no_grad():
                    torch._foreach_mul_(target_params, 1 - self.tau)
                    torch._foreach_add_(target_params, critic_params, alpha=self.tau)
                    # SB3 also copies batch-norm statistics here; these networks have none (checked above)
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        for name, values in losses.items():
            if values:
                self.logger.record(f"train/{name}", np.mean(values))

    def _one_update(self, batch_size: int, critic_params: list[torch.Tensor], losses: dict[str, list[float]]) -> None:
        data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
        discounts = data.discounts if data.discounts is not None else self.gamma
        actions_pi, log_prob = squashed_gaussian_sample(self.actor, data.observations)
        log_prob = log_prob.reshape(-1, 1)

        if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
            ent_coef = torch.exp(self.log_ent_coef.detach())
            ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
            losses["ent_coef_loss"].append(ent_coef_loss.item())
            self.ent_coef_optimizer.zero_grad()
            ent_coef_loss.backward()
            self.ent_coef_optimizer.step()
        else:
            ent_coef = self.ent_coef_tensor
        losses["ent_coef"].append(ent_coef.item())

        with torch.no_grad():
            next_actions, next_log_prob = squashed_gaussian_sample(self.actor, data.next_observations)
            next_q = torch.cat(critic_values(self.critic_target, data.next_observations, next_actions), dim=1)
            next_q, _ = torch.min(next_q, dim=1, keepdim=True)
            next_q = next_q - ent_coef * next_log_prob.reshape(-1, 1)
            target_q = data.rewards + (1 - data.dones) * discounts * next_q

        current_q = critic_values(self.critic, data.observations, data.actions)
        critic_loss = 0.5 * sum(F.mse_loss(q, target_q) for q in current_q)
        losses["critic_loss"].append(critic_loss.item())
        self.critic.optimizer.zero_grad()
        critic_loss.backward()
        self.critic.optimizer.step()

        with frozen(critic_params):
            q_pi = torch.cat(critic_values(self.critic, data.observations, actions_pi), dim=1)
            min_q_pi, _ = torch.min(q_pi, dim=1, keepdim=True)
            actor_loss = (ent_coef * log_prob - min_q_pi).mean()
            losses["actor_loss"].append(actor_loss.item())
            self.actor.optimizer.zero_grad()
            actor_loss.backward()
        self.actor.optimizer.step()
