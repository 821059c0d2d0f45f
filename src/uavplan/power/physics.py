"""First-principles multirotor power: momentum theory, blade profile power, parasitic drag.

The model follows Stolaroff et al. (2018), "Energy use and life cycle greenhouse gas emissions
of drones for commercial package delivery", Nature Communications 9:409, Supplementary
Note 1, with the blade-profile term of Johnson, "Helicopter Theory" (1980), ch. 5. For total
mass ``m`` (kg) in steady level flight at airspeed ``V`` (m/s):

- parcel frontal area grows with the payload mass: ``A_p = (m_payload / rho_parcel)^(2/3)``
  (a cube of the parcel density), drag area ``CdA = CdA_body + Cd_parcel * A_p`` (m^2);
- drag ``D = 0.5 rho V^2 CdA`` (N); thrust ``T = sqrt((m g)^2 + D^2)`` (N); the rotor disk
  tilts forward by ``alpha = atan(D / (m g))``;
- induced velocity ``w`` (m/s) solves ``T = 2 rho A w sqrt((V cos a)^2 + (V sin a + w)^2)``
  (Glauert's forward-flight momentum theory), A the total disk area (m^2);
- induced power ``kappa T w``; parasitic power ``D V``; profile power
  ``n (sigma Cd0 / 8) rho A_r (Omega R)^3 (1 + 4.65 mu^2)`` with the tip speed from
  ``T / n = C_T rho A_r (Omega R)^2`` and advance ratio ``mu = V cos a / (Omega R)``;
- electrical power = mechanical power / ``eta`` + avionics power (W).

The energy per metre, ``P / V``, is U-shaped in speed: induced power falls with speed,
parasitic power rises as ``V^3``. Its minimum is the maximum-range speed.

The maximum level speed at a mass is where the thrust needed, ``sqrt((m g)^2 + D^2)``,
reaches the usable share of the maximum thrust (the rest is kept for control authority), and
never above the airframe limit ``v_cap_ms``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.power._params import named_values

# Index of each parameter in the packed parameter vector used by the kernels.
PARAM_NAMES: tuple[str, ...] = (
    "g_ms2",
    "air_density_kgm3",
    "n_rotors",
    "rotor_radius_m",
    "blade_solidity",
    "blade_drag_coefficient",
    "thrust_coefficient",
    "induced_power_factor",
    "body_drag_area_m2",
    "parcel_drag_coefficient",
    "parcel_density_kgm3",
    "empty_mass_kg",
    "electrical_efficiency",
    "avionics_power_w",
    "max_thrust_n",
    "usable_thrust_fraction",
    "v_cap_ms",
)
(
    G,
    RHO,
    NROT,
    RADIUS,
    SIGMA,
    CD0,
    CT,
    KAPPA,
    CDA_BODY,
    CD_PARCEL,
    RHO_PARCEL,
    M_EMPTY,
    ETA,
    P_AVIONICS,
    T_MAX,
    T_USABLE,
    V_CAP,
) = range(len(PARAM_NAMES))

_NEWTON_STEPS = 7


@jit
def drag_area_m2(p: NDArray[np.float64], mass_kg: float) -> float:
    """Drag area ``Cd * A`` (m^2) of body plus carried parcels at total mass ``mass_kg`` (kg)."""
    payload = max(mass_kg - p[M_EMPTY], 0.0)
    parcel_area = (payload / p[RHO_PARCEL]) ** (2.0 / 3.0)
    return p[CDA_BODY] + p[CD_PARCEL] * parcel_area


@jit
def physics_power(p: NDArray[np.float64], mass_kg: float, speed_ms: float) -> float:
    """Electrical power (W) in level flight at total mass (kg) and airspeed (m/s) (scalars).

    Compiled by numba when available; the solver kernels and the schedule evaluator call
    this same function, so they agree to the last bit.
    """
    v = speed_ms
    weight = mass_kg * p[G]
    drag = 0.5 * p[RHO] * v * v * drag_area_m2(p, mass_kg)
    thrust = math.sqrt(weight * weight + drag * drag)
    cos_a = weight / thrust
    sin_a = drag / thrust
    disk_area = p[NROT] * math.pi * p[RADIUS] ** 2
    a = v * cos_a
    b = v * sin_a
    # Newton iteration from the hover value, which lies above the root: the residual is
    # convex and increasing in w, so the iterates decrease monotonically to it.
    w = math.sqrt(thrust / (2.0 * p[RHO] * disk_area))
    k = 2.0 * p[RHO] * disk_area
    for _ in range(_NEWTON_STEPS):
        root = math.sqrt(a * a + (b + w) * (b + w))
        f = k * w * root - thrust
        df = k * (root + w * (b + w) / root)
        w = w - f / df
    p_induced = p[KAPPA] * thrust * w
    p_parasitic = drag * v
    rotor_area = math.pi * p[RADIUS] ** 2
    tip_speed = math.sqrt(thrust / (p[NROT] * p[CT] * p[RHO] * rotor_area))
    mu = a / tip_speed
    p_profile = (
        p[NROT]
        * p[SIGMA]
        * p[CD0]
        / 8.0
        * p[RHO]
        * rotor_area
        * tip_speed**3
        * (1.0 + 4.65 * mu * mu)
    )
    return (p_induced + p_parasitic + p_profile) / p[ETA] + p[P_AVIONICS]


@jit
def physics_power_row(
    p: NDArray[np.float64],
    mass_kg: float,
    speed_ms: NDArray[np.float64],
    count: int,
    out: NDArray[np.float64],
) -> None:
    """``out[k] = physics_power(p, mass_kg, speed_ms[k])`` (W) for ``k < count``, bit for bit:
    the same operations in the same order, with the terms that depend on the mass alone
    computed once and each step of the Newton iteration taken for every speed in one loop,
    which the compiler can run on several speeds at a time (no reassociation: no fast-math)."""
    weight = mass_kg * p[G]
    area = drag_area_m2(p, mass_kg)
    disk_area = p[NROT] * math.pi * p[RADIUS] ** 2
    k = 2.0 * p[RHO] * disk_area
    rotor_area = math.pi * p[RADIUS] ** 2
    work = np.empty((5, count))
    thrust, drag, a, b, w = work[0], work[1], work[2], work[3], work[4]
    for i in range(count):
        v = speed_ms[i]
        d = 0.5 * p[RHO] * v * v * area
        t = math.sqrt(weight * weight + d * d)
        drag[i] = d
        thrust[i] = t
        a[i] = v * (weight / t)
        b[i] = v * (d / t)
        w[i] = math.sqrt(t / (2.0 * p[RHO] * disk_area))
    for _ in range(_NEWTON_STEPS):
        for i in range(count):
            wi = w[i]
            bw = b[i] + wi
            root = math.sqrt(a[i] * a[i] + bw * bw)
            f = k * wi * root - thrust[i]
            df = k * (root + wi * bw / root)
            w[i] = wi - f / df
    for i in range(count):
        t = thrust[i]
        p_induced = p[KAPPA] * t * w[i]
        p_parasitic = drag[i] * speed_ms[i]
        tip_speed = math.sqrt(t / (p[NROT] * p[CT] * p[RHO] * rotor_area))
        mu = a[i] / tip_speed
        p_profile = (
            p[NROT]
            * p[SIGMA]
            * p[CD0]
            / 8.0
            * p[RHO]
            * rotor_area
            * tip_speed**3
            * (1.0 + 4.65 * mu * mu)
        )
        out[i] = (p_induced + p_parasitic + p_profile) / p[ETA] + p[P_AVIONICS]


@jit
def physics_max_speed(p: NDArray[np.float64], mass_kg: float) -> float:
    """Fastest level speed (m/s) the usable thrust allows at total mass (kg); 0 if none."""
    weight = mass_kg * p[G]
    usable = p[T_USABLE] * p[T_MAX]
    excess = max(usable * usable - weight * weight, 0.0)
    drag_max = math.sqrt(excess)
    v = math.sqrt(2.0 * drag_max / (p[RHO] * drag_area_m2(p, mass_kg)))
    return min(v, p[V_CAP])


def pack(params: dict[str, float]) -> NDArray[np.float64]:
    """Pack a parameter mapping (names of :data:`PARAM_NAMES`) into the kernel vector."""
    vec = np.array(named_values(params, PARAM_NAMES), dtype=np.float64)
    positive = [G, RHO, NROT, RADIUS, CT, ETA, T_MAX, CDA_BODY, RHO_PARCEL, T_USABLE, V_CAP]
    if not np.all(np.isfinite(vec)) or np.any(vec[positive] <= 0) or np.any(vec < 0):
        raise ValueError(
            "power_model.params: values must be finite and >= 0, and gravity, densities,"
            " geometry, efficiency, body drag, thrust and v_cap_ms > 0"
        )
    vec.setflags(write=False)
    return vec
