"""Pictures of itineraries: a PNG/SVG figure and a GeoJSON file (thesis §1.1, the online phase;
docs/pictures.md).

The whole API other code needs is :func:`plot_itinerary` and :func:`write_geojson`
(``maneuver solve ... --plot FILE --geojson FILE``), with :func:`itinerary_geojson`
for the data itself; ``maneuver plot`` is :mod:`.plot_cli`.  matplotlib is imported
only when a picture is drawn (the ``plot`` extra); GeoJSON needs nothing beyond the
core.
"""

from __future__ import annotations

from maneuver.problems.itinerary.pictures.geojson import itinerary_geojson, write_geojson
from maneuver.problems.itinerary.pictures.plot import plot_itinerary

__all__ = ["itinerary_geojson", "plot_itinerary", "write_geojson"]
