"""The limits a problem's numbers are held to."""

from __future__ import annotations

MAX_SPEED_LEVELS = 64
"""Most speed levels a drone may have (v_min to v_max by the step)."""
COORD_LIMIT_M = 1e7
"""Largest local coordinate (m) a problem file may give, east or north."""
OFFSET_LIMIT_M = 5e7
"""Largest east or north offset (m) of a waypoint from the depot (above the Earth's
circumference, so any WGS84 position fits)."""
NUMBER_LIMIT = 1e12
"""Largest magnitude of any number in a problem (in its unit: kg, s, Wh, m/s, ...), so that
every time, mass and energy computed from it stays finite."""
