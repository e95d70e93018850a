"""What every learned component needs installed, written once.

A component that runs a network needs torch, which the ``learn`` extra installs
(``pip install 'maneuver[learn]'``); its spec says so with ``**NEEDS_TORCH``.  This
module imports nothing, so registrations that use it stay light.
"""

from __future__ import annotations

from typing import Any

LEARN_MODULES: tuple[str, ...] = ("torch",)
LEARN_EXTRA = "learn"
#: The ``requires`` and ``extra`` of a spec of a learned component.
NEEDS_TORCH: dict[str, Any] = {"requires": LEARN_MODULES, "extra": LEARN_EXTRA}
