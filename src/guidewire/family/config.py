"""The generalisation study's own params file (``generalisation/params.yaml``): the family's ranges, the
three seed sets, the tracking observation, the generalist controllers' training and the test evaluation.
``params.yaml`` keeps the fixed arch, the simulation, the reward weights and the SAC settings; the family
starts from its geometry and the generalists share everything of SAC but their budget."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from guidewire.family.anatomy import FamilyConfig
from guidewire.family.env import ObservationConfig
from guidewire.family.sets import ArchSets
from guidewire.params_file import load_model


class ForceCurriculum(BaseModel):
    """``generalists.force_curriculum``: a stronger force penalty from one step of training on. A penalty that
    is strong from the start teaches a policy to keep off the walls before it reaches the far branches; from
    a step on it lowers the contact forces at a small cost of success (README: A force curriculum)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    from_step: int = Field(ge=1)
    """Environment step of the switch [steps]: every transition after this step's selection evaluation and
    checkpoint takes the new weight; the replay buffer keeps the rewards its transitions were stored with."""
    force_scale: float = Field(ge=0.0)
    """From then on each generalist's force weight is its ``params.yaml`` reward's ``force_per_uN`` times
    this (a reward without a force term keeps none)."""


class GeneralistsConfig(BaseModel):
    """``generalists``: controllers trained on the training arches, their checkpoint chosen on the selection arches."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    controllers: dict[str, str] = Field(min_length=1)
    """Generalist name -> the ``params.yaml`` controller whose reward weights it trains on."""
    train_seed: int = Field(ge=0)
    """The training seed (one of ``params.yaml``'s ``train.seeds``)."""
    total_steps: int = Field(ge=1)
    """Environment steps per generalist."""
    eval_freq: int = Field(ge=1)
    """Environment steps between checkpoint-selection evaluations."""
    eval_episodes: int = Field(ge=1)
    """Episodes per selection evaluation; episode i runs on selection arch i mod (number of arches)."""
    force_curriculum: ForceCurriculum | None = None
    """The force weight's switch (None: the reward of ``params.yaml`` throughout)."""

    @model_validator(mode="after")
    def _switch_at_an_evaluation(self) -> GeneralistsConfig:
        curriculum = self.force_curriculum
        if curriculum is not None and (curriculum.from_step % self.eval_freq or curriculum.from_step >= self.total_steps):
            raise ValueError(f"force_curriculum.from_step: {curriculum.from_step} must be a multiple of eval_freq "
                             f"({self.eval_freq}) below total_steps ({self.total_steps})")
        return self


class TestConfig(BaseModel):
    """``test``: the final evaluation on the test arches."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    episodes_per_arch: int = Field(ge=1)
    """Episodes on every test arch (targets drawn by the episode seed)."""
    seed_offset: int = Field(ge=0)
    """Episode j of test arch a uses seed ``seed + seed_offset + 1000 a_index + j``; the same for every controller."""
    rerun_arches: int = Field(ge=0)
    """The first this many test arches also go to a rerun recording (every episode to MCAP)."""
    fixed_arch_seed: int = Field(ge=0)
    """The training seed of the fixed-arch controllers (``data/models/<controller>-seed<s>``) evaluated beside."""


class ReachabilityConfig(BaseModel):
    """``reachability``: the search that proves the arches' targets reachable (:mod:`guidewire.family.reach`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    sets: list[Literal["training", "selection", "test"]] = Field(min_length=1)
    """The sets whose every arch is searched."""
    max_attempts: int = Field(ge=1)
    """Attempts per branch: the plain heuristic first, then with random detours."""


class StudyConfig(BaseModel):
    """All of ``generalisation/params.yaml``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    family: FamilyConfig
    sets: ArchSets
    observation: ObservationConfig
    generalists: GeneralistsConfig
    test: TestConfig
    reachability: ReachabilityConfig


def load_study(path: str | Path) -> StudyConfig:
    """Read and validate the study's params; ConfigError naming the file and every bad key."""
    return load_model(path, StudyConfig)
