"""Real relief: elevation models read as graphs whose edges carry slopes.

:func:`read_elevation` reads a GeoTIFF (the ``terrain`` extra: rasterio, pyproj);
:func:`read_dem_map` builds the lattice or sampled graph with a cost model
(:mod:`.costs`) as a :class:`~maneuver.problems.itinerary.maps.MapGraph`, which
``read_map("dem.tif")`` and ``maneuver import DEM.tif`` return.
"""

from maneuver.problems.itinerary.terrain.costs import COST_MODELS, Vehicle
from maneuver.problems.itinerary.terrain.dem_map import read_dem_map
from maneuver.problems.itinerary.terrain.elevation import ElevationModel, read_elevation

__all__ = ["COST_MODELS", "ElevationModel", "Vehicle", "read_dem_map", "read_elevation"]
