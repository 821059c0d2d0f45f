"""Compiled kernels of the solvers (numba, with a pure-Python fallback), one module per concern.

Modules: :mod:`.common` (the problem as one tuple, clock, speed levels a mass allows, power
row, objective order, time limit), :mod:`.legs` (a leg's and a stop's time and energy under
the problem's timing), :mod:`.labels` (the Pareto label pool), :mod:`.tour` (one tour's
figures), and one module per algorithm: :mod:`.greedy`, :mod:`.anneal`, :mod:`.speeds`,
:mod:`.brute`, :mod:`.exact` (with :mod:`.exact_sets`), the alternative bounded exact
kernel :mod:`.exact_bounded` (with :mod:`.exact_bounded_tables`, :mod:`.exact_bounded_tree`,
:mod:`.exact_bounded_mass` and :mod:`.exact_bounded_layers`; cruise timing only),
:mod:`.ils` (with :mod:`.ils_tables`, :mod:`.ils_judge` and :mod:`.ils_moves`).

Conventions shared by every kernel:

- every kernel takes the problem as one :class:`~.common.KernelProblem`: node 0 is the
  depot, node ``i + 1`` is waypoint ``i``; ``dist_m`` is the (n+1, n+1) distance matrix
  (m); ``payload_kg``, ``deadline_s`` and ``service_s`` hold payload (kg), deadline (s)
  and service time (s) per node (index 0 unused);
- ``levels_ms`` are the quantized speeds (m/s, increasing); a leg flies at one level;
- under cruise timing a leg's energy is ``P(mass, v) * l / v / 3600`` Wh and a service
  hover ``P(mass, 0) * s / 3600`` Wh; under flight timing the flight model's take-off,
  legs, holds and landing (:mod:`.legs`); either is computed with the same expressions, in
  the same order, as :func:`uavplan.schedule.evaluate`, so a kernel's figures equal the
  evaluator's;
- the carried mass after a set of stops comes from :mod:`uavplan.carried_mass` (one
  correctly rounded sum), so it is the same bit for bit in every kernel and the evaluator;
- labels are (misses, time, energy): a label dominates another at the same state when it is
  no worse in all three;
- a ``time_limit`` (s) of 0 or less means none; a kernel cut by its limit returns the best
  result found so far and says so.
"""

from __future__ import annotations

from uavplan.solvers._kernels.anneal import anneal_kernel
from uavplan.solvers._kernels.brute import brute_kernel
from uavplan.solvers._kernels.exact import exact_kernel
from uavplan.solvers._kernels.greedy import greedy_kernel
from uavplan.solvers._kernels.ils import ils_kernel
from uavplan.solvers._kernels.speeds import speeds_kernel

__all__ = [
    "anneal_kernel",
    "brute_kernel",
    "exact_kernel",
    "greedy_kernel",
    "ils_kernel",
    "speeds_kernel",
]
