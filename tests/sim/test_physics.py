"""Physics invariants with numbers: free advance, mirrored tip, known contact force (resting and sliding with
friction), elements in and out."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest
from sim_vessels import sim_config, straight_vessel

from guidewire.sim import Vessel, WireSim
from guidewire.sim.contact import ContactRecorder
from guidewire.sim.wire import WALL_COLLISION_TYPE, WALL_FRICTION, WALL_RADIUS_MM, WIRE_COLLISION_TYPE_BASE


def settle(sim: WireSim, steps: int = 10) -> None:
    for _ in range(steps):
        sim.step(0.0, 0.0)


def test_free_wire_advances_by_v_dt(wide: Vessel, cfg) -> None:
    sim = WireSim(wide, cfg)
    settle(sim, 5)
    v, steps = 30.0, 10
    tip0, length0 = sim.tip_position.copy(), sim.inserted_length_mm
    for _ in range(steps):
        result = sim.step(v, 0.0)
    expected = v * steps * cfg.control_dt_s
    forward = float(np.dot(sim.tip_position - tip0, wide.insertion_direction))
    assert forward == pytest.approx(expected, rel=0.05)
    assert sim.inserted_length_mm - length0 == pytest.approx(expected, rel=0.05)
    assert result.contact_force_uN == 0.0 and len(result.contact_points_mm) == 0


def test_rotation_by_pi_mirrors_the_tip(wide: Vessel, cfg) -> None:
    sim = WireSim(wide, cfg)
    settle(sim)
    before = sim.wire_points.copy()
    steps = 16
    rate = math.pi / (steps * cfg.control_dt_s)  # 1.47 rad/s, inside the limit
    for _ in range(steps):
        sim.step(0.0, rate)
    settle(sim)
    after = sim.wire_points
    assert sim.rotation_rad == pytest.approx(math.pi)
    mirrored = after * np.array([-1.0, 1.0])  # the wire axis is x = 0
    assert np.abs(mirrored - before).max() < 0.5  # mm
    assert abs(before[-1, 0]) > 5.0  # the J-tip really is bent to one side


def test_quarter_turn_straightens_the_tip(wide: Vessel, cfg) -> None:
    sim = WireSim(wide, cfg)
    steps = 8
    for _ in range(steps):
        sim.step(0.0, (math.pi / 2) / (steps * cfg.control_dt_s))
    settle(sim, 20)
    assert abs(sim.tip_position[0]) < 1.0  # mm, against 13 mm at full bend: cos(pi/2) = 0 leaves no rest bend


def test_resting_wire_reads_back_its_weight() -> None:
    """Loose elements lying on the wall under gravity: the contact force is their total weight."""
    vessel = straight_vessel(diameter_mm=4.0)  # a short fall: no element hits the wall faster than 0.3 mm/substep
    # the inserted length is pinned (min = initial), so no element enters or leaves while the elements fall
    sim = WireSim(vessel, sim_config(wall_friction=0.5, min_inserted_mm=30.0, initial_inserted_mm=30.0))
    space = sim.space
    space.remove(*space.constraints)  # no joints, no drive: every element rests on the wall on its own
    gravity_mm_s2 = 1000.0
    space.gravity = (-gravity_mm_s2, 0.0)
    settle(sim, 15)
    result = sim.step(0.0, 0.0)
    weight_uN = sum(body.mass for body in space.bodies if body.body_type == body.DYNAMIC) * gravity_mm_s2
    assert result.contact_force_uN == pytest.approx(weight_uN, rel=0.05)
    assert weight_uN * 0.95 < result.peak_contact_force_uN < weight_uN * 1.15  # substep-to-substep jitter
    assert result.contact_forces_uN.sum() == pytest.approx(result.contact_force_uN)
    assert len(result.contact_points_mm) == sim.n_elements
    assert np.allclose(result.contact_points_mm[:, 0], -2.0, atol=0.05)  # on the true wall at x = -2 mm
    assert not result.valve_contact and not result.sim_error


def test_elements_enter_and_leave_with_the_inserted_length(straight: Vessel, cfg) -> None:
    sim = WireSim(straight, cfg)
    n0, length0 = sim.n_elements, sim.inserted_length_mm
    v, steps = 40.0, 15
    for _ in range(steps):
        sim.step(v, 0.0)
    pushed = v * steps * cfg.control_dt_s
    assert sim.inserted_length_mm == pytest.approx(length0 + pushed, abs=0.03 * pushed)
    assert sim.n_elements - n0 == pytest.approx(pushed / cfg.shaft_element_mm, abs=1.0)
    settle(sim, 3)  # the heavy wire needs a few tens of ms to reverse under the force-limited drive
    n_pushed, length_pushed = sim.n_elements, sim.inserted_length_mm
    for _ in range(8):
        sim.step(-v, 0.0)
    pulled = v * 8 * cfg.control_dt_s
    assert sim.inserted_length_mm == pytest.approx(length_pushed - pulled, abs=0.05 * pulled)
    assert sim.n_elements < n_pushed
    for _ in range(30):
        sim.step(-cfg.max_translation_mm_s, 0.0)
    assert sim.inserted_length_mm == pytest.approx(cfg.min_inserted_mm, abs=0.5)
    assert sim.n_elements == round(cfg.tip_length_mm / cfg.tip_element_mm) + 1


def test_inputs_are_clipped_to_the_limits(wide: Vessel, cfg) -> None:
    sim = WireSim(wide, cfg)
    length0 = sim.inserted_length_mm
    for _ in range(3):
        sim.step(10 * cfg.max_translation_mm_s, 10 * cfg.max_rotation_rad_s)
    t = 3 * cfg.control_dt_s
    assert sim.inserted_length_mm - length0 == pytest.approx(cfg.max_translation_mm_s * t, rel=0.05)
    assert sim.rotation_rad == pytest.approx(cfg.max_rotation_rad_s * t)
    assert sim.sim_time_s == pytest.approx(t)


def test_wire_points_run_from_the_insertion_point_to_the_tip(straight: Vessel, cfg) -> None:
    sim = WireSim(straight, cfg)
    points = sim.wire_points
    assert np.allclose(points[0], straight.insertion_point, atol=1e-6)
    assert np.array_equal(points[-1], sim.tip_position)
    assert straight.contains(points).all()
    steps = np.hypot(*np.diff(points, axis=0).T)
    assert steps.sum() == pytest.approx(sim.inserted_length_mm, abs=0.1)


def test_pushing_into_the_bend_gives_millinewton_forces(bent: Vessel, cfg) -> None:
    """The calibration's order of magnitude: tens of uN would make the force penalty vanish, 1e5 dominate."""
    sim = WireSim(bent, cfg)
    forces, peaks = [], []
    for _ in range(40):  # 40 mm/s for 5.3 s: up the limb and round the bend
        result = sim.step(40.0, 0.0)
        forces.append(result.contact_force_uN)
        peaks.append(result.peak_contact_force_uN)
        assert not result.sim_error
    assert 2e2 < np.mean(forces) < 2e4
    assert 1e3 < max(peaks) < 1e5


def test_sliding_contact_reads_back_normal_load_and_coulomb_friction() -> None:
    """A wire element sliding along a flat wall under its weight, read through the sim's ContactRecorder.

    pymunk's solver clamps each contact point's friction impulse at ``friction`` x its normal impulse; a
    body sliding at 300 mm/s would need far more than that to stop within a substep, so every point is at
    the clamp and the tangential part is the coefficient times the normal part to rounding (rel 1e-9).
    The normal part is the weight only on average: the capsule rocks between one and two contact points,
    so per control step it deviates by the change of the element's vertical momentum (measured < 2%;
    asserted exactly by the momentum balance, and within 3% of the weight). Friction is the only horizontal
    force (no gravity along the wall, no damping), so it must also equal the loss of horizontal momentum.
    A first control step lets the element settle onto the wall: laid exactly touching, it leaves the wall
    for a substep, and pymunk then reports the re-made contact's first impulse with the stale cached
    impulse of the earlier one (a few percent off the momentum balance), which is not what is tested here.
    """
    mu, g_mm_s2, mass_g, length_mm, radius_mm = 0.2, 1000.0, 1.0, 5.0, 0.45
    control_dt_s, substeps = 1 / 7.5, 20
    dt_s = control_dt_s / substeps
    space = pymunk.Space()
    space.iterations = 10
    space.gravity = (0.0, -g_mm_s2)
    wall = pymunk.Segment(space.static_body, (-500.0, 0.0), (500.0, 0.0), WALL_RADIUS_MM)
    wall.friction, wall.collision_type = WALL_FRICTION, WALL_COLLISION_TYPE
    a, b = (-length_mm / 2, 0.0), (length_mm / 2, 0.0)
    body = pymunk.Body(mass_g, 10 * pymunk.moment_for_segment(mass_g, a, b, radius_mm))
    body.position, body.velocity = (0.0, WALL_RADIUS_MM + radius_mm), (300.0, 0.0)
    element = pymunk.Segment(body, a, b, radius_mm)
    element.friction, element.collision_type = mu, WIRE_COLLISION_TYPE_BASE
    space.add(wall, body, element)
    recorder = ContactRecorder()
    parts: list[tuple[float, float]] = []  # (normal, tangential) impulse magnitude of each callback [uN s]

    def post_solve(arbiter: pymunk.Arbiter, space_: pymunk.Space, data: int) -> None:
        recorder.on_contact(arbiter, space_, data)
        impulse, normal = arbiter.total_impulse, arbiter.normal
        parts.append((abs(impulse.dot(normal)), abs(impulse.cross(normal))))

    space.on_collision(WIRE_COLLISION_TYPE_BASE, WALL_COLLISION_TYPE, post_solve=post_solve, data=0)
    weight_uN = mass_g * g_mm_s2
    for control_step in range(4):  # sliding all along (it loses mu g dt = 27 mm/s per control step)
        recorder.start_step()
        parts.clear()
        v0 = body.velocity
        for _ in range(substeps):
            recorder.start_substep()
            space.step(dt_s)
            recorder.end_substep(dt_s)
        v1 = body.velocity
        assert v1.x > 100.0  # still sliding
        if control_step == 0:
            continue  # settling
        indices, forces = recorder.element_forces(control_dt_s, 1)
        normal_uN = sum(n for n, _ in parts) / control_dt_s
        tangential_uN = sum(t for _, t in parts) / control_dt_s
        assert indices.tolist() == [0]
        assert tangential_uN == pytest.approx(mu * normal_uN, rel=1e-9)
        assert forces[0] == pytest.approx(math.hypot(normal_uN, tangential_uN), rel=1e-9)  # friction included
        assert normal_uN == pytest.approx(weight_uN + mass_g * (v1.y - v0.y) / control_dt_s, rel=1e-6)
        assert normal_uN == pytest.approx(weight_uN, rel=0.03)
        assert tangential_uN == pytest.approx(mass_g * (v0.x - v1.x) / control_dt_s, rel=1e-6)


def test_sliding_wire_reads_back_friction_in_its_contact_force() -> None:
    """Loose elements sliding along the wall under a sideways weight W: the sim's contact force is the
    magnitude of normal load and friction, W sqrt(1 + mu^2) (at rest it is W, test above). With mu = 1 the
    two differ by 41%; 3% covers the elements' rocking as in the single-element test."""
    mu = 1.0
    vessel = straight_vessel(diameter_mm=4.0)
    # inserted length pinned (no element enters or leaves), no drag: friction is the only force along the wall
    sim = WireSim(vessel, sim_config(wall_friction=mu, min_inserted_mm=30.0, initial_inserted_mm=30.0,
                                     max_inserted_mm=30.0, velocity_damping_per_s=0.0))
    space = sim.space
    space.remove(*space.constraints)
    gravity_mm_s2 = 1000.0
    space.gravity = (-gravity_mm_s2, 0.0)
    settle(sim, 15)
    bodies = [body for body in space.bodies if body.body_type == body.DYNAMIC]
    weight_uN = sum(body.mass for body in bodies) * gravity_mm_s2
    for body in bodies:
        body.velocity = (0.0, 400.0)  # along the wall (+y), losing mu g dt = 133 mm/s per control step
    momentum0 = sum(body.mass * body.velocity.y for body in bodies)
    result = sim.step(0.0, 0.0)
    momentum1 = sum(body.mass * body.velocity.y for body in bodies)
    assert min(body.velocity.y for body in bodies) > 100.0 and not result.sim_error  # sliding all step
    friction_uN = (momentum0 - momentum1) / sim.cfg.control_dt_s
    assert friction_uN == pytest.approx(mu * weight_uN, rel=0.03)
    assert result.contact_force_uN == pytest.approx(weight_uN * math.sqrt(1 + mu**2), rel=0.03)
