"""Minimum s-t cuts with real capacities: the Boykov-Kolmogorov augmenting-path algorithm in numba.

Written here because no library on the registry fits: scipy's ``maximum_flow`` takes integer
capacities only, PyMaxflow is GPL, and the cut-pursuit packages bundle their own (GPL) copy.
Boykov and Kolmogorov, "An experimental comparison of min-cut/max-flow algorithms for energy
minimization in vision", PAMI 26(9), 2004: two search trees, grown from the source and the sink
and reused between augmentations; orphans re-adopted with the distance / time-stamp heuristic.

The graph is in CSR by tail (``first``, ``head``) with each arc's reverse (``sister``) and
residual capacities ``rcap``; terminal capacities are folded into one signed value per node
(``tr`` > 0: residual from the source, < 0: to the sink), which is exact for a cut since only
the difference of a node's two terminal costs decides its side.

Several independent sub-graphs (components of a partition, with no capacity between them) are
solved in parallel by ``solve_groups``: each group's nodes touch only their own arcs, so the
shared arrays are written at disjoint places.
"""

from __future__ import annotations

import numba as nb
import numpy as np

FREE, SOURCE, SINK = 0, 1, 2
NONE, TERMINAL, ORPHAN = -1, -2, -3
_INF = np.iinfo(np.int32).max

_JIT = dict(cache=True, nogil=True)


@nb.njit(**_JIT)
def csr_within(n, tail, head_in, weight, label, allowed, scale):
    """(first, head, sister, capacity): the arcs of the undirected edges ``tail[e] - head_in[e]``
    in both directions, sorted by tail (a counting sort), ``sister[a]`` the reverse of arc ``a``;
    only the edges whose two ends share a label
    ``l >= 0`` with ``allowed[l]``, each arc's capacity ``scale`` x its edge's weight: the
    sub-graphs of several components at once, without copying the edge list."""
    m = tail.size
    first = np.zeros(n + 1, np.int64)
    for e in range(m):
        a, b = tail[e], head_in[e]
        if label[a] == label[b] and label[a] >= 0 and allowed[label[a]]:
            first[a + 1] += 1
            first[b + 1] += 1
    for v in range(n):
        first[v + 1] += first[v]
    fill = first[:-1].copy()
    total = first[n]
    head = np.empty(total, np.int32)
    sister = np.empty(total, np.int32)
    capacity = np.empty(total)
    for e in range(m):
        a, b = tail[e], head_in[e]
        if label[a] == label[b] and label[a] >= 0 and allowed[label[a]]:
            i, j = fill[a], fill[b]
            fill[a] += 1
            fill[b] += 1
            head[i], head[j] = b, a
            sister[i], sister[j] = j, i
            capacity[i] = capacity[j] = scale * weight[e]
    return first, head, sister, capacity


@nb.njit(**_JIT)
def _push_direct(nodes, first, head, sister, rcap, tr):
    """The paths source -> u -> v -> sink saturated in one pass before the search: in a cut
    problem most flow takes such a path (neighbours that prefer opposite values), and pushing
    it here spares the trees most of their growth and adoptions. Returns the flow pushed."""
    flow = 0.0
    for k in range(nodes.size):
        i = nodes[k]
        if tr[i] <= 0.0:
            continue
        for a in range(first[i], first[i + 1]):
            j = head[a]
            if tr[j] < 0.0 and rcap[a] > 0.0:
                b = min(tr[i], -tr[j], rcap[a])
                rcap[a] -= b
                rcap[sister[a]] += b
                tr[i] -= b
                tr[j] += b
                flow += b
                if tr[i] <= 0.0:
                    tr[i] = 0.0
                    break
    return flow


@nb.njit(**_JIT)
def max_flow(nodes, first, head, sister, rcap, tr, tree, parent, ts, dist, queued):
    """Maximum flow over the sub-graph of ``nodes`` (no arc with capacity may leave it);
    ``rcap`` and ``tr`` are left residual. Afterwards ``tree[v] == SOURCE`` (with a parent)
    marks the source side of a minimum cut. Returns the flow."""
    n = nodes.size
    flow = _push_direct(nodes, first, head, sister, rcap, tr)
    queue = np.empty(max(n, 1), np.int64)
    qhead, qsize = 0, 0
    orphans = np.empty(max(n, 1), np.int64)
    norph = 0
    for k in range(n):
        v = nodes[k]
        ts[v], dist[v], queued[v] = 0, 1, False
        if tr[v] > 0.0 or tr[v] < 0.0:
            tree[v] = SOURCE if tr[v] > 0.0 else SINK
            parent[v] = TERMINAL
            queue[(qhead + qsize) % n] = v
            qsize += 1
            queued[v] = True
        else:
            tree[v], parent[v] = FREE, NONE
    time, current = 0, -1
    while True:
        # --- growth: from active nodes until a source-tree node meets a sink-tree node
        mid, s_node, t_node = -1, -1, -1
        i = current if current >= 0 and parent[current] != NONE else -1
        current = -1
        while mid < 0:
            if i < 0:
                while qsize > 0:
                    v = queue[qhead]
                    qhead = (qhead + 1) % n
                    qsize -= 1
                    queued[v] = False
                    if parent[v] != NONE:
                        i = v
                        break
                if i < 0:
                    break
            if tree[i] == SOURCE:
                for a in range(first[i], first[i + 1]):
                    if rcap[a] > 0.0:
                        j = head[a]
                        if tree[j] == FREE:
                            tree[j], parent[j], ts[j], dist[j] = SOURCE, sister[a], ts[i], dist[i] + 1
                            if not queued[j]:
                                queue[(qhead + qsize) % n] = j
                                qsize += 1
                                queued[j] = True
                        elif tree[j] == SINK:
                            mid, s_node, t_node = a, i, j
                            break
                        elif ts[j] <= ts[i] and dist[j] > dist[i]:
                            parent[j], ts[j], dist[j] = sister[a], ts[i], dist[i] + 1
            else:
                for a in range(first[i], first[i + 1]):
                    sa = sister[a]
                    if rcap[sa] > 0.0:
                        j = head[a]
                        if tree[j] == FREE:
                            tree[j], parent[j], ts[j], dist[j] = SINK, sa, ts[i], dist[i] + 1
                            if not queued[j]:
                                queue[(qhead + qsize) % n] = j
                                qsize += 1
                                queued[j] = True
                        elif tree[j] == SOURCE:
                            mid, s_node, t_node = sa, j, i
                            break
                        elif ts[j] <= ts[i] and dist[j] > dist[i]:
                            parent[j], ts[j], dist[j] = sa, ts[i], dist[i] + 1
            if mid < 0:
                i = -1
        if mid < 0:
            break
        current = i
        time += 1
        # --- augmentation along source ... s_node -> t_node ... sink
        b = rcap[mid]
        v = s_node
        while parent[v] != TERMINAL:
            a = parent[v]
            b = min(b, rcap[sister[a]])
            v = head[a]
        b = min(b, tr[v])
        v = t_node
        while parent[v] != TERMINAL:
            a = parent[v]
            b = min(b, rcap[a])
            v = head[a]
        b = min(b, -tr[v])
        rcap[mid] -= b
        rcap[sister[mid]] += b
        v = s_node
        while parent[v] != TERMINAL:
            a = parent[v]
            rcap[a] += b
            rcap[sister[a]] -= b
            nxt = head[a]
            if rcap[sister[a]] <= 0.0:
                parent[v] = ORPHAN
                orphans[norph] = v
                norph += 1
            v = nxt
        tr[v] -= b
        if tr[v] <= 0.0:
            tr[v] = 0.0
            parent[v] = ORPHAN
            orphans[norph] = v
            norph += 1
        v = t_node
        while parent[v] != TERMINAL:
            a = parent[v]
            rcap[sister[a]] += b
            rcap[a] -= b
            nxt = head[a]
            if rcap[a] <= 0.0:
                parent[v] = ORPHAN
                orphans[norph] = v
                norph += 1
            v = nxt
        tr[v] += b
        if tr[v] >= 0.0:
            tr[v] = 0.0
            parent[v] = ORPHAN
            orphans[norph] = v
            norph += 1
        flow += b
        # --- adoption: a new parent in the same tree rooted at its terminal, or free the orphan
        while norph > 0:
            norph -= 1
            i = orphans[norph]
            source_tree = tree[i] == SOURCE
            best, best_d = NONE, _INF
            for a in range(first[i], first[i + 1]):
                j = head[a]
                if tree[j] != tree[i] or parent[j] == NONE:
                    continue
                if (rcap[sister[a]] if source_tree else rcap[a]) <= 0.0:
                    continue
                d, k = 0, j
                while True:
                    if ts[k] == time:
                        d += dist[k]
                        break
                    pa = parent[k]
                    d += 1
                    if pa == TERMINAL:
                        ts[k], dist[k] = time, 1
                        break
                    if pa == ORPHAN:
                        d = _INF
                        break
                    k = head[pa]
                if d == _INF:
                    continue
                if d < best_d:
                    best, best_d = a, d
                k = j
                while ts[k] != time:
                    ts[k], dist[k] = time, d
                    d -= 1
                    k = head[parent[k]]
            if best != NONE:
                parent[i], ts[i], dist[i] = best, time, best_d + 1
                continue
            for a in range(first[i], first[i + 1]):
                j = head[a]
                pj = parent[j]
                if tree[j] != tree[i] or pj == NONE:
                    continue
                if (rcap[sister[a]] if source_tree else rcap[a]) > 0.0 and not queued[j]:
                    queue[(qhead + qsize) % n] = j
                    qsize += 1
                    queued[j] = True
                if pj != TERMINAL and pj != ORPHAN and head[pj] == i:
                    parent[j] = ORPHAN
                    orphans[norph] = j
                    norph += 1
            tree[i], parent[i] = FREE, NONE
    return flow


@nb.njit(parallel=True, **_JIT)
def solve_groups(order, starts, first, head, sister, rcap, tr, side):
    """Minimum cuts of independent sub-graphs in parallel: group ``g`` holds the nodes
    ``order[starts[g]:starts[g + 1]]``. ``side[v]`` is set to 0 (source side) or 1; ``rcap``
    and ``tr`` are consumed. Returns the total flow."""
    n = tr.size
    tree = np.empty(n, np.int8)
    parent = np.empty(n, np.int32)
    ts = np.empty(n, np.int32)
    dist = np.empty(n, np.int32)
    queued = np.empty(n, np.bool_)
    flows = np.zeros(starts.size - 1)
    for g in nb.prange(starts.size - 1):
        nodes = order[starts[g]:starts[g + 1]]
        flows[g] = max_flow(nodes, first, head, sister, rcap, tr, tree, parent, ts, dist, queued)
        for k in range(nodes.size):
            v = nodes[k]
            side[v] = 0 if tree[v] == SOURCE and parent[v] != NONE else 1
    return flows.sum()
