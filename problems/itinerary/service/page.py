"""The operator page: one HTML file shipped as package data, served at ``/``.

It holds its style and script inline and loads nothing from elsewhere, so it works on
a machine with no network (an operator in the field).  It draws the graph
from ``GET /v1/graphs/{name}``, sets the mission by clicks, and posts it to
``POST /v1/itinerary``.
"""

from __future__ import annotations

import importlib.resources
from functools import cache

PAGE = "operator.html"


@cache
def operator_page() -> str:
    """The page's HTML (read once)."""
    resource = importlib.resources.files("maneuver.problems.itinerary.service") / PAGE
    return resource.read_text(encoding="utf-8")
