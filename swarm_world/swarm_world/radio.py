"""Radio model: range-limited, line-of-sight links between disc robots.

Robot ``i`` hears robot ``j`` iff ``|p_j - p_i| < radio_range`` (centre to centre, strictly)
and no third robot ``k`` blocks the line of sight, i.e. for every ``k`` not in ``{i, j}``
the distance from ``p_k`` to the segment ``[p_i, p_j]`` is at least ``robot_radius``.
The model is symmetric; links are reported as directed pairs, both directions present.
One implementation serves the world (what robots sense) and the evaluator (whether the
global communication graph is connected).

Exact candidate pruning, for link ``(i, j)`` seen from ``i`` (bearing ``theta``):
a blocker ``k`` lies within ``robot_radius`` of a point of the segment, so
``|p_k - p_i| < |p_j - p_i| + robot_radius`` (all blockers are in the KD-tree query at
``radio_range + robot_radius``), and, if ``rho = |p_k - p_i| > robot_radius``, its bearing
differs from ``theta`` by less than ``asin(robot_radius / rho)`` (otherwise its distance to
the line, or to ``p_i``, is at least ``robot_radius``). So only the neighbours of ``i``
inside the bearing window ``theta +- asin(robot_radius / rho_min(i))`` are tested exactly;
a robot with a neighbour centre within ``robot_radius`` (deep overlap) tests all neighbours.
Positions are handled as complex numbers ``x + iy`` (fast 1-D gathers).
"""

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csgraph, csr_matrix
from scipy.spatial import cKDTree

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

_ROW_STRIDE = 16.0  # key spacing between robots' bearing lists (> 4 pi), rad
_SLACK = 1e-9  # widening of bearing windows against rounding, rad


def links(
    positions: FloatArray, radio_range: float, robot_radius: float
) -> tuple[IntArray, IntArray]:
    """Directed radio links of robots at ``positions``.

    Args:
        positions: (n, 2) robot centres, m.
        radio_range: link exists only for centre distance strictly below this, m.
        robot_radius: radius of each robot's body (the line-of-sight obstacle), m, > 0.

    Returns:
        ``(receiver, sender)``: (E,) int64 arrays; each undirected link appears as both
        ``(i, j)`` and ``(j, i)``; sorted by receiver, then sender.
    """
    if robot_radius <= 0.0:
        raise ValueError(f"robot_radius must be > 0, got {robot_radius}")
    pos = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, 2)
    n = len(pos)
    near = cKDTree(pos).query_pairs(radio_range + robot_radius, output_type="ndarray")
    near = near.astype(np.int64, copy=False).reshape(-1, 2)
    rows = np.concatenate((near[:, 0], near[:, 1]))
    cols = np.concatenate((near[:, 1], near[:, 0]))
    z = pos[:, 0] + 1j * pos[:, 1]
    offsets = z[cols] - z[rows]
    dist = np.abs(offsets)
    is_link = (dist < radio_range) & (rows < cols)
    link, cand_owner, cand = _candidates(n, rows, offsets, dist, is_link, robot_radius)
    visible = ~_blocked(offsets, link, cand_owner, cand, robot_radius)
    return _directed_sorted(rows[link[visible]], cols[link[visible]])


def _candidates(
    n: int,
    rows: IntArray,
    offsets: ComplexArray,
    dist: FloatArray,
    is_link: NDArray[np.bool_],
    robot_radius: float,
) -> tuple[IntArray, IntArray, IntArray]:
    """Possible blockers of each link, by the bearing-window rule of the module docstring.

    Args:
        n: number of robots.
        rows: (N,) owner robot of each neighbour entry; ``offsets`` (N,) its ``p_k - p_i``
            (complex, m); ``dist`` (N,) ``|offsets|``, m.
        is_link: (N,) entries ``(i, j)`` that are candidate links (in range, ``i < j``).
        robot_radius: m.

    Returns:
        ``(link, owner, entry)``: ``link`` (P,) the entries flagged in ``is_link``, in
        (robot, bearing) order; (T,) link index ``p`` and neighbour entry ``(i, k)`` of every
        (link, candidate) pair, grouped by ``p`` in increasing order; ``k = j`` is included.
    """
    dmin = np.full(n, np.inf)
    np.minimum.at(dmin, rows, dist)
    half = np.arcsin(np.minimum(1.0, robot_radius / dmin)) + _SLACK
    theta = np.angle(offsets) + np.pi  # in (0, 2 pi]
    keys, entries, original = _bearing_index(rows, theta, half)
    link = entries[original & is_link[entries]]  # in key order: sorted needles search faster
    i = rows[link]
    lo = theta[link] - half[i]
    lo[lo < 0.0] += 2.0 * np.pi
    hi = lo + 2.0 * half[i]
    crowded = (dmin <= robot_radius)[i]
    lo[crowded], hi[crowded] = 0.0, 2.0 * np.pi
    base = i * _ROW_STRIDE
    start = np.searchsorted(keys, base + lo, side="left")
    counts = np.searchsorted(keys, base + hi, side="right") - start
    seg_start = np.cumsum(counts) - counts
    flat = np.arange(counts.sum()) + np.repeat(start - seg_start, counts)
    return link, np.repeat(np.arange(len(link)), counts), entries[flat]


def _bearing_index(
    rows: IntArray, theta: FloatArray, half: FloatArray
) -> tuple[FloatArray, IntArray, NDArray[np.bool_]]:
    """Neighbour entries sorted by (robot, bearing), for bearing-window searches.

    Entry ``(i, k)`` gets key ``i * _ROW_STRIDE + theta`` (``theta`` (N,) in (0, 2 pi]);
    entries with ``theta < 2 half[i]`` (``half`` (n,) window half-widths, rad) are repeated
    at ``theta + 2 pi`` so that a window ``[lo, lo + 2 half]`` with ``0 <= lo < 2 pi`` never
    needs to wrap around.

    Returns:
        ``(keys, entries, original)``: sorted keys, the entry of each key, and whether the
        key is the entry's original (not its repeat).
    """
    dup = np.flatnonzero(theta < 2.0 * half[rows])
    keys = np.concatenate((rows * _ROW_STRIDE + theta, rows[dup] * _ROW_STRIDE + theta[dup]))
    keys[len(rows) :] += 2.0 * np.pi
    order = np.argsort(keys)
    entries = np.concatenate((np.arange(len(rows)), dup))[order]
    return keys[order], entries, order < len(rows)


def _blocked(
    offsets: ComplexArray,
    link: IntArray,
    owner: IntArray,
    cand: IntArray,
    robot_radius: float,
) -> NDArray[np.bool_]:
    """(P,) True where a third robot's disc cuts the segment of link ``p``.

    Link ``p`` has ``u = offsets[link[p]] = p_j - p_i``; candidate ``k`` (entry ``cand``)
    has ``w = p_k - p_i``, expressed in the frame of ``u`` as ``w conj(u) / |u| = s + i perp``;
    its distance to the segment is ``hypot(s - clip(s, 0, |u|), perp)``. The candidate
    ``k = j`` always lies on the segment, so a link is blocked iff more than one hits.
    """
    u = offsets[link]
    length = np.abs(u)
    rotated = offsets[cand] * (np.conj(u) / length)[owner]
    along = rotated.real
    along -= np.clip(along, 0.0, length[owner])
    hit = along * along + rotated.imag * rotated.imag < robot_radius * robot_radius
    return np.bincount(owner[hit], minlength=len(link)) > 1


def _directed_sorted(first: IntArray, second: IntArray) -> tuple[IntArray, IntArray]:
    """Both directions of the undirected links ``(first, second)``, sorted by receiver, sender
    (as the keys ``receiver * 2^32 + sender``; robot indices are below 2^31)."""
    keys = np.concatenate((first << 32 | second, second << 32 | first))
    keys.sort()
    return keys >> 32, keys & 0xFFFFFFFF


def wrap_angle(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles (any shape, rad) wrapped to (-pi, pi]: pi - ((pi - angle) mod 2 pi).

    For pi - angle in [-2 pi, 4 pi) the modulo is a single exact shift by 2 pi (the same
    numbers as np.mod, which is several times slower); other angles go through np.mod.
    """
    turn = np.pi - np.asarray(angle, dtype=np.float64)
    below, above = turn < 0.0, turn >= 2.0 * np.pi
    wrapped = turn + np.where(below, 2.0 * np.pi, np.where(above, -2.0 * np.pi, 0.0))
    far = ~((turn >= -2.0 * np.pi) & (turn < 4.0 * np.pi))
    if far.any():
        wrapped = np.where(far, np.mod(turn, 2.0 * np.pi), wrapped)
    return np.pi - wrapped


def relative_poses(
    positions: FloatArray, headings: FloatArray, receiver: IntArray, sender: IntArray
) -> tuple[FloatArray, FloatArray]:
    """Sender poses seen from each receiver.

    Args:
        positions: (n, 2) world-frame centres, m.
        headings: (n,) world-frame headings, rad (0 = +x, counter-clockwise).
        receiver, sender: (E,) link endpoints, indices into ``positions``.

    Returns:
        ``rel_pos`` (E, 2): ``R(-h_r) (p_s - p_r)`` in the receiver's body frame
        (x forward, y left), m; ``rel_heading`` (E,): ``h_s - h_r`` wrapped to (-pi, pi], rad.
    """
    x, y = positions[:, 0], positions[:, 1]
    dx, dy = x[sender] - x[receiver], y[sender] - y[receiver]
    c, s = np.cos(headings)[receiver], np.sin(headings)[receiver]
    rel_pos = np.column_stack((c * dx + s * dy, c * dy - s * dx))
    return rel_pos, wrap_angle(headings[sender] - headings[receiver])


def components(n: int, receiver: IntArray, sender: IntArray) -> tuple[int, IntArray]:
    """Connected components of the link graph on ``n`` robots.

    Returns:
        ``(count, labels)``: number of components and (n,) component label per robot.
    """
    graph = csr_matrix((np.ones(len(receiver), dtype=np.int8), (receiver, sender)), shape=(n, n))
    count, labels = csgraph.connected_components(graph, directed=False)
    return int(count), labels.astype(np.int64)


def connected(n: int, receiver: IntArray, sender: IntArray) -> bool:
    """Whether the link graph on ``n`` robots is connected: a breadth-first search from robot
    0 reaches all. The links must be symmetric and sorted by receiver, as ``links`` returns
    them (several times faster than ``components``)."""
    if n == 0:
        return True
    start = np.searchsorted(receiver, np.arange(n + 1))
    graph = csr_matrix((np.ones(len(sender)), sender, start), shape=(n, n))
    reached = csgraph.breadth_first_order(graph, 0, directed=True, return_predecessors=False)
    return len(reached) == n
