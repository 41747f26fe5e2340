"""Compiled (numba) kernels of the keyframe greedy: Algorithm 1 of Havlena et al., step by step.

The kernels take the CSR structure of the pre-processed graph (``indptr (n + 1,)``,
``indices (2m,)``, both int64, each row sorted) and plain int64 / bool arrays, and return index
arrays; :mod:`app.core.keyframes` wraps them. ``cache=True`` keeps the machine code in
``__pycache__``, so the JIT compile (a few seconds, see docs/benchmarks.md) is paid once per
install, not per call.

Max-heaps hold int64 keys that encode an entry's rank and its vertex in one number, so the
tie-breaking is the integer order itself: larger key = picked first.
"""

from __future__ import annotations

import numba
import numpy as np

_PICKED = -(1 << 62)  # the key of a picked vertex: below any count of later decrements
# Up to this many vertices every pick is a scan for the largest key: a pass over n int64 keys
# (vectorized) costs less than the lazy heap's mispredicted sifts (`bench/keyframes.py
# --scan-vs-heap`, docs/benchmarks.md: 1.9-3.2x faster at 1k-6k vertices, even at 12k-15k,
# 1.5-3.4x slower at 61k-75k).
SCAN_MAX_VERTICES = 1 << 14


@numba.njit(cache=True)
def _sift_down(heap: np.ndarray, size: int, position: int) -> None:
    key = heap[position]
    while True:
        child = 2 * position + 1
        if child >= size:
            break
        if child + 1 < size and heap[child + 1] > heap[child]:
            child += 1
        if heap[child] <= key:
            break
        heap[position] = heap[child]
        position = child
    heap[position] = key


@numba.njit(cache=True)
def _sift_up(heap: np.ndarray, position: int) -> None:
    key = heap[position]
    while position > 0:
        parent = (position - 1) // 2
        if heap[parent] >= key:
            break
        heap[position] = heap[parent]
        position = parent
    heap[position] = key


@numba.njit(cache=True)
def _pop(heap: np.ndarray, size: int) -> int:
    """Remove the top; returns the new size."""
    size -= 1
    if size > 0:
        heap[0] = heap[size]
        _sift_down(heap, size, 0)
    return size


@numba.njit(cache=True)
def _push(heap: np.ndarray, size: int, key: int) -> tuple[np.ndarray, int]:
    """Insert ``key``, growing the array when full; returns ``(heap, new size)``."""
    if size == heap.size:
        grown = np.empty(2 * heap.size + 16, dtype=np.int64)
        grown[:size] = heap[:size]
        heap = grown
    heap[size] = key
    _sift_up(heap, size)
    return heap, size + 1


@numba.njit(cache=True)
def _rank_bits(n: int) -> int:
    """Bits that hold a vertex rank ``n - 1 - v``: keys are ``gain << bits | (n - 1 - v)``."""
    bits = 1
    while (1 << bits) < n:
        bits += 1
    return bits


@numba.njit(cache=True)
def _heapify_keys(heap: np.ndarray, key: np.ndarray, unit: int) -> int:
    """Fill ``heap`` with the keys of positive gain (``>= unit``); returns its size."""
    size = 0
    for v in range(key.size):
        if key[v] >= unit:
            heap[size] = key[v]
            size += 1
    for position in range(size // 2 - 1, -1, -1):
        _sift_down(heap, size, position)
    return size


@numba.njit(cache=True)
def _cover_order_into(
    indptr: np.ndarray,
    indices: np.ndarray,
    cover_number: int,
    scan_max_vertices: int,
    work: np.ndarray,
    order: np.ndarray,
) -> int:
    """:func:`greedy_cover_order` into ``order`` with ``work (3n,)`` as scratch; returns the
    number of picks."""
    n = indptr.size - 1
    bits = _rank_bits(n)
    unit = 1 << bits
    rank = unit - 1
    need, key, heap = work[:n], work[n : 2 * n], work[2 * n : 3 * n]
    for v in range(n):
        need[v] = cover_number
        key[v] = ((cover_number * (indptr[v + 1] - indptr[v])) << bits) | (n - 1 - v)
    always_scan = n <= scan_max_vertices
    scanning = always_scan
    size = 0 if scanning else _heapify_keys(heap, key, unit)
    remaining = cover_number * n
    picks = 0
    while remaining > 0:
        if scanning:
            best = key[0]
            for w in range(1, n):
                if key[w] > best:
                    best = key[w]
        else:
            if size == 0:
                break
            best = heap[0]
            v = n - 1 - (best & rank)
            if key[v] != best:
                if key[v] >= unit:
                    heap[0] = key[v]
                    _sift_down(heap, size, 0)
                else:
                    size = _pop(heap, size)  # a zero gain never rises again
                continue
            size = _pop(heap, size)
        if best < unit:
            break  # no vertex covers anything (not after the pre-processing)
        v = n - 1 - (best & rank)
        key[v] = _PICKED  # stays negative: a picked vertex is never a candidate again
        order[picks] = v
        picks += 1
        lowered = 0
        for p in range(indptr[v], indptr[v + 1]):
            u = indices[p]
            if need[u] > 0:
                need[u] -= 1
                remaining -= 1
                lowered += indptr[u + 1] - indptr[u]
                for q in range(indptr[u], indptr[u + 1]):
                    key[indices[q]] -= unit
        if always_scan:
            continue
        if lowered > n:
            scanning = True
        elif scanning:
            scanning = False
            size = _heapify_keys(heap, key, unit)
    return picks


@numba.njit(cache=True)
def greedy_cover_order(
    indptr: np.ndarray, indices: np.ndarray, cover_number: int, scan_max_vertices: int
) -> np.ndarray:
    """Algorithm 1, step II (fractional coverage): the picked vertices in pick order, ``(s,)``.

    ``need[u]`` is how many more selected neighbours ``u`` needs; the gain of ``v`` is
    ``sum(need[N(v)])``. The vertex of largest gain is picked, ties to the smallest index; it
    lowers ``need`` on ``N(v)`` only (the diagonal of ``A`` is zero). Gains are kept exact, in
    the keys ``gain << bits | (n - 1 - v)`` (so the tie-breaking is the integer order: each
    unit of ``need`` lost lowers the keys of that vertex's neighbours, ``k * 2m`` steps in
    all). The next pick is the largest key: on graphs of up to ``scan_max_vertices`` vertices
    (callers pass ``SCAN_MAX_VERTICES``; the tests also 0, to run the heap on small graphs) a
    scan over all keys; above, the top of a lazy max-heap (gains only fall, so a stored key is
    an upper bound; a stale top is re-keyed in ``O(log n)`` and taken once current), with a
    scan instead while one pick lowers more keys than there are vertices (then nearly every
    heap entry would be stale) and the heap rebuilt once picks get sparse again. Every vertex
    must have ``>= cover_number`` neighbours (the pre-processing of Sec. 2.3).
    """
    n = indptr.size - 1
    work = np.empty(3 * n, dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    picks = _cover_order_into(indptr, indices, cover_number, scan_max_vertices, work, order)
    return order[:picks]


@numba.njit(cache=True)
def _prune_into(
    indptr: np.ndarray,
    indices: np.ndarray,
    scan: np.ndarray,
    cover_number: int,
    covered: np.ndarray,
    selected: np.ndarray,
) -> None:
    """:func:`prune_redundant` into ``selected`` (all False on entry), ``covered (n,)`` scratch."""
    covered[:] = 0
    for v in scan:
        selected[v] = True
        for p in range(indptr[v], indptr[v + 1]):
            covered[indices[p]] += 1
    for v in scan:
        redundant = True
        for p in range(indptr[v], indptr[v + 1]):
            if covered[indices[p]] <= cover_number:
                redundant = False
                break
        if redundant:
            selected[v] = False
            for p in range(indptr[v], indptr[v + 1]):
                covered[indices[p]] -= 1


@numba.njit(cache=True)
def prune_redundant(
    indptr: np.ndarray, indices: np.ndarray, scan: np.ndarray, cover_number: int
) -> np.ndarray:
    """Drop selected vertices whose every neighbour keeps ``>= k`` selected neighbours.

    ``scan`` lists the selected vertices in the order they are tried; each is dropped when all
    its neighbours have more than ``cover_number`` selected neighbours at that moment. Counts
    only fall, so a vertex kept once stays necessary: the result is a minimal dominating set
    (no vertex can be dropped) contained in the input. Returns a bool mask ``(n,)``.
    """
    n = indptr.size - 1
    selected = np.zeros(n, dtype=np.bool_)
    _prune_into(indptr, indices, scan, cover_number, np.empty(n, dtype=np.int64), selected)
    return selected


@numba.njit(cache=True)
def greedy_dominating_mask(
    indptr: np.ndarray, indices: np.ndarray, cover_number: int, prune: bool
) -> np.ndarray:
    """:func:`greedy_cover_order` as a mask ``(n,)``, then (``prune``) :func:`prune_redundant`
    over the picks in reverse pick order. One compiled call and one scratch allocation: on
    74-vertex graphs the whole run takes a few microseconds, as much as a call and three
    allocations."""
    n = indptr.size - 1
    work = np.empty(4 * n, dtype=np.int64)
    order = work[3 * n :]
    picks = _cover_order_into(
        indptr, indices, cover_number, SCAN_MAX_VERTICES, work[: 3 * n], order
    )
    selected = np.zeros(n, dtype=np.bool_)
    if not prune:
        for i in range(picks):
            selected[order[i]] = True
        return selected
    for i in range(picks // 2):  # reverse pick order: the last, lowest-gain pick is tried first
        order[i], order[picks - 1 - i] = order[picks - 1 - i], order[i]
    _prune_into(indptr, indices, order[:picks], cover_number, work[:n], selected)
    return selected


@numba.njit(cache=True)
def _find(parent: np.ndarray, x: int) -> int:
    while parent[x] != x:
        parent[x] = parent[parent[x]]  # path halving
        x = parent[x]
    return x


@numba.njit(cache=True)
def _join(parent: np.ndarray, size: np.ndarray, a: int, b: int) -> None:
    a = _find(parent, a)
    b = _find(parent, b)
    if a == b:
        return
    if size[a] < size[b]:
        a, b = b, a
    parent[b] = a
    size[a] += size[b]


@numba.njit(cache=True)
def _one_gain(
    indptr: np.ndarray,
    indices: np.ndarray,
    in_set: np.ndarray,
    parent: np.ndarray,
    mark: np.ndarray,
    stamp: int,
) -> int:
    """``|L(v)|`` with the labels stamped ``stamp`` in ``mark`` (``v`` given by its row)."""
    count = 0
    for p in range(indptr[0], indptr[1]):
        w = indices[p]
        if in_set[w]:
            root = _find(parent, w)
            if mark[root] != stamp:
                mark[root] = stamp
                count += 1
    return count


@numba.njit(cache=True)
def _bridge_gains(
    indptr: np.ndarray,
    indices: np.ndarray,
    in_set: np.ndarray,
    parent: np.ndarray,
    mark: np.ndarray,
    stamp: int,
    v: int,
) -> tuple[int, int, int, int]:
    """``(|L(v)|, best |L(v) | L(x)| over outside x in N(v), that x or -1, next stamp)``."""
    own_stamp = stamp
    stamp += 1
    own = _one_gain(indptr[v : v + 2], indices, in_set, parent, mark, own_stamp)
    best_gain = 0
    best = -1
    for p in range(indptr[v], indptr[v + 1]):
        x = indices[p]
        if in_set[x]:
            continue
        extra = 0
        for q in range(indptr[x], indptr[x + 1]):
            y = indices[q]
            if in_set[y]:
                root = _find(parent, y)
                if mark[root] != own_stamp and mark[root] != stamp:
                    mark[root] = stamp
                    extra += 1
        stamp += 1
        gain = own + extra
        if gain > best_gain or (gain == best_gain and x < best):
            best_gain = gain
            best = x
    return own, best_gain, best, stamp


@numba.njit(cache=True)
def greedy_connect_order(indptr: np.ndarray, indices: np.ndarray, in_set: np.ndarray) -> np.ndarray:
    """Algorithm 1, step III: connect a dominating set by bridges; the added vertices in order.

    A 1-vertex bridge is an outside vertex ``v``, a 2-vertex bridge an outside edge ``(v, x)``;
    the gain is the number of set components the bridge touches, ``|L(v)|`` resp.
    ``|L(v) | L(x)|``. The largest gain is added first; ties to 1-vertex bridges, then to the
    smallest ``v``, then the smallest ``x``. Components are a union-find over the set.

    One lazy max-heap entry per (kind, vertex) with key ``gain * 2n + (kind == 1-vertex) * n +
    (n - 1 - v)``; the stored gain must stay an upper bound. Merges only lower gains. Adding a
    bridge ``B`` (merged into component ``R``) can raise ``L(w)`` only for ``w in N(B)``: those
    are recomputed at once. ``|L(v) | L(x)|`` can also rise for ``v`` two hops away, through an
    ``x in N(B)`` that newly touches ``R``, and by at most one (``R`` is the only new label):
    such ``v`` get their stored 2-vertex gain raised by one. An entry is taken once it was
    recomputed after the last addition. Stops when no bridge touches two components: for a
    dominating set, each graph component then holds one (its components are <= 3 edges apart).
    """
    n = indptr.size - 1
    member = in_set.copy()
    parent = np.arange(n)
    size = np.ones(n, dtype=np.int64)
    for v in range(n):
        if member[v]:
            for p in range(indptr[v], indptr[v + 1]):
                if member[indices[p]]:
                    _join(parent, size, v, indices[p])
    mark = np.zeros(n, dtype=np.int64)
    stamp = 1
    bound = np.zeros((2, n), dtype=np.int64)  # stored gains: kind 0 = 1-vertex, 1 = 2-vertex
    fresh = np.full((2, n), -1, dtype=np.int64)  # the epoch at which a gain was recomputed
    partner = np.full(n, -1, dtype=np.int64)
    width = 2 * n
    heap = np.empty(2 * n + 16, dtype=np.int64)
    heap_size = 0
    for v in range(n):
        if member[v]:
            continue
        one, two, best, stamp = _bridge_gains(indptr, indices, member, parent, mark, stamp, v)
        bound[0, v], bound[1, v], partner[v] = one, two, best
        fresh[0, v] = fresh[1, v] = 0
        if one >= 2:
            heap[heap_size] = one * width + n + (n - 1 - v)
            heap_size += 1
        if two >= 2:
            heap[heap_size] = two * width + (n - 1 - v)
            heap_size += 1
    for position in range(heap_size // 2 - 1, -1, -1):
        _sift_down(heap, heap_size, position)

    added = np.empty(n, dtype=np.int64)
    n_added = 0
    epoch = 0
    bridge = np.empty(2, dtype=np.int64)
    touched_mark = np.zeros(n, dtype=np.int64)  # epoch + 1 on the vertices refreshed already
    while heap_size > 0:
        key = heap[0]
        gain = key // width
        if gain < 2:
            break
        rest = key % width
        kind = 0 if rest >= n else 1
        v = n - 1 - rest % n
        if member[v] or gain != bound[kind, v]:
            heap_size = _pop(heap, heap_size)
            continue
        if fresh[kind, v] != epoch:
            one, two, best, stamp = _bridge_gains(indptr, indices, member, parent, mark, stamp, v)
            fresh[0, v] = fresh[1, v] = epoch
            partner[v] = best
            heap_size = _pop(heap, heap_size)
            for k_, g_ in ((0, one), (1, two)):
                if g_ != bound[k_, v] or k_ == kind:
                    bound[k_, v] = g_
                    if g_ >= 2:
                        heap, heap_size = _push(
                            heap, heap_size, g_ * width + (n if k_ == 0 else 0) + (n - 1 - v)
                        )
            continue
        heap_size = _pop(heap, heap_size)
        count = 1 if kind == 0 else 2
        bridge[0] = v
        bridge[1] = partner[v]
        for i in range(count):
            member[bridge[i]] = True
        for i in range(count):
            b = bridge[i]
            for p in range(indptr[b], indptr[b + 1]):
                if member[indices[p]]:
                    _join(parent, size, b, indices[p])
            added[n_added] = b
            n_added += 1
        epoch += 1
        root = _find(parent, bridge[0])
        # Recompute the outside neighbours of the bridge; raise the 2-vertex bound two hops out.
        for i in range(count):
            b = bridge[i]
            for p in range(indptr[b], indptr[b + 1]):
                w = indices[p]
                if member[w] or touched_mark[w] == epoch + 1:
                    continue
                touched_mark[w] = epoch + 1
                one, two, best, stamp = _bridge_gains(
                    indptr, indices, member, parent, mark, stamp, w
                )
                fresh[0, w] = fresh[1, w] = epoch
                partner[w] = best
                for k_, g_ in ((0, one), (1, two)):
                    bound[k_, w] = g_
                    if g_ >= 2:
                        heap, heap_size = _push(
                            heap, heap_size, g_ * width + (n if k_ == 0 else 0) + (n - 1 - w)
                        )
        for i in range(count):
            b = bridge[i]
            for p in range(indptr[b], indptr[b + 1]):
                x = indices[p]
                if member[x]:
                    continue
                newly = True  # does x touch R only through the bridge?
                for q in range(indptr[x], indptr[x + 1]):
                    y = indices[q]
                    through_bridge = y == bridge[0] or (count == 2 and y == bridge[1])
                    if member[y] and not through_bridge and _find(parent, y) == root:
                        newly = False
                        break
                if not newly:
                    continue
                for q in range(indptr[x], indptr[x + 1]):
                    u = indices[q]
                    if member[u] or touched_mark[u] == epoch + 1:
                        continue
                    touched_mark[u] = epoch + 1  # once per addition is enough: R is one label
                    bound[1, u] += 1
                    if bound[1, u] >= 2:
                        heap, heap_size = _push(heap, heap_size, bound[1, u] * width + (n - 1 - u))
    return added[:n_added]


# --- local search on dominating sets (weighted swaps with configuration checking) ----------
#
# The state of one search lives in arrays so that the Python driver can run it in slices of
# steps between looks at the clock (compiled code cannot read it): ``state`` holds, per vertex,
# ``selected``, ``count`` (selected neighbours), ``weight`` (of its demand row), ``loss`` and
# ``gain`` (see :func:`local_search_steps`), ``changed_at`` (step of the last flip) and, per
# row, ``touched_at`` (the flip time of its last neighbour to change: configuration checking);
# ``members``/``position`` list the selected vertices and ``short``/``short_position`` the rows
# still short of ``k`` selected neighbours. Flip times count two per step, the drop first
# (``2 step``), then the add (``2 step + 1``); ``touched_at`` starts at 1, so a vertex never
# dropped (``changed_at`` 0) may always be added.

_SEARCH_SELECTED = 0
_SEARCH_FIXED = 1


@numba.njit(cache=True)
def _list_add(items: np.ndarray, position: np.ndarray, size: int, v: int) -> int:
    items[size] = v
    position[v] = size
    return size + 1


@numba.njit(cache=True)
def _list_remove(items: np.ndarray, position: np.ndarray, size: int, v: int) -> int:
    at = position[v]
    last = items[size - 1]
    items[at] = last
    position[last] = at
    position[v] = -1
    return size - 1


@numba.njit(cache=True)
def search_scores(
    indptr: np.ndarray,
    indices: np.ndarray,
    cover_number: int,
    count: np.ndarray,
    weight: np.ndarray,
    loss: np.ndarray,
    gain: np.ndarray,
) -> None:
    """``loss[v] = sum w[r]`` over rows ``r in N(v)`` with ``count[r] <= k`` (the demand that
    dropping ``v`` leaves short) and ``gain[v] = sum w[r]`` over ``r in N(v)`` with
    ``count[r] < k`` (the short demand that adding ``v`` meets), from scratch."""
    n = indptr.size - 1
    for v in range(n):
        loss[v] = 0
        gain[v] = 0
    for r in range(n):
        if count[r] > cover_number:
            continue
        for p in range(indptr[r], indptr[r + 1]):
            z = indices[p]
            loss[z] += weight[r]
            if count[r] < cover_number:
                gain[z] += weight[r]


@numba.njit(cache=True)
def _flip(
    indptr: np.ndarray,
    indices: np.ndarray,
    cover_number: int,
    v: int,
    add: bool,
    flip_time: int,
    flags: np.ndarray,
    count: np.ndarray,
    weight: np.ndarray,
    loss: np.ndarray,
    gain: np.ndarray,
    touched_at: np.ndarray,
    short: np.ndarray,
    short_position: np.ndarray,
    num_short: int,
) -> int:
    """Select (``add``) or drop ``v``, keeping counts, scores and the short-row list; returns
    the new number of short rows. Every row of ``v`` is stamped ``flip_time``, which lets every
    vertex two hops from ``v`` be added again (CC2, :func:`_may_add`)."""
    delta = 1 if add else -1
    for p in range(indptr[v], indptr[v + 1]):
        r = indices[p]
        touched_at[r] = flip_time
        before = count[r]
        after = before + delta
        count[r] = after
        w = weight[r]
        loss_change = (w if after <= cover_number else 0) - (w if before <= cover_number else 0)
        gain_change = (w if after < cover_number else 0) - (w if before < cover_number else 0)
        # Only a row whose count crosses k or k - 1 changes a score: the two-hop loop is the
        # cost of a flip, and a third of the rows skip it (city seed 3, k = 2, in a window).
        if loss_change != 0 or gain_change != 0:
            for q in range(indptr[r], indptr[r + 1]):
                z = indices[q]
                loss[z] += loss_change
                gain[z] += gain_change
        if before < cover_number <= after:
            num_short = _list_remove(short, short_position, num_short, r)
        elif after < cover_number <= before:
            num_short = _list_add(short, short_position, num_short, r)
    flags[v, _SEARCH_SELECTED] = 1 if add else 0
    return num_short


@numba.njit(cache=True)
def _may_add(
    indptr: np.ndarray, indices: np.ndarray, z: int, changed_at: np.ndarray, touched_at: np.ndarray
) -> bool:
    """Configuration checking (CC2): an unselected ``z`` may be added unless no vertex two hops
    from it changed since it was dropped (at flip time ``2 changed_at[z]``), i.e. unless none
    of its rows was touched after that."""
    dropped_at = 2 * changed_at[z]
    for p in range(indptr[z], indptr[z + 1]):  # noqa: SIM110 -- compiled: no generators
        if touched_at[indices[p]] > dropped_at:
            return True
    return False


@numba.njit(cache=True, nogil=True)
def local_search_steps(
    indptr: np.ndarray,
    indices: np.ndarray,
    cover_number: int,
    steps: int,
    flags: np.ndarray,
    counters: np.ndarray,
    count: np.ndarray,
    weight: np.ndarray,
    loss: np.ndarray,
    gain: np.ndarray,
    changed_at: np.ndarray,
    touched_at: np.ndarray,
    members: np.ndarray,
    member_position: np.ndarray,
    short: np.ndarray,
    short_position: np.ndarray,
    best: np.ndarray,
) -> None:
    """Run ``steps`` steps of the swap search; ``best`` keeps the smallest feasible set seen.

    ``counters = [step, members, short rows, best size, weight total]``, where members and
    sizes count the selected vertices that are not fixed (``members`` lists only those). While
    the set covers every row ``k`` times it is recorded and the member of least ``loss``
    dropped (a redundant member has loss 0), so the search then works one below the best size
    found. Otherwise
    one swap: drop the member of least loss (not the one just added), then add, for a random
    short row, the neighbour of largest gain among those allowed by configuration checking
    (a dropped vertex waits until a vertex two hops away changes); the weights of the rows
    still short grow by one (the perturbation that moves the search off local minima). Ties
    go to the vertex unchanged longest. Fixed vertices (``flags[:, 1]``) keep their value: a
    selected one is never dropped, an unselected one never added (a search inside a window of
    the graph fixes everything outside it).
    """
    n = indptr.size - 1
    step, num_members, num_short = counters[0], counters[1], counters[2]
    best_size, weight_total = counters[3], counters[4]
    for _ in range(steps):
        step += 1
        feasible = num_short == 0
        if feasible and num_members < best_size:
            best_size = num_members
            for v in range(n):
                best[v] = flags[v, _SEARCH_SELECTED] == 1
        # Drop the member of least loss (ties: unchanged longest), never a fixed one and,
        # in a swap, not the vertex added in the previous step.
        drop = -1
        for i in range(num_members):
            v = members[i]
            if flags[v, _SEARCH_FIXED] == 1 or (not feasible and changed_at[v] == step - 1):
                continue
            if (
                drop < 0
                or loss[v] < loss[drop]
                or (loss[v] == loss[drop] and changed_at[v] < changed_at[drop])
            ):
                drop = v
        if drop < 0:
            break
        num_short = _flip(
            indptr,
            indices,
            cover_number,
            drop,
            False,
            2 * step,
            flags,
            count,
            weight,
            loss,
            gain,
            touched_at,
            short,
            short_position,
            num_short,
        )
        num_members = _list_remove(members, member_position, num_members, drop)
        changed_at[drop] = step
        if feasible:
            continue
        # Add a neighbour of a random short row.
        r = short[np.random.randint(num_short)]
        pick = -1
        for p in range(indptr[r], indptr[r + 1]):
            z = indices[p]
            if flags[z, _SEARCH_SELECTED] == 1 or flags[z, _SEARCH_FIXED] == 1:
                continue
            # The configuration check costs a scan of N(z): only for a better candidate.
            if (
                pick < 0
                or gain[z] > gain[pick]
                or (gain[z] == gain[pick] and changed_at[z] < changed_at[pick])
            ) and _may_add(indptr, indices, z, changed_at, touched_at):
                pick = z
        if pick < 0:  # every unselected neighbour waits: take the best of them anyway
            for p in range(indptr[r], indptr[r + 1]):
                z = indices[p]
                if flags[z, _SEARCH_SELECTED] == 1 or flags[z, _SEARCH_FIXED] == 1:
                    continue
                if pick < 0 or gain[z] > gain[pick]:
                    pick = z
        if pick < 0:
            break
        num_short = _flip(
            indptr,
            indices,
            cover_number,
            pick,
            True,
            2 * step + 1,
            flags,
            count,
            weight,
            loss,
            gain,
            touched_at,
            short,
            short_position,
            num_short,
        )
        num_members = _list_add(members, member_position, num_members, pick)
        changed_at[pick] = step
        for i in range(num_short):
            row = short[i]
            weight[row] += 1
            weight_total += 1
            for p in range(indptr[row], indptr[row + 1]):
                z = indices[p]
                loss[z] += 1
                gain[z] += 1
    counters[0], counters[1], counters[2] = step, num_members, num_short
    counters[3], counters[4] = best_size, weight_total


@numba.njit(cache=True)
def seed_search(seed: int) -> None:
    """Seed the compiled code's random generator (separate from NumPy's), for repeatable runs."""
    np.random.seed(seed)


# --- Chvatal-Gomory cuts on neighbourhoods (the cutting-plane bound of the keyframe ILP) ------


@numba.njit(cache=True, nogil=True)
def _picked_by_earlier_branch(first_picks: np.ndarray, branch: int, candidate: int) -> bool:
    """Whether ``candidate`` was the first pick of one of branches ``0 .. branch - 1`` of the
    current start: the branches of a start differ in their first pick."""
    for b in range(branch):  # noqa: SIM110 -- compiled: no generators
        if first_picks[b] == candidate:
            return True
    return False


@numba.njit(cache=True)
def _grow(array: np.ndarray, size: int) -> np.ndarray:
    """``array`` with room for at least ``size`` entries (doubling), contents kept."""
    if size <= array.size:
        return array
    grown = np.empty(max(2 * array.size, size), dtype=array.dtype)
    grown[: array.size] = array
    return grown


@numba.njit(cache=True)
def _violation(
    demand: int, t: int, union: float, common: float, top: np.ndarray, num_top: int
) -> tuple[float, int]:
    """Largest ``ceil((demand - tau) / t) - (union + common - top[:tau].sum())`` over the
    ``tau <= num_top`` largest common values ``top`` (descending): ``(violation, tau)``."""
    best = -1e18
    best_tau = 0
    dropped = 0.0
    for tau in range(num_top + 1):
        if tau > 0:
            dropped += top[tau - 1]
        violation = (demand - tau + t - 1) // t - (union + common - dropped)
        if violation > best + 1e-12:
            best, best_tau = violation, tau
    return best, best_tau


@numba.njit(cache=True, nogil=True)
def neighbourhood_cuts(
    indptr: np.ndarray,
    indices: np.ndarray,
    x: np.ndarray,
    residual: np.ndarray,
    free: np.ndarray,
    max_size: int,
    branches: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rank-1 Chvatal-Gomory cuts of Eq. (2) on sets of rows ``S``, violated by ``x`` (``(n,)``).

    Row ``r`` reads ``sum_{j in N(r), j free} x_j >= residual[r]``. With ``c_j = |N(j) & S|``,
    ``t = |S| - 1``, ``D = sum_{r in S} residual[r]`` and ``T`` a set of common neighbours of
    all of ``S`` (``c_j = t + 1``), the rows of ``S`` and the bounds ``-x_j >= -1`` of ``T``,
    each times ``1 / t``, rounded up (Chvatal 1973), give

        ``x(U) + x(C \\ T) >= ceil((D - |T|) / t)``

    with ``U`` the union of the neighbourhoods of ``S`` and ``C`` the common neighbours (their
    coefficient ``ceil((t + 1) / t) = 2``, 1 in ``T``). The zero diagonal is what makes it
    bite: in a clique of ``s`` images each sees only the other ``s - 1``, so the LP's
    ``k s / (s - 1)`` rounds up to ``k + 1``; ``T`` (at most ``k - 1`` columns, those of
    largest ``x``) keeps near-twin rows from counting their shared neighbours twice. One greedy
    set per seed row ``v``: ``S`` grows from ``{v}`` by the neighbour of ``v`` that leaves the
    largest violation, and the most violated prefix is kept; ``branches`` sets per seed row,
    each with a first pick the earlier ones did not take.

    Returns ``(set_start (c + 1,), set_rows, cut_start (c + 1,), cut_columns, cut_coef,
    cut_rhs (c,))``: cut ``i`` comes from rows ``set_rows[set_start[i]:set_start[i + 1]]``
    (sorted) and reads ``sum cut_coef[p] x[cut_columns[p]] >= cut_rhs[i]`` over the slice
    ``cut_start[i]:cut_start[i + 1]``, free columns only.
    """
    n = indptr.size - 1
    count = np.zeros(n, dtype=np.int64)  # c_j for the current S
    touched = np.empty(n, dtype=np.int64)  # the j with c_j > 0
    in_set = np.zeros(n, dtype=np.bool_)
    members = np.empty(max_size, dtype=np.int64)
    largest_residual = 0
    for v in range(n):
        largest_residual = max(largest_residual, residual[v])
    max_top = max(largest_residual - 1, 0)
    top = np.zeros(max_top + 1)
    common_values = np.empty(n)
    common_columns = np.empty(n, dtype=np.int64)
    in_top = np.zeros(n, dtype=np.bool_)
    set_start = np.zeros(1, dtype=np.int64)
    set_rows = np.empty(64, dtype=np.int64)
    cut_start = np.zeros(1, dtype=np.int64)
    cut_columns = np.empty(256, dtype=np.int64)
    cut_coef = np.empty(256, dtype=np.int64)
    cut_rhs = np.empty(16, dtype=np.int64)
    num_cuts = 0
    num_rows = 0
    num_entries = 0
    first_picks = np.full(max(branches, 1), -1, dtype=np.int64)
    for seed in range(n * branches):
        v = seed // branches
        branch = seed % branches
        if residual[v] <= 0:
            continue
        if branch == 0:
            first_picks[:] = -1
        size = 1
        members[0] = v
        in_set[v] = True
        demand = residual[v]
        num_touched = 0
        union = 0.0  # x over the union of the neighbourhoods
        for p in range(indptr[v], indptr[v + 1]):
            j = indices[p]
            count[j] = 1
            touched[num_touched] = j
            num_touched += 1
            union += x[j]
        best_violation = 1e-6
        best_size = 0
        best_tau = 0
        while size < max_size:
            # Every later prefix has a left side >= the union and a right side <= this.
            if union >= largest_residual + (largest_residual + size - 1) // size:
                break
            pick = -1
            pick_violation = -1e18
            pick_union = 0.0
            pick_tau = 0
            for p in range(indptr[v], indptr[v + 1]):
                u = indices[p]
                if in_set[u] or residual[u] <= 0:
                    continue
                if size == 1 and _picked_by_earlier_branch(first_picks, branch, u):
                    continue
                added = 0.0
                common = 0.0
                num_top = 0
                for q in range(indptr[u], indptr[u + 1]):
                    j = indices[q]
                    if count[j] == 0:
                        added += x[j]
                    elif count[j] == size:
                        value = x[j]
                        common += value
                        if max_top > 0 and (num_top < max_top or value > top[num_top - 1]):
                            at = min(num_top, max_top - 1)
                            while at > 0 and top[at - 1] < value:
                                top[at] = top[at - 1]
                                at -= 1
                            top[at] = value
                            num_top = min(num_top + 1, max_top)
                violation, tau = _violation(
                    demand + residual[u], size, union + added, common, top, num_top
                )
                if violation > pick_violation + 1e-12:
                    pick, pick_violation, pick_union, pick_tau = u, violation, union + added, tau
            if pick < 0:
                break
            if size == 1:
                first_picks[branch] = pick
            members[size] = pick
            size += 1
            in_set[pick] = True
            demand += residual[pick]
            union = pick_union
            for q in range(indptr[pick], indptr[pick + 1]):
                j = indices[q]
                if count[j] == 0:
                    touched[num_touched] = j
                    num_touched += 1
                count[j] += 1
            if pick_violation > best_violation:
                best_violation, best_size, best_tau = pick_violation, size, pick_tau
        for i in range(num_touched):
            count[touched[i]] = 0
        for i in range(size):
            in_set[members[i]] = False
        if best_size == 0:
            continue
        # Emit the cut of the best prefix: counts again, every free column (x = 0 too).
        chosen = np.sort(members[:best_size])
        set_rows = _grow(set_rows, num_rows + best_size)
        set_rows[num_rows : num_rows + best_size] = chosen
        num_rows += best_size
        num_touched = 0
        total = 0
        for i in range(best_size):
            r = chosen[i]
            total += residual[r]
            for q in range(indptr[r], indptr[r + 1]):
                j = indices[q]
                if count[j] == 0:
                    touched[num_touched] = j
                    num_touched += 1
                count[j] += 1
        num_common = 0
        for i in range(num_touched):
            j = touched[i]
            if free[j] and count[j] == best_size:
                common_values[num_common] = -x[j]
                common_columns[num_common] = j
                num_common += 1
        tau = min(best_tau, num_common)
        order = np.argsort(common_values[:num_common], kind="mergesort")
        for i in range(tau):
            in_top[common_columns[order[i]]] = True
        t = best_size - 1
        cut_columns = _grow(cut_columns, num_entries + num_touched)
        cut_coef = _grow(cut_coef, num_entries + num_touched)
        for i in range(num_touched):
            j = touched[i]
            if free[j]:
                cut_columns[num_entries] = j
                cut_coef[num_entries] = (count[j] - (1 if in_top[j] else 0) + t - 1) // t
                num_entries += 1
            count[j] = 0
            in_top[j] = False
        cut_rhs = _grow(cut_rhs, num_cuts + 1)
        cut_rhs[num_cuts] = (total - tau + t - 1) // t
        num_cuts += 1
        set_start = _grow(set_start, num_cuts + 1)
        set_start[num_cuts] = num_rows
        cut_start = _grow(cut_start, num_cuts + 1)
        cut_start[num_cuts] = num_entries
    return (
        set_start[: num_cuts + 1],
        set_rows[:num_rows],
        cut_start[: num_cuts + 1],
        cut_columns[:num_entries],
        cut_coef[:num_entries],
        cut_rhs[:num_cuts],
    )


@numba.njit(cache=True, nogil=True)
def half_cut_sets(
    odd_indptr: np.ndarray,
    odd_columns: np.ndarray,
    column_indptr: np.ndarray,
    column_rows: np.ndarray,
    weight: np.ndarray,
    slack: np.ndarray,
    parity: np.ndarray,
    max_size: int,
    branches: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Sets of rows whose {0, 1/2}-Chvatal-Gomory cut is violated (Caprara and Fischetti, Math.
    Prog. 1996; the greedy of Koster, Zymolka and Kutschka, Algorithmica 2009, on rows).

    After complementing the columns with ``x > 1/2``, half the sum of the rows of ``S``, rounded
    up, is violated by ``x`` by ``(1 - sum_{r in S} slack_r - sum_{j odd} w_j) / 2`` when the
    right side is odd (``j odd``: the columns of odd coefficient in the sum, ``w_j = min(x_j,
    1 - x_j)``). Row ``r`` is given by its odd fractional columns
    ``odd_columns[odd_indptr[r]:odd_indptr[r + 1]]`` (``column_indptr`` / ``column_rows``: the
    transpose), its ``slack`` and the ``parity`` (0/1) of its complemented right side; ``weight``
    is ``w`` per column. ``S`` grows from each row by the row that leaves the least
    ``slack(S) + w(odd(S))``, the ``branches`` starts of a row differing in their first pick,
    while that weight rises by less than 1/2 a step, up to ``max_size`` rows; every prefix of
    odd parity and weight < 1 is returned. Returns ``(set_start (c + 1,), set_rows)``: set
    ``i`` is ``set_rows[set_start[i]:set_start[i + 1]]`` (sorted), duplicates included.
    """
    m = odd_indptr.size - 1
    c = weight.size
    odd = np.zeros(c, dtype=np.bool_)
    odd_list = np.empty(c, dtype=np.int64)
    odd_position = np.full(c, -1, dtype=np.int64)
    overlap = np.zeros(m, dtype=np.float64)
    touched = np.empty(m, dtype=np.int64)
    is_touched = np.zeros(m, dtype=np.bool_)
    in_set = np.zeros(m, dtype=np.bool_)
    row_weight = np.zeros(m, dtype=np.float64)
    for r in range(m):
        for p in range(odd_indptr[r], odd_indptr[r + 1]):
            row_weight[r] += weight[odd_columns[p]]
    members = np.empty(max_size, dtype=np.int64)
    candidate_rows = np.empty(m, dtype=np.int64)
    candidate_values = np.empty(m, dtype=np.float64)
    set_start = np.zeros(1, dtype=np.int64)
    set_rows = np.empty(256, dtype=np.int64)
    num_sets = 0
    num_rows = 0
    first_picks = np.full(max(branches, 1), -1, dtype=np.int64)
    for seed in range(m * branches):
        start = seed // branches
        branch = seed % branches
        if branch == 0:
            first_picks[:] = -1
        size = 0
        num_odd = 0
        odd_weight = 0.0
        total_slack = 0.0
        total_parity = 0
        row = start
        while True:
            # S += row: its odd columns toggle.
            members[size] = row
            size += 1
            in_set[row] = True
            total_slack += slack[row]
            total_parity ^= parity[row]
            for p in range(odd_indptr[row], odd_indptr[row + 1]):
                j = odd_columns[p]
                if odd[j]:
                    odd[j] = False
                    odd_weight -= weight[j]
                    last = odd_list[num_odd - 1]
                    odd_list[odd_position[j]] = last
                    odd_position[last] = odd_position[j]
                    odd_position[j] = -1
                    num_odd -= 1
                else:
                    odd[j] = True
                    odd_weight += weight[j]
                    odd_list[num_odd] = j
                    odd_position[j] = num_odd
                    num_odd += 1
            current = total_slack + odd_weight
            if total_parity == 1 and current < 1.0 - 1e-3:
                chosen = np.sort(members[:size])
                set_rows = _grow(set_rows, num_rows + size)
                set_rows[num_rows : num_rows + size] = chosen
                num_rows += size
                num_sets += 1
                set_start = _grow(set_start, num_sets + 1)
                set_start[num_sets] = num_rows
            if size >= max_size or num_odd == 0:
                break
            # A row's weight after joining: its own slack and odd weight, less twice the
            # odd weight it shares with S (those columns turn even).
            num_touched = 0
            for i in range(num_odd):
                j = odd_list[i]
                for q in range(column_indptr[j], column_indptr[j + 1]):
                    r = column_rows[q]
                    if in_set[r]:
                        continue
                    if not is_touched[r]:
                        is_touched[r] = True
                        touched[num_touched] = r
                        num_touched += 1
                    overlap[r] += weight[j]
            num_candidates = 0
            for i in range(num_touched):
                r = touched[i]
                if size == 1 and _picked_by_earlier_branch(first_picks, branch, r):
                    continue
                candidate_rows[num_candidates] = r
                candidate_values[num_candidates] = (
                    current + slack[r] + row_weight[r] - 2.0 * overlap[r]
                )
                num_candidates += 1
            for i in range(num_touched):
                overlap[touched[i]] = 0.0
                is_touched[touched[i]] = False
            pick = -1
            pick_value = current + 0.5
            for i in range(num_candidates):
                if candidate_values[i] < pick_value:
                    pick, pick_value = candidate_rows[i], candidate_values[i]
            if pick < 0:
                break
            if size == 1:
                first_picks[branch] = pick
            row = pick
        for i in range(size):
            in_set[members[i]] = False
        for i in range(num_odd):
            odd[odd_list[i]] = False
            odd_position[odd_list[i]] = -1
    return set_start[: num_sets + 1], set_rows[:num_rows]
