"""Cost of one SAC gradient update, and where its time goes; prints one JSON object.

A stand-in env with the task's shapes (8 observations, 2 actions) fills the replay buffer; then
``model.train`` runs ``--updates`` gradient steps per configuration, one torch thread, as one call each
(the pipeline calls it once per env step, so its per-call work counts). "lean" rows use the pipeline's
update (``guidewire.control.sac_update``: the same numbers as SB3's, with less framework work). With
``--profile`` the first configuration is also run under ``torch.profiler`` and the operators with the
most self CPU time are listed (shares of the profiled total).

    .venv/bin/python benchmarks/update_cost.py [--updates 300] [--repeats 3] [--profile]
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import SAC

import guidewire  # noqa: F401  (pins the MKL / ATen kernels as the pipeline does)
from guidewire.control.training import training_class

CONFIGURATIONS = (
    {"label": "[255, 255, 255] batch 164 (authors)", "net_arch": [255, 255, 255], "batch_size": 164},
    {"label": "[255, 255, 255] batch 164, fused Adam", "net_arch": [255, 255, 255], "batch_size": 164, "fused": True},
    {"label": "[256, 256] batch 256 (SB3 default)", "net_arch": [256, 256], "batch_size": 256},
    {"label": "[128, 128] batch 164", "net_arch": [128, 128], "batch_size": 164},
    {"label": "[128, 128] batch 164, fused Adam", "net_arch": [128, 128], "batch_size": 164, "fused": True},
    {"label": "[128, 128] batch 164, fused Adam, 3-step", "net_arch": [128, 128], "batch_size": 164,
     "fused": True, "n_steps": 3},
    {"label": "[128, 128] batch 164, fused Adam, 3-step, lean (the default)", "net_arch": [128, 128],
     "batch_size": 164, "fused": True, "n_steps": 3, "lean": True},
    {"label": "[255, 255, 255] batch 164, lean", "net_arch": [255, 255, 255], "batch_size": 164, "lean": True},
    {"label": "[64, 64] batch 256, fused Adam", "net_arch": [64, 64], "batch_size": 256, "fused": True},
)


LeanSAC = training_class("sac", 0.0)
"""SAC with the pipeline's update."""


class ShapedNoise(gym.Env):
    """Random transitions with the task's observation and action shapes."""

    observation_space = gym.spaces.Box(-1, 1, (8,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (2,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        done = bool(self.np_random.random() < 0.01)
        return self.observation_space.sample(), float(self.np_random.normal()), done, False, {}


def model_for(cfg: dict) -> SAC:
    policy_kwargs = {"net_arch": cfg["net_arch"]}
    if cfg.get("fused"):
        policy_kwargs["optimizer_kwargs"] = {"fused": True}
    model = (LeanSAC if cfg.get("lean") else SAC)("MlpPolicy", ShapedNoise(), batch_size=cfg["batch_size"], learning_starts=0,
                learning_rate=1.99e-3, n_steps=cfg.get("n_steps", 1), policy_kwargs=policy_kwargs,
                device="cpu", seed=0)
    model.learn(2000)
    model.train(gradient_steps=20, batch_size=cfg["batch_size"])  # warm caches and allocator
    return model


def ms_per_update(model: SAC, updates: int, batch_size: int) -> float:
    start = time.perf_counter()
    for _ in range(updates):
        model.train(gradient_steps=1, batch_size=batch_size)
    return 1000 * (time.perf_counter() - start) / updates


def profile(model: SAC, batch_size: int, top: int = 12) -> list[dict]:
    from torch.profiler import ProfilerActivity
    from torch.profiler import profile as torch_profile

    with torch_profile(activities=[ProfilerActivity.CPU]) as prof:
        model.train(gradient_steps=100, batch_size=batch_size)
    events = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)
    total = sum(e.self_cpu_time_total for e in events)
    return [{"op": e.key, "share": round(e.self_cpu_time_total / total, 3), "calls": e.count} for e in events[:top]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--updates", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3, help="rounds; the median is reported")
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    models = [model_for(cfg) for cfg in CONFIGURATIONS]
    top = profile(models[0], CONFIGURATIONS[0]["batch_size"]) if args.profile else None
    times: list[list[float]] = [[] for _ in CONFIGURATIONS]
    for _ in range(args.repeats):  # rounds over every configuration: a busy spell hits them all alike
        for cfg, model, ms in zip(CONFIGURATIONS, models, times, strict=True):
            ms.append(ms_per_update(model, args.updates, cfg["batch_size"]))
    results = [{"configuration": cfg["label"], "ms_per_update": round(float(np.median(ms)), 2),
                "rounds_ms": [round(t, 2) for t in ms]} for cfg, ms in zip(CONFIGURATIONS, times, strict=True)]
    a = torch.randn(164, 256)
    b = torch.randn(256, 256)
    for _ in range(50):
        a @ b
    start = time.perf_counter()
    for _ in range(1000):
        a @ b
    matmul_s = (time.perf_counter() - start) / 1000
    print(json.dumps({"updates": args.updates, "repeats": args.repeats, "torch_threads": 1, "results": results,
                      "matmul_164x256x256_us": round(1e6 * matmul_s, 1),
                      "matmul_gflop_s": round(2 * 164 * 256 * 256 / matmul_s / 1e9, 1),
                      "cpu_capability": torch.backends.cpu.get_cpu_capability(),
                      "profile_of_first": top}, indent=1))


if __name__ == "__main__":
    main()
