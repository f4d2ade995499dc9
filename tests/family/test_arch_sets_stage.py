"""The `arch_sets` stage through real DVC on small sets: one arch.json per seed of each set, the table and
summary agree with the files, the same params give the same bytes, bad params write nothing."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import yaml

from guidewire.family.anatomy import bct_drop_lcca_diameters
from guidewire.geometry import load_arch
from helpers import dvc, make_project

SMALL_SETS = {"training": {"first_seed": 0, "count": 4}, "selection": {"first_seed": 50, "count": 2},
              "test": {"first_seed": 90, "count": 3}}


def _study(project: Path, **sets) -> None:
    path = project / "generalisation/params.yaml"
    study = yaml.safe_load(path.read_text())
    study["sets"] = {**SMALL_SETS, **sets}
    path.write_text(yaml.safe_dump(study, sort_keys=False))


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    project = make_project(tmp_path_factory.mktemp("arch_sets"))
    _study(project)
    dvc(project, "repro", "generalisation/dvc.yaml:arch_sets")
    return project


def test_one_arch_file_per_seed_of_each_set(project: Path):
    arches = project / "data/generalisation/arches"
    for name, spec in SMALL_SETS.items():
        seeds = range(spec["first_seed"], spec["first_seed"] + spec["count"])
        assert sorted(int(p.stem) for p in (arches / name).glob("*.json")) == list(seeds), name


def test_table_and_summary_describe_the_files(project: Path):
    with open(project / "reports/generalisation/arch_sets.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 9
    for row in rows:
        arch = load_arch(project / f"data/generalisation/arches/{row['set']}/{row['seed']}.json")
        assert float(row["lumen_area_mm2"]) == pytest.approx(arch.lumen.area, abs=0.06)
        from guidewire.config import GeometryConfig
        geometry = GeometryConfig.model_validate(arch.params)
        assert float(row["drop_lcca_diameters"]) == pytest.approx(bct_drop_lcca_diameters(geometry), abs=1e-4)
        lcca, bct = geometry.branches["lcca"], geometry.branches["bct"]
        assert (row["variant"] == "lcca_from_bct") == (lcca.parent == "bct")
        if row["variant"] == "common_origin":
            assert 0 < bct.arch_angle_deg - lcca.arch_angle_deg < 10
    summary = json.loads((project / "reports/generalisation/arch_sets.json").read_text())
    assert {name: s["arches"] for name, s in summary.items()} == {"training": 4, "selection": 2, "test": 3}
    assert summary["test"]["seeds"] == [90, 92]
    assert sum(summary["training"]["by_type"].values()) == 4
    assert (project / "reports/figures/test_arches.png").read_bytes()[:4] == b"\x89PNG"


def test_same_params_same_bytes(project: Path):
    table = (project / "reports/generalisation/arch_sets.csv").read_bytes()
    arch = (project / "data/generalisation/arches/test/91.json").read_bytes()
    dvc(project, "repro", "--force", "generalisation/dvc.yaml:arch_sets")
    assert (project / "reports/generalisation/arch_sets.csv").read_bytes() == table
    assert (project / "data/generalisation/arches/test/91.json").read_bytes() == arch


def test_overlapping_sets_stop_the_stage_with_one_error(tmp_path: Path):
    project = make_project(tmp_path)
    _study(project, test={"first_seed": 1, "count": 3})
    # The stage alone: `dvc repro generalisation/dvc.yaml` orders independent stages by hash, and may train the
    # main controllers (default params, tens of minutes) before it reaches this one.
    result = dvc(project, "repro", "generalisation/dvc.yaml:arch_sets", check=False)
    assert result.returncode != 0
    assert "generalisation/params.yaml: sets: Value error, training seeds [0, 4) overlap test seeds [1, 4)" in \
        result.stderr + result.stdout
    assert not (project / "data/generalisation/arches").exists()
    assert not (project / "reports/generalisation/arch_sets.csv").exists()
