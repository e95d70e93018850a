"""The HTTP protocol of the service: uvicorn's, refusing a malformed request in JSON.

uvicorn's parsers (httptools, h11) refuse a request they cannot frame (a
``Content-Length`` that is not one non-negative integer, a broken request line) before
the app sees it, with a ``text/plain`` 400.  A client of the service is a program that
parses ``{"error", "field", "value"}`` (:mod:`.errors`), so these refusals get that
shape too, naming ``Content-Length`` and the value sent when that header is at fault.
The subclass only replaces the answer; parsing stays uvicorn's.
"""

from __future__ import annotations

import asyncio
import json
import re
from typing import Any

from maneuver.problems.itinerary.service.errors import RequestError

#: Bytes of the latest data a connection keeps to name the header a parser refused.
RECENT_BYTES = 16 * 1024
_CONTENT_LENGTH = re.compile(rb"^content-length[ \t]*:[ \t]*(.*?)[ \t]*\r?$",
                             re.IGNORECASE | re.MULTILINE)
_VALID_LENGTH = re.compile(rb"[0-9]{1,18}")


def framing_error(recent: bytes) -> RequestError:
    """What was wrong with the request whose head ends ``recent``: its
    ``Content-Length`` when one is not a plain decimal integer or is given with
    several values, else the request as a whole."""
    found: list[bytes] = []
    for part in reversed(recent.split(b"\r\n\r\n")):  # the latest head naming one
        found = _CONTENT_LENGTH.findall(part)
        if found:
            break
    values = [v.decode("latin-1") for v in found]
    bad = [v for v in values if not _VALID_LENGTH.fullmatch(v.encode("latin-1"))]
    if bad:
        return RequestError(400, "must be a non-negative integer: the size of the body "
                                 "in bytes", "Content-Length", bad[-1])
    if len(values) > 1:
        return RequestError(400, "given more than once", "Content-Length", values)
    return RequestError(400, "invalid HTTP request: a malformed request line, header or "
                             "chunked body, or bytes past the body its Content-Length "
                             "announces")


class JsonErrors:
    """Mixin over a uvicorn HTTP protocol: the parser's 400 as the service's JSON."""

    transport: asyncio.Transport
    server_state: Any
    _recent: bytes = b""

    def data_received(self, data: bytes) -> None:
        """Keep the latest bytes (to name the header at fault), then parse as uvicorn
        does."""
        self._recent = (self._recent + data)[-RECENT_BYTES:]
        super().data_received(data)  # type: ignore[misc]

    def send_400_response(self, msg: str) -> None:
        """Answer 400 with ``{"error", "field", "value"}`` and close the connection."""
        body = json.dumps(framing_error(self._recent).body()).encode()
        lines = [b"HTTP/1.1 400 Bad Request\r\n"]
        for name, value in self.server_state.default_headers:
            lines.append(name + b": " + value + b"\r\n")
        lines += [b"content-type: application/json\r\n",
                  b"content-length: " + str(len(body)).encode("ascii") + b"\r\n",
                  b"connection: close\r\n\r\n", body]
        self.transport.write(b"".join(lines))
        self.transport.close()


def json_error_protocol(kind: str = "auto") -> type[asyncio.Protocol]:
    """uvicorn's HTTP protocol ``kind`` (``auto``: httptools when installed, else
    h11) with :class:`JsonErrors` over it, for ``uvicorn.Config(http=...)``."""
    if kind == "h11":
        from uvicorn.protocols.http.h11_impl import H11Protocol as base
    elif kind == "httptools":
        from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol as base
    elif kind == "auto":
        from uvicorn.protocols.http.auto import AutoHTTPProtocol as base
    else:
        raise ValueError(f"HTTP protocol kind must be auto, h11 or httptools, not {kind!r}")
    return type(f"Json{base.__name__}", (JsonErrors, base), {})
