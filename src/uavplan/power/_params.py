"""Checking a profile's named parameters against the names a formula expects."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence


def named_values(params: Mapping[str, float], names: Sequence[str]) -> list[float]:
    """The values of ``params`` in the order of ``names``; raises ``ValueError`` naming any
    missing, unknown or non-finite parameter."""
    missing = [k for k in names if k not in params]
    unknown = [k for k in params if k not in names]
    if missing:
        raise ValueError(f"power_model.params: missing {', '.join(missing)}")
    if unknown:
        raise ValueError(f"power_model.params: unknown {', '.join(unknown)}")
    values = [float(params[k]) for k in names]
    bad = [k for k, v in zip(names, values, strict=True) if not math.isfinite(v)]
    if bad:
        raise ValueError(f"power_model.params.{bad[0]}: must be a finite number")
    return values
