"""Train the first steps of a committed run again and compare its curve with the committed one.

A code change that should not change what training computes (a faster sim step, a leaner update) must
give the committed learning curve row for row. This trains ``--controller`` with training seed
``--seed`` on ``params.yaml`` for ``--steps`` env steps (a multiple of ``train.eval_freq``) in a
scratch directory, with the pipeline's own ``TrainingRun``, and prints one JSON object: the wall time,
the curve rows and whether they equal the committed rows of ``reports/curves/<run>.csv`` (to the six
digits the CSV keeps). Run two at once, one core each, to time two versions of the code side by side::

    .venv/bin/python benchmarks/curve_prefix.py --controller baseline --steps 30000
    PYTHONPATH=/path/to/old/checkout/src .venv/bin/python benchmarks/curve_prefix.py ...   # other code
"""

from __future__ import annotations

import argparse
import csv
import json
import tempfile
import time
from pathlib import Path

import guidewire
from guidewire.config import load_params
from guidewire.control.training import TrainingRun
from guidewire.geometry import load_arch
from guidewire.io import run_name

CURVE_COLUMNS = ("success_rate", "mean_reward", "mean_episode_steps", "mean_contact_force_mN")


def committed_rows(path: Path, steps: int) -> list[dict[str, str]]:
    with path.open() as f:
        return [row for row in csv.DictReader(f) if int(row["step"]) <= steps]


def same_as_committed(rows: list[dict], committed: list[dict[str, str]]) -> bool:
    if len(rows) != len(committed):
        return False
    return all(int(c["step"]) == r["step"] and all(f"{r[k]:.6f}" == c[k] for k in CURVE_COLUMNS)
               for r, c in zip(rows, committed, strict=True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--controller", default="baseline")
    parser.add_argument("--seed", type=int, default=0, help="training seed")
    parser.add_argument("--steps", type=int, default=30000)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--arch", default="data/geometry/arch.json")
    args = parser.parse_args()
    params = load_params(args.params).for_training_seed(args.seed)
    if args.steps % params.train.eval_freq:
        parser.error(f"--steps {args.steps} is not a multiple of train.eval_freq ({params.train.eval_freq})")
    params = params.model_copy(update={"train": params.train.model_copy(update={"total_steps": args.steps})})
    arch = load_arch(args.arch)
    name = run_name(args.controller, args.seed)
    with tempfile.TemporaryDirectory() as workdir:
        start = time.perf_counter()
        run = TrainingRun(params, args.controller, arch, Path(workdir), key="curve_prefix")
        run.train()
        wall_s = time.perf_counter() - start
    committed = committed_rows(Path("reports/curves") / f"{name}.csv", args.steps)
    print(json.dumps({"run": name, "steps": args.steps, "wall_s": round(wall_s, 1),
                      "package": str(Path(guidewire.__file__).parent),
                      "same_as_committed": same_as_committed(run.rows, committed), "rows": run.rows}, indent=1))


if __name__ == "__main__":
    main()
