"""Reading a YAML params file into a pydantic model, with one ConfigError naming the file and every bad key
(the studies' files: ``sweeps/<name>/params.yaml``, ``generalisation/params.yaml``)."""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

from pydantic import BaseModel, ValidationError

from guidewire.config import ConfigError, read_yaml

Model = TypeVar("Model", bound=BaseModel)


def load_model(path: str | Path, model: type[Model]) -> Model:
    """``path`` parsed as YAML and validated as ``model``; ConfigError for a missing file, bad YAML or keys."""
    path = Path(path)
    raw = read_yaml(path)
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        lines = [f"{'.'.join(str(p) for p in e['loc']) or 'file'}: {e['msg']}" for e in exc.errors()]
        raise ConfigError(f"{path}: " + "; ".join(lines)) from None
