"""Simulation traces: thrust per motor, as a fraction of its maximum, in steady cruise.

The paper flew simulated drones at varied payload and speed and recorded the thrust each
motor needed. This module does the same with RotorPy (``pip install 'uavplan[sim]'``), a
multirotor simulator with rotor dynamics and aerodynamics (Folk et al., "RotorPy: a
Python-based multirotor simulator with aerodynamics for education and research", 2023):
for each (speed, payload) it flies a straight level leg at constant speed with RotorPy's
geometric SE(3) controller, lets the transient settle, and averages each rotor's thrust
``k_eta omega^2`` over the cruise phase, divided by the rotor's maximum ``k_eta omega_max^2``.

Two vehicles (:data:`VEHICLES`):

- ``crazyflie``: RotorPy's shipped Crazyflie 2.0 parameters, plus a body drag coefficient
  (RotorPy ships zero parasitic drag, which would hide the speed effect);
- ``quad-1kg``: the paper's 1.0 kg evaluation vehicle, with the same rotor count, maximum
  thrust (4 x 6.5 N) and body drag area (0.03 m^2) as the ``quad-1kg`` physics profile.

Carried parcels add mass (inertia scaled with it) and frontal area, as in the physics model:
a cube of density ``PARCEL_DENSITY_KGM3`` with drag coefficient ``PARCEL_CD``.

Every vehicle parameter is listed with its unit and source in :data:`VEHICLE_SOURCES`.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavplan.errors import OptionError, require

AIR_DENSITY_KGM3 = 1.225
"""ISA sea-level air density (kg/m^3)."""
PARCEL_DENSITY_KGM3 = 167.0
"""Parcel density (kg/m^3): IATA volumetric factor 6000 cm^3/kg, as in the quad-1kg profile."""
PARCEL_CD = 1.05
"""Drag coefficient of a cube face-on (Hoerner 1965)."""

TRACE_COLUMNS = (
    "vehicle",
    "empty_mass_kg",
    "payload_kg",
    "mass_kg",
    "speed_ms",
    "mean_speed_ms",
    "thrust_fraction",
    "thrust_fraction_m1",
    "thrust_fraction_m2",
    "thrust_fraction_m3",
    "thrust_fraction_m4",
    "thrust_n",
    "max_thrust_n",
    "samples",
)


def _crazyflie_params() -> dict[str, Any]:
    from rotorpy.vehicles.crazyflie_params import quad_params

    params = dict(quad_params)
    # Body drag: 0.5 rho Cd A with frontal area ~ 0.0025 m^2 (92 mm x 29 mm incl. motors and
    # battery) and Cd ~ 1.0 (bluff body): c_D = 0.5 * 1.225 * 1.0 * 0.0025 = 1.53e-3.
    params["c_Dx"] = 1.53e-3
    params["c_Dy"] = 1.53e-3
    params["c_Dz"] = 3.0e-3
    return params


def _quad_1kg_params() -> dict[str, Any]:
    from rotorpy.vehicles.crazyflie_params import quad_params as cf

    d = 0.2  # arm length (m)
    k_eta = 6.5e-6  # N/(rad/s)^2: 6.5 N per rotor at 1000 rad/s
    omega_max = 1000.0
    hover_omega = math.sqrt(1.0 * 9.81 / 4.0 / k_eta)
    cf_hover_omega = math.sqrt(cf["mass"] * 9.81 / 4.0 / cf["k_eta"])
    # Rotor drag per unit thrust at hover kept equal to RotorPy's Crazyflie (Forster 2015).
    drag_per_thrust = cf["k_d"] / (cf["k_eta"] * cf_hover_omega)
    inflow_per_thrust = cf["k_z"] / (cf["k_eta"] * cf_hover_omega)
    c_d = 0.5 * AIR_DENSITY_KGM3 * 0.03  # body drag area 0.03 m^2, as in quad-1kg
    r = d * 0.70710678118
    return {
        "mass": 1.0,
        "Ixx": 0.011,
        "Iyy": 0.011,
        "Izz": 0.021,
        "Ixy": 0.0,
        "Iyz": 0.0,
        "Ixz": 0.0,
        "num_rotors": 4,
        "rotor_pos": {
            "r1": np.array([r, r, 0.0]),
            "r2": np.array([r, -r, 0.0]),
            "r3": np.array([-r, -r, 0.0]),
            "r4": np.array([-r, r, 0.0]),
        },
        "rotor_directions": np.array([1, -1, 1, -1]),
        "rI": np.array([0.0, 0.0, 0.0]),
        "c_Dx": c_d,
        "c_Dy": c_d,
        "c_Dz": 2.0 * c_d,
        "k_eta": k_eta,
        "k_m": 0.016 * k_eta,
        "k_d": drag_per_thrust * k_eta * hover_omega,
        "k_z": inflow_per_thrust * k_eta * hover_omega,
        "k_h": 0.0,
        "k_flap": 0.0,
        "tau_m": 0.03,
        "rotor_speed_min": 0.0,
        "rotor_speed_max": omega_max,
        "motor_noise_std": 0.0,
        "k_w": 1.0,
        "k_v": 10.0,
        "kp_att": 544.0,
        "kd_att": 46.64,
    }


VEHICLES: dict[str, Callable[[], dict[str, Any]]] = {
    "crazyflie": _crazyflie_params,
    "quad-1kg": _quad_1kg_params,
}
"""Simulated vehicles: name -> builder of RotorPy parameters (SI units)."""

VEHICLE_SOURCES: dict[str, dict[str, str]] = {
    "crazyflie": {
        "everything but drag": "RotorPy 3.0 rotorpy/vehicles/crazyflie_params.py (Forster 2015, "
        "'System identification of the Crazyflie 2.0 nano quadrocopter'; Bitcraze 2015)",
        "c_Dx, c_Dy = 1.53e-3 N/(m/s)^2": "estimate: 0.5 rho Cd A, frontal area 0.0025 m^2 "
        "(92 mm x 29 mm), Cd 1.0 (bluff body); RotorPy ships 0",
        "c_Dz = 3.0e-3 N/(m/s)^2": "estimate: top area about twice the frontal area",
    },
    "quad-1kg": {
        "mass = 1.0 kg": "the paper: 'a target simulated drone of 1.0 kg without load'",
        "k_eta = 6.5e-6 N/(rad/s)^2, omega_max = 1000 rad/s": "estimate: 6.5 N per rotor at "
        "maximum, 26 N in all, as the quad-1kg profile's max_thrust_n",
        "c_Dx, c_Dy = 0.0184 N/(m/s)^2": "0.5 rho CdA with CdA = 0.03 m^2, the quad-1kg "
        "profile's body_drag_area_m2 (estimate)",
        "k_d, k_z": "rotor drag and inflow per unit hover thrust equal to RotorPy's Crazyflie "
        "(Forster 2015), scaled to this vehicle: estimate",
        "Ixx = Iyy = 0.011, Izz = 0.021 kg m^2; arm 0.2 m": "estimate: typical 450-550 mm "
        "quadrotor (the 3DR IRIS+ is of this size)",
        "k_m = 0.016 m x k_eta; tau_m = 0.03 s": "estimate: 10-inch propeller torque-to-thrust "
        "ratio and brushless motor time constant",
        "attitude gains": "RotorPy's Hummingbird values (kp_att 544, kd_att 46.64)",
    },
}


@dataclass(frozen=True)
class Trace:
    """One simulated cruise: mean per-motor thrust fraction at a payload and speed."""

    vehicle: str
    empty_mass_kg: float
    payload_kg: float
    speed_ms: float
    mean_speed_ms: float
    thrust_fraction: float
    motor_fractions: tuple[float, float, float, float]
    thrust_n: float
    max_thrust_n: float
    samples: int

    @property
    def mass_kg(self) -> float:
        """Total mass (kg)."""
        return self.empty_mass_kg + self.payload_kg

    def row(self) -> list[str]:
        """CSV row in :data:`TRACE_COLUMNS` order (fixed formatting, for checksums)."""
        vals: list[float | int | str] = [
            self.vehicle,
            self.empty_mass_kg,
            self.payload_kg,
            self.mass_kg,
            self.speed_ms,
            self.mean_speed_ms,
            self.thrust_fraction,
            *self.motor_fractions,
            self.thrust_n,
            self.max_thrust_n,
            self.samples,
        ]
        return [str(v) if isinstance(v, str | int) else f"{v:.9g}" for v in vals]


def _require_rotorpy() -> None:
    require("rotorpy", "sim")


def simulate_cruise(
    vehicle: str,
    speed_ms: float,
    payload_kg: float,
    *,
    settle_s: float = 3.0,
    record_s: float = 3.0,
    dt_s: float = 0.005,
) -> Trace:
    """Fly one straight level leg at ``speed_ms`` (m/s) carrying ``payload_kg`` (kg).

    The vehicle starts level at the cruise speed with rotors at hover speed, tracks a
    constant-velocity line along x with RotorPy's SE(3) controller for ``settle_s`` seconds,
    then the thrust of each rotor is averaged over ``record_s`` seconds (time step ``dt_s``).
    """
    _require_rotorpy()
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.multirotor import Multirotor

    if vehicle not in VEHICLES:
        raise OptionError(f"--vehicle: unknown {vehicle!r} (known: {', '.join(VEHICLES)})")
    params = VEHICLES[vehicle]()
    empty = float(params["mass"])
    mass = empty + payload_kg
    scale = mass / empty
    params["mass"] = mass
    for k in ("Ixx", "Iyy", "Izz"):
        params[k] = params[k] * scale
    if payload_kg > 0:
        extra = 0.5 * AIR_DENSITY_KGM3 * PARCEL_CD * (payload_kg / PARCEL_DENSITY_KGM3) ** (2 / 3)
        params["c_Dx"] = params["c_Dx"] + extra
        params["c_Dy"] = params["c_Dy"] + extra
    hover_omega = math.sqrt(mass * 9.81 / 4.0 / params["k_eta"])
    state0 = {
        "x": np.array([0.0, 0.0, 10.0]),
        "v": np.array([speed_ms, 0.0, 0.0]),
        "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, hover_omega),
    }
    quad = Multirotor(params, initial_state=state0, control_abstraction="cmd_motor_speeds")
    ctrl = SE3Control(params)
    state = {k: np.array(v, dtype=float) for k, v in state0.items()}
    n_settle = round(settle_s / dt_s)
    n_record = round(record_s / dt_s)
    k_eta = float(params["k_eta"])
    max_thrust = k_eta * float(params["rotor_speed_max"]) ** 2
    acc = np.zeros(4)
    speed_sum = 0.0
    zero = np.zeros(3)
    for i in range(n_settle + n_record):
        t = i * dt_s
        flat = {
            "x": np.array([speed_ms * t, 0.0, 10.0]),
            "x_dot": np.array([speed_ms, 0.0, 0.0]),
            "x_ddot": zero,
            "x_dddot": zero,
            "x_ddddot": zero,
            "yaw": 0.0,
            "yaw_dot": 0.0,
            "yaw_ddot": 0.0,
        }
        control = ctrl.update(t, state, flat)
        state = quad.step(state, control, dt_s)
        if i >= n_settle:
            acc += k_eta * state["rotor_speeds"] ** 2
            speed_sum += float(np.hypot(state["v"][0], state["v"][1]))
    mean_thrust = acc / n_record
    fractions = mean_thrust / max_thrust
    return Trace(
        vehicle=vehicle,
        empty_mass_kg=empty,
        payload_kg=float(payload_kg),
        speed_ms=float(speed_ms),
        mean_speed_ms=speed_sum / n_record,
        thrust_fraction=float(np.mean(fractions)),
        motor_fractions=(
            float(fractions[0]),
            float(fractions[1]),
            float(fractions[2]),
            float(fractions[3]),
        ),
        thrust_n=float(np.sum(mean_thrust)),
        max_thrust_n=4 * max_thrust,
        samples=n_record,
    )


MAX_RANGE_VALUES = 10_000
"""Most values one ``start:stop:step`` range of :func:`parse_range` may hold."""


def parse_range(text: str, what: str) -> list[float]:
    """Comma-separated items, each a number or ``start:stop:step`` (stop included), sorted
    and without repeats: ``"0,3:8:0.5"`` is 0, 3, 3.5, ..., 8."""
    out: set[float] = set()
    try:
        for item in (x.strip() for x in text.split(",")):
            if not item:
                continue
            if ":" in item:
                parts = [float(x) for x in item.split(":")]
                if (
                    len(parts) != 3
                    or not all(math.isfinite(x) for x in parts)
                    or parts[2] <= 0
                    or parts[1] < parts[0]
                ):
                    raise ValueError
                count = (parts[1] - parts[0]) / parts[2]
                if count >= MAX_RANGE_VALUES:  # counted before any list is built
                    raise OptionError(
                        f"{what}: {item!r} has more than {MAX_RANGE_VALUES} values; use a"
                        " coarser step"
                    )
                n = math.floor(count + 1e-9) + 1
                out.update(round(parts[0] + i * parts[2], 10) for i in range(n))
            else:
                out.add(float(item))
        if not out or not all(math.isfinite(x) for x in out):
            raise ValueError
    except OptionError:
        raise
    except ValueError:
        raise OptionError(
            f"{what}: expected numbers or start:stop:step ranges (step > 0), comma-separated,"
            f" got {text!r}"
        ) from None
    return sorted(out)


def simulate_grid(
    vehicle: str,
    speeds_ms: Sequence[float],
    payloads_kg: Sequence[float],
    *,
    progress: Callable[[Iterable[tuple[float, float]]], Iterable[tuple[float, float]]]
    | None = None,
    **kwargs: float,
) -> list[Trace]:
    """Simulate every (payload, speed) pair; ``progress`` may wrap the iterable (a bar)."""
    pairs: Iterable[tuple[float, float]] = [(m, v) for m in payloads_kg for v in speeds_ms]
    if progress is not None:
        pairs = progress(pairs)
    return [simulate_cruise(vehicle, v, m, **kwargs) for m, v in pairs]


def traces_csv(traces: Sequence[Trace]) -> str:
    """The traces as CSV text (header :data:`TRACE_COLUMNS`, ``\\n`` line ends)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(TRACE_COLUMNS)
    for t in traces:
        w.writerow(t.row())
    return buf.getvalue()


def sha256_file(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
