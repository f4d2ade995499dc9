"""guidewire: safe autonomous guidewire navigation in a 2D aortic arch."""

import gymnasium as _gym

__version__ = "0.1.0"

ENV_ID = "guidewire/AorticArch-v0"
MAX_EPISODE_STEPS = 200
"""The paper's episode limit (26.7 s at 7.5 Hz); the registration's TimeLimit."""

if ENV_ID not in _gym.registry:
    _gym.register(id=ENV_ID, entry_point="guidewire.env.aortic_arch:AorticArchEnv", max_episode_steps=MAX_EPISODE_STEPS)
