"""The PowerModel protocol and the compiled-kernel models that implement it."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavplan.power import dorling, liu, physics, poly, table, thrust_current
from uavplan.power._params import param_value
from uavplan.power.kernel import (
    DORLING,
    LIU,
    PHYSICS,
    POLY,
    TABLE,
    THRUST_CURRENT,
    max_speed_many,
    power_many,
)

FloatOrArray = float | NDArray[np.float64]

GRID_TOP_MS = 1000.0
"""Fastest speed (m/s) the speed grids of the best-speed searches and plots reach."""


@runtime_checkable
class PowerModel(Protocol):
    """Propulsion power of a multirotor as a function of carried mass and speed.

    All methods take the *total* mass (vehicle plus parcels, kg) and are vectorized over
    numpy arrays (broadcast together).
    """

    def power_w(self, mass_kg: ArrayLike, speed_ms: ArrayLike) -> FloatOrArray:
        """Electrical power (W) in steady level flight at ``speed_ms`` (m/s)."""
        ...

    def hover_power_w(self, mass_kg: ArrayLike) -> FloatOrArray:
        """Electrical power (W) to hover."""
        ...

    def max_speed_ms(self, mass_kg: ArrayLike) -> FloatOrArray:
        """Fastest level flight (m/s) the thrust limit allows; 0 where it cannot fly."""
        ...


def _out(x: NDArray[np.float64], shape: tuple[int, ...]) -> FloatOrArray:
    return float(x[0]) if shape == () else x.reshape(shape)


@dataclass(frozen=True)
class KernelPowerModel:
    """A power model evaluated by a compiled formula: family code plus parameter vector.

    Attributes
    ----------
    kind: family code of :mod:`uavplan.power.kernel` (physics, thrust-current, table).
    params: packed parameter vector of that family (read-only).
    name: a label for reports.
    meta: the parameters as given (with units and sources) for reports and exports.
    """

    kind: int
    params: NDArray[np.float64]
    name: str = "model"
    meta: Mapping[str, Any] = field(default_factory=dict, compare=False)

    def with_empty_mass(self, empty_mass_kg: float) -> KernelPowerModel:
        """The model for a vehicle of this empty mass (kg).

        Only the physics family depends on it: mass above the empty mass is parcel mass,
        whose drag it charges. Other families, and a physics model that already has this
        empty mass, come back unchanged (the same object).
        """
        if self.kind != PHYSICS or float(self.params[physics.M_EMPTY]) == empty_mass_kg:
            return self
        vec = np.array(self.params, dtype=np.float64)
        vec[physics.M_EMPTY] = empty_mass_kg
        vec.setflags(write=False)
        return KernelPowerModel(self.kind, vec, name=self.name, meta=self.meta)

    def power_w(self, mass_kg: ArrayLike, speed_ms: ArrayLike) -> FloatOrArray:
        """Electrical power (W) at total mass (kg) and speed (m/s); broadcasts arrays."""
        m, v = np.broadcast_arrays(
            np.asarray(mass_kg, np.float64), np.asarray(speed_ms, np.float64)
        )
        out = power_many(
            self.kind, self.params, np.ascontiguousarray(m).ravel(), np.ascontiguousarray(v).ravel()
        )
        return _out(out, m.shape)

    def hover_power_w(self, mass_kg: ArrayLike) -> FloatOrArray:
        """Hover power (W) at total mass (kg)."""
        return self.power_w(mass_kg, 0.0)

    def max_speed_ms(self, mass_kg: ArrayLike) -> FloatOrArray:
        """Fastest level speed (m/s) the thrust limit allows at total mass (kg)."""
        m = np.asarray(mass_kg, np.float64)
        out = max_speed_many(self.kind, self.params, np.ascontiguousarray(m).ravel())
        return _out(out, m.shape)

    def energy_per_m_j(self, mass_kg: ArrayLike, speed_ms: ArrayLike) -> FloatOrArray:
        """Energy per metre flown (J/m) = power / speed."""
        epm: FloatOrArray = np.asarray(self.power_w(mass_kg, speed_ms)) / np.asarray(
            speed_ms, np.float64
        )
        return epm

    def best_range_speed_ms(
        self, mass_kg: float, v_lo: float = 0.5, v_hi: float | None = None
    ) -> float:
        """Speed (m/s) of least energy per metre at a mass, on a 0.01 m/s grid within limits."""
        top = min(float(self.max_speed_ms(mass_kg)) if v_hi is None else v_hi, GRID_TOP_MS)
        if top <= v_lo:
            return top
        grid = np.arange(v_lo, top + 1e-9, 0.01)
        epm = np.asarray(self.energy_per_m_j(np.full_like(grid, mass_kg), grid))
        return float(grid[int(np.argmin(epm))])

    def best_endurance_speed_ms(self, mass_kg: float, v_hi: float | None = None) -> float:
        """Speed (m/s) of least power at a mass (longest time aloft), on a 0.01 m/s grid."""
        top = min(float(self.max_speed_ms(mass_kg)) if v_hi is None else v_hi, GRID_TOP_MS)
        grid = np.arange(0.0, top + 1e-9, 0.01)
        pw = np.asarray(self.power_w(np.full_like(grid, mass_kg), grid))
        return float(grid[int(np.argmin(pw))])


def physics_model(params: Mapping[str, Any], name: str = "physics") -> KernelPowerModel:
    """Build the momentum-theory model from named parameters (see :mod:`.physics`)."""
    values = {k: param_value(v, f"power_model.params.{k}") for k, v in params.items()}
    return KernelPowerModel(PHYSICS, physics.pack(values), name=name, meta=dict(params))


def thrust_current_model(spec: Mapping[str, Any], name: str = "thrust-current") -> KernelPowerModel:
    """Build the paper's thrust-fraction x current-curve model from a profile section.

    ``spec`` holds ``thrust_fraction`` (``intercept``, ``mass_coef``, ``speed_coef``,
    ``mass_speed_coef``, ``speed_knots`` and ``mass_knots`` as ``[knot, slope]`` pairs),
    ``current_curve`` (``thrust_fraction`` and ``current_a`` lists), ``max_thrust_fraction``,
    ``voltage_v``, ``current_scale`` and ``v_cap_ms``.
    """
    try:
        tf = spec["thrust_fraction"]
        curve = spec["current_curve"]
        vec = thrust_current.pack(
            intercept=param_value(tf["intercept"], "thrust_fraction.intercept"),
            mass_coef=param_value(tf.get("mass_coef", 0.0), "thrust_fraction.mass_coef"),
            speed_coef=param_value(tf.get("speed_coef", 0.0), "thrust_fraction.speed_coef"),
            mass_speed_coef=param_value(
                tf.get("mass_speed_coef", 0.0), "thrust_fraction.mass_speed_coef"
            ),
            speed_knots=[(float(k), float(c)) for k, c in tf.get("speed_knots", [])],
            mass_knots=[(float(k), float(c)) for k, c in tf.get("mass_knots", [])],
            curve_fraction=curve["thrust_fraction"],
            curve_current_a=curve["current_a"],
            max_thrust_fraction=param_value(
                spec.get("max_thrust_fraction", 1.0), "max_thrust_fraction"
            ),
            voltage_v=param_value(spec["voltage_v"], "voltage_v"),
            current_scale=param_value(spec.get("current_scale", 1.0), "current_scale"),
            v_cap_ms=param_value(spec.get("v_cap_ms", 20.0), "v_cap_ms"),
        )
    except KeyError as exc:
        raise ValueError(f"power_model: missing field {exc.args[0]!r}") from None
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"power_model: {exc}") from None
    return KernelPowerModel(THRUST_CURRENT, vec, name=name, meta=dict(spec))


def tabulate(
    model: PowerModel,
    mass_grid_kg: ArrayLike,
    speed_grid_ms: ArrayLike,
    name: str = "table",
) -> KernelPowerModel:
    """Sample any :class:`PowerModel` on a (mass, speed) grid into a table model.

    The returned model interpolates bilinearly; it is what solvers and the evaluator then
    use, so pick grids fine enough for the accuracy you need.
    """
    m = np.asarray(mass_grid_kg, np.float64)
    v = np.asarray(speed_grid_ms, np.float64)
    mm, vv = np.meshgrid(m, v, indexing="ij")
    pw = np.asarray(model.power_w(mm, vv), np.float64)
    vmax = np.asarray(model.max_speed_ms(m), np.float64)
    return KernelPowerModel(TABLE, table.pack(m, v, pw, vmax), name=name)


def liu_model(params: Mapping[str, Any], name: str = "liu-2017") -> KernelPowerModel:
    """Build Liu et al. (2017)'s model from named parameters (see :mod:`.liu`)."""
    values = {k: param_value(v, f"power_model.params.{k}") for k, v in params.items()}
    return KernelPowerModel(LIU, liu.pack(values), name=name, meta=dict(params))


def dorling_model(
    params: Mapping[str, Any], *, linear: bool = False, name: str = "dorling-2017"
) -> KernelPowerModel:
    """Build Dorling et al. (2017)'s hover model, or its linear form (see :mod:`.dorling`)."""
    values = {k: param_value(v, f"power_model.params.{k}") for k, v in params.items()}
    return KernelPowerModel(
        DORLING, dorling.pack(values, linear=linear), name=name, meta=dict(params)
    )


def poly_model(spec: Mapping[str, Any], name: str = "poly") -> KernelPowerModel:
    """Build a fitted ``P(m, v)`` polynomial from a profile section (see :mod:`.poly`).

    ``spec`` holds ``coefficients`` (2 rows of 4: ``c_ij`` multiplies ``m^i v^j``, W),
    ``v_cap_ms`` and ``max_mass_kg``.
    """
    try:
        rows = spec["coefficients"]
        coefs = [[param_value(c, "power_model.coefficients") for c in row] for row in rows]
        vec = poly.pack(
            coefs,
            param_value(spec["v_cap_ms"], "power_model.v_cap_ms"),
            param_value(spec["max_mass_kg"], "power_model.max_mass_kg"),
        )
    except KeyError as exc:
        raise ValueError(f"power_model: missing field {exc.args[0]!r}") from None
    except TypeError:
        raise ValueError("power_model.coefficients: needs 2 rows of 4 numbers") from None
    return KernelPowerModel(POLY, vec, name=name, meta=dict(spec))


def table_model(spec: Mapping[str, Any], name: str = "table") -> KernelPowerModel:
    """Build a bilinear table from a profile section: ``mass_grid_kg``, ``speed_grid_ms``,
    ``power_w`` (rows per mass, W) and ``max_speed_ms`` (per grid mass)."""
    try:
        vec = table.pack(
            np.asarray(spec["mass_grid_kg"], np.float64),
            np.asarray(spec["speed_grid_ms"], np.float64),
            np.asarray(spec["power_w"], np.float64),
            np.asarray(spec["max_speed_ms"], np.float64),
        )
    except KeyError as exc:
        raise ValueError(f"power_model: missing field {exc.args[0]!r}") from None
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"power_model: {exc}") from None
    return KernelPowerModel(TABLE, vec, name=name, meta=dict(spec))


SpecReader = Callable[[Mapping[str, Any], str], KernelPowerModel]
"""``(power_model section, name) -> model``: how a profile's ``power_model.type`` is read."""

SPEC_READERS: dict[str, SpecReader] = {
    "physics": lambda spec, name: physics_model(spec.get("params", {}), name=name),
    "thrust_current": lambda spec, name: thrust_current_model(spec, name=name),
    "table": lambda spec, name: table_model(spec, name=name),
    "liu2017": lambda spec, name: liu_model(spec.get("params", {}), name=name),
    "dorling2017": lambda spec, name: dorling_model(spec.get("params", {}), name=name),
    "dorling2017_linear": lambda spec, name: dorling_model(
        spec.get("params", {}), linear=True, name=name
    ),
    "poly": lambda spec, name: poly_model(spec, name=name),
}
"""Every value of a profile's ``power_model.type`` and the builder that reads it."""

MODEL_TYPES: tuple[str, ...] = tuple(SPEC_READERS)
"""Values of a profile's ``power_model.type``."""


def from_spec(spec: Mapping[str, Any], name: str) -> KernelPowerModel:
    """Build a model from a profile's ``power_model`` section (``type`` picks the family)."""
    if not isinstance(spec, Mapping):
        raise ValueError("power_model: must be an object")
    if not isinstance(spec.get("params", {}), Mapping):
        raise ValueError("power_model.params: must be an object")
    kind = spec.get("type")
    reader = SPEC_READERS.get(kind) if isinstance(kind, str) else None
    if reader is None:
        raise ValueError(f"power_model.type: unknown {kind!r} (known: {', '.join(MODEL_TYPES)})")
    return reader(spec, name)
