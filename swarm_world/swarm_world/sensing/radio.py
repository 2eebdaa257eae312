"""Radio model: range-limited, line-of-sight links between disc robots.

Robot ``i`` hears robot ``j`` iff ``|p_j - p_i| < radio_range`` (centre to centre, strictly)
and no third robot ``k`` blocks the line of sight, i.e. for every ``k`` not in ``{i, j}``
the distance from ``p_k`` to the segment ``[p_i, p_j]`` is at least ``robot_radius``.
The model is symmetric; links are reported as directed pairs, both directions present.
One implementation serves the world (what robots sense) and the evaluator (whether the
global communication graph is connected).

Compiled kernels (numba, ``cache=True``; plain Python under ``NUMBA_DISABLE_JIT=1``).
Candidates of robot ``i``: the robots nearer than ``reach = (radio_range + robot_radius)
(1 + 1e-9)``, from a grid of square cells of side ``>= reach`` (the 3 x 3 cells around
``i``). They hold every robot ``i`` can hear and every robot that can block one of its links:
a blocker of ``[p_i, p_j]`` lies within ``|p_j - p_i| + robot_radius`` of ``p_i``, and the
rounded test below cannot pass for a robot farther by more than ~1e-15 relative, far inside
the 1e-9 margin. Each link ``i < j`` is tested once, from ``i``, against all of ``i``'s
candidates: with ``u = p_j - p_i``, ``w = p_k - p_i`` and ``(s, perp) = (w . u, w x u) / |u|``,
``k`` blocks iff ``(s - clip(s, 0, |u|))^2 + perp^2 < robot_radius^2``. The helpers of the
per-robot loop are inlined (``inline="always"``): a call per link cost more than its test.

Rounding: ``|u|`` and ``(s, perp)`` are rounded as numpy 2.4's vectorised complex ``abs``
and product did on an FMA machine (``_abs``, ``fma``), the formulation this module had
before the kernels; so the same positions give the same links, bit for bit.
"""

import math
from fractions import Fraction

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic, overload
from numpy.typing import NDArray

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]

_CELLS_PER_ROBOT = 4  # the grid is coarsened beyond this many cells per robot
_MARGIN = 1.0 + 1e-9  # widens distance bounds far beyond the test's rounding


def fma(a: float, b: float, c: float) -> float:
    """``a b + c`` rounded once (exactly, through rationals, when run as plain Python)."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


@intrinsic
def _llvm_fma(typingctx, a, b, c):  # noqa: ARG001 (numba's intrinsic signature)
    def codegen(context, builder, signature, args):  # noqa: ARG001
        double = ir.DoubleType()
        fnty = ir.FunctionType(double, [double] * 3)
        return builder.call(builder.module.declare_intrinsic("llvm.fma", [double], fnty), args)

    return types.float64(types.float64, types.float64, types.float64), codegen


@overload(fma)
def _fma_compiled(a, b, c):  # noqa: ARG001
    return lambda a, b, c: _llvm_fma(a, b, c)


@njit(cache=True)
def _abs(dx: float, dy: float) -> float:
    """``|dx + i dy|`` as numpy's vectorised complex abs: ``max sqrt(1 + (min / max)^2)``."""
    larger, smaller = max(abs(dx), abs(dy)), min(abs(dx), abs(dy))
    if larger == 0.0:
        return 0.0
    ratio = smaller / larger
    return math.sqrt(fma(ratio, ratio, 1.0)) * larger


@njit(cache=True)
def _grid(x: FloatArray, y: FloatArray, reach: float):
    """Robots sorted into square cells of side >= ``reach``: ``(cell of each robot (n,),
    columns, rows, cell_start (cells + 1,), members (n,))``, members of a cell ascending."""
    n = len(x)
    x0, y0 = x.min(), y.min()
    width, height = x.max() - x0, y.max() - y0
    side = max(reach, math.sqrt(width * height / (_CELLS_PER_ROBOT * n)))
    columns = int(width / side) + 1
    while columns * (int(height / side) + 1) > _CELLS_PER_ROBOT * n + 64:
        side *= 2.0
        columns = int(width / side) + 1
    rows = int(height / side) + 1
    cell = np.empty(n, np.int64)
    count = np.zeros(columns * rows + 1, np.int64)
    for i in range(n):
        cell[i] = int((y[i] - y0) / side) * columns + int((x[i] - x0) / side)
        count[cell[i] + 1] += 1
    cell_start = np.cumsum(count)
    fill = cell_start[:-1].copy()
    members = np.empty(n, np.int64)
    for i in range(n):
        members[fill[cell[i]]] = i
        fill[cell[i]] += 1
    return cell, columns, rows, cell_start, members


@njit(cache=True, inline="always")
def _near(grid, xs: FloatArray, ys: FloatArray, me: int, reach2: float, scratch) -> int:
    """Robots within ``sqrt(reach2)`` of the robot at sorted place ``me`` (itself left out),
    from the 3 x 3 cells around it (``grid``: each sorted place's cell, columns, rows,
    cell_start): their sorted places into ``found``, ``p_k - p_i`` into ``dx``, ``dy`` (m) of
    ``scratch``; returns their count. Per row of cells a pass of squared distances (``d2``),
    then a compaction without branches."""
    cell, columns, rows, cell_start = grid
    found, _, dx, dy, d2, _ = scratch
    row, column = cell[me] // columns, cell[me] % columns
    xi, yi = xs[me], ys[me]
    count = 0
    for r in range(max(row - 1, 0), min(row + 2, rows)):
        first = cell_start[r * columns + max(column - 1, 0)]
        last = cell_start[r * columns + min(column + 2, columns)]
        for m in range(first, last):
            ox, oy = xs[m] - xi, ys[m] - yi
            d2[m - first] = ox * ox + oy * oy
        if first <= me < last:
            d2[me - first] = np.inf
        for m in range(first, last):
            found[count] = m
            count += d2[m - first] < reach2
    for f in range(count):
        dx[f], dy[f] = xs[found[f]] - xi, ys[found[f]] - yi
    return count


@njit(cache=True, inline="always")
def _blocked(
    dx: FloatArray,
    dy: FloatArray,
    first: int,
    last: int,
    e: int,
    length: float,
    robot_radius: float,
) -> bool:
    """Whether a disc at an offset ``(dx, dy)[first:last]`` (m, from ``p_i``) other than ``e``
    cuts the segment from ``p_i`` to ``p_i + (dx, dy)[e]`` of ``length`` (m): the test of the
    module docstring, the projection rounded as numpy's complex product ``w * (conj(u) / |u|)``."""
    scale = 1.0 / length
    cos, sin = dx[e] * scale, -dy[e] * scale
    radius2 = robot_radius * robot_radius
    count = 0
    for f in range(first, last):  # no branch: the compiler vectorises it
        along = fma(dx[f], cos, -(dy[f] * sin))
        perp = fma(dx[f], sin, dy[f] * cos)
        along -= min(max(along, 0.0), length)
        count += (along * along + perp * perp < radius2) & (f != e)
    return count > 0


@njit(cache=True, inline="always")
def _visible(i, ids, scratch, count, radio_range, robot_radius, up, size) -> int:
    """Append to ``up[size:]`` the robots ``j > i`` among robot ``i``'s ``count`` candidates
    (``_near``'s ``scratch``: ids ``ids[found]``, offsets ``dx``, ``dy``) that ``i`` hears,
    ascending; returns the new size. The candidates ``j > i`` (into ``later``) and their
    distances (``length``) come first, in passes of their own, so that their divisions and
    square roots overlap."""
    found, later, dx, dy, _, length = scratch
    later_count = 0
    for e in range(count):
        later[later_count] = e
        later_count += ids[found[e]] > i
    for f in range(later_count):
        length[f] = _abs(dx[later[f]], dy[later[f]])
    low = size
    for f in range(later_count):
        e = later[f]
        if length[f] < radio_range and not _blocked(dx, dy, 0, count, e, length[f], robot_radius):
            j, g = ids[found[e]], size
            while g > low and up[g - 1] > j:
                up[g] = up[g - 1]
                g -= 1
            up[g] = j
            size += 1
    return size


@njit(cache=True)
def _directed(up_start: IntArray, up: IntArray):
    """``(receiver, sender)`` sorted by receiver, then sender, from each robot ``i``'s heard
    robots ``j > i`` at ``up[up_start[i]:up_start[i + 1]]``, ascending."""
    n = len(up_start) - 1
    degree = np.zeros(n + 1, np.int64)
    for i in range(n):
        degree[i + 1] += up_start[i + 1] - up_start[i]
        for f in range(up_start[i], up_start[i + 1]):
            degree[up[f] + 1] += 1
    fill = np.cumsum(degree)[:-1]
    receiver = np.empty(2 * up_start[n], np.int64)
    sender = np.empty_like(receiver)
    for i in range(n):  # the rows below i hold i already: append i's own, then i to theirs
        for f in range(up_start[i], up_start[i + 1]):
            j = up[f]
            receiver[fill[i]], sender[fill[i]] = i, j
            receiver[fill[j]], sender[fill[j]] = j, i
            fill[i] += 1
            fill[j] += 1
    return receiver, sender


@njit(cache=True)
def _links(x: FloatArray, y: FloatArray, radio_range: float, robot_radius: float):
    """``links`` for positions ``x``, ``y`` (n,): each link ``i < j`` is tested from ``i``
    against i's candidates (robots nearer than ``radio_range + robot_radius``)."""
    n = len(x)
    up_start = np.zeros(n + 1, np.int64)
    if n == 0:
        return _directed(up_start, up_start[:0])
    reach = (radio_range + robot_radius) * _MARGIN
    cell, columns, rows, cell_start, members = _grid(x, y, reach)
    grid = (cell[members], columns, rows, cell_start)
    xs, ys = x[members], y[members]
    place = np.empty(n, np.int64)
    place[members] = np.arange(n)
    found, later = np.empty(n, np.int64), np.empty(n, np.int64)  # see _near and _visible
    scratch = (found, later, np.empty(n), np.empty(n), np.empty(n), np.empty(n))
    up = np.empty(8 * n, np.int64)
    for i in range(n):
        count = _near(grid, xs, ys, place[i], reach * reach, scratch)
        if up_start[i] + count > len(up):
            up = np.concatenate((up, np.empty(len(up) + count, np.int64)))
        up_start[i + 1] = _visible(
            i, members, scratch, count, radio_range, robot_radius, up, up_start[i]
        )
    return _directed(up_start, up)


def links(
    positions: FloatArray, radio_range: float, robot_radius: float
) -> tuple[IntArray, IntArray]:
    """Directed radio links of robots at ``positions`` (n, 2), m: ``(receiver, sender)``,
    (E,) int64 each; every undirected link appears as both ``(i, j)`` and ``(j, i)``, sorted
    by receiver, then sender. A link needs centre distance strictly below ``radio_range``
    (m) and no third disc of radius ``robot_radius`` (m, > 0) on the segment."""
    if robot_radius <= 0.0:
        raise ValueError(f"robot_radius must be > 0, got {robot_radius}")
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    return _links(pos[:, 0].copy(), pos[:, 1].copy(), float(radio_range), float(robot_radius))


@njit(cache=True)
def _wrap(angle: float) -> float:
    """``angle`` (rad) wrapped to (-pi, pi]: ``pi - ((pi - angle) mod 2 pi)``; for
    ``pi - angle`` in [-2 pi, 4 pi) the modulo is a single exact shift by 2 pi."""
    turn = math.pi - angle
    if turn < -2.0 * math.pi or not turn < 4.0 * math.pi:
        return math.pi - turn % (2.0 * math.pi)
    if turn < 0.0:
        return math.pi - (turn + 2.0 * math.pi)
    if turn >= 2.0 * math.pi:
        return math.pi - (turn - 2.0 * math.pi)
    return math.pi - (turn + 0.0)


@njit(cache=True)
def _wrap_all(angles: FloatArray) -> FloatArray:
    out = np.empty_like(angles)
    for e in range(len(angles)):
        out[e] = _wrap(angles[e])
    return out


def wrap_angle(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles (any shape, rad) wrapped to (-pi, pi] (``_wrap``)."""
    angle = np.asarray(angle, dtype=np.float64)
    return _wrap_all(angle.ravel()).reshape(angle.shape)


@njit(cache=True)
def _relative(
    x: FloatArray,
    y: FloatArray,
    cos: FloatArray,
    sin: FloatArray,
    headings: FloatArray,
    receiver: IntArray,
    sender: IntArray,
):
    rel_pos = np.empty((len(receiver), 2))
    rel_heading = np.empty(len(receiver))
    for e in range(len(receiver)):
        r, s = receiver[e], sender[e]
        dx, dy = x[s] - x[r], y[s] - y[r]
        rel_pos[e, 0] = cos[r] * dx + sin[r] * dy
        rel_pos[e, 1] = cos[r] * dy - sin[r] * dx
        rel_heading[e] = _wrap(headings[s] - headings[r])
    return rel_pos, rel_heading


def relative_poses(
    positions: FloatArray, headings: FloatArray, receiver: IntArray, sender: IntArray
) -> tuple[FloatArray, FloatArray]:
    """Sender poses seen from each receiver.

    positions (n, 2) world-frame centres, m; headings (n,) world-frame, rad (0 = +x,
    counter-clockwise); receiver, sender (E,) link endpoints. Returns ``rel_pos`` (E, 2):
    ``R(-h_r) (p_s - p_r)`` in the receiver's body frame (x forward, y left), m, and
    ``rel_heading`` (E,): ``h_s - h_r`` wrapped to (-pi, pi], rad.
    """
    pos = np.asarray(positions, dtype=np.float64)
    h = np.asarray(headings, dtype=np.float64)
    return _relative(
        pos[:, 0].copy(),
        pos[:, 1].copy(),
        np.cos(h),
        np.sin(h),
        h,
        np.asarray(receiver, np.int64),
        np.asarray(sender, np.int64),
    )


@njit(cache=True)
def _labels(start: IntArray, adjacent: IntArray):
    """Component labels of the graph with the neighbours of robot ``i`` at
    ``adjacent[start[i]:start[i + 1]]``, by breadth-first search; components are numbered in
    order of their lowest robot. Returns ``(count, labels (n,))``."""
    n = len(start) - 1
    label = np.full(n, -1, np.int64)
    queue = np.empty(n, np.int64)
    count = 0
    for root in range(n):
        if label[root] >= 0:
            continue
        label[root], queue[0] = count, root
        head, tail = 0, 1
        while head < tail:
            i = queue[head]
            head += 1
            for e in range(start[i], start[i + 1]):
                j = adjacent[e]
                if label[j] < 0:
                    label[j] = count
                    queue[tail] = j
                    tail += 1
        count += 1
    return count, label


@njit(cache=True)
def _undirected(n: int, receiver: IntArray, sender: IntArray):
    """``(start (n + 1,), adjacent (2E,))``: both directions of every link, by receiver."""
    start = np.zeros(n + 1, np.int64)
    for e in range(len(receiver)):
        start[receiver[e] + 1] += 1
        start[sender[e] + 1] += 1
    start = np.cumsum(start)
    fill = start[:-1].copy()
    adjacent = np.empty(2 * len(receiver), np.int64)
    for e in range(len(receiver)):
        adjacent[fill[receiver[e]]] = sender[e]
        adjacent[fill[sender[e]]] = receiver[e]
        fill[receiver[e]] += 1
        fill[sender[e]] += 1
    return start, adjacent


def components(n: int, receiver: IntArray, sender: IntArray) -> tuple[int, IntArray]:
    """Connected components of the link graph on ``n`` robots: ``(count, labels (n,))``."""
    start, adjacent = _undirected(n, np.asarray(receiver, np.int64), np.asarray(sender, np.int64))
    count, labels = _labels(start, adjacent)
    return int(count), labels


def connected(n: int, receiver: IntArray, sender: IntArray) -> bool:
    """Whether the link graph on ``n`` robots is connected (a graph of none is). The links
    must be symmetric and sorted by receiver, as ``links`` returns them (then they are the
    graph's adjacency lists as they are)."""
    receiver = np.asarray(receiver, np.int64)
    start = np.searchsorted(receiver, np.arange(n + 1))
    return _labels(start, np.asarray(sender, np.int64))[0] <= 1
