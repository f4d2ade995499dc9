"""Which targets of an arch can be reached at all: a search with the privileged heuristic, and its proof.

For every branch of an arch's target region, the search drives the wire to the region's distal end
(``DISTAL_INSET_MM`` before it) in three phases, each tried only when the ones before failed:

1. ``heuristic``: one episode of the scripted heuristic (:mod:`guidewire.env.heuristic`).
2. ``detours``: up to ``max_attempts - 1`` more episodes with random detours mixed into the heuristic's
   actions (a detour of 1-4 steps of a uniform random action with probability ``eps`` per step).
3. ``archive``: Go-Explore (Ecoffet et al. 2021, Nature 590: 580-586) with the simulation's determinism
   as the way back. It keeps an archive of the states reached, as cells (the centerline edge nearest the
   tip, the path length to the target and the inserted length in ``CELL_MM`` bins, the tip's rotation in
   quarter turns), each with the shortest action sequence that reached it. Every round picks a cell
   (more often the nearer the target and the less often picked), returns to it by replaying its actions
   from the reset and explores ``EXPLORE_STEPS`` steps from there, in stretches of 1-5 steps of the
   heuristic or of one uniform random action. Its budget is ``ARCHIVE_BUDGET_PER_ATTEMPT`` episodes of
   simulation steps per detour attempt, replays included. Unlike the detours it can build on any state it
   has reached, not only on the start of an episode.

The first success is the proof: its action sequence, replayed in a fresh env from the same reset, reaches
the target again (the simulation is deterministic), and :func:`verify` does exactly that.

A reached distal end proves more than one point: the successful tip path passes every point of the
branch's target region it comes within ``env.target_threshold_mm`` of; ``covered_fraction`` is the share
of the region's length (sampled every ``COVER_SPACING_MM``) so covered. A region with a covered fraction
of 1 is reachable everywhere; an unreached branch is reported, not hidden.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from guidewire.config import Params
from guidewire.env import AorticArchEnv
from guidewire.env.heuristic import HeuristicController
from guidewire.family.results import TARGET_LABELS, target_label
from guidewire.geometry import Arch
from guidewire.geometry.arch import TargetRegion

DISTAL_INSET_MM = 0.5
"""The searched target sits this far before the distal end of a branch's target region [mm]."""
COVER_SPACING_MM = 1.0
"""Spacing of the target-region points checked for coverage [mm]."""
EPS_SCHEDULE = (0.1, 0.2, 0.3)
"""Detour probabilities per step of the noisy attempts, in turn."""
ARCHIVE_BUDGET_PER_ATTEMPT = 1.5
"""The archive phase's budget per detour attempt, in episodes of ``env.max_episode_steps`` simulation steps
(40 attempts of 200 steps: 12000 steps, replays included)."""
CELL_MM = 4.0
"""Bin width of a cell's path length to the target and inserted length [mm]."""
EXPLORE_STEPS = 25
"""Simulation steps explored from a cell per round."""
HEURISTIC_SHARE = 0.4
"""Probability that an exploration stretch follows the heuristic rather than one random action."""
METHODS = ("heuristic", "detours", "archive")
"""The search phases, in the order they are tried; a result names the one that proved it."""


@dataclass(frozen=True)
class BranchReach:
    """The search's result for one branch of one arch."""

    vessel: str
    target_mm: tuple[float, float]
    reached: bool
    method: str | None
    """The phase (:data:`METHODS`) whose episode is the proof; None if unreached."""
    attempts: int
    """Episodes from the reset tried in the heuristic and detour phases."""
    search_steps: int
    """Simulation steps the whole search took, the archive's replays included."""
    steps: int
    covered_fraction: float
    actions: list[list[float]]
    """The proof: the successful attempt's actions (translation, rotation in [-1, 1]); empty if unreached."""


def distal_target(arch: Arch, region: TargetRegion) -> np.ndarray:
    return arch.centerlines.position(region.edge, region.s_max_mm - DISTAL_INSET_MM)


class _RestartableHeuristic(HeuristicController):
    """The heuristic whose stuck detector can forget its history, for a state the archive phase returned to
    (the bend side stays the one read at the reset)."""

    def restart_progress(self) -> None:
        self._best_pathlength, self._since_progress = np.inf, 0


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


@dataclass
class _Cell:
    actions: list[np.ndarray]
    """The shortest action sequence from the reset that reached this cell."""
    pathlength_mm: float
    picked: int = 0


@dataclass
class ArchiveSearch:
    """The archive phase (Go-Explore) for one target in ``env``'s arch."""

    env: AorticArchEnv
    target_mm: np.ndarray
    rng: np.random.Generator
    cell_mm: float = CELL_MM
    explore_steps: int = EXPLORE_STEPS
    heuristic_share: float = HEURISTIC_SHARE
    archive: dict[tuple[int, ...], _Cell] = field(default_factory=dict)
    steps: int = 0
    """Simulation steps taken so far, replays included."""

    def _cell(self, info: dict[str, Any]) -> tuple[int, ...]:
        edge = int(self.env.arch.centerlines.closest(np.asarray(info["tip_mm"])).edge[0])
        quarter = int((self.env.sim.rotation_rad % (2 * np.pi)) // (np.pi / 2))
        return (edge, int(info["pathlength_mm"] // self.cell_mm), quarter,
                int(info["inserted_length_mm"] // self.cell_mm))

    def _restore(self, actions: list[np.ndarray]) -> _RestartableHeuristic:
        """Reset to the target and replay ``actions``; a heuristic for the state reached."""
        self.env.reset(seed=0, options={"target_mm": self.target_mm})
        controller = _RestartableHeuristic(self.env)
        for action in actions:
            self.env.step(action)
        self.steps += len(actions)
        controller.restart_progress()
        return controller

    def _pick(self, max_steps: int) -> _Cell:
        """A cell with room left in the episode, weighted to the nearer target and the less often picked."""
        cells = [c for c in self.archive.values() if len(c.actions) < max_steps - 1]
        pathlength = np.array([c.pathlength_mm for c in cells])
        weight = np.exp(-(pathlength - pathlength.min()) / (4 * self.cell_mm)) / np.sqrt(
            1.0 + np.array([c.picked for c in cells]))
        chosen = cells[int(self.rng.choice(len(cells), p=weight / weight.sum()))]
        chosen.picked += 1
        return chosen

    def run(self, budget_steps: int) -> list[np.ndarray] | None:
        """Rounds until the target is reached (its action sequence) or ``budget_steps`` are spent (None)."""
        max_steps = self.env.params.env.max_episode_steps
        _, info = self.env.reset(seed=0, options={"target_mm": self.target_mm})
        self.archive[self._cell(info)] = _Cell([], info["pathlength_mm"])
        while self.steps < budget_steps:
            start = self._pick(max_steps)
            controller = self._restore(start.actions)
            actions, left, held = list(start.actions), 0, None
            for _ in range(min(self.explore_steps, max_steps - len(actions))):
                if left == 0:
                    left = int(self.rng.integers(1, 6))
                    held = None if self.rng.uniform() < self.heuristic_share else \
                        self.rng.uniform(-1.0, 1.0, 2).astype(np.float32)
                action = controller.act() if held is None else held
                left -= 1
                _, _, terminated, truncated, info = self.env.step(action)
                self.steps += 1
                actions.append(np.asarray(action, dtype=np.float32))
                if terminated:
                    return actions
                if truncated:
                    break
                key = self._cell(info)
                known = self.archive.get(key)
                if known is None or len(actions) < len(known.actions):
                    self.archive[key] = _Cell(list(actions), info["pathlength_mm"], 0 if known is None else known.picked)
        return None


def covered_fraction(arch: Arch, region: TargetRegion, tips_mm: np.ndarray, threshold_mm: float) -> float:
    """Share of the region's sample points that some tip position of the path comes within ``threshold_mm`` of."""
    s = np.arange(region.s_min_mm, region.s_max_mm + 1e-9, COVER_SPACING_MM)
    points = np.array([arch.centerlines.position(region.edge, float(x)) for x in s])
    distances = np.linalg.norm(points[:, None, :] - tips_mm[None, :, :], axis=2).min(axis=1)
    return float(np.mean(distances < threshold_mm))


def _replay(env: AorticArchEnv, target_mm: np.ndarray, actions: list[Any]) -> tuple[bool, np.ndarray]:
    """Reset to ``target_mm`` and play ``actions``: was the target reached, and the tip path [mm]."""
    env.reset(seed=0, options={"target_mm": np.asarray(target_mm)})
    tips = [env.sim.tip_position.copy()]
    for action in actions:
        _, _, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32))
        tips.append(np.asarray(info["tip_mm"], dtype=float))
        if terminated:
            return True, np.array(tips)
        if truncated:
            break
    return False, np.array(tips)


def _phases(env: AorticArchEnv, target: np.ndarray, rng: np.random.Generator, archive_seed: int,
            max_attempts: int):
    """The search's phases in turn, after each try: (method, attempts so far, steps so far, the proof's actions
    and tip path [mm] or None)."""
    max_steps = env.params.env.max_episode_steps
    steps = 0
    for attempt in range(max_attempts):
        eps = 0.0 if attempt == 0 else EPS_SCHEDULE[(attempt - 1) % len(EPS_SCHEDULE)]
        ok, actions, tips = _attempt(env, target, rng, eps, max_steps)
        steps += len(actions)
        yield METHODS[min(attempt, 1)], attempt + 1, steps, (actions, tips) if ok else None
    search = ArchiveSearch(env, target, np.random.default_rng(archive_seed))
    actions = search.run(round(ARCHIVE_BUDGET_PER_ATTEMPT * max_attempts * max_steps))
    yield METHODS[2], max_attempts, steps + search.steps, None if actions is None else (
        actions, _replay(env, target, actions)[1])


def reach_branch(env: AorticArchEnv, region: TargetRegion, rng: np.random.Generator, archive_seed: int,
                 max_attempts: int) -> BranchReach:
    """Search the distal end of ``region`` in ``env``'s arch (the env's own episode length); the detours draw
    from ``rng``, the archive phase from its own generator seeded by ``archive_seed``."""
    target = distal_target(env.arch, region)
    target_mm = (float(target[0]), float(target[1]))
    attempts = steps = 0
    for method, attempts, steps, proof in _phases(env, target, rng, archive_seed, max_attempts):
        if proof is not None:
            actions, tips = proof
            cover = covered_fraction(env.arch, region, tips, env.params.env.target_threshold_mm)
            return BranchReach(region.vessel, target_mm, True, method, attempts, steps, len(actions), cover,
                               [[float(a[0]), float(a[1])] for a in actions])
    return BranchReach(region.vessel, target_mm, False, None, attempts, steps, 0, 0.0, [])


def reach_arch(params: Params, arch: Arch, seed: int, max_attempts: int) -> list[dict[str, Any]]:
    """Every branch of one arch (the detours and the archive phase seeded by the arch's seed); one dict per
    branch."""
    env = AorticArchEnv(params=params, controller=next(iter(params.controllers)), arch=arch)
    rng = np.random.default_rng(seed)
    return [asdict(reach_branch(env, region, rng, seed, max_attempts)) for region in arch.target_regions]


def verify(params: Params, arch: Arch, result: dict[str, Any]) -> bool:
    """Replay a proof in a fresh env: does its action sequence reach its target again?"""
    if not result["reached"]:
        return False
    env = AorticArchEnv(params=params, controller=next(iter(params.controllers)), arch=arch)
    return _replay(env, np.asarray(result["target_mm"]), result["actions"])[0]


def reached_by_target(rows: list[dict[str, Any]], proven_key: str = "verified") -> dict[str, list[int]]:
    """``{target label: [branches proven, branches]}`` in table order, the LCCA apart by variant; each row has
    ``vessel``, ``variant`` and the boolean ``proven_key``."""
    counts: dict[str, list[int]] = {}
    for r in rows:
        tally = counts.setdefault(target_label(r["vessel"], r["variant"]), [0, 0])
        tally[0] += int(r[proven_key])
        tally[1] += 1
    return {label: counts[label] for label in TARGET_LABELS if label in counts}
