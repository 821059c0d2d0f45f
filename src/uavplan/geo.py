"""WGS84 geodetic coordinates <-> a local metric frame, and distance matrices.

The local frame is East-North (x_m east, y_m north, metres) on the plane tangent to the
WGS84 ellipsoid at an origin (the depot). Positions are projected with the local radii of
curvature (meridional ``M`` and prime-vertical ``N``) at the origin latitude: over the few
kilometres a delivery drone flies, the error against a geodesic is below 0.1 %.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

WGS84_A_M = 6378137.0
"""WGS84 semi-major axis, metres."""
WGS84_F = 1.0 / 298.257223563
"""WGS84 flattening."""
_E2 = WGS84_F * (2.0 - WGS84_F)


def radii_of_curvature_m(lat_deg: float) -> tuple[float, float]:
    """Meridional and prime-vertical radii of curvature (metres) at ``lat_deg`` degrees."""
    s = math.sin(math.radians(lat_deg))
    w = math.sqrt(1.0 - _E2 * s * s)
    meridional = WGS84_A_M * (1.0 - _E2) / w**3
    prime_vertical = WGS84_A_M / w
    return meridional, prime_vertical


def to_local(
    lat_deg: float, lon_deg: float, lat0_deg: float, lon0_deg: float
) -> tuple[float, float]:
    """Project a WGS84 point (degrees) to the East-North frame at an origin.

    Returns
    -------
    (x_m, y_m): east and north offsets from the origin, metres.
    """
    m, n = radii_of_curvature_m(lat0_deg)
    x = math.radians(lon_deg - lon0_deg) * n * math.cos(math.radians(lat0_deg))
    y = math.radians(lat_deg - lat0_deg) * m
    return x, y


def to_wgs84(x_m: float, y_m: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    """Inverse of :func:`to_local`: East-North metres at an origin -> (lat, lon) degrees."""
    m, n = radii_of_curvature_m(lat0_deg)
    lat = lat0_deg + math.degrees(y_m / m)
    lon = lon0_deg + math.degrees(x_m / (n * math.cos(math.radians(lat0_deg))))
    return lat, lon


def distance_matrix_m(xy_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Euclidean distances (metres) between all rows of ``xy_m`` (shape=(N, 2), metres).

    Returns a read-only array of shape (N, N).
    """
    diff = xy_m[:, None, :] - xy_m[None, :, :]
    d: NDArray[np.float64] = np.sqrt(np.sum(diff * diff, axis=-1))
    d.setflags(write=False)
    return d
