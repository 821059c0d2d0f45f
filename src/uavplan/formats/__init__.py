"""Mission files and pictures of a plan: readers and writers, one small module per format.

Every writer reads the :class:`~uavplan.schedule.Plan` built by
:func:`uavplan.schedule.evaluate` and never recomputes times, masses or energies itself.

=================  ==========================================================
module             what it reads or writes
=================  ==========================================================
``mission``        shared mission options and plan positions in WGS84
``mavlink_items``  MAVLink ``MISSION_ITEM_INT`` items of a plan (the one list
                   every mission file is written from)
``qgc``            QGroundControl ``.plan`` files: export, and import to a problem
``wpl``            QGC WPL 110 text missions (MAVProxy, pymavlink)
``geojson``        GeoJSON FeatureCollection of depot, stops and legs
``html``           a self-contained HTML page (plotly) with the route and charts
``png``            the same picture drawn with matplotlib
``planfile``       rebuilding a Plan from plan JSON and its problem
=================  ==========================================================

Optional dependencies are imported where they are needed; a missing one raises
:class:`~uavplan.errors.MissingDependencyError` naming the extra that installs it.
"""

from __future__ import annotations

from uavplan.errors import FormatError, require

__all__ = ["FormatError", "require"]
