"""Shared fixtures: the project's own params and the arches built from them."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from guidewire.config import Params, load_params
from guidewire.geometry import Arch, build_arch
from helpers import ROOT, TINY, dvc, make_project

VARIANT_SEEDS = (0, 1, 2, 3, 4)

# Ray runs its tasks at nice 15 by default: beside a second test worker they would get a sliver of a core.
os.environ.setdefault("RAY_worker_niceness", "0")


# Tests that read the tiny pipeline, in two groups: each group's worker builds the pipeline once.
TINY_STUDY_MODULES = ("test_generalisation_pipeline", "test_sweep")


def _xdist_group(item: pytest.Item) -> str:
    if "tiny_pipeline" in item.fixturenames:
        return "tiny_pipeline:studies" if item.path.stem in TINY_STUDY_MODULES else "tiny_pipeline:main"
    return str(item.path)  # a module's fixtures are built once


# Where each tiny-pipeline group starts; the other tests follow (rank 2 and 3).
TINY_GROUP_RANKS = {"tiny_pipeline:studies": 0, "tiny_pipeline:main": 1}


def _start_rank(item: pytest.Item) -> int:
    """The longest groups first, so that no long one is left for the end: the two tiny-pipeline groups, then
    the pipeline tests at the top of tests/ (DVC stages), then the parts' own tests."""
    return TINY_GROUP_RANKS.get(_xdist_group(item), 2 if item.path.parent.name == "tests" else 3)


@pytest.hookimpl(tryfirst=True)  # before pytest-xdist reads the groups
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Groups and order for pytest-xdist's ``--dist loadgroup --no-loadscope-reorder`` (``make test``)."""
    for item in items:
        item.add_marker(pytest.mark.xdist_group(_xdist_group(item)))
    items.sort(key=_start_rank)


@pytest.fixture(scope="session")
def params() -> Params:
    return load_params(ROOT / "params.yaml")


@pytest.fixture(scope="session")
def arch(params: Params) -> Arch:
    return build_arch(params.geometry)


@pytest.fixture(scope="session")
def arches(params: Params) -> dict[int | None, Arch]:
    """The fixed arch (key None) and a few seeded variants."""
    return {seed: build_arch(params.geometry, variation_seed=seed) for seed in (None, *VARIANT_SEEDS)}


@pytest.fixture()
def project(tmp_path: Path) -> Path:
    """The pipeline with the default params, in a throwaway repository."""
    return make_project(tmp_path)


@pytest.fixture(scope="session")
def tiny_pipeline(tmp_path_factory) -> Path:
    """The whole pipeline (``dvc repro``) run once on TINY params in a throwaway repository."""
    project = make_project(tmp_path_factory.mktemp("tiny_pipeline"), TINY)
    dvc(project, "repro")
    return project
