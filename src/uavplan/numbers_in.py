"""The check of a number read from an input file: one place for every reader.

Every reader (problem JSON, profiles and power models, QGC request rows, the service's
configuration) turns a raw value into a finite float here, and raises its own error class
with one line naming the field: ``<where>: must be a number, got ...``. The wording of the
non-finite case and the magnitude limit are the caller's (a problem bounds every number by
:data:`uavplan.problem.NUMBER_LIMIT`; a profile parameter only needs to be finite).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from numbers import Real
from typing import Any

from uavplan.jsonio import as_finite

NOT_FINITE = "must be a finite number"
"""The default wording for a value that is a number but not a finite float."""


def show(x: Any) -> str:
    """``repr(x)`` cut to a readable length for a one-line message (a 400-digit literal
    stays one short line)."""
    try:
        text = repr(x)
    except (RecursionError, ValueError):  # deep nesting, integers past the digit limit
        text = f"a {type(x).__name__}"
    return text if len(text) <= 40 else f"{text[:30]}... ({len(text)} characters)"


def number(
    x: Any,
    where: str,
    error: type[Exception],
    *,
    limit: float | None = None,
    not_finite: str = NOT_FINITE,
    text: bool = False,
) -> float:
    """``x`` as a finite float, or raise ``error`` with one line naming ``where``.

    Any real number (numpy's too) is accepted; bools are not. With ``limit``, a magnitude
    above it is out of range, and an integer too large for a float is named by its digits.
    With ``text``, a string is parsed as a number too (CSV cells): one that does not parse
    is ``not a number``.
    """
    if text and isinstance(x, str):
        try:
            parsed = float(x)
        except ValueError:
            raise error(f"{where}: not a number: {x!r}") from None
        if not math.isfinite(parsed):
            raise error(f"{where}: {not_finite}, got {x!r}")
        return parsed
    if isinstance(x, bool) or not isinstance(x, Real):
        word = "not a number:" if text else "must be a number, got"
        raise error(f"{where}: {word} {show(x)}")
    v = as_finite(x)
    if v is None and limit is not None and isinstance(x, int):
        raise error(
            f"{where}: a {len(str(abs(x)))}-digit integer is out of range (at most"
            f" {limit:g} in magnitude)"
        )
    if v is None:
        raise error(f"{where}: {not_finite}, got {show(x)}")
    if limit is not None and abs(v) > limit:
        raise error(f"{where}: {v:g} is out of range (at most {limit:g} in magnitude)")
    return v


def number_at(
    obj: Mapping[str, Any],
    key: str,
    where: str,
    error: type[Exception],
    default: float | None = None,
    **check: Any,
) -> float:
    """``obj[key]`` checked by :func:`number` as ``<where>.<key>``; ``default`` when the key
    is absent (``<where>.<key>: missing`` when there is none)."""
    if key not in obj:
        if default is None:
            raise error(f"{where}.{key}: missing")
        return default
    return number(obj[key], f"{where}.{key}" if where else key, error, **check)
