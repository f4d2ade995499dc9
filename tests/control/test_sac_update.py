"""The lean SAC update computes what stable-baselines3's ``SAC.train`` computes, bit for bit."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import SAC

from guidewire.control.sac_update import LeanSACUpdate, lean_policy_applies, predict_action
from guidewire.control.training import mean_action, training_class


class NoisyTask(gym.Env):
    """Random transitions with the task's shapes (8 observations, 2 actions), seeded by reset."""

    observation_space = gym.spaces.Box(-1, 1, (8,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (2,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self._obs(), {}

    def _obs(self):
        return self.np_random.uniform(-1, 1, 8).astype(np.float32)

    def step(self, action):
        reward = float(-np.abs(action).sum() + self.np_random.normal())
        return self._obs(), reward, bool(self.np_random.random() < 0.02), False, {}


LeanSAC = training_class("sac", 0.0)
"""The class the pipeline trains SAC with."""


def _trained_pair(updates: int, **kwargs) -> tuple[SAC, SAC]:
    """SB3's SAC and the lean one, each after the same short run (``learning_starts`` 100 of 300 steps:
    200 updates) and ``updates`` more updates from the same random state."""
    torch.set_num_threads(1)
    models = []
    for cls in (SAC, LeanSAC):
        model = cls("MlpPolicy", NoisyTask(), learning_starts=100, device="cpu", seed=3, **kwargs)
        model.learn(300)
        torch.manual_seed(11)
        np.random.seed(11)
        model.train(gradient_steps=updates, batch_size=model.batch_size)
        models.append(model)
    return models[0], models[1]


def _max_difference(a: dict, b: dict) -> float:
    assert a.keys() == b.keys()
    return max(float((a[k].double() - b[k].double()).abs().max()) for k in a)


def _optimizer_states(model: SAC) -> list[torch.Tensor]:
    optimizers = [model.actor.optimizer, model.critic.optimizer, model.ent_coef_optimizer]
    return [t for opt in optimizers if opt is not None
            for state in opt.state_dict()["state"].values() for t in state.values() if torch.is_tensor(t)]


CONFIGURATIONS = {
    "default": {"batch_size": 164, "learning_rate": 1.99e-3, "n_steps": 3,
                "policy_kwargs": {"net_arch": [128, 128], "optimizer_kwargs": {"fused": True}}},
    "authors": {"batch_size": 164, "learning_rate": 1.99e-3, "policy_kwargs": {"net_arch": [255, 255, 255]}},
    "fixed_entropy_every_second_target_update": {"batch_size": 32, "ent_coef": 0.05, "target_update_interval": 2,
                                                 "policy_kwargs": {"net_arch": [32]}},
}


@pytest.mark.parametrize("name", CONFIGURATIONS)
def test_the_lean_update_gives_the_same_bits_as_sb3(name):
    reference, lean = _trained_pair(40, **CONFIGURATIONS[name])
    ref_params, lean_params = reference.policy.state_dict(), lean.policy.state_dict()
    assert _max_difference(ref_params, lean_params) == 0.0
    assert all(torch.equal(a, b) for a, b in zip(_optimizer_states(reference), _optimizer_states(lean), strict=True))
    if reference.log_ent_coef is not None:
        assert torch.equal(reference.log_ent_coef, lean.log_ent_coef)
    # the parameters did move: the comparison is not between two untouched models
    start = SAC("MlpPolicy", NoisyTask(), device="cpu", seed=3, **CONFIGURATIONS[name]).policy.state_dict()
    assert _max_difference(start, lean_params) > 1e-3
    assert reference._n_updates == lean._n_updates
    # the 200 stochastic rollout actions of learn() are the same too (lean predict)
    stored = reference.replay_buffer.pos
    assert stored == 300 and np.array_equal(reference.replay_buffer.actions[:stored], lean.replay_buffer.actions[:stored])
    assert np.abs(lean.replay_buffer.actions[100:stored]).max() > 0.1


def test_the_critics_learn_again_after_the_actor_update():
    _, lean = _trained_pair(3, **CONFIGURATIONS["default"])
    assert all(p.requires_grad for p in lean.critic.parameters())
    assert all(p.requires_grad for p in lean.actor.parameters())


def test_state_dependent_exploration_falls_back_to_sb3():
    reference, lean = _trained_pair(5, use_sde=True, policy_kwargs={"net_arch": [16]})
    assert not lean._lean_state()[0]
    assert _max_difference(reference.policy.state_dict(), lean.policy.state_dict()) == 0.0


def test_training_runs_use_the_lean_update_for_sac_only():
    assert issubclass(training_class("sac", 0.0), LeanSACUpdate)
    assert issubclass(training_class("sac", 0.5), LeanSACUpdate)
    assert not issubclass(training_class("crossq", 0.0), LeanSACUpdate)


@pytest.mark.parametrize("deterministic", [True, False])
@pytest.mark.parametrize("batch", [None, 1, 5])
def test_lean_actions_equal_sb3_predict_bit_for_bit(deterministic, batch):
    _, model = _trained_pair(5, **CONFIGURATIONS["default"])
    policy = model.policy
    assert lean_policy_applies(policy)
    rng = np.random.default_rng(4)
    for _ in range(20):
        obs = rng.uniform(-1, 1, (8,) if batch is None else (batch, 8)).astype(np.float32)
        torch.manual_seed(7)
        expected = policy.predict(obs, deterministic=deterministic)[0]
        after_sb3 = torch.get_rng_state()
        torch.manual_seed(7)
        actual = predict_action(policy, obs, deterministic)
        assert actual.shape == expected.shape == ((2,) if batch is None else (batch, 2))
        assert actual.dtype == expected.dtype and np.array_equal(actual, expected)
        assert torch.equal(torch.get_rng_state(), after_sb3)  # the same number of draws
        torch.manual_seed(7)
        assert np.array_equal(model.predict(obs, deterministic=deterministic)[0], expected)
    assert np.array_equal(mean_action(policy)(obs), policy.predict(obs, deterministic=True)[0])


def test_lean_predict_keeps_sb3s_error_for_a_wrong_shape():
    _, model = _trained_pair(1, **CONFIGURATIONS["default"])
    with pytest.raises(ValueError, match="Unexpected observation shape"):
        model.predict(np.zeros(7, np.float32))


def test_a_saved_lean_model_loads_and_acts_the_same(tmp_path):
    _, model = _trained_pair(1, **CONFIGURATIONS["default"])
    obs = np.linspace(-1, 1, 8, dtype=np.float32)
    model.save(tmp_path / "model.zip")
    loaded = LeanSAC.load(tmp_path / "model.zip", device="cpu")
    assert loaded._lean_for is None  # the cached parameter lists are not saved
    assert np.array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    assert loaded._lean_for[0] is loaded.policy and loaded._lean_for[1]


def test_training_class_is_one_class_per_setting():
    assert training_class("sac", 0.5) is training_class("sac", 0.5)
    assert training_class("sac", 0.0) is not training_class("sac", 0.5)
    assert training_class("sac", 0.5).demonstration_fraction == 0.5
