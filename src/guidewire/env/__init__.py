"""The gymnasium environment ``guidewire/AorticArch-v0`` and a scripted heuristic controller."""

from guidewire.env.aortic_arch import AorticArchEnv

__all__ = ["AorticArchEnv"]
