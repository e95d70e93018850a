"""``excluded_area``: a GeoJSON polygon in a mission that excludes the nodes inside it
and the edges across it (thesis §7.2, future work 1; maneuver.problems.itinerary.areas).

Small grids with positions where the excluded nodes and edges are known by hand, the
boundary cases of the segment test (a convex corner, a run along the boundary, a
segment in a hole), every malformed GeoJSON refused with its field, the CLI, a real
map, and two property tests against slow exact references (ray casting per point;
Liang-Barsky clipping against a box).
"""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from maneuver.errors import InputError
from maneuver.problems.itinerary.areas import (
    BOUNDARY,
    INTERIOR,
    OUTSIDE,
    classify_points,
    parse_area,
    segments_entering,
)
from maneuver.problems.itinerary.constraints import RouteConstraints
from maneuver.problems.itinerary.formats.io import (
    instance_from_dict,
    mission_from_dict,
    write_graph,
)
from maneuver.problems.itinerary.maps import example_map, read_map
from maneuver.problems.itinerary.maps.missions import mission_on_map
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.service.errors import RequestError
from maneuver.problems.itinerary.service.graphs import ServedGraph
from maneuver.problems.itinerary.service.missions import Limits, parse_mission
from maneuver.result import Result
from maneuver.stack import load_stack

MAPS = Path(__file__).resolve().parents[3].parent / "shared" / "maps"


def grid(side: int = 5, diagonal: bool = False) -> Graph:
    """``side x side`` nodes ``side * y + x`` at ``(x, y)``, unit edges to the four
    neighbours (and the ``(x, y)-(x+1, y+1)`` diagonals, weight 1.5)."""
    edges = []
    for y in range(side):
        for x in range(side):
            v = side * y + x
            if x + 1 < side:
                edges.append((v, v + 1, 1.0))
            if y + 1 < side:
                edges.append((v, v + side, 1.0))
            if diagonal and x + 1 < side and y + 1 < side:
                edges.append((v, v + side + 1, 1.5))
    positions = [(x, y) for y in range(side) for x in range(side)]
    return Graph.from_edges(range(side * side), edges, positions=positions)


def square(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]


def polygon(*rings: list[list[float]]) -> dict:
    return {"type": "Polygon", "coordinates": list(rings)}


def segments(area: dict, pairs: list[tuple[tuple[float, float], tuple[float, float]]],
             geographic: bool = False) -> list[bool]:
    points = np.array([end for pair in pairs for end in pair], dtype=float)
    count = len(pairs)
    return segments_entering(points, np.arange(count) * 2, np.arange(count) * 2 + 1,
                             parse_area(area, None, geographic)).tolist()


def edge_set(edges) -> set[frozenset]:
    return {frozenset(edge) for edge in edges}


# -- which nodes and edges -----------------------------------------------------------------

def test_nodes_inside_and_on_the_boundary_are_excluded():
    mission = instance_from_dict({"start": 0, "dest": 24, "mandatory": [],
                                  "excluded_area": polygon(square(1, 1, 3, 3))}, grid())
    expected = {5 * y + x for y in (1, 2, 3) for x in (1, 2, 3)}
    assert set(mission.constraints.excluded_nodes) == expected
    assert mission.constraints.excluded_edges == ()
    assert mission.origin == {"excluded_area": {"nodes": 9, "edges": 0}}


def test_a_segment_across_the_area_with_both_ends_outside_is_excluded():
    """A small square between four grid nodes holds no node; only the diagonal 6-12
    through it crosses it."""
    graph = grid(diagonal=True)
    area = polygon(square(1.25, 1.25, 1.75, 1.75))
    mission = instance_from_dict({"start": 0, "dest": 24, "mandatory": [],
                                  "excluded_area": area}, graph)
    assert mission.constraints.excluded_nodes == ()
    assert edge_set(mission.constraints.excluded_edges) == {frozenset((6, 12))}
    assert mission.origin["excluded_area"] == {"nodes": 0, "edges": 1}


def test_corners_runs_along_the_boundary_and_touches():
    area = polygon(square(1, 1, 3, 3))
    cases = {
        ((0, 0), (4, 4)): True,    # through two corners and the inside
        ((-1, -1), (9, 9)): True,  # the same, its middle beyond the area
        ((0, 2.5), (2.5, 0)): True,  # clips the corner (1, 1)
        ((0, 2), (2, 0)): False,   # touches the corner (1, 1) only
        ((0, 1), (4, 1)): False,   # runs along the bottom side
        ((2, 1), (2, 0)): False,   # leaves from the boundary outwards
        ((2, 1), (2, 2)): True,    # from the boundary inwards
        ((1, 1), (3, 3)): True,    # a diagonal between two corners
        ((1, 1), (3, 1)): False,   # a side, corner to corner
        ((0, 0.5), (4, 0.5)): False,  # below it
        ((2, 2), (2, 2)): True,    # a point inside
        ((5, 5), (5, 5)): False,   # a point outside
        ((0, 4), (4, 0)): True,    # through the corners (1, 3), (3, 1) and the centre
    }
    assert segments(area, list(cases)) == list(cases.values())


def test_a_hole_is_outside_and_its_boundary_inside():
    area = polygon(square(0, 0, 10, 10), square(3, 3, 7, 7))
    classes = classify_points(np.array([[5, 5], [3, 5], [1, 1], [11, 1], [10, 5]], float),
                              parse_area(area, None, False))
    assert classes.tolist() == [OUTSIDE, BOUNDARY, INTERIOR, OUTSIDE, BOUNDARY]
    cases = {((4, 4), (6, 6)): False,  # inside the hole
             ((4, 5), (6, 5)): False,
             ((2, 5), (8, 5)): True,   # across the hole, through the area on both sides
             ((3, 4), (3, 6)): False,  # along the hole's boundary
             ((-1, 5), (11, 5)): True}
    assert segments(area, list(cases)) == list(cases.values())
    graph = grid(side=11)
    mission = instance_from_dict({"start": 0, "dest": 120, "mandatory": [],
                                  "excluded_area": polygon(square(2, 2, 8, 8),
                                                           square(3, 3, 7, 7))}, graph)
    kept = {11 * y + x for y in range(4, 7) for x in range(4, 7)}
    ring = {11 * y + x for y in range(2, 9) for x in range(2, 9)} - kept
    assert set(mission.constraints.excluded_nodes) == ring


def test_multipolygon_feature_and_feature_collection_exclude_the_same():
    graph = grid()
    first, second = [square(-0.5, -0.5, 0.5, 1.5)], [square(3.5, 3.5, 4.5, 4.5)]
    multi = {"type": "MultiPolygon", "coordinates": [first, second]}
    expected = {0, 5, 24}
    shapes = [multi, {"type": "Feature", "properties": {"name": "ford"}, "geometry": multi},
              {"type": "FeatureCollection", "features": [
                  {"type": "Feature", "properties": {}, "geometry": polygon(*first)},
                  {"type": "Feature", "properties": {}, "geometry": polygon(*second)}]}]
    for shape in shapes:
        mission = instance_from_dict({"start": 2, "dest": 12, "mandatory": [],
                                      "excluded_area": shape}, graph)
        assert set(mission.constraints.excluded_nodes) == expected, shape["type"]
        assert mission.origin["excluded_area"] == {"nodes": 3, "edges": 0}


def test_explicit_lists_merge_without_duplicates_and_limits_conflict():
    graph = grid(diagonal=True)
    area = polygon(square(1.25, 1.25, 1.75, 1.75))
    mission = instance_from_dict({"start": 0, "dest": 24, "mandatory": [],
                                  "excluded_area": polygon(square(0.5, 0.5, 1.5, 1.5)),
                                  "excluded_nodes": [6, 18], "excluded_edges": [[12, 6]]},
                                 graph)
    assert sorted(mission.constraints.excluded_nodes) == [6, 18]
    both = instance_from_dict({"start": 0, "dest": 24, "mandatory": [], "excluded_area": area,
                               "excluded_edges": [[12, 6]]}, graph)
    assert len(both.constraints.excluded_edges) == 1
    at_node = polygon(square(0.75, 0.75, 1.25, 1.25))
    for shape, limited in ((area, [6, 12, 2]), (at_node, [6, 7, 1])):  # across; at node 6
        with pytest.raises(InputError) as info:
            instance_from_dict({"start": 0, "dest": 24, "mandatory": [],
                                "excluded_area": shape, "edge_max_crossings": [limited]},
                               graph)
        assert info.value.field == "edge_max_crossings"
        assert "excluded_area" in str(info.value)


@pytest.mark.parametrize("terminals", [{"start": 12}, {"dest": 12}, {"mandatory": [3, 12]}])
def test_a_terminal_in_the_area_is_refused(terminals):
    data = {"start": 0, "dest": 24, "mandatory": [], **terminals,
            "excluded_area": polygon(square(1.5, 1.5, 2.5, 2.5))}
    with pytest.raises(InputError) as info:
        instance_from_dict(data, grid(), "i.json")
    assert info.value.field == "excluded_area" and info.value.value == 12
    assert "i.json" in str(info.value)


def test_a_graph_without_positions_is_refused():
    graph = Graph.from_edges(None, [("a", "b", 1), ("b", "c", 1)])
    with pytest.raises(InputError, match="node positions") as info:
        instance_from_dict({"start": "a", "dest": "c", "mandatory": [],
                            "excluded_area": polygon(square(0, 0, 1, 1))}, graph)
    assert info.value.field == "excluded_area"


# -- malformed GeoJSON ---------------------------------------------------------------------

RING = square(1.5, 1.5, 2.5, 2.5)
BAD = [
    ([], "excluded_area", "list"),
    ({"coordinates": [RING]}, "excluded_area.type", "null"),
    ({"type": "Point", "coordinates": [1, 1]}, "excluded_area.type", "Point"),
    ({"type": "Polygon"}, "excluded_area.coordinates", "null"),
    (polygon(), "excluded_area.coordinates", []),
    (polygon(RING[:3]), "excluded_area.coordinates[0]", RING[:3]),
    (polygon([*RING[:4], [1.5, 1.6]]), "excluded_area.coordinates[0][4]", [1.5, 1.6]),
    (polygon([RING[0], RING[1], [2.5, float("nan")], *RING[3:]]),
     "excluded_area.coordinates[0][2]", None),
    (polygon([RING[0], RING[1], [float("inf"), 2.5], *RING[3:]]),
     "excluded_area.coordinates[0][2]", [float("inf"), 2.5]),
    (polygon([RING[0], RING[1], [10 ** 400, 2.5], *RING[3:]]),
     "excluded_area.coordinates[0][2]", None),
    (polygon([RING[0], RING[1], ["2.5", 2.5], *RING[3:]]),
     "excluded_area.coordinates[0][2]", ["2.5", 2.5]),
    (polygon([RING[0], [True, 1.5], *RING[2:]]), "excluded_area.coordinates[0][1]",
     [True, 1.5]),
    (polygon([RING[0], [2.5], *RING[2:]]), "excluded_area.coordinates[0][1]", [2.5]),
    (polygon(RING, [[3, 3], [4, 3], [4, 4], [3, 4]]), "excluded_area.coordinates[1][3]",
     [3, 4]),
    ({"type": "MultiPolygon", "coordinates": [[RING], [[*RING[:2], None, *RING[3:]]]]},
     "excluded_area.coordinates[1][0][2]", "null"),
    ({"type": "MultiPolygon", "coordinates": []}, "excluded_area.coordinates", []),
    ({"type": "Feature", "geometry": None}, "excluded_area.geometry", "null"),
    ({"type": "Feature", "geometry": {"type": "LineString", "coordinates": RING}},
     "excluded_area.geometry.type", "LineString"),
    ({"type": "FeatureCollection", "features": []}, "excluded_area.features", "list"),
    ({"type": "FeatureCollection", "features": [polygon(RING)]},
     "excluded_area.features[0]", "Polygon"),
    ({"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": polygon(RING)},
        {"type": "Feature", "geometry": polygon([*RING[:3], [2, "x"], RING[4]])}]},
     "excluded_area.features[1].geometry.coordinates[0][3]", [2, "x"]),
]


@pytest.mark.parametrize(("area", "field", "value"), BAD, ids=[case[1] for case in BAD])
def test_malformed_areas_are_refused_naming_the_field(area, field, value):
    with pytest.raises(InputError) as info:
        instance_from_dict({"start": 0, "dest": 24, "mandatory": [], "excluded_area": area},
                           grid(), "i.json")
    assert info.value.field == field, str(info.value)
    if value is not None:
        assert info.value.value == value
    assert "\n" not in str(info.value) and "i.json" in str(info.value)


def lonlat_mission(area: dict) -> dict:
    nodes = [{"id": i, "pos": [-122.3 + 0.001 * (i % 3), 37.8 + 0.001 * (i // 3)]}
             for i in range(9)]
    links = [{"source": i, "target": j, "weight": 1} for i in range(9) for j in (i + 1, i + 3)
             if j < 9 and (j == i + 3 or j % 3)]
    return {"graph": {"directed": False, "graph": {"geographic": True}, "nodes": nodes,
                      "links": links}, "start": 0, "dest": 8, "mandatory": [],
            "excluded_area": area}


def test_lonlat_areas_are_checked_as_degrees():
    box = square(-122.2995, 37.8005, -122.2985, 37.8015)  # around node 4
    mission = mission_from_dict(lonlat_mission(polygon(box)))
    assert mission.constraints.excluded_nodes == (4,)
    assert mission.origin == {"excluded_area": {"nodes": 1, "edges": 0}}
    out_of_range = [box[0], [-122.2985, 97.0], *box[2:]]
    with pytest.raises(InputError) as info:
        mission_from_dict(lonlat_mission(polygon(out_of_range)), "m.json")
    assert info.value.field == "excluded_area.coordinates[0][1]"
    assert info.value.value == [-122.2985, 97.0]
    wide = square(-170, 37, 170, 38)
    with pytest.raises(InputError, match="180 degrees") as info:
        mission_from_dict(lonlat_mission(polygon(wide)))
    assert info.value.field == "excluded_area.coordinates"
    planar = lonlat_mission(polygon(square(-500, 100, 500, 200)))  # fine in graph units
    del planar["graph"]["graph"]
    assert mission_from_dict(planar).constraints.excluded_nodes == ()


# -- solving -------------------------------------------------------------------------------

def test_a_walk_around_the_area_costs_what_the_explicit_lists_cost():
    """The strip holds nodes 11, 12, 13; the diagonal 8-14 ((3, 1)-(4, 2)) crosses its
    corner; the diagonal 10-16 only touches the corner (0.5, 2.5) and is kept."""
    graph = grid(diagonal=True)
    base = {"start": 10, "dest": 14, "mandatory": [2]}
    stack = load_stack("itinerary")
    free = stack.solve(instance_from_dict(base, graph))
    area = polygon(square(0.5, 1.25, 3.5, 2.5))
    mission = instance_from_dict({**base, "excluded_area": area}, graph)
    nodes = {11, 12, 13}
    assert set(mission.constraints.excluded_nodes) == nodes
    assert edge_set(mission.constraints.excluded_edges) == {frozenset((8, 14))}
    explicit = Mission.create(graph, 10, 14, [2], constraints=RouteConstraints(
        (11, 12, 13), ((14, 8),)))
    avoided = stack.solve(mission)
    listed = stack.solve(explicit)
    assert str(avoided.status) == "optimal" == str(listed.status)
    assert free.objective == pytest.approx(7.0)
    assert avoided.objective == pytest.approx(listed.objective) == pytest.approx(7.5)
    path = avoided.solution["path"]
    assert not nodes & set(path)
    assert edge_set(itertools.pairwise(path)).isdisjoint({frozenset((8, 14))})
    assert avoided.stats["excluded_area"] == {"nodes": 3, "edges": 1}


def test_the_service_resolves_the_area_in_the_request():
    served = ServedGraph("grid", grid(diagonal=True), "<grid>")
    limits = Limits(max_mandatory=10, max_time_limit=10.0, stacks=("itinerary",))
    body = {"start": 10, "dest": 14, "mandatory": [2],
            "excluded_area": polygon(square(0.5, 1.25, 3.5, 2.5))}
    job, _ = parse_mission(body, {"grid": served}, limits)
    assert set(job.constraints.excluded_nodes) == {11, 12, 13}
    assert edge_set(job.constraints.excluded_edges) == {frozenset((8, 14))}
    for bad, field in ((polygon([RING[0], [1, "x"], *RING[2:]]),
                        "excluded_area.coordinates[0][1]"),
                       (polygon(square(-1, -1, 0.5, 0.5)), "excluded_area")):  # holds start
        with pytest.raises(RequestError) as info:
            parse_mission({**body, "start": 0, "excluded_area": bad}, {"grid": served}, limits)
        assert info.value.status == 400 and info.value.field == field


def test_a_multicriteria_mission_takes_the_area():
    from maneuver.problems.multicriteria.model import mission_from_dict as multicriteria

    data = {"terrain": {"generate": {"nodes": 30, "seed": 3}},
            "weather": {"rain": 2, "fog": 1, "wind": 1}, "start": 0, "dest": 5}
    positions = multicriteria(data).terrain.graph.positions
    x, y = positions[3].tolist()
    area = polygon(square(x - 50, y - 50, x + 50, y + 50))
    inside = {k for k, (u, v) in enumerate(positions.tolist())
              if abs(u - x) <= 50 and abs(v - y) <= 50}
    instance = multicriteria({**data, "excluded_area": area})
    assert 3 in inside and set(instance.mission.constraints.excluded_nodes) == inside
    assert instance.mission.origin["excluded_area"]["nodes"] == len(inside)


# -- the command line and a real map -------------------------------------------------------

def _solve(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "maneuver.cli.main", "solve", *args],
                          capture_output=True, text=True, check=False, timeout=300)


def test_cli_reports_the_counts_and_refuses_a_bad_area_in_one_line(tmp_path):
    graph_file = tmp_path / "g.json"
    write_graph(grid(diagonal=True), graph_file)
    instance = tmp_path / "i.json"
    instance.write_text(json.dumps({"start": 10, "dest": 14, "mandatory": [2],
                                    "excluded_area": polygon(square(0.5, 1.25, 3.5, 2.5))}))
    done = _solve(str(graph_file), str(instance), "--json")
    assert done.returncode == 0, done.stderr
    result = Result.from_json(done.stdout)
    assert result.stats["excluded_area"] == {"nodes": 3, "edges": 1}
    assert result.objective == pytest.approx(7.5)
    assert not {11, 12, 13} & set(result.solution["path"])
    instance.write_text(json.dumps({"start": 10, "dest": 14, "mandatory": [2],
                                    "excluded_area": polygon(RING[:4])}))
    bad = _solve(str(graph_file), str(instance))
    assert bad.returncode == 2, bad.stdout
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in bad.stderr, bad.stderr
    assert "excluded_area.coordinates[0][3]" in lines[0] and "i.json" in lines[0]


def _oakland() -> Path:
    shared = MAPS / "west-oakland.graphml"
    return shared if shared.is_file() else example_map("west-oakland.graphml")


def _enters_box(p: np.ndarray, q: np.ndarray, box: tuple[float, ...]) -> bool:
    """Liang-Barsky: whether the segment ``p -> q`` meets the open box (a reference
    independent of the ring-by-ring test)."""
    x0, y0, x1, y1 = box
    low, high = 0.0, 1.0
    d = q - p
    for step, start, lo, hi in ((d[0], p[0], x0, x1), (d[1], p[1], y0, y1)):
        if step == 0:
            if not lo < start < hi:
                return False
            continue
        a, b = sorted(((lo - start) / step, (hi - start) / step))
        low, high = max(low, a), min(high, b)
    return high > low


def test_a_lonlat_box_on_west_oakland():
    mapped = read_map(_oakland())
    graph, ids, positions = mapped.graph, mapped.graph.node_ids, mapped.graph.positions
    box = (-122.30072, 37.807569, -122.29952, 37.808769)
    x0, y0, x1, y1 = box
    inside = {ids[k] for k, (x, y) in enumerate(positions.tolist())
              if x0 <= x <= x1 and y0 <= y <= y1}
    crossing = {(ids[t], ids[h]) for t, h in zip(graph.edge_tails.tolist(),
                                                 graph.edge_heads.tolist(), strict=True)
                if ids[t] not in inside and ids[h] not in inside
                and _enters_box(positions[t], positions[h], box)}
    assert len(inside) >= 2 and crossing, "the box holds nodes and an edge crosses it"
    base = {"start": 3498029433, "dest": 429454715, "mandatory": []}
    area = {"type": "Feature", "properties": {},
            "geometry": polygon(square(x0, y0, x1, y1))}
    mission = mission_on_map(mapped, {**base, "excluded_area": area}, "i.json")
    assert set(mission.constraints.excluded_nodes) == inside
    assert set(mission.constraints.excluded_edges) == crossing
    assert mission.origin["excluded_area"] == {"nodes": len(inside), "edges": len(crossing)}
    assert mission.origin["map"]["weight"] == "length"
    stack = load_stack("itinerary")
    avoided = stack.solve(mission)
    listed = stack.solve(mission_on_map(mapped, {**base, "excluded_nodes": sorted(inside),
                                                 "excluded_edges": [list(e) for e in crossing]}))
    free = stack.solve(mission_on_map(mapped, base))
    assert str(avoided.status) == "optimal"
    assert avoided.objective == pytest.approx(listed.objective)
    assert avoided.objective > free.objective
    assert not inside & set(avoided.solution["path"])
    assert avoided.stats["excluded_area"] == mission.origin["excluded_area"]


# -- against slow references ---------------------------------------------------------------

def reference_class(point: tuple[float, float], rings: list[list[list[float]]]) -> int:
    """Exact per-point even-odd ray casting (fractions), boundary exact too."""
    px, py = Fraction(point[0]), Fraction(point[1])
    odd = False
    for ring in rings:
        for (ax, ay), (bx, by) in itertools.pairwise(ring):
            ax, ay, bx, by = map(Fraction, (ax, ay, bx, by))
            cross = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
            if cross == 0 and min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(
                    ay, by):
                return BOUNDARY
            if (ay > py) != (by > py) and px < ax + (py - ay) * (bx - ax) / (by - ay):
                odd = not odd
    return INTERIOR if odd else OUTSIDE


def distance_to_rings(point: np.ndarray, rings: list[np.ndarray]) -> float:
    best = np.inf
    for ring in rings:
        a, b = ring[:-1], ring[1:]
        d = b - a
        t = np.clip(np.einsum("ij,ij->i", point - a, d) / np.einsum("ij,ij->i", d, d), 0, 1)
        best = min(best, float(np.min(np.linalg.norm(a + t[:, None] * d - point, axis=1))))
    return best


@st.composite
def star(draw, centre: tuple[float, float] = (0.0, 0.0)) -> list[list[float]]:
    """A simple polygon: vertices at sorted distinct angles around ``centre``."""
    count = draw(st.integers(3, 12))
    angles = sorted(set(draw(st.lists(st.integers(0, 359), min_size=count,
                                      max_size=count, unique=True))))
    radii = draw(st.lists(st.integers(1, 10), min_size=len(angles), max_size=len(angles)))
    ring = [[round(centre[0] + r * np.cos(np.radians(a)), 3),
             round(centre[1] + r * np.sin(np.radians(a)), 3)]
            for a, r in zip(angles, radii, strict=True)]
    return [*ring, ring[0]]


@settings(max_examples=60, deadline=None)
@given(star(), st.lists(st.tuples(st.integers(-12, 12), st.integers(-12, 12)), min_size=1,
                        max_size=30), st.booleans())
def test_point_classes_match_a_per_point_reference(ring, grid_points, holed):
    rings = [ring]
    if holed:  # a small square hole at the centre (even-odd counts it either way)
        rings.append([[-0.25, -0.25], [0.25, -0.25], [0.25, 0.25], [-0.25, 0.25],
                      [-0.25, -0.25]])
    assume(len({tuple(p) for p in ring}) >= 3)
    area = parse_area(polygon(*rings), None, False)
    points = np.array(grid_points, dtype=float) / 2
    arrays = [np.array(r) for r in rings]
    for point in points:  # the tolerance band: neither exactly on a ring nor 1e-9 close
        distance = distance_to_rings(point, arrays)
        assume(distance == 0 or distance > 1e-6)
    found = classify_points(points, area).tolist()
    assert found == [reference_class(tuple(p), rings) for p in points.tolist()]


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.integers(-1, 5), st.integers(-1, 5), st.integers(-1, 5),
                          st.integers(-1, 5)), min_size=1, max_size=20))
def test_segments_match_clipping_against_a_box(coordinates):
    """Integer segments against the box [1, 3] x [1, 2]: every corner touch, run along
    a side and pass through a corner happens; the box's interior is what counts."""
    box = (1, 1, 3, 2)
    pairs = [((a, b), (c, d)) for a, b, c, d in coordinates]
    expected = [_enters_box(np.array(p, float), np.array(q, float), box) or (
        p == q and 1 < p[0] < 3 and 1 < p[1] < 2) for p, q in pairs]
    assert segments(polygon(square(*box)), pairs) == expected


def test_a_large_graph_is_resolved_quickly():
    """100k nodes, 500k edges, a 300-vertex polygon over a third of them (about 0.2 s on a
    laptop; speed is measured, not asserted): the answers of a sample are checked."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(0)
    points = rng.random((100_000, 2)) * 10
    _, neighbours = cKDTree(points).query(points, k=6)
    tails, heads = np.repeat(np.arange(len(points)), 5), neighbours[:, 1:].ravel()
    angles = np.sort(rng.random(300)) * 2 * np.pi
    radii = 2 + 2 * rng.random(300)
    ring = np.c_[5 + radii * np.cos(angles), 5 + radii * np.sin(angles)]
    area = parse_area(polygon(np.vstack([ring, ring[:1]]).tolist()), None, False)
    classes = classify_points(points, area)
    crossing = segments_entering(points, tails, heads, area, classes)
    assert 0 < int((classes != OUTSIDE).sum()) < len(points) and crossing.any()
    sample = rng.choice(len(points), 40, replace=False)
    rings = [np.vstack([ring, ring[:1]]).tolist()]
    assert classes[sample].tolist() == [reference_class(tuple(points[k]), rings)
                                        for k in sample]
