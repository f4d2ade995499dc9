"""The navigation task on a set of arches, with an observation that tells a policy where the wire is.

:class:`ArchSetEnv` is :class:`~guidewire.env.AorticArchEnv` (same actions, rewards, episode end, info)
on a list of arches: every reset draws one arch with ``self.np_random`` (so ``reset(seed=...)`` fixes the
arch and the target), and the observation is the *tracking* observation below instead of the paper's
tip-only one. With one arch it is that arch's env with the tracking observation (the final evaluation on
a test arch).

## Observation Space (tracking)
``Box(-1, 1, (2 n + 6 + 2 m,), float32)`` with ``n = observation.tracking_points`` and ``m`` the number of
``observation.route_ahead_mm`` distances (0: no route points). Positions are relative to
the arch's insertion point and normalised over ``observation.box_low_mm`` .. ``box_high_mm`` (one box for
every arch of the family, so a coordinate means the same distance from the insertion point in every
arch): ``2 (p - low) / (high - low) - 1``, clipped.

| Num              | Observation                                                                  |
|------------------|------------------------------------------------------------------------------|
| 0 .. 2n-1        | n points along the wire, the tip first, then every ``tracking_spacing_mm`` back along the wire (the insertion point where the wire is shorter) |
| 2n .. 2n+1       | tip position one step ago                                                    |
| 2n+2 .. 2n+3     | the action taken since                                                       |
| 2n+4 .. 2n+5     | target position                                                              |
| 2n+6 .. 2n+5+2m  | m route points: the route's point at path length ``max(p - d_k, 0)`` from the target, ``p`` the tip's path length to the target along the centerlines, ``d_k`` the k-th ``route_ahead_mm`` (the target itself once ``d_k >= p``) |

The tip's points are what a tracking system sees in a fluoroscopy image (stEVE's tracking observation);
they give the wire's shape near the tip, hence the tip's direction and the vessel it lies in, which the
paper's tip position alone does not tell on an unknown arch.

The route points are the roadmap: the route is the centerline path from the insertion point to the target
(the centerline samples through which the path is no more than ``ROUTE_TOLERANCE_MM`` longer, the rule of
the heuristic's route), what a navigation system overlays on the fluoroscopy image from the pre-operative
roadmap. They lie ahead of the tip along the way to go, so they show where the next opening is on an arch
the policy has never seen; when the tip has entered a vessel off the route, ``p`` includes the way back
to the junction and the first points lie behind the tip, at or before the junction.

Cost: one walk along the wire's joints per step (about 20 points), and with route points one sorted
look-up per step and a route plan per reset; the sims of the arches and their centerline samples' closest
points are built on first use and kept (:data:`BUILD_NOTE`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pydantic import BaseModel, ConfigDict, Field, model_validator

from guidewire.config import Params
from guidewire.env import AorticArchEnv
from guidewire.geometry import Arch, CenterlineGraph, ClosestPoints
from guidewire.sim import Vessel, WireSim

BUILD_NOTE = "one WireSim per arch, built on its first draw (benchmarks/family_env_speed.py measures it)"
ROUTE_TOLERANCE_MM = 0.5
"""A centerline sample is on the route when passing through it lengthens the path by less than this [mm]."""


class ObservationConfig(BaseModel):
    """``observation`` of ``generalisation/params.yaml``: the tracking observation."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    tracking_points: int = Field(ge=1)
    """Points along the wire, the tip first."""
    tracking_spacing_mm: float = Field(gt=0)
    """Arc length between neighbouring points along the wire [mm]."""
    box_low_mm: tuple[float, float]
    """Lower corner of the normalisation box, relative to the insertion point [mm]."""
    box_high_mm: tuple[float, float]
    """Upper corner [mm]."""
    route_ahead_mm: tuple[float, ...] = ()
    """Path lengths ahead of the tip of the route points, increasing [mm]; empty: no route points."""

    @model_validator(mode="after")
    def _box(self) -> ObservationConfig:
        if not all(h > lo for lo, h in zip(self.box_low_mm, self.box_high_mm)):
            raise ValueError(f"box_high_mm {self.box_high_mm} must exceed box_low_mm {self.box_low_mm} in x and y")
        ahead = self.route_ahead_mm
        if any(d <= 0 for d in ahead) or any(b <= a for a, b in zip(ahead, ahead[1:])):
            raise ValueError(f"route_ahead_mm {list(ahead)} must be positive and increasing")
        return self

    @property
    def size(self) -> int:
        return 2 * self.tracking_points + 6 + 2 * len(self.route_ahead_mm)


def points_along(polyline_mm: np.ndarray, spacing_mm: float, count: int) -> np.ndarray:
    """``count`` points at arc lengths 0, spacing, 2 spacing ... from the polyline's *last* point backwards.

    :param polyline_mm: (K, 2) points, the first one the proximal end (the wire: base to tip).
    :returns: (count, 2); arc lengths past the first point give the first point.
    """
    reversed_mm = np.asarray(polyline_mm, dtype=float)[::-1]
    seg = np.linalg.norm(np.diff(reversed_mm, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    wanted = np.minimum(np.arange(count) * spacing_mm, arc[-1])
    return np.column_stack([np.interp(wanted, arc, reversed_mm[:, i]) for i in range(2)])


class Route:
    """The centerline route from the insertion point to a target, as points by path length to the target.

    :param graph: the arch's centerlines.
    :param samples: ``graph.closest(graph.samples_mm)``, the samples' own closest points (kept per arch).
    :param start: the insertion point's closest point; :param target: the target's.
    """

    def __init__(self, graph: CenterlineGraph, samples: ClosestPoints, start: ClosestPoints,
                 target: ClosestPoints) -> None:
        to_target = graph.graph_distance(samples.edge, samples.s_mm, target.edge, target.s_mm)
        from_start = graph.graph_distance(start.edge, start.s_mm, samples.edge, samples.s_mm)
        total = graph.graph_distance(start.edge, start.s_mm, target.edge, target.s_mm)[0]
        on_route = np.flatnonzero(from_start + to_target < total + ROUTE_TOLERANCE_MM)
        order = on_route[np.argsort(to_target[on_route], kind="stable")]
        self.to_target_mm = to_target[order]
        """Path length of each route point to the target, ascending [mm]."""
        self.points_mm = graph.samples_mm[order]
        """(K, 2) the route's centerline samples, nearest the target first [mm]."""

    def ahead(self, pathlength_mm: float, ahead_mm: Sequence[float], target_mm: np.ndarray) -> np.ndarray:
        """(len(ahead_mm), 2) the route points at path length ``max(pathlength_mm - d, 0)`` from the target.

        Each is the first route sample at least that far from the target (the target itself at 0) [mm].
        """
        goals = np.maximum(pathlength_mm - np.asarray(ahead_mm, dtype=float), 0.0)
        index = np.minimum(np.searchsorted(self.to_target_mm, goals), len(self.points_mm) - 1)
        return np.where((goals > 0.0)[:, None], self.points_mm[index], np.asarray(target_mm, dtype=float))


def arches_outside_box(arches: Sequence[Arch], cfg: ObservationConfig) -> list[int]:
    """Indices of the arches whose walls leave the observation box (their points would be clipped)."""
    low, high = np.asarray(cfg.box_low_mm), np.asarray(cfg.box_high_mm)
    outside = []
    for i, arch in enumerate(arches):
        walls = np.concatenate(arch.walls) - arch.insertion_point
        if np.any(walls.min(axis=0) < low) or np.any(walls.max(axis=0) > high):
            outside.append(i)
    return outside


class ArchSetEnv(AorticArchEnv):
    """:class:`AorticArchEnv` on a set of arches (one drawn per reset) with the tracking observation.

    :param params: the pipeline's params (sim, env, controllers).
    :param controller: key of ``controllers`` whose reward weights to use.
    :param arches: the arches to draw from (at least one).
    :param observation: the tracking observation's settings.
    :param cycle_arches: the arch of ``reset(seed=s)`` is ``arches[s % len(arches)]`` instead of a draw,
        so that consecutive seeds visit every arch equally often (the checkpoint-selection episodes).
    """

    def __init__(self, params: Params, controller: str, arches: Sequence[Arch], observation: ObservationConfig,
                 *, cycle_arches: bool = False, render_mode: str | None = None) -> None:
        if not arches:
            raise ValueError("ArchSetEnv needs at least one arch")
        self.arches = list(arches)
        self.tracking = observation
        self.cycle_arches = cycle_arches
        self._sims: dict[int, WireSim] = {}
        self._samples: dict[int, ClosestPoints] = {}
        self._route: Route | None = None
        self._route_target: ClosestPoints | None = None  # the target closest point the route was planned for
        self._tip_pathlength_mm = 0.0
        super().__init__(params=params, controller=controller, arch=self.arches[0], render_mode=render_mode)
        self.arch_index = 0
        self._sims[0] = self.sim
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(observation.size,), dtype=np.float32)
        self._use_arch(0)

    def _use_arch(self, index: int) -> None:
        """Make arch ``index`` the current one (its sim is built once and kept)."""
        if index not in self._sims:
            self._sims[index] = WireSim(Vessel.from_arch(self.arches[index]), self.params.sim)
        self.arch_index, self.arch, self.sim = index, self.arches[index], self._sims[index]
        origin = self.arch.insertion_point
        self._obs_low = origin + np.asarray(self.tracking.box_low_mm)
        self._obs_high = origin + np.asarray(self.tracking.box_high_mm)
        self._renderer = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        gym.Env.reset(self, seed=seed)  # seeds np_random; the arch is its first draw, the target the next
        if self.cycle_arches and seed is not None:
            self._use_arch(seed % len(self.arches))
        else:
            self._use_arch(int(self.np_random.integers(len(self.arches))) if len(self.arches) > 1 else 0)
        observation, info = super().reset(seed=None, options=options)
        info["arch_index"] = self.arch_index
        return observation, info

    def _observation(self, tip: np.ndarray, last_tip: np.ndarray | None = None,
                     action: np.ndarray | None = None) -> np.ndarray:
        last_tip = tip if last_tip is None else last_tip
        action = np.zeros(2) if action is None else action
        cfg = self.tracking
        tracked = points_along(self.sim.wire_points, cfg.tracking_spacing_mm, cfg.tracking_points)
        tracked[0] = tip  # the env's tip (the last valid one after a blow-up)
        tracked = np.where(np.isfinite(tracked), tracked, tip)
        parts = [self.normalise(tracked).ravel(), self.normalise(last_tip), action, self.normalise(self.target)]
        if cfg.route_ahead_mm:
            # every reset draws a new target (a new closest-point object): plan its route once
            route = self._route if self._route_target is self._target_closest else self._plan_route()
            parts.append(self.normalise(route.ahead(self._tip_pathlength_mm, cfg.route_ahead_mm, self.target)).ravel())
        return np.concatenate(parts).astype(np.float32)

    def _pathlength_from(self, closest: ClosestPoints) -> float:
        # reset and step ask for the new tip's path length just before its observation: keep it for the route
        self._tip_pathlength_mm = super()._pathlength_from(closest)
        return self._tip_pathlength_mm

    def _plan_route(self) -> Route:
        """The route to the current target (the arch's centerline samples' closest points kept per arch)."""
        graph = self.arch.centerlines
        if self.arch_index not in self._samples:
            self._samples[self.arch_index] = graph.closest(graph.samples_mm)
        self._route = Route(graph, self._samples[self.arch_index], graph.closest(self.arch.insertion_point),
                            self._target_closest)
        self._route_target = self._target_closest
        return self._route

    def __getstate__(self) -> dict[str, Any]:
        return {"init": (self.params, self.controller, self.arches, self.tracking), "np_random": self._np_random,
                "cycle_arches": self.cycle_arches, "render_mode": self.render_mode}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(*state["init"], cycle_arches=state["cycle_arches"], render_mode=state.get("render_mode"))
        self._np_random = state["np_random"]
