"""Stage `arch_sets` (generalisation/dvc.yaml): the family's training, selection and test arches, each as
an arch.json, a table of what they are, a summary per set and a figure of the first test arches."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from _cli import run_stage

from guidewire.config import load_params
from guidewire.family.config import load_study
from guidewire.family.report import arch_row, plot_arch_sample, rows_csv, sets_summary
from guidewire.family.sets import SET_NAMES, FamilySets
from guidewire.io import staged_outputs

FIGURE_ARCHES = 18


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml", help="input: the fixed arch the family starts from")
    parser.add_argument("--study", required=True, help="input: the study's params (family, sets)")
    parser.add_argument("--arches", required=True, help="output: folder of <set>/<seed>.json")
    parser.add_argument("--table", required=True, help="output: one row per arch (CSV)")
    parser.add_argument("--summary", required=True, help="output: per set, counts by type and variant (JSON)")
    parser.add_argument("--figure", required=True, help="output: the first test arches (PNG)")
    args = parser.parse_args()

    study = load_study(args.study)
    family = FamilySets(load_params(args.params).geometry, study.family, study.sets)
    out = Path(args.arches)
    tmp = out.with_name(out.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    rows = []
    for name in SET_NAMES:
        (tmp / name).mkdir(parents=True)
        for draw in family.arches(name):
            (tmp / name / f"{draw.seed}.json").write_text(draw.arch.to_json())
            rows.append(arch_row(name, draw))
    summary = sets_summary(rows)
    with staged_outputs(args.table, args.summary, args.figure) as (table_tmp, summary_tmp, figure_tmp):
        table_tmp.write_text(rows_csv(rows))
        summary_tmp.write_text(json.dumps(summary, indent=2) + "\n")
        plot_arch_sample(family.arches("test")[:FIGURE_ARCHES], figure_tmp,
                         f"The first {FIGURE_ARCHES} of {study.sets.test.count} test arches (one scale)")
        shutil.rmtree(out, ignore_errors=True)
        tmp.rename(out)
    for name, entry in summary.items():
        print(f"{name}: {entry['arches']} arches, types {entry['by_type']}, variants {entry['by_variant']}, "
              f"size {entry['size_mm'][0]:.0f}-{entry['size_mm'][1]:.0f} mm")


if __name__ == "__main__":
    run_stage(main)
