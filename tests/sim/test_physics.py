"""Physics invariants with numbers: free advance, mirrored tip, known contact force, elements in and out."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_vessels import sim_config, straight_vessel

from guidewire.sim import Vessel, WireSim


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
