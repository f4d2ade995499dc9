"""The generalisation study end to end through real DVC and a local Ray on tiny params: arch sets, generalist
training on the training arches, reachability proofs, every controller on every test arch (one MCAP log per
arch, the same episode seeds for all, targets only on proven branches), the study's criteria, table and figure; up to date afterwards."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest
import yaml

from guidewire.config import load_params
from guidewire.criteria import read_logs
from guidewire.family.config import load_study
from guidewire.family.evaluation import episode_seeds
from guidewire.family.training import generalist_key
from helpers import dvc

CONTROLLERS = ("generalist_baseline", "generalist_quality", "baseline", "quality", "heuristic")
TINY_STUDY = {
    "sets": {"training": {"first_seed": 0, "count": 3}, "selection": {"first_seed": 50, "count": 2},
             "test": {"first_seed": 90, "count": 3}},
    "generalists": {"controllers": {"generalist_baseline": "baseline", "generalist_quality": "quality"},
                    "train_seed": 0, "total_steps": 300, "eval_freq": 150, "eval_episodes": 2,
                    "force_curriculum": {"from_step": 150, "force_scale": 4.0}},
    "test": {"episodes_per_arch": 2, "seed_offset": 3000000, "rerun_arches": 1, "fixed_arch_seed": 0},
    "reachability": {"sets": ["test"], "max_attempts": 2},
}


@pytest.fixture(scope="module")
def study_project(tiny_pipeline: Path, tmp_path_factory) -> Path:
    project = tmp_path_factory.mktemp("generalisation") / "project"
    shutil.copytree(tiny_pipeline, project, symlinks=True)
    path = project / "generalisation/params.yaml"
    study = yaml.safe_load(path.read_text())
    study.update(TINY_STUDY)
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    dvc(project, "repro", "generalisation/dvc.yaml")
    return project


def test_generalists_trained_on_the_training_arches(study_project: Path):
    params = load_params(study_project / "params.yaml")
    study = load_study(study_project / "generalisation/params.yaml")
    arches = study_project / "data/generalisation/arches"
    files = {s: [arches / s / f"{seed}.json" for seed in study.sets.seeds(s)] for s in ("training", "selection")}
    for name in study.generalists.controllers:
        model = study_project / "data/generalisation/models" / name
        key = generalist_key(params, study, name, study_project / "data/geometry/arch.json", files["training"],
                             files["selection"])
        assert (model / "run_key.txt").read_text().strip() == key
        assert (model / "best.zip").stat().st_size > 0
        with open(study_project / f"reports/generalisation/curves/{name}.csv") as f:
            assert [int(r["step"]) for r in csv.DictReader(f)] == [150, 300]


def test_every_controller_on_every_test_arch_with_the_same_seeds(study_project: Path):
    params = load_params(study_project / "params.yaml")
    study = load_study(study_project / "generalisation/params.yaml")
    pairs = episode_seeds(params, study)
    for controller in CONTROLLERS:
        folder = study_project / "data/generalisation/rollouts" / controller
        assert sorted(p.name for p in folder.iterdir()) == ["90.mcap", "90.rrd", "91.mcap", "92.mcap"]
        for index, arch_seed in enumerate((90, 91, 92)):
            rollout = read_logs({"x": folder / f"{arch_seed}.mcap"})["x"]
            assert rollout.episodes["seed"].to_list() == [s for a, s in pairs if a == index]
            assert rollout.episodes["episode"].to_list() == [0, 1]
            assert rollout.metadata["controller"] == controller


def test_generalists_on_the_fixed_arch_pair_with_the_main_evaluation(study_project: Path):
    main = read_logs({"x": study_project / "data/rollouts/baseline-seed0.mcap"})["x"]
    for name in CONTROLLERS[:2]:
        rollout = read_logs({"x": study_project / f"data/generalisation/rollouts_fixed_arch/{name}.mcap"})["x"]
        assert rollout.episodes["seed"].to_list() == main.episodes["seed"].to_list()
        assert rollout.metadata["arch_sha256"] == main.metadata["arch_sha256"]
        block = json.loads((study_project / f"reports/generalisation/fixed_arch/{name}.json").read_text())
        assert block["controller"] == name and block["episodes"] == 4


def test_criteria_table_and_figure(study_project: Path):
    metrics = json.loads((study_project / "reports/generalisation/criteria.json").read_text())
    assert list(metrics) == list(CONTROLLERS)
    with open(study_project / "reports/generalisation/success_by_arch.csv") as f:
        rows = list(csv.DictReader(f))
    for name, block in metrics.items():
        assert block["arches"] == 3 and block["episodes"] == 6
        assert block["episodes_proven_reachable"] == 6  # test targets lie only on proven branches
        mine = [r for r in rows if r["controller"] == name]
        assert sum(int(r["successes"]) for r in mine) / 6 == pytest.approx(block["success_rate"])
        assert sum(block["success_by_arch_type"].get(r["arch_type"], 0) >= 0 for r in mine) == 3
        by_target = block["success_by_target"]  # every episode counted once, under its target's branch
        assert sum(t["episodes"] for t in by_target.values()) == 6
        assert sum(t["episodes"] * t["success_rate"] for t in by_target.values()) == pytest.approx(
            6 * block["success_rate"])
        assert sum(t["episodes_proven_reachable"] for t in by_target.values()) == block["episodes_proven_reachable"]
    table = (study_project / "reports/generalisation/table.md").read_text()
    assert "| Metric | " + " | ".join(CONTROLLERS) + " |" in table
    assert (study_project / "reports/figures/generalisation.png").read_bytes()[:4] == b"\x89PNG"
    reach = json.loads((study_project / "reports/generalisation/reachability.json").read_text())
    assert reach["test"]["arches"] == 3 and reach["test"]["branches"] == 15
    assert sum(reach["test"]["proven_by_method"].values()) == reach["test"]["branches_reached"]
    assert dvc(study_project, "status", "generalisation/dvc.yaml").stdout.strip().lower().endswith("up to date.")
