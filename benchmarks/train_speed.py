"""SAC training speed on the real env, and where the time goes.

Prints one JSON object: env_steps_per_s (SAC on guidewire/AorticArch-v0 at params.yaml's sac settings,
one torch thread), and the share of wall time spent in env.step, in gradient updates and elsewhere
(action sampling, replay buffer, callbacks).

    .venv/bin/python benchmarks/train_speed.py [--steps 3000] [--params params.yaml]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import torch

from _timing import StepTimer, UpdateTimer

from guidewire.config import load_params
from guidewire.control.training import make_sac, make_training_env
from guidewire.geometry import build_arch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--steps", type=int, default=3000, help="timed steps after the warm-up")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    params = load_params(args.params)
    arch = build_arch(params.geometry)
    env = make_training_env(params, "quality", arch)
    timed = StepTimer(env.env)
    env.env = timed
    warmup = 500
    sac = params.sac.model_copy(update={"learning_starts": warmup})
    model = make_sac(env, params.model_copy(update={"sac": sac}), seed=0)
    model.learn(total_timesteps=warmup + 10)  # fill the buffer past learning_starts, compile nothing
    updates = UpdateTimer(model)
    timed.seconds = 0.0
    start = time.perf_counter()
    model.learn(total_timesteps=args.steps, reset_num_timesteps=False)
    wall = time.perf_counter() - start
    print(json.dumps({
        "env_steps_per_s": round(args.steps / wall, 1),
        "steps": args.steps,
        "torch_threads": args.threads,
        "net_arch": list(params.sac.net_arch),
        "batch_size": params.sac.batch_size,
        "train_freq": params.sac.train_freq,
        "gradient_steps": params.sac.gradient_steps,
        "share_env_step": round(timed.seconds / wall, 3),
        "share_gradient_updates": round(updates.seconds / wall, 3),
        "share_other": round(1 - (timed.seconds + updates.seconds) / wall, 3),
        "ms_per_env_step": round(1000 * timed.seconds / args.steps, 3),
        "ms_per_update_call": round(1000 * updates.seconds / max(args.steps // params.sac.train_freq, 1), 3),
        "machine": f"{platform.machine()}, {torch.get_num_threads()} torch threads",
    }))


if __name__ == "__main__":
    main()
