"""Does a history of observations, other route points, or a wider network help a generalist? Trains one
generalist of the study with the last ``k`` observations stacked (gymnasium's FrameStackObservation,
flattened: k times the observation's size; ``--history 1``: the study's own observation), optionally other
route points (``--route-ahead-mm``, none for the tracking observation alone), other hidden layers
(``--net-arch``), another force weight of its reward (``--force-per-uN``) or a force weight that changes
at one step of training (``--force-from STEP WEIGHT``: a penalty curriculum; with ``--relabel`` the replay
buffer's stored transitions take the new weight too) on the training arches, the
checkpoint-selection evaluation on the selection arches exactly as the study's runs, and prints one JSON
object: the selection curve beside the committed run's curve of the same generalist
(``reports/generalisation/curves/<name>.csv``), the same seed, settings and evaluation episodes. A
benchmark, not a stage: its run directory is a throwaway one.

    .venv/bin/python benchmarks/generalist_history.py --name generalist_baseline --history 4 --steps 120000
    .venv/bin/python benchmarks/generalist_history.py --history 1 --net-arch 256 256 --steps 120000
    .venv/bin/python benchmarks/generalist_history.py --history 1 --route-ahead-mm --steps 200000
    .venv/bin/python benchmarks/generalist_history.py --history 1 --seed 1 --steps 200000
    .venv/bin/python benchmarks/generalist_history.py --name generalist_quality --history 1 --force-per-uN=-9.86e-7 --steps 200000
    .venv/bin/python benchmarks/generalist_history.py --name generalist_quality --history 1 --force-from 100000 -0.00000197 --steps 200000 --keep-model runs/x4_from_1e5
    .venv/bin/python benchmarks/generalist_history.py --name generalist_quality --history 1 --force-from 100000 -0.00000197 --relabel --steps 200000

With ``--keep-model DIR`` the kept checkpoint survives the run, for a test evaluation:
``pipeline/evaluate_test.py --controller <name> --generalist-models DIR ...`` with an ``--out`` of its own.

Curricula that share the paper's weight up to STEP share the run up to STEP: ``--keep-switch DIR`` keeps
the training checkpoint at STEP (model, replay buffer, curve rows, RNG states; written before any transition
with the new weight), and ``--fork-from DIR`` starts a curriculum with another WEIGHT from it, in the time
of the steps after STEP. A fork resumes as an interrupted run does (reseeded at its step), so after STEP it
is another draw of the same training, not the uninterrupted run step for step. Not with ``--relabel``:
the checkpoint does not hold the stored transitions' contact forces.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import FlattenObservation, FrameStackObservation

from _generalists import committed_curve, report

from guidewire.config import Params, load_params
from guidewire.family.config import load_study
from guidewire.family.training import GeneralistRun, arch_files, generalist_params
from guidewire.geometry import Arch, load_arch


def with_force_weight(params: Params, controller: str, force_per_uN: float) -> Params:
    """``params`` with the force weight [1/µN] of ``controller``'s reward replaced."""
    weights = params.controller(controller).model_copy(update={"force_per_uN": force_per_uN})
    return params.model_copy(update={"controllers": {**params.controllers, controller: weights}})


class ForceRelabel(gym.Wrapper):
    """The training env of a relabelling curriculum. It keeps every step's contact force [µN] in the order the
    replay buffer stores the transitions (one per env step, the warm-up's included). At the curriculum's step
    it moves the force term of every stored reward, and of that step's own reward (stored after the step's
    callback), to the new weight: from then on the whole buffer carries one force weight."""

    def __init__(self, env: gym.Env, run: HistoryRun) -> None:
        super().__init__(env)
        self.run = run
        self.forces_uN: list[float] = []

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        self.forces_uN.append(info["contact_force_uN"])
        switch_step, weight = self.run.curriculum
        if len(self.forces_uN) == switch_step:
            delta = weight - self.run.params.controller(self.run.controller).force_per_uN
            buffer = self.run.model.replay_buffer
            stored = switch_step - 1
            if buffer.full or buffer.pos != stored:
                raise RuntimeError(f"replay buffer holds {buffer.pos} transitions (full: {buffer.full}), "
                                   f"the env made {stored}: cannot relabel")
            buffer.rewards[:stored, 0] += np.float32(delta) * np.asarray(self.forces_uN[:stored], np.float32)
            reward += delta * info["contact_force_uN"]
        return observation, reward, terminated, truncated, info


class HistoryRun(GeneralistRun):
    """A generalist run whose envs stack the last ``history`` observations. Its ``curriculum`` is the study's
    (``generalists.force_curriculum``) unless ``--force-from`` or ``--force-per-uN`` replaces it."""

    history = 4
    relabel = False
    """At the curriculum's step the stored transitions take the new weight too (:class:`ForceRelabel`);
    otherwise the replay buffer keeps the rewards its transitions were stored with."""
    model = None
    """The model being trained, known from the first selection evaluation on."""
    keep_switch: Path | None = None
    """Where to copy the training checkpoint written at the curriculum's step."""

    def evaluate(self, model, step: int):
        """The selection evaluation (and the curriculum's switch), keeping the model for the relabelling."""
        self.model = model
        return super().evaluate(model, step)

    def checkpoint(self, model) -> None:
        super().checkpoint(model)
        if self.keep_switch is not None and model.num_timesteps == self.curriculum[0]:
            shutil.copytree(self.checkpoint_dir, self.keep_switch / "checkpoint", dirs_exist_ok=True)
            shutil.copyfile(self.workdir / "best.zip", self.keep_switch / "best.zip")

    def env(self, arches: list[Arch], *, cycle: bool = False) -> gym.Env:
        env = super().env(arches, cycle=cycle)
        if self.relabel and arches is self.training:
            env = ForceRelabel(env, self)
        return env if self.history == 1 else FlattenObservation(FrameStackObservation(env, self.history))


def fork_checkpoint(parser: argparse.ArgumentParser, folder: Path, switch_step: int, relabel: bool) -> Path:
    """``folder`` once checked to hold a checkpoint at ``switch_step`` (as ``--keep-switch`` writes it)."""
    if relabel:
        parser.error("--fork-from: not with --relabel (the checkpoint holds no contact forces to relabel with)")
    state = folder / "checkpoint" / "state.json"
    if not state.exists() or not (folder / "best.zip").exists():
        parser.error(f"--fork-from: {folder} holds no checkpoint/state.json and best.zip (see --keep-switch)")
    step = json.loads(state.read_text())["step"]
    if step != switch_step:
        parser.error(f"--fork-from: the checkpoint in {folder} is at step {step}, not --force-from's {switch_step}")
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--study", default="generalisation/params.yaml")
    parser.add_argument("--arches", default="data/generalisation/arches")
    parser.add_argument("--name", default="generalist_baseline")
    parser.add_argument("--history", type=int, default=4)
    parser.add_argument("--steps", type=int, default=120000)
    parser.add_argument("--seed", type=int, default=None, help="training seed (default: the study's train_seed)")
    parser.add_argument("--net-arch", type=int, nargs="+", default=None, help="hidden layers (default: params.yaml's)")
    parser.add_argument("--route-ahead-mm", type=float, nargs="*", default=None,
                        help="route point distances (default: the study's; none: no route points)")
    parser.add_argument("--force-per-uN", type=float, default=None,
                        help="force weight of the generalist's reward [1/uN] (default: its params.yaml controller's)")
    parser.add_argument("--force-from", nargs=2, type=float, default=None, metavar=("STEP", "WEIGHT"),
                        help="from this step (a multiple of the study's eval_freq) on, this force weight [1/uN]")
    parser.add_argument("--relabel", action="store_true",
                        help="with --force-from: at STEP the replay buffer's stored rewards take the new weight too")
    parser.add_argument("--keep-switch", default=None, metavar="DIR",
                        help="with --force-from: copy the training checkpoint at STEP to DIR (for --fork-from)")
    parser.add_argument("--fork-from", default=None, metavar="DIR",
                        help="with --force-from: start from the checkpoint at STEP that --keep-switch kept in DIR")
    parser.add_argument("--keep-model", default=None, metavar="DIR",
                        help="copy the kept checkpoint to DIR/<name>/best.zip (evaluate_test.py's --generalist-models)")
    parser.add_argument("--out", default=None, help="also write the JSON object to this file")
    args = parser.parse_args()
    study = load_study(args.study)
    budget = {"total_steps": args.steps} | ({} if args.seed is None else {"train_seed": args.seed})
    study = study.model_copy(update={"generalists": study.generalists.model_copy(update=budget)})
    if args.route_ahead_mm is not None:
        observation = study.observation.model_validate(
            {**study.observation.model_dump(), "route_ahead_mm": tuple(args.route_ahead_mm)})
        study = study.model_copy(update={"observation": observation})
    params = generalist_params(load_params(args.params), study)
    if args.net_arch:
        params = params.model_copy(update={"sac": params.sac.model_copy(update={"net_arch": args.net_arch})})
    reward = study.generalists.controllers[args.name]
    if args.force_per_uN is not None:
        params = with_force_weight(params, reward, args.force_per_uN)
    training, selection = ([load_arch(f) for f in arch_files(Path(args.arches), s, study)]
                           for s in ("training", "selection"))
    HistoryRun.history = args.history
    curriculum = None
    """What replaces the study's curriculum, with --force-from (its switch) or --force-per-uN (none)."""
    if args.force_from is not None:
        switch_step = int(args.force_from[0])
        if switch_step <= 0 or switch_step % study.generalists.eval_freq or switch_step >= args.steps:
            parser.error(f"--force-from: STEP {switch_step} must be a multiple of the study's eval_freq "
                         f"({study.generalists.eval_freq}) below --steps")
        if args.relabel and switch_step == study.generalists.eval_freq:
            parser.error("--relabel: STEP must come after the first selection evaluation (the buffer is "
                         "reached through the model the evaluations see)")
        if args.relabel and args.keep_switch:
            parser.error("--keep-switch: not with --relabel (its checkpoint would hold the relabelled buffer)")
        curriculum = (switch_step, args.force_from[1])
        HistoryRun.relabel = args.relabel
        HistoryRun.keep_switch = None if args.keep_switch is None else Path(args.keep_switch)
    else:
        for option in ("relabel", "keep_switch", "fork_from"):
            if getattr(args, option):
                parser.error(f"--{option.replace('_', '-')}: only with --force-from")
    if args.fork_from is not None:
        fork = fork_checkpoint(parser, Path(args.fork_from), switch_step, args.relabel)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as workdir:
        run = HistoryRun(params, reward, study, training, selection,
                         Path(workdir) / "run", "benchmark")
        if args.force_from is not None or args.force_per_uN is not None:
            run.curriculum = curriculum
        if args.fork_from is not None:
            shutil.copytree(fork / "checkpoint", run.checkpoint_dir)
            shutil.copyfile(fork / "best.zip", run.workdir / "best.zip")  # the run adds its key file
        metrics = run.train()
        rows = run.rows
        if args.keep_model:
            kept = Path(args.keep_model) / args.name / "best.zip"
            kept.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(run.workdir / "best.zip", kept)
    committed = committed_curve(args.name)
    result = {
        "name": args.name, "history": args.history, "steps": args.steps, "net_arch": params.sac.net_arch,
        "route_ahead_mm": list(study.observation.route_ahead_mm),
        "observation_size": study.observation.size * args.history,
        "train_seed": study.generalists.train_seed,
        "reward_weights": params.controller(reward).model_dump(mode="json"),
        "force_from": None if run.curriculum is None else dict(zip(("step", "force_per_uN"), run.curriculum)),
        "relabel": HistoryRun.relabel,
        "forked_at_step": run.curriculum[0] if args.fork_from else None,
        "selection_success": {r["step"]: round(r["success_rate"], 3) for r in rows},
        "selection_mean_contact_force_mN": {r["step"]: round(r["mean_contact_force_mN"], 3) for r in rows},
        "committed_selection_success": {s: v for s, v in committed.items() if s <= args.steps},
        "best_success_rate": metrics["best_success_rate"], "best_step": metrics["best_step"],
        "wall_s": round(time.perf_counter() - start, 1),
    }
    report(result, args.out)


if __name__ == "__main__":
    main()
