"""Behavioural cloning: an MLP from positions to velocities, without stability."""

from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.neural_network import MLPRegressor

from .._base import DynamicalSystemMixin
from .._core._scales import rms_speed
from ..utils._sklearn import Interval, StrOptions, _fit_context

__all__ = ["BCRegressor"]


class BCRegressor(DynamicalSystemMixin, RegressorMixin, BaseEstimator):
    """Behavioural cloning: a multilayer perceptron from positions to velocities.

    The accuracy-only baseline of the PLYDS paper, built on scikit-learn's
    :class:`~sklearn.neural_network.MLPRegressor` and trained in the same
    normalised coordinates as the other estimators.

    **It has no stability guarantee**: nothing makes the attractor a fixed
    point, let alone a globally attracting one, and rollouts from starts away
    from the demonstrations may wander off or stop elsewhere. It has no
    ``certificate_``.

    Parameters
    ----------
    hidden_layer_sizes : tuple of int, default=(256, 256)
        The paper's 2-3 hidden layers of 128-256 ReLU units.
    learning_rate_init : float, default=1e-4
        Adam's step size (the paper's 1e-4).
    l2 : float, default=1e-3
        L2 penalty (``MLPRegressor``'s ``alpha``).
    batch_size : int, default=64
    max_iter : int, default=200
        Epochs.
    attractor : "auto", array-like of shape (n_dims,) or None, default="auto"
        The target, in the units of ``X``: ``"auto"`` is the mean of the
        demonstrations' final positions, an array is used as given, ``None``
        is the origin (as :class:`~plyds_sklearn.PolynomialDSRegressor`).
    random_state : int, RandomState instance or None, default=None

    Attributes
    ----------
    mlp_ : MLPRegressor
        The fitted network (normalised coordinates).
    n_iter_ : int
        Epochs run (at most ``max_iter``; fewer when the loss stops improving).
    attractor_, scale_, max_demo_speed_, n_features_in_, feature_names_in_
        As in :class:`~plyds_sklearn.PolynomialDSRegressor`.

    See Also
    --------
    PolynomialDSRegressor : A certified-stable alternative.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn import BCRegressor
    >>> X = np.random.default_rng(0).uniform(-1, 1, size=(200, 2))
    >>> model = BCRegressor(hidden_layer_sizes=(32,), learning_rate_init=1e-2,
    ...                     max_iter=300, random_state=0).fit(X, -X)
    >>> bool(model.score(X, -X) > 0.95)
    True
    """

    _parameter_constraints = {
        "hidden_layer_sizes": [tuple, list],
        "learning_rate_init": [Interval(Real, 0, None, closed="neither")],
        "l2": [Interval(Real, 0, None, closed="left")],
        "batch_size": [Interval(Integral, 1, None, closed="left")],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "attractor": ["array-like", StrOptions({"auto"}), None],
        "random_state": ["random_state"],
    }

    def __init__(self, hidden_layer_sizes=(256, 256), *, learning_rate_init=1e-4, l2=1e-3,
                 batch_size=64, max_iter=200, attractor="auto", random_state=None):
        self.hidden_layer_sizes = hidden_layer_sizes
        self.learning_rate_init = learning_rate_init
        self.l2 = l2
        self.batch_size = batch_size
        self.max_iter = max_iter
        self.attractor = attractor
        self.random_state = random_state

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, sample_weight=None, groups=None):
        """Train the network on (position, velocity) pairs.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
        y : array-like of shape (n_samples, n_dims)
        sample_weight : array-like of shape (n_samples,), default=None
        groups : array-like of shape (n_samples,), default=None
            The demonstration of each sample (for ``attractor="auto"``, the
            mean of their final positions); ``None`` finds them in the data.

        Returns
        -------
        self : BCRegressor
        """
        Z, Zdot, weights, _ = self._validate_demonstrations(X, y, sample_weight, groups)
        self.velocity_scale_ = rms_speed(Zdot, weights)
        self.mlp_ = MLPRegressor(
            hidden_layer_sizes=tuple(self.hidden_layer_sizes),
            activation="relu",
            solver="adam",
            alpha=self.l2,
            batch_size=min(self.batch_size, Z.shape[0]),
            learning_rate_init=self.learning_rate_init,
            max_iter=self.max_iter,
            random_state=self.random_state,
        )
        self.mlp_.fit(Z, Zdot / self.velocity_scale_,
                      sample_weight=None if sample_weight is None else weights * len(weights))
        self.n_iter_ = self.mlp_.n_iter_
        return self

    def _normalised_velocity(self, Z):
        return self.velocity_scale_ * self.mlp_.predict(Z).reshape(Z.shape[0], -1)
