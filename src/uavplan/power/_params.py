"""Numbers in profiles: one parameter given plainly or with its unit and source, the named
parameters a formula expects, and fitted values rounded so that they are identical across
BLAS builds."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from uavplan.numbers_in import number

SIG_DIGITS = 10
"""Significant digits kept in fitted numbers written to a profile."""


def named_values(params: Mapping[str, float], names: Sequence[str]) -> list[float]:
    """The values of ``params`` in the order of ``names``; raises ``ValueError`` naming any
    missing, unknown or non-finite parameter."""
    missing = [k for k in names if k not in params]
    unknown = [k for k in params if k not in names]
    if missing:
        raise ValueError(f"power_model.params: missing {', '.join(missing)}")
    if unknown:
        raise ValueError(f"power_model.params: unknown {', '.join(unknown)}")
    return [number(params[k], f"power_model.params.{k}", ValueError) for k in names]


def param_value(x: Any, where: str) -> float:
    """A parameter given as a number or as ``{"value": ..., "unit": ..., "source": ...}``;
    raises ``ValueError`` naming ``where`` for anything but a finite number."""
    if isinstance(x, Mapping):
        if "value" not in x:
            raise ValueError(f"{where}: needs a 'value'")
        x = x["value"]
    return number(x, where, ValueError, not_finite="must be finite")


def round_sig(x: float, digits: int = SIG_DIGITS) -> float:
    """``x`` to ``digits`` significant digits (profiles are then identical across BLAS)."""
    if x == 0 or not math.isfinite(x):
        return float(x)
    return float(f"{x:.{digits}g}")
