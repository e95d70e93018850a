"""The terrain layers of the picture (docs/pictures.md): the hillshade (and contour
lines) under the graph, the walk coloured by each edge's maximum slope with its colour
bar, and the elevation profile of the walk in a panel of its own.

The thesis' planner reads an edge's distance and its maximum slope (§5.2.1); these
layers let an operator see both along the walk: where it climbs, how steep the
steepest edge is, and the hills that forced a detour.  matplotlib is imported by the
caller (:mod:`.plot`), only when a picture is drawn.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.pictures.terrain import WalkTerrain
from maneuver.problems.itinerary.pictures.walk import Walk

#: The colour map of the slopes: blue flat, red steep, readable on a grey relief.
SLOPE_COLOURS = "turbo"
#: The smallest top of the slope colour bar, degrees: a flat walk stays blue.
MIN_SLOPE_SCALE = 5.0
CONTOUR_COLOUR = "#7a5a3a"
PROFILE_COLOUR = "#555555"


def draw_relief(axis: Any, relief: Any, contours: bool = False) -> None:
    """The hillshade (grey, under everything; its shades stretched from a mid grey to
    white, :func:`~maneuver.problems.itinerary.terrain.relief.display_range`) and, when
    asked, contour lines at a round interval (about ten over the height range,
    labelled)."""
    from maneuver.problems.itinerary.terrain.relief import display_range

    west, south, east, north = relief.bounds
    low, high = display_range(relief.shade)
    image = axis.imshow(np.ma.masked_invalid(relief.shade), cmap="gray",
                        vmin=low - 0.6 * (high - low), vmax=high,
                        extent=(west, east, south, north), origin="upper",
                        interpolation="bilinear", zorder=0, alpha=0.85)
    image.set_gid("relief")
    if contours:
        heights = relief.heights
        known = heights[np.isfinite(heights)]
        if known.size and float(np.ptp(known)) > 0:
            step = _round_step(float(np.ptp(known)) / 10)
            levels = np.arange(np.ceil(known.min() / step) * step, known.max(), step)
            lines = axis.contour(relief.x, relief.y, np.ma.masked_invalid(heights),
                                 levels=levels, colors=CONTOUR_COLOUR, linewidths=0.5,
                                 alpha=0.7, zorder=0.5)
            lines.set_gid("contours")
            axis.clabel(lines, levels[::2], fontsize=6, fmt="%g m", inline=True)


def _round_step(raw: float) -> float:
    """1, 2 or 5 times a power of ten, the nearest at or above ``raw``."""
    power = 10.0 ** np.floor(np.log10(raw))
    return float(next(m * power for m in (1, 2, 5, 10) if m * power >= raw))


def draw_slope_walk(axis: Any, colour_axis: Any, walk: Walk, along: WalkTerrain,
                    positions: np.ndarray, width: float) -> None:
    """Each step of the walk in the colour of its edge's maximum slope (degrees; an
    edge without a slope grey), over the legs drawn in black, and the colour bar."""
    import matplotlib
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    points = positions[list(walk.path)]
    segments = np.stack([points[:-1], points[1:]], axis=1)
    slopes = np.ma.masked_invalid(along.slopes)
    top = max(MIN_SLOPE_SCALE, float(slopes.max()) if slopes.count() else 0.0)
    colours = matplotlib.colormaps[SLOPE_COLOURS].with_extremes(bad="#909090")
    lines = LineCollection(segments, cmap=colours, norm=Normalize(0.0, top),
                           linewidths=width, capstyle="round", joinstyle="round", zorder=3.2)
    lines.set_array(slopes)
    lines.set_gid("walk-slopes")
    axis.add_collection(lines, autolim=False)
    bar = axis.figure.colorbar(lines, cax=colour_axis)
    bar.set_label("edge max slope (°)", fontsize=8)
    bar.ax.tick_params(labelsize=7)


def draw_profile(axis: Any, mission: Mission, walk: Walk, along: WalkTerrain,
                 colours: dict[str, str]) -> None:
    """The elevation profile: distance along the walk (km) against the vertices'
    heights (m), the mandatory nodes numbered at their first visit, the start and the
    destination marked, and the walk's gain, loss and steepest edge written."""
    distance = along.distances_km
    height = along.elevation
    axis.plot(distance, height, color=PROFILE_COLOUR, linewidth=1.2, gid="profile")
    floor = np.nanmin(height) if np.isfinite(height).any() else 0.0
    axis.fill_between(distance, height, floor, color=PROFILE_COLOUR, alpha=0.12,
                      linewidth=0)
    index = mission.graph.index
    first: dict[int, int] = {}
    for position, node in enumerate(walk.path):
        first.setdefault(node, position)
    for number, node in enumerate(walk.order, start=1):
        at = first[index[node]]
        axis.scatter([distance[at]], [height[at]], s=40, color=colours["mandatory"],
                     edgecolors="white", linewidths=0.8, zorder=5)
        axis.annotate(str(number), (distance[at], height[at]), xytext=(4, 5),
                      textcoords="offset points", fontsize=8, fontweight="bold",
                      color=colours["mandatory"], gid=f"profile-visit-{number}")
    axis.scatter([distance[0]], [height[0]], marker="^", s=60, color=colours["start"],
                 edgecolors="white", zorder=6)
    axis.scatter([distance[-1]], [height[-1]], marker="s", s=50, color=colours["dest"],
                 edgecolors="white", zorder=6)
    facts = along.summary()
    words = [f"gain {facts['gain']:.0f} m" if facts["gain"] is not None else None,
             f"loss {facts['loss']:.0f} m" if facts["loss"] is not None else None,
             f"max slope {facts['max_slope']:.1f}°" if facts["max_slope"] is not None
             else None]
    axis.set_title("elevation profile\n" + " · ".join(w for w in words if w), fontsize=9)
    axis.set_xlabel("distance along the walk (km)", fontsize=8)
    axis.set_ylabel("elevation (m)", fontsize=8)
    axis.tick_params(labelsize=7)
    axis.grid(True, linewidth=0.4, alpha=0.5)
    axis.set_gid("elevation-profile")
