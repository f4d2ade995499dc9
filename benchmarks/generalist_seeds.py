"""The generalists across training seeds on the test arches: each controller's criteria as the mean over its
training seeds with a 95% bootstrap interval, and every controller paired with the reference per seed
(candidate_s / reference_s - 1), exactly as the main pipeline's ``criteria`` stage aggregates seeds
(:mod:`guidewire.reports.seeds`, rliable's percentile bootstrap). A benchmark, not a stage.

Inputs are ``pipeline/criteria_test.py --metrics`` files, one per training seed, each with a block for every
controller named (the same 1000 test episodes in each, since the test episodes do not depend on the seed)::

    .venv/bin/python benchmarks/generalist_seeds.py --metrics 0=seed0/criteria.json --metrics 1=seed1/criteria.json \\
        --controllers generalist_baseline generalist_quality --out seeds.json

Prints two Markdown tables, over all test episodes and over the successful ones (success, mean and max contact
force: mean over seeds, interval, per seed; the paired relative change against the reference), and writes every
key to ``--out`` (the successful episodes' under ``successful``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from guidewire.reports.seeds import Run, across_seeds, comparison_block

SEED = 0
"""Seed of the bootstraps (numpy's global generator, restored afterwards)."""
SHOWN = {"success_rate": ("success", 100.0, "%", 1), "mean_contact_force_mN": ("mean force", 1.0, " mN", 2),
         "max_contact_force_mN": ("max force", 1.0, " mN", 2)}
"""The keys of the printed table: heading, scale, unit and decimals."""


def read_renames(parser: argparse.ArgumentParser, specs: list[str]) -> dict[int, dict[str, str]]:
    """``{training seed: {controller: block name in that seed's file}}`` from ``SEED:BLOCK=CONTROLLER``."""
    out: dict[int, dict[str, str]] = {}
    for spec in specs:
        seed, colon, rest = spec.partition(":")
        block, sep, controller = rest.partition("=")
        if not colon or not sep or not seed.isdigit() or not block or not controller:
            parser.error(f"--rename: {spec!r} is not SEED:BLOCK=CONTROLLER")
        out.setdefault(int(seed), {})[controller] = block
    return out


def read_seed_blocks(parser: argparse.ArgumentParser, specs: list[str], controllers: list[str],
                     renames: dict[int, dict[str, str]]) -> dict[int, dict[str, dict[str, Any]]]:
    """``{training seed: {controller: criteria block}}`` from ``SEED=PATH`` arguments."""
    out: dict[int, dict[str, dict[str, Any]]] = {}
    for spec in specs:
        seed, sep, path = spec.partition("=")
        if not sep or not seed.isdigit():
            parser.error(f"--metrics: {spec!r} is not SEED=PATH")
        try:
            raw = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as error:
            parser.error(f"--metrics: cannot read {path}: {error}")
        names = renames.get(int(seed), {})
        blocks = {c: raw[names.get(c, c)] for c in controllers if names.get(c, c) in raw}
        missing = [names.get(c, c) for c in controllers if c not in blocks]
        if missing:
            parser.error(f"--metrics: {path} has no block for {missing} (it has {sorted(raw)})")
        out[int(seed)] = blocks
    return dict(sorted(out.items()))


def runs_by_controller(blocks: dict[int, dict[str, dict[str, Any]]]) -> dict[str, list[Run]]:
    controllers = next(iter(blocks.values()))
    return {c: [Run(c, seed, by_controller[c]) for seed, by_controller in blocks.items()] for c in controllers}


def summary(runs: dict[str, list[Run]], reference: str) -> dict[str, Any]:
    """Each controller's means over seeds, and the paired comparison of every other one with ``reference``."""
    out: dict[str, Any] = {"seeds": [r.seed for r in runs[reference]]}
    for name, controller_runs in runs.items():
        out[name] = across_seeds([r.criteria for r in controller_runs], SEED)
        if name != reference:
            out[f"{name}_vs_{reference}"] = comparison_block(controller_runs, runs[reference], SEED)
    return out


def successful_only(runs: dict[str, list[Run]]) -> dict[str, list[Run]]:
    """The same runs with the criteria over their successful episodes (the blocks' ``successful``)."""
    return {name: [Run(r.controller, r.seed, r.criteria["successful"]) for r in controller_runs]
            for name, controller_runs in runs.items()}


def _interval(values: list[float] | None, scale: float, decimals: int) -> str:
    return "–" if values is None else f"[{values[0] * scale:.{decimals}f}, {values[1] * scale:.{decimals}f}]"


def markdown(result: dict[str, Any], controllers: list[str], reference: str) -> str:
    seeds = ", ".join(str(s) for s in result["seeds"])
    lines = [f"| controller | {' | '.join(f'{h} (seeds {seeds})' for h, *_ in SHOWN.values())} | "
             f"{' | '.join(f'{h} vs {reference}' for h, *_ in list(SHOWN.values())[1:])} |",
             "|---" * (1 + len(SHOWN) + len(SHOWN) - 1) + "|"]
    for name in controllers:
        block, cells = result[name], []
        for key, (_, scale, unit, decimals) in SHOWN.items():
            per_seed = " / ".join(f"{v * scale:.{decimals}f}" for v in block[f"{key}_seeds"])
            interval = _interval(block[f"{key}_ci95"], scale, decimals)
            cells.append(f"{block[key] * scale:.{decimals}f}{unit} {interval} ({per_seed})")
        comparison = result.get(f"{name}_vs_{reference}")
        for key in list(SHOWN)[1:]:
            if comparison is None:
                cells.append("–")
                continue
            per_seed = " / ".join(f"{v:+.0%}" for v in comparison[f"{key}_rel_seeds"])
            low, high = comparison[f"{key}_rel_ci95"]
            cells.append(f"{comparison[f'{key}_rel']:+.0%} [{low:+.0%}, {high:+.0%}] ({per_seed})")
        lines.append(f"| `{name}` | {' | '.join(cells)} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--metrics", action="append", required=True, metavar="SEED=PATH",
                        help="a training seed's criteria_test.py --metrics file")
    parser.add_argument("--controllers", nargs="+", required=True, help="blocks to compare (the first is the reference)")
    parser.add_argument("--rename", action="append", default=[], metavar="SEED:BLOCK=CONTROLLER",
                        help="in training seed SEED's file, read block BLOCK as CONTROLLER (a run named otherwise)")
    parser.add_argument("--out", default=None, help="also write every key to this JSON file")
    args = parser.parse_args()
    if len(args.metrics) < 2:
        parser.error("--metrics: give at least two training seeds")
    reference = args.controllers[0]
    runs = runs_by_controller(read_seed_blocks(parser, args.metrics, args.controllers,
                                                   read_renames(parser, args.rename)))
    result = summary(runs, reference) | {"successful": summary(successful_only(runs), reference)}
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    print("All test episodes:\n" + markdown(result, args.controllers, reference))
    print("\nThe successful episodes (success is 100% by definition):\n"
          + markdown(result["successful"], args.controllers, reference))


if __name__ == "__main__":
    main()
