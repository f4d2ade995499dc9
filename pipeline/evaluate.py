"""Stage `evaluate@<controller>`: the best checkpoint on the final evaluation seeds -> MCAP and rerun logs.

Every step of every episode goes to the MCAP log (the source of truth for the criteria); the first
``evaluate.rerun_episodes`` episodes also go to a rerun recording. ``--controller heuristic`` rolls out
the scripted heuristic controller instead of a model (no ``--model``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
from _cli import run_stage

import guidewire
from guidewire.config import ConfigError, load_params
from guidewire.control.runs import code_digest
from guidewire.geometry import load_arch
from guidewire.recording import McapRolloutWriter, RerunRolloutWriter, file_sha256, rollout_episodes

HEURISTIC = "heuristic"


def evaluation_seeds(params) -> list[int]:
    """The final evaluation seeds: the same for every controller, disjoint from checkpoint selection."""
    cfg = params.evaluate
    return [params.seed + cfg.seed_offset + i for i in range(cfg.episodes)]


def load_policy(controller: str, model_path: str | None, env: gym.Env):
    """(policy, model sha256): the model's deterministic (mean) action, or the scripted heuristic."""
    if controller == HEURISTIC:
        from guidewire.env.heuristic import heuristic_policy

        return heuristic_policy(env), ""
    if model_path is None or not Path(model_path).exists():
        raise ConfigError(f"{model_path}: model file not found (run the stage train@{controller})")
    import torch
    from stable_baselines3 import SAC

    torch.set_num_threads(1)
    model = SAC.load(model_path, device="cpu")
    return (lambda obs: model.predict(obs, deterministic=True)[0]), file_sha256(model_path)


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
    controller = args.controller
    reward_controller = controller if controller != HEURISTIC else next(iter(params.controllers))
    params.controller(reward_controller)
    arch = load_arch(args.arch)
    env = gym.make(guidewire.ENV_ID, params=params, controller=reward_controller, arch=arch,
                   max_episode_steps=params.env.max_episode_steps)
    policy, model_sha = load_policy(controller, args.model, env)
    code_version = f"{guidewire.__version__}+{code_digest()[:12]}"
    with McapRolloutWriter(args.mcap, arch=arch, params=params, controller=controller,
                           model_sha256=model_sha, code_version=code_version) as log, \
         RerunRolloutWriter(args.rrd, arch=arch, params=params, controller=controller,
                            max_episodes=params.evaluate.rerun_episodes) as recording:
        rollout = rollout_episodes(env, policy, evaluation_seeds(params), writers=[log, recording])
    success = rollout.episodes["success"].mean()
    print(f"{controller}: {len(rollout.episodes)} episodes, success rate {success:.3f} -> {args.mcap}, {args.rrd}")


if __name__ == "__main__":
    run_stage(main)
