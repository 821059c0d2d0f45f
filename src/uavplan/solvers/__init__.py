"""Solvers, grouped by guarantee, all with one call shape.

Which to pick:

- ``exact``: proven optimum over the speed levels (label-setting DP); the default when it
  finishes in the time limit. Up to n = 40 under cruise timing (``auto`` gives it n <= 20),
  n = 20 under flight timing.
- ``brute``: every visiting sequence; the slow reference for n <= 9.
- ``anneal``: simulated annealing seeded by greedy (the paper's method); any size, no proof.
- ``ils``: iterated local search from greedy with a budget of candidate evaluations that
  grows with n; any size, the best plans past exact's reach, reproducible from the seed.
- ``greedy``: the paper's nearest-first heuristic per speed level; instant, any size.
- ``auto`` (default): exact up to n = 20, from exact's own incumbent (greedy's plan, then an
  ils search on :func:`uavplan.solvers.exact.incumbent_evaluations`; annealing's plan with
  ``iterations`` up to n = 15, ils's with ``evaluations``): its proven optimum, or when the
  time limit stops it the better of its best and the incumbent; past exact's size limit,
  ils with its default evaluation budget (the time limit only stops it on a slow machine),
  so the plan depends on the seed alone.

``solve(problem, method="auto", time_limit_s=1.0, seed=0) -> Plan``. Every plan returned is
evaluated by :func:`uavplan.schedule.evaluate` and feasible.
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable, Mapping
from numbers import Integral, Real
from typing import Any

from uavplan.errors import OptionError, SolverError
from uavplan.jsonio import as_finite
from uavplan.problem import Problem
from uavplan.schedule import Plan
from uavplan.solvers import anneal, brute, exact, greedy, ils
from uavplan.solvers.base import Solver, labelled
from uavplan.solvers.speeds import best_speeds

_MODULES: tuple[Solver, ...] = (greedy, anneal, ils, brute, exact)
SOLVERS: dict[str, Solver] = {m.name: m for m in _MODULES}
"""The registry: name -> solver module (:class:`uavplan.solvers.base.Solver`: ``name``,
``guarantee``, ``reference``, ``supports(problem)``, ``solve(problem, *, time_limit_s, seed,
...)``)."""

METHODS: tuple[str, ...] = ("auto", *SOLVERS)

MAX_SEED = 2**32 - 1
"""Largest random seed (seeds are integers in [0, MAX_SEED])."""
MAX_ITERATIONS = 2**40
"""Most annealing iterations one may ask for (the time limit still cuts a run short)."""
MAX_TIME_LIMIT_S = 1e7
"""Longest time limit (s) one may give."""

AUTO_OPTIONS = ("iterations", "evaluations")
"""Options ``method="auto"`` takes."""

_ARGUMENT_NAMES = {
    "time_limit_s": "time_limit_s",
    "seed": "seed",
    "iterations": "iterations",
    "evaluations": "evaluations",
}


def check_arguments(
    time_limit_s: object,
    seed: object,
    options: Mapping[str, object] | None = None,
    names: Mapping[str, str] | None = None,
) -> None:
    """Raise :class:`~uavplan.errors.OptionError` unless the time limit is a finite number
    of seconds in (0, :data:`MAX_TIME_LIMIT_S`], the seed an integer in [0, :data:`MAX_SEED`]
    and any iteration count an integer in [0, :data:`MAX_ITERATIONS`].

    ``names`` renames the arguments in messages (the command line says ``--seed``).
    """
    call = {**_ARGUMENT_NAMES, **(names or {})}
    limit = as_finite(time_limit_s) if isinstance(time_limit_s, Real) else None
    if limit is None or not 0 < limit <= MAX_TIME_LIMIT_S:
        raise OptionError(
            f"{call['time_limit_s']}: must be a positive number of seconds (at most"
            f" {MAX_TIME_LIMIT_S:g}), got {time_limit_s!r}"
        )
    counts: list[tuple[str, object, int]] = [("seed", seed, MAX_SEED)]
    for key in ("iterations", "evaluations"):
        if options is not None and key in options and options[key] is not None:
            counts.append((key, options[key], MAX_ITERATIONS))
    for key, value, top in counts:
        if isinstance(value, bool) or not isinstance(value, Integral) or not 0 <= int(value) <= top:
            raise OptionError(f"{call[key]}: must be an integer in [0, {top}], got {value!r}")


def _auto(problem: Problem, *, time_limit_s: float, seed: int, **options: Any) -> Plan:
    for key in options:
        if key not in AUTO_OPTIONS:
            raise OptionError(f"auto: unknown option {key!r} (known: {', '.join(AUTO_OPTIONS)})")
    t0 = time.perf_counter()
    iterations = options.get("iterations")
    evaluations = options.get("evaluations")
    search_budget = None if evaluations is None else int(evaluations)
    status = None
    if problem.n <= exact.MAX_N:
        inc = None  # exact's own incumbent (greedy's plan, then a short ils search)
        if iterations is not None and problem.n <= exact.SMALL_MAX_N:
            inc = anneal.solve(
                problem, seed=seed, iterations=int(iterations), time_limit_s=time_limit_s / 4
            )
        elif search_budget is not None:
            inc = ils.solve(
                problem, seed=seed, evaluations=search_budget, time_limit_s=time_limit_s / 2
            )
        remaining = max(time_limit_s - (time.perf_counter() - t0), 1e-3)
        plan = exact.solve(problem, time_limit_s=remaining, seed=seed, incumbent=inc)
        status = plan.stats["status"]
        # exact returns its incumbent when it stops without a better plan
    else:
        plan = ils.solve(problem, time_limit_s=time_limit_s, seed=seed, evaluations=search_budget)
    stats = dict(plan.stats)
    if status is not None:
        stats["status"] = status
    stats["wall_ms"] = (time.perf_counter() - t0) * 1e3
    stats["auto_chose"] = plan.method
    return labelled(plan, f"auto/{plan.method}", optimal=plan.optimal, stats=stats)


def solve(
    problem: Problem,
    method: str = "auto",
    *,
    time_limit_s: float = 1.0,
    seed: int = 0,
    **options: Any,
) -> Plan:
    """Plan ``problem`` with ``method`` (one of :data:`METHODS`) within ``time_limit_s``.

    Options pass through to the solver (e.g. ``iterations`` for anneal, ``evaluations`` for
    ils; ``auto`` passes ``iterations`` to anneal and ``evaluations`` to ils). Raises
    :class:`~uavplan.errors.OptionError` (a ``ValueError``) for an unknown method or
    option, and for arguments out of range (see :func:`check_arguments`).
    """
    check_arguments(time_limit_s, seed, options)
    if method == "auto":
        return _auto(problem, time_limit_s=time_limit_s, seed=seed, **options)
    if method not in SOLVERS:
        raise OptionError(f"method: unknown {method!r} (known: {', '.join(METHODS)})")
    mod = SOLVERS[method]
    if not mod.supports(problem):
        raise OptionError(f"method: {method} does not support n = {problem.n} waypoints")
    fn: Callable[..., Plan] = mod.solve
    accepted = inspect.signature(fn).parameters
    for key in options:
        if key not in accepted:
            raise OptionError(f"{method}: unknown option {key!r}")
    return fn(problem, time_limit_s=time_limit_s, seed=seed, **options)


def kernels_of(method: str = "auto", n: int = 0, timing: str = "cruise") -> tuple[Any, ...]:
    """The compiled kernels that ``method`` runs on ``n`` waypoints under ``timing``
    (``cruise`` or ``flight``), as called from Python (their callees compile with them)."""
    from uavplan.solvers import exact_chunks
    from uavplan.solvers._kernels import anneal, brute, exact_bounded, greedy, ils, speeds
    from uavplan.solvers._kernels import exact as layered

    search = (greedy.greedy_kernel, ils.ils_kernel)  # ils's speeds kernel compiles into it
    dp: tuple[Any, ...] = (
        (layered.exact_kernel,) if timing == "flight" else (exact_bounded.exact_bounded_kernel,)
    )
    if timing != "flight" and n >= exact_chunks.MIN_N:  # its layers called from Python
        dp = (*exact_chunks.CALLED,)
    kernels = {
        "greedy": (greedy.greedy_kernel,),
        "anneal": (greedy.greedy_kernel, anneal.anneal_kernel, speeds.speeds_kernel),
        "brute": (brute.brute_kernel,),
        "exact": (*search, *dp),  # greedy's plan, ils's search from it, the DP
        "ils": search,
    }
    if method == "auto":
        method = "exact" if n <= exact.MAX_N else "ils"
    if method == "exact" and 0 < n and exact.incumbent_evaluations(n) == 0:
        return (greedy.greedy_kernel, *dp)  # greedy's plan alone is the incumbent
    return kernels.get(method, ())


def kernels_compiled(method: str = "auto", n: int = 0, timing: str = "cruise") -> bool:
    """Whether the kernels that ``method`` runs on ``n`` waypoints under ``timing``
    (:func:`kernels_of`) are already compiled and cached on disk from these sources (always
    true without numba), so that a first run can say it is about to compile them."""
    from uavplan._jit import cache_is_cold

    return not cache_is_cold(*kernels_of(method, n, timing))


__all__ = [
    "MAX_ITERATIONS",
    "MAX_SEED",
    "MAX_TIME_LIMIT_S",
    "METHODS",
    "SOLVERS",
    "Solver",
    "SolverError",
    "best_speeds",
    "check_arguments",
    "kernels_compiled",
    "kernels_of",
    "solve",
]
