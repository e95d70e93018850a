"""The real maps shipped inside the package (OpenStreetMap extracts, an elevation model).

A user's wheel has no repository around it, so the maps a tour, a test or ``maneuver
examples`` points at are found where the package is installed, through
:mod:`importlib.resources`.  They are small OpenStreetMap extracts (West Oakland,
California; a corner of Bavaria) as OSM XML and as the GraphML OSMnx writes of them,
and a HydroSHEDS elevation model west of Fort Worth, Texas (GeoTIFF, 3 arc-seconds);
``ATTRIBUTION.md`` beside them gives their sources and terms (ODbL, (c)
OpenStreetMap contributors; HydroSHEDS, free use with attribution), and travels with
every copy.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

from maneuver.errors import InputError

#: The package and folder that hold the maps.
EXAMPLES_PACKAGE = "maneuver.problems.itinerary"
EXAMPLE_MAPS_FOLDER = ("examples", "maps")

#: The shipped maps, by file name.
EXAMPLE_MAPS = ("bavaria-extract.graphml", "bavaria-extract.osm", "fort-worth-dem.tif",
                "west-oakland.graphml", "west-oakland.osm.bz2")

#: The note on their source and licence, beside them.
ATTRIBUTION = "ATTRIBUTION.md"


def example_maps_folder() -> Path:
    """The installed folder of the shipped maps (and of their ``ATTRIBUTION.md``)."""
    root = importlib.resources.files(EXAMPLES_PACKAGE)
    return Path(str(root.joinpath(*EXAMPLE_MAPS_FOLDER)))


def example_map(name: str) -> Path:
    """The installed path of the shipped map ``name`` (one of :data:`EXAMPLE_MAPS`)."""
    if name not in EXAMPLE_MAPS:
        raise InputError(f"no shipped map of that name; known: {', '.join(EXAMPLE_MAPS)}",
                         field="map", value=name)
    return example_maps_folder() / name
