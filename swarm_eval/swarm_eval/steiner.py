"""Exact Euclidean Steiner minimal trees (SMT) for small terminal sets.

`steiner_tree(points)` returns the shortest network joining n terminals in the plane, allowed
to add Steiner points. It replaces GeoSteiner for n <= 10 (exponential beyond that) and follows
GeoSteiner's two phases: generate every full Steiner tree (FST) that can be part of an SMT,
then concatenate FSTs into the shortest tree spanning all terminals.

Facts used (Gilbert and Pollak 1968; Hwang, Richards and Winter 1992):

* In an SMT every Steiner point has degree 3 and its edges meet at 120 degrees,
  u_1 + u_2 + u_3 = 0 for the unit vectors u_k along its edges; every angle at a terminal is
  >= 120 degrees. The SMT splits at terminals of degree >= 2 into full components, in which
  every terminal is a leaf and there are k - 2 Steiner points for k terminals.
* Bounds: sqrt(3)/2 * MST <= SMT <= MST (Du and Hwang 1990, the Steiner ratio), and a full
  component F on terminals S of an SMT satisfies L(F) <= MST_B(S), the spanning tree of S
  under bottleneck distances B(a, b) = the longest edge on the MST path from a to b
  (remove F, reconnect its |S| pieces by MST edges).

FST generation (Melzak 1961, Winter 1985). Two terminals or pseudo-terminals p, q that share
a Steiner point s are replaced by their equilateral point e = p + (q - p) exp(-i pi/3); s lies
on the 120-degree arc from p to q of the circle through p, q, e, and the FST keeps its length
when p, q are replaced by e (Simpson line). The ray from e through s has a direction phi in the
60-degree window between the directions of p and q seen from e, and on that arc
arg(s - p) = phi - 60 deg and arg(s - q) = phi + 60 deg. Since s must in turn lie on the ray
from p through p's own Steiner point, each equilateral point carries its feasible window of
phi, the intersection of its own window with the children's windows shifted by +-60 deg; an
empty window prunes the equilateral point. An equilateral point e of terminal set A paired with
a terminal t < min(A) (so every FST is generated once, rooted at its lowest terminal) gives the
FST on A + {t} of length |t - e| when arg(t - e) is feasible; its Steiner points follow by
back-substitution (the second intersection of the line from the parent through e with e's
circle). A candidate is kept only if every edge has positive length and every Steiner point
satisfies u_1 + u_2 + u_3 = 0, i.e. it is a full Steiner tree, hence the unique minimum of the
convex length function of its topology; degenerate candidates (a Steiner point collapsing onto
a terminal) are dropped, their trees being concatenations of smaller FSTs. FSTs violating the
bottleneck bound are dropped too.

Concatenation. Every acyclic set of the surviving FSTs (at most one per terminal set, the
shortest) is completed into a spanning tree by Kruskal over the MST edges (the 2-terminal
FSTs; MST edges suffice by the cycle property); the shortest completed tree is the SMT.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np

MAX_TERMINALS = 12
"""Largest number of distinct terminals accepted (run time grows exponentially)."""

_ROTATE = cmath.exp(-1j * math.pi / 3)  # e = p + (q - p) * _ROTATE lies right of p -> q
_SIXTY = math.pi / 3
_WINDOW_SLACK = 1e-9  # rad; pruning windows are widened by this much (never prune a real FST)
_MIN_EDGE = 1e-10  # normalised units; a shorter FST edge means a degenerate FST
_BALANCE_TOL = 1e-7  # max |u_1 + u_2 + u_3| at a Steiner point of an accepted FST
_DUPLICATE_TOL = 1e-12  # relative to the point spread; closer terminals are merged
_BOUND_SLACK = 1e-9  # relative slack on the bottleneck bound


@dataclass(frozen=True)
class SteinerTree:
    """A Steiner tree: `edges` index rows of np.vstack([terminals, steiner_points]).

    length: float, m, sum of the edge lengths.
    steiner_points: (s, 2) float, m.
    edges: (m, 2) int.
    """

    length: float
    steiner_points: np.ndarray
    edges: np.ndarray


class _Eq:
    """A terminal (`terminal` >= 0) or the equilateral point of two disjoint sub-points.

    `centre`, `half`: feasible window of the direction from `pos` to the Steiner point;
    `circle`, `radius`: the circle through the two children and `pos`; `axis`: direction
    from `pos` to `circle`.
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

    def __init__(
        self, mask: int, pos: complex, window: tuple[float, float], terminal: int = -1
    ) -> None:
        self.mask = mask
        self.pos = pos
        self.centre, self.half = window
        self.terminal = terminal
        self.left = self.right = None
        self.circle = pos
        self.radius = self.axis = 0.0


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _intersect(
    window: tuple[float, float], centre: float, half: float
) -> tuple[float, float] | None:
    """Intersection of two angular windows (centre, half-width), each narrower than pi."""
    c0, h0 = window
    d = _wrap(centre - c0)
    lo = max(-h0, d - half)
    hi = min(h0, d + half)
    if hi < lo - _WINDOW_SLACK:
        return None
    if hi < lo:
        lo = hi = 0.5 * (lo + hi)
    return c0 + 0.5 * (lo + hi), 0.5 * (hi - lo)


class _Bounds:
    """Bottleneck distances B(a, b) of the terminals and the cached bound MST_B(mask)."""

    def __init__(self, z: list[complex], mst: list[tuple[float, int, int]]) -> None:
        self.b = _bottleneck(len(z), mst)
        self._trees: dict[int, float] = {}

    def tree(self, mask: int) -> float:
        """MST_B of the terminal set `mask` (B(a, b) for a pair)."""
        if mask not in self._trees:
            self._trees[mask] = _tree_length(_members(mask), self.b)
        return self._trees[mask]

    def reach(self, inner: int, outer: int) -> float:
        """min over terminals y of `outer` of MST_B(inner + y)."""
        return min(self.tree(inner | 1 << y) for y in _members(outer))


def _child_window(
    window: tuple[float, float], child: _Eq, end: float, sign: float, radius: float, longest: float
) -> tuple[float, float] | None:
    """Restrict the window of the Steiner point s on the arc by one child.

    s = point of the arc at angle alpha (seen from e) from the child's end `end`, so
    |s - child| = 2 radius sin(alpha). This length is the child's subtree plus edge to s
    (Simpson line), which is at most `longest` (bottleneck bound) and, for a pseudo-terminal,
    at least its own chord to its Steiner point. The ray from the child through s must
    also lie in the child's window.
    """
    alpha_hi = math.asin(min(1.0, longest / (2.0 * radius)))
    alpha_lo = 0.0
    if child.terminal < 0:
        tilt = min(0.5 * math.pi, abs(_wrap(child.centre - child.axis)) + child.half)
        alpha_lo = math.asin(min(1.0, child.radius * math.cos(tilt) / radius))
    window = _intersect(
        window, end - sign * 0.5 * (alpha_lo + alpha_hi), 0.5 * (alpha_hi - alpha_lo)
    )
    if window is None or child.terminal >= 0:
        return window
    return _intersect(window, child.centre + sign * _SIXTY, child.half)


def _merge(p: _Eq, q: _Eq, reach_p: float, reach_q: float) -> _Eq | None:
    """Equilateral point right of p -> q with its feasible window, or None if it is pruned.

    reach_p, reach_q: bottleneck bounds on |s - p| and |s - q| (see `_child_window`).
    """
    chord = q.pos - p.pos
    if abs(chord) < _MIN_EDGE:
        return None
    e = p.pos + chord * _ROTATE
    radius = abs(chord) / math.sqrt(3.0)
    axis = cmath.phase(0.5 * (p.pos + q.pos) - e)
    window: tuple[float, float] | None = (axis, _SIXTY / 2)
    for child, sign, reach in ((p, 1.0, reach_p), (q, -1.0, reach_q)):
        window = _child_window(window, child, axis + sign * _SIXTY / 2, sign, radius, reach)
        if window is None:
            return None
    eq = _Eq(p.mask | q.mask, e, window)
    eq.left, eq.right = p, q
    eq.circle = (p.pos + q.pos + e) / 3.0
    eq.radius, eq.axis = radius, axis
    return eq


def _equilateral_points(z: list[complex], bounds: _Bounds) -> list[_Eq]:
    """All feasible equilateral points over terminals 1..n-1, by increasing size.

    Two points p, q are merged only if |p - q| <= |s - p| + |s - q| can meet the bounds.
    """
    n = len(z)
    by_mask: dict[int, list[_Eq]] = {
        1 << i: [_Eq(1 << i, z[i], (0.0, math.pi), i)] for i in range(1, n)
    }
    out: list[_Eq] = []
    for size in range(2, n):
        masks = [m for m in by_mask if m.bit_count() < size]
        for mp in masks:
            for mq in masks:
                if mp & mq or mp.bit_count() + mq.bit_count() != size or mp > mq:
                    continue
                reach_p, reach_q = bounds.reach(mp, mq), bounds.reach(mq, mp)
                for p in by_mask[mp]:
                    for q in by_mask[mq]:
                        if abs(q.pos - p.pos) > reach_p + reach_q + _MIN_EDGE:
                            continue
                        for e in (_merge(p, q, reach_p, reach_q), _merge(q, p, reach_q, reach_p)):
                            if e is not None:
                                by_mask.setdefault(e.mask, []).append(e)
                                out.append(e)
    return out


def _place(
    eq: _Eq, parent: complex, z: list[complex], steiner: list[complex], edges: list[tuple[int, int]]
) -> complex | None:
    """Steiner point of `eq` toward `parent` plus its subtree; None if not a full Steiner tree.

    Edges join terminal indices (>= 0) and Steiner points (-1 - index into `steiner`).
    """
    u = parent - eq.pos
    if abs(u) < _MIN_EDGE:
        return None
    u /= abs(u)
    d = eq.circle - eq.pos
    s = eq.pos + 2.0 * (d.real * u.real + d.imag * u.imag) * u
    sid = -1 - len(steiner)
    steiner.append(s)
    balance = (parent - s) / abs(parent - s) if abs(parent - s) > _MIN_EDGE else None
    for child in (eq.left, eq.right):
        if child.terminal >= 0:
            end: complex | None = z[child.terminal]
            edges.append((sid, child.terminal))
        else:
            edges.append((sid, -1 - len(steiner)))
            end = _place(child, s, z, steiner, edges)
        if end is None or balance is None or abs(end - s) < _MIN_EDGE:
            return None
        balance += (end - s) / abs(end - s)
    return s if abs(balance) < _BALANCE_TOL else None


@dataclass(frozen=True)
class _Fst:
    mask: int
    length: float
    steiner: list[complex]
    edges: list[tuple[int, int]]


def _realise(eq: _Eq, t: int, z: list[complex]) -> _Fst | None:
    steiner: list[complex] = []
    edges: list[tuple[int, int]] = [(t, -1)]
    if _place(eq, z[t], z, steiner, edges) is None:
        return None
    pos = lambda k: z[k] if k >= 0 else steiner[-1 - k]  # noqa: E731
    length = sum(abs(pos(a) - pos(b)) for a, b in edges)
    return _Fst(eq.mask | (1 << t), length, steiner, edges)


def _mst(z: list[complex]) -> list[tuple[float, int, int]]:
    """Prim's minimum spanning tree, edges (length, i, j) sorted by length."""
    n = len(z)
    best = [(abs(z[j] - z[0]), 0) for j in range(n)]
    todo = set(range(1, n))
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
    adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for w, i, j in mst:
        adj[i].append((j, w))
        adj[j].append((i, w))
    table = [[0.0] * n for _ in range(n)]
    for a in range(n):
        stack = [(a, -1, 0.0)]
        while stack:
            v, prev, w = stack.pop()
            table[a][v] = w
            stack.extend((u, v, max(w, x)) for u, x in adj[v] if u != prev)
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


def _members(mask: int) -> list[int]:
    return [i for i in range(mask.bit_length()) if mask >> i & 1]


def _full_components(z: list[complex], bounds: _Bounds) -> list[_Fst]:
    """The shortest valid FST with >= 3 terminals per terminal set, passing the bottleneck bound."""
    best: dict[int, _Fst] = {}
    for eq in _equilateral_points(z, bounds):
        lowest = (eq.mask & -eq.mask).bit_length() - 1
        for t in range(lowest):
            w = z[t] - eq.pos
            if abs(_wrap(cmath.phase(w) - eq.centre)) > eq.half + _WINDOW_SLACK:
                continue
            mask = eq.mask | (1 << t)
            if abs(w) > bounds.tree(mask) * (1.0 + _BOUND_SLACK) + _MIN_EDGE:
                continue
            fst = _realise(eq, t, z)
            if fst is not None and (mask not in best or fst.length < best[mask].length):
                best[mask] = fst
    return list(best.values())


def _complete(
    components: list[int], mst: list[tuple[float, int, int]]
) -> tuple[float, list[tuple[int, int]]]:
    """Kruskal over MST edges joining the terminal sets `components` (bit masks)."""
    label = {}
    for c, mask in enumerate(components):
        for i in _members(mask):
            label[i] = c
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
) -> tuple[list[_Fst], list[tuple[int, int]]]:
    """Shortest spanning tree built from an acyclic subset of `fsts` plus MST edges."""
    singletons = [1 << i for i in range(n)]
    best_len, best_edges = _complete(singletons, mst)
    best: tuple[list[_Fst], list[tuple[int, int]]] = ([], best_edges)

    def search(start: int, components: list[int], chosen: list[_Fst], length: float) -> None:
        nonlocal best_len, best
        for k in range(start, len(fsts)):
            fst = fsts[k]
            shared = [c & fst.mask for c in components if c & fst.mask]
            if any(x & (x - 1) for x in shared):  # two of its terminals already connected
                continue
            merged = fst.mask
            for c in components:
                if c & fst.mask:
                    merged |= c
            rest = [c for c in components if not c & fst.mask] + [merged]
            total = length + fst.length
            extra, edges = _complete(rest, mst)
            if total + extra < best_len:
                best_len, best = total + extra, ([*chosen, fst], edges)
            search(k + 1, rest, [*chosen, fst], total)

    search(0, singletons, [], 0.0)
    return best


def _distinct(points: np.ndarray) -> tuple[list[int], list[tuple[int, int]]]:
    """Indices of the distinct points, and (kept, duplicate) pairs for the others."""
    spread = float(np.ptp(points, axis=0).max()) if len(points) else 0.0
    keep: list[int] = []
    duplicates: list[tuple[int, int]] = []
    for i, p in enumerate(points):
        twin = next(
            (k for k in keep if np.hypot(*(points[k] - p)) <= _DUPLICATE_TOL * spread), None
        )
        if twin is None:
            keep.append(i)
        else:
            duplicates.append((twin, i))
    return keep, duplicates


def _solve(z: list[complex]) -> tuple[list[complex], list[tuple[int, int]]]:
    """SMT of distinct normalised terminals: Steiner points and edges (Steiner ids < 0)."""
    mst = _mst(z)
    fsts = _full_components(z, _Bounds(z, mst)) if len(z) >= 3 else []
    chosen, completion = _concatenate(len(z), fsts, mst)
    steiner: list[complex] = []
    edges = list(completion)
    for fst in chosen:
        offset = len(steiner)
        steiner.extend(fst.steiner)
        edges.extend(tuple(k if k >= 0 else k - offset for k in e) for e in fst.edges)
    return steiner, edges


def steiner_tree(points: np.ndarray) -> SteinerTree:
    """Exact Euclidean Steiner minimal tree of `points`, (n, 2) float, m."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(points)
    keep, duplicates = _distinct(points)
    if len(keep) > MAX_TERMINALS:
        raise ValueError(
            f"{len(keep)} distinct terminals; the exact solver takes <= {MAX_TERMINALS}"
        )
    origin = points[keep].mean(axis=0) if keep else np.zeros(2)
    scale = float(np.abs(points[keep] - origin).max()) if keep else 0.0
    if scale == 0.0:
        scale = 1.0
    unit = (points[keep] - origin) / scale
    steiner, local = _solve([complex(x, y) for x, y in unit])
    s = len(steiner)
    steiner_points = np.array([[w.real, w.imag] for w in steiner]).reshape(s, 2) * scale + origin
    index = lambda k: keep[k] if k >= 0 else n - 1 - k  # noqa: E731
    edges = np.array([(index(a), index(b)) for a, b in local] + duplicates, dtype=int)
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
