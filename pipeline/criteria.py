"""Stage `criteria`: rollout logs (MCAP) -> the paper's criteria (DVC metrics) and Tab. 1 (Markdown, CSV)."""

from __future__ import annotations

import argparse

from _cli import run_stage

from guidewire.criteria import criteria_json, dumps_criteria, read_logs
from guidewire.io import staged_outputs
from guidewire.reports.args import named_paths
from guidewire.reports.table import table1_csv, table1_markdown


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--log", action="append", required=True, metavar="NAME=PATH",
                        help="input: a controller's rollout log (repeat; table columns in this order)")
    parser.add_argument("--metrics", required=True, help="output: criteria.json")
    parser.add_argument("--table-md", required=True, help="output: table1.md")
    parser.add_argument("--table-csv", required=True, help="output: table1.csv")
    args = parser.parse_args()

    logs = named_paths(args.log, "--log")
    criteria = criteria_json(read_logs(logs))
    with staged_outputs(args.metrics, args.table_md, args.table_csv) as (metrics_tmp, md_tmp, csv_tmp):
        metrics_tmp.write_text(dumps_criteria(criteria))
        md_tmp.write_text(table1_markdown(criteria, sources={n: str(p) for n, p in logs.items()}))
        csv_tmp.write_text(table1_csv(criteria))
    for name, c in criteria.items():
        print(f"{name}: {c['episodes']} episodes, success {c['success_rate']:.3f}, "
              f"mean/max contact force {c['mean_contact_force_mN']:.2f}/{c['max_contact_force_mN']:.2f} mN")


if __name__ == "__main__":
    run_stage(main)
