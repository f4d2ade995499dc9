"""``render_mode="rgb_array"``: frames as gymnasium's wrappers (RecordVideo, HumanRendering) expect them."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import guidewire
from guidewire.env import AorticArchEnv
from guidewire.env.render import BLOCK_PX, VALVE_RGBA


@pytest.fixture()
def env(params, arch) -> AorticArchEnv:
    return AorticArchEnv(params=params, controller="quality", arch=arch, render_mode="rgb_array")


def test_frames_have_the_documented_shape_and_change_when_the_wire_moves(env):
    env.reset(seed=0)
    first = env.render()
    assert isinstance(first, np.ndarray) and first.dtype == np.uint8
    assert first.ndim == 3 and first.shape[2] == 3
    assert first.shape[0] % BLOCK_PX == 0 and first.shape[1] % BLOCK_PX == 0
    np.testing.assert_array_equal(env.render(), first)  # rendering does not change the state
    for _ in range(5):
        env.step(np.array([1.0, 0.0], dtype=np.float32))
    pushed = env.render()
    assert pushed.shape == first.shape
    changed = np.any(pushed != first, axis=2)
    assert changed.sum() > 200  # the wire advanced by about 5 * 50 mm/s * 0.133 s = 33 mm
    # The arch itself stays put: most pixels are the same.
    assert changed.mean() < 0.05


def test_frame_shows_the_valve_region_in_red(env):
    env.reset(seed=0)
    frame = env.render().astype(int)
    red, green = frame[..., 0], frame[..., 1]
    reddish = (red - green > 60) & (red > 180)
    assert reddish.sum() > 1000
    assert VALVE_RGBA[0] > VALVE_RGBA[1]


def test_render_fps_is_the_control_rate(params, arch):
    assert AorticArchEnv.metadata == {"render_modes": ["rgb_array"], "render_fps": 7.5}
    env = AorticArchEnv(params=params, arch=arch)
    assert env.metadata["render_fps"] == pytest.approx(1.0 / params.sim.control_dt_s)
    faster = params.model_copy(update={"sim": params.sim.model_copy(update={"control_dt_s": 0.1})})
    assert AorticArchEnv(params=faster, arch=arch).metadata["render_fps"] == pytest.approx(10.0)
    assert AorticArchEnv.metadata["render_fps"] == 7.5  # the instance's copy, not the class's


def test_without_render_mode_render_returns_none_and_bad_modes_are_refused(params, arch):
    env = AorticArchEnv(params=params, arch=arch)
    env.reset(seed=0)
    with pytest.warns(UserWarning):
        assert env.render() is None
    with pytest.raises(ValueError, match="render_mode"):
        AorticArchEnv(params=params, arch=arch, render_mode="human")


@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_gymnasium_checker_passes_with_rendering(params, arch, render_mode):
    env = gym.make(guidewire.ENV_ID, params=params, arch=arch, render_mode=render_mode)
    assert env.unwrapped.render_mode == render_mode
    # Through gym.make the checker also makes the env anew for every declared render mode.
    check_env(env.unwrapped)


def test_pickled_env_keeps_its_render_mode(env):
    env.reset(seed=1)
    copy = pickle.loads(pickle.dumps(env))
    assert copy.render_mode == "rgb_array"
    copy.reset(seed=1)
    env.reset(seed=1)
    np.testing.assert_array_equal(copy.render(), env.render())
