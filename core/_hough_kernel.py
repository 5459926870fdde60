"""Compiled search for the exact rectangle GHT maximum (see :mod:`core.hough`).

Notation, per orientation θ_m, in cell units of the θ-rotated frame:

* a *parity* p ∈ {0, 1} selects the binning q = floor(W + p/2) used by sizes n with n mod 2 = p;
* an accumulator entry for size (L, H) and centre cell (a, b) equals the number of binned
  points on the outline of the cell rectangle with columns c0 = a − floor(L/2), c1 = c0 + L and
  rows r0 = b − floor(H/2), r1 = r0 + H, each side counted separately (SPEC §4);
* with a band w > 0 each side is widened to a box reaching w cells beyond it on every side.

The search is a branch and bound. Every outline holds at most the points of its two (widened)
columns plus its two (widened) rows, so a column pair of weight wc and a row pair of weight wr
bound every rectangle they form by wc + wr. Orientations and parities are visited by decreasing
bound, pairs are enumerated by decreasing weight from weight-sorted columns and rows, and a
branch is cut only when its bound is below the best exact count, or equal to it with a larger
tie-break key: every tie is still scored, so the result is the exact argmax with the SPEC's
tie-break.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Layout of the int64 result vector returned by ``search``.
RESULT_FIELDS = ("m", "L", "H", "a", "b", "votes")


@njit(cache=True, nogil=True)
def _valid(n: int, n_min: int, n_max: int, n_step: int, parity: int) -> bool:
    if n < n_min or n > n_max:
        return False
    if (n - n_min) % n_step != 0:
        return False
    return (n & 1) == parity


@njit(cache=True, nogil=True)
def _bins(w: np.ndarray, parity: int, out: np.ndarray) -> None:
    half = 0.5 * parity
    for i in range(w.shape[0]):
        out[i] = np.int64(np.floor(w[i] + half))


@njit(cache=True, nogil=True)
def _widened(bins: np.ndarray, base: int, size: int, band: int) -> np.ndarray:
    """Counts of points whose bin lies within ``band`` of each index ``base + i``."""
    hist = np.zeros(size + 1, dtype=np.int64)
    for i in range(bins.shape[0]):
        lo = bins[i] - band - base
        hi = bins[i] + band - base + 1
        lo = max(lo, 0)
        hi = min(hi, size)
        if lo < hi:
            hist[lo] += 1
            hist[hi] -= 1
    out = np.empty(size, dtype=np.int64)
    acc = 0
    for i in range(size):
        acc += hist[i]
        out[i] = acc
    return out


@njit(cache=True, nogil=True)
def _sort_desc(weights: np.ndarray) -> np.ndarray:
    """Indices by decreasing weight, ties by increasing index (a stable counting sort)."""
    top = 0
    for v in weights:
        top = max(top, v)
    counts = np.zeros(top + 2, dtype=np.int64)
    for v in weights:
        counts[top - v + 1] += 1
    for i in range(1, top + 2):
        counts[i] += counts[i - 1]
    order = np.empty(weights.shape[0], dtype=np.int64)
    for i in range(weights.shape[0]):
        slot = top - weights[i]
        order[counts[slot]] = i
        counts[slot] += 1
    return order


@njit(cache=True, nogil=True)
def _max_pair(
    weights: np.ndarray, order: np.ndarray, n_min: int, n_max: int, n_step: int, parity: int
) -> int:
    """The largest weights[i] + weights[i + n] over valid sizes n (−1 when none exists)."""
    size = weights.shape[0]
    best = -1
    for ii in range(size - 1):
        i = order[ii]
        if weights[i] + weights[order[ii + 1]] <= best:
            break
        for jj in range(ii + 1, size):
            j = order[jj]
            total = weights[i] + weights[j]
            if total <= best:
                break
            if _valid(abs(j - i), n_min, n_max, n_step, parity):
                best = total
                break
    return best


@njit(cache=True, nogil=True)
def _gapped_pair_bound(weights: np.ndarray, gap: int) -> int:
    """A cheap bound on any pair: the largest weights[i] + weights[j] with j − i ≥ gap.

    ``weights`` covers the data only; a partner beyond it weighs 0, so the heaviest single
    index bounds those pairs.
    """
    size = weights.shape[0]
    best = weights.max()
    suffix = -1
    for i in range(size - 1, -1, -1):
        j = i + gap
        if j < size:
            suffix = max(suffix, weights[j])
        if suffix >= 0:
            best = max(best, weights[i] + suffix)
    return best


@njit(cache=True, nogil=True)
def _csr(major: np.ndarray, minor: np.ndarray, n_major: int) -> tuple[np.ndarray, np.ndarray]:
    """Points grouped by ``major`` index, ``minor`` sorted within each group."""
    n = major.shape[0]
    by_minor = np.argsort(minor, kind="mergesort")
    ptr = np.zeros(n_major + 1, dtype=np.int64)
    for i in range(n):
        ptr[major[i] + 1] += 1
    for i in range(n_major):
        ptr[i + 1] += ptr[i]
    fill = ptr[:-1].copy()
    values = np.empty(n, dtype=np.int64)
    for t in range(n):
        i = by_minor[t]
        values[fill[major[i]]] = minor[i]
        fill[major[i]] += 1
    return ptr, values


@njit(cache=True, nogil=True)
def _box(
    ptr: np.ndarray,
    values: np.ndarray,
    major_lo: int,
    major_hi: int,
    minor_lo: int,
    minor_hi: int,
) -> int:
    """Points with major index in [major_lo, major_hi] and minor in [minor_lo, minor_hi]."""
    n_major = ptr.shape[0] - 1
    major_lo = max(major_lo, 0)
    major_hi = min(major_hi, n_major - 1)
    total = 0
    for g in range(major_lo, major_hi + 1):
        start = ptr[g]
        stop = ptr[g + 1]
        if start == stop:
            continue
        lo = np.searchsorted(values[start:stop], minor_lo, side="left")
        hi = np.searchsorted(values[start:stop], minor_hi, side="right")
        total += hi - lo
    return total


@njit(cache=True, nogil=True)
def _better(votes: int, key: np.ndarray, best: np.ndarray) -> bool:
    """Whether (votes, key) beats the incumbent: more votes, or as many and a smaller key."""
    if votes != best[5]:
        return votes > best[5]
    for t in range(5):
        if key[t] != best[t]:
            return key[t] < best[t]
    return False


@njit(cache=True, nogil=True)
def _key_exceeds(key: np.ndarray, best: np.ndarray) -> bool:
    for t in range(5):
        if key[t] != best[t]:
            return key[t] > best[t]
    return False


@njit(cache=True, nogil=True)
def _scan(
    colw: np.ndarray,
    roww: np.ndarray,
    col_order: np.ndarray,
    row_order: np.ndarray,
    rp_max: int,
    col_ptr: np.ndarray,
    col_rows: np.ndarray,
    row_ptr: np.ndarray,
    row_cols: np.ndarray,
    c_base: int,
    r_base: int,
    c_off: int,
    r_off: int,
    m: int,
    pu: int,
    pv: int,
    l_min: int,
    l_max: int,
    l_step: int,
    h_min: int,
    h_max: int,
    h_step: int,
    w: int,
    limit: int,
    best: np.ndarray,
    best_lh: np.ndarray,
    key: np.ndarray,
    stats: np.ndarray,
    max_scored: int,
) -> None:
    """Score every outline of one (θ, parity) whose pair bound can still win.

    With ``limit > 0`` only that many valid column pairs, and as many row pairs for each, are
    scored: a cheap pass that raises the incumbent before the exhaustive one.
    """
    n_cols = colw.shape[0]
    n_rows = roww.shape[0]
    col_pairs = 0
    # Unordered pairs by decreasing weight of their heavier member, then of the lighter one.
    for ii in range(n_cols - 1):
        wi = colw[col_order[ii]]
        if wi + colw[col_order[ii + 1]] + rp_max < best[5]:
            return
        for jj in range(ii + 1, n_cols):
            cw = wi + colw[col_order[jj]]
            if cw + rp_max < best[5]:
                break
            i = min(col_order[ii], col_order[jj])
            j = max(col_order[ii], col_order[jj])
            size_l = j - i
            if not _valid(size_l, l_min, l_max, l_step, pu):
                continue
            col_pairs += 1
            if limit > 0 and col_pairs > limit:
                return
            c0 = i + c_off  # data-extent index of the left column
            c1 = j + c_off
            row_pairs = 0
            for kk in range(n_rows - 1):
                wr = roww[row_order[kk]]
                if cw + wr + roww[row_order[kk + 1]] < best[5]:
                    break
                if limit > 0 and row_pairs >= limit:
                    break
                for ll in range(kk + 1, n_rows):
                    total = cw + wr + roww[row_order[ll]]
                    if total < best[5]:
                        break
                    r = min(row_order[kk], row_order[ll])
                    q = max(row_order[kk], row_order[ll])
                    size_h = q - r
                    if not _valid(size_h, h_min, h_max, h_step, pv):
                        continue
                    row_pairs += 1
                    if limit > 0 and row_pairs > limit:
                        break
                    key[0] = m
                    key[1] = (size_l - l_min) // l_step
                    key[2] = (size_h - h_min) // h_step
                    key[3] = i + c_base + size_l // 2
                    key[4] = r + r_base + size_h // 2
                    if total == best[5] and _key_exceeds(key, best):
                        continue
                    r0 = r + r_off
                    r1 = q + r_off
                    stats[2] += 1
                    if stats[2] > max_scored:
                        return  # over the work budget: the caller reports it
                    votes = (
                        _box(col_ptr, col_rows, c0 - w, c0 + w, r0 - w, r1 + w)
                        + _box(col_ptr, col_rows, c1 - w, c1 + w, r0 - w, r1 + w)
                        + _box(row_ptr, row_cols, r0 - w, r0 + w, c0 - w, c1 + w)
                        + _box(row_ptr, row_cols, r1 - w, r1 + w, c0 - w, c1 + w)
                    )
                    if _better(votes, key, best):
                        best[:5] = key
                        best[5] = votes
                        best_lh[0] = size_l
                        best_lh[1] = size_h


@njit(cache=True, nogil=True)
def search(
    x: np.ndarray,
    y: np.ndarray,
    cos_t: np.ndarray,
    sin_t: np.ndarray,
    cell: float,
    l_min: int,
    l_max: int,
    l_step: int,
    h_min: int,
    h_max: int,
    h_step: int,
    band: int,
    stats: np.ndarray,
    max_scored: int,
) -> np.ndarray:
    """Exact argmax of the rectangle accumulator; returns (m, L, H, a, b, votes) as int64.

    ``stats`` (int64, 3) receives the number of (θ, parity) combinations opened, those whose
    pairs were searched, and the outlines scored exactly. The search stops once more than
    ``max_scored`` outlines were scored; ``stats[2]`` then tells the caller so.
    """
    n_theta = cos_t.shape[0]
    n = x.shape[0]
    w = band
    # Tie-break keys are (m, j, k, a, b); the incumbent also holds votes in slot 5. The sixth
    # slot starts below any count so the first scored candidate always wins.
    best = np.empty(6, dtype=np.int64)
    best[0] = n_theta
    best[1] = 0
    best[2] = 0
    best[3] = 0
    best[4] = 0
    best[5] = -1
    best_lh = np.zeros(2, dtype=np.int64)
    key = np.empty(5, dtype=np.int64)

    has_l = np.zeros(2, dtype=np.bool_)
    has_h = np.zeros(2, dtype=np.bool_)
    for size in range(l_min, l_max + 1, l_step):
        has_l[size & 1] = True
    for size in range(h_min, h_max + 1, h_step):
        has_h[size & 1] = True

    u_all = np.empty((n_theta, n))
    v_all = np.empty((n_theta, n))
    # Cheap bound per (m, parity): best gapped pair of widened column (row) sums.
    col_bound = np.full((n_theta, 2), -1, dtype=np.int64)
    row_bound = np.full((n_theta, 2), -1, dtype=np.int64)
    qb = np.empty(n, dtype=np.int64)
    for m in range(n_theta):
        c = cos_t[m]
        s = sin_t[m]
        for i in range(n):
            u_all[m, i] = (x[i] * c + y[i] * s) / cell
            v_all[m, i] = (-x[i] * s + y[i] * c) / cell
        for p in range(2):
            if has_l[p]:
                _bins(u_all[m], p, qb)
                lo = qb.min() - w
                hist = _widened(qb, lo, qb.max() + w - lo + 1, w)
                col_bound[m, p] = _gapped_pair_bound(hist, l_min)
            if has_h[p]:
                _bins(v_all[m], p, qb)
                lo = qb.min() - w
                hist = _widened(qb, lo, qb.max() + w - lo + 1, w)
                row_bound[m, p] = _gapped_pair_bound(hist, h_min)

    n_combo = n_theta * 4
    combo_bound = np.full(n_combo, -1, dtype=np.int64)
    for m in range(n_theta):
        for pu in range(2):
            for pv in range(2):
                if col_bound[m, pu] >= 0 and row_bound[m, pv] >= 0:
                    combo_bound[m * 4 + pu * 2 + pv] = col_bound[m, pu] + row_bound[m, pv]
    combo_order = np.argsort(-combo_bound, kind="mergesort")

    qu = np.empty(n, dtype=np.int64)
    qv = np.empty(n, dtype=np.int64)
    for t in range(n_combo):
        if stats[2] > max_scored:
            break
        combo = combo_order[t]
        bound = combo_bound[combo]
        if bound < 0:
            break
        m = combo // 4
        pu = (combo // 2) % 2
        pv = combo % 2
        if bound < best[5] or (bound == best[5] and m > best[0]):
            break

        stats[0] += 1
        _bins(u_all[m], pu, qu)
        _bins(v_all[m], pv, qv)
        u_lo = qu.min()
        u_hi = qu.max()
        v_lo = qv.min()
        v_hi = qv.max()
        # Every column that can take part in a scoring outline, empty ones included.
        c_base = u_lo - w - l_max
        n_cols = (u_hi + w + l_max) - c_base + 1
        r_base = v_lo - w - h_max
        n_rows = (v_hi + w + h_max) - r_base + 1
        colw = _widened(qu, c_base, n_cols, w)
        roww = _widened(qv, r_base, n_rows, w)
        col_order = _sort_desc(colw)
        row_order = _sort_desc(roww)
        cp_max = _max_pair(colw, col_order, l_min, l_max, l_step, pu)
        rp_max = _max_pair(roww, row_order, h_min, h_max, h_step, pv)
        if cp_max < 0 or rp_max < 0:
            continue
        if cp_max + rp_max < best[5] or (cp_max + rp_max == best[5] and m > best[0]):
            continue

        stats[1] += 1
        # Exact counts: points grouped by column (rows sorted) and by row (columns sorted),
        # in data-extent indices.
        cu = qu - u_lo
        rv = qv - v_lo
        col_ptr, col_rows = _csr(cu, rv, u_hi - u_lo + 1)
        row_ptr, row_cols = _csr(rv, cu, v_hi - v_lo + 1)
        # A few of the heaviest pairs first, so the bound starts cutting at once; then all.
        for limit in (4, -1):
            _scan(
                colw,
                roww,
                col_order,
                row_order,
                rp_max,
                col_ptr,
                col_rows,
                row_ptr,
                row_cols,
                c_base,
                r_base,
                c_base - u_lo,
                r_base - v_lo,
                m,
                pu,
                pv,
                l_min,
                l_max,
                l_step,
                h_min,
                h_max,
                h_step,
                w,
                limit,
                best,
                best_lh,
                key,
                stats,
                max_scored,
            )

    result = np.empty(6, dtype=np.int64)
    result[0] = best[0]
    result[1] = best_lh[0]
    result[2] = best_lh[1]
    result[3] = best[3]
    result[4] = best[4]
    result[5] = best[5]
    return result
