"""Demonstrations found in the rows of ``(X, y)``, whatever their order.

The priors of the certified fit act per demonstration (its start, its first
stretch, its end), so a fit needs to know which samples form one
demonstration and in which order they were recorded. ``groups`` says the
first; the rows' order, when it is the order of recording, says the second.
Neither can be assumed: ``train_test_split`` and ``ShuffleSplit`` hand rows
over shuffled, and ``groups`` is often not passed. The functions here recover
both from the samples themselves: a demonstration is dense in time, and its
next sample lies where its velocity leads (``x_{k+1} - x_k`` along
``(v_k + v_{k+1}) / 2``).

- Rows that are in recording order (the steps between consecutive rows go
  along the velocities) are split where consecutive positions jump
  (:func:`split_at_jumps`), as recorded.
- Rows in any other order are first put in a canonical order (sorted by
  their values, so that every permutation of the same rows gives the same
  result), then chained: each sample is linked to the sample its velocity
  leads to (:func:`chain_in_time`), and chains that one link apart continue
  each other are joined.

With ``groups``, each group is one demonstration and only its time order is
recovered (kept where it is the recording order already).
"""

import itertools

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["canonical_demonstrations", "chain_in_time", "count_demonstrations",
           "covered_demonstrations",
           "demonstration_labels",
           "interval_moments", "recover_demonstrations", "sequence_pieces",
           "split_at_jumps", "time_order_consistency"]

# a new demonstration starts where consecutive positions jump by this many
# median steps
_JUMP_FACTOR = 20.0
# rows are in recording order when their steps go along the velocities: the
# speed-weighted mean cosine is above this (about 0 for shuffled rows, 0.99
# and more on LASA and on noisy arm recordings with rests)
_MIN_CONSISTENCY = 0.5
# time_order_consistency looks at stretches of these many rows (the largest
# agreement counts), so that position noise larger than a step does not make
# rows in recording order look shuffled
_CONSISTENCY_LAGS = (1, 4, 16, 64)
# candidate successors of a sample: its nearest neighbours
_N_CANDIDATES = 12
# a link deviates from the mean velocity by at most 45 degrees
_MAX_SIN2 = 0.5
# a link's cost is its length times 1 + this * sin^2 of its angle to the velocity
_MISALIGNMENT_COST = 100.0
# a chain shorter than this fraction of the median one is a fragment, not a
# demonstration (the samples a chaining of shuffled rows could not place)
_FRAGMENT_FRACTION = 0.1
# covered_demonstrations: demonstrations that pass within this fraction of the
# data's extent of each other cover the same ground
_COVER_RADIUS = 0.01
# two chains are joined across a gap of at most this many median links
_JOIN_STEPS = 5.0


def split_at_jumps(X, velocities=None, *, jump_factor=_JUMP_FACTOR):
    """Index arrays of the demonstrations concatenated in ``X`` in time order.

    A new demonstration starts where consecutive positions jump by more than
    ``jump_factor`` times the median step (demonstrations are dense in time,
    and each ends at the attractor while the next starts far from it). With
    the velocities, a long step that they explain is no jump: it goes along
    their mean, within 60 degrees, and takes at most 5 times the median time
    of a step (``dx . vbar / |vbar|^2``). Trajectories sampled at one time
    step from fast starts (a cubic field, say) have steps hundreds of times
    the median near their starts; from one demonstration's end to the next
    one's start both velocities are about zero.

    Parameters
    ----------
    X : array-like of shape (n_samples, n_dims)
    velocities : array-like of shape (n_samples, n_dims), default=None
    jump_factor : float, default=20.0

    Returns
    -------
    demos : list of ndarray of int

    Examples
    --------
    >>> X = [[0.0], [0.1], [0.2], [5.0], [5.1]]
    >>> [d.tolist() for d in split_at_jumps(X)]
    [[0, 1, 2], [3, 4]]
    >>> t = 0.1 * np.arange(30.0)[:, None]
    >>> X, V = 20 * np.exp(-t**0.5), -10 * np.exp(-t**0.5) / np.maximum(t**0.5, 0.05)
    >>> len(split_at_jumps(X)), len(split_at_jumps(X, V))
    (2, 1)
    """
    X = np.asarray(X, dtype=float)
    step = np.diff(X, axis=0)
    length = np.linalg.norm(step, axis=1)
    if length.size == 0:
        return [np.arange(len(X))]
    typical = np.median(length[length > 0]) if np.any(length > 0) else 1.0
    jump = length > jump_factor * typical
    if velocities is not None and np.any(jump):
        velocities = np.asarray(velocities, dtype=float)
        mean_velocity = 0.5 * (velocities[1:] + velocities[:-1])
        power = np.sum(mean_velocity**2, axis=1)
        along = np.sum(step * mean_velocity, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            # the time step each step implies (as sample_interval's, step by step)
            dt = np.where(power > 0, along / power, np.inf)
            cosine = np.where(power > 0, along / (length * np.sqrt(power)), -1.0)
        steady = (cosine > 0.5) & np.isfinite(dt)
        typical_dt = np.median(dt[steady]) if np.any(steady) else 0.0
        explained = steady & (dt <= 5.0 * typical_dt)
        jump &= ~explained
    starts = np.flatnonzero(jump) + 1
    return np.split(np.arange(len(X)), starts)


def time_order_consistency(X, velocities, demos, *, lags=_CONSISTENCY_LAGS):
    """How well the rows of each demonstration, in this order, follow the velocities.

    For a lag ``k``, the mean, weighted by ``|dx| |v|``, of the cosine between
    each displacement ``dx = x_{i+k} - x_i`` and the velocities summed over
    it: 1 when every stretch goes along the motion, about 0 for rows in
    random order. Stretches at rest (noise) weigh little. The result is the
    largest over ``lags``: with position noise larger than a step (recordings
    dense in time), consecutive rows look random while stretches of a few
    dozen rows still go along the motion; rows in random order look random
    at every lag.

    Parameters
    ----------
    X, velocities : ndarray of shape (n_samples, n_dims)
    demos : list of ndarray of int
        Each demonstration's rows, in the order to test.
    lags : tuple of int, default=(1, 4, 16, 64)

    Returns
    -------
    consistency : float
        In ``[-1, 1]``; 1 for a single sample or no motion.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 50)[:, None]
    >>> X, V = np.hstack([t, t**2]), np.hstack([np.ones_like(t), 2 * t])
    >>> round(time_order_consistency(X, V, [np.arange(50)]), 6)
    1.0
    >>> time_order_consistency(X, V, [np.arange(50)[::-1]]) < 0
    True
    >>> noisy = X + np.random.default_rng(0).uniform(-0.1, 0.1, X.shape)  # 5 steps
    >>> bool(time_order_consistency(noisy, V, [np.arange(50)], lags=(1,)) < 0.5)
    True
    >>> bool(time_order_consistency(noisy, V, [np.arange(50)]) > 0.9)
    True
    """
    best = None
    for lag in lags:
        dots, norms = 0.0, 0.0
        for demo in demos:
            if len(demo) <= lag:
                continue
            positions, v = X[demo], velocities[demo]
            # velocities summed over each stretch (trapezoids): the motion it implies
            mean = 0.5 * (v[1:] + v[:-1])
            running = np.vstack([np.zeros((1, v.shape[1])), np.cumsum(mean, axis=0)])
            motion = running[lag:] - running[:-lag]
            displacement = positions[lag:] - positions[:-lag]
            dots += float(np.sum(displacement * motion))
            norms += float(np.sum(np.linalg.norm(displacement, axis=1)
                                  * np.linalg.norm(motion, axis=1)))
        if norms > 0:
            value = dots / norms
            best = value if best is None else max(best, value)
    return 1.0 if best is None else best


def _canonical_order(X, velocities):
    # sorted by the rows' values: a function of the set of rows, not of their order
    return np.lexsort(np.column_stack([X, velocities]).T[::-1])


def _along_both(step, v_from, v_to):
    """Whether each step goes ahead along the velocity at both its ends; a
    sample at rest (the start or the end of a motion, possibly repeated at one
    point by several demonstrations) links and is reached from any side."""
    def ahead(velocity):
        return (np.sum(step * velocity, axis=1) > 0) | ~np.any(velocity != 0, axis=1)
    return ahead(v_from) & ahead(v_to)


def _candidate_links(X, velocities):
    """Links ``i -> j`` to the nearest neighbours that lie ahead of ``i`` along
    both velocities; returns ``(src, dst, length, sin2)``, ``sin2`` the squared
    sine of the angle between the step and the mean velocity."""
    n_samples = len(X)
    k = min(_N_CANDIDATES, n_samples - 1)
    distance, neighbour = cKDTree(X).query(X, k=k + 1)
    src = np.repeat(np.arange(n_samples), k + 1)
    dst, length = neighbour.ravel(), distance.ravel()
    keep = (src != dst) & (length > 0)
    src, dst, length = src[keep], dst[keep], length[keep]
    step = X[dst] - X[src]
    v_src, v_dst = velocities[src], velocities[dst]
    mean_velocity = 0.5 * (v_src + v_dst)
    mean_speed = np.linalg.norm(mean_velocity, axis=1)
    keep = _along_both(step, v_src, v_dst) & (mean_speed > 0)
    src, dst, length = src[keep], dst[keep], length[keep]
    cosine = np.sum(step[keep] * mean_velocity[keep], axis=1) / (length * mean_speed[keep])
    return src, dst, length, np.clip(1.0 - cosine**2, 0.0, 1.0)


def chain_in_time(X, velocities):
    """Chains of samples, each sample linked to the one its velocity leads to.

    Candidate links ``i -> j`` go from a sample to one of its nearest
    neighbours that lies ahead of it along both velocities, within 45
    degrees of their mean. They are accepted greedily, the best aligned (then
    the shortest) first, while each sample has at most one successor and one
    predecessor and no cycle forms: a path cover of the samples. Chains
    whose tail and head are a short, aligned link apart are then joined.

    Parameters
    ----------
    X, velocities : ndarray of shape (n_samples, n_dims)
        Positions and velocities, in any row order.

    Returns
    -------
    chains : list of ndarray of int
        Row indices of each chain in time order, the chains sorted by their
        first row in the canonical (value-sorted) order; every row is in
        exactly one chain.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 20)[:, None]
    >>> X, V = np.hstack([t, np.sin(t)]), np.hstack([np.ones_like(t), np.cos(t)])
    >>> shuffled = np.random.default_rng(0).permutation(20)
    >>> (chain,) = chain_in_time(X[shuffled], V[shuffled])
    >>> shuffled[chain].tolist() == list(range(20))
    True
    """
    X = np.asarray(X, dtype=float)
    velocities = np.asarray(velocities, dtype=float)
    n_samples = len(X)
    if n_samples < 2:
        return [np.arange(n_samples)]
    order = _canonical_order(X, velocities)
    Xc, Vc = X[order], velocities[order]
    src, dst, length, sin2 = _candidate_links(Xc, Vc)
    typical = float(np.median(length)) if length.size else 1.0
    aligned = sin2 <= _MAX_SIN2
    src, dst, length, sin2 = src[aligned], dst[aligned], length[aligned], sin2[aligned]
    successor = np.full(n_samples, -1)
    predecessor = np.full(n_samples, -1)
    chain_of = _DisjointSets(n_samples)  # a link within one chain would close a cycle
    # best aligned first, then shortest; the sort is stable on the canonical indices
    cost = length / typical * (1.0 + _MISALIGNMENT_COST * sin2)
    for e in np.lexsort((dst, src, cost)).tolist():
        i, j = int(src[e]), int(dst[e])
        if successor[i] >= 0 or predecessor[j] >= 0 or not chain_of.union(i, j):
            continue
        successor[i], predecessor[j] = j, i
    chains = _follow(successor, predecessor)
    chains = _join_chains(chains, Xc, Vc, typical)
    return [order[chain] for chain in chains]


class _DisjointSets:
    """Union-find with path halving."""

    def __init__(self, n):
        self.parent = list(range(n))

    def find(self, a):
        parent = self.parent
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    def union(self, a, b):
        """Merge the sets of ``a`` and ``b``; False if they were one already."""
        a, b = self.find(a), self.find(b)
        if a == b:
            return False
        self.parent[a] = b
        return True


def _follow(successor, predecessor):
    chains = []
    for first in np.flatnonzero(predecessor < 0).tolist():
        chain = [first]
        while successor[chain[-1]] >= 0:
            chain.append(int(successor[chain[-1]]))
        chains.append(np.array(chain))
    return chains


def _join_chains(chains, X, velocities, typical):
    """Join each chain's tail to the head of another that continues it (a
    short link ahead along both velocities), nearest gaps first."""
    if len(chains) < 2:
        return chains
    tails = np.array([c[-1] for c in chains])
    heads = np.array([c[0] for c in chains])
    near = cKDTree(X[heads]).query_ball_point(X[tails], _JOIN_STEPS * typical)
    a_idx = np.repeat(np.arange(len(chains)), [len(n) for n in near])
    b_idx = np.array([h for n in near for h in n], dtype=int)
    step = X[heads[b_idx]] - X[tails[a_idx]]
    gaps = np.linalg.norm(step, axis=1)
    ahead = (_along_both(step, velocities[tails[a_idx]], velocities[heads[b_idx]])
             & (gaps > 0) & (a_idx != b_idx))
    a_idx, b_idx, gaps = a_idx[ahead], b_idx[ahead], gaps[ahead]
    pairs = np.column_stack([a_idx, b_idx])[np.lexsort((b_idx, a_idx, gaps))]
    after = np.full(len(chains), -1)
    before = np.full(len(chains), -1)
    joined = _DisjointSets(len(chains))
    for a, b in pairs.tolist():
        if after[a] >= 0 or before[b] >= 0 or not joined.union(a, b):
            continue
        after[a], before[b] = b, a
    return [np.concatenate([chains[k] for k in sequence])
            for sequence in _follow(after, before)]


def sequence_pieces(pieces, X, *, max_exhaustive=7):
    """The pieces of one demonstration in the order of the shortest joined path.

    A demonstration that chains into several pieces (a sample at rest, such
    as its first, has no velocity to link it by) is one path: the pieces go
    in the order that makes the gaps from each piece's last sample to the
    next one's first the shortest in sum. Up to ``max_exhaustive`` pieces
    every order is tried; beyond, the nearest next piece is taken greedily
    from each possible first one.

    Parameters
    ----------
    pieces : list of ndarray of int
        Rows of ``X``, each piece in time order.
    X : ndarray of shape (n_samples, n_dims)

    Returns
    -------
    pieces : list of ndarray of int

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[3.0], [2.0], [1.0], [0.0]])
    >>> [p.tolist() for p in sequence_pieces([np.array([1, 2, 3]), np.array([0])], X)]
    [[0], [1, 2, 3]]
    """
    if len(pieces) < 2:
        return list(pieces)
    heads = X[[piece[0] for piece in pieces]]
    tails = X[[piece[-1] for piece in pieces]]
    gap = np.linalg.norm(tails[:, None, :] - heads[None, :, :], axis=2)
    n = len(pieces)
    if n <= max_exhaustive:
        orders = itertools.permutations(range(n))
    else:
        def greedy(first):
            order, left = [first], set(range(n)) - {first}
            while left:
                following = min(left, key=lambda j: (gap[order[-1], j], j))
                order.append(following)
                left.remove(following)
            return tuple(order)
        orders = (greedy(first) for first in range(n))
    best = min(orders, key=lambda order: sum(gap[a, b] for a, b in zip(order, order[1:])))
    return [pieces[k] for k in best]


def interval_moments(X, velocities):
    """``(sum <dx_k, vbar_k>, sum |vbar_k|^2)`` over one demonstration's steps."""
    # the two sums of the least-squares time step: sum <dx_k, v_k> and sum |v_k|^2,
    # v_k the mean velocity over step k
    X = np.asarray(X, dtype=float)
    velocities = np.asarray(velocities, dtype=float)
    mean_velocity = 0.5 * (velocities[1:] + velocities[:-1])
    return float(np.sum(np.diff(X, axis=0) * mean_velocity)), float(np.sum(mean_velocity**2))


def recover_demonstrations(X, velocities, groups=None):
    """Each demonstration's rows, in time order, from any order of the rows.

    Parameters
    ----------
    X, velocities : array-like of shape (n_samples, n_dims)
        Positions and velocities.
    groups : array-like of shape (n_samples,), default=None
        Demonstration of each sample. ``None`` finds the demonstrations in
        the data (see the module's description).

    Returns
    -------
    demos : list of ndarray of int
        Row indices of each demonstration in time order; every row is in
        exactly one. With ``groups``, one per group in the order of the
        sorted labels. Without, in the order of the rows when they are in
        recording order, else by their first row's values. The rows of one
        demonstration are in the given order where it is the recording
        order (:func:`time_order_consistency` above 0.5), else chained
        (:func:`chain_in_time`); a group that chains into several pieces
        keeps them in sequence, nearest gaps first.
    in_order : bool
        Whether the rows were in recording order (nothing was reordered).

    Raises
    ------
    ValueError
        If ``groups`` does not have one label per sample.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn.datasets import load_lasa
    >>> sine = load_lasa("Sine")
    >>> X, V = sine.data[::10], sine.target[::10]
    >>> demos, in_order = recover_demonstrations(X, V)
    >>> len(demos), in_order
    (7, True)
    >>> shuffled = np.random.default_rng(0).permutation(len(X))
    >>> again, in_order = recover_demonstrations(X[shuffled], V[shuffled],
    ...                                          groups=sine.groups[::10][shuffled])
    >>> all(np.array_equal(shuffled[a], d) for a, d in zip(again, demos)), in_order
    (True, False)
    """
    X = np.asarray(X, dtype=float)
    velocities = np.asarray(velocities, dtype=float)
    n_samples = len(X)
    if groups is not None:
        groups = np.asarray(groups)
        if groups.shape != (n_samples,):
            raise ValueError(
                f"groups must have one label per sample, shape ({n_samples},); "
                f"got {groups.shape}."
            )
        labels = np.unique(groups, return_inverse=True)[1].ravel()
        demos = [np.flatnonzero(labels == label) for label in range(labels.max() + 1)]
        in_order = True
        for k, demo in enumerate(demos):
            if time_order_consistency(X, velocities, [demo]) > _MIN_CONSISTENCY:
                continue
            in_order = False
            pieces = chain_in_time(X[demo], velocities[demo])
            demos[k] = demo[np.concatenate(sequence_pieces(pieces, X[demo]))]
        return demos, in_order
    demos = split_at_jumps(X, velocities)
    if time_order_consistency(X, velocities, demos) > _MIN_CONSISTENCY:
        return demos, True
    return chain_in_time(X, velocities), False


def canonical_demonstrations(X, velocities, demos):
    """The rows in a canonical order: the demonstrations sorted by their first
    sample (position, then velocity), each in time order.

    A fit on rows in this order depends on no order of the rows it was
    given, nor on the order of the demonstrations.

    Parameters
    ----------
    X, velocities : ndarray of shape (n_samples, n_dims)
    demos : list of ndarray of int
        Each demonstration's rows in time order.

    Returns
    -------
    order : ndarray of int of shape (n_kept,)
        The rows of the demonstrations, in the canonical order.
    demos : list of ndarray of int
        Each demonstration's rows in ``X[order]``: consecutive ranges.

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[2.0], [1.0], [0.0], [-2.0], [-1.0]])
    >>> V = np.array([[-1.0], [-1.0], [0.0], [1.0], [0.0]])
    >>> order, demos = canonical_demonstrations(X, V, [np.array([0, 1, 2]), np.array([3, 4])])
    >>> order.tolist(), [d.tolist() for d in demos]
    ([3, 4, 0, 1, 2], [[0, 1], [2, 3, 4]])
    """
    first = np.array([np.concatenate([X[demo[0]], velocities[demo[0]]]) for demo in demos])
    demos = [demos[k] for k in np.lexsort(first.T[::-1])]
    order = np.concatenate(demos)
    bounds = np.cumsum([0] + [len(demo) for demo in demos])
    return order, [np.arange(start, stop) for start, stop in zip(bounds[:-1], bounds[1:])]


def demonstration_labels(demos, n_samples):
    """The demonstration index of each row.

    Examples
    --------
    >>> import numpy as np
    >>> demonstration_labels([np.array([2, 0]), np.array([1])], 3).tolist()
    [0, 1, 0]
    """
    labels = np.empty(n_samples, dtype=int)
    for label, demo in enumerate(demos):
        labels[demo] = label
    return labels


def count_demonstrations(demos):
    """How many demonstrations ``demos`` are, fragments of a chaining left out.

    A chain shorter than a tenth of the median one is a piece of a demonstration
    that :func:`chain_in_time` could not place (a sample at rest, repeated at one
    point by several demonstrations, say), not one of its own. Demonstrations in
    recording order are of comparable lengths, and all count.

    Examples
    --------
    >>> import numpy as np
    >>> count_demonstrations([np.arange(100), np.arange(90), np.arange(3)])
    2
    """
    lengths = np.array([len(demo) for demo in demos])
    return max(int(np.sum(lengths >= _FRAGMENT_FRACTION * np.median(lengths))), 1)


def _other_demonstrations_near(X, demos, labels, radius):
    """How many demonstrations other than its own pass within ``radius`` of
    each sample: for each demonstration, one nearest-neighbour query (bounded
    by ``radius``) of the samples in its box widened by ``radius``.

    A bounded nearest-neighbour query costs a descent of the tree, however
    many points lie within ``radius``; enumerating the pairs within
    ``radius`` costs each pair, tens of millions where many demonstrations
    follow one route (70 000 samples of 70 demonstrations: 7.9 s, here
    about a tenth of it).
    """
    passing = np.zeros(len(X))
    for label, demo in enumerate(demos):
        points = X[demo]
        low, high = points.min(axis=0) - radius, points.max(axis=0) + radius
        near = np.flatnonzero(np.all((X >= low) & (X <= high), axis=1) & (labels != label))
        if near.size:
            # the bound is exclusive; a hair above it, then "at most radius"
            distance = cKDTree(points).query(X[near], distance_upper_bound=radius * (1 + 1e-9))[0]
            passing[near[distance <= radius]] += 1
    return passing


def covered_demonstrations(X, demos, *, radius=_COVER_RADIUS):
    """How many demonstrations' worth of ground the demonstrations cover.

    Each sample carries its share of its demonstration's path length (half
    of its two segments). Where ``k`` demonstrations pass within ``radius``
    of a sample (its own included), the sample's share counts ``1 / k``: the
    ground they share is covered once. The covered length is divided by the
    median length of the demonstrations :func:`count_demonstrations` counts.
    Demonstrations that take distinct routes count one each; a demonstration
    recorded twice, or many recordings along one route, count about one; a
    short demonstration counts its fraction of the median.

    Parameters
    ----------
    X : ndarray of shape (n_samples, n_dims)
        Positions, in coordinates where distances are the user's (isotropic).
    demos : list of ndarray of int
        Each demonstration's rows in time order.
    radius : float, default=0.01
        As a fraction of the data's extent (the largest ``max - min`` over
        the coordinates).

    Returns
    -------
    n_covered : float
        At least 1.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> line, other = np.c_[t, 0 * t], np.c_[t, 0.5 + 0 * t]
    >>> apart = [np.arange(101), np.arange(101, 202)]
    >>> round(covered_demonstrations(np.vstack([line, other]), apart), 6)
    2.0
    >>> round(covered_demonstrations(np.vstack([line, line + 1e-4]), apart), 6)
    1.0
    """
    X = np.asarray(X, dtype=float)
    extent = float(np.max(X.max(axis=0) - X.min(axis=0)))
    labels = demonstration_labels(demos, len(X))
    n_demos = len(demos)
    share = np.zeros(len(X))
    lengths = np.zeros(n_demos)
    for label, demo in enumerate(demos):
        steps = np.linalg.norm(np.diff(X[demo], axis=0), axis=1)
        share[demo] = 0.5 * (np.r_[0.0, steps] + np.r_[steps, 0.0])
        lengths[label] = steps.sum()
    passing = np.ones(len(X))  # its own demonstration
    if n_demos > 1 and extent > 0:
        passing += _other_demonstrations_near(X, demos, labels, radius * extent)
    counted = np.array([len(demo) for demo in demos])
    counted = counted >= _FRAGMENT_FRACTION * np.median(counted)
    reference = np.median(lengths[counted])
    if reference <= 0:
        return 1.0
    return max(float(np.sum(share / passing) / reference), 1.0)
