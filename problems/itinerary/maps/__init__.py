"""Real road maps in (thesis §1.1, the online phase on a map the user
already has).

:func:`read_map` reads OSMnx GraphML, OSM XML (through OSMnx, the ``osm`` extra) and
TNTP networks as well as maneuver's own graph files, and says what it did
(:class:`MapGraph`); :class:`Snapper` and :func:`resolve_points` turn ``[lon, lat]``
points of a mission into the nearest graph nodes; :mod:`.import_cli` is ``maneuver
import``; :func:`example_map` and :func:`example_maps_folder` find the OpenStreetMap
extracts shipped with the package.
"""

from maneuver.problems.itinerary.maps.examples import example_map, example_maps_folder
from maneuver.problems.itinerary.maps.loading import read_map
from maneuver.problems.itinerary.maps.mapgraph import MapGraph
from maneuver.problems.itinerary.maps.snapping import Snap, Snapper, resolve_points

__all__ = ["MapGraph", "Snap", "Snapper", "example_map", "example_maps_folder", "read_map",
           "resolve_points"]
