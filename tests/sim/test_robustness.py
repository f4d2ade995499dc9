"""Fuzz, blow-up detection and determinism of the wire simulation."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from sim_vessels import arch_vessels, bent_vessel, sim_config, straight_vessel

from guidewire.config import SimConfig
from guidewire.sim import StepResult, Vessel, WireSim

Policy = Callable[[int], tuple[float, float]]


def policy(kind: int, rng: np.random.Generator, cfg: SimConfig) -> Policy:
    """Random and adversarial drives: random, full push with a fixed turn, push-pull, bang-bang."""
    v, w = cfg.max_translation_mm_s, cfg.max_rotation_rad_s
    if kind == 0:
        return lambda k: (float(rng.uniform(-v, v)), float(rng.uniform(-w, w)))
    if kind == 1:
        turn = float(rng.uniform(-w, w))
        return lambda k: (v, turn)
    if kind == 2:
        period = int(rng.integers(2, 10))
        return lambda k: (v if (k // period) % 2 == 0 else -v, w)
    return lambda k: (v * float(rng.choice([-1.0, 1.0, 1.0])), w * float(rng.choice([-1.0, 1.0])))


def run_episodes(vessel: Vessel, cfg: SimConfig, episodes: int, steps: int, seed: int) -> list[str]:
    """Failures ('' for none) of seeded episodes; every joint is checked against the lumen each step."""
    sim = WireSim(vessel, cfg)
    failures = []
    for episode in range(episodes):
        rng = np.random.default_rng([seed, episode])
        act = policy(episode % 4, rng, cfg)
        sim.reset()
        failure = ""
        for k in range(steps):
            result = sim.step(*act(k))
            points = sim.wire_points
            if result.sim_error or not np.isfinite(points).all() or not vessel.contains(points).all():
                failure = f"episode {episode} step {k}: {sim.failure or 'outside the lumen'}"
                break
            assert np.isfinite(result.contact_force_uN) and result.peak_contact_force_uN >= 0
        failures.append(failure)
    return failures


@pytest.mark.parametrize("name", ["straight", "bent", "narrow"])
def test_fuzz_tubes(name: str) -> None:
    vessel = {"straight": straight_vessel(), "bent": bent_vessel(), "narrow": bent_vessel(diameter_mm=8.0)}[name]
    failures = [f for f in run_episodes(vessel, sim_config(), episodes=40, steps=60, seed=1) if f]
    assert failures == []


ARCHES = arch_vessels()


@pytest.mark.skipif(not ARCHES, reason="guidewire.geometry is not there yet")
@pytest.mark.parametrize("seed", list(ARCHES))
def test_fuzz_arch(seed: int | None) -> None:
    failures = [f for f in run_episodes(ARCHES[seed], sim_config(), episodes=40, steps=60, seed=2) if f]
    assert failures == []


def test_nan_velocity_is_a_sim_error(bent: Vessel, cfg: SimConfig) -> None:
    sim = WireSim(bent, cfg)
    sim.step(30.0, 0.0)
    body = next(b for b in sim.space.bodies if b.body_type == b.DYNAMIC)
    body.velocity = (math.nan, 0.0)
    result = sim.step(30.0, 0.0)
    assert result.sim_error
    assert sim.step(0.0, 0.0).sim_error  # stays failed until reset
    sim.reset()
    assert not sim.step(30.0, 0.0).sim_error


def test_huge_velocity_is_a_sim_error(bent: Vessel, cfg: SimConfig) -> None:
    sim = WireSim(bent, cfg)
    for body in sim.space.bodies:
        if body.body_type == body.DYNAMIC:
            body.velocity = (0.0, 1e7)
    assert sim.step(0.0, 0.0).sim_error


@pytest.mark.parametrize(("depth_mm", "escaped"), [(0.3, False), (0.7, False), (0.9, True), (2.0, True)])
def test_a_joint_escapes_only_past_the_wall_capsules(straight: Vessel, cfg: SimConfig, depth_mm: float,
                                                     escaped: bool) -> None:
    """Joints pressed into the wall up to the capsules' centre lines (0.8 mm) are a contact, deeper an escape."""
    sim = WireSim(straight, cfg)
    wall_x_mm = 9.0  # the straight tube is 18 mm wide around x = 0
    for body in sim.space.bodies:
        if body.body_type == body.DYNAMIC:  # every element along the wall, depth_mm outside it
            body.angle = math.pi / 2
            body.position = (wall_x_mm + depth_mm, body.position.y)
    assert (sim._failure() == "outside the lumen") is escaped


def rollout(vessel: Vessel, cfg: SimConfig) -> tuple[list[np.ndarray], list[StepResult]]:
    sim = WireSim(vessel, cfg)
    act = policy(0, np.random.default_rng(7), cfg)
    points, results = [], []
    for k in range(60):
        results.append(sim.step(*act(k)))
        points.append(sim.wire_points)
    return points, results


def test_identical_runs_are_bitwise_identical(bent: Vessel, cfg: SimConfig) -> None:
    points_a, results_a = rollout(bent, cfg)
    points_b, results_b = rollout(bent, cfg)
    for pa, pb, ra, rb in zip(points_a, points_b, results_a, results_b, strict=True):
        assert np.array_equal(pa, pb)
        assert ra.contact_force_uN == rb.contact_force_uN
        assert ra.peak_contact_force_uN == rb.peak_contact_force_uN
        assert np.array_equal(ra.contact_points_mm, rb.contact_points_mm)
        assert np.array_equal(ra.contact_forces_uN, rb.contact_forces_uN)
        assert ra.valve_contact == rb.valve_contact


def test_reset_restarts_the_same_episode(bent: Vessel, cfg: SimConfig) -> None:
    sim = WireSim(bent, cfg)
    start = sim.wire_points
    for _ in range(20):
        sim.step(50.0, 1.5)
    sim.reset()
    assert np.array_equal(sim.wire_points, start)
    assert sim.sim_time_s == 0.0 and sim.rotation_rad == 0.0


def test_valve_contact_is_flagged() -> None:
    """Pushed round the bend and down the far limb, the wire ends up in the valve region."""
    vessel = bent_vessel()
    sim = WireSim(vessel, sim_config())
    flagged = False
    for _ in range(60):
        flagged |= sim.step(50.0, 0.0).valve_contact
    assert flagged
    sim.reset()
    assert not any(sim.step(20.0, 0.0).valve_contact for _ in range(10))  # still in the near limb
