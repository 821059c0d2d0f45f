"""A firmware parameter as documented: default, unit, meaning, source."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FirmwareParam:
    """One autopilot parameter, in the firmware's own units.

    Attributes
    ----------
    name: the parameter's name on the autopilot (e.g. ``WPNAV_ACCEL``).
    default: its default value for a multicopter (firmware units).
    unit: the firmware's unit (``cm/s``, ``m/s^2``, ``ms``, ...).
    meaning: what it sets, in a few words.
    source: where its meaning and default are documented.
    """

    name: str
    default: float
    unit: str
    meaning: str
    source: str
