"""Substeps per control step against speed and escapes, on the arch and seeded variants; prints JSON.

For each substep count: seeded episodes of random and adversarial actions (random, full push with a
fixed turn, push-pull at full speed and rotation, bang-bang), every joint checked against the true lumen
after each control step. An escape is an episode that ends with ``sim_error`` or a joint outside the lumen.

    python benchmarks/sim_substeps.py [--params params.yaml] [--substeps 5 10 20 30] [--episodes 15]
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

ARCH_SEEDS = (None, 1, 3, 4)
STEPS = 60


def action(kind: int, k: int, rng: np.random.Generator, v: float, w: float, state: dict) -> tuple[float, float]:
    """The four fuzz drives of tests/sim/test_robustness.py."""
    if kind == 0:
        return float(rng.uniform(-v, v)), float(rng.uniform(-w, w))
    if kind == 1:
        return v, state.setdefault("turn", float(rng.uniform(-w, w)))
    if kind == 2:
        period = state.setdefault("period", int(rng.integers(2, 10)))
        return (v if (k // period) % 2 == 0 else -v), w
    return v * float(rng.choice([-1.0, 1.0, 1.0])), w * float(rng.choice([-1.0, 1.0]))


def trial(vessels: list[Vessel], cfg: SimConfig, episodes: int) -> dict[str, float]:
    escapes, steps, seconds, forces = 0, 0, 0.0, []
    for vessel in vessels:
        sim = WireSim(vessel, cfg)
        for episode in range(episodes):
            rng, state = np.random.default_rng(episode), {}
            sim.reset()
            start = time.perf_counter()
            for k in range(STEPS):
                result = sim.step(*action(episode % 4, k, rng, cfg.max_translation_mm_s, cfg.max_rotation_rad_s, state))
                steps += 1
                forces.append(result.contact_force_uN)
                if result.sim_error or not vessel.contains(sim.wire_points).all():
                    escapes += 1
                    break
            seconds += time.perf_counter() - start
    return {
        "substeps": cfg.substeps,
        "episodes": episodes * len(vessels),
        "escapes": escapes,
        "steps_per_s": round(steps / seconds),
        "mean_force_mN": round(float(np.mean(forces)) / 1e3, 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--params", type=Path, default=Path(__file__).resolve().parents[1] / "params.yaml")
    parser.add_argument("--substeps", type=int, nargs="+", default=[5, 10, 15, 20, 30, 40])
    parser.add_argument("--episodes", type=int, default=15, help="per arch (4 arches)")
    args = parser.parse_args()
    raw = yaml.safe_load(args.params.read_text())
    geometry = GeometryConfig.model_validate(raw["geometry"])
    vessels = [Vessel.from_arch(build_arch(geometry, variation_seed=seed)) for seed in ARCH_SEEDS]
    rows = [trial(vessels, SimConfig(**{**raw["sim"], "substeps": n}), args.episodes) for n in args.substeps]
    print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
