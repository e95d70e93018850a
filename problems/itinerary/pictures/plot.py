"""The picture of an itinerary: ``maneuver solve ... --plot FILE`` and ``maneuver plot``
(docs/pictures.md).

What is drawn, bottom to top: every edge of the graph from the node positions (thin
grey, one :class:`~matplotlib.collections.LineCollection`, so that 10^5 edges draw in
about a second), the edges the walk traverses more than once (a wider pale band, wider
the more it is used, labelled ``×k``), the walk itself as one polyline per leg (start to
the first mandatory node, ..., the last one to the destination; one arrowhead per leg
for the direction), the mandatory nodes numbered by their first visit (thesis §3.3.4:
the order *is* the solution), the start and the destination; the title says the
status and the cost.  A graph without positions is laid out by a seeded spring layout
and the figure says so (:mod:`.layout`).  Multi-criteria results with a Pareto set get
a second panel with the front (:mod:`.pareto`).

matplotlib is imported when a picture is asked for (the ``plot`` extra), and only its
object API is used (a :class:`~matplotlib.figure.Figure` on an Agg canvas, no pyplot):
no global backend is switched and no figure is left open in pyplot's registry.  The
few settings a picture needs (no path simplification, so an SVG leg keeps every
vertex; SVG text kept as text) are set in an ``rc_context`` around the drawing and
the save, which matplotlib keeps process-wide: threads that draw at once may see each
other's settings (the picture stays right, an SVG may get its text as glyph outlines).
"""

from __future__ import annotations

import collections
import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import InputError, MissingDependencyError
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.pictures.layout import node_positions
from maneuver.problems.itinerary.pictures.pareto import draw_front, front_points
from maneuver.problems.itinerary.pictures.walk import Walk, headline, result_walk
from maneuver.result import Result

ITINERARY_COLOUR = "#d62728"
EDGE_COLOUR = "#b4b4b4"
NODE_COLOUR = "#8c8c8c"
MANDATORY_COLOUR = "#1f77b4"
START_COLOUR = "#2ca02c"
DEST_COLOUR = "#9467bd"
EXCLUDED_COLOUR = "#303030"
#: Picture formats by file suffix.
FORMATS = {".png": "png", ".svg": "svg"}
#: Pixels of the map panel; the front panel adds 60% of the width.
DEFAULT_SIZE = (800, 800)
DPI = 100
#: Above this many nodes the nodes themselves are not dotted (only the edges drawn).
MAX_DOTTED_NODES = 2000
#: Above this many edges an SVG embeds the graph's edges as a bitmap (a 10^5-path SVG
#: is tens of megabytes and slow in every viewer); the itinerary stays vector.
MAX_VECTOR_EDGES = 20000
#: Over a relief, a graph with more edges than this is not drawn edge by edge: a
#: lattice of half a million edges is a grey carpet that hides the hills and takes
#: matplotlib seconds; the walk, the terminals and the relief say what matters.
MAX_EDGES_OVER_RELIEF = 60000
LEG_WIDTH = 2.5


@dataclass
class Drawing:
    """A drawn figure: the :class:`~matplotlib.figure.Figure`, its map axes (whose
    ``transData`` projects node positions to pixels), the front axes (or ``None``), the
    note shown (or ``None``) and the walk drawn (``None`` for a result without path)."""

    figure: Any
    map_axis: Any
    front_axis: Any
    note: str | None
    walk: Walk | None
    profile_axis: Any = None
    colour_axis: Any = None


def _matplotlib() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise MissingDependencyError("plotting an itinerary", "matplotlib", "plot") from None
    return matplotlib


def picture_format(path: str | Path) -> str:
    """``"png"`` or ``"svg"`` from the suffix of ``path``; any other is an
    :class:`InputError` naming the file and the suffix."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"unknown picture extension; known: {', '.join(FORMATS)}",
                         source=str(path), value=suffix or "(none)")
    return FORMATS[suffix]


def _check_size(size: Any) -> tuple[int, int]:
    if (not isinstance(size, tuple | list) or len(size) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) and 100 <= v <= 10000
                       for v in size)):
        raise InputError("expected (width, height) in pixels, integers in 100..10000",
                         field="size", value=size)
    return int(size[0]), int(size[1])


def as_mission(mission: Any) -> Mission:
    """``mission`` itself, or the itinerary mission a richer instance wraps (a
    multi-criteria mission's ``.mission``), so that every problem on the itinerary's
    graphs can be drawn."""
    if isinstance(mission, Mission):
        return mission
    inner = getattr(mission, "mission", None)
    if isinstance(inner, Mission):
        return inner
    raise InputError("expected an itinerary mission", field="mission",
                     value=type(mission).__name__)


def _draw_graph(axis: Any, mission: Mission, positions: np.ndarray, svg: bool,
                faint: bool = False) -> None:
    """Every edge, thin grey; ``faint`` (over a relief): half transparent, so that the
    hills show through a dense lattice, and none past :data:`MAX_EDGES_OVER_RELIEF`."""
    from matplotlib.collections import LineCollection

    graph = mission.graph
    if faint and graph.m > MAX_EDGES_OVER_RELIEF:
        axis.update_datalim(positions)
        axis.autoscale_view()
        return
    segments = positions[np.stack([graph.edge_tails, graph.edge_heads], axis=1)]
    width = 0.7 if graph.m <= 5000 else 0.35
    edges = LineCollection(segments, colors=EDGE_COLOUR, linewidths=width, zorder=1,
                           alpha=0.45 if faint else None)
    edges.set_gid("graph-edges")
    if svg and graph.m > MAX_VECTOR_EDGES:
        edges.set_rasterized(True)
    axis.add_collection(edges)
    if graph.n <= MAX_DOTTED_NODES:
        axis.scatter(positions[:, 0], positions[:, 1], s=4, color=NODE_COLOUR, zorder=1.5,
                     linewidths=0)
    axis.update_datalim(positions)
    axis.autoscale_view()


def _draw_constraints(axis: Any, mission: Mission, positions: np.ndarray) -> None:
    """The route constraints (thesis §7.2): excluded edges dashed, excluded nodes
    crossed, per-edge crossing limits written at their edges' middles, a limit on
    every edge in a note."""
    from matplotlib.collections import LineCollection

    constraints = mission.constraints
    if not constraints:
        return
    graph = mission.graph
    index = graph.index
    removed = np.setdiff1d(np.arange(graph.m), mission.routing.edges)
    if removed.size:
        segments = positions[np.stack([graph.edge_tails[removed], graph.edge_heads[removed]],
                                      axis=1)]
        lines = LineCollection(segments, colors=EXCLUDED_COLOUR, linewidths=1.2,
                               linestyles=(0, (3, 2)), zorder=1.2, label="excluded edges")
        lines.set_gid("excluded-edges")
        axis.add_collection(lines)
    if constraints.excluded_nodes:
        nodes = [index[v] for v in constraints.excluded_nodes]
        axis.scatter(positions[nodes, 0], positions[nodes, 1], marker="x", s=60,
                     color=EXCLUDED_COLOUR, linewidths=1.8, zorder=4,
                     label=f"excluded nodes ({len(nodes)})", gid="excluded-nodes")
    for u, v, limit in constraints.edge_max_crossings:
        middle = (positions[index[u]] + positions[index[v]]) / 2
        axis.annotate(f"≤{limit}", middle, fontsize=7, color=EXCLUDED_COLOUR, zorder=6,
                      ha="center", va="bottom", gid="crossing-limit")
    if constraints.max_crossings is not None:
        axis.text(0.99, 0.01, f"every edge crossed at most {constraints.max_crossings}x",
                  transform=axis.transAxes, fontsize=8, ha="right", zorder=8,
                  gid="crossing-note", bbox={"fc": "white", "ec": "none", "alpha": 0.8})


def _draw_repeats(axis: Any, walk: Walk, positions: np.ndarray) -> None:
    """Edges the walk uses more than once: a pale band, wider per use, and ``×k``."""
    from matplotlib.collections import LineCollection

    uses = collections.Counter((min(a, b), max(a, b))
                               for a, b in itertools.pairwise(walk.path))
    repeated = [(edge, k) for edge, k in uses.items() if k > 1]
    if not repeated:
        return
    segments = np.array([[positions[a], positions[b]] for (a, b), _ in repeated])
    widths = [LEG_WIDTH + 4.0 * (k - 1) for _, k in repeated]
    band = LineCollection(segments, colors=ITINERARY_COLOUR, linewidths=widths, alpha=0.3,
                          zorder=2, capstyle="round")
    band.set_gid("repeated-edges")
    axis.add_collection(band, autolim=False)
    span = float(np.ptp(positions, axis=0).max()) if len(positions) else 0.0
    placed: list[np.ndarray] = []
    for (_, k), (p, q) in zip(repeated, segments, strict=True):
        middle = (p + q) / 2
        if any(np.linalg.norm(middle - other) < 0.03 * span for other in placed):
            continue  # a run of repeated edges (a spur out and back): one label
        placed.append(middle)
        axis.annotate(f"×{k}", xy=middle, xytext=(5, -10), textcoords="offset points",
                      fontsize=7, color=ITINERARY_COLOUR, zorder=6)


def _draw_walk(axis: Any, walk: Walk, positions: np.ndarray, outline: bool = False) -> None:
    """One polyline per leg with an arrowhead at its middle; ``outline``: the legs drawn
    black and wider, as the border of the slope colours drawn over them."""
    points = positions[list(walk.path)]
    colour = "black" if outline else ITINERARY_COLOUR
    for number, (first, last) in enumerate(walk.legs, start=1):
        leg = points[first:last + 1]
        axis.plot(leg[:, 0], leg[:, 1], color=colour,
                  linewidth=LEG_WIDTH + 2.0 if outline else LEG_WIDTH,
                  solid_capstyle="round", solid_joinstyle="round", zorder=3,
                  gid=f"leg-{number}", label="itinerary" if number == 1 else None)
        step = first + (last - first - 1) // 2
        tail, head = points[step], points[step + 1]
        if np.allclose(tail, head):
            continue
        middle = (tail + head) / 2
        axis.annotate("", xy=middle + (head - tail) * 0.01, xytext=middle - (head - tail) * 0.01,
                      arrowprops={"arrowstyle": "-|>", "color": colour,
                                  "lw": 1.0, "mutation_scale": 16,
                                  "shrinkA": 0, "shrinkB": 0}, zorder=4)


def _draw_terminals(axis: Any, mission: Mission, walk: Walk | None,
                    positions: np.ndarray) -> None:
    mandatory = mission.mandatory_indices
    if len(mandatory):
        axis.scatter(positions[mandatory, 0], positions[mandatory, 1], s=70,
                     color=MANDATORY_COLOUR, edgecolors="white", linewidths=1.0, zorder=5,
                     label=f"mandatory ({len(mandatory)})")
    start, dest = positions[mission.start_index], positions[mission.dest_index]
    axis.scatter([dest[0]], [dest[1]], marker="s", s=120, color=DEST_COLOUR,
                 edgecolors="white", linewidths=1.0, zorder=6, label="destination")
    axis.scatter([start[0]], [start[1]], marker="^", s=140, color=START_COLOUR,
                 edgecolors="white", linewidths=1.0, zorder=6.5, label="start")
    if walk is None:
        return
    index = mission.graph.index
    for number, node in enumerate(walk.order, start=1):
        axis.annotate(str(number), xy=positions[index[node]], xytext=(7, 7),
                      textcoords="offset points", fontsize=9, fontweight="bold",
                      color=MANDATORY_COLOUR, zorder=7, gid=f"visit-{number}",
                      bbox={"boxstyle": "round,pad=0.15", "fc": "white",
                            "ec": MANDATORY_COLOUR, "lw": 0.8})


def _legend_rank(item: tuple[str, Any]) -> int:
    order = ("itinerary", "start", "destination", "mandatory", "excluded")
    return next((i for i, word in enumerate(order) if item[0].startswith(word)), len(order))


def _panels(width: int, has_front: bool, has_profile: bool) -> tuple[int, float, float]:
    """The figure's width in pixels and the shares of it the map panel and the front
    panel take (the profile panel, when drawn, takes the rest)."""
    front = round(width * 0.6) if has_front else 0
    profile = round(width * 0.6) if has_profile else 0
    total = width + front + profile
    return total, width / total, front / total


def _draw_map_layers(axis: Any, mission: Mission, walk: Walk | None, positions: np.ndarray,
                     svg: bool, terrain: Any, along: Any, colour_axis: Any,
                     contours: bool) -> None:
    """The map panel bottom to top: relief, graph, constraints, repeats, walk, terminals."""
    relief = getattr(terrain, "relief", None)
    if relief is not None:
        from maneuver.problems.itinerary.pictures.relief_plot import draw_relief

        draw_relief(axis, relief, contours)
        axis.ignore_existing_data_limits = True  # the view is the graph's, not the raster's
    _draw_graph(axis, mission, positions, svg, faint=relief is not None)
    _draw_constraints(axis, mission, positions)
    if walk is not None:
        _draw_repeats(axis, walk, positions)
        _draw_walk(axis, walk, positions, outline=along is not None)
        if along is not None:
            from maneuver.problems.itinerary.pictures.relief_plot import draw_slope_walk

            draw_slope_walk(axis, colour_axis, walk, along, positions, LEG_WIDTH)
    _draw_terminals(axis, mission, walk, positions)


def _finish_map(axis: Any, mission: Mission, result: Result, walk: Walk | None,
                title: str | None, note: str | None) -> None:
    """The title, the layout note and the legend below the map."""
    from matplotlib.lines import Line2D

    name = title or mission.name or "itinerary"
    axis.set_title(f"{name}\n{headline(result, walk)}", fontsize=10)
    if note:
        axis.set_xticks([])  # made-up coordinates: their values mean nothing
        axis.set_yticks([])
        axis.text(0.01, 0.01, note, transform=axis.transAxes, fontsize=8,
                  style="italic", zorder=8, gid="layout-note",
                  bbox={"fc": "white", "ec": "none", "alpha": 0.8})
    drawn = dict(zip(*reversed(axis.get_legend_handles_labels()), strict=True))
    handles = [Line2D([], [], color=EDGE_COLOUR, linewidth=1.0, label="graph edges"),
               *[handle for label, handle in sorted(drawn.items(), key=_legend_rank)]]
    axis.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.04),
                ncol=min(len(handles), 5), fontsize=8, frameon=False)


def draw_itinerary(mission: Any, result: Result, *, title: str | None = None,
                   size: tuple[int, int] = DEFAULT_SIZE, svg: bool = False,
                   source: str | None = None, graph_name: str | None = None,
                   terrain: Any = None, contours: bool = False) -> Drawing:
    """Draw ``result`` on ``mission``'s graph and return the figure, not yet saved
    (:func:`plot_itinerary` saves it; tests read the axes transform from it).

    ``size`` is the map panel in pixels; ``source`` / ``graph_name`` name the result
    file and the graph in the error raised when the result's path is not a walk of this
    graph.  ``terrain`` (a :class:`~.terrain.MapTerrain`) adds the relief under the
    graph (``contours``: with contour lines), and, when the nodes carry heights, the
    walk coloured by slope and its elevation profile in a panel on the right.
    """
    mpl = _matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from maneuver.problems.itinerary.pictures.terrain import walk_terrain

    mission = as_mission(mission)
    width, height = _check_size(size)
    walk = result_walk(mission, result, source=source, graph_name=graph_name)
    positions, note = node_positions(mission.graph)
    along = (walk_terrain(mission.graph, walk, terrain)
             if terrain is not None and walk is not None and note is None else None)
    has_front = front_points(result) is not None and len(result.pareto or []) > 1
    total, share, front_share = _panels(width, has_front, along is not None)
    with mpl.rc_context({"path.simplify": False}):
        figure = Figure(figsize=(total / DPI, height / DPI), dpi=DPI)
        FigureCanvasAgg(figure)
        map_width = (0.8 if along is not None else 0.9) * share
        axis = figure.add_axes((0.06 * share, 0.11, map_width, 0.8))
        axis.set_aspect(_aspect(positions, terrain, note), adjustable="datalim")
        axis.tick_params(labelsize=7)
        colour_axis = (figure.add_axes((0.9 * share, 0.25, 0.02 * share, 0.5))
                       if along is not None else None)
        _draw_map_layers(axis, mission, walk, positions, svg,
                         terrain if note is None else None, along, colour_axis, contours)
        _finish_map(axis, mission, result, walk, title, note)
        front_axis = profile_axis = None
        if has_front:
            front_axis = figure.add_axes((share + 0.12 * front_share, 0.15,
                                          0.8 * front_share, 0.7))
            draw_front(front_axis, result)
        if along is not None and walk is not None:
            from maneuver.problems.itinerary.pictures.relief_plot import draw_profile

            left = share + front_share
            rest = 1 - left
            profile_axis = figure.add_axes((left + 0.16 * rest, 0.2, 0.78 * rest, 0.6))
            draw_profile(profile_axis, mission, walk, along,
                         {"mandatory": MANDATORY_COLOUR, "start": START_COLOUR,
                          "dest": DEST_COLOUR})
    return Drawing(figure, axis, front_axis, note, walk, profile_axis, colour_axis)


def _aspect(positions: np.ndarray, terrain: Any, note: str | None) -> float:
    """``equal`` units, but on a relief a degree of longitude is drawn ``cos(latitude)``
    of a degree of latitude, so that the hills keep their shape."""
    if terrain is None or getattr(terrain, "relief", None) is None or note is not None \
            or not len(positions):
        return 1.0
    latitude = float(np.mean(positions[:, 1]))
    if abs(latitude) > 85:
        return 1.0
    return 1.0 / max(np.cos(np.radians(latitude)), 0.05)


def save_drawing(drawing: Drawing, path: str | Path) -> None:
    """Write ``drawing`` to ``path`` (PNG or SVG by the suffix) at its own pixel size."""
    path = Path(path)
    kind = picture_format(path)
    mpl = _matplotlib()
    settings = {"path.simplify": False, "svg.fonttype": "none", "svg.hashsalt": "maneuver"}
    try:
        with mpl.rc_context(settings):
            drawing.figure.savefig(path, format=kind, dpi=DPI,
                                   metadata={"Date": None} if kind == "svg" else None)
    except OSError as error:
        raise InputError(f"cannot write file: {error.strerror or error}",
                         source=str(path)) from None


def plot_itinerary(mission: Any, result: Result, path: str | Path, *,
                   title: str | None = None, size: tuple[int, int] = DEFAULT_SIZE,
                   source: str | None = None, terrain: Any = None,
                   contours: bool = False) -> None:
    """Draw ``result`` on ``mission``'s graph into ``path`` (``.png`` or ``.svg``).

    ``mission`` is an itinerary :class:`~maneuver.problems.itinerary.model.Mission` (or
    an instance wrapping one as ``.mission``, a multi-criteria mission); ``size`` the map
    panel in pixels (a Pareto panel widens the figure by 60%); ``source`` names the
    result's file in errors.  A result without a path (infeasible, unknown) still gives
    a picture of the mission, its status in the title.  ``terrain`` and ``contours``:
    as for :func:`draw_itinerary`.
    """
    kind = picture_format(path)
    drawing = draw_itinerary(mission, result, title=title, size=size, svg=kind == "svg",
                             source=source, terrain=terrain, contours=contours)
    save_drawing(drawing, path)
