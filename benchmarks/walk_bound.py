"""A completion bound that knows its order: load-tracking walks with node penalties, measured
against the bounded exact kernel's own energy bound.

The kernel's energy bound on a completion of a state (visited set S, waypoint j, U the
waypoints left) knows the set U but not the order, and along the optima of the scaling suite
it is 0.60-0.75 of the energy really spent early in a flight (docs/performance.md). This
script builds, once per problem, a bound that knows the order and the mass along it, and
prints how much higher it is, so that whoever builds it into the kernel knows what it gives.

The bound. A completion with k further stops is a path j -> q_1 -> ... -> q_k -> D through
distinct waypoints of U. On the leg into q_i the mass is at least ``m_base`` (the take-off
mass less every delivery) plus the deliveries of q_i, ..., q_k and the pickups of q_1, ...,
q_(i-1): what S dropped or picked up and the deliveries the path skips only add to it.
With payloads rounded down to whole units of ``--unit`` kg and y those units on board, a
leg of l m costs at least ``l epm(m_base + y unit)`` (the least energy per metre over the
levels allowed at that mass: power grows with mass, and a heavier mass allows no more
levels), a stop's service at least its hover there, and the way home at least ``l
epm(m_base + y unit)``. ``F[r, q, y]``, the least of these costs over the walks from q
with r stops and y units on board that never turn straight back (per entry the best and
the second best with another first stop are kept), is a dynamic programme over (r, q, y),
and every completion is such a walk. With node penalties pi >= 0 added to each stop, a
path that visits each waypoint of U at most once and none of S costs at least
``F_pi[k, j, y] - pi(U)``; the penalties are tuned once per problem by ``--steps``
subgradient steps on the bound from the depot (k the best plan's stop count). A completion
with k stops starts with U's delivery units less those of the ``|U| - k`` it skips, so with
at least U's less the ``|U| - k`` largest: the least ``F_pi`` over that range, less pi(U),
bounds it (:func:`walk_bounds`, which also keeps the bound non-decreasing in k, as the
kernel's stop count needs).

Two measurements per instance, both against the kernel's own bound (the same
``group_bounds`` and ``state_bounds`` the kernel composes, as ``bound_gap.py`` does):

- along the proven optimum: at every stop, the kernel's bound on the energy of the stops
  the optimum still makes, and the larger of it and the walk bound, over the energy really
  spent (the median over the first half of the stops, and the least over all);
- at layer ``--layer`` of the kernel's own run (``exact_layers.census``): over every state
  it stores, the larger of the two bounds over the kernel's, for completions that skip as
  many as the best plan found by then (quantiles, and the share raised by 5 % or more);
  the share kept on the miss bound alone (the kernel's energy bound already above what
  the state's lightest label may still spend, the best plan's energy less the label's),
  and of the others the share the walk bound lifts above it (those it would cut unless
  they can miss fewer than the best plan); with ``--per-state N`` the same for N of its
  states, evenly spread, each with a table of its own (its waypoints left only, started
  from its waypoint at its mass, the penalties tuned for it; its time too): what
  penalties tuned per state would give.

Run: ``python3 benchmarks/walk_bound.py --sizes 25 --only service_M_C2`` (``--suite
paper``; ``--layer 7``, ``--steps 40``, ``--unit 0.002``, ``--time-limit 120``). Figures in
docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from uavplan.tolerances import ENERGY_TOL_WH

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))  # the instances and the layer loop of exact_layers.py
from exact_labels import instances, size_list  # noqa: E402
from exact_layers import census  # noqa: E402

INF = np.inf
SKIPS = 4
"""The walk bound is computed for completions skipping at most this many waypoints left."""

Walks = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]
"""``F[r, q, y]`` (Wh, penalties included), the node penalties pi (Wh) and each node's
delivery units."""


@njit(cache=True)
def walk_dp(
    dist: NDArray[np.float64],
    pu: NDArray[np.int64],
    pk: NDArray[np.int64],
    leg_wh: NDArray[np.float64],
    stop_wh: NDArray[np.float64],
    pi: NDArray[np.float64],
    out: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]],
) -> None:
    """Fill ``f1[r, q, y]``, the least penalized cost (Wh) of a walk from q with r stops and
    y units on board, then home, never turning straight back, and its first stop ``s1``;
    ``f2``/``s2`` the same with another first stop. A stop at v drops ``pu[v]`` units (a
    delivery) or takes ``pk[v]`` on (a pickup); ``leg_wh[y]`` is the least energy per metre
    (Wh/m) with y units on board, ``stop_wh[y, v]`` v's service hover (Wh) then."""
    f1, f2, s1, s2 = out
    n1 = dist.shape[0]
    units = f1.shape[2]
    f1[:] = INF
    f2[:] = INF
    s1[:] = -1
    s2[:] = -1
    for q in range(n1):
        for y in range(units):
            f1[0, q, y] = dist[q, 0] * leg_wh[y]  # home is no stop: a one-stop walk
            # from the start (the depot, or a state's waypoint) may go straight back
    for r in range(1, f1.shape[0]):
        for q in range(n1):
            for y in range(units):
                b1 = INF
                b2 = INF
                v1 = -1
                v2 = -1
                for v in range(1, n1):
                    if v == q or pu[v] > y:
                        continue
                    rest = y - pu[v] + pk[v]
                    if rest >= units:
                        continue
                    nxt = f2[r - 1, v, rest] if s1[r - 1, v, rest] == q else f1[r - 1, v, rest]
                    if nxt == INF:
                        continue
                    c = dist[q, v] * leg_wh[y] + stop_wh[y, v] + pi[v] + nxt
                    if c < b1:
                        b2, v2, b1, v1 = b1, v1, c, v
                    elif c < b2:
                        b2, v2 = c, v
                f1[r, q, y] = b1
                f2[r, q, y] = b2
                s1[r, q, y] = v1
                s2[r, q, y] = v2


@njit(cache=True)
def walk_visits(
    s1: NDArray[np.int64],
    s2: NDArray[np.int64],
    pu: NDArray[np.int64],
    pk: NDArray[np.int64],
    r: int,
    y: int,
    visits: NDArray[np.float64],
) -> None:
    """Count into ``visits`` the stops of the best walk from the depot with ``r`` stops and
    ``y`` units (where the best from a waypoint turns back, the walk takes the second best)."""
    visits[:] = 0.0
    q = 0
    prev = -1
    while r > 0:
        v = s1[r, q, y]
        if v == prev:
            v = s2[r, q, y]
        if v < 0:
            return
        visits[v] += 1.0
        prev = q
        y += pk[v] - pu[v]
        q = v
        r -= 1


def walk_table(a: Any, skips: int, target_wh: float, steps: int, unit_kg: float) -> Walks:
    """The walk table of kernel arrays ``a``, its penalties tuned by ``steps`` subgradient
    steps on the bound from the depot for completions skipping ``skips`` waypoints, towards
    ``target_wh`` (the best plan's energy, Wh); payload units of ``unit_kg`` kg."""
    from uavplan.power.kernel import power_at
    from uavplan.solvers._kernels.common import power_row

    kind, p, dist, pay, _, sv, levels, mtom, m0, _ = a[:10]
    n = dist.shape[0] - 1
    pu = np.zeros(n + 1, dtype=np.int64)
    pk = np.zeros(n + 1, dtype=np.int64)
    m_base = float(m0)
    for q in range(1, n + 1):
        if pay[q] > 0:
            m_base -= pay[q]
            pu[q] = int(np.floor(pay[q] / unit_kg))
        else:
            pk[q] = int(np.floor(-pay[q] / unit_kg))
    units = int(pu.sum() + pk.sum()) + 1
    row = np.empty(levels.size)
    leg_wh = np.empty(units)
    stop_wh = np.empty((units, n + 1))
    for y in range(units):
        mass = m_base + y * unit_kg
        top = power_row(kind, p, mass, levels, mtom, row, False)
        leg_wh[y] = min((row[k] / levels[k] for k in range(top + 1)), default=INF) / 3600.0
        stop_wh[y] = power_at(kind, p, mass, 0.0) * sv / 3600.0
    k_root = max(n - skips, 1)
    w_hi = int(pu.sum())
    w_lo = w_hi - int(np.sort(pu[1:])[::-1][:skips].sum())
    shape = (n + 1, n + 1, units)
    out = (np.empty(shape), np.empty(shape), np.empty(shape, np.int64), np.empty(shape, np.int64))
    pi = np.zeros(n + 1)
    best_pi, best_bound = pi.copy(), -INF
    visits = np.zeros(n + 1)
    scale = 2.0
    for step in range(steps):
        walk_dp(dist, pu, pk, leg_wh, stop_wh, pi, out)
        span = out[0][k_root, 0, max(w_lo, 0) : w_hi + 1]
        y_star = max(w_lo, 0) + int(np.argmin(span))
        bound = float(span.min()) - float(pi[1:].sum())
        if bound > best_bound:
            best_bound, best_pi = bound, pi.copy()
        walk_visits(out[2], out[3], pu, pk, k_root, y_star, visits)
        g = visits[1:] - 1.0
        norm = float(g @ g)
        if norm == 0.0 or target_wh <= bound:
            break
        pi[1:] = np.maximum(0.0, pi[1:] + scale * (target_wh - bound) / norm * g)
        if step % 5 == 4:
            scale *= 0.7
    walk_dp(dist, pu, pk, leg_wh, stop_wh, best_pi, out)
    return out[0], best_pi, pu


def walk_bounds(walks: Walks, s: int, node: int, nu: int) -> NDArray[np.float64]:
    """``b[k]``: the walk bound (Wh) on every completion of state (``s``, ``node``; ``nu``
    waypoints left) with at least k further stops, for k = ``nu - SKIPS`` to ``nu`` (0
    below; non-decreasing in k), lowered by a relative 1e-9 as the kernel's bounds are."""
    f1, pi, pu = walks
    n = pi.size - 1
    left = [q for q in range(1, n + 1) if not (s >> (q - 1)) & 1]
    w_u = int(sum(pu[q] for q in left))
    largest = sorted((int(pu[q]) for q in left), reverse=True)
    pen = float(sum(pi[q] for q in left))
    out = np.zeros(nu + 1)
    suffix = INF
    for k in range(nu, max(nu - SKIPS, 1) - 1, -1):
        w_lo = max(w_u - sum(largest[: nu - k]), 0)
        suffix = min(suffix, (float(f1[k, node, w_lo : w_u + 1].min()) - pen) * (1.0 - 1e-9))
        out[k] = suffix
    return out


def kernel_bounds(a: Any, fixed: Any, s: int, node: int) -> tuple[int, NDArray[np.float64]]:
    """The kernel's ``cum_wh`` of state (``s``, ``node``) (Wh per further-stop count) and how
    many waypoints are left, from the functions the kernel composes."""
    from uavplan.solvers._kernels.exact_bounded_tables import (
        SCRATCH_ROWS,
        cached_light,
        group_bounds,
        int_dict,
        state_bounds,
    )

    kind, p, dist, pay, dl, sv, levels, mtom, m0, _ = a[:10]
    n = dist.shape[0] - 1
    rows = np.zeros((SCRATCH_ROWS, 2 * n + 4))
    group_bounds(s & ~(1 << (node - 1)), dist, sv, fixed[1], fixed[9], fixed[10], rows)
    light = cached_light(
        int_dict(), np.zeros((4, 7)), s, kind, p, pay, levels, mtom, m0, fixed, np.zeros(8),
        np.empty(levels.size),
    )  # fmt: skip
    nu = state_bounds(s, node, dist, pay, dl, sv, fixed, light, rows)
    return nu, rows[3, : nu + 1].copy()


def along_optimum(
    problem: Any, plan: Any, a: Any, fixed: Any, walks: Walks
) -> list[tuple[int, int, float, float]]:
    """Per stop of ``plan`` with further stops: (stop, further stops, kernel bound / real,
    larger bound / real), real being the energy (Wh) the plan still spends."""
    index = {w.id: i + 1 for i, w in enumerate(problem.waypoints)}
    rows = []
    spent, s = 0.0, 0
    for i, wid in enumerate(plan.order):
        spent += plan.legs[i].energy_wh + plan.legs[i].hover_energy_wh
        node = index[wid]
        s |= 1 << (node - 1)
        k = len(plan.order) - i - 1
        if k == 0:
            break
        nu, cum = kernel_bounds(a, fixed, s, node)
        real = plan.energy_wh - spent
        walk = walk_bounds(walks, s, node, nu)[k] if k >= nu - SKIPS else 0.0
        rows.append((i + 1, k, cum[k] / real, max(cum[k], walk) / real))
    return rows


def at_layer(
    a: Any, fixed: Any, walks: Walks, layer: Any, best: Any
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Over the states of a finished layer (the kernel's ``Prev``) with completions skipping
    as many waypoints as the best plan ``best`` (misses, skips, Wh): the larger bound over
    the kernel's, and per state: where the kernel's bound is already above the energy the
    state's lightest label may still spend (the best plan's less the label's, so that only
    a completion with fewer misses, or as many and fewer skips, could win) -2 if the
    battery pays for more further stops than the best plan makes (by the kernel's bounds,
    as ``cannot_win`` counts them) and -1 if not (the miss bound alone keeps it); else 1
    where the walk bound is above that energy (the walks would cut it unless it can miss or
    skip fewer), else 0."""
    pool_e, last, start, cnt, g_set, g_first = (layer[i] for i in (1, 4, 5, 6, 7, 8))
    skips = int(best[1])
    out, over = [], []
    for g in range(g_set.size):
        s = int(g_set[g])
        for x in range(g_first[g], g_first[g + 1]):
            node = int(last[x]) + 1
            nu, cum = kernel_bounds(a, fixed, s, node)
            k = nu - skips
            if k >= 1 and cum[k] > 0:
                walk = walk_bounds(walks, s, node, nu)[k]
                out.append(max(cum[k], walk) / cum[k])
                e = float(pool_e[start[x] : start[x] + cnt[x]].min())
                need = float(best[2]) - e
                if cum[k] > need:
                    visits = int((e + cum[1:] <= float(a[9]) + ENERGY_TOL_WH).sum())
                    over.append(-2 if nu - visits < skips else -1)
                else:
                    over.append(int(walk > need))
    return np.array(out), np.array(over, dtype=np.int64)


def state_table(
    a: Any, s: int, node: int, target_wh: float, steps: int, unit_kg: float
) -> tuple[Walks, int]:
    """The walk table of state (``s``, ``node``) alone: its waypoints left and ``node`` as
    the start (row 0 the distances from it, column 0 those home, the mass at the state), its
    penalties tuned towards ``target_wh`` (Wh). Returns it and how many waypoints are left."""
    from uavplan.carried_mass import TERMS, set_mass

    kind, p, dist, pay, dl, sv, levels, mtom, m0, budget = a[:10]
    n = dist.shape[0] - 1
    keep = [0] + [q for q in range(1, n + 1) if not (s >> (q - 1)) & 1]
    sub = dist[np.ix_(keep, keep)].copy()
    sub[0, :] = dist[node, keep]
    sub[0, 0] = dist[node, 0]
    mass = set_mass(m0, pay, s, np.zeros(TERMS))
    sub_a = (kind, p, sub, pay[keep], dl[keep], sv[keep], levels, mtom, mass, budget)
    return walk_table(sub_a, 0, target_wh, steps, unit_kg), len(keep) - 1


def per_state(
    a: Any, fixed: Any, layer: Any, layer_e: Any, best: Any, args: argparse.Namespace
) -> tuple[NDArray[np.float64], NDArray[np.int64], float]:
    """For ``args.per_state`` states of a finished layer, evenly spread: the walk bound of
    the state's own table (:func:`state_table`, tuned towards a tenth above the energy its
    label must beat, the best plan's less the label's, or above the kernel's bound if
    larger) over the kernel's, for completions skipping as many as the best plan; per state
    -1 where the kernel's bound is already above the energy the label may still spend (the
    label is kept only as it may miss or skip fewer than the best plan), else 1 where the
    own bound is above it (the walks would cut the label unless it can miss or skip fewer),
    else 0; and the
    mean time (s) of one table."""
    g_set, g_first, last, start = layer[7], layer[8], layer[4], layer[5]
    states = [(int(g_set[g]), int(last[x]) + 1, int(start[x]))
              for g in range(g_set.size) for x in range(g_first[g], g_first[g + 1])]  # fmt: skip
    if not states:
        return np.zeros(0), np.zeros(0, dtype=np.int64), 0.0
    pick = np.linspace(0, len(states) - 1, min(args.per_state, len(states))).astype(int)
    out, cut, spent = [], [], 0.0
    for i in sorted(set(pick.tolist())):
        s, node, first = states[i]
        nu, cum = kernel_bounds(a, fixed, s, node)
        k = nu - int(best[1])
        if k < 1 or cum[k] <= 0:
            continue
        # the subgradient steps' target: a tenth above the larger of the energy the label
        # must beat and the kernel's bound (a target at the bound itself stalls the steps)
        need = float(best[2]) - float(layer_e[first])
        target = 1.1 * max(need, float(cum[k]))
        t0 = time.perf_counter()
        walks, left = state_table(a, s, node, target, args.steps, args.unit)
        spent += time.perf_counter() - t0
        own = walk_bounds(walks, 0, 0, left)[k]  # its own numbering: start 0, none visited
        out.append(max(cum[k], own) / cum[k])
        cut.append(-1 if cum[k] > need else int(own > need))
    return np.array(out), np.array(cut, dtype=np.int64), spent / max(len(out), 1)


def spread(ratios: NDArray[np.float64]) -> str:
    """The deciles and quartiles of bound ratios, and the share raised by 5 % or more."""
    q = np.quantile(ratios, [0.1, 0.25, 0.5, 0.75, 0.9])
    return (
        f"quantiles 0.1-0.9: {' '.join(f'{x:.3f}' for x in q)}; raised 5 % or more:"
        f" {100 * (ratios >= 1.05).mean():.0f} %"
    )


def study(path: Path, args: argparse.Namespace) -> str:
    """Both measurements on one instance, as text."""
    from uavplan.problem import problem_from_dict
    from uavplan.solvers import exact
    from uavplan.solvers._kernels.exact_bounded import problem_bounds
    from uavplan.solvers.base import arrays

    problem = problem_from_dict(json.loads(path.read_text()))
    plan = exact.solve(problem, time_limit_s=args.time_limit)
    name = f"{path.parent.name}/{path.stem}"
    if not plan.optimal:
        return f"{name}: not proven within {args.time_limit:g} s, left out"
    a = arrays(problem)
    fixed = problem_bounds(*a[:9])
    walks = walk_table(a, len(plan.skipped), plan.energy_wh, args.steps, args.unit)
    rows = along_optimum(problem, plan, a, fixed, walks)
    first = rows[: max(len(rows) // 2, 1)]
    lines = [
        f"{name}: along the optimum, bound / energy still spent, median over the first"
        f" {len(first)} stops: kernel {statistics.median(r[2] for r in first):.3f}, with the"
        f" walks {statistics.median(r[3] for r in first):.3f}; least over all"
        f" {len(rows)}: {min(r[2] for r in rows):.3f} -> {min(r[3] for r in rows):.3f}"
    ]
    seen: dict[str, Any] = {}

    def keep(k: int, layer: Any, best: Any) -> None:
        if k == args.layer:
            seen["ratios"], seen["over"] = at_layer(a, fixed, walks, layer, best)
            if args.per_state > 0:
                seen["own"], seen["cut"], seen["table_s"] = per_state(
                    a, fixed, layer, layer[1], best, args
                )

    census(problem, args.time_limit, keep)
    r = seen.get("ratios", np.zeros(0))
    over = seen.get("over", np.zeros(0, dtype=np.int64))
    if r.size:
        lines.append(
            f"  layer {args.layer}: {r.size} states, larger bound / kernel's, {spread(r)};"
            " kept as they may skip fewer (the kernel's"
            f" energy bound above what they may spend, the battery paying for more stops):"
            f" {100 * (over == -2).mean():.0f} %, on the miss bound alone:"
            f" {100 * (over == -1).mean():.0f} %; of"
            f" the others {100 * (over == 1).sum() / max(int((over >= 0).sum()), 1):.0f} %"
            " above it by the walks"
        )
    else:
        lines.append(f"  layer {args.layer}: no state")
    own = seen.get("own", np.zeros(0))
    cut = seen.get("cut", np.zeros(0, dtype=np.int64))
    if own.size:
        lines.append(
            f"  layer {args.layer}, each state's own table ({own.size} states): {spread(own)};"
            f" of the {int((cut >= 0).sum())} within the"
            f" energy the label may still spend by the kernel's bound, {int((cut == 1).sum())}"
            f" above it by their own; {1000 * seen['table_s']:.0f} ms a table"
        )
    return "\n".join(lines)


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line (bad values stop with one line)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--suite", choices=("paper", "scaling"), default="scaling")
    ap.add_argument("--sizes", default="25", help="Comma-separated sizes n.")
    ap.add_argument("--only", default="", help="Comma-separated instance names (e.g. M_C2).")
    ap.add_argument("--layer", type=int, default=7, help="Layer whose states are compared.")
    ap.add_argument("--steps", type=int, default=40, help="Subgradient steps for pi.")
    ap.add_argument("--unit", type=float, default=0.002, help="Payload unit (kg).")
    ap.add_argument(
        "--per-state", type=int, default=0,
        help="Also build this many states' own tables at the layer (slow: one each).",
    )  # fmt: skip
    ap.add_argument("--time-limit", type=float, default=120.0, help="Seconds per solve.")
    args = ap.parse_args(argv)
    args.size_list = size_list(args.sizes)
    if args.per_state < 0:
        raise SystemExit(f"--per-state: must be >= 0, got {args.per_state}")
    if args.layer < 1 or args.steps < 1:
        raise SystemExit("--layer and --steps: must be at least 1")
    if not 0 < args.unit <= 0.1:
        raise SystemExit(f"--unit: must be in (0, 0.1] kg, got {args.unit:g}")
    if not args.time_limit > 0:
        raise SystemExit(f"--time-limit: must be > 0 s, got {args.time_limit:g}")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse(argv)
    only = {x for x in args.only.split(",") if x}
    for path in instances(args.suite, args.size_list, only):
        print(study(path, args), flush=True)


if __name__ == "__main__":
    main()
