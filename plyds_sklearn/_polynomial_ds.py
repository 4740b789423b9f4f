"""PolynomialDSRegressor: a polynomial velocity field with a Lyapunov proof."""

import warnings
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.exceptions import ConvergenceWarning

from ._base import DynamicalSystemMixin
from ._core._certified_fit import fit_certified_field
from ._core._conic import check_solver
from ._core._demonstrations import covered_demonstrations
from ._core._lyapunov import lyapunov_gradients, lyapunov_values
from ._core._polynomial import evaluate_monomials, format_polynomial, monomial_exponents
from ._core._smoothness import default_smoothing
from ._core._sos import default_degrees, unverified_certificate
from ._core._tube import default_lead_in, prior_samples
from .exceptions import CertificateError
from .utils._sklearn import Interval, StrOptions, _fit_context, check_is_fitted

__all__ = ["PolynomialDSRegressor", "PolynomialLyapunov"]


# a coordinate that barely moves is scaled as if it spanned this fraction of
# the largest one, not blown up
_MIN_AXIS_RATIO = 1e-2
# version of the layout of to_dict(); from_dict reads only this one
_EXPORT_FORMAT_VERSION = 1


@dataclass(frozen=True)
class PolynomialLyapunov:
    """A polynomial Lyapunov function ``V(z) = m(z)^T Q m(z)``.

    Attributes
    ----------
    gram : ndarray of shape (n_basis, n_basis)
        ``Q``, symmetric positive definite, ``trace(Q) = 1``.
    exponents : ndarray of shape (n_basis, n_dims)
        Monomial basis ``m`` (degrees ``1..beta``) in normalised coordinates.
    path : str
        How ``Q`` was found: ``"quadratic"`` (fixed or fallback),
        ``"data (beta=k)"`` (the data V-step of degree ``2k``, lifted to
        ``beta``), with ``"+refined"`` when alternating margin V-steps and
        f-steps lowered the loss further.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn import PolynomialLyapunov
    >>> V = PolynomialLyapunov(gram=np.eye(2) / 2, exponents=np.eye(2, dtype=int),
    ...                        path="quadratic")
    >>> V(np.array([[2.0, 0.0]])), V.gradient(np.array([[2.0, 0.0]]))
    (array([2.]), array([[2., 0.]]))
    """

    gram: np.ndarray
    exponents: np.ndarray
    path: str

    def __call__(self, Z):
        """``V`` at normalised positions.

        Parameters
        ----------
        Z : ndarray of shape (n_points, n_dims)

        Returns
        -------
        V : ndarray of shape (n_points,)
        """
        return lyapunov_values(Z, self.exponents, self.gram)

    def gradient(self, Z):
        """``grad V`` at normalised positions.

        Parameters
        ----------
        Z : ndarray of shape (n_points, n_dims)

        Returns
        -------
        grad : ndarray of shape (n_points, n_dims)
        """
        return lyapunov_gradients(Z, self.exponents, self.gram)


class PolynomialDSRegressor(DynamicalSystemMixin, RegressorMixin, BaseEstimator):
    """Polynomial dynamical system with a certificate of global stability.

    Learns a velocity field ``xdot = f(x)`` from demonstrated positions and
    velocities, and proves inside ``fit`` that every trajectory of ``f``
    converges to the attractor: ``f`` is a polynomial learned jointly with a
    polynomial Lyapunov function ``V`` through sum-of-squares (semidefinite)
    programs (PLYDS, Abyaneh & Lin, CoRL 2023, with a sound certificate).

    Parameters
    ----------
    alpha : int or "auto", default="auto"
        Half-degree of the field: each component of ``f`` has all monomials
        of degree ``1..2*alpha`` (``alpha=5``: degree 10). This is the paper's
        integer half-degree, not a penalty as in :class:`~sklearn.linear_model.Ridge`.
    beta : int or "auto", default="auto"
        Half-degree of the Lyapunov function (``beta=1``: quadratic ``V``,
        ``beta=2``: quartic). Ignored when ``lyapunov="quadratic"``.
        ``"auto"`` picks the highest degrees whose semidefinite program stays
        small (:func:`~plyds_sklearn._core._sos.default_degrees`): ``alpha=5,
        beta=2`` in 2-D (a fit of about 1-3 s), ``4, 1`` in 3-D, ``3, 1``
        in 4-D, ``2, 1`` in 5-D to 7-D. The cost grows with the number of
        monomials of degree ``alpha + beta - 1`` in ``n_dims`` variables;
        ``beta=1`` is about 8 times faster in 2-D and somewhat less accurate.
    lyapunov : {"learned", "quadratic"}, default="learned"
        ``"learned"`` fits ``V`` to the data (see Notes); ``"quadratic"`` fixes
        ``V = |x - attractor|^2`` (the SEDS-like special case).
    attractor : "auto", array-like of shape (n_dims,) or None, default="auto"
        The target the motion converges to, in the units of ``X``:
        ``"auto"`` is the mean of the demonstrations' final positions (as
        LPV-DS does; the demonstrations come from ``groups`` or are found in
        the data, :func:`~plyds_sklearn._core._demonstrations.recover_demonstrations`),
        an array is used as given, ``None`` is the origin. ``fit`` warns when
        the demonstrations do not slow down near it, come to rest elsewhere,
        or imply a different time scale on different axes
        (:func:`~plyds_sklearn._core._targets.demonstration_warnings`).
    lambda1 : float, default=0.0
        Weight of the L1 norm of the coefficients (elastic net).
    lambda2 : float, default=0.0
        Weight of the squared Frobenius norm of the coefficients.
        Both penalties act on the coefficients of ``f`` in normalised
        coordinates, with velocities divided by their RMS.
    smoothing : float or "auto", default="auto"
        Weight of the curvature prior: the f-step adds
        ``smoothing * sum_i mean_B |Hessian of f_i|_F^2``, the mean over the
        box ``B`` around the data of the squared second derivatives of the
        field (normalised coordinates and velocities, as the loss), exactly
        (see Notes). It keeps the field from bending freely between and
        beyond the demonstrations. ``"auto"`` is ``3e-5`` divided by the
        demonstrations' worth of ground the data cover: one per
        demonstration along its own route, ground that several share
        counted once (at most 30; see
        :func:`~plyds_sklearn._core._smoothness.default_smoothing`);
        :class:`PolynomialDSRegressorCV` chooses it by cross-validation.
    tube_width : float, default=0.05
        Corrective samples: each sample is copied at this distance (a
        fraction of the data's largest extent) on every side, perpendicular
        to its velocity, with the velocity plus a pull back toward the
        motion, so that rollouts from starts beside the demonstrations
        return to them. ``0`` disables them.
    tube_gain : float, default=6.0
        Rate of the pull of the corrective samples: a copy's velocity gains
        ``tube_gain * speed * displacement / extent`` back toward its
        sample.
    lead_in : float or "auto", default="auto"
        Lead-in samples: the first stretch of each demonstration (this
        fraction of the data's largest extent, along its path; ``"auto"``:
        0.1 in 2-D, 0.2 in 3-D and more,
        :func:`~plyds_sklearn._core._tube.default_lead_in`) reflected
        through its start point, ``2 s - x`` with the velocity of ``x``: the
        motion continued backward in time, so that a rollout from a start
        a little behind the demonstrations' (further from the target) is led
        into them instead of meeting a field the data leave free (they start
        at rest). They weigh a quarter of the samples they mirror, are left
        out where another demonstration passes within ``tube_width``, and
        get corrective samples of their own. The demonstrations are found
        in ``X`` as for ``smoothing="auto"``; ``0`` disables them.
    trim_start : float, default=0.05
        Each demonstration's first samples, until its speed first reaches
        this fraction of its peak speed, are left out of the fit
        (:func:`~plyds_sklearn._core._tube.start_transient_mask`).
        Demonstrations start at rest; a first-order field that matched that
        acceleration would be slow wherever they begin, and a rollout from a
        start among theirs would crawl before it moves, behind the
        demonstration in time. The demonstrations are found in ``X`` as for
        ``smoothing="auto"`` (before the lead-in, which then reflects the
        trimmed start); ``0`` keeps every sample.
    eps : float, default=1e-2
        Margin of the certificate: ``Q >= eps I`` and ``-Vdot >= eps |z|^2``
        (see Notes), far above the solver's tolerance (1e-7). It is relative to the
        RMS demonstrated speed, and bounds the guaranteed rate of convergence
        from below: with ``beta=1``, ``V`` decays at least like
        ``exp(-eps * rms_speed / scale_ * t)``. Larger values converge faster
        from far away and fit slightly worse.
    max_iter : int, default=5
        Maximum rounds of alternating refinement after the first certified
        pair: a V-step that gives the current field the largest margin, then
        an f-step, while the training loss improves.
    tol : float, default=1e-2
        Refinement stops when the objective improves by less than this
        fraction (on LASA, refinement rounds after the first improved it by
        less than 0.5%, at the cost of two solves each).
    solver : str, default="CLARABEL"
        A cvxpy solver name for semidefinite programs. ``"CLARABEL"`` is
        called through its own interface (same solver, no cvxpy compilation);
        other names (``"SCS"``, ``"MOSEK"``, ...) go through cvxpy.
    solver_options : dict, default=None
        Options for the solver (Clarabel settings or cvxpy ``solve`` keywords).
    on_uncertified : {"raise", "warn"}, default="raise"
        What ``fit`` does when the certificate does not verify: raise
        :class:`~plyds_sklearn.exceptions.CertificateError`, or warn and keep
        the uncertified fit (with ``certificate_.verified == False``).

    Attributes
    ----------
    coef_ : ndarray of shape (n_monomials, n_dims)
        Coefficients of ``f`` in normalised coordinates:
        ``zdot_i = sum_k coef_[k, i] * z^field_exponents_[k]`` with
        ``z = (x - attractor_) / axis_scale_`` and ``zdot = xdot / axis_scale_``
        (per axis).
    field_exponents_ : ndarray of shape (n_monomials, n_dims)
        Monomial exponents of ``f`` (all of degree ``1..2*alpha``).
    lyapunov_ : PolynomialLyapunov
        The Lyapunov function ``V(z) = m(z)^T Q m(z)``, its basis and how it
        was found (``z`` as for ``coef_``).
    certificate_ : Certificate
        The stability proof, verified in numpy after the solve: smallest
        eigenvalues of ``Q`` and of the decrease Gram matrix ``G``, the
        coefficient-matching residuals, and ``verified``.
    attractor_ : ndarray of shape (n_dims,)
        Attractor in the units of ``X``.
    scale_ : float
        Largest ``|x - x*|`` coordinate in the training data.
    axis_scale_ : ndarray of shape (n_dims,)
        Scale of each normalised coordinate: the largest ``|x_i - x*_i|`` in
        the training data (at least ``1e-2 * scale_``). Every coordinate of
        ``z`` then spans up to ``[-1, 1]``, which keeps the monomials of a
        long, thin motion (a 3-D sweep, say) well conditioned. A change of
        coordinates by a diagonal matrix maps Lyapunov functions to Lyapunov
        functions, so the certificate in ``z`` proves stability in ``x``.
    max_demo_speed_ : float
        Fastest demonstrated speed; rollouts cap the speed at twice this.
    alpha_, beta_ : int
        The half-degrees used (``alpha`` and ``beta`` resolved).
    smoothing_ : float
        The weight of the curvature prior used (``smoothing`` resolved).
    training_loss_ : float
        ``1/(2N) sum |f(x) - xdot|^2`` on the training data, units of ``X``
        per time squared (weighted by ``sample_weight``).
    fit_history_ : list of dict
        One record per convex solve: step, solver status, whether Clarabel
        had to retry with more regularisation, times, whether the resulting
        pair verified and its loss.
    n_features_in_ : int
        Number of coordinates (dimensions) of the positions.
    feature_names_in_ : ndarray of shape (``n_features_in_``,)
        Column names of ``X`` when it is a DataFrame with string column names.

    See Also
    --------
    sklearn.preprocessing.PolynomialFeatures : The same monomials, unconstrained.

    Notes
    -----
    In normalised coordinates, ``f`` has no constant term (``f(0) = 0``
    exactly) and ``V(z) = m(z)^T Q m(z)`` with ``m`` the monomials of degree
    ``1..beta`` and ``Q >= eps I``, so ``V`` is positive definite and radially
    unbounded. The certificate is the polynomial identity

    ``-(grad V . f)(z) = w(z)^T G w(z)``, ``G`` positive definite,

    with ``w`` all monomials of degree ``1..alpha+beta-1``, matched
    coefficient by coefficient (``G >= eps I`` on the linear monomials). It
    gives ``Vdot(z) <= -eps |z|^2`` for every ``z``, hence global asymptotic
    stability by Lyapunov's theorem.
    ``grad V . f`` has odd degree ``2*alpha + 2*beta - 1``, which no sum of
    squares has: its top-degree coefficients are matched to zero, which
    constrains the top-degree terms of ``f`` (they can only move along level
    sets of ``V``). After every solve the certificate is re-checked in numpy:
    the mismatch left by the solver is projected out of ``G`` exactly, and
    ``Q`` and the repaired ``G`` must be positive definite. A fit whose
    certificate does not verify raises ``CertificateError`` (or warns, see
    ``on_uncertified``).

    The margin on ``G`` is ``eps`` on the linear monomials (hence the bound
    above) and ``1e-4 * eps`` on the others, so ``G`` is positive definite
    with room for solver error without forcing a fast decrease far away.

    The problem is bilinear in ``(V, f)``. With ``lyapunov="learned"``, ``fit``
    learns ``Q`` so that ``V`` decreases along the demonstrations (a hinge
    loss, convex in ``Q``; for ``beta > 1`` also the quadratic one, lifted),
    fits ``f`` for each such ``V`` (least squares with the SOS constraint,
    convex) and keeps the best certified pair. It then alternates V-steps
    that give the current ``f`` the largest margin (so the next f-step is
    feasible and has room) with f-steps, while the loss improves. If no data
    ``V`` admits a certified ``f`` it starts from the quadratic ``V``, which
    always does, and warns with :class:`~sklearn.exceptions.ConvergenceWarning`.
    Pairs are compared by the f-step's own objective (loss plus penalties).

    Generalisation. A polynomial of degree ``2*alpha`` fitted to thin tubes
    of data is free between and beyond them. Three convex priors shape it
    where the data are silent, and none touches the certificate: the
    curvature prior (``smoothing``: the mean of ``|Hess f_i|^2`` over the
    data's bounding box widened by 10% on every side, exact because second
    derivatives of monomials are monomials and the mean of a monomial over
    a box is a product of one-dimensional moments; folded into the
    least-squares factor, :mod:`~plyds_sklearn._core._smoothness`), and the tube
    prior (``tube_width``, ``tube_gain``: corrective samples beside the
    demonstrations whose velocities lead back to them,
    :mod:`~plyds_sklearn._core._tube`), which makes rollouts from starts near the
    demonstrations follow them, and the lead-in prior (``lead_in``: each
    demonstration's first stretch reflected behind its start, at a quarter
    of the weight), which leads rollouts from starts behind the
    demonstrations' into them; and the start trim (``trim_start``) leaves out
    the acceleration from rest, which a first-order field cannot imitate
    (:func:`~plyds_sklearn._core._tube.start_transient_mask`). The defaults
    were chosen on LASA motions that the benchmarks do not test on
    (``benchmarks/tune_defaults.py``; 3-D: ``benchmarks/tune_3d.py``).

    References
    ----------
    A. Abyaneh and H.-C. Lin, "Learning Lyapunov-Stable Polynomial Dynamical
    Systems through Imitation", CoRL 2023.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> X = np.random.default_rng(0).uniform(-1, 1, size=(200, 2))
    >>> # samples of a known field, not demonstrations: its equilibrium is given
    >>> model = PolynomialDSRegressor(alpha=1, attractor=[0.0, 0.0]).fit(X, -X)
    >>> model.certificate_.verified
    True
    >>> np.round(model.predict([[0.5, 0.0]]), 1) + 0.0
    array([[-0.5,  0. ]])
    """

    _parameter_constraints = {
        "alpha": [Interval(Integral, 1, None, closed="left"), StrOptions({"auto"})],
        "beta": [Interval(Integral, 1, None, closed="left"), StrOptions({"auto"})],
        "lyapunov": [StrOptions({"learned", "quadratic"})],
        "attractor": ["array-like", StrOptions({"auto"}), None],
        "lambda1": [Interval(Real, 0, None, closed="left")],
        "lambda2": [Interval(Real, 0, None, closed="left")],
        "smoothing": [Interval(Real, 0, None, closed="left"), StrOptions({"auto"})],
        "tube_width": [Interval(Real, 0, 0.5, closed="left")],
        "tube_gain": [Interval(Real, 0, None, closed="left")],
        "lead_in": [Interval(Real, 0, 0.5, closed="both"), StrOptions({"auto"})],
        "trim_start": [Interval(Real, 0, 1, closed="left")],
        "eps": [Interval(Real, 0, None, closed="neither")],
        "max_iter": [Interval(Integral, 0, None, closed="left")],
        "tol": [Interval(Real, 0, None, closed="left")],
        "solver": [str],
        "solver_options": [dict, None],
        "on_uncertified": [StrOptions({"raise", "warn"})],
    }

    def __init__(
        self,
        alpha="auto",
        beta="auto",
        *,
        lyapunov="learned",
        attractor="auto",
        lambda1=0.0,
        lambda2=0.0,
        smoothing="auto",
        tube_width=0.05,
        tube_gain=6.0,
        lead_in="auto",
        trim_start=0.05,
        eps=1e-2,
        max_iter=5,
        tol=1e-2,
        solver="CLARABEL",
        solver_options=None,
        on_uncertified="raise",
    ):
        self.alpha = alpha
        self.beta = beta
        self.lyapunov = lyapunov
        self.attractor = attractor
        self.lambda1 = lambda1
        self.lambda2 = lambda2
        self.smoothing = smoothing
        self.tube_width = tube_width
        self.tube_gain = tube_gain
        self.lead_in = lead_in
        self.trim_start = trim_start
        self.eps = eps
        self.max_iter = max_iter
        self.tol = tol
        self.solver = solver
        self.solver_options = solver_options
        self.on_uncertified = on_uncertified

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, sample_weight=None, groups=None):
        """Fit the field and prove its global stability.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
            Demonstrated positions, rows in any order.
        y : array-like of shape (n_samples, n_dims)
            Demonstrated velocities, one per position.
        sample_weight : array-like of shape (n_samples,), default=None
            Weights of the samples in the loss (and in the data V-step).
        groups : array-like of shape (n_samples,), default=None
            The demonstration of each sample. ``None`` finds the
            demonstrations in the data: rows in recording order are split
            where the positions jump, rows in any other order are chained
            along their velocities
            (:func:`~plyds_sklearn._core._demonstrations.recover_demonstrations`).
            Either way the result does not depend on the order of the rows.
            In a :class:`~sklearn.model_selection.GridSearchCV` or
            ``cross_validate``, ``set_fit_request(groups=True)`` (with
            scikit-learn's metadata routing enabled) passes them on.

        Returns
        -------
        self : PolynomialDSRegressor
            Fitted, with a verified ``certificate_``.

        Raises
        ------
        ValueError
            Bad input: non-finite values, ``y`` not of ``X``'s shape, fewer
            than 2 samples, no motion, a bad ``attractor``.
        CertificateError
            The certificate did not verify (unless ``on_uncertified="warn"``).
        """
        check_solver(self.solver, self.solver_options)
        demos = self._normalise(X, y, sample_weight, groups)
        alpha, beta = default_degrees(self.n_features_in_, self.alpha, self.beta)
        self._check_margin(beta)
        # the covered ground in the user's geometry (demos[0] is per axis)
        smoothing = (default_smoothing(covered_demonstrations(demos[0] * self._axis_ratio(),
                                                              demos[3]))
                     if self.smoothing == "auto" else self.smoothing)
        Z, Zdot, weights = self._training_data(*demos)
        result = fit_certified_field(
            Z, Zdot, sample_weight=weights,
            **self._core_options(alpha, beta, smoothing),
        )
        return self._store_fit(result, smoothing, demos)

    def _training_data(self, Z, Zdot, weights, demos, tube_width=None, trim_start=None,
                       lead_in=None):
        """The demonstrations, start-trimmed, with their lead-in and corrective
        samples (per-axis coordinates; :func:`~._core._tube.prior_samples`);
        the prior settings default to the estimator's."""
        ratio = self._axis_ratio()
        width = self.tube_width if tube_width is None else tube_width
        length = self.lead_in if lead_in is None else lead_in
        if isinstance(length, str):  # "auto"
            length = default_lead_in(Z.shape[1])
        # the priors act in the user's geometry (isotropic coordinates), the
        # trim's threshold on speeds per axis extent (tune_trim_start.md)
        X, V, w = prior_samples(
            Z * ratio, Zdot * ratio, weights, demos,
            trim_start=self.trim_start if trim_start is None else trim_start,
            lead_in=length, tube_width=width, tube_gain=self.tube_gain,
            axis_extent=ratio,
        )
        return X / ratio, V / ratio, w

    def _normalise(self, X, y, sample_weight, groups=None):
        """Validate, set the normalisation attributes; return per-axis
        ``(Z, Zdot, w, demos)``, the rows in a canonical order: the
        demonstrations sorted by their first sample, each in time order (so
        that no order of the rows changes the fit)."""
        Z, Zdot, weights, demos = self._validate_demonstrations(X, y, sample_weight, groups)
        first = np.array([np.concatenate([Z[demo[0]], Zdot[demo[0]]]) for demo in demos])
        demos = [demos[k] for k in np.lexsort(first.T[::-1])]
        order = np.concatenate(demos)
        Z, Zdot, weights = Z[order], Zdot[order], weights[order]
        bounds = np.cumsum([0] + [len(demo) for demo in demos])
        demos = [np.arange(start, stop) for start, stop in zip(bounds[:-1], bounds[1:])]
        # z of the mixin is isotropic; refine it per axis (see axis_scale_)
        axis_ratio = np.maximum(np.max(np.abs(Z), axis=0), _MIN_AXIS_RATIO)
        self.axis_scale_ = self.scale_ * axis_ratio
        return Z / axis_ratio, Zdot / axis_ratio, weights, demos

    def _check_margin(self, beta):
        beta = 1 if self.lyapunov == "quadratic" else beta
        n_basis = monomial_exponents(self.n_features_in_, 1, beta).shape[0]
        if self.eps * n_basis >= 1:
            raise ValueError(
                f"eps={self.eps} is too large for a Lyapunov basis of {n_basis} "
                f"monomials (Q has trace 1 and Q >= eps I): use eps < {1 / n_basis:.3g}."
            )

    def _core_options(self, alpha, beta, smoothing):
        # keyword arguments of fit_certified_field shared by fit and the CV search
        return dict(
            alpha=alpha, beta=beta, lyapunov=self.lyapunov, eps=self.eps,
            lambda1=self.lambda1, lambda2=self.lambda2, smoothing=smoothing,
            max_iter=self.max_iter, tol=self.tol, solver=self.solver,
            solver_options=self.solver_options, output_scale=self._axis_ratio(),
        )

    def _store_fit(self, result, smoothing, demos):
        """Set the fitted attributes from a :class:`CertifiedField` (``demos``:
        the per-axis ``(Z, Zdot, weights)`` of the demonstrations alone); raise
        or warn as ``on_uncertified`` says when it did not verify."""
        self.smoothing_ = float(smoothing)
        self.alpha_, self.beta_ = result.structure.alpha, result.structure.beta
        self.coef_ = result.coef
        self.field_exponents_ = result.structure.field_exponents
        self.lyapunov_ = PolynomialLyapunov(
            gram=result.lyapunov_gram,
            exponents=result.structure.lyapunov_exponents,
            path=result.lyapunov_path,
        )
        self.certificate_ = result.certificate
        Z, Zdot, weights = demos[:3]
        residual = (self._field(Z) - Zdot) * self._axis_ratio()
        self.training_loss_ = 0.5 * float(weights @ np.sum(residual**2, axis=1)) * self.scale_**2
        self.fit_history_ = result.history
        alpha, beta = result.structure.alpha, result.structure.beta
        if not result.certificate.verified:
            message = (
                f"could not certify stability for alpha={alpha}, "
                f"beta={beta}: {result.certificate.message}. Try a smaller "
                "alpha, beta=1 or a larger eps."
            )
            if self.on_uncertified == "raise":
                raise CertificateError(message)
            warnings.warn(message, UserWarning, stacklevel=3)
        elif self.lyapunov == "learned" and result.lyapunov_path.startswith("quadratic"):
            warnings.warn(
                f"the Lyapunov functions learned from the data left no certifiable "
                f"field for alpha={alpha}, beta={beta}; fitted from the "
                "quadratic one with alternating refinement instead "
                f"(lyapunov_.path == {result.lyapunov_path!r}). The certificate is "
                "verified.",
                ConvergenceWarning,
                stacklevel=3,
            )
        return self

    def _axis_ratio(self):
        return self.axis_scale_ / self.scale_

    def _field(self, U):
        # the field in the per-axis coordinates of coef_; the monomials come
        # monomial-major (.T undoes the view), the product with coef_ is then
        # contiguous: a third faster in a rollout's thousands of calls
        features = evaluate_monomials(U, self.field_exponents_).T
        return (self.coef_.T @ features).T

    def _normalised_velocity(self, Z):
        ratio = self._axis_ratio()
        return self._field(Z / ratio) * ratio

    def _rollout_frame(self):
        # integrate in the per-axis coordinates of coef_ (x = attractor + axis_scale * u),
        # which spares two conversions per evaluation; a subclass that redefines
        # the field gets the generic frame
        if type(self)._normalised_velocity is not PolynomialDSRegressor._normalised_velocity:
            return super()._rollout_frame()
        return self.attractor_, self.axis_scale_, self._field

    def _axis_coordinates(self, X):
        return self._validate_positions(X) / self._axis_ratio()

    def to_dict(self):
        """The fitted model as plain numbers and lists (JSON-serialisable).

        Everything a numpy-only controller needs to evaluate ``f`` and ``V``
        and to re-check the certificate, with no import of this package. In
        the user's units, with ``z = (x - attractor) / axis_scale``:

        - ``xdot = axis_scale * (prod_j z_j ** field_exponents[k, j]) @ coef``
          (a sum over the monomials ``k``; one column of ``coef`` per axis);
        - ``V = m^T lyapunov_gram m`` with ``m_k = prod_j z_j ** lyapunov_exponents[k, j]``;
        - the certificate: ``-(grad_z V . f(z)) = w^T decrease_gram w`` with
          ``w`` the monomials ``gram_exponents``, coefficient by coefficient,
          ``lyapunov_gram`` and ``decrease_gram`` positive definite.

        Returns
        -------
        data : dict
            Keys ``format``, ``format_version``, ``package_version``,
            ``params`` (the constructor's, JSON-safe ones), ``attractor``,
            ``scale``, ``axis_scale``, ``max_demo_speed``, ``field_exponents``,
            ``coef``, ``lyapunov_exponents``, ``lyapunov_gram``,
            ``lyapunov_path``, ``gram_exponents``, ``decrease_gram``, ``eps``,
            ``smoothing``, ``training_loss``.

        See Also
        --------
        from_dict : The inverse; it re-checks the certificate.

        Examples
        --------
        >>> import json
        >>> import numpy as np
        >>> from plyds_sklearn import PolynomialDSRegressor
        >>> from plyds_sklearn.datasets import load_lasa
        >>> sine = load_lasa("Sine")
        >>> model = PolynomialDSRegressor(alpha=2, beta=1).fit(sine.data, sine.target)
        >>> data = json.loads(json.dumps(model.to_dict()))
        >>> # a numpy-only controller
        >>> x = sine.data[:3]
        >>> z = (x - data["attractor"]) / data["axis_scale"]
        >>> monomials = np.prod(z[:, None, :] ** np.array(data["field_exponents"]), axis=2)
        >>> xdot = data["axis_scale"] * (monomials @ np.array(data["coef"]))
        >>> bool(np.allclose(xdot, model.predict(x)))
        True
        >>> PolynomialDSRegressor.from_dict(data).certificate_.verified
        True
        """
        check_is_fitted(self)
        from . import __version__

        params = {key: value for key, value in self.get_params(deep=False).items()
                  if value is None or isinstance(value, (bool, int, float, str))}
        if self.attractor is not None and not isinstance(self.attractor, str):
            params["attractor"] = np.asarray(self.attractor, dtype=float).tolist()
        cert = self.certificate_
        return {
            "format": "plyds-sklearn PolynomialDSRegressor",
            "format_version": _EXPORT_FORMAT_VERSION,
            "package_version": __version__,
            "params": params,
            "attractor": self.attractor_.tolist(),
            "scale": float(self.scale_),
            "axis_scale": self.axis_scale_.tolist(),
            "max_demo_speed": float(self.max_demo_speed_),
            "field_exponents": self.field_exponents_.tolist(),
            "coef": self.coef_.tolist(),
            "lyapunov_exponents": self.lyapunov_.exponents.tolist(),
            "lyapunov_gram": self.lyapunov_.gram.tolist(),
            "lyapunov_path": self.lyapunov_.path,
            "gram_exponents": np.asarray(cert.gram_exponents).tolist(),
            "decrease_gram": np.asarray(cert.gram).tolist(),
            "eps": float(cert.eps),
            "smoothing": float(self.smoothing_),
            "training_loss": float(self.training_loss_),
        }

    @classmethod
    def from_dict(cls, data):
        """A fitted model from :meth:`to_dict`'s output, its certificate re-checked.

        Parameters
        ----------
        data : dict
            As returned by :meth:`to_dict` (possibly through JSON).

        Returns
        -------
        model : PolynomialDSRegressor
            Fitted; ``certificate_`` is computed anew by
            :func:`~plyds_sklearn.verify_certificate`.

        Raises
        ------
        ValueError
            ``data`` is not such a dict, or of a format version this package
            does not read.
        CertificateError
            The certificate of the model described does not verify.
        """
        from ._verify import verify_certificate

        if not isinstance(data, dict) or data.get("format") != (
                "plyds-sklearn PolynomialDSRegressor"):
            raise ValueError("data is not a PolynomialDSRegressor exported by to_dict().")
        if data.get("format_version") != _EXPORT_FORMAT_VERSION:
            raise ValueError(
                f"data has export format version {data.get('format_version')!r} (written "
                f"by plyds-sklearn {data.get('package_version')}); this version reads "
                f"format {_EXPORT_FORMAT_VERSION}: export it again with the version "
                "that wrote it, or refit."
            )
        model = cls(**{key: value for key, value in data["params"].items()
                       if key in cls().get_params()})
        model.attractor_ = np.asarray(data["attractor"], dtype=float)
        model.scale_ = float(data["scale"])
        model.axis_scale_ = np.asarray(data["axis_scale"], dtype=float)
        model.max_demo_speed_ = float(data["max_demo_speed"])
        model.n_features_in_ = len(model.attractor_)
        model.field_exponents_ = np.asarray(data["field_exponents"], dtype=int)
        model.coef_ = np.asarray(data["coef"], dtype=float)
        model.lyapunov_ = PolynomialLyapunov(
            gram=np.asarray(data["lyapunov_gram"], dtype=float),
            exponents=np.asarray(data["lyapunov_exponents"], dtype=int),
            path=str(data["lyapunov_path"]),
        )
        model.alpha_ = int(model.field_exponents_.sum(axis=1).max()) // 2
        model.beta_ = int(model.lyapunov_.exponents.sum(axis=1).max())
        model.smoothing_ = float(data["smoothing"])
        model.training_loss_ = float(data["training_loss"])
        model.fit_history_ = []
        # the exported G, checked (not trusted) by verify_certificate
        model.certificate_ = unverified_certificate(
            "not yet verified", gram=data["decrease_gram"],
            gram_exponents=data["gram_exponents"], eps=data["eps"])
        model.certificate_ = verify_certificate(model)
        if not model.certificate_.verified:
            raise CertificateError(
                f"the exported model's certificate does not verify: "
                f"{model.certificate_.message}"
            )
        return model

    def lyapunov_value(self, X):
        """The Lyapunov function ``V`` at positions ``X`` (units of ``X``).

        ``V(x) = m(z)^T Q m(z)`` with ``z = (x - attractor_) / axis_scale_``;
        it is zero at the attractor and positive elsewhere.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
            Positions, in the units of the training data.

        Returns
        -------
        V : ndarray of shape (n_samples,)
        """
        U = self._axis_coordinates(X)  # checks the fit first
        return self.lyapunov_(U)

    def lyapunov_derivative(self, X):
        """Time derivative of ``V`` along the learned field at positions ``X``.

        ``Vdot(x) = grad_z V(z) . f(z)`` (per unit of the training data's
        time); the certificate proves it negative away from the attractor.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
            Positions, in the units of the training data.

        Returns
        -------
        Vdot : ndarray of shape (n_samples,)
        """
        U = self._axis_coordinates(X)
        return np.sum(self.lyapunov_.gradient(U) * self._field(U), axis=1)

    def equations(self, *, precision=4):
        """The learned field and Lyapunov function as readable formulas.

        Parameters
        ----------
        precision : int, default=4
            Significant digits of the coefficients.

        Returns
        -------
        text : str
            One line for the normalisation, one per component of ``f`` and
            one for ``V``.
        """
        check_is_fitted(self)
        n_dims = self.n_features_in_
        names = [f"z{i}" for i in range(n_dims)]
        raw = getattr(self, "feature_names_in_", [f"x{i}" for i in range(n_dims)])
        lines = [
            f"{z} = ({x} - {a:.{precision}g}) / {s:.{precision}g}"
            for z, x, a, s in zip(names, raw, self.attractor_, self.axis_scale_)
        ]
        for i, name in enumerate(names):
            poly = format_polynomial(
                self.field_exponents_, self.coef_[:, i], names, precision=precision
            )
            lines.append(f"d{name}/dt = {poly}")
        expanded = _expand_gram(self.lyapunov_.exponents, self.lyapunov_.gram)
        lines.append(
            "V = " + format_polynomial(*expanded, names, precision=precision)
        )
        return "\n".join(lines)


def _expand_gram(exponents, gram):
    # m^T Q m as (exponents, coefficients), like monomials merged
    pairs = exponents[:, None, :] + exponents[None, :, :]
    flat = pairs.reshape(-1, exponents.shape[1])
    unique, inverse = np.unique(flat, axis=0, return_inverse=True)
    coef = np.bincount(inverse.ravel(), weights=gram.ravel(), minlength=len(unique))
    order = np.lexsort((-unique.T[::-1]).tolist() + [unique.sum(axis=1)])
    return unique[order], coef[order]
