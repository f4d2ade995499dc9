"""The evaluate stages on tiny params: MCAP logs of every step, rerun recordings, shared seeds."""

from __future__ import annotations

import csv
import hashlib
import json
import re
import shutil
import sys
from pathlib import Path

import polars as pl
import pytest
import yaml

from helpers import TINY, dvc, run
from guidewire.criteria import CRITERIA
from guidewire.recording import read_rollout, read_rrd_summary

CONTROLLERS = ("baseline", "quality", "heuristic")


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def rollouts(tiny_pipeline: Path) -> dict:
    return {c: read_rollout(tiny_pipeline / f"data/rollouts/{c}.mcap") for c in CONTROLLERS}


def test_every_step_of_every_episode_is_logged(rollouts):
    for name, rollout in rollouts.items():
        episodes, steps = rollout.episodes, rollout.steps
        assert len(episodes) == TINY["evaluate"]["episodes"], name
        # T control steps plus the reset row per episode.
        per_episode = steps.group_by("episode").len().sort("episode")
        assert per_episode["len"].to_list() == (episodes.sort("episode")["steps"] + 1).to_list()
        # A force is logged for every control step but one with a simulation error (null: none measured).
        later = steps.filter(pl.col("step") > 0)
        assert later["contact_force_uN"].is_null().to_list() == later["sim_error"].to_list()
        assert rollout.metadata["controller"] == name


def test_same_seeds_and_targets_for_every_controller_disjoint_from_selection(rollouts, params):
    seeds = {name: r.episodes.sort("episode")["seed"].to_list() for name, r in rollouts.items()}
    first = seeds["baseline"]
    assert all(s == first for s in seeds.values())
    assert first == [params.seed + params.evaluate.seed_offset + i for i in range(TINY["evaluate"]["episodes"])]
    selection = range(params.seed + params.train.eval_seed_offset,
                      params.seed + params.train.eval_seed_offset + TINY["train"]["eval_episodes"])
    assert not set(first) & set(selection)
    targets = {n: r.episodes.sort("episode").select("target_x_mm", "target_y_mm") for n, r in rollouts.items()}
    for frame in targets.values():
        assert frame.equals(targets["baseline"])


def test_log_names_the_model_it_came_from(rollouts, tiny_pipeline):
    for name in ("baseline", "quality"):
        assert rollouts[name].metadata["model_sha256"] == _sha(tiny_pipeline / f"data/models/{name}/best.zip")
    assert rollouts["heuristic"].metadata["model_sha256"] == ""


def test_rerun_recordings_hold_the_first_episodes(tiny_pipeline, rollouts):
    for name in CONTROLLERS:
        summary = read_rrd_summary(tiny_pipeline / f"data/rollouts/{name}.rrd")
        assert summary["blueprints"] == 1
        assert {"step", "episode", "sim_time"} <= set(summary["timelines"])
        recorded = TINY["evaluate"]["rerun_episodes"]
        steps = rollouts[name].episodes.sort("episode")["steps"].to_list()[:recorded]
        assert summary["entities"]["/rollout/tip"]["temporal"] == sum(t + 1 for t in steps)
        assert summary["entities"]["/arch/walls"]["static"] >= 1


def test_evaluation_is_byte_identical_when_rerun(tiny_pipeline):
    path = tiny_pipeline / "data/rollouts/baseline.mcap"
    before = _sha(path)
    dvc(tiny_pipeline, "repro", "--force", "--single-item", "evaluate@baseline")
    assert _sha(path) == before


def test_episodes_do_not_depend_on_the_number_of_worker_processes(tiny_pipeline, rollouts, tmp_path):
    params = yaml.safe_load((tiny_pipeline / "params.yaml").read_text())
    assert params["evaluate"]["workers"] == 2
    params["evaluate"]["workers"] = 1
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    run(tiny_pipeline, sys.executable, "pipeline/evaluate.py", "--controller", "quality",
        "--params", str(tmp_path / "params.yaml"), "--arch", "data/geometry/arch.json",
        "--model", "data/models/quality/best.zip", "--mcap", str(tmp_path / "q.mcap"), "--rrd", str(tmp_path / "q.rrd"))
    single = read_rollout(tmp_path / "q.mcap")
    assert single.steps.equals(rollouts["quality"].steps)
    assert single.episodes.equals(rollouts["quality"].episodes)


def test_comparison_recording_has_every_controller_on_one_target(tiny_pipeline):
    summary = read_rrd_summary(tiny_pipeline / "data/rollouts/comparison.rrd")
    assert {"/controllers/baseline/tip", "/controllers/quality/tip", "/target"} <= set(summary["entities"])
    assert summary["blueprints"] == 1


def test_criteria_and_figures_from_the_logs(tiny_pipeline):
    criteria = json.loads((tiny_pipeline / "reports/criteria.json").read_text())
    assert set(criteria) == set(CONTROLLERS)
    for name, values in criteria.items():
        assert values["episodes"] == TINY["evaluate"]["episodes"]
        assert 0.0 <= values["success_rate"] <= 1.0
        assert values["navigation_time_s"] > 0
    for figure in ("learning_curves.png", "trajectories.png", "arch.png"):
        assert (tiny_pipeline / "reports/figures" / figure).read_bytes()[:4] == b"\x89PNG"


def _table_rows(text: str) -> tuple[list[str], dict[str, list[str]]]:
    """Header and rows (by metric label) of the first Markdown table in ``text`` (Table 1)."""
    lines = [line for line in text.split("\n\n")[1].splitlines() if line.startswith("|")]
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in lines]
    return cells[0], {row[0]: row[1:] for row in cells[2:]}


def test_table_shows_the_numbers_of_criteria_json(tiny_pipeline):
    """Every number of Table 1 (Markdown and CSV) is the value of reports/criteria.json it stands for."""
    criteria = json.loads((tiny_pipeline / "reports/criteria.json").read_text())
    header, rows = _table_rows((tiny_pipeline / "reports/table1.md").read_text())
    columns = {name: header.index(name) - 1 for name in CONTROLLERS}
    checked = 0
    for name, column in columns.items():
        values = criteria[name]
        assert rows["Episodes"][column] == str(values["episodes"])
        assert rows["Simulation errors (steps / episodes)"][column] == \
            f"{values['sim_error_steps']} / {values['sim_error_episodes']}"
        for criterion in CRITERIA:
            cell, mean, ci = rows[criterion.label][column], values[criterion.key], values.get(f"{criterion.key}_ci95")
            if mean is None:
                assert cell == "–", (name, criterion.key)
                continue
            numbers = [float(x) for x in re.findall(r"-?\d+\.\d+", cell)]
            if criterion.key == "success_rate":
                assert numbers == pytest.approx([100 * mean, 100 * ci[0], 100 * ci[1]], abs=0.05), cell
            elif ci is None:
                assert numbers == pytest.approx([mean], abs=0.005), (name, criterion.key, cell)
            else:
                assert numbers == pytest.approx([mean, (ci[1] - ci[0]) / 2], abs=0.005), (name, criterion.key, cell)
            checked += 1
    assert checked >= 3 * 10
    with open(tiny_pipeline / "reports/table1.csv") as f:
        by_metric = {row["metric"]: row for row in csv.DictReader(f)}
    for name in CONTROLLERS:
        for criterion in CRITERIA:
            mean = criteria[name][criterion.key]
            cell = by_metric[criterion.key][name]
            assert (cell == "") if mean is None else (float(cell) == pytest.approx(mean, abs=1e-6)), criterion.key
        assert int(by_metric["sim_error_steps"][name]) == criteria[name]["sim_error_steps"]


def test_params_change_shows_in_metrics_diff(tiny_pipeline, tmp_path):
    project = tmp_path / "copy"
    shutil.copytree(tiny_pipeline, project, symlinks=True)
    run(project, "git", "add", "-A")
    run(project, "git", "commit", "-q", "-m", "tiny results")
    params = yaml.safe_load((project / "params.yaml").read_text())
    params["evaluate"]["episodes"] = 3
    (project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    repro = dvc(project, "repro").stdout
    assert "Running stage 'evaluate@baseline'" in repro
    assert "Running stage 'train@" not in repro  # only the evaluation and what follows re-ran
    diff = dvc(project, "metrics", "diff").stdout
    assert "reports/criteria.json" in diff and "episodes" in diff
