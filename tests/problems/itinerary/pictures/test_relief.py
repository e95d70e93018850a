"""The hillshade of :mod:`maneuver.problems.itinerary.terrain.relief` against values
computed by hand: Horn's gradients on a plane are exact, so its shade is one constant."""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np
import pytest

from maneuver.problems.itinerary.terrain.relief import (
    Relief,
    hillshade,
    metres_per_degree,
    relief_png,
    scattered_relief,
)


def _hand_shade(p: float, q: float, azimuth: float = 315.0, altitude: float = 45.0) -> float:
    """The shade of the plane ``z = p * east + q * north`` (metres per metre): the cosine
    between its normal ``(-p, -q, 1)`` and the sun's direction."""
    zen = math.radians(90 - altitude)
    sun = math.radians(90 - azimuth)  # mathematical angle from the east, anticlockwise
    light = (math.sin(zen) * math.cos(sun), math.sin(zen) * math.sin(sun), math.cos(zen))
    norm = math.sqrt(p * p + q * q + 1)
    return max(0.0, (-p * light[0] - q * light[1] + light[2]) / norm)


def _plane(p: float, q: float, dx: float, dy: float, rows: int = 7, cols: int = 9
           ) -> np.ndarray:
    """Heights of the plane on a grid, row 0 north."""
    east = np.arange(cols) * dx
    north = (rows - 1 - np.arange(rows)) * dy
    return p * east[None, :] + q * north[:, None]


def test_a_plane_rising_east_has_the_hand_computed_shade():
    # slope atan(0.1), facing west; lit from the north-west at 45 degrees:
    # cos 45 cos(atan .1) + sin 45 sin(atan .1) cos 45 = 0.753349
    shade = hillshade(_plane(0.1, 0.0, 30.0, 30.0), 30.0, 30.0)
    inner = shade[1:-1, 1:-1]
    assert inner == pytest.approx(np.full(inner.shape, 0.753349), abs=1e-6)
    assert _hand_shade(0.1, 0.0) == pytest.approx(0.753349, abs=1e-6)


@pytest.mark.parametrize(("p", "q"), [(0.0, 0.0), (0.2, -0.3), (-0.5, 0.5), (1.5, 1.5),
                                      (0.05, 0.4)])
def test_planes_of_any_aspect_match_the_normal_and_the_sun(p, q):
    dx, dy = 25.0, 40.0  # unequal cells: each direction divides by its own size
    shade = hillshade(_plane(p, q, dx, dy), dx, dy)
    assert shade[1:-1, 1:-1] == pytest.approx(np.full((5, 7), _hand_shade(p, q)), abs=1e-9)


def test_a_flat_plain_is_cos_45_and_a_slope_facing_away_is_dark():
    assert hillshade(np.zeros((4, 4)), 10.0, 10.0) == pytest.approx(
        np.full((4, 4), math.cos(math.radians(45))))
    # steep ground rising to the north-west, facing south-east: turned from the sun
    steep = hillshade(_plane(-5.0, 5.0, 1.0, 1.0), 1.0, 1.0)
    assert steep[1:-1, 1:-1] == pytest.approx(0.0, abs=1e-12)


def test_degree_cells_are_metres_at_their_latitude():
    per_lon, per_lat = metres_per_degree(np.array([0.0, 60.0]))
    assert per_lon[0] == pytest.approx(111319.5, abs=1.0)
    assert per_lon[1] == pytest.approx(55800.0, rel=2e-3)
    assert per_lat[0] == pytest.approx(110574.3, abs=1.0)


def test_scattered_heights_give_a_relief_masked_outside_their_hull():
    rng = np.random.default_rng(0)
    points = rng.uniform([-97.5, 32.5], [-97.4, 32.6], size=(200, 2))
    per_lon, _ = metres_per_degree(32.55)
    heights = 0.01 * (points[:, 0] + 97.5) * per_lon  # 1 % rising east
    relief = scattered_relief(points, heights, geographic=True, max_cells=60)
    assert relief is not None and relief.source == "node elevations"
    inner = relief.shade[np.isfinite(relief.shade)]
    assert inner.size > 0.5 * relief.shade.size
    assert np.median(inner) == pytest.approx(_hand_shade(0.01, 0.0), abs=1e-3)
    assert np.isnan(relief.shade[0, 0]) or np.isnan(relief.shade[-1, -1]) \
        or np.isnan(relief.shade).any()  # a random hull never fills its box
    assert scattered_relief(points[:2], heights[:2], geographic=True) is None


def _decode_png(data: bytes) -> tuple[int, int, np.ndarray]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    at, idat, size = 8, b"", None
    while at < len(data):
        length, kind = struct.unpack(">I4s", data[at:at + 8])
        body = data[at + 8:at + 8 + length]
        assert zlib.crc32(kind + body) & 0xFFFFFFFF == struct.unpack(
            ">I", data[at + 8 + length:at + 12 + length])[0]
        if kind == b"IHDR":
            size = struct.unpack(">II", body[:8])
        elif kind == b"IDAT":
            idat += body
        at += 12 + length
    width, height = size
    raw = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(height, 1 + 2 * width)
    return width, height, raw[:, 1:].reshape(height, width, 2)


def test_the_png_is_grey_with_transparent_holes():
    shade = np.array([[0.2, 0.5, np.nan], [0.8, 0.6, 0.4]])
    relief = Relief(shade, shade, np.array([0.0, 1.0, 2.0]), np.array([1.0, 0.0]), "test")
    width, height, pixels = _decode_png(relief_png(relief))
    assert (width, height) == (3, 2)
    assert pixels[0, 2, 1] == 0 and (pixels[[0, 0, 1, 1, 1], [0, 1, 0, 1, 2], 1] == 255).all()
    grey = pixels[..., 0].astype(int)
    assert grey[1, 0] == 255 and grey[0, 0] < grey[0, 1] < grey[1, 0]
    assert relief.bounds == (-0.5, -0.5, 2.5, 1.5)
