"""Calibration of the wire simulation's force scale and speed on the project's arch; prints JSON.

Ordinary navigation: the wire is pushed straight (no rotation) at 20, 35 and 50 mm/s until 200 mm are
inserted: up the descending aorta, into and round the arch, the J-tip sliding along the walls. For each
speed: the mean over all control steps of the step's mean wall force, the same mean over the steps after
the tip entered the arch, and the peak (max over every substep) [mN]. Speed: control steps per second on
one core, for those pushes and for random actions (every joint checked against the lumen each step).

    python benchmarks/sim_calibration.py [--params params.yaml] [--set substeps=30 ...]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import yaml

from guidewire.config import GeometryConfig, SimConfig
from guidewire.geometry import build_arch
from guidewire.sim import Vessel, WireSim

INSERTED_MM = 200.0
"""Pushed this far: past the top of the arch (the aorta's centerline is ~180 mm to the ascending limb)."""
ARCH_ENTRY_MM = 80.0
"""The tip is in the arch beyond this distance up the axis from the insertion (descending limb 90 - 5 mm)."""
SPEEDS_MM_S = (20.0, 35.0, 50.0)
RANDOM_EPISODES, RANDOM_STEPS = 20, 100


def load(path: Path, changes: list[str]) -> tuple[Vessel, SimConfig]:
    """The arch and the sim section of a params file, with ``key=value`` changes to the sim section."""
    raw = yaml.safe_load(path.read_text())
    arch = build_arch(GeometryConfig.model_validate(raw["geometry"]))
    sim = dict(raw["sim"])
    for change in changes:
        key, value = change.split("=", 1)
        sim[key] = yaml.safe_load(value)
    return Vessel.from_arch(arch), SimConfig(**sim)


def push(vessel: Vessel, cfg: SimConfig, speed_mm_s: float) -> dict[str, float]:
    """Forces [mN] and speed of one straight push."""
    sim = WireSim(vessel, cfg)
    steps = int(np.ceil((INSERTED_MM - cfg.initial_inserted_mm) / (speed_mm_s * cfg.control_dt_s)))
    forces, in_arch, peaks, errors = [], [], [], 0
    start = time.perf_counter()
    for _ in range(steps):
        result = sim.step(speed_mm_s, 0.0)
        forces.append(result.contact_force_uN)
        peaks.append(result.peak_contact_force_uN)
        errors += result.sim_error
        if float(np.dot(sim.tip_position - vessel.insertion_point, vessel.insertion_direction)) > ARCH_ENTRY_MM:
            in_arch.append(result.contact_force_uN)
    seconds = time.perf_counter() - start
    return {
        "speed_mm_s": speed_mm_s,
        "steps": steps,
        "mean_force_mN": round(float(np.mean(forces)) / 1e3, 3),
        "mean_force_in_arch_mN": round(float(np.mean(in_arch)) / 1e3, 3) if in_arch else None,
        "peak_force_mN": round(float(np.max(peaks)) / 1e3, 2),
        "sim_errors": errors,
        "steps_per_s": round(steps / seconds),
        "final_inserted_mm": round(sim.inserted_length_mm, 1),
        "final_tip_mm": [round(float(x), 1) for x in sim.tip_position],
    }


def random_actions(vessel: Vessel, cfg: SimConfig) -> dict[str, float]:
    """Speed, forces and failures under uniformly random actions."""
    sim = WireSim(vessel, cfg)
    rng = np.random.default_rng(0)
    steps, errors, seconds, forces, peaks = 0, 0, 0.0, [], []
    for _ in range(RANDOM_EPISODES):
        sim.reset()
        actions = rng.uniform(-1, 1, size=(RANDOM_STEPS, 2)) * [cfg.max_translation_mm_s, cfg.max_rotation_rad_s]
        start = time.perf_counter()
        for v, w in actions:
            result = sim.step(float(v), float(w))
            steps += 1
            forces.append(result.contact_force_uN)
            peaks.append(result.peak_contact_force_uN)
            if result.sim_error or not vessel.contains(sim.wire_points).all():
                errors += 1
                break
        seconds += time.perf_counter() - start
    return {
        "episodes": RANDOM_EPISODES,
        "steps": steps,
        "mean_force_mN": round(float(np.mean(forces)) / 1e3, 3),
        "peak_force_mN": round(float(np.max(peaks)) / 1e3, 2),
        "failed_episodes": errors,
        "steps_per_s": round(steps / seconds),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--params", type=Path, default=Path(__file__).resolve().parents[1] / "params.yaml")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="change sim parameters")
    args = parser.parse_args()
    vessel, cfg = load(args.params, args.set)
    report = {
        "sim": cfg.model_dump(),
        "push": [push(vessel, cfg, v) for v in SPEEDS_MM_S],
        "random": random_actions(vessel, cfg),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
