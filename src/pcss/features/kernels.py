"""numba kernels: column grid, neighbour moments, closed-form 3x3 eigen-decomposition.

Everything here produces *primitives* per query point and scale (``P[q, s, :]``, layout
below); the features are functions of the primitives (``registry.py``). Design:

- Points live in a grid of vertical columns (``h`` x ``h`` in x, y), sorted by column and, in
  each column, by z (``build_grid``). A query visits the columns whose footprint meets its
  sphere and, by binary search on z, only the z-slice the sphere can reach. Work is per
  query point, in parallel blocks (``prange``); memory is a small buffer per thread.
- Coordinates are centred (the cloud's minimum subtracted in float64, as the grid is
  built), and all sums are taken over offsets *from the query point* (|d| <= search
  distance), so the covariance ``S2/n - m m^T`` has no cancellation from large coordinates (UTM offsets).
- Several radii cost one search at the largest: sparse clouds keep the neighbours of the
  largest sphere in a buffer and take one vectorised masked pass per radius; dense clouds
  (hundreds of neighbours) take the masked passes straight over the column slices.
- Covariance divisor: n (population), the thesis's eqs. 2.13 and 4.4 (its eq. 3.4 prints
  n - 1); only sum_of_eigenvalues and the raw eigenvalues depend on the choice.
- No array views handed to called functions in the per-point loops: numba counts references
  to an array's memory with atomic updates, and a view passed to a function that is not
  inlined costs two, on a cache line that every thread writes when the array is shared (the
  primitives ``out``). Functions get the whole array and the indices (``acc, s``,
  ``out, t``), and the small ones are inlined; a buffer is not reassigned in a loop (that too
  counts references). In a profile of the airborne benchmark these updates had been a fifth
  of the samples.

numba caches compiled code per source file: the kernels depend only on this file, so keep
the eigen solver here (a change in another module would not invalidate this file's cache).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# Layout of a primitive vector P[q, s, :]
P_N, P_L1, P_L2, P_L3, P_NX, P_NY, P_NZ, P_DZ, P_R, P_ROUGH, P_RX, P_RY, P_RZ = range(13)
NP = 13

_JIT = dict(cache=True, nogil=True, error_model="numpy")
_INLINE = dict(_JIT, inline="always")
_SQRT3 = math.sqrt(3.0)


# --- closed-form symmetric 3x3 eigen-decomposition ------------------------------------------

@nb.njit(**_INLINE)
def _cross_best(m00, m01, m02, m11, m12, m22):
    """Unit vector spanning the null space of a rank-2 symmetric M (largest row cross product).

    Returns (x, y, z, norm2) with norm2 the squared length before normalising (0 if rank < 2).
    """
    ax, ay, az = m01 * m12 - m02 * m11, m02 * m01 - m00 * m12, m00 * m11 - m01 * m01
    bx, by, bz = m01 * m22 - m02 * m12, m02 * m02 - m00 * m22, m00 * m12 - m01 * m02
    cx, cy, cz = m11 * m22 - m12 * m12, m12 * m02 - m01 * m22, m01 * m12 - m11 * m02
    na = ax * ax + ay * ay + az * az
    nb_ = bx * bx + by * by + bz * bz
    nc = cx * cx + cy * cy + cz * cz
    if na >= nb_ and na >= nc:
        x, y, z, n2 = ax, ay, az, na
    elif nb_ >= nc:
        x, y, z, n2 = bx, by, bz, nb_
    else:
        x, y, z, n2 = cx, cy, cz, nc
    if n2 <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    inv = 1.0 / math.sqrt(n2)
    return x * inv, y * inv, z * inv, n2


@nb.njit(**_INLINE)
def _orthogonal(x, y, z):
    """A unit vector orthogonal to the unit vector (x, y, z)."""
    if abs(x) <= abs(y) and abs(x) <= abs(z):
        ox, oy, oz = 0.0, -z, y          # (x, y, z) x (1, 0, 0)
    elif abs(y) <= abs(z):
        ox, oy, oz = z, 0.0, -x          # (x, y, z) x (0, 1, 0)
    else:
        ox, oy, oz = -y, x, 0.0          # (x, y, z) x (0, 0, 1)
    inv = 1.0 / math.sqrt(ox * ox + oy * oy + oz * oz)
    return ox * inv, oy * inv, oz * inv


@nb.njit(**_INLINE)
def _quad(a00, a01, a02, a11, a12, a22, ux, uy, uz, vx, vy, vz):
    """u^T A v for symmetric A."""
    return (ux * (a00 * vx + a01 * vy + a02 * vz) + uy * (a01 * vx + a11 * vy + a12 * vz)
            + uz * (a02 * vx + a12 * vy + a22 * vz))


@nb.njit(**_INLINE)
def _eig2(b00, b01, b11):
    """Eigenvalues big >= small of [[b00, b01], [b01, b11]] and the unit eigenvector of small."""
    mean, half = 0.5 * (b00 + b11), 0.5 * (b00 - b11)
    root = math.sqrt(half * half + b01 * b01)
    big = mean + root
    small = (b00 * b11 - b01 * b01) / big if big > 0.0 else mean - root   # no cancellation
    small = min(small, big)
    # (b01, small - b00) and (small - b11, b01) are eigenvectors; take the longer
    x1, y1, x2, y2 = b01, small - b00, small - b11, b01
    n1, n2 = x1 * x1 + y1 * y1, x2 * x2 + y2 * y2
    if n1 >= n2 and n1 > 0.0:
        inv = 1.0 / math.sqrt(n1)
        return big, small, x1 * inv, y1 * inv
    if n2 > 0.0:
        inv = 1.0 / math.sqrt(n2)
        return big, small, x2 * inv, y2 * inv
    return big, small, 1.0, 0.0


@nb.njit(**_JIT)
def eig3(a00, a01, a02, a11, a12, a22):
    """Eigenvalues l1 >= l2 >= l3 of a symmetric 3x3 matrix and the unit eigenvector of l3.

    Trigonometric closed form (Smith 1961), normal by cross products of the rows of A - l3 I.
    The closed form loses digits where two eigenvalues nearly coincide (its error is about
    eps l1^2 / gap): for lines (l2 - l3 small) and discs (l1 - l2 small) the best separated
    eigenvector is deflated instead and the other two eigenvalues come from a stable 2x2
    solve in its orthogonal complement, which keeps every eigenvalue within a few eps * l1
    (and small ones accurate relative to l2 for lines). Where two eigenvalues are equal the
    eigenvector is any valid one; for A = c I it is (0, 0, 1).
    """
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)
    if p2 <= 0.0:
        return q, q, q, 0.0, 0.0, 1.0
    p = math.sqrt(p2 / 6.0)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02))
    r = min(1.0, max(-1.0, det / (2.0 * p * p * p)))
    phi = math.acos(r) / 3.0
    c, sn = math.cos(phi), math.sin(phi)
    l1 = q + 2.0 * p * c
    l3 = q - p * (c + _SQRT3 * sn)          # 2 p cos(phi + 2 pi / 3)
    l2 = min(max(3.0 * q - l1 - l3, l3), l1)   # rounding must not break the order
    spread = l1 - l3
    line = l2 - l3 < 0.05 * spread
    disc = l1 - l2 < 1e-3 * spread
    lam = l1 if line else l3
    ex, ey, ez, n2 = _cross_best(a00 - lam, a01, a02, a11 - lam, a12, a22 - lam)
    if n2 <= 0.0:
        return l1, l2, l3, 0.0, 0.0, 1.0
    if not (line or disc):
        return l1, l2, l3, ex, ey, ez
    ux, uy, uz = _orthogonal(ex, ey, ez)
    wx, wy, wz = ey * uz - ez * uy, ez * ux - ex * uz, ex * uy - ey * ux
    big, small, cu, cw = _eig2(_quad(a00, a01, a02, a11, a12, a22, ux, uy, uz, ux, uy, uz),
                               _quad(a00, a01, a02, a11, a12, a22, ux, uy, uz, wx, wy, wz),
                               _quad(a00, a01, a02, a11, a12, a22, wx, wy, wz, wx, wy, wz))
    if line:   # e1 deflated: the complement holds l2, l3 and the normal
        big = min(big, l1)
        return l1, big, min(small, big), cu * ux + cw * wx, cu * uy + cw * wy, cu * uz + cw * wz
    return big, small, min(l3, small), ex, ey, ez   # e3 deflated: the complement holds l1, l2


# --- column grid -----------------------------------------------------------------------------

@nb.njit(**_JIT)
def _counting_sort(keys, nkeys):
    """Stable order of ``keys`` (ints in [0, nkeys)) and the start of each key (len nkeys + 1)."""
    start = np.zeros(nkeys + 1, np.int64)
    for k in keys:
        start[k + 1] += 1
    for i in range(nkeys):
        start[i + 1] += start[i]
    fill = start[:-1].copy()
    order = np.empty(keys.size, np.int64)
    for i in range(keys.size):
        k = keys[i]
        order[fill[k]] = i
        fill[k] += 1
    return order, start


_INSERTION = 32   # columns of at most this many points are sorted by insertion


@nb.njit(parallel=True, **_JIT)
def _sort_columns_by_z(order, start, xyz, z0):
    """Within each column, reorder ``order`` by the centred z (z - z0; stable), blocks of
    columns per task. Short columns (most: 7 points on average in the airborne benchmark) by
    insertion in place, long ones by merge sort: both stable, so the same order; the merge
    sort's four arrays per column had been most of the grid's time."""
    ncol, block = start.size - 1, 4096
    for g in nb.prange((ncol + block - 1) // block):
        for c in range(g * block, min((g + 1) * block, ncol)):
            a, b = start[c], start[c + 1]
            if b - a > _INSERTION:
                seg = order[a:b].copy()
                idx = np.argsort(xyz[seg, 2] - z0, kind="mergesort")
                order[a:b] = seg[idx]
            else:
                for j in range(a + 1, b):
                    v = order[j]
                    key = xyz[v, 2] - z0
                    k = j - 1
                    while k >= a and xyz[order[k], 2] - z0 > key:   # strictly: stable
                        order[k + 1] = order[k]
                        k -= 1
                    order[k + 1] = v



def build_grid(xyz: np.ndarray, shift: np.ndarray, h: float, top: np.ndarray | None = None):
    """Sort the points (N, 3), centred by subtracting ``shift`` (their minimum, so that every
    centred coordinate is >= 0), into columns of size h.

    Returns (order, xs, ys, zs, start, nx, ny): ``order[j]`` is the input index of sorted point
    j, ``xs/ys/zs`` its centred coordinates (contiguous), and column ``iy * nx + ix`` holds
    sorted points ``start[col]:start[col + 1]``, ascending in z. The centred coordinates are
    computed where they are used (the same float64 differences as ``xyz - shift``), not held
    as a copy of the cloud. ``top``: the centred maximum if the caller has it.
    """
    if top is None:
        top = xyz.max(axis=0) - shift     # (xyz - shift).max(axis=0): rounding is monotonic
    nx, ny = int(math.floor(top[0] / h)) + 1, int(math.floor(top[1] / h)) + 1
    order, start, xs, ys, zs = _grid(xyz, shift, h, nx, nx * ny)
    return order, xs, ys, zs, start, nx, ny


@nb.njit(**_JIT)
def _grid(xyz, shift, h, nx, ncol):
    """build_grid's arrays in one compiled call (one cache load for the four steps)."""
    order, start = _counting_sort(_column_keys(xyz, shift, h, nx), ncol)
    _sort_columns_by_z(order, start, xyz, shift[2])
    xs, ys, zs = _gather_sorted(xyz, shift, order)
    return order, start, xs, ys, zs


@nb.njit(parallel=True, **_JIT)
def _column_keys(xyz, shift, h, nx):
    keys = np.empty(xyz.shape[0], np.int64)
    for i in nb.prange(xyz.shape[0]):
        keys[i] = (int(math.floor((xyz[i, 1] - shift[1]) / h)) * nx
                   + int(math.floor((xyz[i, 0] - shift[0]) / h)))
    return keys


@nb.njit(parallel=True, **_JIT)
def _gather_sorted(xyz, shift, order):
    xs, ys, zs = np.empty(order.size), np.empty(order.size), np.empty(order.size)
    for j in nb.prange(order.size):
        i = order[j]
        xs[j], ys[j], zs[j] = xyz[i, 0] - shift[0], xyz[i, 1] - shift[1], xyz[i, 2] - shift[2]
    return xs, ys, zs


@nb.njit(parallel=True, **_JIT)
def _unpermute(rows, perm, tmp):
    for g in nb.prange(tmp.shape[0]):   # task g: rows g, g + T, g + 2T... through tmp[g]
        buf = tmp[g]
        for r in range(g, rows.shape[0], tmp.shape[0]):
            row = rows[r]
            buf[:] = row
            for t in range(perm.size):
                row[perm[t]] = buf[t]


def unpermute_rows(rows: np.ndarray, perm: np.ndarray, threads: int) -> None:
    """In place, for each row: the value at column t moves to column perm[t].

    One parallel call, ``threads`` tasks, each through one preallocated row buffer
    (allocating a copy per row fragments the heap: up to hundreds of MB more peak memory).
    """
    tmp = np.empty((max(1, min(threads, rows.shape[0])), rows.shape[1]), rows.dtype)
    _unpermute(rows, perm, tmp)


@nb.njit(**_INLINE)
def _lower_bound(z, lo, hi, v):
    """First index in [lo, hi) with z[index] >= v (z ascending); hi if none. Branch-free steps."""
    n = hi - lo
    if n <= 0:
        return lo
    while n > 1:
        half = n >> 1
        lo = lo + half if z[lo + half - 1] < v else lo
        n -= half
    return lo + 1 if z[lo] < v else lo


@nb.njit(**_INLINE)
def _upper_bound(z, lo, hi, v):
    """First index in [lo, hi) with z[index] > v (z ascending); hi if none. Branch-free steps."""
    n = hi - lo
    if n <= 0:
        return lo
    while n > 1:
        half = n >> 1
        lo = lo + half if z[lo + half - 1] <= v else lo
        n -= half
    return lo + 1 if z[lo] <= v else lo


@nb.njit(**_INLINE)
def _gap(v, lo, h):
    """Distance from v to the interval [lo, lo + h] (0 inside)."""
    if v < lo:
        return lo - v
    if v > lo + h:
        return v - lo - h
    return 0.0


# --- primitives from moments -----------------------------------------------------------------

@nb.njit(**_INLINE)
def _finish(acc, s, radius, rx, ry, rz, rough, out, t):
    """Primitives from the moments ``acc[s]`` (n, S1[3], S2[6], zmin, zmax) into ``out[t, s]``
    (the arrays and indices are passed, not views: a view of an array shared by the threads
    costs two atomic reference count updates on a cache line that they all write)."""
    n = acc[s, 0]
    out[t, s, P_N] = n
    out[t, s, P_DZ] = acc[s, 11] - acc[s, 10]
    out[t, s, P_R] = radius
    out[t, s, P_RX], out[t, s, P_RY], out[t, s, P_RZ] = rx, ry, rz
    out[t, s, P_ROUGH] = np.nan
    if n < 3.0:              # no plane, no normal: every eigen feature is NaN (registry rule)
        for k in (P_L1, P_L2, P_L3, P_NX, P_NY, P_NZ):
            out[t, s, k] = np.nan
        return
    w = 1.0 / n
    mx, my, mz = acc[s, 1] * w, acc[s, 2] * w, acc[s, 3] * w
    l1, l2, l3, ex, ey, ez = eig3(acc[s, 4] * w - mx * mx, acc[s, 5] * w - mx * my,
                                  acc[s, 6] * w - mx * mz, acc[s, 7] * w - my * my,
                                  acc[s, 8] * w - my * mz, acc[s, 9] * w - mz * mz)
    out[t, s, P_L1], out[t, s, P_L2], out[t, s, P_L3] = max(l1, 0.0), max(l2, 0.0), max(l3, 0.0)
    out[t, s, P_NX], out[t, s, P_NY], out[t, s, P_NZ] = ex, ey, ez
    if rough and n >= 4.0:   # the plane of the neighbours without the point (offset 0) itself
        w = 1.0 / (n - 1.0)
        mx, my, mz = acc[s, 1] * w, acc[s, 2] * w, acc[s, 3] * w
        f1, _, _, fx, fy, fz = eig3(acc[s, 4] * w - mx * mx, acc[s, 5] * w - mx * my,
                                    acc[s, 6] * w - mx * mz, acc[s, 7] * w - my * my,
                                    acc[s, 8] * w - my * mz, acc[s, 9] * w - mz * mz)
        if f1 > 0.0:         # else the other points coincide: no plane
            out[t, s, P_ROUGH] = abs(mx * fx + my * fy + mz * fz)


_FAST = dict(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc", "contract"})
_FAR = 1e300   # farther than any offset: "outside" for the z min / max chains


# --- gathering neighbours -------------------------------------------------------------------
#
# A gather visits the columns whose footprint meets the sphere and, in each, the z-slice the
# sphere can reach (all of it when the column's whole z range is reachable), and keeps the
# points inside: buf (4, cap) gets rows dx, dy, dz, d2 of the offsets from the query point.

@nb.njit(**_FAST)
def _keep_slice(xs, ys, zs, lo, hi, px, py, pz, r2, buf, at):
    """Append the sorted points lo..hi-1 within sqrt(r2) of p to buf from column ``at``.

    Stores every point and advances only past those inside (no branch); the loop runs over
    views from index 0 so that numba drops its wrap-around checks. Returns the new count,
    which may exceed buf's width (then the tail was not stored).
    """
    xv, yv, zv = xs[lo:hi], ys[lo:hi], zs[lo:hi]
    bx, by, bz, bd = buf[0], buf[1], buf[2], buf[3]
    last = buf.shape[1] - 1
    c = at
    for j in range(xv.size):
        dx, dy, dz = xv[j] - px, yv[j] - py, zv[j] - pz
        d2 = dx * dx + dy * dy + dz * dz
        slot = min(c, last)
        bx[slot], by[slot], bz[slot], bd[slot] = dx, dy, dz, d2
        c += d2 <= r2
    return c


@nb.njit(**_JIT)
def _slice_of(zs, a, b, pz, dzr):
    """The part lo..hi-1 of column a..b-1 (ascending z) with |z - pz| <= dzr."""
    if zs[a] >= pz - dzr and zs[b - 1] <= pz + dzr:
        return a, b
    lo = _lower_bound(zs, a, b, pz - dzr)
    return lo, _upper_bound(zs, lo, b, pz + dzr)


@nb.njit(**_JIT)
def _gather(i, xs, ys, zs, start, nx, ny, h, rho, buf):
    """Point i's neighbours within rho (itself included) into buf; returns their number
    (more than buf's width: buf too small, nothing usable stored)."""
    px, py, pz = xs[i], ys[i], zs[i]
    r2 = rho * rho
    cnt = 0
    cx0 = max(int(math.floor((px - rho) / h)), 0)
    cx1 = min(int(math.floor((px + rho) / h)), nx - 1)
    cy0 = max(int(math.floor((py - rho) / h)), 0)
    cy1 = min(int(math.floor((py + rho) / h)), ny - 1)
    for cy in range(cy0, cy1 + 1):
        gy = _gap(py, cy * h, h)
        for cx in range(cx0, cx1 + 1):
            gx = _gap(px, cx * h, h)
            g2 = gx * gx + gy * gy
            if g2 > r2:
                continue
            col = cy * nx + cx
            a, b = start[col], start[col + 1]
            if a == b:
                continue
            lo, hi = _slice_of(zs, a, b, pz, math.sqrt(r2 - g2))
            cnt = _keep_slice(xs, ys, zs, lo, hi, px, py, pz, r2, buf, cnt)
    return cnt


@nb.njit(**_JIT)
def _gather_rows(i, xs, ys, zs, start, nx, ny, h, rho, buf):
    """Like ``_gather``, for sparse clouds: per row of columns, the columns under the sphere's
    chord are one contiguous run of sorted points, visited whole (no z search per column)."""
    px, py, pz = xs[i], ys[i], zs[i]
    r2 = rho * rho
    cnt = 0
    cy0 = max(int(math.floor((py - rho) / h)), 0)
    cy1 = min(int(math.floor((py + rho) / h)), ny - 1)
    for cy in range(cy0, cy1 + 1):
        gy = _gap(py, cy * h, h)
        chord = math.sqrt(max(r2 - gy * gy, 0.0))
        cx0 = max(int(math.floor((px - chord) / h)), 0)
        cx1 = min(int(math.floor((px + chord) / h)), nx - 1)
        if cx1 >= cx0:
            row = cy * nx
            cnt = _keep_slice(xs, ys, zs, start[row + cx0], start[row + cx1 + 1], px, py, pz, r2,
                              buf, cnt)
    return cnt


@nb.njit(**_JIT)
def _gather_all(i, xs, ys, zs, start, nx, ny, h, rho, buf):
    """``_gather`` that widens buf until the neighbours fit. Returns (count, buf)."""
    while True:
        cnt = _gather(i, xs, ys, zs, start, nx, ny, h, rho, buf)
        if cnt < buf.shape[1]:
            return cnt, buf
        buf = np.empty((4, 2 * cnt + 1))


# --- moments ---------------------------------------------------------------------------------

@nb.njit(**_FAST)
def _sums(buf, cnt, cut2, acc, s):
    """n, S1, S2 of the buffered offsets with d2 <= cut2 into acc[s, :10] (vectorised pass)."""
    bx, by, bz, bd = buf[0], buf[1], buf[2], buf[3]
    n = sx = sy = sz = sxx = sxy = sxz = syy = syz = szz = 0.0
    for j in range(cnt):
        w = 1.0 if bd[j] <= cut2 else 0.0
        x, y, z = bx[j] * w, by[j] * w, bz[j] * w
        n += w
        sx += x
        sy += y
        sz += z
        sxx += x * x
        sxy += x * y
        sxz += x * z
        syy += y * y
        syz += y * z
        szz += z * z
    acc[s, 0], acc[s, 1], acc[s, 2], acc[s, 3] = n, sx, sy, sz
    acc[s, 4], acc[s, 5], acc[s, 6], acc[s, 7], acc[s, 8], acc[s, 9] = sxx, sxy, sxz, syy, syz, szz


@nb.njit(**_FAST)
def _zrange(buf, cnt, cut2, acc, s):
    """z min, z max of the buffered offsets with d2 <= cut2 into acc[s, 10:12].

    Four independent min / max chains (LLVM does not vectorise these reductions; one chain
    would wait on every compare).
    """
    bz, bd = buf[2], buf[3]
    lo0 = lo1 = lo2 = lo3 = _FAR
    hi0 = hi1 = hi2 = hi3 = -_FAR
    for q in range(cnt >> 2):
        j = 4 * q
        p0 = 0.0 if bd[j] <= cut2 else _FAR
        p1 = 0.0 if bd[j + 1] <= cut2 else _FAR
        p2 = 0.0 if bd[j + 2] <= cut2 else _FAR
        p3 = 0.0 if bd[j + 3] <= cut2 else _FAR
        lo0, hi0 = min(lo0, bz[j] + p0), max(hi0, bz[j] - p0)
        lo1, hi1 = min(lo1, bz[j + 1] + p1), max(hi1, bz[j + 1] - p1)
        lo2, hi2 = min(lo2, bz[j + 2] + p2), max(hi2, bz[j + 2] - p2)
        lo3, hi3 = min(lo3, bz[j + 3] + p3), max(hi3, bz[j + 3] - p3)
    for j in range(cnt & ~3, cnt):
        p0 = 0.0 if bd[j] <= cut2 else _FAR
        lo0, hi0 = min(lo0, bz[j] + p0), max(hi0, bz[j] - p0)
    acc[s, 10] = min(min(lo0, lo1), min(lo2, lo3))
    acc[s, 11] = max(max(hi0, hi1), max(hi2, hi3))


@nb.njit(**_FAST)
def _compact(buf, cnt, cut2):
    """Keep, in place and in order, the buffered offsets with d2 <= cut2; returns how many.

    Radii go from the largest down, so a sphere's pass reads only the next larger one's
    points (airborne: 73 + 32 + 19 + 8 + 2 of them, not 5 x 73). Stores every point and
    advances past those kept (no branch); the write index never passes the read index.
    """
    bx, by, bz, bd = buf[0], buf[1], buf[2], buf[3]
    c = 0
    for j in range(cnt):
        bx[c], by[c], bz[c], bd[c] = bx[j], by[j], bz[j], bd[j]
        c += bd[j] <= cut2
    return c


@nb.njit(**_INLINE)
def _moments(buf, cnt, cut2, zrange, acc, s):
    """Moments of the buffered offsets with d2 <= cut2 into acc[s] (z range only if asked;
    else NaN)."""
    _sums(buf, cnt, cut2, acc, s)
    if zrange:
        _zrange(buf, cnt, cut2, acc, s)
    else:
        acc[s, 10] = acc[s, 11] = np.nan


@nb.njit(**_INLINE)
def _nested_moments(buf, cnt, r2, zrange, acc):
    """Moments of the buffered neighbours at every radius r2[s], the largest first, each on
    the one before's compacted buffer, into acc[s]."""
    ns = r2.size
    for s in range(ns - 1, -1, -1):
        if s < ns - 1:
            cnt = _compact(buf, cnt, r2[s])
        _moments(buf, cnt, r2[s], zrange, acc, s)


@nb.njit(**_JIT)
def _grown_moments(i, xs, ys, zs, start, nx, ny, h, rho, cnt, r2, zrange, acc):
    """``_nested_moments`` of point i's cnt neighbours within rho, through a buffer of its own."""
    buf = np.empty((4, 2 * cnt + 1))
    cnt = _gather_rows(i, xs, ys, zs, start, nx, ny, h, rho, buf)
    _nested_moments(buf, cnt, r2, zrange, acc)


# --- radius kernel: all radii from one search ------------------------------------------------

@nb.njit(**_FAST)
def _slice_sums(xs, ys, zs, lo, hi, px, py, pz, cut2, acc):
    """Add n, S1, S2 of sorted points lo..hi-1 within sqrt(cut2) of p to acc[:10]."""
    xv, yv, zv = xs[lo:hi], ys[lo:hi], zs[lo:hi]
    n = sx = sy = sz = sxx = sxy = sxz = syy = syz = szz = 0.0
    for j in range(xv.size):
        dx, dy, dz = xv[j] - px, yv[j] - py, zv[j] - pz
        w = 1.0 if dx * dx + dy * dy + dz * dz <= cut2 else 0.0
        x, y, z = dx * w, dy * w, dz * w
        n += w
        sx += x
        sy += y
        sz += z
        sxx += x * x
        sxy += x * y
        sxz += x * z
        syy += y * y
        syz += y * z
        szz += z * z
    acc[0] += n
    acc[1] += sx
    acc[2] += sy
    acc[3] += sz
    acc[4] += sxx
    acc[5] += sxy
    acc[6] += sxz
    acc[7] += syy
    acc[8] += syz
    acc[9] += szz


@nb.njit(**_JIT)
def _slice_zrange(xs, ys, zs, lo, hi, px, py, pz, cut2, acc):
    """Widen acc[10:12] (z offsets, starting at the point's own 0) to the lowest / highest
    points of the z-sorted slice lo..hi-1 within sqrt(cut2) of p.

    Scans in from each end, and only where the slice's end could beat the current extreme.
    """
    if zs[lo] - pz < acc[10]:
        j = lo
        while j < hi and (xs[j] - px) ** 2 + (ys[j] - py) ** 2 + (zs[j] - pz) ** 2 > cut2:
            j += 1
        if j < hi:
            acc[10] = min(acc[10], zs[j] - pz)
    if zs[hi - 1] - pz > acc[11]:
        j = hi - 1
        while j >= lo and (xs[j] - px) ** 2 + (ys[j] - py) ** 2 + (zs[j] - pz) ** 2 > cut2:
            j -= 1
        if j >= lo:
            acc[11] = max(acc[11], zs[j] - pz)


@nb.njit(**_JIT)
def _direct_moments(i, xs, ys, zs, start, nx, ny, h, r2, zrange, acc):
    """Moments of point i's spheres (radii^2 r2, ascending) straight from the sorted columns.

    For dense clouds: no buffer, one vectorised masked pass per slice and radius. The z range
    starts from the point's own column (which usually holds the extremes), so that the other
    columns are scanned only where their slice's end could still beat it.
    """
    px, py, pz = xs[i], ys[i], zs[i]
    ns = r2.size
    for s in range(ns):
        acc[s, :] = 0.0      # z min / max start at the point itself (offset 0)
    rho = math.sqrt(r2[ns - 1])
    own = int(math.floor(py / h)) * nx + int(math.floor(px / h))
    if zrange:
        lo, hi = _slice_of(zs, start[own], start[own + 1], pz, rho)
        for s in range(ns):
            _slice_zrange(xs, ys, zs, lo, hi, px, py, pz, r2[s], acc[s])
    cx0 = max(int(math.floor((px - rho) / h)), 0)
    cx1 = min(int(math.floor((px + rho) / h)), nx - 1)
    cy0 = max(int(math.floor((py - rho) / h)), 0)
    cy1 = min(int(math.floor((py + rho) / h)), ny - 1)
    for cy in range(cy0, cy1 + 1):
        gy = _gap(py, cy * h, h)
        for cx in range(cx0, cx1 + 1):
            gx = _gap(px, cx * h, h)
            g2 = gx * gx + gy * gy
            if g2 > r2[ns - 1]:
                continue
            col = cy * nx + cx
            a, b = start[col], start[col + 1]
            if a == b:
                continue
            lo, hi = _slice_of(zs, a, b, pz, math.sqrt(r2[ns - 1] - g2))
            if hi == lo:
                continue
            for s in range(ns):
                if g2 <= r2[s]:
                    _slice_sums(xs, ys, zs, lo, hi, px, py, pz, r2[s], acc[s])
                    if zrange and col != own:
                        _slice_zrange(xs, ys, zs, lo, hi, px, py, pz, r2[s], acc[s])


@nb.njit(parallel=True, **_JIT)
def radius_primitives(xs, ys, zs, start, nx, ny, h, radii, qpos, origin, rough, zrange, direct,
                      out):
    """P for the sorted points ``qpos`` at every radius (ascending): out (len(qpos), S, NP).

    ``direct``: accumulate straight from the columns (dense clouds) instead of through a
    buffer of the neighbours, one masked pass per radius (sparse clouds, where column slices
    hold a few points each).
    """
    ns = radii.size
    r2 = radii * radii
    block = 64
    for b in nb.prange((qpos.size + block - 1) // block):
        buf = np.empty((4, 1024))
        acc = np.empty((ns, 12))
        for t in range(b * block, min((b + 1) * block, qpos.size)):
            i = qpos[t]
            if direct:
                _direct_moments(i, xs, ys, zs, start, nx, ny, h, r2, zrange, acc)
            else:
                cnt = _gather_rows(i, xs, ys, zs, start, nx, ny, h, radii[ns - 1], buf)
                if cnt < buf.shape[1]:
                    _nested_moments(buf, cnt, r2, zrange, acc)
                else:   # more neighbours than the buffer holds: a bigger one, for this point
                    _grown_moments(i, xs, ys, zs, start, nx, ny, h, radii[ns - 1], cnt, r2, zrange,
                                   acc)
            rx, ry, rz = xs[i] - origin[0], ys[i] - origin[1], zs[i] - origin[2]
            for s in range(ns):
                if not zrange:
                    acc[s, 10] = acc[s, 11] = np.nan
                _finish(acc, s, radii[s], rx, ry, rz, rough, out, t)


# --- nearest kernel: k nearest within d, or at least m ---------------------------------------

@nb.njit(**_JIT)
def _kth_smallest(v, n, k):
    """The k-th smallest (1-based) of v[:n]; reorders v[:n] (Wirth's selection)."""
    lo, hi, t = 0, n - 1, k - 1
    while lo < hi:
        x = v[t]
        i, j = lo, hi
        while True:
            while v[i] < x:
                i += 1
            while x < v[j]:
                j -= 1
            if i <= j:
                v[i], v[j] = v[j], v[i]
                i += 1
                j -= 1
            if i > j:
                break
        if j < t:
            lo = i
        if t < i:
            hi = j
    return v[t]


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc"})
def _count_within(buf, cnt, cut2):
    c = 0
    for j in range(cnt):
        c += buf[3, j] <= cut2
    return c


@nb.njit(**_JIT)
def _moments_first(buf, cnt, cut2, limit, acc, s):
    """Moments of the buffered offsets with d2 < cut2, then of those at cut2 while fewer than
    limit (kNN with ties at the k-th distance: exactly k, in the grid's order)."""
    acc[s, :10] = 0.0
    acc[s, 10], acc[s, 11] = np.inf, -np.inf
    taken = 0
    for sweep in range(2):
        for j in range(cnt):
            d2 = buf[3, j]
            if (d2 < cut2) if sweep == 0 else (d2 == cut2 and taken < limit):
                dx, dy, dz = buf[0, j], buf[1, j], buf[2, j]
                acc[s, 0] += 1.0
                acc[s, 1] += dx
                acc[s, 2] += dy
                acc[s, 3] += dz
                acc[s, 4] += dx * dx
                acc[s, 5] += dx * dy
                acc[s, 6] += dx * dz
                acc[s, 7] += dy * dy
                acc[s, 8] += dy * dz
                acc[s, 9] += dz * dz
                acc[s, 10] = min(acc[s, 10], dz)
                acc[s, 11] = max(acc[s, 11], dz)
                taken += 1


@nb.njit(**_JIT)
def _gather_enough(i, xs, ys, zs, start, nx, ny, h, rho, rho_stop, need, buf):
    """Gather within rho, growing rho (up to rho_stop) until ``need`` points lie within it.

    Returns (count, rho used, buf).
    """
    while True:
        cnt, buf = _gather_all(i, xs, ys, zs, start, nx, ny, h, rho, buf)
        if cnt >= need or rho >= rho_stop:
            return cnt, rho, buf
        rho = min(rho_stop, rho * max(1.2, 1.1 * math.sqrt(need / max(cnt, 1))))


@nb.njit(parallel=True, **_JIT)
def nearest_primitives(xs, ys, zs, start, nx, ny, h, distance, k, m, span, qpos, origin, rough,
                       zrange, out):
    """P for ``k``-nearest-within-``distance`` (k > 0) or at-least-``m`` (m > 0) neighbourhoods.

    ``span`` bounds the growth of the min-count search (the grid's diagonal). out (nq, 1, NP).
    Support radius P_R: kNN: the k-th distance where k were found, else ``distance``; min
    count: ``distance``, or the m-th distance where the sphere had to grow.
    """
    block = 64
    for b in nb.prange((qpos.size + block - 1) // block):
        buf = np.empty((4, 1024))
        scratch = np.empty(1024)
        acc = np.empty((1, 12))
        guess = distance
        for t in range(b * block, min((b + 1) * block, qpos.size)):
            i = qpos[t]
            if k > 0:   # start from the previous point's k-th distance
                rho0, stop, need = min(distance, 1.15 * guess), distance, k
            else:
                rho0, stop, need = distance, max(span, distance), m
            cnt, rho, buf = _gather_enough(i, xs, ys, zs, start, nx, ny, h, rho0, stop, need, buf)
            cut, support = rho * rho, distance
            if (k > 0 and cnt >= k) or (m > 0 and rho > distance):
                if scratch.size < cnt:
                    scratch = np.empty(buf.shape[1])
                scratch[:cnt] = buf[3, :cnt]
                cut = _kth_smallest(scratch, cnt, min(need, cnt))
                support = max(math.sqrt(cut), 0.0 if k > 0 else distance)
            if k > 0 and cnt > k and _count_within(buf, cnt, cut) > k:
                _moments_first(buf, cnt, cut, k, acc, 0)   # ties at the k-th: exactly k, spatial order
            else:
                _moments(buf, cnt, cut, zrange, acc, 0)    # everything within the cut
            guess = support
            rx, ry, rz = xs[i] - origin[0], ys[i] - origin[1], zs[i] - origin[2]
            _finish(acc, 0, support, rx, ry, rz, rough, out, t)
