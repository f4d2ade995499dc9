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

The policy's actions (``predict``: the rollout's exploration draws and the evaluations' mean actions) run
the same way, without ``predict``'s switch of every module to evaluation mode and back (a no-op for
layers without dropout or batch norm, and a tenth of a millisecond per call) and without the distribution
objects.

Same parameters, optimiser states, actions and random draws as ``SAC.train`` and ``SAC.predict`` after any
number of steps (tested bit for bit: ``tests/control/test_sac_update.py``). Configurations it does not
cover (gSDE, layers other than ``Linear`` and ``ReLU``, observations other than a flat box) fall back to
stable-baselines3.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
from stable_baselines3.common.policies import BasePolicy, ContinuousCritic
from stable_baselines3.common.torch_layers import FlattenExtractor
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


def gaussian_mean_and_std(actor: Actor, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The mean and standard deviation of the actor's Gaussian before the tanh, as
    ``Actor.get_action_dist_params`` and ``SquashedDiagGaussianDistribution.proba_distribution`` compute them."""
    features = actor.extract_features(obs, actor.features_extractor)
    latent = run_layers(features, actor.latent_pi)
    mean = F.linear(latent, actor.mu.weight, actor.mu.bias)
    log_std = torch.clamp(F.linear(latent, actor.log_std.weight, actor.log_std.bias), LOG_STD_MIN, LOG_STD_MAX)
    return mean, torch.ones_like(mean) * log_std.exp()


def gaussian_draw(mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """``Normal(mean, std).rsample()``: one standard normal draw from torch's global generator per element."""
    return mean + torch.empty(mean.shape, dtype=mean.dtype, device=mean.device).normal_() * std


def squashed_gaussian_sample(actor: Actor, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``actor.action_log_prob(obs)``: a reparametrised tanh-Gaussian action and its log-probability.

    The operations of SB3's ``SquashedDiagGaussianDistribution.log_prob_from_params`` and of
    ``torch.distributions.Normal`` (``rsample``, ``log_prob``), in their order.
    """
    mean, std = gaussian_mean_and_std(actor, obs)
    gaussian = gaussian_draw(mean, std)
    actions = torch.tanh(gaussian)
    log_prob = (-((gaussian - mean) ** 2) / (2 * std**2) - std.log() - LOG_SQRT_2PI).sum(dim=1)
    log_prob -= torch.sum(torch.log(1 - actions**2 + actor.action_dist.epsilon), dim=1)
    return actions, log_prob


def actor_actions(actor: Actor, obs: torch.Tensor, deterministic: bool) -> torch.Tensor:
    """``actor(obs, deterministic)``: the tanh of the Gaussian's mean, or of one draw from it."""
    mean, std = gaussian_mean_and_std(actor, obs)
    return torch.tanh(mean if deterministic else gaussian_draw(mean, std))


def lean_policy_applies(policy: BasePolicy) -> bool:
    """Does :func:`predict_action` compute this policy's ``predict``? An SAC policy with a flat box
    observation, a squashed Gaussian without gSDE and only ``Linear`` / ``ReLU`` layers in the actor."""
    actor = getattr(policy, "actor", None)
    space = policy.observation_space
    return (isinstance(actor, Actor) and not actor.use_sde
            and isinstance(actor.action_dist, SquashedDiagGaussianDistribution) and policy.squash_output
            and isinstance(actor.log_std, nn.Linear) and _plain_layers(actor.latent_pi)
            and isinstance(actor.features_extractor, FlattenExtractor)
            and isinstance(space, spaces.Box) and len(space.shape) == 1 and isinstance(policy.action_space, spaces.Box))


def predict_action(policy: BasePolicy, observation: np.ndarray, deterministic: bool) -> np.ndarray:
    """``policy.predict(observation, deterministic=deterministic)[0]`` for a policy of
    :func:`lean_policy_applies`: the same array, bit for bit, and the same random draws.

    :param observation: one observation, or a batch of them (a leading axis).
    :return: the action in the action space's bounds (batched when the observation was).
    """
    obs = np.array(observation)
    shape = policy.observation_space.shape
    if obs.shape != shape and obs.shape[1:] != shape:
        return policy.predict(observation, deterministic=deterministic)[0]  # SB3's own error message
    with torch.no_grad():
        actions = actor_actions(policy.actor, torch.as_tensor(obs.reshape((-1, *shape))), deterministic)
    actions = policy.unscale_action(actions.numpy().reshape((-1, *policy.action_space.shape)))
    return actions.squeeze(axis=0) if obs.shape == shape else actions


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
    """Mixin for stable-baselines3's ``SAC``: ``train`` and ``predict`` as ``SAC`` computes them, with less
    overhead."""

    _lean_for: tuple[BasePolicy, bool, list[torch.Tensor], list[torch.Tensor]] | None = None
    """(policy, applies, critic parameters, target parameters), worked out once per policy object."""

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_lean_for"]

    def _lean_state(self) -> tuple[bool, list[torch.Tensor], list[torch.Tensor]]:
        if self._lean_for is None or self._lean_for[0] is not self.policy:
            critic = self.critic
            applies = (not self.use_sde and lean_policy_applies(self.policy) and not self.batch_norm_stats
                       and isinstance(critic.features_extractor, FlattenExtractor)
                       and all(_plain_layers(q) for q in [*critic.q_networks, *self.critic_target.q_networks]))
            self._lean_for = (self.policy, applies, list(critic.parameters()), list(self.critic_target.parameters()))
        return self._lean_for[1], self._lean_for[2], self._lean_for[3]

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        if state is None and isinstance(observation, np.ndarray) and self._lean_state()[0]:
            return predict_action(self.policy, observation, deterministic), None
        return super().predict(observation, state, episode_start, deterministic)

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        applies, critic_params, target_params = self._lean_state()
        if not applies:
            return super().train(gradient_steps, batch_size)
        # No ``set_training_mode(True)``: these layers act the same in both modes (checked above).
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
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
