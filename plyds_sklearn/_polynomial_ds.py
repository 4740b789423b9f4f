"""PolynomialDSRegressor: a polynomial velocity field with a Lyapunov proof."""

import numpy as np

from ._core._certified_fit import fit_certified_field
from ._core._conic import check_solver
from ._core._demonstrations import covered_demonstrations
from ._core._smoothness import default_smoothing
from ._core._sos import default_degrees
from ._polynomial_base import PolynomialLyapunov, _BasePolynomialDS
from .utils._sklearn import StrOptions, _fit_context

__all__ = ["PolynomialDSRegressor", "PolynomialLyapunov"]


class PolynomialDSRegressor(_BasePolynomialDS):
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
        of degree ``1..2*alpha - 1`` (``alpha=5``: degree 9; odd, so that the
        stability proof can be exact, see Notes). An integer half-degree as
        in the paper (whose field has degree ``2*alpha``), not a penalty as
        in :class:`~sklearn.linear_model.Ridge`.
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
        square of the demonstrations' worth of ground the data cover: one per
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
    decay_rate : float >= 0 or "auto", default=0.0
        A rate ``gamma`` (per unit of the data's time) to prove on top of the
        decrease: ``Vdot <= -gamma V`` everywhere, so that ``V`` falls by at
        least ``exp(-gamma t)`` from any start (``certificate_.time_to``).
        ``"auto"`` is :data:`~plyds_sklearn._core._scales.DECAY_PER_DURATION`
        over the demonstrations' typical duration
        (:func:`~plyds_sklearn._core._scales.typical_duration`). Whatever
        this is, ``certificate_.decay_rate`` reports the rate proved.
    terminal_rate : float >= 0 or "auto", default="auto"
        A rate ``r`` (per unit of the data's time) asked of the field's
        linearisation ``A`` at the target: every eigenvalue of ``A`` has real
        part at most ``-r`` (the f-step asks ``A^T Q_1 + Q_1 A <= -2 r Q_1``
        of the quadratic part ``Q_1`` of ``V``), so that the final approach
        takes a time of order ``1 / r`` instead of crawling. Unlike
        ``decay_rate`` it constrains nothing away from the target. ``"auto"``
        (:func:`~plyds_sklearn._core._scales.default_terminal_rate`) is
        :data:`~plyds_sklearn._core._scales.TERMINAL_PER_DURATION` (5) over the
        demonstrations' typical duration, but at most half the rate at which
        they themselves close in on the target (a slowly damped system is
        not asked to arrive faster than its demonstrations do), and 0 for
        ``alpha <= 2``, where the field's linear part shapes it everywhere.
    data_kind : {"auto", "recordings", "flow"}, default="auto"
        What the demonstrations are. ``"recordings"``: demonstrations of a
        skill that start from rest and follow routes, for which the tube and
        lead-in priors are made. ``"flow"``: trajectories of a running
        system sampled from scattered starts, where the data speak between
        and behind the trajectories: no tube and no lead-in. ``"auto"``
        reads it from the data: a flow when there are at least two
        demonstrations, most start in motion (first speed at least half
        their peak) and their starts are scattered (the median distance
        between two starts at least half the median distance to the target;
        :func:`~plyds_sklearn._core._tube.flow_trajectories`).
        ``flow_data_`` says which was used.
    warm_start : bool, default=False
        scikit-learn's convention: when set, a refit (for example after one
        more demonstration) starts from the previous fit's Lyapunov function,
        carried into the new per-axis coordinates
        (:func:`~plyds_sklearn._core._lyapunov.rescaled_lyapunov_gram`), as
        its only start: the data V-steps and the other start's f-step are
        skipped, and the alternation refines only while a round can still
        lower the objective by more than ``tol`` (none once the first f-step
        is within ``tol`` of the unconstrained minimum, which no round can
        go below); the result is proved as any fit. A cold fit is made instead where the dimension,
        the degrees or ``lyapunov="quadratic"`` leave nothing to reuse, or
        the attractor moved by more than a tenth of ``scale_`` (an added
        demonstration moves the ``"auto"`` target a little, and keeps the
        warm start). ``lyapunov_.path`` starts with ``"warm start"`` when it
        was used.

    Attributes
    ----------
    coef_ : ndarray of shape (n_monomials, n_dims)
        Coefficients of ``f`` in the per-axis normalised coordinates (each
        axis scaled by its own extent, ``axis_scale_``):
        ``zdot_i = sum_k coef_[k, i] * z^field_exponents_[k]`` with
        ``z = (x - attractor_) / axis_scale_`` and ``zdot = xdot / axis_scale_``
        (per axis).
    field_exponents_ : ndarray of shape (n_monomials, n_dims)
        Monomial exponents of ``f`` (all of degree ``1..2*alpha - 1``).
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
    flow_data_ : bool
        Whether the demonstrations were read as trajectories of a running
        flow (``data_kind`` resolved). Then the tube and lead-in priors,
        which are made for recordings that start from rest and follow
        routes, were not used.
    training_loss_ : float
        ``1/(2N) sum |f(x) - xdot|^2`` on the training data, units of ``X``
        per time squared (weighted by ``sample_weight``).
    fit_history_ : list of dict
        One record per convex solve: step, solver status, whether Clarabel
        had to retry with more regularisation, times, whether the resulting
        pair verified and its loss.
    n_iter_ : int
        Rounds of alternating refinement run (at most ``max_iter``).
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
    With ``f`` of odd degree ``2*alpha - 1``, ``grad V . f`` has even degree
    and every one of its monomials is a product of two monomials of ``w``.
    After every solve of the search the certificate is checked in floating
    point; the pair returned is then proved in exact rational arithmetic on
    the stored floats, with no tolerance: ``p = -grad V . f`` computed
    exactly, the solver's mismatch moved into ``G`` exactly, and ``Q`` and
    the repaired ``G`` shown positive definite exactly
    (``certificate_.proof == "exact"``; the documentation's "What is
    proved" page). The same proof gives a decay rate ``gamma`` with
    ``Vdot <= -gamma V`` (``certificate_.decay_rate``, ``time_to``). A fit
    whose certificate is not proved raises ``CertificateError`` (or warns,
    see ``on_uncertified``).

    The margin on ``G`` is ``eps`` on the linear monomials (hence the bound
    above) and ``1e-2 * eps`` on the others, so ``G`` is positive definite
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

    Generalisation. A polynomial of degree ``2*alpha - 1`` fitted to thin tubes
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
        **_BasePolynomialDS._parameter_constraints,
        **_BasePolynomialDS._grid_constraints,
        "alpha": _BasePolynomialDS._grid_constraints["alpha"] + [StrOptions({"auto"})],
        "beta": _BasePolynomialDS._grid_constraints["beta"] + [StrOptions({"auto"})],
        "smoothing": _BasePolynomialDS._grid_constraints["smoothing"] + [StrOptions({"auto"})],
        "warm_start": ["boolean"],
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
        decay_rate=0.0,
        terminal_rate="auto",
        data_kind="auto",
        warm_start=False,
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
        self.decay_rate = decay_rate
        self.terminal_rate = terminal_rate
        self.data_kind = data_kind
        self.warm_start = warm_start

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
        previous = self._warm_start_state()
        demos = self._normalise(X, y, sample_weight, groups)
        alpha, beta = default_degrees(self.n_features_in_, self.alpha, self.beta)
        self._check_margin(beta)
        # the covered ground in the user's geometry (demos[0] is per axis)
        smoothing = (default_smoothing(covered_demonstrations(demos[0] * self._axis_ratio(),
                                                              demos[3]))
                     if self.smoothing == "auto" else self.smoothing)
        Z, Zdot, weights = self._training_data(
            *demos, tube_width=self.tube_width, lead_in=self.lead_in,
            trim_start=self.trim_start)
        warm = self._warm_start_cache(previous, alpha, beta)
        result = fit_certified_field(
            Z, Zdot, sample_weight=weights, cache=warm, stop_at_floor=warm is not None,
            **self._fit_options(alpha, beta, smoothing, demos))
        return self._store_fit(result, smoothing, demos)
