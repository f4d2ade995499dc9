"""Stage `evaluate@<controller>`: the best checkpoint on the final evaluation seeds -> MCAP and rerun logs.

Every step of every episode goes to the MCAP log (the source of truth for the criteria); the first
``evaluate.rerun_episodes`` episodes also go to a rerun recording. Episodes run on ``evaluate.workers``
processes and are written in seed order. ``--controller heuristic`` rolls out the scripted heuristic
controller instead of a model (no ``--model``).
"""

from __future__ import annotations

import argparse

from _cli import run_stage

import guidewire
from guidewire.config import load_params
from guidewire.control.evaluate import HEURISTIC, EvaluationSetup, evaluation_seeds, reward_controller
from guidewire.control.runs import code_digest
from guidewire.geometry import load_arch
from guidewire.recording import McapRolloutWriter, RerunRolloutWriter, file_sha256
from guidewire.recording.parallel import rollout_episodes_parallel


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--controller", required=True)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--arch", required=True, help="input: arch.json")
    parser.add_argument("--model", help="input: best.zip (not for the heuristic)")
    parser.add_argument("--mcap", required=True, help="output: every step of every episode")
    parser.add_argument("--rrd", required=True, help="output: rerun recording of the first episodes")
    args = parser.parse_args()

    params = load_params(args.params)
    reward_controller(params, args.controller)
    arch = load_arch(args.arch)
    setup = EvaluationSetup(args.params, args.arch, args.controller, args.model)
    model_sha = "" if args.controller == HEURISTIC else file_sha256(setup.checked_model_path())
    code_version = f"{guidewire.__version__}+{code_digest()[:12]}"
    with McapRolloutWriter(args.mcap, arch=arch, params=params, controller=args.controller,
                           model_sha256=model_sha, code_version=code_version) as log, \
         RerunRolloutWriter(args.rrd, arch=arch, params=params, controller=args.controller,
                            max_episodes=params.evaluate.rerun_episodes) as recording:
        episodes = rollout_episodes_parallel(setup, evaluation_seeds(params), writers=[log, recording],
                                             workers=params.evaluate.workers)
    print(f"{args.controller}: {len(episodes)} episodes, success rate {episodes['success'].mean():.3f} "
          f"-> {args.mcap}, {args.rrd}")


if __name__ == "__main__":
    run_stage(main)
