"""Would a generalist gain from a larger budget? Continues a finished generalist run of the study from its
last checkpoint to ``--steps`` and prints one JSON object with the selection curve (the study's 60
episodes on the 20 selection arches, every ``generalists.eval_freq`` steps), the committed curve beside it.

The continuation runs in a copy of the run's work directory, under the run's own key, so the study's
run is untouched; with ``--workdir`` the copy is kept there, and a continuation stopped part-way goes on
from its last checkpoint when the command is run again. It is the run the study would train with ``generalists.total_steps = --steps``: resume is
exact (model, replay buffer and random states come from the checkpoint; tested for the fixed-arch runs)
and the learning rate is constant, so the budget changes nothing before the old end. The test arches
are never read. A benchmark, not a stage.

    .venv/bin/python benchmarks/generalist_longer.py --name generalist_baseline --steps 300000
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from _generalists import committed_curve, report

from guidewire.config import ConfigError, load_params
from guidewire.family.config import load_study
from guidewire.family.training import GeneralistRun, arch_files, check_no_test_arch, generalist_params
from guidewire.geometry import load_arch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--study", default="generalisation/params.yaml")
    parser.add_argument("--arches", default="data/generalisation/arches")
    parser.add_argument("--runs", default="data/generalisation/train_runs", help="the study's run directories")
    parser.add_argument("--name", default="generalist_baseline")
    parser.add_argument("--steps", type=int, default=300000, help="the larger budget [env steps]")
    parser.add_argument("--workdir", default=None, help="keep the continued run here (default: a temporary folder)")
    parser.add_argument("--out", default=None, help="also write the JSON object to this file")
    args = parser.parse_args()
    study = load_study(args.study)
    source = Path(args.runs) / args.name
    if not (source / "done.json").exists():
        raise ConfigError(f"{source}: no finished run to continue (run make generalisation first)")
    done = json.loads((source / "done.json").read_text())
    if args.steps <= done["rows"][-1]["step"]:
        raise ConfigError(f"--steps: {args.steps} is not past the run's end at {done['rows'][-1]['step']}")
    longer = study.model_copy(update={"generalists": study.generalists.model_copy(update={"total_steps": args.steps})})
    params = generalist_params(load_params(args.params), longer)
    files = {s: arch_files(Path(args.arches), s, study) for s in ("training", "selection")}
    check_no_test_arch(files["training"] + files["selection"], study)
    training, selection = ([load_arch(f) for f in files[s]] for s in ("training", "selection"))
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as temp:
        workdir = Path(args.workdir) if args.workdir else Path(temp) / args.name
        if not (workdir / "key.txt").exists() or (workdir / "key.txt").read_text().strip() != done["key"]:
            shutil.rmtree(workdir, ignore_errors=True)
            shutil.copytree(source, workdir)
        run = GeneralistRun(params, study.generalists.controllers[args.name], longer, training, selection,
                            workdir, done["key"])
        metrics = run.train()
        rows = run.rows
    result = {
        "name": args.name, "steps": args.steps, "continued_from_step": done["rows"][-1]["step"],
        "selection_success": {r["step"]: round(r["success_rate"], 3) for r in rows},
        "selection_mean_contact_force_mN": {r["step"]: round(r["mean_contact_force_mN"], 3) for r in rows},
        "committed_selection_success": committed_curve(args.name),
        "best_success_rate": metrics["best_success_rate"], "best_step": metrics["best_step"],
        "continuation_wall_s": round(time.perf_counter() - start, 1),
    }
    report(result, args.out)


if __name__ == "__main__":
    main()
