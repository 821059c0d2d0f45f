"""Floating-point tolerances shared by the evaluator and the solver kernels.

One place for every comparison slack, so that a kernel and :func:`uavplan.schedule.evaluate`
judge a plan with the same numbers.
"""

from __future__ import annotations

ENERGY_TOL_WH = 1e-9
"""Slack (Wh) on the energy budget: a plan is within budget when its energy is at most
budget + ENERGY_TOL_WH."""

SPEED_TOL_MS = 1e-9
"""Slack (m/s) on speed limits (the speed range and the thrust-limited maximum speed)."""

MASS_TOL_KG = 1e-12
"""Slack (kg) on the maximum take-off mass."""

ENERGY_TIE_WH = 1e-12
"""Two energies (Wh) closer than this count as a tie when objectives are compared: a plan
replaces the best one only if it is at least this much cheaper."""

KERNEL_AGREE_REL = 1e-9
"""Largest relative difference allowed between a kernel's own energy figure and the
evaluator's before the result is reported as a solver bug."""
