"""`make readme`: rewrite the README's generated blocks from the pipeline's artifacts (not a stage).

    .venv/bin/python pipeline/readme.py [--check]

``--check`` changes nothing and exits with 1 when the README differs from what the artifacts give.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from _cli import run_stage

from guidewire.config import load_params
from guidewire.geometry import build_arch
from guidewire.reports.readme import fill_readme, sections

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only report whether the README is current")
    args = parser.parse_args()
    params = load_params(ROOT / "params.yaml")
    readme = ROOT / "README.md"
    text = readme.read_text()
    filled = fill_readme(text, sections(ROOT / "reports", build_arch(params.geometry), list(params.controllers),
                                 ROOT / "benchmarks/results/time_to_success"))
    if args.check:
        print("README: generated blocks are current" if filled == text else "README: generated blocks are stale")
        raise SystemExit(0 if filled == text else 1)
    readme.write_text(filled)
    print("README: generated blocks rewritten")


if __name__ == "__main__":
    run_stage(main)
