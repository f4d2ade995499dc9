"""Which targets of an arch can be reached at all: a search with the privileged heuristic, and its proof.

For every branch of an arch's target region, the search drives the wire to the region's distal end
(``DISTAL_INSET_MM`` before it) with the scripted heuristic (:mod:`guidewire.env.heuristic`); when that
fails, it tries again with random detours mixed into the heuristic's actions (a detour of 1-4 steps of a
uniform random action with probability ``eps`` per step), up to ``max_attempts`` attempts. The first
success is the proof: its action sequence, replayed in a fresh env from the same reset, reaches the
target again (the simulation is deterministic), and :func:`verify` does exactly that.

A reached distal end proves more than one point: the successful tip path passes every point of the
branch's target region it comes within ``env.target_threshold_mm`` of; ``covered_fraction`` is the share
of the region's length (sampled every ``COVER_SPACING_MM``) so covered. A region with a covered fraction
of 1 is reachable everywhere; an unreached branch is reported, not hidden.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from guidewire.config import Params
from guidewire.env import AorticArchEnv
from guidewire.env.heuristic import HeuristicController
from guidewire.geometry import Arch
from guidewire.geometry.arch import TargetRegion

DISTAL_INSET_MM = 0.5
"""The searched target sits this far before the distal end of a branch's target region [mm]."""
COVER_SPACING_MM = 1.0
"""Spacing of the target-region points checked for coverage [mm]."""
EPS_SCHEDULE = (0.1, 0.2, 0.3)
"""Detour probabilities per step of the noisy attempts, in turn."""


@dataclass(frozen=True)
class BranchReach:
    """The search's result for one branch of one arch."""

    vessel: str
    target_mm: tuple[float, float]
    reached: bool
    attempts: int
    steps: int
    covered_fraction: float
    actions: list[list[float]]
    """The proof: the successful attempt's actions (translation, rotation in [-1, 1]); empty if unreached."""


def distal_target(arch: Arch, region: TargetRegion) -> np.ndarray:
    return arch.centerlines.position(region.edge, region.s_max_mm - DISTAL_INSET_MM)


def _attempt(env: AorticArchEnv, target: np.ndarray, rng: np.random.Generator, eps: float,
             max_steps: int) -> tuple[bool, list[np.ndarray], np.ndarray]:
    """One heuristic episode to ``target`` with detours of probability ``eps``: success, actions, tip path."""
    env.reset(seed=0, options={"target_mm": target})
    controller = HeuristicController(env)
    actions, tips = [], [env.sim.tip_position.copy()]
    detour_left, detour = 0, np.zeros(2, dtype=np.float32)
    for _ in range(max_steps):
        action = controller.act()
        if detour_left > 0:
            action, detour_left = detour, detour_left - 1
        elif eps > 0 and rng.uniform() < eps:
            detour_left = int(rng.integers(0, 4))
            detour = action = rng.uniform(-1.0, 1.0, 2).astype(np.float32)
        _, _, terminated, truncated, info = env.step(action)
        actions.append(np.asarray(action, dtype=np.float32))
        tips.append(np.asarray(info["tip_mm"], dtype=float))
        if terminated:
            return True, actions, np.array(tips)
        if truncated:
            break
    return False, actions, np.array(tips)


def covered_fraction(arch: Arch, region: TargetRegion, tips_mm: np.ndarray, threshold_mm: float) -> float:
    """Share of the region's sample points that some tip position of the path comes within ``threshold_mm`` of."""
    s = np.arange(region.s_min_mm, region.s_max_mm + 1e-9, COVER_SPACING_MM)
    points = np.array([arch.centerlines.position(region.edge, float(x)) for x in s])
    distances = np.linalg.norm(points[:, None, :] - tips_mm[None, :, :], axis=2).min(axis=1)
    return float(np.mean(distances < threshold_mm))


def reach_branch(env: AorticArchEnv, region: TargetRegion, rng: np.random.Generator,
                 max_attempts: int) -> BranchReach:
    """Search the distal end of ``region`` in ``env``'s arch (the env's own episode length)."""
    target = distal_target(env.arch, region)
    max_steps = env.params.env.max_episode_steps
    for attempt in range(max_attempts):
        eps = 0.0 if attempt == 0 else EPS_SCHEDULE[(attempt - 1) % len(EPS_SCHEDULE)]
        ok, actions, tips = _attempt(env, target, rng, eps, max_steps)
        if ok:
            cover = covered_fraction(env.arch, region, tips, env.params.env.target_threshold_mm)
            return BranchReach(region.vessel, (float(target[0]), float(target[1])), True, attempt + 1,
                               len(actions), cover, [[float(a[0]), float(a[1])] for a in actions])
    return BranchReach(region.vessel, (float(target[0]), float(target[1])), False, max_attempts, 0, 0.0, [])


def reach_arch(params: Params, arch: Arch, seed: int, max_attempts: int) -> list[dict[str, Any]]:
    """Every branch of one arch (the detours seeded by the arch's seed); one dict per branch."""
    env = AorticArchEnv(params=params, controller=next(iter(params.controllers)), arch=arch)
    rng = np.random.default_rng(seed)
    return [asdict(reach_branch(env, region, rng, max_attempts)) for region in arch.target_regions]


def verify(params: Params, arch: Arch, result: dict[str, Any]) -> bool:
    """Replay a proof in a fresh env: does its action sequence reach its target again?"""
    if not result["reached"]:
        return False
    env = AorticArchEnv(params=params, controller=next(iter(params.controllers)), arch=arch)
    env.reset(seed=0, options={"target_mm": np.asarray(result["target_mm"])})
    for action in result["actions"]:
        _, _, terminated, truncated, _ = env.step(np.asarray(action, dtype=np.float32))
        if terminated:
            return True
        if truncated:
            return False
    return False
