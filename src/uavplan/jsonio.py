"""Reading and writing JSON: one reader for every JSON file the commands read, one writer
that never writes a non-finite number, and the check of a JSON number.

The reader turns every way a file can fail to be JSON we accept (unreadable, not UTF-8,
malformed, ``NaN``/``Infinity`` literals, integers too long to convert, nesting too deep to
parse) into one line naming the file, raised as the error class the caller gives. The
writer refuses a document holding a non-finite float, naming where it sits.
"""

from __future__ import annotations

import json
import math
from numbers import Real
from pathlib import Path
from typing import Any

from uavplan.errors import OutputError, UavplanError

MAX_DEPTH = 64
"""Deepest nesting of arrays and objects a JSON file we read may have."""


def as_finite(x: object) -> float | None:
    """``x`` as a finite float when it is a real number (bools are not), else ``None``.

    Integers too large for a float (a 400-digit literal) and non-finite floats give ``None``.
    """
    if isinstance(x, bool) or not isinstance(x, Real):
        return None
    try:
        v = float(x)
    except OverflowError:
        return None
    return v if math.isfinite(v) else None


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a finite number (NaN and Infinity are not allowed)")


def _depth(doc: Any) -> int:
    """Deepest nesting of arrays and objects in a parsed document (iterative)."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(doc, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, dict | list):
            depth += 1
            deepest = max(deepest, depth)
            stack.extend((v, depth) for v in (node.values() if isinstance(node, dict) else node))
    return deepest


def parse_json(text: str, where: str, error: type[UavplanError]) -> Any:
    """Parse JSON ``text`` from ``where`` (a file name, for the message), or raise ``error``
    with one line."""
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise error(
            f"{where}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})"
        ) from None
    except RecursionError:
        raise error(f"{where}: nested too deeply (at most {MAX_DEPTH} levels)") from None
    except ValueError as exc:  # NaN/Infinity, integer literals past Python's digit limit
        raise error(f"{where}: {str(exc).split(';')[0]}") from None
    if _depth(doc) > MAX_DEPTH:
        raise error(f"{where}: nested too deeply (at most {MAX_DEPTH} levels)")
    return doc


def read_json(path: str | Path, error: type[UavplanError]) -> Any:
    """Read and parse the JSON file at ``path``, or raise ``error`` with one line."""
    p = Path(path)
    try:
        if not p.exists():
            raise error(f"{p}: file does not exist")
        if not p.is_file():
            raise error(f"{p}: not a file")
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{p}: cannot be read ({exc})") from None
    except OSError as exc:  # unreadable, or a name too long for the file system
        raise error(f"{p}: cannot be read ({exc.strerror})") from None
    return parse_json(text, str(p), error)


def _non_finite_at(doc: Any, where: str) -> str | None:
    if isinstance(doc, float):
        return None if math.isfinite(doc) else where
    if isinstance(doc, dict):
        for k, v in doc.items():
            found = _non_finite_at(v, f"{where}.{k}" if where else str(k))
            if found:
                return found
    elif isinstance(doc, list | tuple):
        for i, v in enumerate(doc):
            found = _non_finite_at(v, f"{where}[{i}]")
            if found:
                return found
    return None


def dumps_json(doc: Any, *, indent: int | None = 2) -> str:
    """``doc`` as JSON text; raises :class:`OutputError` naming the first non-finite number
    (JSON has no NaN or Infinity)."""
    try:
        return json.dumps(doc, indent=indent, allow_nan=False)
    except ValueError:
        at = _non_finite_at(doc, "") or "document"
        raise OutputError(f"{at}: is not a finite number; JSON cannot hold it") from None


__all__ = ["MAX_DEPTH", "as_finite", "dumps_json", "parse_json", "read_json"]
