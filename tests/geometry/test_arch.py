"""The aortic arch: walls, centerlines, regions and the file format, on the fixed arch and variants."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import LinearRing, LineString, Polygon

from guidewire.config import ConfigError
from guidewire.geometry import Arch, build_arch, load_arch


def test_walls_are_simple_closed_polygons(arches):
    for seed, arch in arches.items():
        assert len(arch.walls) >= 1, seed
        for ring in arch.walls:
            assert len(ring) >= 3
            assert not np.allclose(ring[0], ring[-1]), "closure is implicit: last point != first"
            assert LinearRing(ring).is_simple, seed
        assert arch.lumen.is_valid, seed
        assert LinearRing(arch.walls[0]).is_ccw


def test_wall_segments_are_short(arches, params):
    for arch in arches.values():
        for ring in arch.walls:
            closed = np.vstack([ring, ring[:1]])
            lengths = np.linalg.norm(np.diff(closed, axis=0), axis=1)
            assert lengths.max() <= params.geometry.wall_segment_mm + 1e-6
            assert lengths.min() > 0


def test_centerlines_and_insertion_inside_lumen(arches):
    for seed, arch in arches.items():
        assert arch.contains(arch.centerlines.samples_mm).all(), seed
        assert arch.contains(arch.insertion_point).all(), seed


def test_centerline_spacing(arches, params):
    for arch in arches.values():
        for edge in arch.centerlines.edges:
            gaps = np.linalg.norm(np.diff(edge.points, axis=0), axis=1)
            assert gaps.max() <= params.geometry.spacing_mm + 1e-9
            assert gaps.max() <= 0.5


def test_topology_of_fig1(arch):
    g = arch.centerlines
    vessels = {e.vessel for e in g.edges}
    assert vessels == {"aorta", "bct", "rsa", "rcca", "lcca", "lsa"}
    # Right subclavian and right common carotid leave the brachiocephalic trunk's end.
    bct_end = g.node_index("bct_end")
    assert g.edges[g.edge_index("rsa")].start == bct_end
    assert g.edges[g.edge_index("rcca")].start == bct_end
    # Insertion at the bottom of the descending limb (+x), valve at the bottom of the ascending limb (-x).
    valve = g.node_points[g.node_index("valve")]
    assert arch.insertion_point[0] > 0 > valve[0]
    np.testing.assert_allclose(arch.insertion_direction, [0.0, 1.0], atol=1e-12)
    # Branches leave the top of the arch: their origins lie above the straight limbs.
    top_of_limbs = arch.params["aorta"]["descending_length_mm"]
    for name in ("bct", "lcca", "lsa"):
        assert g.node_points[g.node_index(f"{name}_origin")][1] > top_of_limbs


def test_sizes_plausible_for_a_phantom(arch):
    g = arch.centerlines
    aorta = [e for e in g.edges if e.vessel == "aorta"]
    assert all(12 <= e.diameter_mm <= 20 for e in aorta)
    for e in g.edges:
        if e.vessel != "aorta":
            assert 5 <= e.diameter_mm <= 9
    for region in arch.target_regions:
        if region.vessel in ("rsa", "rcca", "lcca", "lsa"):
            assert region.length_mm >= 45  # a target can lie 10-60 mm inside the branch


def test_path_length_from_insertion_is_sum_of_arc_lengths(arch):
    g = arch.centerlines
    L = {e.name: e.length_mm for e in g.edges}
    to_insertion = L["aorta[0]"] - arch.insertion_s_mm
    cases = {
        "lsa_end": to_insertion + L["lsa"],
        "lcca_end": to_insertion + L["aorta[1]"] + L["lcca"],
        "rcca_end": to_insertion + L["aorta[1]"] + L["aorta[2]"] + L["bct"] + L["rcca"],
        "valve": to_insertion + L["aorta[1]"] + L["aorta[2]"] + L["aorta[3]"],
    }
    for node, expected in cases.items():
        point = g.node_points[g.node_index(node)]
        assert g.path_length(arch.insertion_point, point) == pytest.approx(expected, rel=1e-9), node


def test_targets_lie_in_branches_outside_the_aorta(arches):
    for seed, arch in arches.items():
        rng = np.random.default_rng(0)
        targets = np.array([arch.sample_target(rng) for _ in range(500)])
        assert arch.contains(targets).all(), seed
        closest = arch.centerlines.closest(targets)
        vessels = {arch.centerlines.edges[i].vessel for i in closest.edge}
        assert "aorta" not in vessels, seed
        aorta = [e for e in arch.centerlines.edges if e.vessel == "aorta"]
        aorta_tube = LineString(np.concatenate([e.points for e in aorta])).buffer(aorta[0].diameter_mm / 2)
        assert not shapely.contains_xy(aorta_tube, targets[:, 0], targets[:, 1]).any(), seed


def test_targets_uniform_along_the_target_region(arch):
    u = (np.arange(4000) + 0.5) / 4000
    targets = arch.target_at(u)
    edge = arch.centerlines.closest(targets).edge
    for region in arch.target_regions:
        share = np.mean(edge == region.edge)
        assert share == pytest.approx(region.length_mm / arch.target_length_mm, abs=0.01)


def test_target_region_keeps_end_margin(arch, params):
    margin = params.geometry.target_end_margin_mm
    for region in arch.target_regions:
        if region.vessel in ("rsa", "rcca", "lcca", "lsa"):
            assert region.s_max_mm == pytest.approx(arch.centerlines.lengths_mm[region.edge] - margin)


def test_valve_region_covers_the_lower_ascending_aorta_only(arch, params):
    valve = Polygon(arch.valve_polygon)
    g = arch.centerlines
    last = g.edges[g.edge_index("aorta[3]")]
    assert last.end == g.node_index("valve")
    s = last.arc_length
    length = params.geometry.valve_region_length_mm
    below = last.points[s > s[-1] - length + 0.5]
    above = last.points[s < s[-1] - length - 0.5]
    assert shapely.contains_xy(valve, below[:, 0], below[:, 1]).all()
    assert not shapely.contains_xy(valve, above[:, 0], above[:, 1]).any()
    # It reaches past the walls on both sides and the valve end, so wall segments there lie inside it.
    walls_in = shapely.contains_xy(valve, arch.walls[0][:, 0], arch.walls[0][:, 1])
    assert walls_in.sum() >= 4
    assert valve.contains(Polygon(arch.lumen.intersection(valve).exterior))
    descending = g.edges[0].points
    assert not shapely.contains_xy(valve, descending[:, 0], descending[:, 1]).any()


def test_same_params_give_identical_bytes(params):
    assert build_arch(params.geometry).to_json() == build_arch(params.geometry).to_json()
    assert build_arch(params.geometry, 3).to_json() == build_arch(params.geometry, 3).to_json()


def test_round_trip_through_file(arch, tmp_path):
    path = tmp_path / "arch.json"
    path.write_text(arch.to_json())
    loaded = load_arch(path)
    assert loaded.to_json() == arch.to_json()
    np.testing.assert_array_equal(loaded.centerlines.samples_mm, arch.centerlines.samples_mm)


def test_variants_differ_and_stay_in_range(arches, params):
    v = params.geometry.variation
    areas = {seed: a.lumen.area for seed, a in arches.items()}
    assert len(set(np.round(list(areas.values()), 3))) == len(areas)
    for seed, arch in arches.items():
        if seed is None:
            assert arch.variation.width_scale == 1.0 and arch.variation.angle_jitter_deg == {}
            continue
        for factor in (arch.variation.width_scale, arch.variation.height_scale, arch.variation.diameter_scale):
            assert v.scale_min <= factor <= v.scale_max
        for jitter in arch.variation.angle_jitter_deg.values():
            assert all(abs(j) <= v.angle_jitter_deg for j in jitter)


def test_bad_files_give_one_clear_error(tmp_path, arch):
    with pytest.raises(ConfigError, match="missing.json: file not found"):
        load_arch(tmp_path / "missing.json")
    truncated = tmp_path / "truncated.json"
    truncated.write_text(arch.to_json()[:5000])
    with pytest.raises(ConfigError, match="truncated.json: not a valid arch file"):
        load_arch(truncated)
    foreign = tmp_path / "foreign.json"
    foreign.write_text('{"schema": "something/else"}')
    with pytest.raises(ConfigError, match="foreign.json: not a valid arch file"):
        load_arch(foreign)


def test_geometry_that_cannot_be_built_names_the_key(params):
    too_short = params.geometry.model_copy(update={"valve_region_length_mm": 500.0})
    with pytest.raises(ConfigError, match="geometry.valve_region_length_mm must be <="):
        build_arch(too_short)
    assert isinstance(build_arch(params.geometry), Arch)
