"""Spanning-tree length bounds of the bounded exact kernel
(:mod:`uavplan.solvers._kernels.exact_bounded`): over the depot and the waypoints a visited
set has not visited, an edge weighing the shorter of its two legs (to the depot, the leg
into it), the minimum spanning tree's edges shortest first (any k + 1 legs of a completion
weigh at least the k + 1 shortest) and, with node penalties (Held and Karp), a lower bound
on the length of a completion that visits every one of them. The arguments are in
:mod:`uavplan.solvers.exact`."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit

PENALTY_ROUNDS = 150
"""Subgradient steps of :func:`tree_penalties`."""


@jit
def edge_m(dist: NDArray[np.float64], u: int, v: int) -> float:
    """Weight (m) of the edge between nodes ``u`` and ``v``: the shorter of the two legs
    between waypoints; with the depot (node 0), the leg into the depot."""
    if u == 0:
        return dist[v, 0]
    if v == 0:
        return dist[u, 0]
    return min(dist[u, v], dist[v, u])


@jit
def edge_weights(dist: NDArray[np.float64]) -> NDArray[np.float64]:
    """The symmetric matrix of :func:`edge_m` (m) over every pair of nodes (0 on the
    diagonal), read by the trees instead of two legs and a branch per edge."""
    n = dist.shape[0] - 1
    em = np.zeros((n + 1, n + 1))
    for u in range(n + 1):
        for v in range(u + 1, n + 1):
            w = edge_m(dist, u, v)
            em[u, v] = w
            em[v, u] = w
    return em


@jit
def penalized_tree(
    sp: int,
    em: NDArray[np.float64],
    pi: NDArray[np.float64],
    key: NDArray[np.float64],
    link: NDArray[np.float64],
    deg: NDArray[np.float64],
    edges: NDArray[np.float64],
) -> float:
    """Prim's minimum spanning tree over the depot and the waypoints not in ``sp``, an edge
    (u, v) weighing :func:`edge_m` (``em``: :func:`edge_weights`) plus ``pi[u] + pi[v]``
    (m). Fills ``deg`` with each node's degree in the tree and ``edges[1 ..]`` with its
    edges' plain weights (m), in the order added (``edges[0]``: how many); returns the
    tree's penalized weight (m).
    ``key`` and ``link`` are scratch (node-indexed; ``link`` -1 marks a node outside the
    graph or already in the tree)."""
    n = em.shape[0] - 1
    for q in range(1, n + 1):
        deg[q] = 0.0
        if not (sp >> (q - 1)) & 1:
            key[q] = em[0, q] + pi[0] + pi[q]
            link[q] = 0.0
        else:
            link[q] = -1.0
    deg[0] = 0.0
    total = 0.0
    e = 0
    while True:
        v = -1
        for q in range(1, n + 1):
            if link[q] >= 0.0 and (v < 0 or key[q] < key[v]):
                v = q
        if v < 0:
            break
        u = int(link[v])
        total += key[v]
        e += 1
        edges[e] = em[u, v]
        deg[u] += 1.0
        deg[v] += 1.0
        link[v] = -1.0
        for q in range(1, n + 1):
            if link[q] >= 0.0:
                w = em[v, q] + pi[v] + pi[q]
                if w < key[q]:
                    key[q] = w
                    link[q] = float(v)
    edges[0] = float(e)
    return total


@jit
def tree_penalties(em: NDArray[np.float64]) -> NDArray[np.float64]:
    """Node penalties (m) for :func:`penalized_tree` over every node, by subgradient steps
    toward a tree in which every node has degree 2 (a round trip through all of them). Any
    penalties give a valid bound; these make it tight for the sets that matter most.
    ``em``: the edge weights (m, :func:`edge_weights`)."""
    n = em.shape[0] - 1
    pi = np.zeros(n + 1)
    best_pi = np.zeros(n + 1)
    key = np.empty(n + 1)
    link = np.empty(n + 1)
    deg = np.empty(n + 1)
    edges = np.empty(n + 2)
    plain = penalized_tree(0, em, pi, key, link, deg, edges)
    best = plain
    step = 0.02 * plain / max(n, 1)
    for _ in range(PENALTY_ROUNDS):
        value = penalized_tree(0, em, pi, key, link, deg, edges) - 2.0 * pi.sum()
        if value > best:
            best = value
            best_pi[:] = pi
        norm = 0.0
        for q in range(n + 1):
            norm += (deg[q] - 2.0) ** 2
        if norm == 0.0:
            break
        for q in range(n + 1):
            pi[q] += step * (deg[q] - 2.0)
        step *= 0.97
    return best_pi


@jit
def penalized_order(em: NDArray[np.float64], pi: NDArray[np.float64]) -> NDArray[np.int64]:
    """Per waypoint node q (row q; row 0 unused), the other nodes (the depot 0 and the other
    waypoints) by increasing penalized edge weight :func:`edge_m` ``+ pi_q + pi_r`` (m), so
    that a set's cheapest edges of q are the first entries not in the set (``em``: the edge
    weights, :func:`edge_weights`)."""
    n = em.shape[0] - 1
    order = np.zeros((n + 1, max(n, 1)), dtype=np.int64)
    w = np.empty(n)
    nodes = np.empty(n, dtype=np.int64)
    for q in range(1, n + 1):
        c = 0
        for r in range(n + 1):
            if r != q:
                w[c] = em[q, r] + pi[q] + pi[r]
                nodes[c] = r
                c += 1
        by = np.argsort(w[:c], kind="mergesort")
        for b in range(c):
            order[q, b] = nodes[by[b]]
    return order
