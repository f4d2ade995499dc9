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


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Groups for pytest-xdist's ``--dist loadgroup`` (``make test``): every test that reads the tiny pipeline
    runs on one worker, which builds it once; the others go module by module, so each module's fixtures are
    built once too."""
    for item in items:
        group = "tiny_pipeline" if "tiny_pipeline" in item.fixturenames else item.module.__name__
        item.add_marker(pytest.mark.xdist_group(group))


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
