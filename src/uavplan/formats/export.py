"""Dispatch of ``uavplan export`` / ``uavplan plan --html --png``: a plan to a file in one of
:data:`FORMATS`, written whole or not at all (a temporary file next to the target, then a
rename)."""

from __future__ import annotations

from pathlib import Path

from uavplan._files import write_text_atomic
from uavplan.formats import FormatError
from uavplan.formats.mission import MissionOptions, refuse_start_state
from uavplan.jsonio import dumps_json
from uavplan.schedule import Plan

FORMATS = ("qgc", "wpl", "mavlink", "geojson", "html", "png")
"""Export formats: QGroundControl .plan, QGC WPL 110, MAVLink items JSON, GeoJSON, HTML, PNG."""
TEXT_FORMATS = ("qgc", "wpl", "mavlink", "geojson")
"""Formats that may go to standard output."""


def render_text(plan: Plan, fmt: str, options: MissionOptions, *, show_tiles: bool = True) -> str:
    """The file text of ``plan`` in a text format (``qgc``, ``wpl``, ``mavlink``, ``geojson``,
    ``html``). Raises :class:`FormatError` for an unknown format or a plan with a start
    state."""
    refuse_start_state(plan, f"--format {fmt}")
    if fmt in ("qgc", "wpl", "mavlink"):
        options = options.for_plan(plan, fmt)
    if fmt == "qgc":
        from uavplan.formats.qgc import to_plan_text

        return to_plan_text(plan, options)
    if fmt == "wpl":
        from uavplan.formats.wpl import to_wpl_text

        return to_wpl_text(plan, options)
    if fmt == "mavlink":
        from uavplan.formats.mavlink_items import to_json

        return dumps_json(to_json(plan, options)) + "\n"
    if fmt == "geojson":
        from uavplan.formats.geojson import to_geojson

        return dumps_json(to_geojson(plan, options.origin)) + "\n"
    if fmt == "html":
        from uavplan.formats.html import to_html

        return to_html(plan, show_tiles=show_tiles)
    raise FormatError(f"--format: unknown {fmt!r} (known: {', '.join(FORMATS)})")


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically; raises :class:`FormatError` when it cannot."""
    try:
        write_text_atomic(path, text)
    except OSError as exc:
        raise FormatError(f"cannot write {path} ({exc.strerror})") from None


def export(
    plan: Plan,
    fmt: str,
    options: MissionOptions,
    output: Path | None,
    *,
    show_tiles: bool = True,
) -> str | None:
    """Write ``plan`` in ``fmt`` to ``output``; with no output, return the text (text formats
    only). Everything is rendered before anything is written."""
    if fmt not in FORMATS:
        raise FormatError(f"--format: unknown {fmt!r} (known: {', '.join(FORMATS)})")
    refuse_start_state(plan, f"--format {fmt}")
    if fmt == "png":
        if output is None:
            raise FormatError("--format png: give the file to write with -o")
        from uavplan.formats.png import write_png

        write_png(plan, output)
        return None
    if fmt in ("qgc", "wpl", "mavlink"):
        options = options.for_plan(plan, fmt)
    text = render_text(plan, fmt, options, show_tiles=show_tiles)
    if output is None:
        if fmt not in TEXT_FORMATS:
            raise FormatError(f"--format {fmt}: give the file to write with -o")
        return text
    write_text(output, text)
    return None
