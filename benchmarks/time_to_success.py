"""Wall-clock and env steps to a trained controller: one training configuration on the real env.

Trains one controller with params.yaml's settings (changed by ``--set``), evaluates it every
``train.eval_freq`` steps on the fixed checkpoint-selection seeds (as the pipeline does), and stops once
the selection success rate has reached ``--threshold`` at ``--hold`` evaluations in a row (or at
``--max-steps``). Prints one JSON object: the step and wall time at which the success first reached the
threshold (of the run of ``--hold`` evaluations that held it), the final success and mean contact force,
the updates done, and where the time went (gradient updates / env steps / evaluations / the rest).

Run two configurations at once, one core each, so that every comparison is a ratio from the same
period of the machine::

    .venv/bin/python benchmarks/time_to_success.py --label default > a.json &
    .venv/bin/python benchmarks/time_to_success.py --label small --set 'sac.net_arch=[128, 128]' > b.json &
    wait

``--set`` takes ``dotted.key=value`` with a YAML value, like ``dvc exp run -S``.
"""

from __future__ import annotations

import argparse
import json
import platform
import signal
import sys
import time
from pathlib import Path
from typing import Any

import torch
import yaml
from stable_baselines3.common.callbacks import BaseCallback

from _timing import StepTimer, UpdateTimer

from guidewire.config import ConfigError, Params, parse_params
from guidewire.control.evaluation import curve_row, run_episodes
from guidewire.control.training import make_sac, make_training_env
from guidewire.env import AorticArchEnv
from guidewire.geometry import build_arch
from guidewire.reports.curves import first_held


def params_with(path: Path, settings: list[str]) -> Params:
    """params.yaml with ``dotted.key=yaml-value`` settings applied, validated like the pipeline's."""
    raw = yaml.safe_load(path.read_text())
    for setting in settings:
        key, sep, value = setting.partition("=")
        if not sep:
            raise ConfigError(f"--set {setting}: expected dotted.key=value")
        node = raw
        *parents, leaf = key.split(".")
        for part in parents:
            if not isinstance(node.get(part), dict):
                raise ConfigError(f"--set {setting}: {part} is not a section of {path}")
            node = node[part]
        if leaf not in node:
            raise ConfigError(f"--set {setting}: {key} is not a key of {path}")
        node[leaf] = yaml.safe_load(value)
    return parse_params(raw, f"{path} with --set")


def _held_row(rows: list[dict[str, Any]], threshold: float, hold: int) -> dict[str, Any] | None:
    """The evaluation row from which the success rate stayed >= ``threshold`` for ``hold`` rows, if any."""
    step = first_held([r["success_rate"] for r in rows], [r["step"] for r in rows], threshold, hold)
    return next((r for r in rows if r["step"] == step), None) if step is not None else None


class SuccessWatch(BaseCallback):
    """Evaluates every ``eval_freq`` steps; stops training once the threshold held ``hold`` times."""

    def __init__(self, params: Params, controller: str, arch, threshold: float, hold: int,
                 max_wall_s: float) -> None:
        super().__init__(verbose=0)
        self.max_wall_s = max_wall_s
        self.params, self.controller, self.arch = params, controller, arch
        self.threshold, self.hold = threshold, hold
        cfg = params.train
        self.seeds = [params.seed + cfg.eval_seed_offset + i for i in range(cfg.eval_episodes)]
        self.rows: list[dict[str, Any]] = []
        self.eval_seconds = 0.0
        self.reached: dict[str, float] | None = None
        self.start = time.perf_counter()
        self.stop_reason = "max_steps"
        self.interrupted = False
        signal.signal(signal.SIGTERM, self._interrupt)  # `kill` ends the run early but still prints its JSON

    def _interrupt(self, signum: int, frame: Any) -> None:
        self.interrupted = True

    def _on_step(self) -> bool:
        if self.interrupted:
            self.stop_reason = "interrupted"
            return False
        if self.num_timesteps % self.params.train.eval_freq != 0:
            return True
        begin = time.perf_counter()
        episodes = run_episodes(
            lambda: AorticArchEnv(params=self.params, controller=self.controller, arch=self.arch),
            lambda obs: self.model.predict(obs, deterministic=True)[0],
            self.seeds, self.params.env.max_episode_steps,
        )
        self.eval_seconds += time.perf_counter() - begin
        row = curve_row(self.num_timesteps, episodes) | {"wall_s": round(time.perf_counter() - self.start, 1)}
        self.rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
        held = _held_row(self.rows, self.threshold, self.hold)
        if held is not None:
            self.reached = {"steps": held["step"], "wall_s": held["wall_s"]}
            self.stop_reason = "reached"
            return False
        if row["wall_s"] >= self.max_wall_s:
            self.stop_reason = "max_minutes"
            return False
        return True


def summary_of_log(log: Path, label: str, threshold: float, hold: int) -> dict[str, Any]:
    """The curve part of the JSON object from a run's stderr (one evaluation row per line), for a run that
    was stopped before it could print its own; the time split is unknown there (null)."""
    rows = [json.loads(line) for line in log.read_text().splitlines() if line.startswith("{")]
    reached = _held_row(rows, threshold, hold)
    last = rows[-1]
    return {"label": label, "controller": "baseline", "settings": [], "threshold": threshold, "hold": hold,
            "reached": reached is not None, "stopped_by": "killed (summary from its log)",
            "steps_to_threshold": reached["step"] if reached else None,
            "wall_s_to_threshold": reached["wall_s"] if reached else None,
            "env_steps": last["step"], "wall_s": last["wall_s"], "final_success_rate": last["success_rate"],
            "final_mean_contact_force_mN": last["mean_contact_force_mN"], "updates": None, "ms_per_update": None,
            "ms_per_env_step": None, "share_updates": None, "share_env": None, "share_evaluation": None,
            "share_other": None,
            "curve": [{k: r[k] for k in ("step", "success_rate", "mean_contact_force_mN", "wall_s")} for r in rows]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--params", type=Path, default=Path("params.yaml"))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings")
    parser.add_argument("--controller", default="baseline")
    parser.add_argument("--label", default="", help="name of the configuration in the output")
    parser.add_argument("--threshold", type=float, default=0.95, help="selection success rate to reach")
    parser.add_argument("--hold", type=int, default=2, help="evaluations in a row at the threshold")
    parser.add_argument("--max-steps", type=int, default=300_000, help="give up after this many env steps")
    parser.add_argument("--max-minutes", type=float, default=60.0, help="give up after this wall time")
    parser.add_argument("--summarise-log", type=Path, metavar="STDERR",
                        help="do not train: print the JSON of a stopped run from its stderr log")
    args = parser.parse_args()
    if args.summarise_log is not None:
        print(json.dumps(summary_of_log(args.summarise_log, args.label, args.threshold, args.hold)))
        return
    try:
        params = params_with(args.params, args.settings)
        params.controller(args.controller)
    except ConfigError as exc:
        raise SystemExit(f"error: {exc}") from None
    torch.set_num_threads(params.train.torch_threads)

    arch = build_arch(params.geometry)
    env = make_training_env(params, args.controller, arch)
    timer = StepTimer(env.env)
    env.env = timer
    model = make_sac(env, params, params.seed)
    updates = UpdateTimer(model)
    watch = SuccessWatch(params, args.controller, arch, args.threshold, args.hold, 60 * args.max_minutes)
    model.learn(total_timesteps=args.max_steps, callback=watch, progress_bar=False)
    wall = time.perf_counter() - watch.start
    last = watch.rows[-1] if watch.rows else {}
    print(json.dumps({
        "label": args.label,
        "controller": args.controller,
        "settings": args.settings,
        "threshold": args.threshold,
        "hold": args.hold,
        "reached": watch.reached is not None,
        "stopped_by": watch.stop_reason,
        "steps_to_threshold": watch.reached["steps"] if watch.reached else None,
        "wall_s_to_threshold": watch.reached["wall_s"] if watch.reached else None,
        "env_steps": int(model.num_timesteps),
        "wall_s": round(wall, 1),
        "final_success_rate": last.get("success_rate"),
        "final_mean_contact_force_mN": last.get("mean_contact_force_mN"),
        "updates": int(model._n_updates),
        "ms_per_update": round(1000 * updates.seconds / max(model._n_updates, 1), 2),
        "ms_per_env_step": round(1000 * timer.seconds / max(model.num_timesteps, 1), 3),
        "share_updates": round(updates.seconds / wall, 3),
        "share_env": round(timer.seconds / wall, 3),
        "share_evaluation": round(watch.eval_seconds / wall, 3),
        "share_other": round(1 - (updates.seconds + timer.seconds + watch.eval_seconds) / wall, 3),
        "curve": [{k: r[k] for k in ("step", "success_rate", "mean_contact_force_mN", "wall_s")}
                  for r in watch.rows],
        "sac": params.sac.model_dump(mode="json"),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip()
                   + f", torch {torch.__version__}, {torch.get_num_threads()} thread(s)",
    }))


if __name__ == "__main__":
    main()
