"""What an edge of an elevation-model graph costs: length, time or energy.

The thesis' planner minimises distance (§3.1) and weighs it against feasibility,
which depends on the maximum slope (§5.2.1).  A vehicle on real relief also spends
more time and energy on a climb than its flat length says, so ``maneuver import
DEM.tif --cost ...`` offers three costs, summed over the segments of an edge's
elevation profile (one segment per raster cell crossed, :mod:`.profiles`); a segment
has ground length ``d`` (metres, geodesic), height change ``dh`` in the direction of
travel and slope ``theta = atan(|dh| / d)``:

- ``length`` (metres): ``sum sqrt(d**2 + dh**2)``, the 3-D length;
- ``time`` (seconds): ``sum sqrt(d**2 + dh**2) / v(theta)`` with
  ``v(theta) = speed * max(MIN_SPEED_SHARE, 1 - theta / slope_limit)``: the vehicle
  slows linearly with the slope, climbing and descending alike (braking on a descent
  is as slow as pulling on a climb for a ground robot), to a tenth of its flat speed
  near its limit;
- ``energy`` (kilojoules): ``sum mass * g * (rolling * d + max(dh, 0)) / 1000``: rolling
  resistance on every metre and the potential energy of every climb, none recovered
  on a descent.  Energy depends on the direction, so an energy graph is **directed**
  (each edge gives two arcs whose costs differ).

Every cost is >= 0 and grows with the ground length, so the costs keep the shortest
path problem the thesis' solvers expect.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maneuver.errors import InputError

COST_MODELS = ("length", "time", "energy")
#: The share of its flat speed a vehicle keeps on its steepest slope.
MIN_SPEED_SHARE = 0.1
GRAVITY = 9.80665


@dataclass(frozen=True)
class Vehicle:
    """The vehicle the time and energy costs describe.

    ``speed``: flat-ground speed, m/s (default 10 m/s, 36 km/h off-road);
    ``slope_limit``: the slope (degrees) where the speed reaches its floor;
    ``mass``: kilograms; ``rolling``: the rolling-resistance coefficient (0.05: a
    tyre on a dirt track).
    """

    speed: float = 10.0
    slope_limit: float = 35.0
    mass: float = 1500.0
    rolling: float = 0.05

    def __post_init__(self) -> None:
        for name, low, high in (("speed", 0.0, 1000.0), ("slope_limit", 0.0, 90.0),
                                ("mass", 0.0, 1e7), ("rolling", 0.0, 10.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or \
                    not low < float(value) <= high:
                raise InputError(f"expected a number in ({low:g}, {high:g}]",
                                 field=f"vehicle.{name}", value=value)

    def speed_at(self, slope_deg: np.ndarray) -> np.ndarray:
        """``v(theta)`` of the module docstring, m/s."""
        share = np.maximum(MIN_SPEED_SHARE, 1.0 - np.asarray(slope_deg) / self.slope_limit)
        return self.speed * share


def check_cost(name: str, source: str | None = None) -> str:
    """``name`` when it is a cost model, else an InputError listing them."""
    if name not in COST_MODELS:
        raise InputError(f"unknown cost model; known: {', '.join(COST_MODELS)}",
                         source=source, field="cost", value=name)
    return name


def segment_costs(ground: np.ndarray, rise: np.ndarray,
                  vehicle: Vehicle) -> dict[str, np.ndarray]:
    """Per-edge sums over segments (``ground``: ``edges x 1`` segment length, ``rise``:
    ``edges x k`` height changes tail to head): length, time, energy both ways."""
    spatial = np.sqrt(ground ** 2 + rise ** 2)
    slope = np.degrees(np.arctan2(np.abs(rise), ground))
    flat_work = vehicle.mass * GRAVITY * vehicle.rolling * ground / 1000.0
    climb = vehicle.mass * GRAVITY * rise / 1000.0
    return {
        "length": spatial.sum(axis=1),
        "time": (spatial / vehicle.speed_at(slope)).sum(axis=1),
        "energy": (flat_work + np.maximum(climb, 0.0)).sum(axis=1),
        "energy_reverse": (flat_work + np.maximum(-climb, 0.0)).sum(axis=1),
    }
