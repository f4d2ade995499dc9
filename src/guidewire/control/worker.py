"""A training worker process: ``python -m guidewire.control.worker --controller NAME ...``.

Started by :class:`guidewire.control.runs.RunManager`; trains (or resumes) one controller in its work
directory and records a failure in ``failed.json`` rather than dying silently.
"""

from __future__ import annotations

import argparse
import json
import os
import traceback
from pathlib import Path

from guidewire.config import load_params
from guidewire.control.training import TrainingRun
from guidewire.geometry import load_arch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--controller", required=True)
    parser.add_argument("--params", required=True)
    parser.add_argument("--arch", required=True)
    parser.add_argument("--workdir", required=True)
    parser.add_argument("--key", required=True)
    args = parser.parse_args()
    workdir = Path(args.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "worker.json").write_text(json.dumps({"pid": os.getpid(), "key": args.key}))
    try:
        params = load_params(args.params)
        params.controller(args.controller)
        run = TrainingRun(params, args.controller, load_arch(args.arch), workdir, args.key)
        metrics = run.train()
        print(json.dumps(metrics), flush=True)
    except Exception as exc:  # recorded for the waiting stage, then re-raised for the log
        (workdir / "failed.json").write_text(json.dumps({"error": f"{type(exc).__name__}: {exc}"}))
        traceback.print_exc()
        raise SystemExit(1) from None


if __name__ == "__main__":
    main()
