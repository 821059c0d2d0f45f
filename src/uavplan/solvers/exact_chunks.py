"""The bounded exact kernel with its large layers grown in parts, on threads.

:func:`uavplan.solvers._kernels.exact_bounded.exact_bounded_kernel` grows each layer
(the visited sets of one size) from the previous one, visited set by visited set. The sets
of a layer are independent of each other but for the best plan so far, which bounds every
candidate. :func:`solve_in_chunks` runs the same layers from Python: a layer grown from at
least :data:`MIN_LABELS` labels is cut into :data:`CHUNKS` runs of consecutive visited sets
with about as many labels each, and each run is grown by the compiled
:func:`~uavplan.solvers._kernels.exact_bounded_layers.grow_layer` (which releases the
interpreter's lock) on a pool of threads, into a trail and label pool of its own. The runs
are then joined in their order: their trail entries appended to the trail (a label's
parent is in an earlier layer, so no entry of a run points into another), their labels,
states and power rows concatenated, and the plans each run closed taken in the runs' order,
each replacing the best when strictly better (:func:`~uavplan.solvers._kernels.common.better`).

Why the plan is the kernel's: each run bounds its candidates against the best plan as the
layer began, improved only by its own plans, which is never better than the kernel's best
at the same point. A weaker best drops fewer labels by the bounds and never one the kernel
keeps (the bounds' argument in :mod:`uavplan.solvers.exact`); a label the kernel keeps can
only give way, in the Pareto filter, to one kept in excess that dominates it, whose
completions are then no worse. A run's plans replace its best in the kernel's order, and
the runs' bests are taken in the runs' order, so the first strictly best plan of the layer
is the one kept: the returned plan is the kernel's, except when two optima's energies lie
within the tie slack (as with another incumbent). More labels may be stored than by the
kernel when a layer improves the best plan; with the ils incumbent the best is rarely
improved within a layer, and on the scaling suite at n = 20-30 the labels stored are the
same.

The cut depends on the layer alone, never on the number of threads, so the labels, the
plan and the figures are the same with one thread as with eight; the threads only change
the time. Small layers (and problems below :data:`MIN_N` waypoints, which the compiled
kernel runs whole) are grown in one piece.
"""

from __future__ import annotations

import itertools
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import NDArray

from uavplan.solvers._kernels.common import better, now
from uavplan.solvers._kernels.exact_bounded import (
    finish,
    grown_trail,
    layer_zero,
    problem_bounds,
)
from uavplan.solvers._kernels.exact_bounded_layers import (
    Layer,
    Prev,
    Problem,
    Trail,
    grow_layer,
    layer_room,
    regroup,
)

MIN_N = 16
"""Waypoints from which :func:`uavplan.solvers.exact.solve` runs the bounded kernel in
parts (:func:`solve_in_chunks`); below it, the compiled kernel runs whole (a paper
instance's layers are far too small to gain from threads, and each call from Python costs
tens of microseconds)."""
MIN_LABELS = 2048
"""Labels of the previous layer from which a layer is grown in :data:`CHUNKS` parts."""
CHUNKS = 8
"""Parts a large layer is cut into (more than the threads, so that a part slower than the
others leaves no thread idle for long)."""

CALLED = (
    now,
    better,
    layer_zero,
    problem_bounds,
    grow_layer,
    layer_room,
    regroup,
    grown_trail,
    finish,
)
"""The compiled kernels :func:`solve_in_chunks` calls from Python (their callees compile with
them), for :func:`uavplan.solvers.kernels_of`."""

Best = tuple[int, int, float, int]
"""The best plan so far: misses, skipped, energy (Wh) and trail entry (-2 the incumbent,
-1 fly nowhere)."""
Bound = tuple[int, int, float, float, int]
"""The kernel's last five arguments: the incumbent's misses, skipped and energy (Wh), the
time limit (s) and the most labels to store."""
KernelResult = tuple[int, NDArray[np.int64], int, NDArray[np.int64], int, int, float, int, int]
"""The results of :func:`~uavplan.solvers._kernels.exact_bounded.exact_bounded_kernel`."""


def default_threads() -> int:
    """Threads for the parts of a layer: the processors this process may run on, at most
    :data:`CHUNKS`."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(cores, CHUNKS))


def cuts(st_cnt: NDArray[np.int64], g_first: NDArray[np.int64], parts: int) -> list[int]:
    """The visited sets (groups, by their first state ``g_first``; labels per state
    ``st_cnt``) at which to cut a layer into at most ``parts`` runs of about as many labels
    (each cut at the group boundary nearest to its share): increasing group indices from 0
    to the number of groups, no run empty."""
    ng = g_first.size - 1
    ends = np.cumsum(st_cnt)[g_first[1:] - 1]  # labels up to the end of each group
    total = int(ends[-1])
    out = [0]
    for c in range(1, parts):
        target = total * c / parts
        g = int(np.searchsorted(ends, target))  # the first group ending at or past it
        if g < ng and (g == 0 or ends[g] - target <= target - ends[g - 1]):
            g += 1  # its end is the nearer: cut after it
        if out[-1] < g < ng:
            out.append(g)
    out.append(ng)
    return out


def solve_in_chunks(
    problem: Problem,
    bound: Bound,
    *,
    threads: int = 1,
    min_labels: int = MIN_LABELS,
) -> KernelResult:
    """The bounded kernel's proven optimum, with its results
    (:func:`~uavplan.solvers._kernels.exact_bounded.exact_bounded_kernel`, whose first ten
    arguments are ``problem`` and the other five ``bound``), each layer grown from at least
    ``min_labels`` labels in :data:`CHUNKS` parts on ``threads`` threads (see the module
    docstring)."""
    kind, p, dist, pay, dl, sv, levels, mtom, m0, _ = problem
    ub_m, ub_s, ub_e, time_limit, max_labels = bound
    t0 = now()
    n = dist.shape[0] - 1
    args = problem
    fixed = problem_bounds(kind, p, dist, pay, dl, sv, levels, mtom, m0)
    cap = max(max_labels, 1) + 1
    trail, best, prev = layer_zero(kind, p, n, levels, mtom, m0, ub_m, ub_s, ub_e, cap)
    used, created, status = 1, 0, 0
    with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
        for k in range(1, n + 1):
            st_cnt, g_first = prev[6], prev[8]
            ng = prev[7].size
            if ng == 0:
                break
            if int(st_cnt.sum()) >= min_labels and ng >= 2:
                bounds = cuts(st_cnt, g_first, CHUNKS)
                parts = list(itertools.pairwise(bounds))
                left = max_labels - used

                def grow_part(part: tuple[int, int], k: int = k, prev: Prev = prev,
                              left: int = left, best: Best = best,
                              ) -> tuple[tuple[int, int, int, Best, Layer], Trail]:  # fmt: skip
                    g0, g1 = part
                    x0, x1 = int(prev[8][g0]), int(prev[8][g1])
                    room = max(layer_room(prev[6], x0, x1, n, k, levels.size, left, 0), 1)
                    own: Trail = (
                        np.empty(room, dtype=np.int32),
                        np.empty(room, dtype=np.int8),
                        np.empty(room, dtype=np.int8),
                    )
                    out = grow_layer(*args, k, fixed, prev, own, 0, left, best, t0, time_limit,
                                     g0, g1)  # fmt: skip
                    return out, own

                grown = list(pool.map(grow_part, parts))
                status, used, made, best, trail, layer = joined(grown, trail, used, best, cap,
                                                                levels.size)  # fmt: skip
            else:
                room = layer_room(st_cnt, 0, st_cnt.size, n, k, levels.size, max_labels, used)
                if used + room > trail[0].size:
                    trail = grown_trail(trail, used, min(cap, max(2 * trail[0].size, used + room)))
                status, used, made, best, layer = grow_layer(
                    *args, k, fixed, prev, trail, used, max_labels, best, t0, time_limit, 0, ng
                )
            created += made
            if status != 0:
                break
            prev = next_prev(layer)
    return finish(kind, p, pay, levels, mtom, m0, trail, best, status, used, created)


def next_prev(layer: Layer) -> Prev:
    """A grown layer as the previous one of the next: its states by (set, last waypoint)
    and their groups (:func:`~uavplan.solvers._kernels.exact_bounded_layers.regroup`)."""
    pool_t, pool_e, pool_m, base, last, start, cnt, sets, mass, nst, rows, power = layer
    order, g_set, g_first, g_mass, g_row = regroup(sets, last, mass, rows, nst)
    return (pool_t, pool_e, pool_m, base, last[order], start[order], cnt[order], g_set, g_first,
            g_mass, g_row, power)  # fmt: skip


def joined(
    grown: list[tuple[tuple[int, int, int, Best, Layer], Trail]],
    trail: Trail,
    used: int,
    best: Best,
    cap: int,
    nlev: int,
) -> tuple[int, int, int, Best, Trail, Layer]:
    """The parts of a layer (each grown into its own trail from entry 0, against ``best``)
    joined in their order onto ``trail`` (``used`` entries; grown as needed, at most ``cap``
    entries): (status: the first part's that stopped, else 0, or 3 when the parts together
    pass the cap, where the parts from the first that does not fit are left out; trail
    length; labels created; best plan; trail; the joined layer)."""
    status, made = 0, 0
    start_best = best
    pools_t, pools_e, pools_m = [], [], []
    lasts, starts, counts, sets, masses, rows, powers = [], [], [], [], [], [], []
    at = used  # trail entry of the next part's first label
    nrow = 0  # power rows before the next part's
    for (st, u, created, part_best, layer), own in grown:
        made += created
        if status == 0:
            status = st
        if at + u > cap - 1:  # the parts together pass the label cap: the rest is left out
            status = 3
            break
        if at + u > trail[0].size:
            trail = grown_trail(trail, at, min(cap, max(2 * trail[0].size, at + u)))
        for col in range(3):
            trail[col][at : at + u] = own[col][:u]
        if part_best[:3] != start_best[:3]:  # the part closed a strictly better plan
            cand = (part_best[0], part_best[1], part_best[2], part_best[3] + at)
            if better(cand[0], cand[1], cand[2], best[0], best[1], best[2]):
                best = cand
        pool_t, pool_e, pool_m, _, last, start, cnt, sset, mass, nst, row, power = layer
        pools_t.append(pool_t[:u])
        pools_e.append(pool_e[:u])
        pools_m.append(pool_m[:u])
        lasts.append(last[:nst])
        starts.append(start[:nst] + (at - used))
        counts.append(cnt[:nst])
        sets.append(sset[:nst])
        masses.append(mass[:nst])
        rows.append(row[:nst] + nrow)
        powers.append(power)
        nrow += power.shape[0]
        at += u
    nst_all = sum(x.size for x in lasts)
    layer_all: Layer = (
        np.concatenate(pools_t),
        np.concatenate(pools_e),
        np.concatenate(pools_m),
        used,
        np.concatenate(lasts),
        np.concatenate(starts),
        np.concatenate(counts),
        np.concatenate(sets),
        np.concatenate(masses),
        nst_all,
        np.concatenate(rows),
        np.concatenate(powers) if powers else np.empty((0, nlev)),
    )
    return status, at, made, best, trail, layer_all
