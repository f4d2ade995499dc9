"""The generalists' force curriculum (``generalists.force_curriculum``): every training transition up to the
switch carries the reward of ``params.yaml``, every one after it the scaled force weight, in a run from the
start and in one resumed from the checkpoint at the switch; a switch off the evaluation grid is refused."""

from __future__ import annotations

import shutil
from pathlib import Path

import gymnasium as gym
import pytest
import yaml

from guidewire.config import ConfigError
from guidewire.family import FamilyConfig
from guidewire.family.config import StudyConfig, load_study
from guidewire.family.sets import FamilySets
from guidewire.family.training import GeneralistRun, generalist_params
from helpers import ROOT, small_params

SWITCH_STEP, TOTAL_STEPS, SCALE = 200, 400, 4.0


class ForceRecorder(gym.Wrapper):
    """Keeps (force term of the reward, contact force [µN]) of every training step, in order."""

    def __init__(self, env: gym.Env, steps: list[tuple[float, float]]) -> None:
        super().__init__(env)
        self.steps = steps

    def step(self, action):
        out = self.env.step(action)
        self.steps.append((out[4]["reward_force"], out[4]["contact_force_uN"]))
        return out


class RecordedRun(GeneralistRun):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.steps: list[tuple[float, float]] = []

    def env(self, arches, *, cycle=False):
        env = super().env(arches, cycle=cycle)
        return ForceRecorder(env, self.steps) if arches is self.training else env


def _study(curriculum: dict | None) -> StudyConfig:
    raw = yaml.safe_load((ROOT / "generalisation/params.yaml").read_text())
    raw["sets"] = {"training": {"first_seed": 0, "count": 2}, "selection": {"first_seed": 50, "count": 1},
                   "test": {"first_seed": 90, "count": 1}}
    raw["generalists"].update({"total_steps": TOTAL_STEPS, "eval_freq": 100, "eval_episodes": 1,
                               "force_curriculum": curriculum})
    return StudyConfig.model_validate(raw)


@pytest.fixture(scope="module")
def arches() -> dict[str, list]:
    params, study = small_params(), _study(None)
    family = FamilySets(params.geometry, FamilyConfig(), study.sets)
    return {s: [d.arch for d in family.arches(s)] for s in ("training", "selection")}


def _run(workdir: Path, arches: dict[str, list], curriculum: dict | None) -> RecordedRun:
    study = _study(curriculum)
    params = generalist_params(small_params(sac={"learning_starts": 50}), study)
    return RecordedRun(params, "quality", study, arches["training"], arches["selection"], workdir, "test")


def test_the_force_weight_switches_after_the_curriculum_step(tmp_path: Path, arches: dict[str, list]):
    run = _run(tmp_path / "run", arches, {"from_step": SWITCH_STEP, "force_scale": SCALE})
    paper_weight = run.params.controller("quality").force_per_uN
    assert paper_weight < 0
    assert run.curriculum == (SWITCH_STEP, pytest.approx(SCALE * paper_weight))
    run.train()
    assert len(run.steps) == TOTAL_STEPS
    before, after = run.steps[:SWITCH_STEP], run.steps[SWITCH_STEP:]
    assert any(force > 0 for _, force in before) and any(force > 0 for _, force in after)
    for term, force in before:
        assert term == pytest.approx(paper_weight * force, rel=1e-9, abs=1e-12)
    for term, force in after:
        assert term == pytest.approx(SCALE * paper_weight * force, rel=1e-9, abs=1e-12)
    # The params a run reports keep the reward of params.yaml; the switch is the study's key.
    assert run.params.controller("quality").force_per_uN == paper_weight


def test_a_run_resumed_at_the_switch_trains_with_the_new_weight(tmp_path: Path, arches: dict[str, list]):
    curriculum = {"from_step": SWITCH_STEP, "force_scale": SCALE}
    first = _run(tmp_path / "first", arches, curriculum)
    first.params = first.params.model_copy(update={"train": first.params.train.model_copy(
        update={"total_steps": SWITCH_STEP})})
    first.train()
    resumed = _run(tmp_path / "resumed", arches, curriculum)
    shutil.copytree(first.checkpoint_dir, resumed.checkpoint_dir)
    resumed.train()
    assert len(resumed.steps) == TOTAL_STEPS - SWITCH_STEP
    paper_weight = resumed.params.controller("quality").force_per_uN
    assert any(force > 0 for _, force in resumed.steps)
    for term, force in resumed.steps:
        assert term == pytest.approx(SCALE * paper_weight * force, rel=1e-9, abs=1e-12)


def test_without_a_curriculum_the_weight_stays(tmp_path: Path, arches: dict[str, list]):
    run = _run(tmp_path / "run", arches, None)
    run.params = run.params.model_copy(update={"train": run.params.train.model_copy(update={"total_steps": 150})})
    run.train()
    paper_weight = run.params.controller("quality").force_per_uN
    assert run.curriculum is None and any(force > 0 for _, force in run.steps)
    for term, force in run.steps:
        assert term == pytest.approx(paper_weight * force, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("from_step", [150, 400, 1000])
def test_a_switch_off_the_evaluation_steps_is_refused(tmp_path: Path, from_step: int):
    raw = yaml.safe_load((ROOT / "generalisation/params.yaml").read_text())
    raw["generalists"].update({"total_steps": 400, "eval_freq": 100,
                               "force_curriculum": {"from_step": from_step, "force_scale": 4.0}})
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=r"force_curriculum\.from_step"):
        load_study(path)
