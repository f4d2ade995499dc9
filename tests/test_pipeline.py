"""The real DVC pipeline in a temporary git repository: stage outputs, determinism, bad params."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml

from helpers import dvc, run

def test_geometry_stage_end_to_end(project: Path):
    dvc(project, "repro", "geometry")
    arch = json.loads((project / "data/geometry/arch.json").read_text())
    assert arch["schema"] == "guidewire.arch/1"
    png = (project / "reports/figures/arch.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    first = (project / "data/geometry/arch.json").read_bytes()
    status = dvc(project, "status", "geometry").stdout
    assert "up to date" in status.lower() or status.strip() == ""

    # A params change: dvc sees it, and the re-run writes a different arch; reverting gives the old bytes.
    params = yaml.safe_load((project / "params.yaml").read_text())
    run(project, "git", "add", "-A")
    run(project, "git", "commit", "-q", "-m", "geometry run")
    params["geometry"]["aorta"]["diameter_mm"] = 16.0
    (project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    assert "geometry.aorta.diameter_mm" in dvc(project, "params", "diff").stdout
    assert "geometry" in dvc(project, "status").stdout
    dvc(project, "repro", "geometry")
    assert (project / "data/geometry/arch.json").read_bytes() != first
    run(project, "git", "checkout", "params.yaml")
    dvc(project, "repro", "geometry")
    assert (project / "data/geometry/arch.json").read_bytes() == first


def test_bad_params_stop_the_stage_and_write_nothing(project: Path):
    params = yaml.safe_load((project / "params.yaml").read_text())
    params["geometry"]["branches"]["lcca"]["diameter_mm"] = -3
    (project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    result = run(project, sys.executable, "pipeline/geometry.py", "--params", "params.yaml",
                  "--arch", "data/geometry/arch.json", "--figure", "reports/figures/arch.png", check=False)
    assert result.returncode == 2
    assert "geometry.branches.lcca.diameter_mm must be > 0, got -3" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (project / "data/geometry").exists() or not any((project / "data/geometry").iterdir())
    assert not (project / "reports/figures/arch.png").exists()
