"""The env on a set of arches: the arch drawn per reset from the env's RNG (deterministic for a seed), the
tracking observation's documented contract, the test env that pairs seeds with arches and shows the
fixed-arch controllers exactly what the single-arch env shows, test targets only on proven branches, a test
arch kept out of training, and the reachability proofs that replay."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from guidewire.config import ConfigError, Params
from guidewire.env import AorticArchEnv
from guidewire.family import ArchSets, FamilyConfig
from guidewire.family.config import load_study
from guidewire.family.env import ArchSetEnv, ObservationConfig, Route, arches_outside_box, points_along
from guidewire.family.evaluation import HeldOutArchEnv, episode_seeds, load_test_arches, proven_target_arch
from guidewire.family.proofs import proven_branches
from guidewire.family.reach import reach_arch, verify
from guidewire.family.sets import FamilySets
from guidewire.family.training import check_no_test_arch
from helpers import ROOT

OBS = ObservationConfig(tracking_points=5, tracking_spacing_mm=10.0, box_low_mm=(-150.0, -15.0),
                        box_high_mm=(60.0, 245.0))
SETS = ArchSets.model_validate({"training": {"first_seed": 0, "count": 5}, "selection": {"first_seed": 50, "count": 2},
                                "test": {"first_seed": 90, "count": 3}})


@pytest.fixture(scope="module")
def family(params: Params) -> FamilySets:
    return FamilySets(params.geometry, FamilyConfig(), SETS)


@pytest.fixture(scope="module")
def training(family: FamilySets) -> list:
    return [d.arch for d in family.arches("training")]


def _mm(env: ArchSetEnv, values: np.ndarray) -> np.ndarray:
    """Observation values back to positions [mm]."""
    low = env.arch.insertion_point + np.array(env.tracking.box_low_mm)
    high = env.arch.insertion_point + np.array(env.tracking.box_high_mm)
    return low + (np.asarray(values, dtype=float) + 1.0) / 2.0 * (high - low)


def test_points_along_walks_back_from_the_last_point():
    line = np.array([[0.0, 0.0], [0.0, 10.0], [0.0, 25.0]])  # base -> tip, 25 mm long
    points = points_along(line, 10.0, 4)
    np.testing.assert_allclose(points, [[0, 25], [0, 15], [0, 5], [0, 0]])  # the last clamps to the base


def test_reset_draws_the_arch_from_the_seed(params: Params, training: list):
    env = ArchSetEnv(params, "quality", training, OBS)
    drawn = {}
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        drawn[seed] = (info["arch_index"], tuple(env.target), obs.copy())
    assert len({a for a, _, _ in drawn.values()}) >= 3  # 20 draws from 5 arches visit several
    other = ArchSetEnv(params, "quality", training, OBS)
    for seed in (7, 3, 7, 19):  # any order, another instance: the same arch, target and observation
        obs, info = other.reset(seed=seed)
        assert info["arch_index"] == drawn[seed][0]
        assert tuple(other.target) == drawn[seed][1]
        np.testing.assert_array_equal(obs, drawn[seed][2])
        assert other.arch is training[info["arch_index"]]


def test_cycled_arches_follow_the_seed(params: Params, training: list):
    env = ArchSetEnv(params, "baseline", training, OBS, cycle_arches=True)
    assert [env.reset(seed=s)[1]["arch_index"] for s in range(12)] == [s % 5 for s in range(12)]


def test_tracking_observation_contract(params: Params, training: list):
    env = ArchSetEnv(params, "quality", training, OBS)
    obs, _ = env.reset(seed=4)
    assert obs.shape == env.observation_space.shape == (16,)
    action = np.array([0.8, -0.4], dtype=np.float32)
    tip_before = env.sim.tip_position.copy()
    for _ in range(8):
        obs, _, _, _, info = env.step(action)

    tracked = _mm(env, obs[:10].reshape(5, 2))
    np.testing.assert_allclose(tracked[0], info["tip_mm"], atol=1e-3)
    gaps = np.linalg.norm(np.diff(tracked, axis=0), axis=1)
    assert np.all(gaps <= OBS.tracking_spacing_mm + 1e-3) and np.all(gaps > 5.0)  # chords of 10 mm arcs
    assert np.linalg.norm(_mm(env, obs[10:12]) - info["tip_mm"]) > 0.1  # the tip one step ago, not now
    np.testing.assert_allclose(obs[12:14], action)
    np.testing.assert_allclose(_mm(env, obs[14:16]), env.target, atol=1e-3)
    assert np.linalg.norm(info["tip_mm"] - tip_before) > 5.0
    assert np.all(np.abs(obs) <= 1.0)


ROUTE_OBS = OBS.model_copy(update={"route_ahead_mm": (10.0, 20.0, 40.0)})
AHEAD_MM = np.array(ROUTE_OBS.route_ahead_mm)


def _assert_route_points(env: ArchSetEnv, obs: np.ndarray, info: dict) -> np.ndarray:
    """The observation's route points are the route's points ahead of the tip by ``AHEAD_MM``; returns them."""
    graph, start = env.arch.centerlines, env.arch.insertion_point
    points = _mm(env, obs[16:].reshape(-1, 2))
    targets = np.tile(env.target, (len(points), 1))
    # each is the route's point ahead by d along the path (the samples are 0.25 mm apart) ...
    np.testing.assert_allclose(graph.path_length(points, targets),
                               np.maximum(info["pathlength_mm"] - AHEAD_MM, 0.0), atol=0.3)
    # ... and on the route: passing through it does not lengthen the way from the insertion point
    via = graph.path_length(np.tile(start, (len(points), 1)), points) + graph.path_length(points, targets)
    assert np.all(via < graph.path_length(start, env.target) + 0.6)
    return points


def test_route_points_lie_ahead_of_the_tip_along_the_route(params: Params, training: list):
    env = ArchSetEnv(params, "baseline", training, ROUTE_OBS)
    action = np.array([1.0, 0.3], dtype=np.float32)
    for seed in (3, 4, 3):  # a new target at every reset: a new route
        obs, info = env.reset(seed=seed)
        assert obs.shape == env.observation_space.shape == (16 + 2 * len(AHEAD_MM),)
        plain, _ = ArchSetEnv(params, "baseline", training, OBS).reset(seed=seed)
        np.testing.assert_array_equal(obs[:16], plain)  # the tracking part is unchanged
        start_pathlength = info["pathlength_mm"]
        for _ in range(40):
            points = _assert_route_points(env, obs, info)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        assert info["pathlength_mm"] < start_pathlength - 20.0  # the wire went some way up the route
        if info["pathlength_mm"] <= AHEAD_MM[-1]:
            np.testing.assert_allclose(points[-1], env.target, atol=1e-3)


def test_the_test_env_plans_a_route_per_episode(params: Params, family: FamilySets):
    study = load_study(ROOT / "generalisation/params.yaml").model_copy(update={"sets": SETS, "observation": ROUTE_OBS})
    pairs = episode_seeds(params, study)
    arches = [d.arch for d in family.arches("test")]
    env = HeldOutArchEnv(params, "baseline", arches, study, {s: a for a, s in pairs}, paper_observation=False)
    for _, seed in pairs[:4]:
        obs, info = env.reset(seed=seed)
        _assert_route_points(env, obs, info)


def test_route_points_send_a_tip_off_the_route_back_to_the_junction(params: Params, training: list):
    env = ArchSetEnv(params, "baseline", training, ROUTE_OBS)
    env.reset(seed=3)
    graph, target = env.arch.centerlines, env.target
    route = Route(graph, graph.closest(graph.samples_mm), graph.closest(env.arch.insertion_point),
                  graph.closest(target))
    samples = graph.samples_mm
    detour = (graph.path_length(np.tile(env.arch.insertion_point, (len(samples), 1)), samples)
              + graph.path_length(samples, np.tile(target, (len(samples), 1))) - route.to_target_mm[-1])
    tip = samples[int(np.argmax(np.where(detour < 60.0, detour, -1.0)))]  # 20-30 mm into a vessel off the route
    assert detour.max() > 20.0
    p = graph.path_length(tip, target)
    ahead = route.ahead(p, (10.0,), target)[0]
    np.testing.assert_allclose(graph.path_length(ahead, target), p - 10.0, atol=0.3)
    assert graph.path_length(tip, ahead) + graph.path_length(ahead, target) > p + 5.0  # behind the tip: back out


def test_route_distances_must_increase():
    for bad in ((20.0, 10.0), (0.0, 10.0), (10.0, 10.0)):
        with pytest.raises(ValueError, match="route_ahead_mm"):
            OBS.model_validate({**OBS.model_dump(), "route_ahead_mm": bad})


def test_a_box_that_misses_an_arch_is_found(training: list):
    assert arches_outside_box(training, OBS) == []
    small = OBS.model_copy(update={"box_high_mm": (60.0, 150.0)})
    assert arches_outside_box(training, small) == list(range(5))


def test_test_env_pairs_seeds_with_arches_and_shows_the_paper_observation(params: Params, family: FamilySets):
    study = load_study(ROOT / "generalisation/params.yaml").model_copy(update={"sets": SETS})
    pairs = episode_seeds(params, study)
    assert len(pairs) == 3 * study.test.episodes_per_arch and len({s for _, s in pairs}) == len(pairs)
    arches = [d.arch for d in family.arches("test")]
    env = HeldOutArchEnv(params, "baseline", arches, study, {s: a for a, s in pairs}, paper_observation=True)
    for index, seed in pairs[:: study.test.episodes_per_arch]:
        obs, info = env.reset(seed=seed)
        assert info["arch_index"] == index
        single = AorticArchEnv(params=params, controller="baseline", arch=arches[index])
        expected, _ = single.reset(seed=seed)
        np.testing.assert_array_equal(obs, expected)
        step = np.array([1.0, 0.5], dtype=np.float32)
        np.testing.assert_array_equal(env.step(step)[0], single.step(step)[0])
    with pytest.raises(ValueError, match="not a test episode seed"):
        env.reset(seed=1)


def _target_branch(env: AorticArchEnv) -> str:
    graph = env.arch.centerlines
    return graph.edges[int(graph.closest(env.target).edge[0])].vessel


def test_test_targets_lie_only_on_proven_branches(params: Params, family: FamilySets):
    study = load_study(ROOT / "generalisation/params.yaml").model_copy(update={"sets": SETS})
    study = study.model_copy(update={"test": study.test.model_copy(update={"episodes_per_arch": 40})})
    pairs = episode_seeds(params, study)
    full = [d.arch for d in family.arches("test")]
    seeds = list(study.sets.seeds("test"))
    reachable = {(seeds[0], "bct"), (seeds[0], "lsa")} | {(seeds[1], r.vessel) for r in full[1].target_regions}
    cut = [proven_target_arch(full[0], seeds[0], reachable), proven_target_arch(full[1], seeds[1], reachable)]
    assert [r.vessel for r in cut[0].target_regions] == ["bct", "lsa"]
    assert cut[1].target_regions == full[1].target_regions
    env = HeldOutArchEnv(params, "baseline", cut, study, {s: a for a, s in pairs if a < 2}, paper_observation=False)
    whole = HeldOutArchEnv(params, "baseline", full[:2], study, {s: a for a, s in pairs if a < 2},
                           paper_observation=False)
    drawn = []
    for index, seed in pairs[:80]:
        env.reset(seed=seed)
        whole.reset(seed=seed)
        if index == 0:
            drawn.append(_target_branch(env))
        else:  # every branch proven: the very targets of the whole arch
            np.testing.assert_array_equal(env.target, whole.target)
    assert set(drawn) == {"bct", "lsa"}  # 40 draws on the two proven branches hit both, and only them
    with pytest.raises(ConfigError, match=f"test arch {seeds[2]}: no branch with a reachability proof"):
        proven_target_arch(full[2], seeds[2], reachable)


def test_proven_branches_read_from_the_reachability_table(tmp_path: Path):
    table = tmp_path / "reachability.csv"
    table.write_text("set,arch_seed,vessel,reached,verified\ntest,90,bct,true,true\ntest,90,rsa,true,false\n"
                     "test,91,lsa,false,false\ntest,91,lcca,true,true\n")
    assert proven_branches(table) == {(90, "bct"), (91, "lcca")}
    with pytest.raises(ConfigError, match="reachability table not found"):
        proven_branches(tmp_path / "missing.csv")
    (tmp_path / "other.csv").write_text("arch_seed,vessel\n90,bct\n")
    with pytest.raises(ConfigError, match="no column 'verified'"):
        proven_branches(tmp_path / "other.csv")
    with pytest.raises(ConfigError, match="reachability table not found"):
        load_test_arches([tmp_path / "90.json"], tmp_path / "missing.csv")


def test_a_test_arch_never_reaches_training():
    study = load_study(ROOT / "generalisation/params.yaml")
    check_no_test_arch([Path("data/generalisation/arches/training/0.json")], study)
    for leaked in ("data/generalisation/arches/test/200000.json", "elsewhere/200005.json"):
        with pytest.raises(ConfigError, match="test arch may not reach training"):
            check_no_test_arch([Path("data/generalisation/arches/training/0.json"), Path(leaked)], study)


def test_reachability_proofs_replay(params: Params, family: FamilySets):
    arch = family.draw(0).arch
    results = reach_arch(params, arch, seed=0, max_attempts=3)
    assert [r["vessel"] for r in results] == [region.vessel for region in arch.target_regions]
    reached = [r for r in results if r["reached"]]
    assert reached, "the heuristic reaches no branch of training arch 0"
    for result in reached:
        assert verify(params, arch, result)
        assert 0.0 < result["covered_fraction"] <= 1.0
        assert len(result["actions"]) == result["steps"]
    forged = {**reached[0], "actions": [[0.0, 0.0]] * len(reached[0]["actions"])}
    assert not verify(params, arch, forged)
