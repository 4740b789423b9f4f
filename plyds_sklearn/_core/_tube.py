"""A tube prior: corrective samples that make the field contract toward the data.

Velocities demonstrated *on* a motion say nothing of what the field should
do a little *beside* it, and a rollout from a start slightly off the
demonstrations lives there. Corrective samples fill that in: each sample is
copied at a small distance on every side, perpendicular to its velocity,
with the demonstrated velocity plus a pull back toward the motion
(proportional to the displacement and to the sample's speed, so it vanishes
where the motion stops, at the attractor). Fitting them as data is convex
(they are least-squares rows like the others) and leaves the certificate
untouched; the field then both follows the tube and contracts onto it.
Where another demonstration's samples pass through a copy's place in another
direction (another route), the copy is left out: the data speak there.

Demonstrations start at rest, so at their starts the data say nothing of the
direction of the field, and a rollout from a start a little *behind* them
(further from the target, where a new demonstration may well begin) meets a
field that is free. Lead-in samples fill that in: the first stretch of each
demonstration reflected through its start point, ``2 s - x`` with the
velocity of ``x``, is the smooth continuation of the motion backward in
time (position, direction and speed continuous at ``s``), so the field
behind a start carries a rollout into it.

A first-order field cannot reproduce a start *from rest*: matching the
demonstrations' acceleration there makes the field slow wherever they begin,
and a rollout from a start among theirs crawls before it moves, falling
behind the demonstration in time. :func:`start_transient_mask` finds that
acceleration phase so that it can be left out of the fit.

All three are priors for *recordings*: demonstrations of a skill that start
from rest and follow routes. Trajectories of a running flow, sampled from
scattered starts while already in motion (:func:`flow_trajectories`), are
data about the field between and behind them, and get no tube and no lead-in.
"""

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import pdist

from ._demonstrations import _FRAGMENT_FRACTION

__all__ = ["corrective_samples", "default_lead_in", "flow_trajectories", "lead_in_samples",
           "perpendicular_directions", "prior_samples", "start_transient_mask",
           "starts_from_rest", "training_samples"]

# lead_in="auto": the length of the reflected stretch up to 2-D and beyond
# (measured: benchmarks/results/tuning/tune_lead_in.md, tune_trim_start.md)
_AUTO_LEAD_IN_PLANAR = 0.1
_AUTO_LEAD_IN_SPATIAL = 0.2


def default_lead_in(n_dims):
    """The length of the lead-in stretch for ``lead_in="auto"``.

    ``0.1`` of the data's extent in 1-D and 2-D, ``0.2`` in 3-D and more.
    Chosen on demonstrations that no benchmark tests on: the 18 LASA motions
    outside the paper protocol's eight, demonstrations 1-4
    (``benchmarks/tune_defaults.py``: a longer stretch led more validation
    rollouts to end away from the target), and simulated-arm demonstrations
    recorded with another seed than the manipulation benchmark's
    (``benchmarks/tune_3d.py``: where many demonstrations start spread over a
    region, the longer stretch lowered the time-aligned rollout MSE ratio
    to LPV-DS from 1.08 to 0.96).

    Examples
    --------
    >>> [default_lead_in(d) for d in (1, 2, 3, 7)]
    [0.1, 0.1, 0.2, 0.2]
    """
    return _AUTO_LEAD_IN_PLANAR if n_dims <= 2 else _AUTO_LEAD_IN_SPATIAL


def perpendicular_directions(velocities):
    """An orthonormal basis of the complement of each velocity.

    Parameters
    ----------
    velocities : ndarray of shape (n_samples, n_dims)
        Non-zero rows.

    Returns
    -------
    directions : ndarray of shape (n_samples, n_dims - 1, n_dims)
        ``directions[s, j]`` is a unit vector orthogonal to ``velocities[s]``
        and to ``directions[s, k]``, ``k != j``: the columns of the
        Householder reflection that maps a coordinate axis to the velocity's
        direction, but that axis.

    Examples
    --------
    >>> perpendicular_directions(np.array([[2.0, 0.0]])).round(12) + 0.0
    array([[[0., 1.]]])
    """
    v = np.asarray(velocities, dtype=float)
    n_samples, n_dims = v.shape
    unit = v / np.linalg.norm(v, axis=1, keepdims=True)
    # reflect the axis least aligned with the velocity onto it (stable)
    axis = np.argmin(np.abs(unit), axis=1)
    e = np.zeros_like(unit)
    e[np.arange(n_samples), axis] = 1.0
    w = unit - e
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    H = np.eye(n_dims)[None] - 2.0 * w[:, :, None] * w[:, None, :]
    keep = np.ones((n_samples, n_dims), dtype=bool)
    keep[np.arange(n_samples), axis] = False
    # rows of H (symmetric) other than the reflected axis span the complement
    return H[keep].reshape(n_samples, n_dims - 1, n_dims)


def corrective_samples(X, velocities, weights, *, width, gain, labels=None):
    """Copies of the samples beside the motion, with velocities pulled back to it.

    Each sample with non-zero velocity ``v`` at ``x`` gets ``2 (n_dims - 1)``
    copies at ``x + d u`` for ``u`` in :func:`perpendicular_directions` and
    ``d = +-width``, with velocity ``v - gain * |v| * d u / width_ref``, where
    ``width_ref`` is the data's largest extent: the copy returns toward the
    motion at a rate of ``gain * |v|`` per unit of that extent while it
    moves along. The copies of a sample share its weight equally.

    Parameters
    ----------
    X, velocities : ndarray of shape (n_samples, n_dims)
        Positions and velocities (any consistent units).
    weights : ndarray of shape (n_samples,)
        Sample weights (summing to one).
    width : float
        Distance of the copies, as a fraction of the data's largest extent
        (the largest ``max - min`` over the coordinates). ``0`` returns no
        copies.
    gain : float
        Strength of the pull back, relative to the sample's speed per extent.
    labels : ndarray of shape (n_samples,), default=None
        The demonstration of each sample. With labels, the corrective samples
        yield to the data: a copy is left out where a sample of another
        demonstration lies within half the width of it and moves in another
        direction (more than 30 degrees from the copied sample's velocity),
        i.e. where another route passes: there real data speak, and a pull
        toward this demonstration would contradict them.

    Returns
    -------
    X_copies, velocities_copies : ndarray of shape (n_copies, n_dims)
    weights_copies : ndarray of shape (n_copies,)

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[0.0, 0.0], [1.0, 0.0]])
    >>> V = np.array([[1.0, 0.0], [1.0, 0.0]])
    >>> Xc, Vc, wc = corrective_samples(X, V, np.array([0.5, 0.5]), width=0.1, gain=2.0)
    >>> Xc[:2].round(12) + 0.0, Vc[:2].round(12) + 0.0, wc.tolist()
    (array([[ 0. ,  0.1],
           [ 0. , -0.1]]), array([[ 1. , -0.2],
           [ 1. ,  0.2]]), [0.25, 0.25, 0.25, 0.25])
    """
    X = np.asarray(X, dtype=float)
    velocities = np.asarray(velocities, dtype=float)
    n_dims = X.shape[1]
    speeds = np.linalg.norm(velocities, axis=1)
    moving = speeds > 0
    if width <= 0 or n_dims < 2 or not np.any(moving):
        empty = np.zeros((0, n_dims))
        return empty, empty.copy(), np.zeros(0)
    extent = float(np.max(X.max(axis=0) - X.min(axis=0)))
    X, velocities, speeds = X[moving], velocities[moving], speeds[moving]
    directions = perpendicular_directions(velocities)  # (n, d - 1, d)
    offsets = width * extent * np.concatenate([directions, -directions], axis=1)
    n_copies = offsets.shape[1]
    X_copies = X[:, None, :] + offsets
    pull = gain * (speeds / extent)[:, None, None] * offsets
    V_copies = velocities[:, None, :] - pull
    w_copies = np.repeat(np.asarray(weights, dtype=float)[moving] / n_copies, n_copies)
    X_copies, V_copies = X_copies.reshape(-1, n_dims), V_copies.reshape(-1, n_dims)
    if labels is not None:
        labels = np.asarray(labels)[moving]
        keep = ~_contradicted(X_copies, np.repeat(np.arange(len(X)), n_copies), X,
                              velocities / speeds[:, None], labels, 0.5 * width * extent)
        X_copies, V_copies, w_copies = X_copies[keep], V_copies[keep], w_copies[keep]
    return X_copies, V_copies, w_copies


# a sample of another demonstration "moves in another direction" beyond this angle
_MAX_TURN_COS = np.cos(np.deg2rad(30.0))
# how many of the nearest samples are looked at around each copy
_N_NEIGHBOURS = 8


def _contradicted(points, source, X, directions, labels, radius):
    """Whether a sample of another demonstration than ``source``'s lies within
    ``radius`` of each point and moves away from ``source``'s direction."""
    recorded = np.flatnonzero(labels >= 0)  # lead-in samples (label -1) are no data
    if recorded.size == 0:
        return np.zeros(len(points), dtype=bool)
    # repeated samples count once (a repeated sample is a weight, not more data)
    rows = np.column_stack([X[recorded], directions[recorded], labels[recorded]])
    recorded = recorded[np.unique(rows, axis=0, return_index=True)[1]]
    distance, neighbour = cKDTree(X[recorded]).query(
        points, k=min(_N_NEIGHBOURS, recorded.size), distance_upper_bound=radius)
    distance, neighbour = distance.reshape(len(points), -1), neighbour.reshape(len(points), -1)
    found = np.isfinite(distance)
    neighbour = recorded[np.where(found, neighbour, 0)]
    other = found & (labels[neighbour] != labels[source][:, None])
    turn = np.einsum("pkd,pd->pk", directions[neighbour], directions[source])
    return np.any(other & (turn < _MAX_TURN_COS), axis=1)


def lead_in_samples(X, velocities, weights, *, length, demos, weight=0.25, clearance=0.0):
    """The first stretch of each demonstration, reflected through its start.

    For each demonstration with first point ``s``, every other sample ``x`` within a path length ``length * extent`` of
    ``s`` gives a sample at ``2 s - x`` with the velocity of ``x`` and
    ``weight`` times its weight. The reflected stretch joins the
    demonstration at ``s`` with the same tangent and speed: it is the motion
    continued backward in time, and makes the field behind each start lead
    into it. Reflected samples that fall within ``clearance * extent`` of
    another demonstration are dropped: there the data speak for themselves.

    Parameters
    ----------
    X, velocities : ndarray of shape (n_samples, n_dims)
        Positions and velocities.
    weights : ndarray of shape (n_samples,)
        Sample weights.
    demos : list of ndarray of int
        Each demonstration's rows in time order
        (:func:`~plyds_sklearn._core._demonstrations.recover_demonstrations`).
    length : float
        Length of the reflected stretch, as a fraction of the data's largest
        extent (the largest ``max - min`` over the coordinates). ``0``
        returns no samples.
    weight : float, default=0.25
        Weight of a reflected sample relative to the sample it mirrors: an
        extrapolation, it should not compete with the data. A quarter was
        chosen on the tuning set of ``benchmarks/tune_defaults.py``
        (``benchmarks/results/tuning/tune_lead_in.md``).
    clearance : float, default=0.0
        Distance (fraction of the extent) to the other demonstrations'
        samples below which a reflected sample is dropped.

    Returns
    -------
    X_lead, velocities_lead : ndarray of shape (n_lead, n_dims)
    weights_lead : ndarray of shape (n_lead,)

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[3.0, 0.0], [2.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    >>> V = np.array([[-1.0, 0.0]] * 3 + [[0.0, 0.0]])
    >>> Xl, Vl, wl = lead_in_samples(X, V, np.full(4, 0.25), length=0.7,
    ...                               demos=[np.arange(4)])
    >>> Xl.tolist(), Vl.tolist(), wl.tolist()
    ([[4.0, 0.0], [5.0, 0.0]], [[-1.0, 0.0], [-1.0, 0.0]], [0.0625, 0.0625])
    """
    X = np.asarray(X, dtype=float)
    velocities = np.asarray(velocities, dtype=float)
    weights = np.asarray(weights, dtype=float)
    n_dims = X.shape[1]
    if length <= 0 or len(X) < 2 or not len(demos):
        empty = np.zeros((0, n_dims))
        return empty, empty.copy(), np.zeros(0)
    extent = float(np.max(X.max(axis=0) - X.min(axis=0)))
    reach = length * extent
    radius = clearance * extent
    tree = cKDTree(X) if clearance > 0 and len(demos) > 1 else None
    out = []
    for demo in demos:
        steps = np.linalg.norm(np.diff(X[demo], axis=0), axis=1)
        travelled = np.concatenate([[0.0], np.cumsum(steps)])
        near = demo[(travelled > 0) & (travelled <= reach)]  # the start is its own mirror
        mirrored = 2.0 * X[demo[0]] - X[near]
        if tree is not None and len(near):
            # free where every sample within the radius is the demonstration's own
            n_all = tree.query_ball_point(mirrored, radius, return_length=True)
            n_own = cKDTree(X[demo]).query_ball_point(mirrored, radius, return_length=True)
            free = n_all == n_own
            near, mirrored = near[free], mirrored[free]
        out.append((mirrored, velocities[near], weight * weights[near]))
    return tuple(np.concatenate(parts) for parts in zip(*out))


def _speeds(velocities, axis_extent=None):
    # |v| per sample, measured per axis extent when given
    velocities = np.asarray(velocities, dtype=float)
    if axis_extent is not None:
        velocities = velocities / np.asarray(axis_extent, dtype=float)
    return np.linalg.norm(velocities, axis=1)


def start_transient_mask(velocities, *, fraction, demos, axis_extent=None):
    """The samples left once each demonstration's acceleration from rest is cut.

    For each demonstration, the samples before
    its speed first reaches ``fraction`` times its peak speed are dropped;
    everything from there on is kept (the deceleration into the target is
    the field's own behaviour and stays).

    Parameters
    ----------
    velocities : ndarray of shape (n_samples, n_dims)
    fraction : float
        Speed threshold, relative to each demonstration's peak speed, in
        ``[0, 1)``. ``0`` keeps every sample.
    demos : list of ndarray of int
        Each demonstration's rows in time order.
    axis_extent : ndarray of shape (n_dims,), default=None
        Each axis's extent: the speeds are measured on the velocities divided
        by it, so that the threshold does not depend on which axis the
        motion's start lies along. ``None`` measures them as given.

    Returns
    -------
    keep : ndarray of bool of shape (n_samples,)

    Examples
    --------
    >>> import numpy as np
    >>> V = np.array([[0.0], [-0.4], [-1.5], [-2.0], [-1.0], [0.0]])
    >>> start_transient_mask(V, fraction=0.5, demos=[np.arange(6)]).tolist()
    [False, False, True, True, True, True]
    """
    speeds = _speeds(velocities, axis_extent)
    keep = np.ones(len(speeds), dtype=bool)
    if fraction <= 0:
        return keep
    for demo in demos:
        fast = speeds[demo] >= fraction * speeds[demo].max()
        keep[demo[:np.argmax(fast)]] = False  # a demonstration at rest keeps all
    return keep


# a demonstration whose first speed is at least this fraction of its peak starts
# in motion (0: every demonstration is taken to start from rest)
_IN_MOTION_FRACTION = 0.5


def starts_from_rest(velocities, demos, *, axis_extent=None, fraction=None):
    """Which demonstrations start from rest, and which in motion.

    A recorded demonstration starts from rest: the arm or the pen is still
    before the demonstrator moves it. A trajectory whose first speed is
    already ``fraction`` of its peak speed or more starts in motion: it was
    cut out of a running flow (a simulated system from scattered starts, a
    segment of a longer recording), and its first velocity says where the
    field goes at its start.

    Parameters
    ----------
    velocities : ndarray of shape (n_samples, n_dims)
    demos : list of ndarray of int
        Each demonstration's rows in time order.
    axis_extent : ndarray of shape (n_dims,), default=None
        Speeds are measured on the velocities divided by it (as in
        :func:`start_transient_mask`).
    fraction : float, default=None
        The threshold; ``None`` is ``0.5``, ``0`` takes every demonstration
        to start from rest.

    Returns
    -------
    at_rest : ndarray of bool of shape (n_demos,)

    Examples
    --------
    >>> import numpy as np
    >>> V = np.array([[0.0], [-1.0], [-2.0], [-2.0], [-1.5], [0.0]])
    >>> starts_from_rest(V, [np.arange(3), np.arange(3, 6)]).tolist()
    [True, False]
    """
    fraction = _IN_MOTION_FRACTION if fraction is None else fraction
    if fraction <= 0:
        return np.ones(len(demos), dtype=bool)
    speeds = _speeds(velocities, axis_extent)
    # a demonstration that never moves (peak 0) is at rest
    return np.array([len(demo) == 0 or speeds[demo].max() == 0
                     or speeds[demo[0]] < fraction * speeds[demo].max()
                     for demo in demos], dtype=bool)


# ... and their starts are scattered when the median distance between two starts
# is at least this fraction of the median distance from a start to the target
_SCATTERED_STARTS = 0.5


def flow_trajectories(X, velocities, demos, *, axis_extent=None, fraction=None):
    """Whether the demonstrations are trajectories of a running flow from scattered starts.

    True when there are at least two (fragments shorter than a tenth of the
    median demonstration, or of one sample, not counted), more than half of
    them start in motion
    (:func:`starts_from_rest`), and their starts are scattered: the median
    distance between two starts is at least half the median distance from a
    start to the target. Such data are samples of a field from starts all
    over the region rather than recordings of a skill along a route: the
    priors made for recordings (the tube, which pulls toward each route, and
    the lead-in, which continues a start from rest backward) only bend the
    field there, and are not used. Measured on the scattered-starts tuning
    set (``benchmarks/results/tuning/tune_in_motion.md``): the field's error
    on the data's box 0.322 -> 0.049. The starts' spread keeps recordings
    that began late apart: the starts of a LASA motion's demonstrations
    spread 0.21 of their distance to the target at most, those of the
    simulated arm's 0.18; of scattered trajectories 1.4-1.8.

    Parameters
    ----------
    X : ndarray of shape (n_samples, n_dims)
        Positions, the target at the origin, in coordinates where distances
        are the user's (isotropic).
    velocities : ndarray of shape (n_samples, n_dims)
    demos : list of ndarray of int
    axis_extent : ndarray of shape (n_dims,), default=None
    fraction : float, default=None
        As in :func:`starts_from_rest`.

    Returns
    -------
    flow : bool

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[2.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 2.0], [0.0, 1.0], [0.0, 0.0]])
    >>> V = np.array([[-2.0, 0], [-1.0, 0], [0, 0], [0, -2.0], [0, -1.5], [0, 0]])
    >>> flow_trajectories(X, V, [np.arange(3), np.arange(3, 6)])
    True
    >>> flow_trajectories(X, V, [np.arange(3)])  # one trajectory: no evidence
    False
    """
    # fragments (the pieces a chaining of shuffled rows could not place) do not vote
    lengths = np.array([len(demo) for demo in demos])
    demos = [demo for demo, n in zip(demos, lengths)
             if n >= 2 and n >= _FRAGMENT_FRACTION * np.median(lengths)]
    if len(demos) < 2:
        return False
    at_rest = starts_from_rest(velocities, demos, axis_extent=axis_extent, fraction=fraction)
    if np.sum(~at_rest) <= 0.5 * len(demos):
        return False
    starts = np.asarray(X, dtype=float)[[demo[0] for demo in demos]]
    reach = np.median(np.linalg.norm(starts, axis=1))
    return bool(reach > 0 and np.median(pdist(starts)) >= _SCATTERED_STARTS * reach)


def prior_samples(X, velocities, weights, demos, *, trim_start, lead_in, tube_width,
                  tube_gain, axis_extent=None, yield_to_data=True, flow=None):
    """The training samples of the certified fit: the demonstrations with their priors.

    Each demonstration's start transient is cut (:func:`start_transient_mask`;
    the kept samples keep the data term's total weight), its first stretch
    is reflected behind its start (:func:`lead_in_samples`, left out where
    another demonstration passes within ``tube_width``), and every sample,
    lead-in ones included, gets its corrective copies (:func:`corrective_samples`).
    Trajectories of a running flow (:func:`flow_trajectories`) get neither
    lead-in nor copies: there the data speak beside and behind each start.

    Parameters
    ----------
    X, velocities : ndarray of shape (n_samples, n_dims)
        Positions and velocities, in coordinates where distances are the
        user's (isotropic).
    weights : ndarray of shape (n_samples,)
    demos : list of ndarray of int
        Each demonstration's rows in time order
        (:func:`~plyds_sklearn._core._demonstrations.recover_demonstrations`).
    trim_start, lead_in, tube_width, tube_gain : float
        As the parameters of :class:`~plyds_sklearn.PolynomialDSRegressor`
        (``lead_in`` resolved).
    axis_extent : ndarray of shape (n_dims,), default=None
        Each axis's extent, by which the start trim's speeds are measured
        (:func:`start_transient_mask`); the lead-in and the tube act in the
        coordinates given.
    yield_to_data : bool, default=True
        Leave out the corrective samples that another demonstration's real
        samples contradict (``labels`` of :func:`corrective_samples`).
    flow : bool, default=None
        Whether the demonstrations are trajectories of a running flow (no
        tube, no lead-in); ``None`` reads it from the data
        (:func:`flow_trajectories`).

    Returns
    -------
    X, velocities : ndarray of shape (n_training, n_dims)
    weights : ndarray of shape (n_training,)

    Examples
    --------
    >>> import numpy as np
    >>> X = np.c_[np.linspace(1, 0, 11), np.zeros(11)]
    >>> V = np.c_[-np.ones(10), np.zeros(10)].tolist() + [[0.0, 0.0]]
    >>> Xp, Vp, wp = prior_samples(X, np.array(V), np.full(11, 1 / 11), [np.arange(11)],
    ...                            trim_start=0.0, lead_in=0.2, tube_width=0.05,
    ...                            tube_gain=6.0)
    >>> len(Xp), round(float(wp[:11].sum()), 12)  # 11 + 2 lead-in, each + 2 copies
    (37, 1.0)
    """
    if flow is None:
        flow = flow_trajectories(X, velocities, demos, axis_extent=axis_extent)
    if flow:
        lead_in = tube_width = 0.0  # the data speak beside and behind each start
    keep = start_transient_mask(velocities, fraction=trim_start, demos=demos,
                                axis_extent=axis_extent)
    if not np.all(keep):  # the kept samples keep the data term's total weight
        new_index = np.cumsum(keep) - 1
        demos = [new_index[demo[keep[demo]]] for demo in demos]
        X, velocities, weights = X[keep], velocities[keep], weights[keep] * (
            weights.sum() / weights[keep].sum())
    X_lead, V_lead, w_lead = lead_in_samples(X, velocities, weights, length=lead_in,
                                             demos=demos, clearance=tube_width)
    labels = np.empty(len(X), dtype=int)
    for label, demo in enumerate(demos):
        labels[demo] = label
    X, velocities = np.vstack([X, X_lead]), np.vstack([velocities, V_lead])
    weights = np.concatenate([weights, w_lead])
    # a lead-in sample belongs to no recorded demonstration: real samples yield to none
    labels = np.concatenate([labels, np.full(len(X_lead), -1)])
    X_tube, V_tube, w_tube = corrective_samples(
        X, velocities, weights, width=tube_width, gain=tube_gain,
        labels=labels if yield_to_data else None)
    return (np.vstack([X, X_tube]), np.vstack([velocities, V_tube]),
            np.concatenate([weights, w_tube]))


def training_samples(Z, Zdot, weights, demos, *, axis_ratio, tube_width, tube_gain,
                     lead_in, trim_start, flow=None):
    """The samples a certified fit is given: the demonstrations with their priors.

    The data come and go in per-axis coordinates (each axis scaled to its
    extent, ``z = u / axis_ratio``); the priors act in the user's geometry,
    ``u`` (:func:`prior_samples`), the start trim's threshold on the speeds
    per axis extent (``benchmarks/results/tuning/tune_trim_start.md``).

    Parameters
    ----------
    Z, Zdot : ndarray of shape (n_samples, n_dims)
        Positions and velocities in per-axis coordinates.
    weights : ndarray of shape (n_samples,)
    demos : list of ndarray of int
        Each demonstration's rows in time order.
    axis_ratio : ndarray of shape (n_dims,)
        Each axis's extent relative to the largest
        (:func:`~._scales.axis_ratios`).
    tube_width, tube_gain, trim_start : float
        As the parameters of :class:`~plyds_sklearn.PolynomialDSRegressor`.
    lead_in : float or "auto"
        ``"auto"`` is :func:`default_lead_in` of the dimension.
    flow : bool, default=None
        As in :func:`prior_samples`.

    Returns
    -------
    Z, Zdot : ndarray of shape (n_training, n_dims)
        Per-axis coordinates.
    weights : ndarray of shape (n_training,)
    """
    if isinstance(lead_in, str):  # "auto"
        lead_in = default_lead_in(Z.shape[1])
    X, V, w = prior_samples(Z * axis_ratio, Zdot * axis_ratio, weights, demos,
                            trim_start=trim_start, lead_in=lead_in, tube_width=tube_width,
                            tube_gain=tube_gain, axis_extent=axis_ratio, flow=flow)
    return X / axis_ratio, V / axis_ratio, w
