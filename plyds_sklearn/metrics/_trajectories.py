"""Errors of rollouts against demonstrations, and the stability rate."""

import numpy as np

from ..utils._sklearn import check_is_fitted

__all__ = [
    "split_demonstrations",
    "dtw_distance",
    "swept_error_area",
    "final_point_error",
    "reproduction_errors",
    "stability_rate",
    "make_rollout_scorer",
    "make_stability_scorer",
]


def split_demonstrations(X, *, jump_factor=20.0):
    """Index arrays of the demonstrations concatenated in ``X``.

    A new demonstration starts where consecutive positions jump by more than
    ``jump_factor`` times the median step (demonstrations are dense in time,
    and each ends at the attractor while the next starts far from it).

    Parameters
    ----------
    X : array-like of shape (n_samples, n_dims)
    jump_factor : float, default=20.0

    Returns
    -------
    demos : list of ndarray of int

    Examples
    --------
    >>> X = [[0.0], [0.1], [0.2], [5.0], [5.1]]
    >>> [d.tolist() for d in split_demonstrations(X)]
    [[0, 1, 2], [3, 4]]
    """
    X = np.asarray(X, dtype=float)
    steps = np.linalg.norm(np.diff(X, axis=0), axis=1)
    if steps.size == 0:
        return [np.arange(len(X))]
    typical = np.median(steps[steps > 0]) if np.any(steps > 0) else 1.0
    starts = np.flatnonzero(steps > jump_factor * typical) + 1
    return np.split(np.arange(len(X)), starts)


def _subsample(curve, max_points):
    if len(curve) <= max_points:
        return curve
    return curve[np.linspace(0, len(curve) - 1, max_points).round().astype(int)]


def dtw_distance(path, reference, *, max_points=200):
    """Dynamic time warping distance between a rollout and a demonstration.

    Computed by :func:`similaritymeasures.dtw` (Euclidean point distance) on
    both curves evenly subsampled to at most ``max_points`` points (DTW costs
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
    import similaritymeasures

    path = _subsample(np.asarray(path, dtype=float), max_points)
    reference = _subsample(np.asarray(reference, dtype=float), max_points)
    return float(similaritymeasures.dtw(path, reference)[0])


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


def reproduction_errors(estimator, demos, *, dt, max_points=200):
    """DTW, SEA and final-point error of rollouts from each demonstration's start.

    Each rollout starts at the demonstration's first point and runs for as
    many steps of ``dt`` as the demonstration has samples.

    Parameters
    ----------
    estimator : fitted estimator with ``rollout`` and ``attractor_``
    demos : list of array-like of shape (n_points_i, n_dims)
        Demonstrated positions, sampled every ``dt``.
    dt : float
    max_points : int, default=200
        Subsampling of the DTW.

    Returns
    -------
    errors : dict of ndarray of shape (n_demos,)
        ``"dtw"``, ``"sea"`` and ``"final_error"``.

    Examples
    --------
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> from plyds_sklearn.metrics import reproduction_errors
    >>> sine = load_lasa("Sine")
    >>> model = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target)
    >>> errors = reproduction_errors(model, [d.pos for d in sine.demos], dt=sine.dt)
    >>> sorted(errors), errors["dtw"].shape
    (['dtw', 'final_error', 'sea'], (7,))
    """
    check_is_fitted(estimator)
    out = {"dtw": [], "sea": [], "final_error": []}
    for demo in demos:
        demo = np.asarray(demo, dtype=float)
        path = estimator.rollout(demo[:1], dt=dt, n_steps=len(demo) - 1)[0]
        out["dtw"].append(dtw_distance(path, demo, max_points=max_points))
        out["sea"].append(swept_error_area(path, demo))
        out["final_error"].append(float(np.linalg.norm(path[-1] - estimator.attractor_)))
    return {key: np.asarray(value) for key, value in out.items()}


def stability_rate(estimator, X, *, factor=3.0, n_starts=200, duration=None, dt=None,
                   tol=None, random_state=None):
    """Fraction of random starts whose rollouts reach the attractor.

    Starts are uniform in a box ``factor`` times the range of ``X`` (same
    centre). A rollout reaches the attractor when it ends within ``tol`` of
    it.

    Parameters
    ----------
    estimator : fitted estimator with ``rollout``, ``attractor_``, ``scale_``
        and ``max_demo_speed_``
    X : array-like of shape (n_samples, n_dims)
        Positions whose range defines the box.
    factor : float, default=3.0
    n_starts : int, default=200
    duration : float, default=None
        Rollout time; None means 20 times the time to cross the box at the
        fastest demonstrated speed.
    dt : float, default=None
        Time step; None means ``duration / 2000``.
    tol : float, default=None
        Radius around the attractor; None means 1% of ``estimator.scale_``.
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
    if duration is None:
        duration = 20.0 * 2 * np.linalg.norm(half) / estimator.max_demo_speed_
    if dt is None:
        dt = duration / 2000
    if tol is None:
        tol = 0.01 * estimator.scale_
    with np.errstate(all="ignore"):
        paths = estimator.rollout(starts, dt=dt, n_steps=int(np.ceil(duration / dt)))
    errors = final_point_error(paths, estimator.attractor_)
    return float(np.mean(errors < tol))  # NaN (diverged) counts as a failure


def make_rollout_scorer(metric, *, dt, max_points=200):
    """A scorer (for ``scoring=``) of rollout errors on the held-out demonstrations.

    The held-out ``X`` is split into demonstrations by
    :func:`split_demonstrations`; the score is minus the mean ``metric``
    (``"dtw"``, ``"sea"`` or ``"final_error"``) over them.

    Parameters
    ----------
    metric : {"dtw", "sea", "final_error"}
    dt : float
        Sampling time of the demonstrations.
    max_points : int, default=200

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
    ...                          scoring=make_rollout_scorer("final_error", dt=sine.dt))
    >>> bool(all(scores > -1.0))  # every held-out rollout ends within 1 mm
    True
    """
    if metric not in ("dtw", "sea", "final_error"):
        raise ValueError(f"metric must be 'dtw', 'sea' or 'final_error'; got {metric!r}.")

    def scorer(estimator, X, y=None):
        estimator = getattr(estimator, "best_estimator_", estimator)  # a search
        X = np.asarray(X, dtype=float)
        demos = [X[idx] for idx in split_demonstrations(X)]
        errors = reproduction_errors(estimator, demos, dt=dt, max_points=max_points)
        return -float(np.mean(errors[metric]))

    scorer.__name__ = f"neg_{metric}"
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
