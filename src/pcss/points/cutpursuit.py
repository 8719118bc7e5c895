"""ℓ0 cut pursuit: a piecewise-constant approximation of per-node features on a weighted graph,
the partition of Superpoint Graph (Landrieu and Obozinski, "Cut pursuit: fast algorithms to
learn piecewise constant functions on general weighted graphs", SIAM J. Imaging Sci. 10(4), 2017).

Minimises the ℓ0 energy of a partition into components with values ``c_k`` (each component's
mean, the optimal value once the partition is fixed):

    E = ½ Σ_v ‖y_v − c_comp(v)‖² + ½ λ Σ_{uv ∈ E, comp(u) ≠ comp(v)} w_uv

Written for pcss (no package on the registry is both usable with numpy 2 and cleanly licensed).
Each iteration:

1. **Split.** Every open component proposes two values by 2-means (k-means++ seeding, a few
   restarts, seeded per component); then, ``flow_steps`` times, each of its nodes takes the
   nearer value under the penalty of the cut, by a minimum s-t cut (``pcss.points.maxflow``,
   all components at once, in parallel groups), and the two values move to their sides' means.
   The new components are the connected pieces of each side. A component that no cut changed
   (its cut left it whole, or, to within ``settle`` of its nodes, what was cut off came back
   in the merge) is tried again in 2, 4, 8, ... breadth-first pieces, each with values of its
   own, while the pieces hold ``min_piece`` nodes; then it is saturated (not cut again until
   it changes), as the reference saturates a component whose cut left it whole.
2. **Isolate.** Nodes that pay more for their fidelity than for all their edges (outliers,
   near neither of two values) become components of their own.
3. **Merge.** Adjacent components whose merge lowers the energy, ½ λ w_AB > ½ n_A n_B /
   (n_A + n_B) ‖c_A − c_B‖², are merged, the largest gain first (rounds of disjoint pairs
   until none gains).
4. Stop when the energy falls by less than ``tolerance`` (relative) or after ``max_iterations``;
   then ``swap_rounds`` rounds of swap moves may place the boundaries between adjacent
   components (off by default: on the partition benchmark two rounds lowered the energy by
   0.3-0.8 % for 15-30 % more time, and the energy is within 0.2 % of the reference's without).

Deterministic: the same graph, features and seed give the same partition on any thread count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from pcss.points import maxflow

_JIT = dict(cache=True, nogil=True)


@dataclass(frozen=True)
class CutPursuitConfig:
    """``reg_strength``: λ; the rest tune the search (defaults as Superpoint Graph's preset).
    ``min_piece``: a component that a split left whole is tried again in halves, quarters, ...
    (each piece with values of its own, see ``_units``) while the pieces hold this many nodes."""
    reg_strength: float = 0.1
    flow_steps: int = 1
    kmeans_iterations: int = 5
    kmeans_restarts: int = 3
    max_iterations: int = 15
    tolerance: float = 1e-3
    swap_rounds: int = 0
    settle: float = 0.02
    seed: int = 0
    min_piece: int = 5_000


@dataclass
class Partition:
    """``components[v]``: node v's component (0..n_components-1, in order of first node);
    ``values``: each component's mean feature; the energy and its two terms; iterations run."""
    components: np.ndarray
    values: np.ndarray
    energy: float
    fidelity: float
    contour: float
    iterations: int

    @property
    def n_components(self) -> int:
        return len(self.values)


def undirected_edges(source: np.ndarray, target: np.ndarray, weight: np.ndarray, n: int):
    """(u, v, w) with u < v, one edge per node pair, the weights of repeated pairs summed (a
    directed kNN graph lists mutual neighbours twice: the energy counts both), self-loops dropped."""
    source, target = np.asarray(source, np.int64), np.asarray(target, np.int64)
    keep = source != target
    u, v = np.minimum(source, target)[keep], np.maximum(source, target)[keep]
    key, inverse = np.unique(u * n + v, return_inverse=True)
    w = np.bincount(inverse, weights=np.asarray(weight, np.float64)[keep], minlength=key.size)
    return key // n, key % n, w


def energy(y: np.ndarray, u: np.ndarray, v: np.ndarray, w: np.ndarray, components: np.ndarray,
           reg_strength: float) -> tuple[float, float, float]:
    """(energy, fidelity, contour) of ``components`` with each component at its mean."""
    y = np.ascontiguousarray(y, np.float64)
    components = np.asarray(components, np.int64)
    n_comp = int(components.max()) + 1 if components.size else 0
    fidelity, cut = _energy_terms(y, components, _means(y, components, n_comp), np.asarray(u, np.int64),
                                  np.asarray(v, np.int64), np.asarray(w, np.float64))
    fidelity, contour = 0.5 * fidelity, 0.5 * reg_strength * cut
    return fidelity + contour, fidelity, contour


@nb.njit(**_JIT)
def _energy_terms(y, comp, values, u, v, w):
    """(Σ ‖y − value‖², Σ w of the edges between components)."""
    fid = 0.0
    for i in range(comp.size):
        for j in range(y.shape[1]):
            fid += (y[i, j] - values[comp[i], j]) ** 2
    cut = 0.0
    for e in range(u.size):
        if comp[u[e]] != comp[v[e]]:
            cut += w[e]
    return fid, cut


def cut_pursuit(y: np.ndarray, u: np.ndarray, v: np.ndarray, w: np.ndarray,
                config: CutPursuitConfig = CutPursuitConfig(), progress=None) -> Partition:
    """The ℓ0 partition of features ``y`` (n x D) on the undirected graph ``u[e] - v[e]`` with
    weights ``w[e]`` (``undirected_edges``). ``progress(iteration, n_components, energy)``."""
    y = np.ascontiguousarray(y, np.float64)
    n = len(y)
    u, v = np.asarray(u, np.int64), np.asarray(v, np.int64)
    w = np.asarray(w, np.float64)
    if n == 0:
        return Partition(np.zeros(0, np.int64), np.zeros((0, y.shape[1])), 0.0, 0.0, 0.0, 0)
    lam = float(config.reg_strength)
    comp = _union_find(n, u, v, np.zeros(n, np.int64), np.zeros(n, np.int64))
    best = energy(y, u, v, w, comp, lam)
    iterations = 0
    record = (comp, np.zeros(int(comp.max()) + 1, np.int64))     # (labelling, tries per component)
    for iterations in range(1, config.max_iterations + 1):
        tried = _tries(comp, *record)
        split, record, attempted = _split(y, u, v, w, comp, lam, config, iterations, tried)
        isolated = _isolate(y, u, v, w, split, lam)
        merged = _merge(y, u, v, w, isolated, lam)
        if isolated is not split:   # what an isolated node leaves may fall apart; merges join neighbours
            merged = _union_find(n, u, v, merged, merged)
        settled = _settled(comp, merged, attempted, config.settle)
        tries = np.where(settled >= 0, tried[settled] + 1, _tries(merged, *record))
        record = (merged, tries)
        current = energy(y, u, v, w, merged, lam)
        if progress is not None:
            progress(iterations, int(merged.max()) + 1, current[0])
        gain = best[0] - current[0]
        if current[0] <= best[0]:
            comp, best = merged, current
        if gain <= config.tolerance * max(abs(best[0]), 1e-300):
            break
    if config.swap_rounds:
        comp, best = _refine(y, u, v, w, comp, best, lam, config.swap_rounds)
    comp = _first_seen_order(comp)
    values = _means(y, comp, int(comp.max()) + 1)
    return Partition(comp, values, best[0], best[1], best[2], iterations)


def compile_split() -> None:
    """Compile the split's kernels, its retry in pieces included, on a chain of eight nodes
    (``pcss.points.partition.compile_kernels``: a partition may not reach the retry)."""
    u = np.arange(7, dtype=np.int64)
    y = np.repeat([[0.0], [1.0]], 4, axis=0)
    _split(y, u, u + 1, np.ones(7), np.zeros(8, np.int64), 1.0, CutPursuitConfig(min_piece=2), 1,
           np.ones(1, np.int64))


# --- split -----------------------------------------------------------------------------------

def _split(y, u, v, w, comp, lam, config, iteration, tries):
    """Each open component (``_open``) cut in two by ``flow_steps`` rounds of (values, minimum
    cut): whole at its first try, in 2^t pieces at try t (``_units``); the connected pieces of
    each side are the new components. Returns them, the record (a labelling and the tries per
    label: a component that no cut changed keeps its id with one more try; it is saturated,
    not cut again until it changes, once its pieces would fall below ``min_piece``, as the
    reference saturates a component whose cut left it whole) and which components were tried."""
    n, n_comp = len(y), int(comp.max()) + 1
    sizes = np.bincount(comp, minlength=n_comp)
    open_ = _open(tries, sizes, config.min_piece)
    piece = -(-sizes // 2 ** np.minimum(tries, _MAX_TRIES))
    cut_up = open_ & (sizes > piece)
    if cut_up.any():
        first, head, _, _ = maxflow.csr_within(n, u, v, w, comp, cut_up, 1.0)
        unit, unit_comp = _units(first, head, comp, piece, cut_up)
    else:
        unit, unit_comp = comp, np.arange(n_comp)
    n_unit = unit_comp.size
    order, starts = _members(unit, n_unit)
    trying = open_[unit_comp]
    h0, h1, active = _two_means(y, order, starts, trying, config.kmeans_iterations, config.kmeans_restarts,
                                np.uint64(config.seed), np.uint64(iteration))
    attempted = np.bincount(unit_comp, weights=active, minlength=n_comp) > 0
    side = np.zeros(n, np.int8)
    if active.any():
        first, head, sister, capacity = maxflow.csr_within(n, u, v, w, unit, active, 0.5 * lam)
        for _ in range(config.flow_steps):
            groups_order, groups_start = _groups(order, starts, active, nb.get_num_threads())
            tr = _terminal(y, unit, h0, h1)
            maxflow.solve_groups(groups_order, groups_start, first, head, sister, capacity.copy(), tr, side)
            h0, h1 = _side_means(y, unit, side, h0, h1, n_unit)
            # a piece its cut left whole keeps its values: cutting it again changes nothing
            active &= ~_whole(unit, side, starts)
            if not active.any():
                break
    uncut = np.bincount(unit_comp, weights=~_whole(unit, side, starts), minlength=n_comp) == 0
    pieces = _union_find(n, u, v, unit, side)
    # the record: a component no cut changed under its own id, one try more; the others' pieces
    record = np.where(uncut[comp], comp, n_comp + pieces)
    carried = np.where(open_, tries + 1, tries)
    tries_out = np.concatenate([np.where(uncut, carried, 0), np.zeros(int(pieces.max()) + 1, np.int64)])
    return pieces, (record, tries_out), attempted


_MAX_TRIES = 62     # 2^tries stays an int64; no component holds min_piece x 2^62 nodes


def _open(tries, sizes, min_piece):
    """Components to cut: at their first try, or while their 2^tries pieces hold ``min_piece``."""
    return (tries == 0) | ((tries < _MAX_TRIES) & (sizes >= min_piece * 2.0 ** np.minimum(tries, _MAX_TRIES)))


@nb.njit(**_JIT)
def _units(first, head, comp, size, open_):
    """(unit per node, component per unit): every component ``k`` of ``open_`` larger than
    ``size[k]`` nodes cut into breadth-first pieces of at most about ``size[k]`` (balanced: m
    nodes into ceil(m / size) pieces), every other component one unit. The pieces' own 2-means
    values see a local contrast (a sloped patch of a large ground) that one pair of values for
    the whole component misses, and their minimum cuts run in parallel. The reference cuts
    components into pieces of (nodes / threads), which ties its result to the thread count;
    halving on each try keeps pcss's partition the same on any thread count."""
    n, n_comp = comp.size, comp.max() + 1
    count = np.zeros(n_comp, np.int64)
    for i in range(n):
        count[comp[i]] += 1
    big = np.zeros(n_comp, np.bool_)
    for k in range(n_comp):
        big[k] = open_[k] and count[k] > size[k]
    unit = np.full(n, -1, np.int64)
    unit_of_comp = np.full(n_comp, -1, np.int64)
    residual = count.copy()
    queue = np.empty(n, np.int64)
    owner = np.empty(n, np.int64)
    n_unit = 0
    for i in range(n):
        if unit[i] >= 0:
            continue
        k = comp[i]
        if not big[k]:
            if unit_of_comp[k] < 0:
                unit_of_comp[k] = n_unit
                owner[n_unit] = k
                n_unit += 1
            unit[i] = unit_of_comp[k]
            continue
        pieces = (residual[k] - 1) // size[k] + 1
        limit = (residual[k] - 1) // pieces + 1
        label = n_unit
        owner[n_unit] = k
        n_unit += 1
        unit[i] = label
        queue[0] = i
        front, back, taken = 0, 1, 1
        while front < back and taken < limit:
            x = queue[front]
            front += 1
            for a in range(first[x], first[x + 1]):
                z = head[a]
                if unit[z] < 0 and comp[z] == k:
                    unit[z] = label
                    queue[back] = z
                    back += 1
                    taken += 1
                    if taken == limit:
                        break
        residual[k] -= taken
    return unit, owner[:n_unit].copy()


def _whole(comp, side, starts):
    """Per component: whether all its nodes are on one side."""
    ones = np.bincount(comp, weights=side, minlength=starts.size - 1)
    return (ones == 0) | (ones == np.diff(starts))


@nb.njit(**_JIT)
def _settled(before, after, attempted, tolerance):
    """Per component of ``after``: the component of ``before`` whose split was attempted that it
    is, to within ``tolerance`` of its nodes and of theirs, or -1. Such a split came to nothing
    (what it cut off was merged back, or a few nodes moved): cutting it the same way again would
    repeat it, so it counts as a component the split left whole (the dominant part is read
    from the component's first node; where that node is in the minority, it is -1)."""
    n_after, n_before = after.max() + 1, before.max() + 1
    candidate = np.full(n_after, -1, np.int64)
    size_after = np.zeros(n_after, np.int64)
    size_before = np.zeros(n_before, np.int64)
    overlap = np.zeros(n_after, np.int64)
    for i in range(after.size):
        k = after[i]
        if candidate[k] < 0:
            candidate[k] = before[i]
        size_after[k] += 1
        size_before[before[i]] += 1
        if before[i] == candidate[k]:
            overlap[k] += 1
    out = np.full(n_after, -1, np.int64)
    for k in range(n_after):
        j = candidate[k]
        if (attempted[j] and overlap[k] >= (1.0 - tolerance) * size_after[k]
                and overlap[k] >= (1.0 - tolerance) * size_before[j]):
            out[k] = j
    return out


@nb.njit(**_JIT)
def _tries(comp, labelling, tries):
    """Per component of ``comp``: the ``tries`` of the component of ``labelling`` that it is,
    node for node; 0 for a component that is none of them."""
    n_comp = comp.max() + 1
    then = np.full(n_comp, -1, np.int64)
    size_now = np.zeros(n_comp, np.int64)
    size_then = np.zeros(tries.size, np.int64)
    same = np.ones(n_comp, np.bool_)
    for i in range(comp.size):
        k, j = comp[i], labelling[i]
        size_now[k] += 1
        size_then[j] += 1
        if then[k] < 0:
            then[k] = j
        elif then[k] != j:
            same[k] = False
    out = np.zeros(n_comp, np.int64)
    for k in range(n_comp):
        if same[k] and size_then[then[k]] == size_now[k]:
            out[k] = tries[then[k]]
    return out


@nb.njit(**_JIT)
def _members(comp, n_comp):
    """(nodes sorted by component, start of each component's run): a counting sort."""
    starts = np.zeros(n_comp + 1, np.int64)
    for i in range(comp.size):
        starts[comp[i] + 1] += 1
    for k in range(n_comp):
        starts[k + 1] += starts[k]
    fill = starts[:-1].copy()
    order = np.empty(comp.size, np.int64)
    for i in range(comp.size):
        order[fill[comp[i]]] = i
        fill[comp[i]] += 1
    return order, starts


@nb.njit(**_JIT)
def _splitmix(state):
    z = state + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@nb.njit(**_JIT)
def _uniform(state):
    """(a float in [0, 1), the next state)."""
    state = _splitmix(state)
    return (state >> np.uint64(11)) * (1.0 / 9007199254740992.0), state


@nb.njit(parallel=True, **_JIT)
def _two_means(y, order, starts, trying, iterations, restarts, seed, salt):
    """Per unit that is ``trying``: two values by 2-means (the best of ``restarts`` k-means++
    seedings), and whether it can split at all (two distinct feature vectors)."""
    n_comp, d = starts.size - 1, y.shape[1]
    h0 = np.zeros((n_comp, d))
    h1 = np.zeros((n_comp, d))
    splittable = np.zeros(n_comp, np.bool_)
    for k in nb.prange(n_comp):
        lo, hi = starts[k], starts[k + 1]
        size = hi - lo
        if size < 2 or not trying[k]:
            continue
        state = _splitmix(seed * np.uint64(0x100000001B3) ^ salt * np.uint64(0x9E3779B1) ^ np.uint64(k))
        dist = np.empty(size)
        c0, c1 = np.empty(d), np.empty(d)
        best = np.inf
        for _ in range(restarts):
            r, state = _uniform(state)
            first = order[lo + min(int(r * size), size - 1)]
            total = 0.0
            for t in range(size):
                s = 0.0
                for j in range(d):
                    diff = y[order[lo + t], j] - y[first, j]
                    s += diff * diff
                dist[t] = s
                total += s
            if total <= 0.0:
                break
            r, state = _uniform(state)
            target, acc, second = r * total, 0.0, order[hi - 1]
            for t in range(size):
                acc += dist[t]
                if acc > target:
                    second = order[lo + t]
                    break
            for j in range(d):
                c0[j], c1[j] = y[first, j], y[second, j]
            sse = 0.0
            for _it in range(iterations):
                s0, s1 = np.zeros(d), np.zeros(d)
                n0, n1, sse = 0, 0, 0.0
                for t in range(size):
                    i = order[lo + t]
                    e0, e1 = 0.0, 0.0
                    for j in range(d):
                        e0 += (y[i, j] - c0[j]) ** 2
                        e1 += (y[i, j] - c1[j]) ** 2
                    if e0 <= e1:
                        n0 += 1
                        sse += e0
                        for j in range(d):
                            s0[j] += y[i, j]
                    else:
                        n1 += 1
                        sse += e1
                        for j in range(d):
                            s1[j] += y[i, j]
                if n0 == 0 or n1 == 0:
                    break
                for j in range(d):
                    c0[j], c1[j] = s0[j] / n0, s1[j] / n1
            if sse < best:
                best = sse
                splittable[k] = True
                for j in range(d):
                    h0[k, j], h1[k, j] = c0[j], c1[j]
    return h0, h1, splittable


def _groups(order, starts, splittable, threads):
    """The nodes of the splittable components in groups of about equal size (largest first,
    each to the smallest group), one minimum-cut problem per group."""
    sizes = np.diff(starts)
    ids = np.flatnonzero(splittable)
    if ids.size == 0:
        return np.zeros(0, np.int64), np.zeros(1, np.int64)
    n_groups = int(min(ids.size, max(1, 4 * threads)))
    by_size = ids[np.argsort(-sizes[ids], kind="stable")]
    group_of, load = np.empty(ids.size, np.int64), np.zeros(n_groups, np.int64)
    for i, k in enumerate(by_size):
        g = int(np.argmin(load))
        group_of[i] = g
        load[g] += sizes[k]
    keyed = np.argsort(group_of, kind="stable")
    comps = by_size[keyed]
    nodes = np.concatenate([order[starts[k]:starts[k + 1]] for k in comps])
    bounds = np.concatenate([[0], np.cumsum(np.bincount(group_of, weights=sizes[by_size],
                                                        minlength=n_groups))]).astype(np.int64)
    return nodes, bounds


@nb.njit(parallel=True, **_JIT)
def _terminal(y, comp, h0, h1):
    """Signed terminal capacity per node: ½‖y − h1‖² − ½‖y − h0‖² (> 0: prefers h0, the source)."""
    n, d = y.shape
    tr = np.empty(n)
    for i in nb.prange(n):
        k = comp[i]
        s = 0.0
        for j in range(d):
            s += (y[i, j] - h1[k, j]) ** 2 - (y[i, j] - h0[k, j]) ** 2
        tr[i] = 0.5 * s
    return tr


def _side_means(y, comp, side, h0, h1, n_comp):
    """Each component's two values moved to its sides' means (a side left empty keeps its value)."""
    sums, counts = _sums(y, comp * 2 + side, 2 * n_comp)
    sums, counts = sums.reshape(n_comp, 2, -1), counts.reshape(n_comp, 2)
    new0, new1 = h0.copy(), h1.copy()
    has0, has1 = counts[:, 0] > 0, counts[:, 1] > 0
    new0[has0] = sums[has0, 0] / counts[has0, 0, None]
    new1[has1] = sums[has1, 1] / counts[has1, 1, None]
    return new0, new1


@nb.njit(**_JIT)
def _union_find(n, u, v, label_a, label_b):
    """Connected pieces (numbered by first node) of the graph of the edges whose ends agree in
    both labellings: union by smaller root, path halving."""
    parent = np.arange(n)
    for e in range(u.size):
        if label_a[u[e]] != label_a[v[e]] or label_b[u[e]] != label_b[v[e]]:
            continue
        a, b = u[e], v[e]
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        while parent[b] != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        if a != b:
            if a < b:
                parent[b] = a
            else:
                parent[a] = b
    for i in range(n):
        r = i
        while parent[r] != r:
            r = parent[r]
        parent[i] = r
    return _first_seen_order(parent)


@nb.njit(**_JIT)
def _sums(y, comp, n_comp):
    """(per-component sums of y, counts)."""
    sums = np.zeros((n_comp, y.shape[1]))
    counts = np.zeros(n_comp)
    for i in range(comp.size):
        counts[comp[i]] += 1.0
        for j in range(y.shape[1]):
            sums[comp[i], j] += y[i, j]
    return sums, counts


def _means(y, comp, n_comp):
    sums, counts = _sums(y, comp, n_comp)
    return sums / np.maximum(counts, 1)[:, None]


@nb.njit(**_JIT)
def _first_seen_order(comp):
    """Component ids renumbered 0, 1, ... in order of their first node (a canonical numbering)."""
    label = np.full(comp.max() + 1, -1, np.int64)
    out = np.empty(comp.size, np.int64)
    k = 0
    for i in range(comp.size):
        if label[comp[i]] < 0:
            label[comp[i]] = k
            k += 1
        out[i] = label[comp[i]]
    return out


# --- isolate: nodes that pay more for their fidelity than for all their edges ------------------

def _isolate(y, u, v, w, comp, lam):
    """Nodes whose removal from their component lowers the energy, each made a component of its
    own: gain ½ n/(n−1) ‖y_v − c‖² − ½ λ Σ w of its edges inside the component, taken where
    the gain is the largest among its neighbours' (so no two adjacent at once). Splits by two
    values miss them (an outlier is near neither value)."""
    n_comp = int(comp.max()) + 1
    sums, counts = _sums(y, comp, n_comp)
    chosen = _isolated(y, u, v, w, comp, sums / np.maximum(counts, 1)[:, None], counts, lam)
    if chosen.size == 0:
        return comp
    out = comp.copy()
    out[chosen] = n_comp + np.arange(chosen.size)   # no component empties: each keeps a node
    return out


@nb.njit(**_JIT)
def _isolated(y, u, v, w, comp, values, counts, lam):
    n = comp.size
    tied = np.zeros(n)
    for e in range(u.size):
        if comp[u[e]] == comp[v[e]]:
            tied[u[e]] += w[e]
            tied[v[e]] += w[e]
    gain = np.empty(n)
    for i in range(n):
        size = counts[comp[i]]
        spread = 0.0
        for j in range(y.shape[1]):
            spread += (y[i, j] - values[comp[i], j]) ** 2
        gain[i] = 0.5 * (size / (size - 1.0) if size > 1 else 0.0) * spread - 0.5 * lam * tied[i]
    best = gain > 0
    for e in range(u.size):       # a neighbour with a larger gain (ties: the lower index) wins
        a, b = u[e], v[e]
        if gain[a] > gain[b] or (gain[a] == gain[b] and a < b):
            best[b] = False
        else:
            best[a] = False
    return np.flatnonzero(best)


def _refine(y, u, v, w, comp, best, lam, rounds):
    """The boundaries moved to their best places once the partition has settled: rounds of
    swaps (each followed by merges that the moves made worthwhile), kept while they lower
    the energy. Run at the end only: a swap changes nearly every component, which would undo
    the saturation that keeps the split step cheap."""
    for _ in range(rounds):
        moved = _merge(y, u, v, w, _swap(y, u, v, w, comp, lam), lam)
        moved = _union_find(len(y), u, v, moved, moved)
        current = energy(y, u, v, w, moved, lam)
        if current[0] >= best[0]:
            break
        comp, best = moved, current
    return comp, best


# --- swap: the boundary between two adjacent components moved to its best place -------------

def _swap(y, u, v, w, comp, lam):
    """One round of swap moves: disjoint pairs of adjacent components (the longest boundaries
    first), the nodes of each pair choosing between the pair's two values by a minimum cut
    (what the choice changes: their fidelity and the contour inside the pair; contours to
    other components are paid either way). Never raises the energy."""
    n, n_comp = len(y), int(comp.max()) + 1
    a, b, wab = _boundaries(u, v, w, comp, n_comp)
    if a.size == 0:
        return comp
    order = np.argsort(-wab, kind="stable")
    chosen = _disjoint(a[order], b[order], n_comp)
    pa, pb = a[order[chosen]], b[order[chosen]]
    pair = np.full(n_comp, -1, np.int64)
    pair[pa] = np.arange(pa.size)
    pair[pb] = np.arange(pb.size)
    node_pair = pair[comp]
    values = _means(y, comp, n_comp)
    h0 = np.zeros((n_comp, y.shape[1]))
    h1 = np.zeros((n_comp, y.shape[1]))
    h0[pa], h1[pa] = values[pa], values[pb]   # indexed by the pair's first component
    h0[pb], h1[pb] = values[pa], values[pb]
    first, head, sister, capacity = maxflow.csr_within(n, u, v, w, node_pair, np.ones(pa.size, np.bool_),
                                                       0.5 * lam)
    members, starts = _members(np.where(node_pair >= 0, node_pair, pa.size), pa.size + 1)
    side = np.zeros(n, np.int8)
    groups_order, groups_start = _groups(members, starts[:-1], np.ones(pa.size, bool), nb.get_num_threads())
    tr = _terminal(y, comp, h0, h1)
    maxflow.solve_groups(groups_order, groups_start, first, head, sister, capacity, tr, side)
    moved = comp.copy()
    in_pair = node_pair >= 0
    moved[in_pair] = np.where(side[in_pair] == 0, pa[node_pair[in_pair]], pb[node_pair[in_pair]])
    return _union_find(n, u, v, moved, moved)


# --- merge -----------------------------------------------------------------------------------

def _merge(y, u, v, w, comp, lam):
    """Greedy merges of adjacent components while the energy falls (rounds of disjoint pairs,
    largest gain first)."""
    n_comp = int(comp.max()) + 1
    sums, counts = _sums(y, comp, n_comp)
    a, b, wab = _boundaries(u, v, w, comp, n_comp)
    root = np.arange(n_comp)
    while a.size:
        mean_a, mean_b = sums[a] / counts[a, None], sums[b] / counts[b, None]
        fid = counts[a] * counts[b] / (counts[a] + counts[b]) * ((mean_a - mean_b) ** 2).sum(axis=1)
        gain = 0.5 * lam * wab - 0.5 * fid
        if not (gain > 0).any():
            break
        pick = np.flatnonzero(gain > 0)
        pick = pick[np.argsort(-gain[pick], kind="stable")]
        chosen = _disjoint(a[pick], b[pick], n_comp)
        pa, pb = a[pick[chosen]], b[pick[chosen]]
        root[pb] = pa                     # b joins a (a < b): roots stay the smaller ids
        counts[pa] += counts[pb]
        sums[pa] += sums[pb]
        counts[pb], sums[pb] = 0, 0
        a, b = root[a], root[b]
        keep = a != b
        a, b = np.minimum(a[keep], b[keep]), np.maximum(a[keep], b[keep])
        a, b, wab = _reduce(a, b, wab[keep], n_comp)
        root = _flatten(root)
    root = _flatten(root)
    return _first_seen_order(root[comp])


def _boundaries(u, v, w, comp, n_comp):
    """The adjacent pairs of components (a < b) and the weight of the edges between them."""
    cu, cv = comp[u], comp[v]
    cut = cu != cv
    return _reduce(np.minimum(cu[cut], cv[cut]), np.maximum(cu[cut], cv[cut]), w[cut], n_comp)


def _reduce(a, b, w, n_comp):
    """Edges (a < b) with the weights of repeated pairs summed."""
    if a.size == 0:
        return a, b, w
    key, inverse = np.unique(a * n_comp + b, return_inverse=True)
    return key // n_comp, key % n_comp, np.bincount(inverse, weights=w, minlength=key.size)


@nb.njit(**_JIT)
def _disjoint(a, b, n_comp):
    """In the given order, the pairs whose two ends no earlier chosen pair has used."""
    used = np.zeros(n_comp, np.bool_)
    chosen = np.zeros(a.size, np.bool_)
    for i in range(a.size):
        if not used[a[i]] and not used[b[i]]:
            used[a[i]] = used[b[i]] = True
            chosen[i] = True
    return chosen


def _flatten(root):
    """Every id pointing at its final root (the merge forest's paths compressed)."""
    while True:
        nxt = root[root]
        if np.array_equal(nxt, root):
            return root
        root = nxt
