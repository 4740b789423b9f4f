"""SDSEFRegressor: stable dynamical systems through Euclideanizing flows."""

import contextlib
import warnings
from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils import check_random_state

from .._base import DynamicalSystemMixin
from .._core._scales import rms_speed
from .._core._threads import one_blas_thread
from .._core._tube import start_transient_mask
from ..utils._sklearn import Interval, StrOptions, _fit_context, check_is_fitted
from ._flow import (
    LOSSES,
    POTENTIALS,
    SPEED_FLOOR,
    coupling_tables,
    flow_velocity,
    init_flow_parameters,
    latent_distance,
    latent_origin,
)

__all__ = ["SDSEFRegressor"]

# rows from which a field evaluation runs BLAS on one thread
_ONE_THREAD_ROWS = 16
_NO_LIMIT = contextlib.nullcontext()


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


def smooth_demonstrations(Z, Zdot, demos, fraction, polyorder=3):
    """Positions and velocities of each demonstration through a Savitzky-Golay filter.

    The window is ``fraction`` of the demonstration's samples (odd, at
    least ``polyorder + 2``; the original work's heuristic is a sixth);
    a demonstration shorter than that is left as it is.

    Examples
    --------
    >>> Z = np.column_stack([np.linspace(1, 0, 50), np.zeros(50)])
    >>> Zs, _ = smooth_demonstrations(Z, -np.ones_like(Z), [np.arange(50)], 0.2)
    >>> bool(np.allclose(Zs, Z))  # a cubic filter keeps a line
    True
    """
    from scipy.signal import savgol_filter

    Z, Zdot = Z.copy(), Zdot.copy()
    for demo in demos:
        window = int(round(fraction * len(demo))) // 2 * 2 + 1
        window = max(window, polyorder + 2 + (polyorder + 2 + 1) % 2)
        if fraction <= 0 or len(demo) < window:
            continue
        Z[demo] = savgol_filter(Z[demo], window, polyorder, axis=0)
        Zdot[demo] = savgol_filter(Zdot[demo], window, polyorder, axis=0)
    return Z, Zdot


class SDSEFRegressor(DynamicalSystemMixin, RegressorMixin, BaseEstimator):
    """Stable dynamical system through a Euclideanizing flow (SDS-EF).

    The neural stable baseline of the PLYDS paper (Rana et al., 2020). A
    learned diffeomorphism ``psi`` (affine coupling layers with random
    Fourier features) maps the positions ``w`` (``(x - attractor_) /
    input_scale_``) to a latent space where the motion descends a potential
    of ``e = psi(w) - psi(0)``; pulled back, the field is ``wdot = -s(w)
    J(w)^-1 grad Phi(e)``, ``J`` the Jacobian of ``psi`` and ``s > 0`` a
    learned speed (an MLP, through ``exp``). With the original work's
    potential (``potential="normalized"``) the latent motion heads straight
    for ``psi(0)`` at the speed ``s``, ``grad Phi = e / sqrt(|e|^2 +
    delta^2)``. It is globally asymptotically stable **by construction**,
    for any weights: ``V(w) = |e|^2`` decreases along the field,
    ``dV/dt = -2 s |e|^2 / sqrt(|e|^2 + delta^2) < 0`` away from the target
    (``-2 s V`` for ``potential="quadratic"``). That is a property of the
    model class, not a certificate checked after the fit as
    :class:`~plyds_sklearn.PolynomialDSRegressor`'s is (there is no
    ``certificate_``).

    Training needs PyTorch (``pip install 'plyds-sklearn[neural]'``);
    ``predict``, ``rollout`` and a pickled model do not: the fitted weights
    are NumPy arrays and the field is evaluated with NumPy, ``psi`` and its
    Jacobian in one pass over the layers.

    Parameters
    ----------
    n_layers : int, default=10
        Coupling layers (the original work's 10 blocks).
    n_features : int, default=200
        Random Fourier features per scale and translation network (200).
    potential : {"normalized", "quadratic"}, default="normalized"
        The latent potential. ``"normalized"`` is the original work's
        (``grad Phi = e / |e|``, smoothed within ``delta``): the latent
        distance falls at the rate ``s``, so a rollout comes within
        ``delta`` of the target's image in finite time, however much
        ``psi`` compresses the plane there. ``"quadratic"``
        (``grad Phi = e``, the latent motion ``ydot = -s e``) is the model
        this package had before: its approach slows exponentially, and on
        LASA Sine (trained on demonstrations 1, 3, 5, 7) its held-out
        rollouts came within 7.5 mm of the target by their duration and
        then left, to 149 mm at twice it; with ``"normalized"`` every
        held-out rollout of the tuning motions ends at the target.
    delta : float, default=0.05
        Smoothing radius of the normalised potential, in latent units (the
        latent image of the data's extent is about 1 where the flow is
        near the identity): ``Phi = sqrt(|e|^2 + delta^2)``. The original's
        ``e / |e|`` is discontinuous at the target, where fixed-step
        rollouts chatter and ``V`` rises step to step; with ``delta > 0``
        the field is smooth everywhere and the stability argument is
        unchanged (``dV/dt < 0`` for ``e != 0``, and ``V`` radially
        unbounded: each layer keeps ``u_A`` and multiplies ``u_B`` by at
        least ``exp(-sum |W_a|)`` before a bounded shift, so ``psi`` is
        proper): the latent
        motion has the speed ``s |e| / sqrt(|e|^2 + delta^2)``, constant
        beyond ``delta``, and near the target it is linear with the rate ``s
        / delta``, so the convergence is exponential there instead of in
        finite time. 0.01, 0.05 and 0.2 measured alike on the tuning
        motions (``benchmarks/tune_sdsef.py``: every held-out rollout at the
        target, held-out MSE within 5% in geometric mean, per-axis
        coordinates); 0.05 keeps that
        rate low enough for fixed-step rollouts at coarse steps (RK4 is
        stable for ``dt * s / delta`` below 2.8). Unused by
        ``potential="quadratic"``.
    length_scale : float, default=0.45
        Length scale of the random features, in the network's coordinates
        ``w`` (the original's 0.45).
    speed_hidden : tuple of int, default=(100, 100)
        Hidden layers of the speed network (leaky ReLU, as the original's).
    min_speed : float, default=0.2
        Lower bound of ``s``, in the units the network predicts (the RMS
        demonstrated speed, per unit of latent distance with the quadratic
        potential): ``s = exp(mlp(w)) + min_speed``. The speed network is
        piecewise linear, so far from the data ``exp(mlp)`` vanishes in some
        directions and rollouts from there crawl (with the quadratic
        potential and the original's floor of ``1e-12``, 7.5% of 200 starts
        in a box 3x LASA Angle reached the target within the stability
        test's rollouts, 100% with 0.2); the bound keeps the latent speed at
        least ``min_speed`` beyond ``delta``. ``1e-12`` is the original work's
        model; 0.5 and 1.0 measured no better from a box 3x the data.
    axis_scaling : {"isotropic", "per_axis"}, default="isotropic"
        The network's coordinates: ``"isotropic"`` divides by one length,
        ``scale_`` (the package's normalisation: the attractor at the
        origin, the largest distance 1); ``"per_axis"`` by each axis's
        extent, as the original work's scaling into ``[-0.5, 0.5]``. The
        latter measured no better on the tuning motions (held-out MSE mixed,
        fewer box starts converged on two of four) and makes ``psi`` depend
        on the frame's orientation.
    smoothing : float in [0, 1), default=0.0
        Savitzky-Golay filter (cubic) of each demonstration's positions and
        velocities before training, its window this fraction of the
        demonstration (the original's is about a sixth); ``0`` is none.
        With 0.15 the held-out velocity MSE of the four tuning motions
        changed by 0.45x to 1.22x (0.92x in geometric mean), the box
        convergence alike: no measurable gain, and the field is then fitted
        to other data than given.
    trim_start : float in [0, 1), default=0.0
        Leave out each demonstration's samples before its speed first
        reaches this fraction of its peak (the original cuts the samples
        where a demonstration is at rest); ``0`` keeps all. With 0.05 the
        held-out MSE rose 1.21x in geometric mean and fewer box starts
        converged (95% against 97.5%).
    loss : {"squared", "smooth_l1"}, default="squared"
        The training loss: the weighted mean squared velocity error, or the
        original's smooth-L1 (Huber with threshold 1, averaged over
        coordinates), in units of the RMS demonstrated speed. The latter
        measured no better: held-out MSE 0.58x to 1.13x (0.92x in geometric
        mean, one motion's fit 0.58x), 96% of the box starts converged
        against 97.5%.
    learning_rate : float, default=1e-3
        Adam's step size. The original's 1e-4 needs its 5000 full-batch
        epochs: within 1000 it left the held-out MSE 1.84x higher in
        geometric mean (3.6x on Leaf_2).
    max_iter : int, default=1000
        Full-batch epochs at most (the original's 5000 cost 5x the CPU of a
        fit; an epoch of 1000 samples of a 2-D motion took 60 ms of one
        core of the AVX2 reference machine, a default fit about 60 s).
    l2 : float, default=1e-3
        L2 weight on the learned parameters (the original's regulariser is
        1e-10). Far from the data, the random features do not fade, and
        unpenalised weights let ``psi`` stretch the plane there by a large
        factor: the latent distance of a start in a box 3x the data reached
        ~100 (the data's ~1), too far to travel at the floor speed within
        10x a demonstration's duration. With 1e-3, 97.5% of 200 box starts
        on the four tuning motions converged within 10x the duration (at 4x
        the demonstrations' step), against 91% with 1e-10 and 94% with 1e-2
        (held-out MSE 15.6, 13.3 and 13.4 mm^2/s^2 in geometric mean; the
        landed quadratic model's 22.8).
    clip_value : float, default=0.1
        Bound on each gradient entry (the original clips the gradient's norm
        at 0.1).
    n_iter_no_change : int, default=250
        Stop when the training loss has not improved by ``tol`` for this
        many epochs (the original's stopping threshold of 250).
    tol : float, default=1e-4
        Relative improvement that counts.
    max_samples : int or None, default=1000
        Train on at most this many samples, evenly spaced in the order of
        ``X`` (every k-th: each demonstration keeps its shape; the original
        keeps every 4th of LASA's). ``None`` uses all. An epoch's cost is
        about proportional: 500 halved the fit's CPU on the tuning motions,
        but fewer box starts converged on Trapezoid (86% against 98%).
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
    input_scale_ : ndarray of shape (n_dims,)
        The network's coordinates are ``w = (x - attractor_) / input_scale_``.
    velocity_scale_ : float
        RMS demonstrated speed (units of ``w`` per time unit): the network
        predicts velocities in this unit.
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
    What follows the original work (its paper and reference code) and what
    differs, each difference measured on LASA motions the paper protocol
    does not test (``benchmarks/tune_sdsef.py``):

    - as the original: the flow (10 coupling layers of 200 random Fourier
      features, length scale 0.45), the speed network (two hidden layers
      of 100, leaky ReLU, through ``exp``), the normalised latent potential,
      Adam on the full batch, early stopping after 250 epochs without
      improvement;
    - smoothed: the potential within ``delta`` of the target (a smooth
      field; the original's is discontinuous there);
    - differs: ``min_speed`` (0.2 against 1e-12), ``l2`` (1e-3 against
      1e-10), ``max_iter`` (1000 against 5000, for the CPU budget of the
      benchmarks), ``learning_rate`` (1e-3 against 1e-4, which needs the
      5000 epochs), the data as given (the original smooths each
      demonstration with a Savitzky-Golay filter and cuts the samples at
      rest: ``smoothing`` and ``trim_start``, off by default, measured no
      better), the squared loss (``loss="smooth_l1"`` is the original's,
      measured no better), the clipping of each gradient entry rather
      than of the gradient's norm (not measured), and the isotropic
      coordinates.

    The loss is evaluated in float32 by PyTorch; ``predict`` evaluates the
    same field in float64. Training runs PyTorch and BLAS on one thread and
    restores the caller's settings afterwards: an epoch's arrays are small,
    and one thread measured 1.6x faster than two on an idle 2-core machine,
    4x beside a busy core. A model pickled before ``potential`` existed
    loads as what it was fitted as: the quadratic potential in isotropic
    coordinates, without smoothing or trimming.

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
        "potential": [StrOptions(set(POTENTIALS))],
        "delta": [Interval(Real, 0, None, closed="neither")],
        "length_scale": [Interval(Real, 0, None, closed="neither")],
        "speed_hidden": [tuple, list],
        "min_speed": [Interval(Real, 0, None, closed="left")],
        "axis_scaling": [StrOptions({"per_axis", "isotropic"})],
        "smoothing": [Interval(Real, 0, 1, closed="left")],
        "trim_start": [Interval(Real, 0, 1, closed="left")],
        "loss": [StrOptions(set(LOSSES))],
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

    def __init__(self, n_layers=10, n_features=200, *, potential="normalized", delta=0.05,
                 length_scale=0.45, speed_hidden=(100, 100), min_speed=0.2,
                 axis_scaling="isotropic", smoothing=0.0, trim_start=0.0, loss="squared",
                 learning_rate=1e-3, max_iter=1000, l2=1e-3, clip_value=0.1,
                 n_iter_no_change=250, tol=1e-4, max_samples=1000, attractor="auto",
                 random_state=None):
        self.n_layers = n_layers
        self.n_features = n_features
        self.potential = potential
        self.delta = delta
        self.length_scale = length_scale
        self.speed_hidden = speed_hidden
        self.min_speed = min_speed
        self.axis_scaling = axis_scaling
        self.smoothing = smoothing
        self.trim_start = trim_start
        self.loss = loss
        self.learning_rate = learning_rate
        self.max_iter = max_iter
        self.l2 = l2
        self.clip_value = clip_value
        self.n_iter_no_change = n_iter_no_change
        self.tol = tol
        self.max_samples = max_samples
        self.attractor = attractor
        self.random_state = random_state

    # what a model pickled before a parameter existed was fitted with
    _PICKLED_DEFAULTS = {"min_speed": SPEED_FLOOR, "potential": "quadratic", "delta": 0.05,
                         "axis_scaling": "isotropic", "smoothing": 0.0, "trim_start": 0.0,
                         "loss": "squared"}

    def __setstate__(self, state):
        for key, value in self._PICKLED_DEFAULTS.items():
            state.setdefault(key, value)
        if "params_" in state and "input_scale_" not in state:
            state["input_scale_"] = np.full(state["n_features_in_"], state["scale_"])
        super().__setstate__(state)

    def __getstate__(self):
        state = super().__getstate__()
        if isinstance(state, dict):
            state.pop("_field_cache", None)  # derived from params_, rebuilt on use
        return state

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
            mean of their final positions, and for ``smoothing`` and
            ``trim_start``); ``None`` finds them in the data.

        Returns
        -------
        self : SDSEFRegressor
        """
        from ._training import fit_flow  # needs PyTorch

        Z, Zdot, weights, demos = self._validate_demonstrations(X, y, sample_weight, groups)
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
        if self.smoothing > 0:
            Z, Zdot = smooth_demonstrations(Z, Zdot, demos, self.smoothing)
        # the network's coordinates W = (x - attractor_) / input_scale_
        extent = np.ptp(Z, axis=0)
        if self.axis_scaling == "per_axis" and np.all(extent > 0):
            unit = extent
        else:
            unit = np.ones(Z.shape[1])
        self.input_scale_ = self.scale_ * unit
        W, Wdot = Z / unit, Zdot / unit
        rows = np.flatnonzero(start_transient_mask(Wdot, fraction=self.trim_start, demos=demos))
        self.velocity_scale_ = rms_speed(Wdot[rows], weights[rows] / weights[rows].sum())
        rows = rows[evenly_spaced(len(rows), self.max_samples)]
        rng = check_random_state(self.random_state)
        initial = init_flow_parameters(
            Z.shape[1], n_layers=self.n_layers, n_features=self.n_features,
            length_scale=self.length_scale, speed_hidden=tuple(self.speed_hidden),
            random_state=np.random.default_rng(rng.randint(2**32)),
            min_speed=self.min_speed,
        )
        self.params_, self.loss_curve_, breakdown = fit_flow(
            initial, W[rows], Wdot[rows] / self.velocity_scale_,
            weights[rows] / weights[rows].sum(),
            learning_rate=self.learning_rate, max_iter=self.max_iter, l2=self.l2,
            clip_value=self.clip_value, n_iter_no_change=self.n_iter_no_change,
            tol=self.tol, potential=self.potential, delta=self.delta, loss=self.loss,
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

    def _tables(self):
        """The flow's constant tables (:func:`~._flow.coupling_tables`), built
        once per fit and kept out of pickles."""
        cache = self.__dict__.get("_field_cache")
        if cache is None or cache[0] is not self.params_:
            cache = (self.params_, coupling_tables(np, self.params_))
            self.__dict__["_field_cache"] = cache
        return cache[1]

    def _network_field(self):
        """``W -> Wdot`` in the network's coordinates ``W = (x - attractor_) /
        input_scale_``: one rollout's (its large temporary arrays reused from
        call to call, so not to be shared between threads)."""
        params, tables, origin = self.params_, self._tables(), self.latent_origin_
        potential, delta, unit = self.potential, self.delta, self.velocity_scale_
        workspace = {}

        def field(W):
            # products of a few hundred rows: a second BLAS thread measured 2x
            # slower with the other core busy (one-state calls skip the limit)
            with one_blas_thread() if len(W) >= _ONE_THREAD_ROWS else _NO_LIMIT:
                return unit * flow_velocity(np, params, W, origin, potential=potential,
                                            delta=delta, tables=tables, workspace=workspace)

        return field

    def _normalised_velocity(self, Z):
        ratio = self.input_scale_ / self.scale_
        return self._network_field()(Z / ratio) * ratio

    def _rollout_frame(self):
        return self.attractor_, self.input_scale_, self._network_field()

    def lyapunov_value(self, X):
        """``V(x) = |psi(w) - psi(0)|^2``, the model's Lyapunov function.

        ``w = (x - attractor_) / input_scale_`` are the network's coordinates.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)

        Returns
        -------
        V : ndarray of shape (n_samples,)
            Zero at the attractor only, and decreasing along the field.
        """
        check_is_fitted(self)
        Z = self._validate_positions(X)
        return latent_distance(self.params_, Z * (self.scale_ / self.input_scale_),
                               self.latent_origin_, self._tables())
