"""The HTTP service of the online phase: one FastAPI app per set of loaded graphs.

Thesis §1.1: the offline phase prepares (here: the graph files read, their shortest
paths warmed, every stack assembled, the workers started, all in
:func:`create_app`), the online phase answers each mission at once.  Endpoints:

- ``POST /v1/itinerary``: a mission -> the Result JSON plus the snapping report;
- ``GET /v1/graphs``, ``GET /v1/graphs/{name}`` (nodes and edges, for drawing),
  ``GET /v1/stacks``, ``GET /healthz``;
- ``GET /trip/v1/{profile}/{coordinates}``: OSRM's trip query shape (:mod:`.osrm`);
- ``GET /``: the operator page; ``/docs``: FastAPI's OpenAPI page.

Every refusal is JSON ``{"error", "field", "value"}`` with a 4xx status (503 when the
pool is full, 500 when a solve raised); the body size is checked before parsing.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from maneuver.problems.itinerary.service import osrm, worker
from maneuver.problems.itinerary.service.errors import RequestError
from maneuver.problems.itinerary.service.graphs import ServedGraph, load_graphs
from maneuver.problems.itinerary.service.missions import (
    Limits,
    SolveJob,
    parse_json_body,
    parse_mission,
)
from maneuver.problems.itinerary.service.page import operator_page
from maneuver.problems.itinerary.service.pool import (
    Overloaded,
    Overran,
    SolveFailed,
    SolvePool,
)
from maneuver.problems.itinerary.service.settings import Settings
from maneuver.stack import Stack

ITINERARY_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": ["start", "dest"],
    "properties": {
        "graph": {"type": "string", "description": "a graph name (GET /v1/graphs); "
                                                   "default: the first loaded"},
        "start": {"description": "a node id, or an [x, y] point ([lon, lat] on a map) that "
                                 "snaps to the nearest node"},
        "dest": {"description": "as start"},
        "mandatory": {"type": "array", "description": "node ids or points"},
        "stack": {"type": "string", "description": "a stack name (GET /v1/stacks)"},
        "time_limit": {"type": "number", "description": "seconds, at most the cap"},
    },
    "example": {"graph": "crisis", "start": 0, "dest": 9, "mandatory": [3, 5, 7]},
}


#: Seconds a request may take to send the next part of its body: a Content-Length
#: larger than the body sent would otherwise hold the connection for ever.
BODY_SECONDS = 10.0


def _declared_size(declared: str, limit: int) -> int:
    """The ``Content-Length`` a parser let through, checked as the service reads it:
    decimal digits only (``int`` would also take ``+5``, ``1_0`` or other scripts'
    digits), at most ``limit``."""
    if not (declared.isascii() and declared.strip().isdigit()):
        raise RequestError(400, "must be a non-negative integer: the size of the body in "
                                "bytes", "Content-Length", declared)
    size = int(declared)
    if size > limit:
        raise RequestError(413, f"the body is larger than the server's limit of "
                                f"{limit} bytes", "body", size)
    return size


async def read_body(request: Request, limit: int) -> bytes:
    """The body, refused (413) when its declared or streamed size exceeds ``limit``:
    checked before anything is parsed, and without reading more than ``limit + 1``
    chunk's worth of bytes.  A body that stops short of its ``Content-Length`` is a
    408 after :data:`BODY_SECONDS` without data (or nothing, the client gone)."""
    declared = request.headers.get("content-length")
    size = None if declared is None else _declared_size(declared, limit)
    chunks = []
    total = 0
    while True:
        try:
            message = await asyncio.wait_for(request.receive(), BODY_SECONDS)
        except TimeoutError:
            raise RequestError(408, f"the body stopped at {total} bytes, short of its "
                                    f"Content-Length, for {BODY_SECONDS:g} s",
                               "Content-Length", declared) from None
        if message["type"] == "http.disconnect":
            raise RequestError(400, f"the connection closed after {total} bytes of the "
                                    "body, short of its Content-Length", "Content-Length",
                               declared)
        chunk = message.get("body", b"")
        total += len(chunk)
        if total > limit:
            raise RequestError(413, f"the body is larger than the server's limit of "
                                    f"{limit} bytes", "body", f"more than {limit} bytes")
        chunks.append(chunk)
        if not message.get("more_body", False):
            break
    if size is not None and total != size:  # a parser frames the body by its length
        raise RequestError(400, f"the body has {total} bytes", "Content-Length", declared)
    return b"".join(chunks)


class Service:
    """What the endpoints share: graphs, stacks, limits and the pool."""

    def __init__(self, settings: Settings, graphs: dict[str, ServedGraph],
                 stacks: dict[str, Stack]) -> None:
        self.settings = settings
        self.graphs = graphs
        self.stacks = stacks
        self.limits = Limits(settings.max_mandatory, float(settings.max_time_limit),
                             tuple(settings.stacks))
        self.pool = SolvePool(settings.pool, settings.workers, settings.capacity,
                              {name: served.graph for name, served in graphs.items()},
                              tuple(settings.stacks))

    async def solve(self, job: SolveJob) -> dict[str, Any]:
        """Solve in the pool; the answer with the service's timings."""
        queued = time.monotonic()
        try:
            answer = await self.pool.solve(job)
        except Overloaded as exc:
            raise RequestError(503, str(exc), None, self.pool.in_flight,
                               osrm_code="Overloaded") from None
        except Overran as exc:
            raise RequestError(504, str(exc), "time_limit", job.time_limit,
                               osrm_code="InternalError") from None
        except SolveFailed as exc:
            raise RequestError(500, f"the solve failed: {exc}", None, None,
                               osrm_code="InternalError") from None
        result = answer["result"]
        if "input_error" in result:
            refused = result["input_error"]
            raise RequestError(400, refused["error"], refused["field"], refused["value"])
        result["graph"] = job.graph
        result["stack"] = job.stack
        result["service"] = {"queue_seconds": max(0.0, answer["started"] - queued),
                             "solve_seconds": answer["finished"] - answer["started"]}
        return result


def _error_response(exc: RequestError, osrm_shape: bool = False) -> JSONResponse:
    headers = {"Retry-After": "1"} if exc.status == 503 else {}
    if exc.field == "Content-Length":  # the framing is lost: the next bytes are no request
        headers["Connection"] = "close"
    return JSONResponse(exc.osrm_body() if osrm_shape else exc.body(), status_code=exc.status,
                        headers=headers)


def _itinerary_stacks(settings: Settings) -> dict[str, Stack]:
    """Every stack the settings name, assembled once; each must solve itineraries."""
    stacks = worker.assemble_stacks(tuple(settings.stacks))
    for name, stack in stacks.items():
        if stack.config.problem != "itinerary":
            from maneuver.errors import ConfigError

            raise ConfigError(f"stack of problem {stack.config.problem!r}; the service "
                              "solves itineraries", source="maneuver serve",
                              field="--stack", value=name)
    return stacks


def create_app(settings: Settings, graphs: dict[str, ServedGraph] | None = None) -> FastAPI:
    """Load the graphs (unless given, already warmed), assemble the stacks, start the
    pool, and return the app.  Raises ConfigError (or InputError for a bad graph
    file) before anything is served."""
    if graphs is None:
        graphs = load_graphs(settings.graphs, settings.weight)
    service = Service(settings, graphs, _itinerary_stacks(settings))

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        yield
        service.pool.close()

    app = FastAPI(title="maneuver itinerary service", lifespan=lifespan,
                  description="The online phase (thesis §1.1): shortest walks through "
                              "mandatory nodes, proven optimal by the default stack.")
    app.state.service = service
    _add_error_handlers(app)
    _add_listing_routes(app, service)
    _add_itinerary_route(app, service)
    _add_trip_route(app, service)
    return app


def _add_error_handlers(app: FastAPI) -> None:
    """Every refusal as JSON ``{"error", "field", "value"}`` (OSRM's shape under
    ``/trip/``), never an HTML page or a traceback."""

    @app.exception_handler(RequestError)
    async def request_error(request: Request, exc: RequestError) -> JSONResponse:
        return _error_response(exc, request.url.path.startswith("/trip/"))

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        return JSONResponse({"error": str(exc.detail), "field": "path",
                             "value": request.url.path}, status_code=exc.status_code)

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        first = exc.errors()[0] if exc.errors() else {}
        field = ".".join(str(p) for p in first.get("loc", ())[1:]) or None
        return JSONResponse({"error": first.get("msg", "invalid request"), "field": field,
                             "value": json_value(first.get("input"))}, status_code=400)

    @app.exception_handler(Exception)
    async def crashed(request: Request, exc: Exception) -> JSONResponse:
        return JSONResponse({"error": f"internal error: {type(exc).__name__}", "field": None,
                             "value": None}, status_code=500)


def _add_listing_routes(app: FastAPI, service: Service) -> None:
    """What a client reads before it asks: the operator page, liveness, the loaded
    graphs (one with its nodes and edges, for drawing) and the stacks."""
    graphs = service.graphs

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    async def page() -> HTMLResponse:
        return HTMLResponse(operator_page())

    @app.get("/healthz", summary="liveness and pool counters")
    async def healthz() -> dict[str, Any]:
        return {"status": "ok", "graphs": len(graphs), **service.pool.stats()}

    @app.get("/v1/graphs", summary="the loaded graphs")
    async def list_graphs() -> list[dict[str, Any]]:
        return [served.summary() for served in graphs.values()]

    @app.get("/v1/graphs/{name}", summary="one graph's nodes (with positions) and edges")
    async def graph_detail(name: str) -> dict[str, Any]:
        if name not in graphs:
            raise RequestError(404, f"unknown graph; loaded: {', '.join(graphs)}", "name",
                               name)
        served = graphs[name]
        drawing = served.drawing()
        detail = {**served.summary(), "nodes": drawing["nodes_list"],
                  "edges": drawing["edges_list"]}
        if "terrain_data" in drawing:
            detail["terrain_data"] = drawing["terrain_data"]
        return detail

    @app.get("/v1/graphs/{name}/relief.png", summary="a terrain graph's hillshade (PNG; "
             "its lon/lat bounds in the graph's terrain_data and the X-Relief-Bounds header)",
             response_class=Response)
    async def graph_relief(name: str) -> Response:
        if name not in graphs:
            raise RequestError(404, f"unknown graph; loaded: {', '.join(graphs)}", "name",
                               name)
        served = graphs[name]
        png = served.relief_png
        if png is None:
            raise RequestError(404, "the graph has no elevations: no relief to draw",
                               "name", name)
        bounds = ",".join(f"{v:.7f}" for v in served.relief.bounds)
        return Response(png, media_type="image/png",
                        headers={"X-Relief-Bounds": bounds,
                                 "Cache-Control": "max-age=3600"})

    @app.get("/v1/stacks", summary="the stacks a request may name (the first is the default)")
    async def list_stacks() -> list[dict[str, Any]]:
        return [{"name": name, "solver": stack.solver_spec.name,
                 "summary": stack.config.description or stack.solver_spec.summary,
                 "exact": bool(stack.solver_spec.exact), "default": i == 0}
                for i, (name, stack) in enumerate(service.stacks.items())]


def _add_itinerary_route(app: FastAPI, service: Service) -> None:
    """``POST /v1/itinerary``: the mission JSON (its size checked before parsing) ->
    the Result JSON plus the snapping report."""

    @app.post("/v1/itinerary", summary="solve a mission",
              openapi_extra={"requestBody": {"required": True, "content": {
                  "application/json": {"schema": ITINERARY_SCHEMA}}}})
    async def itinerary(request: Request) -> JSONResponse:
        raw = await read_body(request, service.settings.max_body_bytes)
        job, report = parse_mission(parse_json_body(raw), service.graphs, service.limits)
        result = await service.solve(job)
        result["snapping"] = report
        return JSONResponse(result)


def _add_trip_route(app: FastAPI, service: Service) -> None:
    """``GET /trip/v1/{profile}/{coordinates}``: OSRM's trip query shape (:mod:`.osrm`)."""

    @app.get("/trip/v1/{profile}/{coordinates}", summary="OSRM's trip query shape")
    async def trip(request: Request, profile: str, coordinates: str,
                   graph: str | None = None) -> JSONResponse:
        options = osrm.check_options(dict(request.query_params))
        graphs = service.graphs
        name = graph if graph is not None else next(iter(graphs))
        if name not in graphs:
            raise RequestError(400, f"unknown graph; loaded: {', '.join(graphs)}", "graph",
                               name, osrm_code="InvalidOptions")
        points = osrm.parse_coordinates(coordinates)
        max_mandatory = service.settings.max_mandatory
        if len(points) - 2 > max_mandatory:
            raise RequestError(400, f"{len(points)} coordinates, above the server's cap of "
                                    f"{max_mandatory + 2}", "coordinates",
                               len(points), osrm_code="TooBig")
        job, report = _trip_job(service, name, points)
        terminals = [entry["node"] for entry in report]
        answer = await service.solve(job)
        if answer["status"] not in ("optimal", "feasible"):
            raise RequestError(400, f"no trip: {answer.get('message') or answer['status']}",
                               "coordinates", coordinates, osrm_code="NoTrips")
        response = osrm.trip_response(graphs[name], answer, terminals, report, options)
        response["trips"][0]["service"] = answer["service"]
        return JSONResponse(response)


def _trip_job(service: Service, name: str,
              points: list[list[float]]) -> tuple[SolveJob, list[dict[str, Any]]]:
    """The mission of an OSRM trip (first point the start, last the destination) and
    its snapping report in the order of the points; points that snap to one node are
    one mandatory node."""
    body = {"graph": name, "start": points[0], "dest": points[-1],
            "mandatory": points[1:-1]}
    try:
        job, report = parse_mission(body, service.graphs, service.limits)
    except RequestError as exc:
        if not str(exc.field).startswith("mandatory[") or "duplicate" not in exc.message:
            raise
        job, report = _deduplicated(body, service.graphs, service)
    by_field = {entry["field"]: entry for entry in report}
    report = [by_field["start"],
              *(by_field[f"mandatory[{i}]"] for i in range(len(points) - 2)),
              by_field["dest"]]
    return job, report


def _deduplicated(body: dict[str, Any], graphs: dict[str, ServedGraph],
                  service: Service) -> tuple[SolveJob, list[dict[str, Any]]]:
    """OSRM points that snap to one node are one mandatory node (the report keeps every
    point)."""
    job, report = parse_mission({**body, "mandatory": []}, graphs, service.limits)
    served = graphs[body["graph"]]
    nodes: list[Any] = []
    for i, point in enumerate(body["mandatory"]):
        snap = served.snapper.snap((point[0], point[1]))
        report.append({"field": f"mandatory[{i}]", "point": point, "node": snap.node,
                       "distance": float(snap.distance)})
        if snap.node not in nodes:
            nodes.append(snap.node)
    return job._replace(mandatory=tuple(nodes)), report


def json_value(value: Any) -> Any:
    """A validation error's input, JSON-safe."""
    from maneuver.problems.itinerary.service.errors import json_safe

    return json_safe(value)
