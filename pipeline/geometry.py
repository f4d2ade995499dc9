"""Stage `geometry`: params.yaml -> the aortic arch (arch.json) and its figure (paper Fig. 1)."""

from __future__ import annotations

import argparse

from _cli import run_stage

from guidewire.config import load_params
from guidewire.geometry import build_arch
from guidewire.io import staged_outputs
from guidewire.reports.figures import plot_arch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml", help="parameter file")
    parser.add_argument("--arch", required=True, help="output: arch.json")
    parser.add_argument("--figure", required=True, help="output: arch.png")
    args = parser.parse_args()

    params = load_params(args.params)
    arch = build_arch(params.geometry)
    with staged_outputs(args.arch, args.figure) as (arch_tmp, figure_tmp):
        arch_tmp.write_text(arch.to_json())
        plot_arch(arch, figure_tmp)
    print(f"arch: {len(arch.centerlines.edges)} centerline edges, "
          f"{sum(len(w) for w in arch.walls)} wall points, target region {arch.target_length_mm:.1f} mm")


if __name__ == "__main__":
    run_stage(main)
