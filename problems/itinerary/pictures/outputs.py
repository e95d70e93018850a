"""``maneuver solve ... --plot FILE --geojson FILE``: the problems' ``check_output`` and
``write_output`` (``ProblemSpec``), shared by the itinerary and the multi-criteria
problem (whose missions hold an itinerary mission; the Pareto front is drawn beside
the map)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.result import Result


def check_output(kind: str, path: Path) -> None:
    """Before the solve: a picture file name must say PNG or SVG; the folder of either
    output must exist."""
    if kind == "plot":
        from maneuver.problems.itinerary.pictures.plot import picture_format

        picture_format(path)
    folder = Path(path).parent
    if not folder.is_dir():
        raise InputError("no such folder for the output", source=str(path),
                         field=f"--{kind}", value=str(folder))


def write_output(kind: str, mission: Any, result: Result, path: Path) -> None:
    """``maneuver solve --plot FILE`` / ``--geojson FILE`` (pictures/: an itinerary
    mission, or a multi-criteria one)."""
    if kind == "plot":
        from maneuver.problems.itinerary.pictures.plot import plot_itinerary

        plot_itinerary(mission, result, path)
    elif kind == "geojson":
        from maneuver.problems.itinerary.pictures.geojson import write_geojson

        write_geojson(mission, result, path)
    else:
        raise ValueError(f"unknown output kind {kind!r}")
