"""Cost of one policy action, stable-baselines3's ``predict`` against the pipeline's; prints one JSON object.

The rollout asks the policy for one exploration action per env step, and every evaluation for one mean
action per step. This times ``--calls`` such calls on one observation for SB3's ``SAC.predict`` and for
``LeanSAC.predict`` (``guidewire.control.sac_update.predict_action``: the same actions and random draws),
with the default [128, 128] networks and one torch thread, in ``--repeats`` alternated rounds (median
reported), and checks that both return the same actions.

    .venv/bin/python benchmarks/action_cost.py [--calls 3000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.policies import BasePolicy

import guidewire  # noqa: F401  (pins the MKL / ATen kernels as the pipeline does)
from guidewire.control.sac_update import predict_action
from update_cost import ShapedNoise


def default_policy() -> BasePolicy:
    """An SAC policy of the default shape after a short run on random transitions."""
    model = SAC("MlpPolicy", ShapedNoise(), learning_starts=100, batch_size=164, device="cpu", seed=0,
                policy_kwargs={"net_arch": [128, 128]})
    model.learn(300)
    return model.policy


def us_per_call(act, observations: np.ndarray) -> float:
    start = time.perf_counter()
    for obs in observations:
        act(obs)
    return 1e6 * (time.perf_counter() - start) / len(observations)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=5, help="alternated rounds; the median is reported")
    args = parser.parse_args()
    torch.set_num_threads(1)
    policy = default_policy()
    observations = np.random.default_rng(0).uniform(-1, 1, (args.calls, 1, 8)).astype(np.float32)
    variants = {
        (mode, name): act
        for mode, deterministic in (("exploration (rollout)", False), ("mean (evaluation)", True))
        for name, act in (
            ("sb3", lambda obs, d=deterministic: policy.predict(obs, deterministic=d)[0]),
            ("lean", lambda obs, d=deterministic: predict_action(policy, obs, d)),
        )
    }
    for mode, deterministic in (("exploration", False), ("mean", True)):
        torch.manual_seed(1)
        sb3 = [policy.predict(o, deterministic=deterministic)[0] for o in observations[:200]]
        torch.manual_seed(1)
        lean = [predict_action(policy, o, deterministic) for o in observations[:200]]
        if not all(np.array_equal(a, b) for a, b in zip(sb3, lean, strict=True)):
            raise SystemExit(f"{mode} actions differ between SB3 and the lean path")
    times: dict[tuple[str, str], list[float]] = {key: [] for key in variants}
    for _ in range(args.repeats):
        for key, act in variants.items():
            times[key].append(us_per_call(act, observations))
    results = [{"action": mode, "path": name, "us_per_call": round(float(np.median(t)), 1),
                "rounds_us": [round(x, 1) for x in t]} for (mode, name), t in times.items()]
    print(json.dumps({"calls": args.calls, "repeats": args.repeats, "torch_threads": 1, "same_actions": True,
                      "results": results}, indent=1))


if __name__ == "__main__":
    main()
