"""Where the arena sits on the earth: arena metres <-> geodetic degrees about the scenario's home.

Both dynamics backends and every sink that needs latitude, longitude or altitude (MAVLink, rerun)
use this one mapping. Convention: the arena's x axis points east, y north, and its origin
(x = 0, y = 0) is the scenario's ``home`` (latitude, longitude); the UAVs fly at ``home.altitude_m``.
The mapping is a flat earth about home, with the WGS-84 radii of curvature at the home latitude:
over a 1 km arena its error is far below a millimetre. Arena headings are counter-clockwise from
+x (east); compass headings (JSBSim's psi, MAVLink's heading) clockwise from north.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_A = 6378137.0  # WGS-84 semi-major axis, m
EARTH_E2 = 6.69437999014e-3  # WGS-84 first eccentricity squared


def radii_of_curvature(lat_deg: float) -> tuple[float, float]:
    """Meridian and prime-vertical radii (m) at a latitude: metres per radian north and east."""
    s = math.sin(math.radians(lat_deg))
    w = math.sqrt(1.0 - EARTH_E2 * s * s)
    return EARTH_A * (1.0 - EARTH_E2) / w**3, EARTH_A / w


def compass_heading_deg(arena_heading_deg: float) -> float:
    """Clockwise from north in [0, 360) from an arena heading (counter-clockwise from east)."""
    return (90.0 - arena_heading_deg) % 360.0


@dataclass(frozen=True)
class ArenaFrame:
    """Flat-earth mapping between arena metres (x east, y north) and geodetic degrees about home.

    Works on floats and on numpy arrays alike.
    """

    lat0: float
    lon0: float
    altitude_m: float  # the flight altitude above sea level

    @classmethod
    def from_home(cls, home) -> "ArenaFrame":
        """The frame of a scenario's ``home`` (``lat_deg``, ``lon_deg``, ``altitude_m``)."""
        return cls(home.lat_deg, home.lon_deg, home.altitude_m)

    def __post_init__(self) -> None:
        meridian, normal = radii_of_curvature(self.lat0)
        # (north, east) metres per degree of latitude and of longitude at home
        object.__setattr__(self, "metres_per_deg", (math.radians(1.0) * meridian,
                                                    math.radians(1.0) * normal * math.cos(math.radians(self.lat0))))

    def to_geodetic(self, x, y):
        """(latitude, longitude) in degrees of arena (x, y) in metres."""
        north, east = self.metres_per_deg
        return self.lat0 + y / north, self.lon0 + x / east

    def to_arena(self, lat, lon):
        """Arena (x, y) in metres of (latitude, longitude) in degrees."""
        north, east = self.metres_per_deg
        return (lon - self.lon0) * east, (lat - self.lat0) * north
