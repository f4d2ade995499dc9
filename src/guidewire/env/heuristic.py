"""A scripted controller that navigates with privileged knowledge of the centerlines.

It follows the route along the centerline graph from the insertion point to the target:

1. **Push** while the tip makes progress along the route.
2. **Rotate the tip toward the route**: the J-tip bends to one side of the wire; when the route ahead
   turns to the other side, rotate (at full speed) until the bend side flips, pushing slowly meanwhile.
3. **Pull back and turn when stuck**: when the path length to the target has not shrunk for
   ``STUCK_STEPS`` steps, or the tip has entered a vessel off the route, pull back for ``BACKUP_STEPS``
   steps while rotating by half a turn, then push again.

It proves that every part of the target region is reachable in the simulation and gives a third row
(a scripted, non-learning reference) in the criteria tables.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from guidewire.env.aortic_arch import AorticArchEnv

LOOKAHEAD_MM = 12.0
"""The tip steers toward the route point this far ahead along the path [mm]."""
STUCK_STEPS = 6
"""Steps without path-length progress before backing up (0.8 s at 7.5 Hz)."""
PROGRESS_MM = 1.0
"""Path-length reduction that counts as progress [mm]."""
BACKUP_STEPS = 5
"""Steps of pulling back once stuck (about 27 mm at full speed)."""
TURN_PUSH = 0.25
"""Translation (fraction of the limit) while the tip turns to the other side."""
OFF_ROUTE_TOLERANCE_MM = 0.5
"""An edge is on the route when going through it lengthens the path by less than this [mm]."""
BEND_DEADBAND = 0.15
"""|cos(rotation)| below this: the tip is nearly straight (edge-on), keep turning the way it was going."""


class HeuristicController:
    """Scripted policy for :class:`AorticArchEnv`; call :meth:`reset` after each ``env.reset``.

    :param env: the (unwrapped) environment whose centerlines, target and wire it reads.
    """

    def __init__(self, env: AorticArchEnv) -> None:
        self.env = env
        self.reset()

    def reset(self) -> None:
        """Plan the route to the env's current target and clear the stuck detector."""
        env, graph = self.env, self.env.arch.centerlines
        target = env.arch.centerlines.closest(env.target)
        start = graph.closest(env.arch.insertion_point)
        samples = graph.closest(graph.samples_mm)
        to_target = graph.graph_distance(samples.edge, samples.s_mm, target.edge, target.s_mm)
        from_start = graph.graph_distance(start.edge, start.s_mm, samples.edge, samples.s_mm)
        total = graph.graph_distance(start.edge, start.s_mm, target.edge, target.s_mm)[0]
        self._on_route = from_start + to_target < total + OFF_ROUTE_TOLERANCE_MM
        self._route_edges = set(samples.edge[self._on_route].tolist())
        self._to_target = to_target
        self._best_pathlength = np.inf
        self._since_progress = 0
        self._backing_up = 0
        self._turn_sign = 1.0
        cfg = env.params.sim
        self._n_tip = max(1, round(cfg.tip_length_mm / cfg.tip_element_mm))
        # Which way the J bends at rotation 0, read off the freshly laid wire.
        shaft, tip_dir = self._shaft_and_tip_directions()
        self._bend_sign = 1.0 if _cross(shaft, tip_dir) >= 0 else -1.0

    def _shaft_and_tip_directions(self) -> tuple[np.ndarray, np.ndarray]:
        """Direction of the shaft just before the J-tip, and of the tip's last element."""
        points = self.env.sim.wire_points
        k = max(len(points) - 1 - self._n_tip, 1)
        return points[k] - points[k - 1], points[-1] - points[-2]

    def _lookahead_direction(self, tip: np.ndarray, pathlength_mm: float) -> np.ndarray:
        """Unit vector from the tip toward the route point ``LOOKAHEAD_MM`` closer to the target."""
        graph = self.env.arch.centerlines
        goal = max(pathlength_mm - LOOKAHEAD_MM, 0.0)
        candidates = np.flatnonzero(self._on_route)
        best = candidates[np.argmin(np.abs(self._to_target[candidates] - goal))]
        direction = (self.env.target if goal == 0.0 else graph.samples_mm[best]) - tip
        return direction / max(np.linalg.norm(direction), 1e-9)

    def _bend_side(self) -> float:
        """+1 when the tip bends counter-clockwise of the shaft, -1 clockwise, 0 when nearly straight."""
        c = np.cos(self.env.sim.rotation_rad)
        return 0.0 if abs(c) < BEND_DEADBAND else float(np.sign(c) * self._bend_sign)

    def act(self) -> np.ndarray:
        """The next action in [-1, 1]^2 (translation, rotation)."""
        env = self.env
        tip = env.sim.tip_position
        pathlength = env._pathlength(tip)
        if pathlength < self._best_pathlength - PROGRESS_MM:
            self._best_pathlength, self._since_progress = pathlength, 0
        else:
            self._since_progress += 1
        off_route = int(env.arch.centerlines.closest(tip).edge[0]) not in self._route_edges
        if self._backing_up == 0 and (off_route or self._since_progress >= STUCK_STEPS):
            self._backing_up = BACKUP_STEPS
        if self._backing_up > 0:
            self._backing_up -= 1
            if self._backing_up == 0:
                self._since_progress, self._best_pathlength = 0, pathlength
            return np.array([-1.0, self._turn_sign], dtype=np.float32)
        return self._steer(tip, pathlength)

    def _steer(self, tip: np.ndarray, pathlength_mm: float) -> np.ndarray:
        shaft, _ = self._shaft_and_tip_directions()
        wanted = self._lookahead_direction(tip, pathlength_mm)
        want_side = 1.0 if _cross(shaft, wanted) >= 0 else -1.0
        side = self._bend_side()
        if side == want_side:
            return np.array([1.0, 0.0], dtype=np.float32)
        if side != 0.0:
            self._turn_sign = 1.0 if np.sin(self.env.sim.rotation_rad) * side >= 0 else -1.0
        return np.array([TURN_PUSH, self._turn_sign], dtype=np.float32)


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    """z component of the 2D cross product: > 0 when b points counter-clockwise of a."""
    return float(a[0] * b[1] - a[1] * b[0])


def heuristic_policy(env) -> Callable[[np.ndarray], np.ndarray]:
    """``policy(observation) -> action`` driving ``env`` with a :class:`HeuristicController`.

    A new controller is planned whenever the simulation is at time zero, i.e. right after each reset, so
    the policy can be handed to any episode runner that only passes observations.
    """
    unwrapped = env.unwrapped
    current: list[HeuristicController] = []

    def policy(_observation: np.ndarray) -> np.ndarray:
        if not current or unwrapped.sim.sim_time_s == 0.0:
            current[:] = [HeuristicController(unwrapped)]
        return current[0].act()

    return policy
