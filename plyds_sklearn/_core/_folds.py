"""Cross-validation folds over whole demonstrations (pure functions).

A demonstration's samples are dense in time and strongly correlated:
held-out error means something only for held-out *demonstrations*. With a
single demonstration there is nothing else to hold out, so it is cut into
contiguous blocks (segments of the motion), and a fold holds one segment
out: the field must bridge it from its neighbours.
"""

import numpy as np
from sklearn.model_selection import GroupKFold, check_cv

from ._demonstrations import demonstration_labels, interval_moments, recover_demonstrations

__all__ = ["demonstration_groups", "demonstration_folds", "pooled_sample_interval",
           "rank_prior_settings"]

# rank_prior_settings: the relative gain in held-out rollout error another
# setting must exceed to replace the default priors (see tune_prior_margin.md)
PRIOR_MARGIN = 0.25


def demonstration_groups(X, y, groups=None, *, n_blocks=5):
    """The demonstration of each sample, or contiguous blocks of a single one.

    Parameters
    ----------
    X, y : ndarray of shape (n_samples, n_dims)
        Positions and velocities, rows in any order.
    groups : array-like of shape (n_samples,), default=None
        Demonstration labels. ``None`` finds the demonstrations in the data
        (:func:`~plyds_sklearn._core._demonstrations.recover_demonstrations`).
    n_blocks : int, default=5
        With a single demonstration, the number of contiguous blocks (of
        equal numbers of samples, in time order) it is cut into.

    Returns
    -------
    labels : ndarray of int, shape (n_samples,)
    single : bool
        True when the labels are blocks of one demonstration.

    Examples
    --------
    >>> import numpy as np
    >>> X = np.r_[np.linspace(5, 0, 50), np.linspace(6, 0, 50)][:, None]
    >>> y = np.r_[np.full(50, -5 / 49), np.full(50, -6 / 49)][:, None]
    >>> labels, single = demonstration_groups(X, y)
    >>> labels.tolist() == [0] * 50 + [1] * 50, single
    (True, False)
    >>> labels, single = demonstration_groups(X[:10], y[:10], n_blocks=2)
    >>> labels.tolist(), single
    ([0, 0, 0, 0, 0, 1, 1, 1, 1, 1], True)
    """
    n_samples = len(X)
    demos, _ = recover_demonstrations(X, y, groups)
    labels = demonstration_labels(demos, n_samples)
    if labels.max() > 0:
        return labels, False
    if n_samples < 2 * n_blocks:
        raise ValueError(
            f"a single demonstration of {n_samples} samples is too short to cut "
            f"into {n_blocks} blocks for cross-validation."
        )
    blocks = np.empty(n_samples, dtype=int)
    blocks[demos[0]] = np.arange(n_samples) * n_blocks // n_samples
    return blocks, True


def demonstration_folds(X, y, labels, cv):
    """Train/test index pairs from ``cv`` over demonstration labels.

    Parameters
    ----------
    X, y : ndarray of shape (n_samples, n_dims)
    labels : ndarray of shape (n_samples,)
        From :func:`demonstration_groups`.
    cv : int, cross-validation generator or iterable
        An int is the number of folds of a :class:`~sklearn.model_selection.GroupKFold`
        over the labels (at most one fold per label); anything else goes
        through :func:`sklearn.model_selection.check_cv` and is split with
        ``groups=labels``.

    Returns
    -------
    folds : list of (ndarray, ndarray)
    """
    n_labels = int(labels.max()) + 1
    if n_labels < 2:
        raise ValueError("cross-validation needs at least two demonstrations or blocks.")
    if isinstance(cv, (int, np.integer)):
        if cv < 2:
            raise ValueError(f"cv must be at least 2 folds; got {cv}.")
        cv = GroupKFold(n_splits=min(int(cv), n_labels))
    splitter = check_cv(cv)
    return [(np.asarray(train), np.asarray(test))
            for train, test in splitter.split(X, y, groups=labels)]


def pooled_sample_interval(X, y, labels):
    """The typical time step of demonstrations, from their positions and velocities.

    :func:`~plyds_sklearn.metrics.sample_interval`'s least-squares estimate
    (which is of one demonstration) with the steps of every demonstration
    pooled into one estimate (steps across two demonstrations left out).

    Parameters
    ----------
    X, y : ndarray of shape (n_samples, n_dims)
        Positions and velocities, each demonstration in time order.
    labels : ndarray of shape (n_samples,)
        Demonstration of each sample (from :func:`demonstration_groups`).

    Returns
    -------
    dt : float

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 2, 0.01)[:, None]
    >>> X, y = np.hstack([np.cos(t), np.sin(t)]), np.hstack([-np.sin(t), np.cos(t)])
    >>> round(pooled_sample_interval(X, y, np.zeros(len(t), dtype=int)), 6)
    0.01
    """
    demos, _ = recover_demonstrations(X, y, labels)
    moments = np.array([interval_moments(X[demo], y[demo])
                        for demo in demos]).reshape(-1, 2).sum(axis=0)
    if not moments[1] > 0:
        raise ValueError("cannot estimate the time step: the demonstrations do not move.")
    return float(moments[0] / moments[1])


def rank_prior_settings(fold_errors, reference=None, *, margin=PRIOR_MARGIN):
    """Prior settings in the order a search prefers them, by held-out rollout errors.

    The estimator's default priors are the reference: another setting
    replaces it only where its mean error is lower by more than ``margin``
    (relative) *and* by more than one standard error of the paired
    difference over the folds (``mean(d) + std(d) / sqrt(k) < 0``, ``d``
    the fold-by-fold differences, ``k`` folds: the one-standard-error
    rule). Among the settings that do, and the reference, the lowest mean
    error is chosen. The held-out demonstrations start among the training
    ones, so a small gain on them says little of starts beside and behind
    the demonstrations, where the priors' worth lies: a difference within
    the margin or the folds' noise keeps the priors.

    Parameters
    ----------
    fold_errors : dict of hashable to ndarray of shape (n_splits,)
        Each setting's rollout error on each fold (lower is better).
    reference : hashable, default=None
        The setting kept within the margin and the noise; ``None`` (or one
        not in ``fold_errors``) orders by mean error alone.
    margin : float, default=0.25
        The relative improvement over the reference's mean error that
        another setting must exceed.

    Returns
    -------
    settings : list
        The chosen setting first, then the others by mean error.

    Examples
    --------
    >>> import numpy as np
    >>> errors = {"priors": np.array([1.0, 1.2, 0.9]), "none": np.array([0.9, 1.3, 0.8])}
    >>> rank_prior_settings(errors, reference="priors")  # within the noise
    ['priors', 'none']
    >>> errors["none"] = np.array([0.5, 0.6, 0.4])  # consistently better
    >>> rank_prior_settings(errors, reference="priors")
    ['none', 'priors']
    >>> errors["none"] = np.array([0.9, 1.1, 0.8])  # consistently, but by 10%
    >>> rank_prior_settings(errors, reference="priors")
    ['priors', 'none']
    """
    mean = {key: float(np.mean(errors)) for key, errors in fold_errors.items()}
    order = sorted(fold_errors, key=mean.get)
    if reference not in fold_errors:
        return order
    base = np.asarray(fold_errors[reference], dtype=float)

    def beats_reference(key):
        difference = np.asarray(fold_errors[key], dtype=float) - base
        n_splits = len(difference)
        spread = np.std(difference, ddof=1) / np.sqrt(n_splits) if n_splits > 1 else 0.0
        return (np.mean(difference) + spread < 0
                and mean[key] < (1.0 - margin) * mean[reference])

    eligible = [key for key in order if key == reference or beats_reference(key)]
    chosen = eligible[0]
    return [chosen] + [key for key in order if key != chosen]
