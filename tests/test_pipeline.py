"""The real DVC pipeline in a temporary git repository: stage outputs, determinism, bad params."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import ROOT

PIPELINE_FILES = ("dvc.yaml", "params.yaml", "pipeline", "src")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    return env


def _run(cwd: Path, *cmd: str, check: bool = True) -> subprocess.CompletedProcess:
    result = subprocess.run(cmd, cwd=cwd, env=_env(), capture_output=True, text=True)
    if check and result.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed ({result.returncode}):\n{result.stdout}\n{result.stderr}")
    return result


def _dvc(cwd: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    return _run(cwd, str(Path(sys.executable).parent / "dvc"), *args, check=check)


@pytest.fixture()
def project(tmp_path: Path) -> Path:
    """A throwaway copy of the pipeline as its own git + DVC repository."""
    for name in PIPELINE_FILES:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        else:
            shutil.copy2(source, tmp_path / name)
    _run(tmp_path, "git", "init", "-q")
    _run(tmp_path, "git", "config", "user.email", "test@example.invalid")
    _run(tmp_path, "git", "config", "user.name", "test")
    _dvc(tmp_path, "init", "-q")
    _dvc(tmp_path, "config", "core.analytics", "false")
    _run(tmp_path, "git", "add", "-A")
    _run(tmp_path, "git", "commit", "-q", "-m", "pipeline")
    return tmp_path


def test_geometry_stage_end_to_end(project: Path):
    _dvc(project, "repro", "geometry")
    arch = json.loads((project / "data/geometry/arch.json").read_text())
    assert arch["schema"] == "guidewire.arch/1"
    png = (project / "reports/figures/arch.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    first = (project / "data/geometry/arch.json").read_bytes()
    status = _dvc(project, "status").stdout
    assert "up to date" in status.lower() or status.strip() == ""

    # A params change: dvc sees it, and the re-run writes a different arch; reverting gives the old bytes.
    params = yaml.safe_load((project / "params.yaml").read_text())
    _run(project, "git", "add", "-A")
    _run(project, "git", "commit", "-q", "-m", "geometry run")
    params["geometry"]["aorta"]["diameter_mm"] = 16.0
    (project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    assert "geometry.aorta.diameter_mm" in _dvc(project, "params", "diff").stdout
    assert "geometry" in _dvc(project, "status").stdout
    _dvc(project, "repro", "geometry")
    assert (project / "data/geometry/arch.json").read_bytes() != first
    _run(project, "git", "checkout", "params.yaml")
    _dvc(project, "repro", "geometry")
    assert (project / "data/geometry/arch.json").read_bytes() == first


def test_bad_params_stop_the_stage_and_write_nothing(project: Path):
    params = yaml.safe_load((project / "params.yaml").read_text())
    params["geometry"]["branches"]["lcca"]["diameter_mm"] = -3
    (project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    result = _run(project, sys.executable, "pipeline/geometry.py", "--params", "params.yaml",
                  "--arch", "data/geometry/arch.json", "--figure", "reports/figures/arch.png", check=False)
    assert result.returncode == 2
    assert "geometry.branches.lcca.diameter_mm must be > 0, got -3" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (project / "data/geometry").exists() or not any((project / "data/geometry").iterdir())
    assert not (project / "reports/figures/arch.png").exists()
