"""Compiled kernels of the viability map (docs/theory.md §11.7): swing checks over
piecewise-flat terrain and the union of viable intervals, in plain loops.

The swing checks are the foothold rules of :class:`~gaitcore.planning.footholds.Footholds`.
Every test is the one :meth:`Footholds.swing` makes, operation for operation (the same
sums, products and comparisons in the same order, no fast-math), so both give the same
booleans; a primitive stops being checked at its first failed sample. The terrain enters
as its contact height, a step function: constant between consecutive ``breaks`` (the
block edges or stone ends), with its own value at each break.

Signatures::

    union_into(owner, lo, hi, z_lo, z_hi, out, max_intervals) -> bool   # no join needed
    swing_ok(ks, x, h, x_new, h_new, px, py, touchdown_from, reach, clears_flat, ms_rule,
             clearance, tol, ms_spec, breaks, at_break, between, risers, steps, step_tops)
        -> bool[len(ks)]
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def _left(a: np.ndarray, v: float) -> int:
    """``np.searchsorted(a, v, side="left")``."""
    lo, hi = 0, a.size
    while lo < hi:
        mid = (lo + hi) // 2
        if a[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, error_model="numpy")
def contact(breaks: np.ndarray, at_break: np.ndarray, between: np.ndarray, x: float) -> float:
    """The step function: ``at_break[j]`` at ``breaks[j]``, ``between[j]`` on the open
    interval before ``breaks[j]`` (``between[-1]`` beyond the last)."""
    j = _left(breaks, x)
    if j < breaks.size and breaks[j] == x:
        return at_break[j]
    return between[j]


@njit(cache=True, error_model="numpy")
def _walk(breaks: np.ndarray, j: int, x: float) -> int:
    """``np.searchsorted(breaks, x, side="left")`` from the guess ``j`` (the previous
    sample's answer: the path moves little between samples)."""
    while j > 0 and breaks[j - 1] >= x:
        j -= 1
    while j < breaks.size and breaks[j] < x:
        j += 1
    return j


@njit(cache=True, error_model="numpy")
def _over_edges(k, x, h, h_new, px, py, ms_rule, clearance, tol, breaks, at_break, between,
                steps, step_tops, e_lo, e_hi) -> bool:
    """``Footholds._clearance_over_edges`` for one primitive (``steps[e_lo:e_hi]``: the
    risers inside the batch's range)."""
    t = px.shape[1]
    b = _left(breaks, x + px[k, 0])
    for j in range(t - 1):
        if px[k, j] >= ms_rule:
            xj = x + px[k, j]
            b = _walk(breaks, b, xj)
            g = at_break[b] if b < breaks.size and breaks[b] == xj else between[b]
            need = g + (1e-9 if abs(g - h_new) <= tol else clearance)
            if not (h + py[k, j] >= need):
                return False
    for e in range(e_lo, e_hi):
        edge = steps[e]
        low = math.inf
        for j in range(t - 1):
            x0, x1 = x + px[k, j], x + px[k, j + 1]
            if (x0 - edge) * (x1 - edge) <= 0.0:
                y0, y1 = h + py[k, j], h + py[k, j + 1]
                s = (edge - x0) / (x1 - x0) if x1 != x0 else 0.0
                s = min(max(s, 0.0), 1.0)
                low = min(low, y0 + s * (y1 - y0))
        if not (low >= step_tops[e] + clearance):
            return False
    return True


@njit(cache=True, error_model="numpy")
def swing_ok(ks, x, h, x_new, h_new, px, py, touchdown_from, reach, clears_flat, ms_rule,
             clearance, tol, ms_spec, breaks, at_break, between, risers, steps, step_tops):
    """``Footholds.swing(ks, x, h, x_new, h_new)`` on piecewise-flat terrain: the
    touchdown rule, then the flat-block shortcut for swings that end before the next
    riser and the full check (samples and risers) for the others."""
    n = ks.size
    ok = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        k = ks[i]
        r = touchdown_from[k]
        left = -math.inf
        if risers.size:
            j = _left(risers, x_new[i]) - 1
            if j >= 0:
                left = risers[j]
        ok[i] = (r <= ms_spec + 1e-12) or (left >= x + r - 1e-12)
    j = _left(steps, x)
    while j < steps.size and not steps[j] > x:
        j += 1
    room = steps[j] - x if j < steps.size else math.inf
    # The riser range of the full check is the batch's: from the guard to its farthest x.
    lo, hi = x + ms_rule - 1e-9, -math.inf
    for i in range(n):
        k = ks[i]
        if ok[i] and not reach[k] < room:
            for t in range(px.shape[1]):
                hi = max(hi, x + px[k, t])
    e_lo = _left(steps, lo)
    while e_lo < steps.size and not steps[e_lo] > lo:
        e_lo += 1
    e_hi = _left(steps, hi)  # the first riser at or beyond hi
    for i in range(n):
        if not ok[i]:
            continue
        k = ks[i]
        if reach[k] < room:
            ok[i] = clears_flat[k]
        else:
            ok[i] = _over_edges(k, x, h, h_new[i], px, py, ms_rule, clearance, tol, breaks,
                                at_break, between, steps, step_tops, e_lo, e_hi)
    return ok


@njit(cache=True, error_model="numpy")
def union_into(owner, lo, hi, z_lo, z_hi, out, max_intervals):
    """Cut each row's intervals ``[lo[r, i], hi[r, i]]`` to ``[z_lo[r], z_hi[r]]`` and write
    into ``out[a]`` the sorted disjoint union of those of each owner ``a = owner[r]``
    (empty and NaN intervals dropped; touching intervals join). Past ``max_intervals``
    per owner the two closest are joined, repeatedly (the first closest pair on a tie);
    returns False if that was needed. The same result as ``viability._merge``."""
    exact = True
    rows, m = lo.shape
    c_lo = np.empty(rows * m)
    c_hi = np.empty(rows * m)
    c_own = np.empty(rows * m, dtype=np.int64)
    count = 0
    for r in range(rows):
        for i in range(m):
            a = max(lo[r, i], z_lo[r])   # np.maximum / np.minimum: NaN stays NaN
            b = min(hi[r, i], z_hi[r])
            if math.isnan(lo[r, i]) or math.isnan(hi[r, i]) or not a <= b:
                continue
            c_lo[count], c_hi[count], c_own[count] = a, b, owner[r]
            count += 1
    glo = np.empty(count + 1)
    ghi = np.empty(count + 1)
    # The rows of each owner, by a counting sort on the owner (the union of one owner's
    # intervals does not depend on their order).
    n_own = out.shape[0]
    first = np.zeros(n_own + 1, dtype=np.int64)
    for r in range(count):
        first[c_own[r] + 1] += 1
    for a in range(n_own):
        first[a + 1] += first[a]
    fill = first[:-1].copy()
    by_owner = np.empty(count, dtype=np.int64)
    for r in range(count):
        by_owner[fill[c_own[r]]] = r
        fill[c_own[r]] += 1
    for a in range(n_own):
        idx = by_owner[first[a]:first[a + 1]]
        mine_lo, mine_hi = c_lo[idx], c_hi[idx]
        g = 0
        for t in np.argsort(mine_lo):
            if g == 0 or mine_lo[t] > ghi[g - 1]:
                glo[g], ghi[g] = mine_lo[t], mine_hi[t]
                g += 1
            elif mine_hi[t] > ghi[g - 1]:
                ghi[g - 1] = mine_hi[t]
        if g > max_intervals:
            exact = False
        while g > max_intervals:
            j, best = 0, glo[1] - ghi[0]
            for i in range(1, g - 1):
                if glo[i + 1] - ghi[i] < best:
                    j, best = i, glo[i + 1] - ghi[i]
            ghi[j] = ghi[j + 1]
            for i in range(j + 1, g - 1):
                glo[i], ghi[i] = glo[i + 1], ghi[i + 1]
            g -= 1
        for r in range(g):
            out[a, r, 0] = glo[r]
            out[a, r, 1] = ghi[r]
    return exact


@njit(cache=True, error_model="numpy")
def backward_into(i_from, i_to, positions, quantum, lengths, heights, ground, landing, ks,
                  starts, ends, z_lo, z_hi, gamma, psi, delta2, px, py, touchdown_from,
                  reach, clears_flat, ms_rule, clearance, tol, ms_spec, breaks, at_break,
                  between, risers, steps, step_tops, sets, moves, counts):
    """The viability map's backward recursion over footholds ``i_from, i_from − 1, …,
    i_to`` (docs/theory.md §11.3), the loop of ``viability_map`` compiled: per foothold,
    the configurations whose landing is on the lattice, viable and valid, the swing
    checks of their primitives (:func:`swing_ok`, one batch as there), the preimages of
    the successors' sets and their union (:func:`union_into`). Writes ``sets[i]``, the
    valid moves' positions in ``ks`` into ``moves[i − i_to, :counts[i − i_to]]``, and
    returns False if some union needed an enlargement. The same operations in the same
    order as the numpy path, so the same floats."""
    exact = True
    n_pos, n_cfg = positions.size, lengths.size
    m = sets.shape[2]
    j_of = np.empty(n_cfg, dtype=np.int64)
    ok = np.empty(n_cfg, dtype=np.bool_)
    x_new = np.empty(n_cfg)
    sel = np.empty(ks.size, dtype=np.int64)
    for i in range(i_from, i_to - 1, -1):
        counts[i - i_to] = 0
        x = positions[i]
        anyok = False
        for c in range(n_cfg):
            x_new[c] = x + lengths[c]
            j = _left(positions, x_new[c] - quantum)
            j = min(max(j, 0), n_pos - 1)
            j_of[c] = j
            ok[c] = abs(positions[j] - x_new[c]) <= quantum and not math.isnan(
                sets[j, c, 0, 0])
            anyok = anyok or ok[c]
        if not anyok:
            continue
        h = ground[i]
        n = 0
        for c in range(n_cfg):
            ok[c] = ok[c] and landing[i, c]
        for r in range(ks.size):
            if ok[ends[r]]:
                sel[n] = r
                n += 1
        cand = sel[:n]
        e = ends[cand]
        xs = np.empty(n)
        hs = np.empty(n)
        for t in range(n):
            xs[t] = x_new[e[t]]
            hs[t] = h + heights[e[t]]
        passed = swing_ok(ks[cand], x, h, xs, hs, px, py, touchdown_from, reach,
                          clears_flat, ms_rule, clearance, tol, ms_spec, breaks, at_break,
                          between, risers, steps, step_tops)
        good = cand[passed]
        if good.size == 0:
            continue
        lo = np.empty((good.size, m))
        hi = np.empty((good.size, m))
        for t in range(good.size):
            r = good[t]
            c = ends[r]
            j = j_of[c]
            for q in range(m):
                lo[t, q] = (sets[j, c, q, 0] / delta2[r] - psi[r]) / gamma[r]
                hi[t, q] = (sets[j, c, q, 1] / delta2[r] - psi[r]) / gamma[r]
            moves[i - i_to, t] = r
        counts[i - i_to] = good.size
        exact &= union_into(starts[good], lo, hi, z_lo[good], z_hi[good], sets[i], m)
    return exact

__all__ = ["backward_into", "contact", "swing_ok", "union_into"]
