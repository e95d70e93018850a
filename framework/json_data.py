"""JSON read as data: an object holding a key twice is refused, not silently merged.

Every file format of the project reads JSON through this hook (``json.loads(...,
object_pairs_hook=no_duplicate_keys)``), so a mission, a DTNU or a stack-like file
with a repeated key is an error naming the key rather than a file meaning less than
it says.
"""

from __future__ import annotations

from typing import Any


def no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``object_pairs_hook`` building a dict, refusing a key given twice (``ValueError``,
    which the readers turn into an ``InputError`` naming the file)."""
    result: dict[str, Any] = {}
    for key, value in pairs:
        if key in result:
            raise ValueError(f"duplicate key {key!r} in one object")
        result[key] = value
    return result
