"""Exact Euclidean Steiner minimal trees (SMT) for small terminal sets.

`steiner_tree(points)` returns the shortest network joining n terminals in the plane when extra
(Steiner) points may be added. It stands in for GeoSteiner for n <= `MAX_TERMINALS` (run time
is exponential in n) and follows GeoSteiner's two phases (Winter and Zachariasen 1997):
generate every full Steiner tree (FST) that can be part of an SMT, then concatenate FSTs.

Facts used (Gilbert and Pollak 1968; Hwang, Richards and Winter 1992):

* Every Steiner point of an SMT has degree 3 and its edges meet at 120 degrees,
  u_1 + u_2 + u_3 = 0 for the unit vectors u_k along them; edges meet at >= 120 degrees at
  terminals. The SMT splits at terminals of degree >= 2 into full components: trees in which
  all k terminals are leaves, joined by k - 2 Steiner points.
* sqrt(3)/2 * MST <= SMT <= MST (Du and Hwang 1990).
* Bottleneck bound. Let B(a, b) be the longest edge on the MST path from a to b and MST_B(S)
  the minimum spanning tree of S under B. If removing a subtree T of an SMT leaves pieces
  that each contain exactly one terminal of S, MST edges of total length <= MST_B(S) rejoin
  them, so L(T) <= MST_B(S); for a full component F on S, L(F) <= MST_B(S).

FST generation (Melzak 1961; Winter 1985). Two terminals or pseudo-terminals p, q sharing a
Steiner point s are replaced by their equilateral point e = p + (q - p) exp(-i pi/3); s lies
on the arc from p to q (seen at 120 degrees) of the circle through p, q, e, and
|s - e| = |s - p| + |s - q| is the length of the subtree hanging from s (Simpson line).
Recursively, an FST rooted at terminal t with equilateral point e of the other terminals has
length |t - e|. The ray from e to s has a direction phi in a 60-degree window, and
arg(s - p) = phi - 60 deg, arg(s - q) = phi + 60 deg; with alpha = angle(p - e, s - e),
|s - p| = 2 R sin(alpha), R = |p - q| / sqrt(3). Each equilateral point keeps its feasible
window of phi, cut down by
  - the children's windows (s lies on the ray from p through p's own Steiner point, beyond
    p's circle: |s - p| >= the chord of p's circle in that direction), and
  - the bottleneck bound on the subtree p plus edge to s: |s - p| <= min over terminals y
    below q of MST_B(P + y);
an empty window prunes the point. Every FST is generated once, from its lowest terminal t and
an equilateral point of terminals > t. A candidate is kept only if it passes L <= MST_B(S)
and back-substitution (s = second intersection of the line from the parent through e with e's
circle) yields a full Steiner tree: all edges > 0 and u_1 + u_2 + u_3 = 0 at every Steiner
point. Such a tree is the unique minimum of the convex length function of its topology;
degenerate candidates (a Steiner point on a terminal) are dropped, their trees being
concatenations of smaller FSTs.

Concatenation. Each acyclic set of FSTs (the shortest one per terminal set) is completed into
a spanning tree by Kruskal over the MST edges (enough, by the cycle property); the shortest
completed tree is the SMT. Coincident terminals are solved once and joined by zero-length
edges; coordinates are centred and scaled to unit spread before solving.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np

MAX_TERMINALS = 12
"""Largest number of distinct terminals accepted (run time grows exponentially with n)."""

_ROTATE = cmath.exp(-1j * math.pi / 3)  # e = p + (q - p) * _ROTATE lies right of p -> q
_SIXTY = math.pi / 3
_WINDOW_SLACK = 1e-9  # rad; windows are widened by this much so that no FST is lost to rounding
_BOUND_SLACK = 1e-9  # relative slack on the bottleneck bounds
_MIN_EDGE = 1e-10  # in units of the point spread; a shorter FST edge makes the FST degenerate
_BALANCE_TOL = 1e-7  # max |u_1 + u_2 + u_3| at a Steiner point of an accepted FST
_DUPLICATE_TOL = 1e-12  # in units of the point spread; closer terminals are merged

_Edge = tuple[int, int]  # terminal indices >= 0, Steiner points -1, -2, ...
_Window = tuple[float, float]  # centre and half-width of an angular interval, rad


@dataclass(frozen=True)
class SteinerTree:
    """A Steiner tree; `edges` index the rows of np.vstack([terminals, steiner_points]).

    length: m, sum of the edge lengths.
    steiner_points: (s, 2) float, m.
    edges: (m, 2) int.
    """

    length: float
    steiner_points: np.ndarray
    edges: np.ndarray


class _Eq:
    """A terminal (`terminal` >= 0) or the equilateral point of two disjoint sub-points.

    `centre`, `half`: window of the direction from `pos` to the Steiner point; `circle`,
    `radius`: circle through the two children and `pos`; `axis`: direction from `pos` to
    `circle`.
    """

    __slots__ = (
        "mask",
        "pos",
        "centre",
        "half",
        "left",
        "right",
        "circle",
        "radius",
        "axis",
        "terminal",
    )

    def __init__(self, mask: int, pos: complex, window: _Window, terminal: int = -1) -> None:
        self.mask = mask
        self.pos = pos
        self.centre, self.half = window
        self.terminal = terminal
        self.left: _Eq | None = None
        self.right: _Eq | None = None
        self.circle = pos
        self.radius = self.axis = 0.0


@dataclass(frozen=True)
class _Fst:
    mask: int
    length: float
    steiner: list[complex]
    edges: list[_Edge]


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _intersect(window: _Window, centre: float, half: float) -> _Window | None:
    """Intersection of two angular windows, each narrower than pi; None if empty."""
    c0, h0 = window
    d = _wrap(centre - c0)
    lo = max(-h0, d - half)
    hi = min(h0, d + half)
    if hi < lo - _WINDOW_SLACK:
        return None
    if hi < lo:
        lo = hi = 0.5 * (lo + hi)
    return c0 + 0.5 * (lo + hi), 0.5 * (hi - lo)


def _members(mask: int) -> list[int]:
    return [i for i in range(mask.bit_length()) if mask >> i & 1]


def _mst(z: list[complex]) -> list[tuple[float, int, int]]:
    """Prim's minimum spanning tree; edges (length, i, j) sorted by length."""
    best = [(abs(w - z[0]), 0) for w in z]
    todo = set(range(1, len(z)))
    out = []
    while todo:
        j = min(todo, key=lambda k: best[k][0])
        todo.remove(j)
        out.append((best[j][0], best[j][1], j))
        for k in todo:
            d = abs(z[k] - z[j])
            if d < best[k][0]:
                best[k] = (d, j)
    return sorted(out)


def _bottleneck(n: int, mst: list[tuple[float, int, int]]) -> list[list[float]]:
    """B[a][b] = longest edge on the MST path from a to b."""
    adjacent: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for w, i, j in mst:
        adjacent[i].append((j, w))
        adjacent[j].append((i, w))
    table = [[0.0] * n for _ in range(n)]
    for a in range(n):
        stack = [(a, -1, 0.0)]
        while stack:
            v, previous, w = stack.pop()
            table[a][v] = w
            stack.extend((u, v, max(w, x)) for u, x in adjacent[v] if u != previous)
    return table


def _tree_length(members: list[int], dist: list[list[float]]) -> float:
    """Length of the minimum spanning tree of `members` under the matrix `dist`."""
    best = {k: dist[members[0]][k] for k in members[1:]}
    total = 0.0
    while best:
        j = min(best, key=best.__getitem__)
        total += best.pop(j)
        for k in best:
            best[k] = min(best[k], dist[j][k])
    return total


class _Bounds:
    """Bottleneck distances of the terminals and the cached bounds MST_B(mask)."""

    def __init__(self, z: list[complex], mst: list[tuple[float, int, int]]) -> None:
        self._b = _bottleneck(len(z), mst)
        self._trees: dict[int, float] = {}

    def tree(self, mask: int) -> float:
        """MST_B of the terminal set `mask`, slightly enlarged against rounding."""
        if mask not in self._trees:
            self._trees[mask] = _tree_length(_members(mask), self._b) * (1.0 + _BOUND_SLACK)
        return self._trees[mask]

    def reach(self, inner: int, outer: int) -> float:
        """Bound on |s - p| for a child p of terminals `inner` and sibling terminals `outer`."""
        return min(self.tree(inner | 1 << y) for y in _members(outer)) + _MIN_EDGE


def _child_window(
    window: _Window, child: _Eq, sign: float, end: float, radius: float, reach: float
) -> _Window | None:
    """Cut the window of s by one child, seen from e in direction `end`; None if empty.

    alpha = |phi - end| and |s - child| = 2 radius sin(alpha) <= reach; for a pseudo-terminal
    also |s - child| >= its chord toward s, and the ray child -> s lies in its window.
    """
    alpha_hi = math.asin(min(1.0, reach / (2.0 * radius)))
    alpha_lo = 0.0
    if child.terminal < 0:
        tilt = min(0.5 * math.pi, abs(_wrap(child.centre - child.axis)) + child.half)
        alpha_lo = math.asin(min(1.0, child.radius * math.cos(tilt) / radius))
    cut = _intersect(window, end - sign * 0.5 * (alpha_lo + alpha_hi), 0.5 * (alpha_hi - alpha_lo))
    if cut is None or child.terminal >= 0:
        return cut
    return _intersect(cut, child.centre + sign * _SIXTY, child.half)


def _merge(p: _Eq, q: _Eq, reach_p: float, reach_q: float) -> _Eq | None:
    """Equilateral point right of p -> q with its window, or None if it is pruned."""
    chord = q.pos - p.pos
    if abs(chord) < _MIN_EDGE:
        return None
    e = p.pos + chord * _ROTATE
    radius = abs(chord) / math.sqrt(3.0)
    axis = cmath.phase(0.5 * (p.pos + q.pos) - e)
    window: _Window | None = (axis, _SIXTY / 2)
    for child, sign, reach in ((p, 1.0, reach_p), (q, -1.0, reach_q)):
        window = _child_window(window, child, sign, axis + sign * _SIXTY / 2, radius, reach)
        if window is None:
            return None
    eq = _Eq(p.mask | q.mask, e, window)
    eq.left, eq.right = p, q
    eq.circle = (p.pos + q.pos + e) / 3.0
    eq.radius, eq.axis = radius, axis
    return eq


def _equilateral_points(z: list[complex], bounds: _Bounds) -> list[_Eq]:
    """All unpruned equilateral points over terminals 1..n-1, by increasing size.

    p and q are paired only if |p - q| <= |s - p| + |s - q| <= reach_p + reach_q.
    """
    unconstrained = (0.0, math.pi)
    by_mask = {1 << i: [_Eq(1 << i, z[i], unconstrained, i)] for i in range(1, len(z))}
    out: list[_Eq] = []
    for size in range(2, len(z)):
        masks = [m for m in by_mask if m.bit_count() < size]
        pairs = [
            (a, b)
            for a in masks
            for b in masks
            if a < b and not a & b and (a | b).bit_count() == size
        ]
        for mp, mq in pairs:
            reach_p, reach_q = bounds.reach(mp, mq), bounds.reach(mq, mp)
            for p in by_mask[mp]:
                for q in by_mask[mq]:
                    if abs(q.pos - p.pos) > reach_p + reach_q:
                        continue
                    for e in (_merge(p, q, reach_p, reach_q), _merge(q, p, reach_q, reach_p)):
                        if e is not None:
                            by_mask.setdefault(e.mask, []).append(e)
                            out.append(e)
    return out


def _place(
    eq: _Eq, parent: complex, z: list[complex], steiner: list[complex], edges: list[_Edge]
) -> complex | None:
    """Append the Steiner point of `eq` toward `parent` and its subtree.

    Returns the Steiner point, or None unless the subtree is full with 120-degree angles.
    """
    u = parent - eq.pos
    if abs(u) < _MIN_EDGE:
        return None
    u /= abs(u)
    d = eq.circle - eq.pos
    s = eq.pos + 2.0 * (d.real * u.real + d.imag * u.imag) * u
    sid = -1 - len(steiner)
    steiner.append(s)
    if abs(parent - s) < _MIN_EDGE:
        return None
    balance = (parent - s) / abs(parent - s)
    for child in (eq.left, eq.right):
        if child.terminal >= 0:
            end: complex | None = z[child.terminal]
            edges.append((sid, child.terminal))
        else:
            edges.append((sid, -1 - len(steiner)))
            end = _place(child, s, z, steiner, edges)
        if end is None or abs(end - s) < _MIN_EDGE:
            return None
        balance += (end - s) / abs(end - s)
    return s if abs(balance) < _BALANCE_TOL else None


def _realise(eq: _Eq, t: int, z: list[complex]) -> _Fst | None:
    """The FST joining terminal t to the equilateral point `eq`, or None if it is not full."""
    steiner: list[complex] = []
    edges: list[_Edge] = [(t, -1)]
    if _place(eq, z[t], z, steiner, edges) is None:
        return None
    nodes = [*z, *steiner]  # Steiner id -1 - k is nodes[len(z) + k]
    length = sum(abs(nodes[_node(a, len(z))] - nodes[_node(b, len(z))]) for a, b in edges)
    return _Fst(eq.mask | 1 << t, length, steiner, edges)


def _full_components(z: list[complex], bounds: _Bounds) -> list[_Fst]:
    """The shortest valid FST (>= 3 terminals) per terminal set that passes L <= MST_B(S)."""
    best: dict[int, _Fst] = {}
    for eq in _equilateral_points(z, bounds):
        lowest = (eq.mask & -eq.mask).bit_length() - 1
        for t in range(lowest):
            w = z[t] - eq.pos
            if abs(_wrap(cmath.phase(w) - eq.centre)) > eq.half + _WINDOW_SLACK:
                continue
            mask = eq.mask | 1 << t
            if abs(w) > bounds.tree(mask):
                continue
            fst = _realise(eq, t, z)
            if fst is not None and (mask not in best or fst.length < best[mask].length):
                best[mask] = fst
    return list(best.values())


def _complete(
    components: list[int], mst: list[tuple[float, int, int]]
) -> tuple[float, list[_Edge]]:
    """Kruskal over the MST edges joining the terminal sets `components` (bit masks)."""
    label = {i: c for c, mask in enumerate(components) for i in _members(mask)}
    parent = list(range(len(components)))

    def root(c: int) -> int:
        while parent[c] != c:
            parent[c] = parent[parent[c]]
            c = parent[c]
        return c

    total = 0.0
    edges = []
    for w, i, j in mst:
        a, b = root(label[i]), root(label[j])
        if a != b:
            parent[a] = b
            total += w
            edges.append((i, j))
    return total, edges


def _concatenate(
    n: int, fsts: list[_Fst], mst: list[tuple[float, int, int]]
) -> tuple[list[_Fst], list[_Edge]]:
    """The shortest spanning tree made of an acyclic subset of `fsts` plus MST edges."""
    singletons = [1 << i for i in range(n)]
    best_length, edges = _complete(singletons, mst)
    best: tuple[list[_Fst], list[_Edge]] = ([], edges)

    def search(start: int, components: list[int], chosen: list[_Fst], length: float) -> None:
        nonlocal best_length, best
        for k in range(start, len(fsts)):
            fst = fsts[k]
            touched = [c for c in components if c & fst.mask]
            if any((c & fst.mask).bit_count() > 1 for c in touched):  # would close a cycle
                continue
            merged = fst.mask
            for c in touched:
                merged |= c
            rest = [c for c in components if not c & fst.mask] + [merged]
            extra, edges = _complete(rest, mst)
            if length + fst.length + extra < best_length:
                best_length, best = length + fst.length + extra, ([*chosen, fst], edges)
            search(k + 1, rest, [*chosen, fst], length + fst.length)

    search(0, singletons, [], 0.0)
    return best


def _solve(z: list[complex]) -> tuple[list[complex], list[_Edge]]:
    """SMT of distinct normalised terminals: Steiner points and edges."""
    mst = _mst(z)
    fsts = _full_components(z, _Bounds(z, mst)) if len(z) >= 3 else []
    chosen, edges = _concatenate(len(z), fsts, mst)
    steiner: list[complex] = []
    for fst in chosen:
        offset = len(steiner)
        steiner.extend(fst.steiner)
        edges.extend((_shift(a, offset), _shift(b, offset)) for a, b in fst.edges)
    return steiner, edges


def _shift(node: int, offset: int) -> int:
    return node if node >= 0 else node - offset


def _node(node: int, n: int) -> int:
    """Index of a terminal (>= 0) or Steiner id -1 - k into [terminals; Steiner points]."""
    return node if node >= 0 else n - 1 - node


def _distinct(points: np.ndarray) -> tuple[list[int], list[_Edge]]:
    """Indices of the distinct points and (kept, duplicate) index pairs for the others."""
    if len(points) == 0:
        return [], []
    gap = np.linalg.norm(points[:, None] - points[None], axis=-1)
    close = gap <= _DUPLICATE_TOL * float(np.ptp(points, axis=0).max())
    keep: list[int] = []
    duplicates: list[_Edge] = []
    for i in range(len(points)):
        twin = next((k for k in keep if close[k, i]), None)
        if twin is None:
            keep.append(i)
        else:
            duplicates.append((twin, i))
    return keep, duplicates


def steiner_tree(points: np.ndarray) -> SteinerTree:
    """Exact Euclidean Steiner minimal tree of `points`, (n, 2) float, m.

    Raises ValueError for non-finite coordinates or more than `MAX_TERMINALS` distinct points.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if not np.isfinite(points).all():
        raise ValueError("terminal coordinates must be finite")
    keep, duplicates = _distinct(points)
    if len(keep) > MAX_TERMINALS:
        raise ValueError(
            f"{len(keep)} distinct terminals; the exact solver takes at most {MAX_TERMINALS}"
        )
    origin = points[keep].mean(axis=0) if keep else np.zeros(2)
    scale = float(np.abs(points[keep] - origin).max()) if keep else 0.0
    scale = scale if scale > 0.0 else 1.0
    unit = (points[keep] - origin) / scale
    steiner, local = _solve([complex(x, y) for x, y in unit])
    steiner_points = np.array([[w.real, w.imag] for w in steiner]).reshape(-1, 2) * scale + origin
    rows = [*keep, *range(len(points), len(points) + len(steiner))]
    edges = np.array(
        [(rows[_node(a, len(keep))], rows[_node(b, len(keep))]) for a, b in local] + duplicates,
        dtype=int,
    )
    edges = edges.reshape(-1, 2)
    nodes = np.vstack([points, steiner_points])
    length = float(np.linalg.norm(nodes[edges[:, 0]] - nodes[edges[:, 1]], axis=1).sum())
    return SteinerTree(length, steiner_points, edges)


def steiner_length(points: np.ndarray) -> float:
    """Length (m) of the Euclidean Steiner minimal tree of `points`, (n, 2) m."""
    return steiner_tree(points).length


def mst_length(points: np.ndarray) -> float:
    """Length (m) of the Euclidean minimum spanning tree of `points`, (n, 2) m."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) < 2:
        return 0.0
    return float(sum(w for w, _, _ in _mst([complex(x, y) for x, y in points])))
