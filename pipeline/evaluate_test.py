"""Stage `evaluate_test@<controller>` (generalisation/dvc.yaml): one controller on every test arch.

Every episode of test arch ``a`` goes to ``--out/<arch seed>.mcap`` (the first ``test.rerun_arches``
arches also to ``.rrd``); the episode seeds are the same for every controller, and the targets lie on the
branches ``--reachability`` proves reachable (:mod:`guidewire.family.evaluation`). Episodes run on
``evaluate.workers`` processes; the logs do not depend on how many. The folder appears whole or not at all.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from _cli import run_stage

import guidewire
from guidewire.config import ConfigError, load_params
from guidewire.control.runs import code_digest
from guidewire.family.config import load_study
from guidewire.family.evaluation import (PerArchWriter, HeldOutSetup, model_path, reward_of, held_out_arch_files,
                                         episode_seeds, load_test_arches)
from guidewire.geometry import load_arch
from guidewire.recording import file_sha256
from guidewire.recording.parallel import rollout_episodes_parallel


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--controller", required=True, help="a generalist, a params.yaml controller, or heuristic")
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--study", required=True)
    parser.add_argument("--arches", required=True, help="input: folder of <set>/<seed>.json")
    parser.add_argument("--reachability", required=True,
                        help="input: reports/generalisation/reachability.csv (targets only on proven branches)")
    parser.add_argument("--generalist-models", required=True, help="input: <generalist>/best.zip")
    parser.add_argument("--fixed-models", required=True, help="input: <controller>-seed<s>/best.zip")
    parser.add_argument("--out", required=True, help="output: folder of <arch seed>.mcap (and .rrd)")
    args = parser.parse_args()

    params, study = load_params(args.params), load_study(args.study)
    reward_of(args.controller, params, study)
    files = held_out_arch_files(Path(args.arches), study)
    model = model_path(args.controller, study, Path(args.generalist_models), Path(args.fixed_models))
    if model is not None and not model.exists():
        raise ConfigError(f"{model}: model file not found")
    load_test_arches(files, Path(args.reachability))  # every arch has a proven branch, before any episode runs
    arches = [load_arch(f) for f in files]  # the logs carry each arch whole
    pairs = episode_seeds(params, study)
    arch_of_seed = {seed: a for a, seed in pairs}
    out = Path(args.out)
    tmp = out.with_name(out.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    writer = PerArchWriter(tmp, arches, [int(f.stem) for f in files], arch_of_seed, study.test.rerun_arches,
                           params=params, controller=args.controller,
                           model_sha256="" if model is None else file_sha256(model),
                           code_version=f"{guidewire.__version__}+{code_digest()[:12]}")
    setup = HeldOutSetup(str(Path(args.params).resolve()), str(Path(args.study).resolve()),
                         str(Path(args.arches).resolve()), str(Path(args.reachability).resolve()), args.controller,
                         None if model is None else str(model.resolve()))
    try:
        episodes = rollout_episodes_parallel(setup, [seed for _, seed in pairs], writers=[writer],
                                             workers=params.evaluate.workers)
        writer.close()
    except BaseException:
        writer.abort()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    shutil.rmtree(out, ignore_errors=True)
    tmp.rename(out)
    print(f"{args.controller}: {len(episodes)} episodes on {len(files)} test arches, "
          f"success rate {episodes['success'].mean():.3f} -> {out}")


if __name__ == "__main__":
    run_stage(main)
