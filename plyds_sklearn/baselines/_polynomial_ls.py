"""Unconstrained polynomial least squares: the PLYDS field without its proof."""

from numbers import Integral

from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.linear_model import LinearRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures

from .._base import DynamicalSystemMixin
from .._core._sos import field_degree
from ..utils._sklearn import Interval, StrOptions, _fit_context

__all__ = ["PolynomialLSRegressor"]


class PolynomialLSRegressor(DynamicalSystemMixin, RegressorMixin, BaseEstimator):
    """Polynomial velocity field fitted by plain least squares, with no stability.

    The same monomials as :class:`~plyds_sklearn.PolynomialDSRegressor`
    (degrees ``1..2*alpha - 1``, no constant term, so the attractor is a fixed
    point) in the same normalised coordinates, fitted without the Lyapunov
    constraint: the ablation that shows what the certificate costs in
    accuracy and buys in stability.

    **It has no stability guarantee**: rollouts may run away or stop at a
    spurious equilibrium. It has no ``certificate_``.

    Parameters
    ----------
    alpha : int, default=3
        Half-degree of the field (degree ``2*alpha - 1``, as the certified field's).
    attractor : "auto", array-like of shape (n_dims,) or None, default="auto"
        The target, in the units of ``X``: ``"auto"`` is the mean of the
        demonstrations' final positions, an array is used as given, ``None``
        is the origin (as :class:`~plyds_sklearn.PolynomialDSRegressor`).

    Attributes
    ----------
    model_ : Pipeline
        ``PolynomialFeatures`` then ``LinearRegression`` in normalised
        coordinates.
    attractor_, scale_, max_demo_speed_, n_features_in_, feature_names_in_
        As in :class:`~plyds_sklearn.PolynomialDSRegressor`.

    See Also
    --------
    PolynomialDSRegressor : The same field with a proof of global stability.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn.baselines import PolynomialLSRegressor
    >>> X = np.random.default_rng(0).uniform(-1, 1, size=(200, 2))
    >>> model = PolynomialLSRegressor(alpha=2, attractor=[0.0, 0.0]).fit(X, -X + X**2)
    >>> bool(np.allclose(model.predict(X), -X + X**2))
    True
    """

    _parameter_constraints = {
        "alpha": [Interval(Integral, 1, None, closed="left")],
        "attractor": ["array-like", StrOptions({"auto"}), None],
    }

    def __init__(self, alpha=3, *, attractor="auto"):
        self.alpha = alpha
        self.attractor = attractor

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, sample_weight=None, groups=None):
        """Fit the field by (weighted) least squares.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
            Positions.
        y : array-like of shape (n_samples, n_dims)
            Velocities.
        sample_weight : array-like of shape (n_samples,), default=None
        groups : array-like of shape (n_samples,), default=None
            The demonstration of each sample (for ``attractor="auto"``, the
            mean of their final positions); ``None`` finds them in the data.

        Returns
        -------
        self : PolynomialLSRegressor
        """
        Z, Zdot, weights, _ = self._validate_demonstrations(X, y, sample_weight, groups)
        self.model_ = make_pipeline(
            PolynomialFeatures(field_degree(self.alpha), include_bias=False),
            LinearRegression(fit_intercept=False),
        ).fit(Z, Zdot, linearregression__sample_weight=weights)
        return self

    def _normalised_velocity(self, Z):
        return self.model_.predict(Z)
