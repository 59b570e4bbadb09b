"""The height-threshold section of a benchmark report: the curves (mean over scenes per threshold),
the points where only outlier fragments are left, and the figure drawn from them."""

from __future__ import annotations

import math

from topoeval.bench.report import height_curves, height_figure, zero_component_points


def row(threshold, components, coverage, p_obstacle, success):
    return {"threshold": threshold, "components": components, "coverage": coverage, "p_obstacle": p_obstacle,
            "success": success}


RECORDS = [
    {"status": "ok", "method": "gvd3d", "condition": "gt", "case": "a",
     "height_sweep": [row(1.0, 2, 0.5, 0.25, 0.75), row(0.5, 0, 0.25, 0.0, 0.5), row(None, 3, 0.75, 0.5, 1.0)]},
    {"status": "ok", "method": "gvd3d", "condition": "gt", "case": "b",
     "height_sweep": [row(0.5, 1, 0.75, 0.5, 0.0), row(1.0, 4, 1.0, 0.75, 0.25), row(None, 1, 0.25, 0.0, 0.0)]},
    {"status": "ok", "method": "gvd3d", "condition": "odom", "case": "c",
     "height_sweep": [row(0.5, 0, 0.0, 1.0, 0.0)]},
    # a failed case and one without a sweep (a 2D graph) add nothing
    {"status": "failed", "method": "gvd3d", "condition": "gt", "case": "d",
     "height_sweep": [row(0.5, 0, 9.0, 9.0, 9.0)]},
    {"status": "ok", "method": "skeleton", "condition": "gt", "case": "e", "height_sweep": []},
    {"status": "ok", "method": "waypoint", "condition": "gt", "case": "f"},
]


def test_curves_are_means_over_scenes_sorted_by_threshold_with_none_last():
    curves = height_curves(RECORDS)
    assert set(curves) == {("gvd3d", "gt"), ("gvd3d", "odom")}
    inf = math.inf
    assert curves[("gvd3d", "gt")] == {
        # scene a and b: (0 + 1) / 2 at 0.5, (2 + 4) / 2 at 1.0, (3 + 1) / 2 without a threshold
        "components": [(0.5, 0.5), (1.0, 3.0), (inf, 2.0)],
        "coverage": [(0.5, 0.5), (1.0, 0.75), (inf, 0.5)],
        "p_obstacle": [(0.5, 0.25), (1.0, 0.5), (inf, 0.25)],
        "success": [(0.5, 0.25), (1.0, 0.5), (inf, 0.5)],
    }
    assert curves[("gvd3d", "odom")] == {"components": [(0.5, 0.0)], "coverage": [(0.5, 0.0)],
                                         "p_obstacle": [(0.5, 1.0)], "success": [(0.5, 0.0)]}
    assert all(type(v) is float for ms in curves.values() for pts in ms.values() for _, v in pts)


def test_zero_components_mark_the_threshold_of_every_scene_left_with_fragments_only():
    assert zero_component_points(RECORDS) == {("gvd3d", "gt", 0.5), ("gvd3d", "odom", 0.5)}
    none_row = [{"status": "ok", "method": "m", "condition": "c", "height_sweep": [row(None, 0, 0, 0, 0)]}]
    assert zero_component_points(none_row) == {("m", "c", math.inf)}
    assert zero_component_points(RECORDS[4:]) == set()


def test_figure_is_a_png_and_absent_without_curves():
    assert height_figure({}) is None
    assert height_figure(height_curves(RECORDS[4:])) is None
    curves = height_curves(RECORDS)
    for zeros in (None, zero_component_points(RECORDS)):
        png = height_figure(curves, zeros)
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
    # a '$' in a method name is drawn as it is, not parsed as a formula
    odd = {("$x", "gt"): curves[("gvd3d", "gt")]}
    assert height_figure(odd)[:8] == b"\x89PNG\r\n\x1a\n"
