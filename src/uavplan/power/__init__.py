"""Power models: propulsion power as a function of carried mass and speed.

``load(name)`` returns the power model of a shipped drone profile (or of a profile JSON
path); ``load_profile(name)`` returns the whole profile (masses, battery, speed range).
"""

from __future__ import annotations

from uavplan.errors import ProfileError
from uavplan.power.models import (
    KernelPowerModel,
    PowerModel,
    physics_model,
    tabulate,
    thrust_current_model,
)
from uavplan.power.profiles import DroneProfile, load_profile, shipped_profiles


def load(name_or_path: str) -> KernelPowerModel:
    """The power model of a shipped profile by name, or of a profile JSON file by path."""
    return load_profile(name_or_path).power


__all__ = [
    "DroneProfile",
    "KernelPowerModel",
    "PowerModel",
    "ProfileError",
    "load",
    "load_profile",
    "physics_model",
    "shipped_profiles",
    "tabulate",
    "thrust_current_model",
]
