"""Stage `criteria_test` (generalisation/dvc.yaml): the test logs of every controller -> the study's
criteria (``reports/generalisation/criteria.json``, DVC metrics; success by arch type, variant, size and
target branch), a Table-1-style table over the test arches, success per arch (CSV) and a figure of success
by arch type, variant and size."""

from __future__ import annotations

import argparse
from pathlib import Path

from _cli import run_stage

from guidewire.criteria import dumps_criteria
from guidewire.family.results import (arch_logs, combined_rollout, controller_block, per_arch_csv, per_arch_rows,
                                      plot_success_by_arch, read_arch_table, study_metrics,
                                      success_by_target, target_vessels)
from guidewire.family.proofs import proven_branches
from guidewire.geometry import load_arch
from guidewire.io import staged_outputs
from guidewire.reports.args import named_paths
from guidewire.reports.table import table1_csv, table1_markdown


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--logs", action="append", required=True, metavar="NAME=FOLDER",
                        help="input: a controller's folder of per-arch test logs (in table order)")
    parser.add_argument("--arch-table", required=True, help="input: reports/generalisation/arch_sets.csv")
    parser.add_argument("--arches", required=True, help="input: folder of <set>/<seed>.json (the targets' branches)")
    parser.add_argument("--reachability", required=True, help="input: reports/generalisation/reachability.csv")
    parser.add_argument("--metrics", required=True, help="output: criteria per controller (JSON)")
    parser.add_argument("--table-md", required=True, help="output: the table (Markdown)")
    parser.add_argument("--table-csv", required=True, help="output: the table (CSV)")
    parser.add_argument("--per-arch", required=True, help="output: success per controller and test arch (CSV)")
    parser.add_argument("--figure", required=True, help="output: success by arch type, variant and size (PNG)")
    args = parser.parse_args()

    arch_table = read_arch_table(Path(args.arch_table))
    arches = {seed: load_arch(Path(args.arches) / "test" / f"{seed}.json") for seed in arch_table}
    reachable = proven_branches(Path(args.reachability))
    blocks, rows, by_target = {}, [], {}
    for name, folder in named_paths(args.logs, "--logs").items():
        rollout, arch_of_episode = combined_rollout(arch_logs(Path(folder)))
        vessels = target_vessels(rollout, arch_of_episode, arches)
        blocks[name], scores = controller_block(rollout, vessels, reachable)
        rows += per_arch_rows(name, scores, arch_of_episode, arch_table)
        by_target[name] = success_by_target(scores, vessels, reachable, arch_table)
    metrics = study_metrics(blocks, rows, by_target)
    sources = {name: str(folder) for name, folder in named_paths(args.logs, "--logs").items()}
    with staged_outputs(args.metrics, args.table_md, args.table_csv, args.per_arch, args.figure) as tmps:
        metrics_tmp, md_tmp, csv_tmp, per_arch_tmp, figure_tmp = tmps
        metrics_tmp.write_text(dumps_criteria(metrics))
        md_tmp.write_text(table1_markdown(blocks, sources, paper=False))
        csv_tmp.write_text(table1_csv(blocks))
        per_arch_tmp.write_text(per_arch_csv(rows))
        plot_success_by_arch(metrics, figure_tmp)
    for name, block in metrics.items():
        print(f"{name}: {block['episodes']} episodes on {block['arches']} test arches, success "
              f"{block['success_rate']:.3f} ({block['success_rate_proven_reachable']} on the "
              f"{block['episodes_proven_reachable']} with a proven branch), by type {block['success_by_arch_type']}")


if __name__ == "__main__":
    run_stage(main)
