"""The FIFO window of the policy gradient (thesis §4.3.2, Algorithm 3, lines 12-13):
(sub-instance, next node) pairs of the better converged order of each instance,
the oldest dropped once ``capacity`` pairs are held.

Why bit-packed masks: on 1000 nodes a pair's remaining set is 1000 booleans; packed it
is 125 bytes, so the thesis' window of 50k pairs holds in about 6 MB and is written
beside the checkpoint as plain arrays (``model.window.npz``, read with
``allow_pickle=False``) each time the run saves.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.errors import InputError
from maneuver.plugins.learning.atomic import write_atomically

__all__ = ["WINDOW_FORMAT", "PairWindow", "decompose", "window_path"]

WINDOW_FORMAT = "maneuver-itinerary-pg-window"


def window_path(checkpoint: str | os.PathLike[str]) -> Path:
    """The window file of ``checkpoint``: ``model.pt`` -> ``model.window.npz``."""
    path = Path(checkpoint)
    return path.with_name(f"{path.stem}.window.npz")


class PairWindow:
    """A FIFO window of (sub-instance, next node) pairs of one graph: a ring buffer
    of ``capacity`` pairs (``current``, ``dest``, ``label`` and the remaining mask,
    bit-packed: 125 bytes a pair on 1000 nodes).  ``added`` counts every pair ever
    added; ``head`` is the slot of the next write (the oldest pair once full)."""

    def __init__(self, capacity: int, n: int) -> None:
        if capacity < 1 or n < 1:
            raise ValueError("capacity and n must be >= 1")
        self.capacity, self.n = int(capacity), int(n)
        self.current = np.zeros(capacity, np.int32)
        self.dest = np.zeros(capacity, np.int32)
        self.label = np.zeros(capacity, np.int32)
        self.masks = np.zeros((capacity, (n + 7) // 8), np.uint8)
        self.size = 0
        self.head = 0
        self.added = 0

    def __len__(self) -> int:
        return self.size

    def add(self, current: np.ndarray, dest: np.ndarray, masks: np.ndarray,
            labels: np.ndarray) -> None:
        """Append pairs (bool ``masks`` ``(P, n)``), dropping the oldest when full."""
        count = int(np.asarray(labels).size)
        if count == 0:
            return
        keep = slice(max(0, count - self.capacity), count)  # more than fits: the last
        packed = np.packbits(np.asarray(masks, dtype=bool)[keep], axis=1)
        slots = (self.head + np.arange(packed.shape[0])) % self.capacity
        self.current[slots] = np.asarray(current)[keep]
        self.dest[slots] = np.asarray(dest)[keep]
        self.label[slots] = np.asarray(labels)[keep]
        self.masks[slots] = packed
        self.head = int((self.head + packed.shape[0]) % self.capacity)
        self.added += count
        self.size = min(self.capacity, self.size + count)

    def oldest_first(self) -> np.ndarray:
        """Slots of the pairs held, oldest first."""
        if self.size < self.capacity:
            return np.arange(self.size)
        return (self.head + np.arange(self.capacity)) % self.capacity

    def pairs(self, slots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                np.ndarray]:
        """``(current, dest, masks bool (B, n), labels)`` of the pairs at ``slots``."""
        masks = np.unpackbits(self.masks[slots], axis=1, count=self.n).astype(bool)
        return (self.current[slots].astype(np.int64), self.dest[slots].astype(np.int64),
                masks, self.label[slots].astype(np.int64))

    def sample(self, rng: np.random.Generator, batch: int) -> np.ndarray:
        """Slots of a uniform batch (without replacement; all pairs when fewer)."""
        if self.size <= batch:
            return np.arange(self.size)
        return rng.choice(self.size, size=batch, replace=False)

    def save(self, path: Path) -> Path:
        """Write the window (held pairs, oldest first) as plain arrays, atomically."""
        slots = self.oldest_first()

        def write(stream: Any) -> None:
            np.savez(stream, format=np.array(WINDOW_FORMAT),
                     capacity=np.int64(self.capacity), n=np.int64(self.n),
                     added=np.int64(self.added), current=self.current[slots],
                     dest=self.dest[slots], label=self.label[slots],
                     masks=self.masks[slots])

        return write_atomically(path, write)

    @classmethod
    def load(cls, path: Path, *, capacity: int, n: int) -> PairWindow:
        """Read a window written by :meth:`save` (``allow_pickle=False``), checked
        against the run's ``capacity`` and the graph's ``n``."""
        source = str(path)
        if not path.is_file():
            raise InputError("no window file beside the resume file", source=source)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
        except Exception as exc:  # any unreadable file is one message
            text = " ".join(str(exc).split())[:200]
            raise InputError(f"not a readable window file ({text})", source=source) from None
        if str(arrays.get("format", "")) != WINDOW_FORMAT:
            raise InputError("not a policy-gradient window file", source=source,
                             field="format")
        for key, expected in (("capacity", capacity), ("n", n)):
            if int(arrays[key]) != expected:
                raise InputError(f"the window was written with {key} {int(arrays[key])}, "
                                 f"this run has {expected}", source=source, field=key)
        count = int(arrays["label"].size)
        if count > capacity or arrays["masks"].shape != (count, (n + 7) // 8):
            raise InputError("the window's arrays do not fit its capacity and graph",
                             source=source, field="masks")
        window = cls(capacity, n)
        window.current[:count] = arrays["current"]
        window.dest[:count] = arrays["dest"]
        window.label[:count] = arrays["label"]
        window.masks[:count] = arrays["masks"]
        window.size, window.head = count, count % capacity
        window.added = int(arrays["added"])
        return window


def decompose(start: int, dest: int, order: np.ndarray,
              n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The (sub-instance, next node) pairs of ``order`` (node indices) from ``start``:
    pair ``i`` is ``(order[i-1] or start, dest, order[i:]) -> order[i]``; the last
    (one choice) is left out.  Returns ``(current, dest, masks (P, n), labels)``."""
    order = np.asarray(order, dtype=np.int64)
    count = max(0, order.size - 1)
    current = np.concatenate([[start], order[:-1]])[:count].astype(np.int64)
    masks = np.zeros((count, n), dtype=bool)
    for i in range(count):
        masks[i, order[i:]] = True
    return current, np.full(count, dest, np.int64), masks, order[:count].copy()
