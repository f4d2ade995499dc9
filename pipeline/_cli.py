"""What every stage script shares: one clear message and exit code 2 on bad input."""

from __future__ import annotations

import sys
from collections.abc import Callable

from guidewire.config import ConfigError


def run_stage(main: Callable[[], None]) -> None:
    """Run a stage's ``main``; a ConfigError prints its one message and exits with 2."""
    try:
        main()
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
