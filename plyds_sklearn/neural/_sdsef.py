"""SDSEFRegressor: stable dynamical systems through Euclideanizing flows."""

import warnings
from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils import check_random_state

from .._base import DynamicalSystemMixin
from .._core._scales import rms_speed
from ..utils._sklearn import Interval, StrOptions, _fit_context, check_is_fitted
from ._flow import (
    SPEED_FLOOR,
    flow_velocity,
    init_flow_parameters,
    latent_distance,
    latent_origin,
)

__all__ = ["SDSEFRegressor"]


def evenly_spaced(n_samples, max_samples):
    """Indices of at most ``max_samples`` of ``n_samples``, evenly spaced.

    Examples
    --------
    >>> evenly_spaced(10, 4).tolist(), evenly_spaced(3, None).tolist()
    ([0, 3, 6, 9], [0, 1, 2])
    """
    if max_samples is None or n_samples <= max_samples:
        return np.arange(n_samples)
    return np.unique(np.round(np.linspace(0, n_samples - 1, max_samples)).astype(int))


class SDSEFRegressor(DynamicalSystemMixin, RegressorMixin, BaseEstimator):
    """Stable dynamical system through a Euclideanizing flow (SDS-EF).

    The neural stable baseline of the PLYDS paper (Rana et al., 2020). A
    learned diffeomorphism ``psi`` (affine coupling layers with random
    Fourier features) maps positions to a latent space where the motion is
    ``ydot = psi(0) - y``; pulled back, the field is
    ``xdot = s(x) J(x)^-1 (psi(0) - psi(x))`` with ``J`` the Jacobian of
    ``psi`` and ``s > 0`` a learned speed (an MLP, through ``exp``). It is
    globally asymptotically stable **by construction**, for any weights:
    ``V(x) = |psi(x) - psi(0)|^2`` decreases at the rate ``-2 s V``. That is a
    property of the model class, not a certificate checked after the fit as
    :class:`~plyds_sklearn.PolynomialDSRegressor`'s is (there is no
    ``certificate_``).

    Training needs PyTorch (``pip install 'plyds-sklearn[neural]'``);
    ``predict``, ``rollout`` and a pickled model do not: the fitted weights
    are NumPy arrays and the field is evaluated with NumPy.

    Parameters
    ----------
    n_layers : int, default=10
        Coupling layers (the original work's 10 blocks).
    n_features : int, default=200
        Random Fourier features per scale and translation network (200).
    length_scale : float, default=0.45
        Length scale of the random features, in the normalised coordinates
        ``(x - attractor) / scale_`` (the original's 0.45).
    speed_hidden : tuple of int, default=(100, 100)
        Hidden layers of the speed network (leaky ReLU, as the original's).
    min_speed : float, default=0.2
        Lower bound of ``s``, in the units the network predicts (the RMS
        demonstrated speed per unit of normalised distance): ``s =
        exp(mlp(x)) + min_speed``. The speed network is piecewise linear, so
        far from the data ``exp(mlp)`` vanishes in some directions and
        rollouts from there crawl (with the original's floor of ``1e-12``,
        7.5% of 200 starts in a box 3x LASA Angle reached the target within
        the stability test's rollouts, 100% with 0.2); the bound makes the
        latent distance decrease at least like ``exp(-2 min_speed t)``
        everywhere. It also
        keeps the fitted speed above it at the demonstrations' starts, where
        they are at rest. ``1e-12`` is the original work's model.
    learning_rate : float, default=1e-3
        Adam's step size. The original's 1e-4 needs many thousand full-batch
        epochs; 1e-3 reaches the same training loss in about a tenth of
        the time on LASA.
    max_iter : int, default=1000
        Full-batch epochs at most.
    l2 : float, default=1e-10
        L2 weight on the learned parameters (the original's regulariser).
    clip_value : float, default=0.1
        Bound on each gradient entry (the original clips at 0.1).
    n_iter_no_change : int, default=250
        Stop when the training loss has not improved by ``tol`` for this
        many epochs (the original's stopping threshold of 250).
    tol : float, default=1e-4
        Relative improvement that counts.
    max_samples : int or None, default=1000
        Train on at most this many samples, evenly spaced in the order of
        ``X`` (every k-th: each demonstration keeps its shape). An epoch
        costs 20 random-feature networks per sample (about 0.1 ms per sample
        on one core of this package's reference machine); ``None`` uses all.
    attractor : "auto", array-like of shape (n_dims,) or None, default="auto"
        The target, in the units of ``X``: ``"auto"`` is the mean of the
        demonstrations' final positions, an array is used as given, ``None``
        is the origin (as :class:`~plyds_sklearn.PolynomialDSRegressor`).
    random_state : int, RandomState instance or None, default=None
        Seeds the random features and the speed network's initial weights.

    Attributes
    ----------
    params_ : dict of ndarray
        The flow's random features and fitted weights, and the speed network.
    velocity_scale_ : float
        RMS demonstrated speed (normalised units): the network predicts
        velocities in this unit.
    latent_origin_ : ndarray of shape (1, n_dims)
        ``psi(0)``, the attractor's latent image.
    loss_curve_ : ndarray
        Training loss per epoch.
    n_iter_ : int
        Epochs run.
    attractor_, scale_, max_demo_speed_, n_features_in_, feature_names_in_
        As in :class:`~plyds_sklearn.PolynomialDSRegressor`.

    See Also
    --------
    PolynomialDSRegressor : Certified polynomial field.
    LPVDSRegressor : Stable mixture of linear systems.

    Notes
    -----
    Data are the package's normalised coordinates (attractor at the origin,
    the largest coordinate 1); the original work normalised by the data's
    mean and standard deviation. The loss is the weighted mean squared
    velocity error, full batch, in float64.

    References
    ----------
    M. A. Rana, A. Li, D. Fox, B. Boots, F. Ramos and N. Ratliff, "Euclideanizing
    Flows: Diffeomorphic Reduction for Learning Stable Dynamical Systems",
    Learning for Dynamics and Control (L4DC), 2020.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn.neural import SDSEFRegressor
    >>> X = np.random.default_rng(0).uniform(-1, 1, size=(200, 2))
    >>> model = SDSEFRegressor(n_layers=2, n_features=20, max_iter=200,
    ...                        random_state=0).fit(X, -X)  # doctest: +SKIP
    >>> bool(model.score(X, -X) > 0.9)  # doctest: +SKIP
    True
    """

    _parameter_constraints = {
        "n_layers": [Interval(Integral, 1, None, closed="left")],
        "n_features": [Interval(Integral, 1, None, closed="left")],
        "length_scale": [Interval(Real, 0, None, closed="neither")],
        "speed_hidden": [tuple, list],
        "min_speed": [Interval(Real, 0, None, closed="left")],
        "learning_rate": [Interval(Real, 0, None, closed="neither")],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "l2": [Interval(Real, 0, None, closed="left")],
        "clip_value": [Interval(Real, 0, None, closed="neither")],
        "n_iter_no_change": [Interval(Integral, 1, None, closed="left")],
        "tol": [Interval(Real, 0, None, closed="left")],
        "max_samples": [Interval(Integral, 2, None, closed="left"), None],
        "attractor": ["array-like", StrOptions({"auto"}), None],
        "random_state": ["random_state"],
    }

    def __init__(self, n_layers=10, n_features=200, *, length_scale=0.45,
                 speed_hidden=(100, 100), min_speed=0.2, learning_rate=1e-3,
                 max_iter=1000, l2=1e-10,
                 clip_value=0.1, n_iter_no_change=250, tol=1e-4, max_samples=1000,
                 attractor="auto",
                 random_state=None):
        self.n_layers = n_layers
        self.n_features = n_features
        self.length_scale = length_scale
        self.speed_hidden = speed_hidden
        self.min_speed = min_speed
        self.learning_rate = learning_rate
        self.max_iter = max_iter
        self.l2 = l2
        self.clip_value = clip_value
        self.n_iter_no_change = n_iter_no_change
        self.tol = tol
        self.max_samples = max_samples
        self.attractor = attractor
        self.random_state = random_state

    def __setstate__(self, state):
        # models pickled before min_speed existed had only the original floor
        state.setdefault("min_speed", SPEED_FLOOR)
        super().__setstate__(state)

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, sample_weight=None, groups=None):
        """Train the flow and the speed network on (position, velocity) pairs.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
            Demonstrated positions, ``n_dims >= 2``.
        y : array-like of shape (n_samples, n_dims)
            Demonstrated velocities.
        sample_weight : array-like of shape (n_samples,), default=None
        groups : array-like of shape (n_samples,), default=None
            The demonstration of each sample (for ``attractor="auto"``, the
            mean of their final positions); ``None`` finds them in the data.

        Returns
        -------
        self : SDSEFRegressor
        """
        from ._training import fit_flow  # needs PyTorch

        Z, Zdot, weights, _ = self._validate_demonstrations(X, y, sample_weight, groups)
        if Z.shape[1] < 2:
            raise ValueError(
                "SDSEFRegressor needs positions of at least 2 coordinates (a coupling "
                "layer transforms some coordinates given the others); got "
                f"n_features = {Z.shape[1]}."
            )
        if not all(isinstance(w, Integral) and w >= 1 for w in self.speed_hidden):
            raise ValueError(
                f"speed_hidden must be a tuple of positive ints; got {self.speed_hidden!r}."
            )
        rng = check_random_state(self.random_state)
        initial = init_flow_parameters(
            Z.shape[1], n_layers=self.n_layers, n_features=self.n_features,
            length_scale=self.length_scale, speed_hidden=tuple(self.speed_hidden),
            random_state=np.random.default_rng(rng.randint(2**32)),
            min_speed=self.min_speed,
        )
        self.velocity_scale_ = rms_speed(Zdot, weights)
        keep = evenly_spaced(len(Z), self.max_samples)
        self.params_, self.loss_curve_, breakdown = fit_flow(
            initial, Z[keep], Zdot[keep] / self.velocity_scale_,
            weights[keep] / weights[keep].sum(),
            learning_rate=self.learning_rate, max_iter=self.max_iter, l2=self.l2,
            clip_value=self.clip_value, n_iter_no_change=self.n_iter_no_change,
            tol=self.tol,
        )
        self.n_iter_ = len(self.loss_curve_)
        if breakdown is not None:
            if self.n_iter_ == 0:
                raise ValueError(f"SDSEFRegressor could not start training: {breakdown}.")
            warnings.warn(
                f"SDSEFRegressor stopped training early: {breakdown}; the weights of "
                "the lowest training loss before it are kept. A smaller learning_rate "
                "or another random_state may train further.",
                ConvergenceWarning,
            )
        # psi(0) once, not at every field evaluation of predict and rollout
        self.latent_origin_ = latent_origin(np, self.params_, Z.shape[1], Z.dtype)
        return self

    def _normalised_velocity(self, Z):
        return self.velocity_scale_ * flow_velocity(np, self.params_, Z, self.latent_origin_)

    def lyapunov_value(self, X):
        """``V(x) = |psi(z) - psi(0)|^2``, the model's Lyapunov function.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)

        Returns
        -------
        V : ndarray of shape (n_samples,)
            Zero at the attractor only, and decreasing along the field.
        """
        check_is_fitted(self)
        return latent_distance(self.params_, self._validate_positions(X), self.latent_origin_)
