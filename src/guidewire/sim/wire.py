"""The guidewire: a chain of rigid segment bodies in a pymunk space, driven at its base.

See the package docstring (``guidewire.sim``) for the model. Internally the elements are kept in a list
from the tip (index 0) to the base (last), so adding or removing an element at the base never renumbers
the others; the public ``wire_points`` run from the base to the tip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk
import shapely

from guidewire.config import SimConfig
from guidewire.sim.contact import ContactRecorder
from guidewire.sim.vessel import Vessel

WALL_COLLISION_TYPE = 1
"""Collision type of every wall segment; wire element i has ``WIRE_COLLISION_TYPE_BASE + i``."""
WIRE_COLLISION_TYPE_BASE = 100
"""Per-element collision types let the contact callback learn the element index for free (handler data)."""
WALL_RADIUS_MM = 1.0
"""Wall segments are capsules of this radius set back outward, so their surface is (nearly) the true wall
while an element must sink 1 mm into them before it can tunnel through (a thin wall leaks at coarse
substeps); where tissue is thinner than twice this, e.g. the very tip of a wedge between two branches,
the thick walls round it off."""
WALL_INSET_MM = 0.2
"""The walls' surface sits this far inside the true wall: a pressed contact overlaps by the collision slop
(0.1 mm) plus the solver's residual, and the lumen check (every joint strictly inside the true lumen)
must not mistake that for an escape. The lumen is 0.4 mm narrower for the wire than for the geometry."""
ESCAPE_DEPTH_MM = WALL_RADIUS_MM - WALL_INSET_MM
"""A joint counts as escaped once it is this far outside the true lumen: past the wall capsules' centre
lines, where the solver would push it out of the vessel instead of back in. A tip pressed end-on into
the wall sinks up to about 0.3 mm past the true wall and is pushed back: that is a contact, not a failure."""
WALL_SIMPLIFY_MM = 0.02
"""Wall rings are simplified to this tolerance first: densely sampled arcs would give each element a dozen
contacts (one callback each) where two do; 0.02 mm is far below the wire radius."""
WALL_FRICTION = 1.0
"""pymunk multiplies the two shapes' frictions: walls carry 1 so that the wire's value is the coefficient."""
WIRE_GROUP = 1
"""Shape-filter group of the wire: its elements never collide with one another."""
FIT_SHRINK = 0.8
"""At reset the tip's initial bend is shrunk by this factor until the straight-laid wire fits the lumen."""
FIT_MARGIN_MM = 0.6
"""Clearance that the initial wire keeps from the walls (wire radius plus a little) [mm]."""

# The setters of the properties set every substep, called directly: ``body.position = p`` first runs
# pymunk's typing mixin ``__setattr__`` (a Python frame that only forwards), a tenth of a substep's cost.
_set_position = pymunk.Body.position.fset
_set_velocity = pymunk.Body.velocity.fset
_set_rest_angle = pymunk.DampedRotarySpring.rest_angle.fset


@dataclass(frozen=True)
class StepResult:
    """What one control step measured; forces in micronewton [uN], positions in [mm]."""

    contact_force_uN: float
    """Mean over the substeps of the total wire-wall contact force [uN] (sum of contact magnitudes)."""
    peak_contact_force_uN: float
    """Max over the substeps of the total wire-wall contact force [uN]."""
    contact_points_mm: np.ndarray
    """(K, 2) one point per wire element that touched a wall during the step [mm]."""
    contact_forces_uN: np.ndarray
    """(K,) that element's mean wall force over the step [uN]; sums to ``contact_force_uN``."""
    valve_contact: bool
    """Whether any contact touched the valve region."""
    sim_error: bool
    """A numerical blow-up (NaN, an element too fast, a joint escaped from the lumen); reset the sim."""


@dataclass(frozen=True)
class _Layout:
    """The fixed part of the wire geometry [mm, rad]."""

    tip_lengths_mm: tuple[float, ...]
    tip_rest_rad: tuple[float, ...]
    shaft_mm: float


def _layout(cfg: SimConfig) -> _Layout:
    """Tip elements (distal first) with the J-bend spread evenly over their proximal joints."""
    n_tip = max(1, round(cfg.tip_length_mm / cfg.tip_element_mm))
    length = cfg.tip_length_mm / n_tip
    return _Layout(
        tip_lengths_mm=(length,) * n_tip,
        tip_rest_rad=(cfg.tip_bend_rad / n_tip,) * n_tip,
        shaft_mm=cfg.shaft_element_mm,
    )


def _wall_shapes(vessel: Vessel, body: pymunk.Body) -> list[pymunk.Segment]:
    """Thick static segments whose inner surface lies on the vessel walls (rings set back outward)."""
    grown = vessel.lumen.simplify(WALL_SIMPLIFY_MM).buffer(WALL_RADIUS_MM - WALL_INSET_MM, quad_segs=2)
    polygons = list(getattr(grown, "geoms", [grown]))
    shapes = []
    for polygon in polygons:
        for ring in [polygon.exterior, *polygon.interiors]:
            coords = np.asarray(ring.coords)[:-1]
            for a, b in zip(coords, np.roll(coords, -1, axis=0), strict=True):
                shape = pymunk.Segment(body, (float(a[0]), float(a[1])), (float(b[0]), float(b[1])), WALL_RADIUS_MM)
                shape.friction = WALL_FRICTION
                shape.collision_type = WALL_COLLISION_TYPE
                shapes.append(shape)
    return shapes


def _wall_lines(lumen: shapely.Polygon) -> np.ndarray:
    """Every wall segment of a polygon's rings as a shapely LineString (for nearest-point queries)."""
    segments = []
    for ring in [lumen.exterior, *lumen.interiors]:
        coords = np.asarray(ring.coords)
        segments.append(np.stack([coords[:-1], coords[1:]], axis=1))
    return shapely.linestrings(np.concatenate(segments))


def _rotate(vector: np.ndarray, angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])


class WireSim:
    """The wire in one vessel: ``reset()``, then ``step(translation_mm_s, rotation_rad_s)`` per control step.

    :param vessel: walls, valve region and insertion pose [mm].
    :param cfg: the ``sim`` section of ``params.yaml``.
    """

    def __init__(self, vessel: Vessel, cfg: SimConfig) -> None:
        self.vessel = vessel
        self.cfg = cfg
        self._layout = _layout(cfg)
        self._axis = vessel.insertion_direction
        self._axis_angle = math.atan2(self._axis[1], self._axis[0])
        self._axis_xy = (float(self._axis[0]), float(self._axis[1]))
        self._ip = (float(vessel.insertion_point[0]), float(vessel.insertion_point[1]))
        walls = shapely.Polygon(vessel.walls[0], vessel.walls[1:]).simplify(WALL_SIMPLIFY_MM)
        self._wall_lines = _wall_lines(walls)
        self._wall_tree = shapely.STRtree(self._wall_lines)
        self._escape_boundary = vessel.lumen.buffer(ESCAPE_DEPTH_MM)
        shapely.prepare(self._escape_boundary)
        self._valve = shapely.Polygon(vessel.valve_polygon).buffer(cfg.wire_diameter_mm / 2 + WALL_RADIUS_MM)
        shapely.prepare(self._valve)
        self.reset()

    # ---------------------------------------------------------------------------------------------
    # public interface
    # ---------------------------------------------------------------------------------------------
    @property
    def tip_position(self) -> np.ndarray:
        """(2,) distal end of the wire [mm]."""
        tip, half = self._bodies[0], self._lengths_mm[0] / 2
        p, r = tip.position, tip.rotation_vector
        return np.array([p.x + half * r.x, p.y + half * r.y])

    @property
    def wire_points(self) -> np.ndarray:
        """(K, 2) the insertion point, then every joint from the base to the tip's end [mm].

        Computed once per step (the env, the recorder and the controllers all read it).
        """
        if self._wire_points is None:
            ends = self._element_ends()
            points = np.concatenate([ends[::-1, 0], ends[:1, 1]])  # proximal ends base->tip, then the tip end
            if self._base_offset_mm() > 0:
                points = np.concatenate([self.vessel.insertion_point[None, :], points])
            self._wire_points = points
        return self._wire_points

    @property
    def inserted_length_mm(self) -> float:
        """Length of wire past the insertion point [mm]: the elements plus the straight piece before the base."""
        return self._elements_length_mm + max(0.0, self._base_offset_mm())

    @property
    def rotation_rad(self) -> float:
        """Accumulated axial rotation of the wire [rad]."""
        return self._rotation_rad

    @property
    def sim_time_s(self) -> float:
        """Simulated time since reset [s]."""
        return self._time_s

    @property
    def n_elements(self) -> int:
        """Number of simulated elements (bodies of the wire)."""
        return len(self._bodies)

    @property
    def space(self) -> pymunk.Space:
        """The pymunk space (for inspection and tests; rebuilt by every reset)."""
        return self._space

    def reset(self) -> None:
        """A new space with the walls and the wire inserted ``cfg.initial_inserted_mm`` along the axis."""
        cfg = self.cfg
        self._space = pymunk.Space()
        self._space.iterations = cfg.solver_iterations
        self._space.damping = math.exp(-cfg.velocity_damping_per_s)
        self._space.add(*_wall_shapes(self.vessel, self._space.static_body))
        self._bodies: list[pymunk.Body] = []
        self._lengths_mm: list[float] = []
        self._shapes: list[pymunk.Segment] = []
        self._springs: list[pymunk.DampedRotarySpring] = []  # spring i joins element i+1 (proximal) to i
        self._pivots: list[pymunk.PivotJoint] = []  # pivot i likewise; removed in a fixed order (determinism)
        self._handlers = 0
        self._elements_length_mm = 0.0
        self._rotation_rad = 0.0
        self._time_s = 0.0
        self._failed = False
        self.failure = ""
        """Why the sim failed ('' while it has not): the reason behind ``StepResult.sim_error``."""
        self._contacts = ContactRecorder()
        self._wire_points: np.ndarray | None = None
        self._ends: np.ndarray | None = None
        self._add_pusher()
        self._lay_initial_wire()

    def step(self, translation_mm_s: float, rotation_rad_s: float) -> StepResult:
        """One control step of ``cfg.substeps`` physics substeps; inputs are clipped to the limits."""
        cfg = self.cfg
        v = float(np.clip(translation_mm_s, -cfg.max_translation_mm_s, cfg.max_translation_mm_s))
        w = float(np.clip(rotation_rad_s, -cfg.max_rotation_rad_s, cfg.max_rotation_rad_s))
        if not (math.isfinite(v) and math.isfinite(w)):
            v, w = 0.0, 0.0
        dt = cfg.control_dt_s / cfg.substeps
        self._wire_points = self._ends = None
        self._contacts.start_step()
        if not self._failed:
            try:
                for _ in range(cfg.substeps):
                    self._substep(v, w, dt)
            except (ValueError, ArithmeticError, AssertionError) as exc:
                self.failure = f"pymunk raised {type(exc).__name__}"
            self._ends = None  # the substeps moved the elements (and may have added or removed some)
            self.failure = self.failure or self._failure()
            self._failed = bool(self.failure)
        return self._result()

    # ---------------------------------------------------------------------------------------------
    # building the chain
    # ---------------------------------------------------------------------------------------------
    def _add_pusher(self) -> None:
        """The drive: a kinematic body on the insertion axis, coupled to the base by force-limited joints."""
        self._pusher = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self._pusher.position = tuple(self.vessel.insertion_point)
        self._pusher.angle = self._axis_angle
        self._space.add(self._pusher)
        self._drive: list[pymunk.Constraint] = []

    def _attach_drive(self) -> None:
        """(Re)connect the pusher to the current base element's proximal end."""
        if self._drive:
            self._space.remove(*self._drive)
        base = self._bodies[-1]
        pivot = pymunk.PivotJoint(self._pusher, base, (0.0, 0.0), (-self._lengths_mm[-1] / 2, 0.0))
        pivot.max_force = self.cfg.drive_max_force_uN
        gear = pymunk.GearJoint(self._pusher, base, 0.0, 1.0)
        gear.max_force = self.cfg.drive_max_torque_uN_mm
        self._drive = [pivot, gear]
        self._space.add(*self._drive)
        self._place_pusher()

    def _new_element(self, length_mm: float, center: np.ndarray, angle_rad: float) -> pymunk.Body:
        """A dynamic segment body, +x local pointing to the tip, registered for contact recording."""
        cfg = self.cfg
        mass_g = cfg.linear_density_g_mm * length_mm
        a, b = (-length_mm / 2, 0.0), (length_mm / 2, 0.0)
        radius = cfg.wire_diameter_mm / 2
        moment = cfg.moment_of_inertia_factor * pymunk.moment_for_segment(mass_g, a, b, radius)
        body = pymunk.Body(mass_g, moment)
        body.position = (float(center[0]), float(center[1]))
        body.angle = angle_rad
        shape = pymunk.Segment(body, a, b, radius)
        shape.friction = cfg.wall_friction
        shape.filter = pymunk.ShapeFilter(group=WIRE_GROUP)
        index = len(self._bodies)
        shape.collision_type = WIRE_COLLISION_TYPE_BASE + index
        self._shapes.append(shape)
        if index >= self._handlers:
            self._space.on_collision(
                WIRE_COLLISION_TYPE_BASE + index, WALL_COLLISION_TYPE, post_solve=self._contacts.on_contact, data=index
            )
            self._handlers = index + 1
        self._space.add(body, shape)
        return body

    def _joint_spring(self, proximal: pymunk.Body, distal: pymunk.Body, index: int) -> pymunk.DampedRotarySpring:
        """Damped rotary spring between element ``index`` (distal) and its proximal neighbour."""
        cfg, lay = self.cfg, self._layout
        n_tip = len(lay.tip_lengths_mm)
        l_d, l_p = self._lengths_mm[index], self._lengths_mm[index + 1]
        ei = cfg.tip_bending_stiffness_uN_mm2 if index + 1 < n_tip else cfg.shaft_bending_stiffness_uN_mm2
        stiffness = ei / ((l_d + l_p) / 2)
        moment = min(proximal.moment, distal.moment)  # about its own centre: the lighter side sets the scale
        damping = cfg.bending_damping_ratio * 2 * math.sqrt(stiffness * moment)
        rest = self._rest_angle(index)
        # pymunk drives b.angle - a.angle to -rest_angle: with a = distal, distal - proximal -> rest
        spring = pymunk.DampedRotarySpring(distal, proximal, rest, stiffness, damping)
        pivot = pymunk.PivotJoint(proximal, distal, (l_p / 2, 0.0), (-l_d / 2, 0.0))
        pivot.collide_bodies = False
        self._space.add(spring, pivot)
        self._pivots.append(pivot)
        return spring

    def _rest_angle(self, index: int) -> float:
        """Rest angle of the joint proximal to element ``index``: the J-bend times cos(rotation) in the tip."""
        rests = self._layout.tip_rest_rad
        return rests[index] * math.cos(self._rotation_rad) * self._bend_scale if index < len(rests) else 0.0

    def _lay_initial_wire(self) -> None:
        """Lay the inserted wire from the insertion point; shrink the tip bend until it fits the lumen."""
        cfg, lay = self.cfg, self._layout
        n_shaft = int((cfg.initial_inserted_mm - sum(lay.tip_lengths_mm)) // lay.shaft_mm + 1e-9)
        n_shaft = max(1, n_shaft)
        lengths = list(lay.tip_lengths_mm) + [lay.shaft_mm] * n_shaft  # tip -> base
        offset = cfg.initial_inserted_mm - sum(lengths)
        self._bend_scale = 1.0
        for _ in range(30):
            ends = self._straight_layout(lengths, max(0.0, offset))
            inside = self.vessel.lumen.buffer(-FIT_MARGIN_MM)
            if shapely.contains_xy(inside, ends[:, 0], ends[:, 1]).all():
                break
            self._bend_scale *= FIT_SHRINK
        else:
            self._bend_scale = 0.0
            ends = self._straight_layout(lengths, max(0.0, offset))
        self._build_chain(lengths, ends)

    def _straight_layout(self, lengths: list[float], offset_mm: float) -> np.ndarray:
        """(n+1, 2) joint points base -> tip for the given element lengths (tip first) and the rest bend."""
        point = self.vessel.insertion_point + offset_mm * self._axis
        direction = self._axis.copy()
        points = [point]
        for index in range(len(lengths) - 1, -1, -1):
            direction = _rotate(direction, self._rest_angle(index))
            point = point + lengths[index] * direction
            points.append(point)
        return np.array(points)

    def _build_chain(self, lengths: list[float], points: np.ndarray) -> None:
        """Bodies tip -> base from joint points base -> tip, then springs and the drive."""
        tip_first = points[::-1]
        for index, length in enumerate(lengths):
            distal, proximal = tip_first[index], tip_first[index + 1]
            delta = distal - proximal
            body = self._new_element(length, (distal + proximal) / 2, math.atan2(delta[1], delta[0]))
            self._bodies.append(body)
            self._lengths_mm.append(length)
        self._elements_length_mm = float(sum(lengths))
        for index in range(len(lengths) - 1):
            self._springs.append(self._joint_spring(self._bodies[index + 1], self._bodies[index], index))
        self._attach_drive()

    def _push_element(self) -> None:
        """A new shaft element enters at the insertion point, behind the current base."""
        base, length = self._bodies[-1], self._layout.shaft_mm
        proximal_end = np.array(base.local_to_world((-self._lengths_mm[-1] / 2, 0.0)))
        center = proximal_end - self._axis * (length / 2)
        body = self._new_element(length, center, self._axis_angle)
        body.velocity = base.velocity
        self._bodies.append(body)
        self._lengths_mm.append(length)
        self._elements_length_mm += length
        self._springs.append(self._joint_spring(body, base, len(self._bodies) - 2))
        self._attach_drive()

    def _pull_element(self) -> None:
        """The base element leaves through the insertion point."""
        base = self._bodies.pop()
        length = self._lengths_mm.pop()
        self._elements_length_mm -= length
        self._space.remove(*self._drive, self._springs.pop(), self._pivots.pop(), self._shapes.pop(), base)
        self._drive = []
        self._attach_drive()

    # ---------------------------------------------------------------------------------------------
    # stepping
    # ---------------------------------------------------------------------------------------------
    def _base_offset_mm(self) -> float:
        """How far the base element's proximal end is past the insertion point, along the axis [mm]."""
        x, y = self._base_end()
        return (x - self._ip[0]) * self._axis_xy[0] + (y - self._ip[1]) * self._axis_xy[1]

    def _base_end(self) -> tuple[float, float]:
        """World position of the base element's proximal end [mm] (plain floats: called every substep)."""
        base = self._bodies[-1]
        p, r = base.position, base.rotation_vector
        half = self._lengths_mm[-1] / 2
        return p.x - half * r.x, p.y - half * r.y

    def _place_pusher(self) -> float:
        """Put the pusher on the axis level with the base end (so the drive is a pure velocity servo)."""
        offset = self._base_offset_mm()
        _set_position(self._pusher, (self._ip[0] + offset * self._axis_xy[0], self._ip[1] + offset * self._axis_xy[1]))
        return offset

    def _manage_elements(self, offset_mm: float) -> float:
        """Elements enter when the base end passes one shaft element, leave when it passes the insertion point."""
        shaft = self._layout.shaft_mm
        if offset_mm >= shaft and self.inserted_length_mm < self.cfg.max_inserted_mm:
            self._push_element()
            return self._place_pusher()
        if offset_mm < 0 and self._elements_length_mm - self._lengths_mm[-1] >= self.cfg.min_inserted_mm - 1e-9:
            if len(self._bodies) > len(self._layout.tip_lengths_mm) + 1:
                self._pull_element()
                return self._place_pusher()
        return offset_mm

    def _drive_velocity(self, v_mm_s: float, offset_mm: float) -> float:
        """Commanded velocity, zero where it would push past the working length or pull below the minimum."""
        length = self._elements_length_mm + max(0.0, offset_mm)
        if v_mm_s > 0 and length >= self.cfg.max_inserted_mm:
            return 0.0
        if v_mm_s < 0 and length <= self.cfg.min_inserted_mm:
            return 0.0
        return v_mm_s

    def _substep(self, v_mm_s: float, w_rad_s: float, dt_s: float) -> None:
        offset = self._manage_elements(self._place_pusher())
        v = self._drive_velocity(v_mm_s, offset)
        _set_velocity(self._pusher, (v * self._axis_xy[0], v * self._axis_xy[1]))
        if w_rad_s != 0.0:
            self._rotation_rad += w_rad_s * dt_s
            cos_rotation, rests = math.cos(self._rotation_rad), self._layout.tip_rest_rad
            for index in range(min(len(self._springs), len(rests))):
                _set_rest_angle(self._springs[index], rests[index] * cos_rotation * self._bend_scale)  # = _rest_angle
        self._contacts.start_substep()
        self._space.step(dt_s)
        self._contacts.end_substep(dt_s)
        self._time_s += dt_s

    # ---------------------------------------------------------------------------------------------
    # reading back
    # ---------------------------------------------------------------------------------------------
    def _element_ends(self) -> np.ndarray:
        """(n, 2, 2) per element (tip first): its proximal and distal end [mm].

        Computed once per state (the failure check, the contact points and ``wire_points`` all read it).
        """
        if self._ends is None:
            pos = np.array([b.position for b in self._bodies], dtype=float)
            ang = np.array([b.angle for b in self._bodies])
            half = np.asarray(self._lengths_mm)[:, None] / 2 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
            self._ends = np.stack([pos - half, pos + half], axis=1)
        return self._ends

    def _failure(self) -> str:
        """Why the state is broken ('' if it is not): NaN, an element too fast, a joint escaped the lumen."""
        ends = self._element_ends()
        vel = np.array([b.velocity for b in self._bodies], dtype=float)
        if not (np.isfinite(ends).all() and np.isfinite(vel).all()):
            return "not finite"
        if float(np.max(np.hypot(vel[:, 0], vel[:, 1]))) > self.cfg.max_speed_mm_s:
            return "too fast"
        points = ends.reshape(-1, 2)
        if not bool(shapely.contains_xy(self._escape_boundary, points[:, 0], points[:, 1]).all()):
            return "outside the lumen"
        return ""

    def _result(self) -> StepResult:
        cfg = self.cfg
        indices, forces = self._contacts.element_forces(cfg.control_dt_s, len(self._bodies))
        points = self._contact_points(indices)
        valve = bool(len(points)) and bool(shapely.contains_xy(self._valve, points[:, 0], points[:, 1]).any())
        total = float(forces.sum())
        peak = self._contacts.peak_force_uN
        if self._failed or not (math.isfinite(total) and math.isfinite(peak)):
            return StepResult(0.0, 0.0, np.zeros((0, 2)), np.zeros(0), False, True)
        return StepResult(total, peak, points, forces, valve, False)

    def _contact_points(self, indices: np.ndarray) -> np.ndarray:
        """(K, 2) for each touching element: the wall point closest to it at the end of the step [mm]."""
        if len(indices) == 0 or self._failed:
            return np.zeros((0, 2))
        ends = self._element_ends()[indices]  # a copy: fancy indexing
        if not np.isfinite(ends).all():
            return np.zeros((0, 2))
        lines = shapely.linestrings(ends)
        element, wall = self._wall_tree.query_nearest(lines, all_matches=False)
        nearest = shapely.shortest_line(lines[element], self._wall_lines[wall])
        return shapely.get_coordinates(nearest).reshape(-1, 2, 2)[:, 1].copy()
