"""OpenSim's wrapping of a path over several wrap objects (``GeometryPath::applyWrapObjects``).

With more than one wrap object on a path, OpenSim 4.6 wraps them in turn, in the order of the
path's ``PathWrapSet``, and repeats the round up to 8 times. Read from its source and written
here afresh:

1. In a round, each wrap object in turn removes its two tangent points from the path, then
   tries every segment of the current path within its point range (the other objects' tangent
   points included; not the surface piece between two tangent points of one object). The first
   segment that cuts it is wrapped (``mandatoryWrap``); failing that, of the segments a
   constrained cylinder may wrap (``wrapped``), the one that lengthens the path least. Its
   tangent points are inserted into that segment. Cylinders refine their tangent points as on a
   multi-wrap path (:func:`hand_ocp.opensim_wrapping.cylinder_wrap_fun`).
2. After each round the path's length is summed; the rounds stop when it changed by less than
   0.5 mm.
3. After the first round, if the last segment the first object tried did not wrap it and the
   last one the second object tried had an end inside it, the two swap places for the later
   rounds and the first one's tangent points are removed (it may have wrapped an earlier
   segment). ``tests/data/osim/wrap_order.osim`` takes this branch.
4. **Where a tangent point is.** A tangent point's location in ground is cached by OpenSim
   (``Point::getLocationInGround``) the first time it is asked for in a state, and moving the
   point later (``PathWrapPoint::setLocation``) does not refresh that cache. So the length
   summed after each round, and the straight lengths that compare ``wrapped`` segments, use
   the location a tangent point had in the first round it was on the path, while each wrap
   computation starts from the point's current location and the surface lengths are the
   latest. hand_ocp reproduces this: it is what OpenSim computes (on arm26's TRIlong it moves
   the length by up to 4.7 mm from a path whose tangent points were all current).

The rounds are a ``casadi.MX`` Function whose later rounds are evaluated only while the length
still changes (short-circuit ``if_else``), each round an ``SX`` Function of the path's state;
the moment arms are exact derivatives of the length so computed.
"""

from __future__ import annotations

import dataclasses
import functools

import casadi as ca
import numpy as np

#: OpenSim's rounds over the wrap objects and its stopping rule (m).
MAX_ROUNDS, CONVERGED = 8, 0.0005
#: The tag of an empty slot of the path.
EMPTY = -1000


def _round_fun(obstacles, ranges, n_points, order):
    """One round over the wrap objects in ``order``: ``V -> V'`` on the packed path state.

    The state ``V`` holds ``M = n_points + 2 n`` slots (in use from the front): location (3),
    cached ground location (3), tag (fixed point ``k``: ``-(k + 1)``; tangent point of object
    ``w``: ``w``; empty: :data:`EMPTY`) and surface length; then per object the cached ground
    locations of its two tangent points, whether they are set, and the ends and tangent points
    (in {W}) of the segment it wrapped last (for drawing its surface part); then the round's
    length and each position's result code. ``G`` holds each object's body placement ``(p, R)``.
    """
    n = len(obstacles)
    M = n_points + 2 * n
    V = ca.SX.sym("V", _size(n_points, n))
    G = ca.SX.sym("G", 12 * n)
    x, xs, tag, arc, cache, has, seg = _unpack(V, n_points, n)
    frames = [(G[12 * w : 12 * w + 3], ca.reshape(G[12 * w + 3 : 12 * w + 12], 3, 3)) for w in range(n)]
    results = [ca.SX(0)] * n
    for position, w in enumerate(order):
        ob = obstacles[w]
        p, R = frames[w]
        RW, tW = ca.DM(ob.rotation), ca.DM(ob.translation)

        def to_W(X):
            return ca.mtimes(RW.T, ca.mtimes(R.T, X - p) - tW)

        def from_W(Y):
            return p + ca.mtimes(R, tW + ca.mtimes(RW, Y))

        x, xs, tag, arc = _removed(x, xs, tag, arc, w)  # 1. this object's tangent points out
        empty = (ca.SX.zeros(3), ca.SX.zeros(3), ca.SX(EMPTY), ca.SX(0))
        # 2. the slots of the range's first and last points
        start, end = ranges[w]
        s_slot = sum(ca.if_else(tag[i] == -(start + 1), i, 0) for i in range(M))
        e_slot = sum(ca.if_else(tag[i] == -(end + 1), i, 0) for i in range(M))
        # 3. every segment in the range, in order: the first mandatory wrap, else the least lengthening
        done, best_j, best_change = ca.SX(0), ca.SX(-1), ca.SX(np.inf)
        best = (ca.SX(0), ca.SX.zeros(3), ca.SX.zeros(3), ca.SX.zeros(12))
        result = ca.SX(0)
        # with its own points removed at most M - 2 slots are in use, and the range's last point is
        # at most 2 (n - 1) slots after its place among the fixed points
        for j in range(start, min(M - 3, end + 2 * (n - 1))):
            same = ca.logic_and(ca.logic_and(tag[j] >= 0, tag[j + 1] >= 0), tag[j] == tag[j + 1])
            tried = ca.logic_and(ca.logic_and(j >= s_slot, j < e_slot), ca.logic_and(ca.logic_not(same), ca.logic_not(done)))
            P, S = to_W(x[j]), to_W(x[j + 1])
            code, length, r1, r2 = ob.wrap(P, S)
            R1, R2 = from_W(r1), from_W(r2)
            change = ca.norm_2(xs[j] - R1) + length + ca.norm_2(R2 - xs[j + 1]) - ca.norm_2(xs[j] - xs[j + 1])
            take = ca.logic_and(tried, ca.logic_or(code == 2, ca.logic_and(code == 1, change < best_change)))
            best_j = ca.if_else(take, j, best_j)
            best_change = ca.if_else(ca.logic_and(take, code == 1), change, best_change)
            best = tuple(ca.if_else(take, a, b) for a, b in zip((length, R1, R2, ca.vertcat(P, S, r1, r2)), best))
            result = ca.if_else(tried, code, result)
            done = ca.logic_or(done, ca.logic_and(tried, code == 2))
        results[position] = result
        # 4. insert the tangent points after slot best_j; their cached ground locations are
        #    those of the first round they were on the path
        length, R1, R2, ends = best
        wrapped = best_j >= 0
        seg[w] = ca.if_else(wrapped, ends, seg[w])
        C1 = ca.if_else(has[w], cache[w][0], R1)
        C2 = ca.if_else(has[w], cache[w][1], R2)
        cache[w] = (ca.if_else(wrapped, C1, cache[w][0]), ca.if_else(wrapped, C2, cache[w][1]))
        has[w] = ca.logic_or(has[w], wrapped)
        new1, new2 = (R1, C1, ca.SX(w), ca.SX(0)), (R2, C2, ca.SX(w), length)
        slots = list(zip(x, xs, tag, arc))
        out = []
        for i in range(M):
            moved = slots[i - 2] if i >= 2 else empty
            keep = ca.logic_or(ca.logic_not(wrapped), i <= best_j)
            here = [ca.if_else(i == best_j + 1, a, ca.if_else(i == best_j + 2, b, c)) for a, b, c in zip(new1, new2, moved)]
            out.append(tuple(ca.if_else(keep, a, b) for a, b in zip(slots[i], here)))
        x, xs, tag, arc = (list(col) for col in zip(*out))
    total = 0
    for i in range(M - 1):
        on_surface = ca.logic_and(tag[i] >= 0, tag[i] == tag[i + 1])
        total += ca.if_else(tag[i + 1] == EMPTY, 0, ca.if_else(on_surface, arc[i + 1], ca.norm_2(xs[i + 1] - xs[i])))
    V_out = _pack(x, xs, tag, arc, cache, has, seg, total, results)
    name = "opensim_wrap_round_" + "_".join(str(w) for w in order)
    return ca.Function(name, [V, G], [V_out], ["V", "G"], ["V_next"])


def _removed(x, xs, tag, arc, w):
    """The slots with object ``w``'s two (adjacent) tangent points taken out, if there."""
    M = len(tag)
    first, found = ca.SX(M), ca.SX(0)
    for i in range(M):
        first = ca.if_else(ca.logic_and(tag[i] == w, ca.logic_not(found)), i, first)
        found = ca.logic_or(found, tag[i] == w)
    slots = list(zip(x, xs, tag, arc))
    empty = (ca.SX.zeros(3), ca.SX.zeros(3), ca.SX(EMPTY), ca.SX(0))
    out = [tuple(ca.if_else(i < first, a, b) for a, b in zip(slots[i], slots[i + 2] if i + 2 < M else empty)) for i in range(M)]
    return (list(col) for col in zip(*out))


#: Per object in the path state: two cached tangent points (6), set (1), the last wrapped
#: segment's ends and tangent points in {W} (12).
PER_OBJECT = 19


def _size(n_points, n):
    M = n_points + 2 * n
    return 8 * M + PER_OBJECT * n + 1 + n


def _unpack(V, n_points, n):
    M = n_points + 2 * n
    x = [V[3 * i : 3 * i + 3] for i in range(M)]
    xs = [V[3 * M + 3 * i : 3 * M + 3 * i + 3] for i in range(M)]
    tag = [V[6 * M + i] for i in range(M)]
    arc = [V[7 * M + i] for i in range(M)]
    base = 8 * M
    at = [base + PER_OBJECT * w for w in range(n)]
    cache = [(V[k : k + 3], V[k + 3 : k + 6]) for k in at]
    has = [V[k + 6] for k in at]
    seg = [V[k + 7 : k + 19] for k in at]
    return x, xs, tag, arc, cache, has, seg


def _pack(x, xs, tag, arc, cache, has, seg, total, results):
    parts = list(x) + list(xs) + [ca.vertcat(*tag), ca.vertcat(*arc)]
    for c, h, e in zip(cache, has, seg):
        parts += [c[0], c[1], h, e]
    return ca.vertcat(*parts, total, *results)


def _path_fun(obstacles, ranges, n_points, samples):
    n = len(obstacles)
    M = n_points + 2 * n
    X = ca.MX.sym("X", 3, n_points)
    G = ca.MX.sym("G", 12 * n)
    # the path's fixed points in their slots, the rest empty
    x = [X[:, i] if i < n_points else ca.MX.zeros(3) for i in range(M)]
    tag = [-(i + 1) if i < n_points else EMPTY for i in range(M)]
    V = ca.vertcat(*x, *x, ca.DM(tag), ca.MX.zeros(M), ca.MX.zeros(PER_OBJECT * n + 1 + n))
    first = _round_fun(obstacles, ranges, n_points, tuple(range(n)))
    V = first(V, G)
    res = _size(n_points, n) - n
    swap = ca.logic_and(V[res] == 0, V[res + 1] == -1)
    # the swap removes object 0's tangent points; each switch evaluates only its chosen case
    Vs, Gs = ca.SX.sym("V", V.numel()), ca.SX.sym("G", G.numel())
    keep = ca.Function("opensim_wrap_keep", [Vs], [Vs])
    V = ca.Function.conditional("opensim_wrap_swap", [keep], _remove_fun(n_points, n, 0))(swap, V)
    swapped = _round_fun(obstacles, ranges, n_points, tuple([1, 0] + list(range(2, n))))
    stay = ca.Function("opensim_wrap_stay", [Vs, Gs], [Vs])
    later = ca.Function.conditional("opensim_wrap_round", [first, swapped], stay)  # case 2: converged
    length = V[res - 1]
    stopped = ca.MX(0)
    for _ in range(1, MAX_ROUNDS):
        V = later(ca.if_else(stopped, 2, swap), V, G)
        stopped = ca.logic_or(stopped, ca.fabs(V[res - 1] - length) < CONVERGED)
        length = V[res - 1]
    if not samples:
        return ca.Function("opensim_multiwrap_path", [X, G], [length], ["X", "G"], ["length"], {"never_inline": True})
    return ca.Function(f"opensim_multiwrap_drawn_{samples}", [X, G], [length, _drawn(V, G, obstacles, n_points, samples)], ["X", "G"], ["length", "points"], {"never_inline": True})


def _drawn(V, G, obstacles, n_points, samples):
    """The path as OpenSim draws it (``GeometryPath::generateDecorations``), ``samples`` columns
    per slot: a fixed point at its cached ground location; in place of an object's two tangent
    points, its surface part from the segment it wrapped last (``samples`` points from tangent
    point to tangent point, then the last one again); empty slots at the last point."""
    n = len(obstacles)
    M = n_points + 2 * n
    tag = [V[6 * M + i] for i in range(M)]
    base = 8 * M
    surfaces = []
    for w, ob in enumerate(obstacles):
        Ps, Ss, r1, r2 = (ca.SX.sym(k, 3) for k in ("P", "S", "r1", "r2"))
        p, R = ca.SX.sym("p", 3), ca.SX.sym("R", 3, 3)
        pts = ob.surface(Ps, Ss, r1, r2, samples)
        world = ca.repmat(p, 1, samples) + ca.mtimes(R, ca.repmat(ca.DM(ob.translation), 1, samples) + ca.mtimes(ca.DM(ob.rotation), pts))
        fun = ca.Function(f"opensim_wrap_surface_{w}", [Ps, Ss, r1, r2, p, R], [world])
        e = V[base + PER_OBJECT * w + 7 : base + PER_OBJECT * w + 19]
        surfaces.append(fun(e[0:3], e[3:6], e[6:9], e[9:12], G[12 * w : 12 * w + 3], ca.reshape(G[12 * w + 3 : 12 * w + 12], 3, 3)))
    blocks, last = [], V[3 * M : 3 * M + 3]
    for i in range(M):
        point = ca.if_else(tag[i] == EMPTY, last, V[3 * M + 3 * i : 3 * M + 3 * i + 3]) if i else last
        block = ca.repmat(point, 1, samples)
        if i + 1 < M:  # the first of an object's two tangent points: its surface part
            for w in range(n):
                block = ca.if_else(ca.logic_and(tag[i] == w, tag[i + 1] == w), surfaces[w], block)
        if i:  # the second: the surface part's end again
            for w in range(n):
                block = ca.if_else(ca.logic_and(tag[i] == w, tag[i - 1] == w), ca.repmat(surfaces[w][:, -1], 1, samples), block)
        last = block[:, -1]
        blocks.append(block)
    return ca.horzcat(*blocks)


@functools.lru_cache(maxsize=None)
def _remove_fun(n_points, n, w):
    """The state with object ``w``'s tangent points removed from the path."""
    M = n_points + 2 * n
    V = ca.SX.sym("V", _size(n_points, n))
    x, xs, tag, arc = _unpack(V, n_points, n)[:4]
    x, xs, tag, arc = _removed(x, xs, tag, arc, w)
    rest = V[8 * M :]
    return ca.Function(f"opensim_wrap_remove_{w}", [V], [ca.vertcat(*x, *xs, ca.vertcat(*tag), ca.vertcat(*arc), rest)])


#: The rounds' Functions, one per distinct (wrap objects, ranges, number of points).
_PATHS = {}


def _key(o):
    """A hashable description of a wrap object (a frozen dataclass holding arrays)."""
    return (type(o).__name__,) + tuple((f.name, v.tobytes() if isinstance(v, np.ndarray) else v) for f in dataclasses.fields(o) for v in [getattr(o, f.name)])


def path_length(X, wraps, placements):
    """Length of a path through world points ``X`` (list of SX (3, 1)) over several wrap objects,
    by OpenSim's rounds (see the module docstring).

    Parameters
    ----------
    X : list of casadi.SX, shape (3, 1)
        The path's points in the base frame, m.
    wraps : tuple of hand_ocp.opensim_wrapping.PathWrap
        Two or more, in the ``PathWrapSet``'s order.
    placements : dict
        ``body -> (p, R)`` of the links, SX.

    Returns
    -------
    casadi.SX
        m (a call of the cached ``opensim_multiwrap_path`` Function).
    """
    return _call(X, wraps, placements, 0)[0]


def path_points(X, wraps, placements, samples):
    """Points of the wrapped path for drawing as OpenSim draws it, m: casadi.SX of shape
    (3, samples (n_points + 2 n)), ``samples >= 2`` per slot of the path (see :func:`_drawn`):
    its points, and each wrap object's surface part between its tangent points."""
    if samples < 2:
        raise ValueError(f"a surface part is drawn with at least 2 points, got samples={samples}")
    return _call(X, wraps, placements, samples)[1]


def _call(X, wraps, placements, samples):
    obstacles = tuple(pw.obstacle for pw in wraps)
    ranges = tuple((pw.start, pw.end) for pw in wraps)
    key = (tuple(_key(o) for o in obstacles), ranges, len(X), samples)
    if key not in _PATHS:
        _PATHS[key] = _path_fun(obstacles, ranges, len(X), samples)
    fun = _PATHS[key]
    G = ca.vertcat(*[ca.vertcat(placements[pw.obstacle.body][0], ca.reshape(placements[pw.obstacle.body][1], 9, 1)) for pw in wraps])
    return fun.call([ca.horzcat(*X), G])
