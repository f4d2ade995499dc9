"""guidewire: safe autonomous guidewire navigation in a 2D aortic arch."""

import os as _os

# The same kernels on every x86 machine, so that one seed gives the same trained controller everywhere:
# MKL's conditional numerical reproducibility pinned to its AVX2 code path, and ATen's vectorised CPU
# kernels to the same instruction set (AVX-512 machines otherwise pick other kernels whose rounding
# differs, and training curves part ways after the first gradient updates). Both are read when torch
# first computes, so they are set on import of this package, before any torch work; a user's own setting
# wins. Cost on an AVX2 machine: none measurable (README, Reproducibility).
_os.environ.setdefault("MKL_CBWR", "AVX2")
_os.environ.setdefault("ATEN_CPU_CAPABILITY", "avx2")

import gymnasium as _gym  # noqa: E402

__version__ = "0.1.0"

ENV_ID = "guidewire/AorticArch-v0"
MAX_EPISODE_STEPS = 200
"""The paper's episode limit (26.7 s at 7.5 Hz); the registration's TimeLimit."""

if ENV_ID not in _gym.registry:
    _gym.register(id=ENV_ID, entry_point="guidewire.env.aortic_arch:AorticArchEnv", max_episode_steps=MAX_EPISODE_STEPS)
