"""Stage `criteria_run@<controller>-<seed>` (and `criteria_heuristic`): one run's rollout log (MCAP) ->
its criteria (JSON) and its per-episode scores (CSV), the inputs of the `criteria` stage."""

from __future__ import annotations

import argparse

from _cli import run_stage

from guidewire.criteria import criteria_and_episodes, dumps_criteria, read_logs
from guidewire.io import staged_outputs
from guidewire.reports.seeds import episodes_csv, run_json


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--log", required=True, help="input: the run's rollout log (MCAP)")
    parser.add_argument("--controller", required=True, help="the run's controller (a key of controllers, or heuristic)")
    parser.add_argument("--seed", type=int, default=None, help="the run's training seed (none for the heuristic)")
    parser.add_argument("--out", required=True, help="output: the run's criteria (JSON)")
    parser.add_argument("--episodes", required=True, help="output: one row per evaluation episode (CSV)")
    args = parser.parse_args()

    rollout = read_logs({args.controller: args.log})[args.controller]
    criteria, episodes = criteria_and_episodes(rollout)
    with staged_outputs(args.out, args.episodes) as (out_tmp, episodes_tmp):
        out_tmp.write_text(dumps_criteria(run_json(args.controller, args.seed, criteria)))
        episodes_tmp.write_text(episodes_csv(episodes))
    seed = "" if args.seed is None else f" seed {args.seed}"
    print(f"{args.controller}{seed}: {criteria['episodes']} episodes, success {criteria['success_rate']:.3f}, "
          f"mean/max contact force {criteria['mean_contact_force_mN']:.2f}/{criteria['max_contact_force_mN']:.2f} mN")


if __name__ == "__main__":
    run_stage(main)
