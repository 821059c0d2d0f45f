"""The label pool's Pareto filter keeps exactly the non-dominated labels, one per distinct
(misses, time, energy), whatever their order and however many ties there are."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from uavplan.solvers._kernels.labels import NCOL, E, M, T, pareto_keep

N_MISS = 3
"""Misses the filter is told the labels can have (labels hold 0 .. N_MISS + 1)."""

# Small grids make ties in time, energy and misses frequent.
labels = st.lists(
    st.tuples(
        st.integers(0, N_MISS + 1),
        st.sampled_from([0.0, 1.0, 1.5, 2.0, 7.25]),
        st.sampled_from([0.0, 0.5, 1.0, 3.0, 3.125]),
    ),
    min_size=0,
    max_size=40,
)


def dominates(a: tuple[int, float, float], b: tuple[int, float, float]) -> bool:
    """Whether ``a`` is no worse than ``b`` in misses, time and energy, and not equal."""
    return a != b and all(x <= y for x, y in zip(a, b, strict=True))


@given(labels)
def test_pareto_keep_is_the_non_dominated_set(rows: list[tuple[int, float, float]]) -> None:
    cand = np.zeros((max(len(rows), 1), NCOL))
    for i, (m, t, e) in enumerate(rows):
        cand[i, M], cand[i, T], cand[i, E] = m, t, e
    kept = pareto_keep(cand, len(rows), N_MISS)
    got = [(int(cand[x, M]), float(cand[x, T]), float(cand[x, E])) for x in kept]
    assert all(0 <= int(x) < len(rows) for x in kept)
    assert len(set(int(x) for x in kept)) == len(kept), "a row kept twice"
    assert len(set(got)) == len(got), "two kept labels are equal"
    front = {r for r in rows if not any(dominates(o, r) for o in rows)}
    assert set(got) == front
