"""The reachability search (guidewire.family.reach): its phases in order with their step accounting, and the
archive phase (Go-Explore) returning to its cells by replay, deterministic for a seed, with proofs that
replay in a fresh env."""

from __future__ import annotations

import numpy as np
import pytest

from guidewire.config import Params
from guidewire.env import AorticArchEnv
from guidewire.family import ArchSets, FamilyConfig
from guidewire.family.reach import ARCHIVE_BUDGET_PER_ATTEMPT, EXPLORE_STEPS, METHODS, ArchiveSearch, distal_target, \
    reach_branch, reached_by_target, verify
from guidewire.family.sets import FamilySets
from guidewire.geometry import Arch

SETS = ArchSets.model_validate({"training": {"first_seed": 0, "count": 2}, "selection": {"first_seed": 50, "count": 1},
                                "test": {"first_seed": 90, "count": 1}})


@pytest.fixture(scope="module")
def arch(params: Params) -> Arch:
    return FamilySets(params.geometry, FamilyConfig(), SETS).draw(0).arch


def _env(params: Params, arch: Arch) -> AorticArchEnv:
    return AorticArchEnv(params=params, controller=next(iter(params.controllers)), arch=arch)


def _with_episode_steps(params: Params, steps: int) -> Params:
    env = {**params.env.model_dump(), "max_episode_steps": steps}
    return Params.model_validate({**params.model_dump(), "env": env})


def _search(params: Params, arch: Arch, region_index: int, seed: int) -> ArchiveSearch:
    env = _env(params, arch)
    return ArchiveSearch(env, distal_target(arch, arch.target_regions[region_index]), np.random.default_rng(seed))


def test_archive_cells_are_returned_to_by_replay(params: Params, arch: Arch):
    search = _search(params, arch, 0, seed=3)
    search.run(budget_steps=600)
    max_steps = params.env.max_episode_steps
    assert len(search.archive) > 20  # 600 steps visit many cells
    assert search.steps >= 600 and search.steps < 600 + EXPLORE_STEPS + max_steps  # a round may finish past it
    rng = np.random.default_rng(0)
    keys = list(search.archive)
    for index in rng.choice(len(keys), size=6, replace=False):
        key, cell = keys[index], search.archive[keys[index]]
        assert len(cell.actions) < max_steps
        env = search.env
        _, info = env.reset(seed=0, options={"target_mm": search.target_mm})
        for action in cell.actions:
            _, _, _, _, info = env.step(action)
        assert search._cell(info) == key  # the way back: the same actions from the reset, the same cell
        assert info["pathlength_mm"] == pytest.approx(cell.pathlength_mm, abs=1e-9)


def test_archive_search_is_deterministic_and_its_proof_replays(params: Params, arch: Arch):
    proofs = [_search(params, arch, 0, seed=5).run(budget_steps=6000) for _ in range(2)]
    assert proofs[0] is not None, "the archive phase does not reach the first branch of training arch 0"
    assert len(proofs[0]) <= params.env.max_episode_steps
    np.testing.assert_array_equal(np.array(proofs[0]), np.array(proofs[1]))
    target = distal_target(arch, arch.target_regions[0])
    proof = {"reached": True, "target_mm": target.tolist(), "actions": [a.tolist() for a in proofs[0]]}
    assert verify(params, arch, proof)
    assert not verify(params, arch, {**proof, "actions": proof["actions"][:-3]})  # the last steps matter


def test_reach_branch_reports_its_phase_and_steps(params: Params, arch: Arch):
    env = _env(params, arch)
    region = arch.target_regions[0]
    first = reach_branch(env, region, np.random.default_rng(0), 0, max_attempts=3)
    assert first.reached and first.method in METHODS
    assert first.steps == len(first.actions) <= first.search_steps
    if first.method == "heuristic":
        assert first.attempts == 1 and first.search_steps == first.steps
    # with 4-step episodes no branch is reachable: every phase runs out, the archive on its own budget
    short = _with_episode_steps(params, 4)
    result = reach_branch(_env(short, arch), region, np.random.default_rng(0), 0, max_attempts=2)
    assert not result.reached and result.method is None and result.actions == [] and result.covered_fraction == 0.0
    assert result.attempts == 2
    archive_budget = round(ARCHIVE_BUDGET_PER_ATTEMPT * 2 * 4)
    assert 2 * 4 + archive_budget <= result.search_steps < 2 * 4 + archive_budget + 4


def test_reached_by_target_counts_the_lcca_apart_by_variant():
    rows = [{"vessel": "lcca", "variant": "ordinary", "verified": True},
            {"vessel": "lcca", "variant": "lcca_from_bct", "verified": False},
            {"vessel": "lcca", "variant": "lcca_from_bct", "verified": True},
            {"vessel": "bct", "variant": "lcca_from_bct", "verified": True}]
    counts = reached_by_target(rows)
    assert counts["lcca"] == [1, 1] and counts["bct"] == [1, 1]
    assert sum(total for _, total in counts.values()) == 4
    assert sorted(counts.values()) == [[1, 1], [1, 1], [1, 2]]
