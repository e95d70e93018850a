"""Multi-criteria missions: an itinerary mission on a terrain under a weather (thesis
§5.2.3), and their JSON file (docs/file-formats.md, "Multi-criteria missions").

Why a file of its own rather than the itinerary's mission file: the planner needs the
terrain's edge attributes (slope; the simulator also reads the hidden traits) and the
weather of the drive, which the itinerary's format does not carry.  The terrain is
given by a file path (relative to the mission file), inline node-link data, or the
parameters of the generator, so that a mission is reproducible from its file alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.problems.itinerary.constraints import (
    CONSTRAINT_KEYS,
    NO_CONSTRAINTS,
    RouteConstraints,
)
from maneuver.problems.itinerary.formats.io import instance_from_dict
from maneuver.problems.itinerary.formats.json_files import read_json_file
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.multicriteria.terrain import (
    DEFAULT_SIDE,
    Terrain,
    generate_terrain,
    read_terrain,
    side_problem,
    terrain_from_node_link,
)
from maneuver.problems.multicriteria.weather import Weather

KEYS = ("terrain", "seed", "weather", "start", "dest", "mandatory", "name",
        *CONSTRAINT_KEYS)
REQUIRED = ("terrain", "weather", "start", "dest")
GENERATE_KEYS = ("nodes", "seed", "side")


@dataclass(frozen=True, eq=False)
class MulticriteriaMission:
    """``mission`` (start, dest, mandatory nodes) on ``terrain.graph``, driven under
    ``weather``.  ``source`` names the file it came from (messages)."""

    mission: Mission
    terrain: Terrain
    weather: Weather
    source: str | None = None

    @classmethod
    def create(cls, terrain: Terrain, weather: Weather, start: Any, dest: Any,
               mandatory: Any = (), source: str | None = None,
               constraints: RouteConstraints = NO_CONSTRAINTS) -> MulticriteriaMission:
        """Validate the nodes (and the route constraints) against the terrain and build."""
        mission = Mission.create(terrain.graph, start, dest, list(mandatory), source=source,
                                 constraints=constraints)
        return cls(mission, terrain, weather, source)


def mission_features(instance: MulticriteriaMission) -> tuple[str, ...]:
    """The problem's ``instance_features``: the route constraints of its itinerary."""
    return instance.mission.features()


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _generated(spec: Any, source: str | None) -> Terrain:
    """A terrain from ``{"nodes": n, "seed": s, "side": metres}``."""
    if not isinstance(spec, dict):
        raise InputError("expected an object with nodes, seed and side", source=source,
                         field="terrain.generate", value=type(spec).__name__)
    unknown = sorted(str(k) for k in spec if k not in GENERATE_KEYS)
    if unknown:
        raise InputError(f"unknown key; known: {', '.join(GENERATE_KEYS)}", source=source,
                         field=f"terrain.generate.{unknown[0]}")
    nodes = spec.get("nodes")
    if not _is_int(nodes) or nodes < 3:
        raise InputError("expected an integer of at least 3", source=source,
                         field="terrain.generate.nodes", value=nodes)
    seed = spec.get("seed", 0)
    if not _is_int(seed) or seed < 0:
        raise InputError("expected a non-negative integer", source=source,
                         field="terrain.generate.seed", value=seed)
    side = spec.get("side", DEFAULT_SIDE)
    problem = side_problem(side)
    if problem is not None:
        raise InputError(problem, source=source, field="terrain.generate.side",
                         value=side)
    return generate_terrain(nodes, seed, side=float(side))


def _terrain(value: Any, seed: int, source: str | None, folder: Path | None) -> Terrain:
    if isinstance(value, str):
        path = Path(value)
        if not path.is_absolute() and folder is not None:
            path = folder / path
        return read_terrain(path, seed)
    if isinstance(value, dict) and "generate" in value:
        if len(value) != 1:
            raise InputError("a generated terrain holds only 'generate'", source=source,
                             field="terrain", value=sorted(value))
        return _generated(value["generate"], source)
    if isinstance(value, dict):
        return terrain_from_node_link(value, seed, source=source)
    raise InputError("expected a terrain file name, node-link data or "
                     "{\"generate\": {...}}", source=source, field="terrain",
                     value=type(value).__name__)


def mission_from_dict(data: Any, source: str | None = None,
                      folder: Path | None = None) -> MulticriteriaMission:
    """A multi-criteria mission from the file's object (module docstring); ``folder``:
    where a terrain file name is resolved (the mission file's folder)."""
    if not isinstance(data, dict):
        raise InputError("a multi-criteria mission must be a JSON object", source=source,
                         value=type(data).__name__)
    for key in data:
        if key not in KEYS:
            raise InputError(f"unknown key in a multi-criteria mission; known: "
                             f"{', '.join(KEYS)}", source=source, field=str(key))
    for key in REQUIRED:
        if key not in data:
            raise InputError("missing field", source=source, field=key)
    seed = data.get("seed", 0)
    if not _is_int(seed) or seed < 0:
        raise InputError("expected a non-negative integer", source=source, field="seed",
                         value=seed)
    terrain = _terrain(data["terrain"], seed, source, folder)
    weather = Weather.from_mapping(data["weather"], source=source)
    itinerary = {"start": data["start"], "dest": data["dest"],
                 "mandatory": data.get("mandatory", [])}
    for key in ("name", *CONSTRAINT_KEYS):
        if key in data:
            itinerary[key] = data[key]
    mission = instance_from_dict(itinerary, terrain.graph, source)
    return MulticriteriaMission(mission, terrain, weather, source)


def read_multicriteria_mission(path: str | Path) -> MulticriteriaMission:
    """Read a multi-criteria mission file."""
    file = Path(path)
    return mission_from_dict(read_json_file(file), str(file), folder=file.parent)
