"""The mass the drone carries after a set of stops: one exactly rounded sum everywhere.

The mass on a leg is the take-off mass minus the payloads of the waypoints visited so far
(a pickup's payload is negative). Floating-point subtraction in different orders can differ
in the last bit, and the energy model magnifies such a bit enough to move a plan across its
energy budget. So every piece of code that needs a carried mass (the evaluator and every
solver kernel) computes it here, as the correctly rounded value of the exact sum
``m0 - sum(payloads)``: the same set of visited waypoints gives the same mass (kg) bit for
bit, whatever the order in which they were visited or summed.

The exact sum is kept as a short array of non-overlapping partial sums (Shewchuk's
algorithm, as in :func:`math.fsum`); adding a term costs a few floating-point operations.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit

TERMS = 64
"""Room for partial sums in an accumulator (a double needs at most about 40)."""


def new_accumulator() -> NDArray[np.float64]:
    """An empty accumulator array (fill it with :func:`mass_begin`)."""
    return np.zeros(TERMS)


@jit
def mass_begin(acc: NDArray[np.float64], m0: float) -> int:
    """Start ``acc`` at the take-off mass ``m0`` (kg); returns the partial count."""
    acc[0] = m0
    return 1


@jit
def mass_add(acc: NDArray[np.float64], count: int, dm: float) -> int:
    """Add ``dm`` (kg) exactly to the ``count`` partials in ``acc``; returns the new count."""
    x = dm
    i = 0
    for q in range(count):
        y = acc[q]
        if abs(x) < abs(y):
            x, y = y, x
        hi = x + y
        lo = y - (hi - x)
        if lo != 0.0:
            acc[i] = lo
            i += 1
        x = hi
    acc[i] = x
    return i + 1


@jit
def mass_value(acc: NDArray[np.float64], count: int) -> float:
    """The exact sum held in ``acc[:count]``, correctly rounded to a double (kg)."""
    if count == 0:
        return 0.0
    k = count - 1
    hi: float = acc[k]
    lo = 0.0
    while k > 0:
        x = hi
        k -= 1
        y = acc[k]
        hi = x + y
        yr = hi - x
        lo = y - yr
        if lo != 0.0:
            break
    if k > 0 and ((lo < 0.0 and acc[k - 1] < 0.0) or (lo > 0.0 and acc[k - 1] > 0.0)):
        y = lo * 2.0
        x = hi + y
        yr = x - hi
        if y == yr:
            hi = x
    return hi


@jit
def mass_copy(src: NDArray[np.float64], count: int, dst: NDArray[np.float64]) -> int:
    """Copy the partials ``src[:count]`` into ``dst``; returns the count."""
    for q in range(count):
        dst[q] = src[q]
    return count


@jit
def mass_after(
    acc: NDArray[np.float64], count: int, dm: float, scratch: NDArray[np.float64]
) -> float:
    """The carried mass (kg) once ``dm`` is added to ``acc``, leaving ``acc`` unchanged."""
    c = mass_copy(acc, count, scratch)
    c = mass_add(scratch, c, dm)
    return mass_value(scratch, c)


@jit
def set_mass(m0: float, pay: NDArray[np.float64], members: int, acc: NDArray[np.float64]) -> float:
    """Carried mass (kg) after visiting the waypoints in the bitmask ``members`` (bit ``b``
    is waypoint ``b``, whose payload is ``pay[b + 1]``: node 0 is the depot), starting at
    ``m0``; ``acc`` is scratch space."""
    c = mass_begin(acc, m0)
    b = 0
    s = members
    while s:
        if s & 1:
            c = mass_add(acc, c, -pay[b + 1])
        s >>= 1
        b += 1
    return mass_value(acc, c)
