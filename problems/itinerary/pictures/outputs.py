"""``maneuver solve ... --plot FILE --geojson FILE [--dem DEM.tif]``: the problems'
``check_output`` and ``write_output`` (``ProblemSpec``), shared by the itinerary and the
multi-criteria problem (whose missions hold an itinerary mission; the Pareto front is
drawn beside the map).

On a terrain map (a ``.tif``, or the JSON ``maneuver import DEM.tif`` writes) the
picture gets the relief, the slope colours and the elevation profile, and the GeoJSON
the heights: the map file is read again for them (:func:`.terrain.solved_terrain`),
since the solved mission keeps only the graph.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.result import Result


def check_output(kind: str, path: Path) -> None:
    """Before the solve: a picture file name must say PNG or SVG; the folder of either
    output must exist; a ``--dem`` file must exist."""
    if kind == "plot":
        from maneuver.problems.itinerary.pictures.plot import picture_format

        picture_format(path)
    if kind == "dem":
        if not Path(path).is_file():
            raise InputError("file not found", source=str(path), field="--dem")
        return
    folder = Path(path).parent
    if not folder.is_dir():
        raise InputError("no such folder for the output", source=str(path),
                         field=f"--{kind}", value=str(folder))


def write_output(kind: str, mission: Any, result: Result, path: Path, *,
                 options: dict[str, Any] | None = None, files: Sequence[Any] = ()) -> None:
    """``maneuver solve --plot FILE`` / ``--geojson FILE`` (pictures/: an itinerary
    mission, or a multi-criteria one); ``options`` are the problem options given
    (``weight``, ``dem``) and ``files`` the files solved, from which the terrain of the
    map is read."""
    from maneuver.problems.itinerary.pictures.plot import as_mission
    from maneuver.problems.itinerary.pictures.terrain import solved_terrain

    options = options or {}
    if kind not in ("plot", "geojson"):
        raise ValueError(f"unknown output kind {kind!r}")
    graph = as_mission(mission).graph
    terrain = solved_terrain(graph, files, options) if graph.positions is not None else None
    if kind == "plot":
        from maneuver.problems.itinerary.pictures.plot import plot_itinerary

        plot_itinerary(mission, result, path, terrain=terrain)
    else:
        from maneuver.problems.itinerary.pictures.geojson import write_geojson

        write_geojson(mission, result, path, terrain=terrain)
