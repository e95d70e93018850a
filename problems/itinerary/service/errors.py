"""The error a request gets: an HTTP status and ``{"error", "field", "value"}``.

A client of the online phase is a program (a vehicle, an operator's page): it must
be told which field of its request is wrong and what it sent, in a shape it can
parse, never a traceback.  The value is echoed back in JSON-safe, shortened form.
"""

from __future__ import annotations

import math
from typing import Any

from maneuver.errors import short_int

MAX_VALUE_CHARS = 120


def json_safe(value: Any) -> Any:
    """``value`` if it is small plain JSON, else a shortened ``repr``."""
    if isinstance(value, int) and not isinstance(value, bool):
        return short_int(value)  # as the CLI's messages write it
    if value is None or isinstance(value, bool | str):
        return value if not isinstance(value, str) or len(value) <= MAX_VALUE_CHARS \
            else value[:MAX_VALUE_CHARS - 3] + "..."
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, list | tuple) and len(value) <= 8 and all(
            v is None or isinstance(v, bool | int | str | float) for v in value):
        return [json_safe(v) for v in value]
    text = repr(value)
    return text if len(text) <= MAX_VALUE_CHARS else text[:MAX_VALUE_CHARS - 3] + "..."


class RequestError(Exception):
    """A request the service refuses: ``status`` (4xx, 5xx), a one-line message, the
    field at fault (``None`` for the whole request) and the value it held."""

    def __init__(self, status: int, message: str, field: str | None = None,
                 value: Any = None, *, osrm_code: str = "InvalidQuery") -> None:
        super().__init__(message)
        self.status = status
        self.message = message
        self.field = field
        self.value = value
        self.osrm_code = osrm_code

    def body(self) -> dict[str, Any]:
        """The JSON body of the answer."""
        return {"error": self.message, "field": json_safe(self.field),
                "value": json_safe(self.value)}

    def osrm_body(self) -> dict[str, Any]:
        """OSRM's error shape (``code``, ``message``) with our field and value beside."""
        return {"code": self.osrm_code, "message": self.message,
                "field": json_safe(self.field), "value": json_safe(self.value)}
