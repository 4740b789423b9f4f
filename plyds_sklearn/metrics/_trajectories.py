"""Errors of rollouts against demonstrations, and the stability rate."""

import threading
import weakref

import numpy as np

from .._core import _dtw
from .._core._dtw import path_length
from .._core._demonstrations import interval_moments, recover_demonstrations, split_at_jumps
from ..orientation._metrics import ORIENTATION_METRICS, orientation_errors
from ..orientation._quaternion import quaternion_state_derivative
from ..utils._sklearn import check_is_fitted

__all__ = [
    "split_demonstrations",
    "sample_interval",
    "dtw_distance",
    "swept_error_area",
    "final_point_error",
    "path_length",
    "reproduction_errors",
    "rollout_mse",
    "stability_rate",
    "make_rollout_scorer",
    "make_stability_scorer",
]


def split_demonstrations(X, *, jump_factor=20.0):
    """Index arrays of the demonstrations concatenated in ``X`` in time order.

    A new demonstration starts where consecutive positions jump by more than
    ``jump_factor`` times the median step
    (:func:`~plyds_sklearn._core._demonstrations.split_at_jumps`; with the
    velocities and for rows in any order,
    :func:`~plyds_sklearn._core._demonstrations.recover_demonstrations`).

    Examples
    --------
    >>> X = [[0.0], [0.1], [0.2], [5.0], [5.1]]
    >>> [d.tolist() for d in split_demonstrations(X)]
    [[0, 1, 2], [3, 4]]
    """
    return split_at_jumps(X, jump_factor=jump_factor)


def sample_interval(X, velocities):
    """The time between consecutive samples of one demonstration, from its data.

    Consecutive samples of a demonstration are ``dt`` apart in time, so
    ``x_{k+1} - x_k = dt (v_k + v_{k+1}) / 2`` to second order; the estimate
    is the least-squares ``dt`` over all its steps, which the fast stretches
    dominate (at rest both sides are noise). Demonstrations of one data set
    need not share it: LASA's differ from their motion's stored step by up to
    23% (CShape's by 1.57x from one to another). Measured
    against the recorded times: within 0.09% on every LASA demonstration,
    0.1% on the simulated arm's (0.5 mm of noise).

    Parameters
    ----------
    X, velocities : array-like of shape (n_samples, n_dims)
        One demonstration, in time order.

    Returns
    -------
    dt : float

    Raises
    ------
    ValueError
        If the demonstration does not move.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn.metrics import sample_interval
    >>> t = np.arange(0, 2, 0.01)[:, None]
    >>> X, V = np.hstack([np.cos(t), np.sin(t)]), np.hstack([-np.sin(t), np.cos(t)])
    >>> round(sample_interval(X, V), 6)
    0.01
    """
    along, power = interval_moments(X, velocities)
    if not power > 0:
        raise ValueError("cannot estimate the time step: the demonstration does not move.")
    return along / power


def dtw_distance(path, reference, *, max_points=200):
    """Dynamic time warping distance between a rollout and a demonstration.

    The cumulative cost of the best monotone matching with Euclidean point
    distances (as :func:`similaritymeasures.dtw`, to rounding), on both
    curves evenly subsampled to at most ``max_points`` points (DTW costs
    ``O(len(path) * len(reference))``).

    Parameters
    ----------
    path, reference : array-like of shape (n_points, n_dims)
    max_points : int, default=200

    Returns
    -------
    distance : float
        Sum of matched point distances (units of the positions).

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn.metrics import dtw_distance
    >>> line = np.column_stack([np.linspace(0, 1, 50), np.zeros(50)])
    >>> dtw_distance(line, line), round(dtw_distance(line + [0, 0.1], line), 6)
    (0.0, 5.0)
    """
    return _dtw.dtw_distance(path, reference, max_points)


def relative_dtw_distance(path, reference, *, max_points=200):
    """:func:`dtw_distance` as a fraction of the demonstration's length.

    The DTW distance divided by the number of reference points it matched
    (at most ``max_points``) and by the reference's :func:`path_length`: the
    mean matched distance relative to the motion's length, comparable across
    motions and units.

    Parameters
    ----------
    path, reference : array-like of shape (n_points, n_dims)
    max_points : int, default=200

    Returns
    -------
    distance : float

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn.metrics import relative_dtw_distance
    >>> line = np.column_stack([np.linspace(0, 1, 50), np.zeros(50)])
    >>> round(relative_dtw_distance(line + [0, 0.1], line), 6)
    0.1
    """
    return _dtw.relative_dtw(path, reference, max_points)


def _triangle_areas(a, b, c):
    # |(b - a) x (c - a)| / 2 in any dimension, through the Gram determinant
    u, v = b - a, c - a
    uu, vv, uv = np.sum(u * u, axis=-1), np.sum(v * v, axis=-1), np.sum(u * v, axis=-1)
    return 0.5 * np.sqrt(np.maximum(uu * vv - uv**2, 0.0))


def swept_error_area(path, reference):
    """Swept error area (SEA) between time-aligned rollout and demonstration.

    The sum over time steps of the area of the quadrilateral
    ``(reference_t, reference_t+1, path_t+1, path_t)``, split into two
    triangles (ds-opt's definition; valid in any dimension). Both curves must
    be sampled at the same times.

    Parameters
    ----------
    path, reference : array-like of shape (n_points, n_dims)

    Returns
    -------
    area : float
        Units of the positions squared.

    Examples
    --------
    A path 1 above a straight demonstration of length 2 sweeps an area of 2:

    >>> import numpy as np
    >>> from plyds_sklearn.metrics import swept_error_area
    >>> reference = np.column_stack([np.linspace(0, 2, 11), np.zeros(11)])
    >>> round(swept_error_area(reference + [0, 1], reference), 10)
    2.0
    """
    path = np.asarray(path, dtype=float)
    reference = np.asarray(reference, dtype=float)
    if path.shape != reference.shape:
        raise ValueError(
            "swept_error_area needs time-aligned curves of the same shape; got "
            f"{path.shape} and {reference.shape}."
        )
    r0, r1, p0, p1 = reference[:-1], reference[1:], path[:-1], path[1:]
    return float(np.sum(_triangle_areas(r0, r1, p1) + _triangle_areas(r0, p1, p0)))


def final_point_error(paths, target):
    """Distance of each rollout's last point to the target.

    Parameters
    ----------
    paths : array-like of shape (n_paths, n_steps, n_dims)
    target : array-like of shape (n_dims,)

    Returns
    -------
    errors : ndarray of shape (n_paths,)

    Examples
    --------
    >>> from plyds_sklearn.metrics import final_point_error
    >>> final_point_error([[[5.0, 5.0], [3.0, 4.0]]], [0.0, 0.0])
    array([5.])
    """
    paths = np.asarray(paths, dtype=float)
    return np.linalg.norm(paths[:, -1] - np.asarray(target, dtype=float), axis=1)


def rollout_mse(path, reference):
    """The paper's rollout reproduction MSE: ``1/(2N) sum_t |path_t - reference_t|^2``.

    The rollout and the demonstration are aligned by time: ``path`` must be
    sampled at the demonstration's times from its first point on, and only
    its first ``N = len(reference)`` points are compared (a longer rollout's
    tail, the approach to the target, is left to DTW). The factor 1/2
    follows the paper's velocity MSE.

    Parameters
    ----------
    path : array-like of shape (n_points, n_dims), n_points >= N
    reference : array-like of shape (N, n_dims)

    Returns
    -------
    mse : float
        Units of the positions squared.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn.metrics import rollout_mse
    >>> reference = np.zeros((10, 2))
    >>> rollout_mse(np.ones((15, 2)), reference)  # |(1, 1)|^2 / 2
    1.0
    """
    path = np.asarray(path, dtype=float)
    reference = np.asarray(reference, dtype=float)
    if path.shape[0] < reference.shape[0] or path.shape[1:] != reference.shape[1:]:
        raise ValueError(
            "rollout_mse needs a rollout at least as long as the demonstration, in the "
            f"same dimension; got {path.shape} and {reference.shape}."
        )
    error = path[: len(reference)] - reference
    return 0.5 * float(np.mean(np.sum(error**2, axis=1)))


ROLLOUT_METRICS = ("dtw", "relative_dtw", "mse", "sea", "final_error")


def reproduction_errors(estimator, demos, *, dt, horizon=2.0, max_points=200):
    """Every rollout metric of an estimator on demonstrations, from one set of rollouts.

    One rollout per demonstration, from its first point, with the
    demonstration's time step ``dt`` for ``horizon`` times its duration (all
    starts of equal length integrated at once). Against each demonstration:

    - ``"dtw"``: :func:`dtw_distance` of the whole rollout and the
      demonstration, both subsampled to ``max_points`` points;
    - ``"relative_dtw"``: :func:`relative_dtw_distance`, that divided by the
      points matched and by the demonstration's :func:`path_length` (a mean
      matched distance as a fraction of the motion's length);
    - ``"mse"``: :func:`rollout_mse`, time-aligned over the demonstration's
      duration (the paper's Table 1 metric);
    - ``"sea"``: :func:`swept_error_area` over the demonstration's duration;
    - ``"final_error"``: distance of the rollout's last point (at
      ``horizon`` times the duration) to the attractor.

    Parameters
    ----------
    estimator : fitted estimator with ``rollout`` and ``attractor_``
    demos : list of array-like of shape (n_points_i, n_dims)
        Demonstrated positions, sampled every ``dt``.
    dt : float or array-like of shape (n_demos,)
        Time between samples, one for all demonstrations or one each (they
        may differ: :func:`sample_interval` estimates it from a
        demonstration's positions and velocities). Each rollout uses its
        demonstration's, so that time alignment and duration are its own.
    horizon : float, default=2.0
        Length of each rollout as a multiple of its demonstration's duration,
        at least 1: ``ceil(horizon * (n_points_i - 1))`` steps of its ``dt``.
    max_points : int, default=200
        Subsampling of the DTW.

    Returns
    -------
    errors : dict of ndarray of shape (n_demos,)
        One entry per name in ``ROLLOUT_METRICS``, and ``"paths"``, the
        rollouts (a list of arrays).

    Examples
    --------
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> from plyds_sklearn.metrics import reproduction_errors
    >>> sine = load_lasa("Sine")
    >>> model = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target)
    >>> errors = reproduction_errors(model, [d.pos for d in sine.demos], dt=sine.dt)
    >>> sorted(errors), errors["dtw"].shape
    (['dtw', 'final_error', 'mse', 'paths', 'relative_dtw', 'sea'], (7,))
    """
    check_is_fitted(estimator)
    if not horizon >= 1:
        raise ValueError(f"horizon must be at least 1 (the demonstration's duration); "
                         f"got {horizon!r}.")
    demos = [np.asarray(demo, dtype=float) for demo in demos]
    steps = np.asarray(dt, dtype=float)
    if steps.ndim > 1 or (steps.ndim == 1 and len(steps) != len(demos)):
        raise ValueError(f"dt must be one time step or one per demonstration ({len(demos)}); "
                         f"got shape {steps.shape}.")
    steps = np.broadcast_to(steps, (len(demos),))
    lengths = np.array([len(demo) for demo in demos])
    paths = [None] * len(demos)
    # starts of equal length and time step in one rollout
    for n_points, step in dict.fromkeys(zip(lengths.tolist(), steps.tolist())):
        same = np.flatnonzero((lengths == n_points) & (steps == step))
        n_steps = int(np.ceil(horizon * (n_points - 1)))
        rolled = estimator.rollout(np.stack([demos[i][0] for i in same]), dt=step,
                                   n_steps=max(n_steps, 1))
        for i, path in zip(same, rolled):
            paths[i] = path
    columns = getattr(estimator, "_orientation_columns", None)
    if columns is None:
        errors = _position_errors(paths, demos, estimator.attractor_, max_points)
    else:  # the position columns as positions, the quaternion's by angles
        quaternion = columns[0]
        position = np.delete(np.arange(demos[0].shape[1]),
                             np.arange(demos[0].shape[1])[quaternion])
        errors = {} if len(position) == 0 else _position_errors(
            [path[:, position] for path in paths], [demo[:, position] for demo in demos],
            estimator.attractor_[position], max_points)
        errors.update(orientation_errors(
            [path[:, quaternion] for path in paths], [demo[:, quaternion] for demo in demos],
            estimator.attractor_[quaternion], max_points=max_points))
    errors["paths"] = paths
    return errors


def _position_errors(paths, demos, attractor, max_points):
    out = {name: [] for name in ROLLOUT_METRICS}
    for path, demo in zip(paths, demos):
        dtw = dtw_distance(path, demo, max_points=max_points)
        aligned = path[: len(demo)]
        out["dtw"].append(dtw)
        out["relative_dtw"].append(dtw / _dtw.dtw_scale(demo, max_points))
        out["mse"].append(rollout_mse(path, demo))
        out["sea"].append(swept_error_area(aligned, demo))
        out["final_error"].append(float(np.linalg.norm(path[-1] - attractor)))
    return {key: np.asarray(value) for key, value in out.items()}


def stability_rate(estimator, X, *, factor=3.0, n_starts=200, n_steps=None, dt=None,
                   target_radius=None, random_state=None):
    """Fraction of random starts whose rollouts reach the attractor.

    Starts are uniform in a box ``factor`` times the range of ``X`` (same
    centre). A rollout reaches the attractor when it ends within
    ``target_radius`` of it. By default the rollouts last ``T``, 20 times the
    time to cross the box (its diagonal) at the fastest demonstrated speed,
    in about 2000 steps.

    Parameters
    ----------
    estimator : fitted estimator with ``rollout``, ``attractor_``, ``scale_``
        and ``max_demo_speed_``
    X : array-like of shape (n_samples, n_dims)
        Positions whose range defines the box.
    factor : float, default=3.0
    n_starts : int, default=200
    n_steps : int, default=None
        Number of steps of each rollout; None means enough steps of ``dt``
        to last ``T``, ``ceil(T / dt)`` (2000, or 2001 where ``T / dt``
        rounds up, when ``dt`` is None too).
    dt : float, default=None
        Time step; None means ``T / n_steps`` (``T / 2000`` when ``n_steps``
        is None too).
    target_radius : float, default=None
        Distance to the attractor (units of ``X``) that counts as arrived;
        None means 1% of ``estimator.scale_``.
    random_state : int, RandomState instance or None, default=None

    Returns
    -------
    rate : float in [0, 1]

    Examples
    --------
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> from plyds_sklearn.metrics import stability_rate
    >>> sine = load_lasa("Sine")
    >>> model = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target)
    >>> stability_rate(model, sine.data, n_starts=20, random_state=0)
    1.0
    """
    check_is_fitted(estimator)
    X = np.asarray(X, dtype=float)
    rng = np.random.default_rng(random_state)
    low, high = X.min(axis=0), X.max(axis=0)
    center, half = (low + high) / 2, factor * np.maximum(high - low, 1e-12) / 2
    starts = rng.uniform(center - half, center + half, size=(n_starts, X.shape[1]))
    # T: 20 times the time to cross the box at the fastest demonstrated speed
    length = 20.0 * 2 * np.linalg.norm(half) / estimator.max_demo_speed_
    if dt is None:
        dt = length / (2000 if n_steps is None else n_steps)
    if n_steps is None:
        n_steps = int(np.ceil(length / dt))
    if target_radius is None:
        target_radius = 0.01 * estimator.scale_
    with np.errstate(all="ignore"):
        paths = estimator.rollout(starts, dt=dt, n_steps=n_steps)
    errors = final_point_error(paths, estimator.attractor_)
    return float(np.mean(errors < target_radius))  # NaN (diverged) counts as a failure


def _fitted_state(estimator):
    """The values of an estimator's fitted attributes (``name_``): a new fit
    assigns new objects, so a refit of the same estimator is told apart."""
    return tuple(value for name, value in sorted(getattr(estimator, "__dict__", {}).items())
                 if name.endswith("_") and not name.startswith("_"))


class _LastRollouts(threading.local):
    """The rollout errors of the last (estimator, data) scored in this thread,
    so that several rollout scorers of one ``scoring`` dict roll out once.

    One entry per thread (``threading.local``): scorers called side by side in
    threads (``cross_validate(..., n_jobs=2)`` with joblib's threading backend)
    each see their own last rollouts and never another thread's. A scoring
    dict's scorers run one after another in one thread, so they still share.
    The entry is told apart by the estimator object and its fitted attributes
    (a refit assigns new ones; an attribute changed in place is not seen), the
    data and the rollout settings.
    """

    def __init__(self):
        self._entry = None  # (estimator weakref, fitted state, key, errors)

    def errors(self, estimator, X, y, *, dt, horizon, max_points):
        X = np.ascontiguousarray(X, dtype=float)
        points, derivative = X, y
        columns = getattr(estimator, "_orientation_columns", None)
        if y is not None:  # rows in any order: the velocities tell the time order
            y = np.ascontiguousarray(y, dtype=float)
            if columns is not None:  # quaternions: one hemisphere, qdot from W
                points, derivative = quaternion_state_derivative(X, y, *columns)
            else:
                derivative = y
            demos = recover_demonstrations(points, derivative)[0]
        else:
            demos = split_demonstrations(X)
        if isinstance(dt, str):  # "infer": each demonstration's own
            if y is None:
                raise ValueError("a rollout scorer with dt='infer' needs the velocities y "
                                 "of the demonstrations it scores.")
            dt = tuple(sample_interval(points[idx], derivative[idx]) for idx in demos)
        key = (hash(X.tobytes()), X.shape, None if y is None else hash(y.tobytes()), dt,
               horizon, max_points)
        state = _fitted_state(estimator)
        entry = self._entry
        if (entry is not None and entry[0]() is estimator and entry[2] == key
                and len(entry[1]) == len(state)
                and all(a is b for a, b in zip(entry[1], state))):
            return entry[3]
        errors = reproduction_errors(estimator, [points[idx] for idx in demos], dt=dt,
                                     horizon=horizon, max_points=max_points)
        # the fitted values themselves are held: `is` cannot match a recycled object
        self._entry = (weakref.ref(estimator), state, key, errors)
        return errors


_LAST_ROLLOUTS = _LastRollouts()


def make_rollout_scorer(metric, *, dt="infer", horizon=2.0, max_points=200,
                        aggregate="mean"):
    """A scorer (for ``scoring=``) of rollout errors on the held-out demonstrations.

    The held-out ``X`` is split into demonstrations by
    :func:`split_demonstrations`; the score is minus the mean (or the
    largest) ``metric`` over them (see :func:`reproduction_errors`). Scorers of several metrics
    used together (a ``scoring`` dict) share one set of rollouts: the last
    estimator and data scored in each thread are remembered (a refit
    rolls out anew).

    Parameters
    ----------
    metric : {"dtw", "relative_dtw", "mse", "sea", "final_error"}
    dt : float or "infer", default="infer"
        Time between samples of the held-out demonstrations. ``"infer"``:
        each demonstration's own, :func:`sample_interval` of its positions
        ``X`` and velocities ``y`` (demonstrations of one data set differ:
        LASA's by up to 23% from their motion's step, and one common value would
        misalign the time-aligned ``"mse"`` and cut some rollouts short).
    horizon : float, default=2.0
        Length of each rollout as a multiple of its demonstration's duration
        (see :func:`reproduction_errors`).
    max_points : int, default=200
    aggregate : {"mean", "max"}, default="mean"
        How the demonstrations' errors make one score: their mean, or the
        worst of them (e.g. ``"final_error"`` with ``"max"``: whether every
        held-out rollout reaches the target).

    Returns
    -------
    scorer : callable ``scorer(estimator, X, y) -> float``

    Examples
    --------
    >>> from sklearn.model_selection import GroupKFold, cross_val_score
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> from plyds_sklearn.metrics import make_rollout_scorer
    >>> sine = load_lasa("Sine", n_demos=3)
    >>> scores = cross_val_score(PolynomialDSRegressor(alpha=2), sine.data, sine.target,
    ...                          groups=sine.groups, cv=GroupKFold(3),
    ...                          scoring=make_rollout_scorer("final_error"))
    >>> bool(all(scores > -1.0))  # every held-out rollout ends within 1 mm
    True
    """
    metrics = ROLLOUT_METRICS + ORIENTATION_METRICS
    if metric not in metrics:
        raise ValueError(f"metric must be one of {', '.join(map(repr, metrics))}; "
                         f"got {metric!r}.")
    if isinstance(dt, str) and dt != "infer":
        raise ValueError(f"dt must be a positive number or 'infer'; got {dt!r}.")
    reducers = {"mean": np.mean, "max": np.max}
    if aggregate not in reducers:
        raise ValueError(f"aggregate must be 'mean' or 'max'; got {aggregate!r}.")
    reduce = reducers[aggregate]

    def scorer(estimator, X, y=None):
        estimator = getattr(estimator, "best_estimator_", estimator)  # a search
        errors = _LAST_ROLLOUTS.errors(estimator, X, y, dt=dt, horizon=horizon,
                                       max_points=max_points)
        if metric not in errors:
            raise ValueError(f"the rollout metric {metric!r} does not apply to a "
                             f"{type(estimator).__name__}; its metrics are "
                             f"{', '.join(sorted(set(errors) - {'paths'}))}.")
        return -float(reduce(errors[metric]))

    scorer.__name__ = f"neg_{metric}" if aggregate == "mean" else f"neg_max_{metric}"
    return scorer


def make_stability_scorer(*, factor=3.0, n_starts=200, random_state=0):
    """A scorer (for ``scoring=``) of :func:`stability_rate` on the box of ``X``.

    Parameters
    ----------
    factor : float, default=3.0
        Size of the box of random starts, relative to the range of ``X``.
    n_starts : int, default=200
    random_state : int, default=0

    Returns
    -------
    scorer : callable ``scorer(estimator, X, y) -> float`` (higher is better)

    Examples
    --------
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> from plyds_sklearn.metrics import make_stability_scorer
    >>> sine = load_lasa("Sine")
    >>> model = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target)
    >>> make_stability_scorer(n_starts=20)(model, sine.data)
    1.0
    """

    def scorer(estimator, X, y=None):
        estimator = getattr(estimator, "best_estimator_", estimator)  # a search
        return stability_rate(estimator, X, factor=factor, n_starts=n_starts,
                              random_state=random_state)

    scorer.__name__ = "stability_rate"
    return scorer
