"""Aortic arch geometry: walls, the dense centerline graph, valve and target regions."""

from guidewire.geometry.arch import Arch, TargetRegion, Variation, build_arch, draw_variation, load_arch
from guidewire.geometry.centerline import CenterlineGraph, ClosestPoints, Edge

__all__ = [
    "Arch",
    "CenterlineGraph",
    "ClosestPoints",
    "Edge",
    "TargetRegion",
    "Variation",
    "build_arch",
    "draw_variation",
    "load_arch",
]
