"""Does ``torch.compile`` make the pipeline's SAC update cheaper on this CPU? Prints one JSON object.

The default's update ([128, 128], batch 164, fused Adam, 3-step returns, the lean update of
``guidewire.control.sac_update``) on random transitions with the task's shapes (``update_cost.py``'s
stand-in env), one torch thread, three ways, each on a model built alike (same seed, same buffer):

- ``eager``: the pipeline's update as it runs today;
- ``compiled_forwards``: the same update with its two forward functions, the squashed Gaussian's sample and
  the critics' values, compiled by ``torch.compile`` (inductor; their backward passes are compiled with them);
- ``compiled_update``: the whole ``_one_update`` method compiled (graph breaks where it samples the replay
  buffer, reads a loss with ``.item()`` or steps an optimiser). With torch 2.13 it fails at its first update:
  the entropy coefficient's loss and the actor's loss come from one compiled graph, whose saved tensors the
  first ``backward`` frees ("Trying to backward through the graph a second time"); the error is reported.

Each compiled variant first runs ``--warmup`` updates (compilation happens there and is timed apart), then
``--updates`` updates per round, rounds alternated over the variants; the median round is reported. After
the same number of updates, the largest absolute difference of any actor or critic parameter from the eager
model says whether the compiled update still trains the same model: compiled kernels fuse and reorder
floating-point operations, and inductor draws the Gaussian noise with its own generator rather than torch's
global one, so the pipeline's bit-for-bit guarantees would not hold.

    .venv/bin/python benchmarks/update_compile.py [--updates 300] [--repeats 3] [--warmup 30]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

import guidewire.control.sac_update as sac_update
from update_cost import CONFIGURATIONS, model_for

DEFAULT = next(c for c in CONFIGURATIONS if "the default" in c["label"])


def eager_functions() -> dict:
    return {"squashed_gaussian_sample": sac_update.squashed_gaussian_sample,
            "critic_values": sac_update.critic_values}


EAGER = eager_functions()
COMPILED = {name: torch.compile(fn, dynamic=False) for name, fn in EAGER.items()}


def use_functions(functions: dict) -> None:
    """The update's module-level forward functions (``_one_update`` looks them up at each call)."""
    for name, fn in functions.items():
        setattr(sac_update, name, fn)


class Variant:
    def __init__(self, name: str) -> None:
        self.name = name
        self.model = model_for(DEFAULT)
        self.updates = 0
        if name == "compiled_update":
            self.model._one_update = torch.compile(self.model._one_update, dynamic=False)

    def run(self, updates: int) -> float:
        """``updates`` updates, one ``train`` call each as in the pipeline; wall seconds."""
        use_functions(COMPILED if self.name == "compiled_forwards" else EAGER)
        start = time.perf_counter()
        for _ in range(updates):
            self.model.train(gradient_steps=1, batch_size=DEFAULT["batch_size"])
        self.updates += updates
        return time.perf_counter() - start

    def parameters(self) -> list[torch.Tensor]:
        return [p.detach().clone() for p in (*self.model.actor.parameters(), *self.model.critic.parameters())]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--updates", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=30, help="updates before timing (compilation happens here)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    variants = [Variant(name) for name in ("eager", "compiled_forwards", "compiled_update")]
    compile_s, failed = {}, {}
    for v in list(variants):
        try:
            compile_s[v.name] = round(v.run(args.warmup), 2)
        except RuntimeError as error:
            failed[v.name] = str(error).splitlines()[0]
            variants.remove(v)
    rounds: dict[str, list[float]] = {v.name: [] for v in variants}
    for _ in range(args.repeats):  # alternated: a busy spell of the machine hits every variant alike
        for v in variants:
            rounds[v.name].append(1000 * v.run(args.updates) / args.updates)
    reference = variants[0].parameters()
    drift = {v.name: float(max((a - b).abs().max() for a, b in zip(v.parameters(), reference)))
             for v in variants[1:]}
    eager_ms = float(np.median(rounds["eager"]))
    print(json.dumps({
        "configuration": DEFAULT["label"], "torch": torch.__version__, "torch_threads": 1,
        "updates_per_round": args.updates, "repeats": args.repeats, "updates_each": variants[0].updates,
        "warmup_s": compile_s,
        "ms_per_update": {name: round(float(np.median(ms)), 2) for name, ms in rounds.items()},
        "rounds_ms": {name: [round(x, 2) for x in ms] for name, ms in rounds.items()},
        "speed_vs_eager": {name: round(eager_ms / float(np.median(ms)), 3) for name, ms in rounds.items()},
        "max_abs_parameter_difference_from_eager": drift, "failed": failed,
    }, indent=1))


if __name__ == "__main__":
    main()
