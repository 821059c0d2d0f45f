"""Dispatch from a model family code to its compiled power formula.

Every shipped power model is a family code (``kind``) plus a packed parameter vector. The
solver kernels and the schedule evaluator both call :func:`power_at` and
:func:`max_speed_at`, so a plan's energy is computed by one piece of code wherever it is.

:data:`FAMILIES` is the one table of families: a family's code is its position in it. The two
dispatchers are generated from that table as a chain of ``if kind == code: return
formula(...)`` (the shape numba compiles and inlines into the solver kernels) and compiled like
every other kernel; adding a family is adding a row (see ``docs/power.md``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.power.dorling import dorling_max_speed, dorling_power
from uavplan.power.liu import liu_max_speed, liu_power
from uavplan.power.physics import physics_max_speed, physics_power
from uavplan.power.poly import poly_max_speed, poly_power
from uavplan.power.table import table_max_speed, table_power
from uavplan.power.thrust_current import tc_max_speed, tc_power

PowerFormula = Callable[[NDArray[np.float64], float, float], float]
"""``(params, mass_kg, speed_ms) -> W``: a family's compiled electrical power."""

MaxSpeedFormula = Callable[[NDArray[np.float64], float], float]
"""``(params, mass_kg) -> m/s``: a family's compiled fastest level speed."""


class Family(NamedTuple):
    """A power model family: its compiled formulas, taking its packed parameter vector."""

    name: str
    power: PowerFormula
    max_speed: MaxSpeedFormula


FAMILIES: tuple[Family, ...] = (
    Family("physics", physics_power, physics_max_speed),
    Family("thrust_current", tc_power, tc_max_speed),
    Family("table", table_power, table_max_speed),
    Family("liu2017", liu_power, liu_max_speed),
    Family("dorling2017", dorling_power, dorling_max_speed),
    Family("poly", poly_power, poly_max_speed),
)
"""Every family, in code order: ``FAMILIES[kind]`` is the family of code ``kind``."""

CODES: dict[str, int] = {f.name: code for code, f in enumerate(FAMILIES)}
"""Family name -> code."""

PHYSICS = CODES["physics"]
THRUST_CURRENT = CODES["thrust_current"]
TABLE = CODES["table"]
LIU = CODES["liu2017"]
DORLING = CODES["dorling2017"]
POLY = CODES["poly"]


def _dispatcher(name: str, args: str, column: str, doc: str) -> Callable[..., float]:
    """Generate ``name(kind, <args>)``: one ``if kind == code: return formula(<args>)`` per
    family of :data:`FAMILIES` (the last one also answers any other code), compiled by
    :func:`uavplan._jit.jit`. The source is compiled under this file's name so that numba
    caches it on disk like the formulas themselves."""
    lines = [f"def {name}(kind, {args}):"]
    for code, _ in enumerate(FAMILIES[:-1]):
        lines += [f"    if kind == {code}:", f"        return _{column}_{code}({args})"]
    lines.append(f"    return _{column}_{len(FAMILIES) - 1}({args})")
    namespace: dict[str, object] = {"__name__": __name__}
    namespace.update({f"_{column}_{c}": getattr(f, column) for c, f in enumerate(FAMILIES)})
    exec(compile("\n".join(lines) + "\n", __file__, "exec"), namespace)
    func = namespace[name]
    assert callable(func)
    func.__doc__ = doc
    compiled: Callable[..., float] = jit(func)
    return compiled


power_at: Callable[[int, NDArray[np.float64], float, float], float] = _dispatcher(
    "power_at",
    "p, mass_kg, speed_ms",
    "power",
    "Electrical power (W) of model family ``kind`` at total mass (kg) and speed (m/s).",
)
max_speed_at: Callable[[int, NDArray[np.float64], float], float] = _dispatcher(
    "max_speed_at",
    "p, mass_kg",
    "max_speed",
    "Fastest level speed (m/s) of model family ``kind`` at total mass (kg).",
)


@jit
def power_many(
    kind: int, p: NDArray[np.float64], mass_kg: NDArray[np.float64], speed_ms: NDArray[np.float64]
) -> NDArray[np.float64]:
    """:func:`power_at` over two flat arrays of equal length (W)."""
    out = np.empty(mass_kg.size)
    for i in range(mass_kg.size):
        out[i] = power_at(kind, p, mass_kg[i], speed_ms[i])
    return out


@jit
def max_speed_many(
    kind: int, p: NDArray[np.float64], mass_kg: NDArray[np.float64]
) -> NDArray[np.float64]:
    """:func:`max_speed_at` over a flat array (m/s)."""
    out = np.empty(mass_kg.size)
    for i in range(mass_kg.size):
        out[i] = max_speed_at(kind, p, mass_kg[i])
    return out
