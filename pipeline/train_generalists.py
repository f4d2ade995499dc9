"""Stage `train_generalists` (generalisation/dvc.yaml): the generalist controllers on the training arches.

Each generalist (``generalists.controllers`` of the study's params) is one Ray task on one core, in its
work directory under ``--runs`` (resumed if interrupted, skipped if done with the same key); then the
best checkpoint (chosen on the selection arches), its learning curve and its metrics are exported.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from _cli import run_stage

from guidewire.config import load_params
from guidewire.control.runs import export_run
from guidewire.family.config import load_study
from guidewire.family.training import GeneralistSpec, arch_files, generalist_key, generalist_params, train_all


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--study", required=True)
    parser.add_argument("--arch", required=True, help="input: the fixed arch.json (part of the run key)")
    parser.add_argument("--arches", required=True, help="input: folder of <set>/<seed>.json")
    parser.add_argument("--runs", required=True, help="work directories of the runs (not a DVC output)")
    parser.add_argument("--models", required=True, help="output: <name>/best.zip per generalist")
    parser.add_argument("--curves", required=True, help="output: <name>.csv learning curves")
    parser.add_argument("--metrics", required=True, help="output: <name>.json training metrics")
    parser.add_argument("--timing", required=True, help="output: <name>.json wall time")
    args = parser.parse_args()

    params, study = load_params(args.params), load_study(args.study)
    training, selection = (arch_files(Path(args.arches), s, study) for s in ("training", "selection"))
    specs = []
    for name in study.generalists.controllers:
        key = generalist_key(params, study, name, Path(args.arch), training, selection)
        specs.append(GeneralistSpec(name, str(Path(args.params).resolve()), str(Path(args.study).resolve()),
                                    str(Path(args.arches).resolve()), str((Path(args.runs) / name).resolve()), key))
    train_all(specs, generalist_params(params, study).train.torch_threads)
    for spec in specs:
        metrics = export_run(Path(spec.workdir), Path(args.models) / spec.name, Path(args.curves) / f"{spec.name}.csv",
                             Path(args.metrics) / f"{spec.name}.json", spec.key, Path(args.timing) / f"{spec.name}.json")
        print(f"{spec.name}: best selection success {metrics['best_success_rate']:.2f} at step "
              f"{metrics['best_step']}, {metrics['wall_time_s'] / 60:.1f} min")


if __name__ == "__main__":
    run_stage(main)
