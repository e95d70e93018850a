"""The picture of an itinerary (docs/pictures.md): a real PNG of the requested size, the
itinerary's colour along its legs (pixels read back through the axes transform the
figure used), repeated traversals visible, one SVG path per leg with the leg's
vertices, the visiting order numbered, the spring-layout note, the Pareto panel, and
the errors (suffix, missing matplotlib)."""

from __future__ import annotations

import re
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

pytest.importorskip("matplotlib", reason="pictures need matplotlib (the plot extra)")

import itertools

from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgb
from matplotlib.image import imread

from maneuver.errors import InputError, MissingDependencyError
from maneuver.problems.itinerary.generators import terrain_graph
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.pictures import plot_itinerary
from maneuver.problems.itinerary.pictures.layout import (
    MAX_SPRING_NODES,
    SPECTRAL_NOTE,
    SPRING_NOTE,
    node_positions,
)
from maneuver.problems.itinerary.pictures.pareto import knee_position
from maneuver.problems.itinerary.pictures.plot import (
    ITINERARY_COLOUR,
    draw_itinerary,
    save_drawing,
)
from maneuver.result import ParetoPoint, Result

RED = np.array(to_rgb(ITINERARY_COLOUR))
SVG = "{http://www.w3.org/2000/svg}"


def pixel(image: np.ndarray, drawing, xy, offset=(0.0, 0.0)) -> np.ndarray:
    """RGB of the pixel where data point ``xy`` (plus ``offset`` display pixels) lands."""
    x, y = drawing.map_axis.transData.transform(np.asarray(xy, dtype=float))
    x, y = x + offset[0], y + offset[1]
    return image[int(image.shape[0] - y), int(x), :3]


def is_red(rgb: np.ndarray) -> bool:
    return bool(np.abs(rgb - RED).max() < 0.06)


def drawn(tmp_path, mission, result, name="p.png", **options):
    drawing = draw_itinerary(mission, result, **options)
    out = tmp_path / name
    save_drawing(drawing, out)
    return drawing, imread(out)


def test_crisis_22_gives_a_png_of_the_requested_size(crisis, tmp_path):
    mission, result = crisis
    out = tmp_path / "crisis.png"
    plot_itinerary(mission, result, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert imread(out).shape == (800, 800, 4)
    small = tmp_path / "small.png"
    plot_itinerary(mission, result, small, size=(640, 480), title="mine")
    assert imread(small).shape == (480, 640, 4)


def test_the_itinerary_colour_lies_along_its_legs_and_moves_with_it(make_grid, make_result,
                                                                    tmp_path):
    graph = make_grid()
    mission = Mission.create(graph, 0, 8, [2, 6])
    right_first = make_result([0, 1, 2, 5, 4, 3, 6, 7, 8], [2, 6])
    up_first = make_result([0, 3, 6, 7, 4, 1, 2, 5, 8], [6, 2])
    d1, image1 = drawn(tmp_path, mission, right_first, "a.png")
    d2, image2 = drawn(tmp_path, mission, up_first, "b.png")
    assert image1.shape == image2.shape and not np.array_equal(image1, image2)
    pos = graph.positions
    for drawing, image, result in ((d1, image1, right_first), (d2, image2, up_first)):
        path = result.solution["path"]
        used = {frozenset(step) for step in itertools.pairwise(path)}
        for a, b in zip(graph.edge_tails, graph.edge_heads, strict=True):
            middle = (pos[a] + pos[b]) / 2
            assert is_red(pixel(image, drawing, middle)) == (frozenset((a, b)) in used), \
                (path, a, b)


def test_an_edge_used_twice_is_drawn_wider(make_grid, make_result, tmp_path):
    graph = make_grid()
    mission = Mission.create(graph, 4, 8, [1])
    result = make_result([4, 1, 4, 5, 8], [1])  # 4-1 out and back
    drawing, image = drawn(tmp_path, mission, result)
    pos = graph.positions
    beside = (3.5, 0.0)  # display pixels right of the (vertical) edge's centre line
    quarter = 0.25  # away from the arrowheads, which sit at the middle of a step
    twice = pixel(image, drawing, pos[4] + quarter * (pos[1] - pos[4]), beside)
    once = pixel(image, drawing, pos[5] + quarter * (pos[8] - pos[5]), beside)
    assert is_red(pixel(image, drawing, pos[5] + quarter * (pos[8] - pos[5])))
    assert np.allclose(once, 1.0, atol=0.02)  # white beside a single traversal
    assert twice[0] > 0.9 and twice[1] < 0.9 and twice[2] < 0.9  # the pale red band
    assert any(text.get_text() == "×2" for text in drawing.map_axis.texts)


def _leg_paths(svg_file) -> dict[str, int]:
    """``leg id -> number of vertices`` of the SVG's leg paths."""
    root = ET.parse(svg_file).getroot()
    legs = {}
    for group in root.iter(f"{SVG}g"):
        if re.fullmatch(r"leg-\d+", group.get("id", "")):
            (path,) = group.iter(f"{SVG}path")
            legs[group.get("id")] = len(re.findall(r"[ML]", path.get("d")))
    return legs


def test_the_svg_has_one_path_per_leg_and_numbers_the_visits(crisis, tmp_path):
    mission, result = crisis
    out = tmp_path / "crisis.svg"
    plot_itinerary(mission, result, out)
    path, order = result.solution["path"], result.solution["order"]
    firsts = sorted({0, len(path) - 1, *(path.index(v) for v in order)})
    expected = {f"leg-{i}": b - a + 1
                for i, (a, b) in enumerate(itertools.pairwise(firsts), start=1)}
    assert len(expected) == len(order) + 1
    assert _leg_paths(out) == expected
    root = ET.parse(out).getroot()
    visits = {g.get("id"): "".join(g.itertext()).strip() for g in root.iter(f"{SVG}g")
              if re.fullmatch(r"visit-\d+", g.get("id", ""))}
    assert visits == {f"visit-{i}": str(i) for i in range(1, len(order) + 1)}
    assert "status optimal" in "".join(root.itertext())


def test_a_leg_that_starts_at_a_mandatory_start_is_left_out(make_grid, make_result, tmp_path):
    mission = Mission.create(make_grid(), 0, 2, [0, 1])
    out = tmp_path / "p.svg"
    plot_itinerary(mission, make_result([0, 1, 2], [0, 1]), out)
    assert _leg_paths(out) == {"leg-1": 2, "leg-2": 2}


def test_a_graph_without_positions_is_laid_out_and_says_so(make_grid, make_result, tmp_path):
    graph = make_grid(positions=False)
    mission = Mission.create(graph, 0, 8, [4])
    result = make_result([0, 1, 4, 7, 8], [4])
    drawing, image = drawn(tmp_path, mission, result)
    assert drawing.note == SPRING_NOTE
    assert image.shape == (800, 800, 4)
    out = tmp_path / "p.svg"
    plot_itinerary(mission, result, out)
    assert SPRING_NOTE in "".join(ET.parse(out).getroot().itertext())
    with_positions = draw_itinerary(Mission.create(make_grid(), 0, 8, [4]), result)
    assert with_positions.note is None


def test_a_large_graph_without_positions_gets_the_spectral_layout(tmp_path):
    shaped = terrain_graph(MAX_SPRING_NODES + 100, 2)
    graph = Graph.from_arrays(shaped.node_ids, shaped.edge_tails, shaped.edge_heads,
                              shaped.edge_weights)
    points, note = node_positions(graph)
    assert note == SPECTRAL_NOTE and points.shape == (graph.n, 2)
    assert np.isfinite(points).all() and len(np.unique(points.round(9), axis=0)) == graph.n
    out = tmp_path / "p.svg"
    plot_itinerary(Mission.create(graph, 0, 1, []), Result(status="unknown"), out)
    assert SPECTRAL_NOTE in "".join(ET.parse(out).getroot().itertext())


def test_a_result_without_a_path_still_gives_a_picture(crisis, tmp_path):
    mission, _ = crisis
    out = tmp_path / "none.svg"
    plot_itinerary(mission, Result(status="infeasible", objective=float("inf")), out)
    text = "".join(ET.parse(out).getroot().itertext())
    assert "status infeasible" in text and _leg_paths(out) == {}


def test_all_edges_are_one_line_collection(tmp_path):
    graph = terrain_graph(3000, 1)
    ids = graph.node_ids
    mission = Mission.create(graph, ids[0], ids[1])
    drawing = draw_itinerary(mission, Result(status="unknown"))
    collections = [c for c in drawing.map_axis.collections if isinstance(c, LineCollection)]
    assert [len(c.get_segments()) for c in collections] == [graph.m]


def test_a_pareto_set_gets_a_second_panel_with_the_knee(make_grid, make_result, tmp_path):
    mission = Mission.create(make_grid(), 0, 8, [4])
    front = [(4.0, 9.0), (5.0, 3.0), (6.0, 2.5), (8.0, 2.0)]  # the knee: (5, 3)
    assert knee_position(np.array(front)) == 1
    result = make_result([0, 1, 4, 7, 8], [4])
    result.objectives = {"distance": 4.0, "expected_interventions": 9.0}
    result.pareto = [ParetoPoint({"distance": d, "expected_interventions": e})
                     for d, e in front]
    result.stats["chosen_index"] = 0
    drawing, image = drawn(tmp_path, mission, result)
    assert image.shape == (800, 1280, 4)
    axis = drawing.front_axis
    assert axis.get_xlabel() == "distance" and axis.get_ylabel() == "expected interventions"
    (line,) = axis.lines
    assert np.allclose(line.get_xydata(), front)
    offsets = {c.get_label(): c.get_offsets().tolist() for c in axis.collections}
    assert offsets["knee"] == [[5.0, 3.0]] and offsets["chosen"] == [[4.0, 9.0]]
    single = draw_itinerary(mission, make_result([0, 1, 4, 7, 8], [4]))
    assert single.front_axis is None


def test_a_multicriteria_result_draws_its_front(tmp_path):
    from maneuver.budget import Budget
    from maneuver.config import parse_stack_text
    from maneuver.problems.multicriteria.model import MulticriteriaMission
    from maneuver.problems.multicriteria.terrain import generate_terrain
    from maneuver.problems.multicriteria.weather import Weather
    from maneuver.stack import Stack
    from maneuver.testing import plugin_host_for_tests

    terrain = generate_terrain(25, 4, side=3000)
    ids = terrain.graph.node_ids
    instance = MulticriteriaMission.create(terrain, Weather(8, 7, 8), ids[0], ids[7],
                                           [ids[12], ids[20]])
    text = 'problem = "multicriteria"\n[solver]\nname = "pareto"\nprobabilities = "simulator"\n'
    result = Stack(parse_stack_text(text, "test stack"), plugin_host_for_tests()).solve(
        instance, Budget(time_limit=60))
    assert len(result.pareto) >= 2
    out = tmp_path / "mc.png"
    plot_itinerary(instance, result, out)
    assert imread(out).shape == (800, 1280, 4)
    drawing = draw_itinerary(instance, result)
    assert len(drawing.front_axis.lines[0].get_xydata()) == len(result.pareto)
    path = result.solution["path"]  # no order in a multi-criteria result: first visits
    firsts = [v for i, v in enumerate(path) if v in (ids[12], ids[20]) and v not in path[:i]]
    assert list(drawing.walk.order) == firsts and len(firsts) == 2


@pytest.mark.parametrize("name", ["p.jpg", "p", "p.PDF"])
def test_an_unknown_picture_suffix_is_one_line_naming_the_file(crisis, tmp_path, name):
    mission, result = crisis
    with pytest.raises(InputError, match="unknown picture extension") as error:
        plot_itinerary(mission, result, tmp_path / name)
    assert name in str(error.value) and "\n" not in str(error.value)
    assert not (tmp_path / name).exists()


def test_without_matplotlib_the_error_names_the_extra(crisis, tmp_path, monkeypatch):
    mission, result = crisis
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(MissingDependencyError, match=r"maneuver\[plot\]"):
        plot_itinerary(mission, result, tmp_path / "p.png")


def test_a_bad_size_is_refused(crisis, tmp_path):
    mission, result = crisis
    with pytest.raises(InputError, match="size"):
        plot_itinerary(mission, result, tmp_path / "p.png", size=(10, 10))


def test_route_constraints_are_drawn(make_grid, make_result, tmp_path):
    """Excluded nodes crossed, excluded edges (and the edges at excluded nodes) dashed,
    per-edge limits written, a limit on every edge noted; none of it without
    constraints."""
    from maneuver.problems.itinerary.constraints import RouteConstraints

    graph = make_grid()
    constraints = RouteConstraints(excluded_nodes=(4,), excluded_edges=((0, 1),),
                                   max_crossings=2, edge_max_crossings=((2, 5, 1),))
    mission = Mission.create(graph, 0, 8, [2], constraints=constraints)
    out = tmp_path / "c.svg"
    plot_itinerary(mission, make_result([0, 3, 6, 7, 8, 5, 2, 5, 8], [2]), out)
    root = ET.parse(out).getroot()
    ids = {g.get("id") for g in root.iter(f"{SVG}g")}
    assert {"excluded-edges", "excluded-nodes", "crossing-note"} <= ids
    (lines,) = [g for g in root.iter(f"{SVG}g") if g.get("id") == "excluded-edges"]
    removed = graph.m - mission.routing_graph.m
    assert len(list(lines.iter(f"{SVG}path"))) == removed == 5  # 0-1 and the 4 at node 4
    assert "≤1" in "".join(root.itertext())
    plain = tmp_path / "p.svg"
    plot_itinerary(Mission.create(graph, 0, 8, [2]), make_result([0, 1, 2, 5, 8], [2]),
                   plain)
    assert not {"excluded-edges", "excluded-nodes"} & {
        g.get("id") for g in ET.parse(plain).getroot().iter(f"{SVG}g")}
