"""PolynomialDSRegressorCV: degrees and smoothing chosen over held-out demonstrations."""

import warnings
from numbers import Integral
from time import perf_counter

import numpy as np
from joblib import Parallel, delayed
from sklearn.base import clone
from sklearn.exceptions import ConvergenceWarning
from sklearn.metrics import check_scoring

from ._core._certified_fit import (
    SearchCache,
    constraint_cost,
    data_lyapunov_starts,
    field_loss,
    fit_certified_field,
    unconstrained_coefficients,
)
from ._core._loss_factor import sample_factor
from ._core._conic import check_solver
from ._core._demonstrations import recover_demonstrations
from ._core._folds import (
    PRIOR_MARGIN,
    demonstration_folds,
    demonstration_groups,
    rank_prior_settings,
)
from ._core._polynomial import evaluate_monomials, monomial_exponents
from ._core._rollout import default_max_speed, held_out_rollout_errors
from ._polynomial_ds import PolynomialDSRegressor
from ._core._smoothness import curvature_factor, smoothing_box
from ._core._sos import default_degrees, field_degree, unverified_certificate
from ._core._tube import default_lead_in
from ._polynomial_base import _BasePolynomialDS
from .exceptions import CertificateError, DemonstrationWarning
from .metrics import make_rollout_scorer, paper_mse_scorer, sample_interval
from .utils._sklearn import (
    Interval,
    InvalidParameterError,
    StrOptions,
    _fit_context,
    validate_parameter_constraints,
)
from .utils._warnings import warn_user

__all__ = ["PolynomialDSRegressorCV"]


GRID_KEYS = ("alpha", "beta", "tube_width", "lead_in", "trim_start", "smoothing")
# what the candidates of one fold share: the training data with its priors
PRIOR_KEYS = ("tube_width", "lead_in", "trim_start")
# with fold_fits="auto", beyond this constraint_cost of the refit the folds are
# fitted certified (benchmarks/results/tuning/tune_cv_folds.md)
BINDING_COST = 0.1
# the normalisation a fold's candidates share (set by _normalise)
_NORMALISATION = ("n_features_in_", "attractor_", "scale_", "max_demo_speed_", "axis_scale_")


def _setting(candidate):
    """A candidate's prior setting: its values of ``PRIOR_KEYS``."""
    return tuple(candidate[key] for key in PRIOR_KEYS)


def _candidates(alphas, betas, tube_widths, lead_ins, trim_starts, smoothings):
    # ties go to the first: lower degrees, narrower tubes, shorter lead-ins and
    # trims (no prior first), stronger smoothing
    return [{"alpha": int(a), "beta": int(b), "tube_width": float(w), "lead_in": float(li),
             "trim_start": float(t), "smoothing": float(s)}
            for a in sorted(set(alphas)) for b in sorted(set(betas))
            for w in sorted(set(tube_widths)) for li in sorted(set(lead_ins))
            for t in sorted(set(trim_starts))
            for s in sorted(set(smoothings), reverse=True)]


class _FoldData:
    """What every candidate of one fold with one tube width and start trim shares: the
    training data with its corrective samples, the monomial features of the
    highest degree (lower degrees are its first columns), their factor with
    the velocities (:func:`~._core._loss_factor.sample_factor`) and, for
    certified fold fits, the data V-steps of each beta (they depend on
    neither the field's degree nor the smoothing)."""

    def __init__(self, base, demos, candidates, certified):
        prior = candidates[0]
        self.Z, self.Zdot, self.weights = base._training_data(
            *demos, **{key: prior[key] for key in PRIOR_KEYS})
        self.weights = self.weights / self.weights.sum()
        max_alpha = max(c["alpha"] for c in candidates)
        self.features = evaluate_monomials(
            self.Z, monomial_exponents(self.Z.shape[1], 1, field_degree(max_alpha))
        )
        self.factored_samples = sample_factor(self.features, self.Zdot, self.weights)
        self.curvature = {}  # per alpha, for unconstrained fits (smoothing scales it)
        self.starts = {}
        if certified and base.lyapunov == "learned":
            for beta in {c["beta"] for c in candidates}:
                self.starts[beta] = data_lyapunov_starts(
                    self.Z, self.Zdot, self.weights, beta=beta, eps=base.eps,
                    solver=base.solver, solver_options=base.solver_options,
                )[0]


def _without_tube_and_lead_in(candidates):
    """The candidates with tube width and lead-in 0, duplicates dropped (the
    grid's order kept)."""
    unique = {}
    for candidate in candidates:
        candidate = {**candidate, "tube_width": 0.0, "lead_in": 0.0}
        unique.setdefault(tuple(sorted(candidate.items())), candidate)
    return list(unique.values())


def _fit_candidate(model, params, data, demos, certified):
    """Fit one candidate on a fold's shared data; return whether it is certified
    (None for an unconstrained fit)."""
    if not certified:
        # the same objective without the decrease condition: one small
        # least-squares solve; stands in for the certified fit when scoring
        exponents = monomial_exponents(data.Z.shape[1], 1, field_degree(params["alpha"]))
        if params["smoothing"] > 0 and params["alpha"] not in data.curvature:
            data.curvature[params["alpha"]] = curvature_factor(exponents,
                                                               *smoothing_box(data.Z))
        loss = field_loss(data.Z, data.Zdot, data.weights, exponents,
                          output_scale=model._axis_ratio(), smoothing=params["smoothing"],
                          features=data.features, factored_samples=data.factored_samples,
                          curvature=data.curvature.get(params["alpha"]))
        # a complete model for the scorer, which says it proves nothing
        model._set_field(
            unconstrained_coefficients(loss), exponents, alpha=params["alpha"],
            beta=params["beta"], lyapunov=None,
            certificate=unverified_certificate(
                "a fold's field fitted without the decrease condition, to be scored"),
            smoothing=params["smoothing"], history=[], demos=demos)
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        result = fit_certified_field(
            data.Z, data.Zdot, sample_weight=data.weights,
            cache=SearchCache(features=data.features, factored_samples=data.factored_samples,
                              lyapunov_starts=data.starts.get(params["beta"])),
            exact=False,  # a fold's fit is scored, not returned: floating point suffices
            **model._fit_options(params["alpha"], params["beta"], params["smoothing"],
                                 demos),
        )
        model._store_fit(result, params["smoothing"], demos)
    return bool(result.certificate.verified)


def _fold_scores(base, candidates, X, y, sample_weight, labels, train, test, scorer,
                 certified):
    """Fit every candidate on one fold's training demonstrations and score it
    on the held-out ones (NaN where a certified fit could not be certified;
    the certified flags are NaN for unconstrained fits). ``labels``: the
    demonstrations (None for blocks of a single one, whose training blocks are
    found in the data). Returns the scores, fit times, certified flags and
    the fitted candidates (None where the fit failed)."""
    sw = None if sample_weight is None else sample_weight[train]
    fold_groups = None if labels is None else labels[train]
    X_train, y_train, X_test, y_test = X[train], y[train], X[test], y[test]
    # the demonstrations and the normalisation depend on no candidate
    start = perf_counter()
    normalised = clone(base)
    with warnings.catch_warnings():  # the refit on all the data warns once
        warnings.simplefilter("ignore", DemonstrationWarning)
        demos = normalised._normalise(X_train, y_train, sw, fold_groups, validated=True)
    shared_time = (perf_counter() - start) / len(candidates)
    scores, times, verified, models = [], [], [], []
    shared = {}
    for params in candidates:
        model = clone(base).set_params(**params)
        for name in _NORMALISATION:
            setattr(model, name, getattr(normalised, name))
        start = perf_counter()
        key = _setting(params)
        if key not in shared:
            same = [c for c in candidates if _setting(c) == key]
            shared[key] = _FoldData(model, demos, same, certified)
        try:
            flag = _fit_candidate(model, params, shared[key], demos, certified)
            score = float(scorer(model, X_test, y_test))
        except CertificateError:
            flag, score, model = False, np.nan, None
        times.append(perf_counter() - start + shared_time)
        scores.append(score)
        verified.append(np.nan if flag is None else float(flag))
        models.append(model)
    return np.array(scores), np.array(times), np.array(verified), models


def _fold_rollout_errors(models, X, y, labels, *, horizon):
    """:func:`~._core._rollout.held_out_rollout_errors` of candidates fitted on
    one fold (one normalisation, one field basis) on its held-out rows
    ``X``, ``y`` of demonstrations ``labels``; shape (n_models, n_demos)."""
    demos, _ = recover_demonstrations(X, y, labels)
    first = models[0]
    return held_out_rollout_errors(
        np.stack([model.coef_ for model in models]), first.field_exponents_,
        [X[demo] for demo in demos], [sample_interval(X[demo], y[demo]) for demo in demos],
        offset=first.attractor_, unit=first.axis_scale_,
        max_speed=default_max_speed(first.max_demo_speed_), horizon=horizon)


class PolynomialDSRegressorCV(_BasePolynomialDS):
    """Certified polynomial field with degree and smoothing chosen by cross-validation.

    Like :class:`~sklearn.linear_model.RidgeCV` for
    :class:`~sklearn.linear_model.Ridge`: ``fit`` scores every combination of
    ``alphas`` x ``betas`` x ``smoothings`` on demonstrations held out by
    :class:`~sklearn.model_selection.GroupKFold`, then refits
    :class:`PolynomialDSRegressor` with the best one on all the data. The
    fitted estimator is a :class:`PolynomialDSRegressor` (``predict``,
    ``rollout``, ``certificate_``, ``lyapunov_value``, ...), certified like
    any other fit (by default the folds' candidates are scored from the same
    objective without the stability constraint, see ``fold_fits``).

    Parameters
    ----------
    alphas : array-like of int or "auto", default="auto"
        Half-degrees of the field to try (see :class:`PolynomialDSRegressor`);
        ``"auto"`` is the automatic degree for the data's dimension
        (:func:`~plyds_sklearn._core._sos.default_degrees`: 5 in 2-D, 4 in 3-D).
    smoothings : array-like of float, default=(1e-6, 1e-5, 1e-4)
        Weights of the curvature prior to try.
    betas : array-like of int or "auto", default="auto"
        Half-degrees of the Lyapunov function to try; ``"auto"`` is the
        automatic one for the data's dimension (2 in 2-D, 1 in 3-D).
    tube_widths : array-like of float, default=(0.0, 0.05)
        Widths of the tube prior (corrective samples) to try, each in
        ``[0, 0.5)``; ``0`` is no tube.
    trim_starts : array-like of float, default=(0.05,)
        Start trims to try (``trim_start`` of :class:`PolynomialDSRegressor`,
        each in ``[0, 1)``; ``0`` keeps every sample). The trim leaves out
        only the acceleration of a demonstration that starts at rest, so
        where none does (trajectories from scattered starts) ``0.05`` keeps
        every sample already; with ``scoring="rollout_mse"``, a grid such
        as ``(0.02, 0.05, 0.1)`` adapts it to how long the demonstrations
        linger at their starts (the default comparison of prior settings
        by relative DTW does not see timing, which is what the trim is for).
    lead_ins : array-like of float or "auto", default=(0.0, "auto")
        Lead-in lengths to try (``lead_in`` of :class:`PolynomialDSRegressor`,
        each in ``[0, 0.5]`` or ``"auto"``); ``0`` is no lead-in.

        With the default grid the search can choose no prior at all (tube
        width and lead-in 0), which is right where the demonstrations are
        trajectories of a field from scattered starts: there the tube and
        the lead-in only bias the field. A velocity score cannot tell: it
        sees the field *on* the held-out demonstrations, and the priors act
        *beside and behind* them. So the prior settings (tube width,
        lead-in, start trim) are compared by held-out rollouts (see Notes).
    cv : int, cross-validation generator or iterable, default=3
        An int is the number of folds of a ``GroupKFold`` over the
        demonstrations (at most one per demonstration); a splitter is called
        with ``groups`` set to the demonstration labels.
    scoring : str or callable, default=None
        A scikit-learn scorer (higher is better) evaluated on each held-out
        fold; ``None`` is the negative paper MSE of the velocities
        (:data:`~plyds_sklearn.metrics.paper_mse_scorer`). ``"rollout"``
        scores what a robot executes: minus the relative DTW error of
        rollouts from each held-out demonstration's start, for twice its
        duration (:func:`~plyds_sklearn.metrics.reproduction_errors`), with
        each demonstration's time step estimated from its data
        (:func:`~plyds_sklearn.metrics.sample_interval`); segments of a single
        demonstration are rolled out for their own duration.
        ``"rollout_mse"`` scores the same rollouts by minus their
        time-aligned MSE against the held-out demonstrations
        (:func:`~plyds_sklearn.metrics.rollout_mse`, the paper's Table 1
        metric): the timing of the motion counts, not only its path.
    n_blocks : int, default=5
        With a single demonstration, the number of contiguous segments it
        is cut into to serve as folds.
    n_jobs : int, default=None
        Folds fitted in parallel by joblib (``None``: one, ``-1``: all cores).
    fold_fits : {"auto", "certified", "unconstrained"}, default="auto"
        How each fold's candidates are fitted to be scored. ``"certified"``:
        the full certified fit, as on all the data (every fold's field is
        proven stable; one certified fit per candidate and fold).
        ``"unconstrained"``: the minimiser of the same objective (data term,
        curvature prior, lead-in and corrective samples) without the
        decrease condition, a least-squares solve on the fold's factor; the
        search then costs little more than the refit. Velocity scorings
        only. ``"auto"``: with the default ``scoring=None``, unconstrained
        fold fits, unless the certificate binds on the data (the refit's
        objective exceeds the unconstrained minimiser's by more than 10%,
        ``constraint_cost_ > 0.1``), when the search is run again with
        certified fold fits; with any other scoring, certified fold fits
        (see Notes). The refit on all the data is certified in every case.
    lyapunov, attractor, lambda1, lambda2, tube_gain, eps, max_iter, tol, solver, solver_options, on_uncertified, decay_rate, terminal_rate, data_kind
        As in :class:`PolynomialDSRegressor`, for every fit.
    warm_start : bool, default=False
        When set, a refit (for example after one more demonstration) fits
        the chosen candidate on all the data from the previous fit's
        Lyapunov function, as :class:`PolynomialDSRegressor`'s
        ``warm_start`` does, when the chosen degrees are the previous ones.
        The search itself is cold (each fold has its own target and
        scales), so it chooses as a cold search would; only the refit is
        shorter.

    Attributes
    ----------
    alpha_, beta_, tube_width_, lead_in_, trim_start_, smoothing_ : int, int, float, float, float, float
        The chosen hyperparameters (of the refit on all data; ``lead_in_``
        resolved from ``"auto"``).
    flow_data_ : bool
        Whether the demonstrations were read as trajectories of a running
        flow (``data_kind`` resolved, on all the data; every fold keeps that
        reading). Then the tube and lead-in priors were not used: the
        search's candidates have ``tube_width`` and ``lead_in`` 0.
    best_index_ : int
        Index in ``cv_results_["params"]`` of the chosen combination: the
        first of ``selection_order_``, or with unconstrained fold fits the
        first of it whose refit certified (a warning says when that was not
        the first).
    selection_order_ : ndarray of int
        The candidates (indices in ``cv_results_["params"]``) in the order
        they are preferred: by score, or, where prior settings are compared
        by rollouts (see Notes), the settings by their rollout error and
        each setting's candidates by score. Failed candidates are left out.
    prior_scores_ : list of dict
        Where prior settings were compared (else empty): each setting (``tube_width``,
        ``lead_in``, ``trim_start``) with its best-scored candidate's
        ``alpha``, ``beta``, ``smoothing``, ``rollout_error`` (mean
        relative DTW of the held-out rollouts) and ``split_rollout_errors``
        (each fold's), in the order preferred: the chosen one first. Kept when a
        certified second search (``fold_fits="auto"``) replaces
        ``cv_results_`` with the chosen setting's candidates.
    best_score_ : float
        Mean held-out score of the chosen combination.
    fold_fits_ : {"certified", "unconstrained"}
        How the folds of ``cv_results_`` were fitted.
    constraint_cost_ : float
        What the certificate costs the refit: the relative increase of its
        objective (data term and curvature prior) over the minimiser of the
        same objective without the decrease condition
        (:func:`~plyds_sklearn._core._certified_fit.constraint_cost`).
    cv_results_ : dict of ndarray
        As :class:`~sklearn.model_selection.GridSearchCV`'s: ``params``,
        ``param_alpha``, ``param_beta``, ``param_tube_width``,
        ``param_lead_in``, ``param_trim_start``, ``param_smoothing``,
        ``split{k}_test_score``, ``mean_test_score``, ``std_test_score``,
        ``rank_test_score``, ``mean_fit_time``, ``certified_fraction``
        (folds whose fit verified; NaN for unconstrained fold fits),
        ``split{k}_rollout_error`` and ``mean_rollout_error`` (the held-out
        rollouts' relative DTW of the candidates rolled out, NaN for the
        others). A fit that could not be certified scores NaN and ranks last.
    n_splits_ : int
        Number of folds.
    single_demonstration_ : bool
        True when the folds were segments of one demonstration.
    coef_, field_exponents_, lyapunov_, certificate_, attractor_, scale_, axis_scale_, max_demo_speed_, training_loss_, fit_history_, n_iter_, n_features_in_
        Of the refit, as in :class:`PolynomialDSRegressor`.

    See Also
    --------
    PolynomialDSRegressor : One fit with given hyperparameters.

    Notes
    -----
    ``groups`` are the demonstration labels. Without them the demonstrations
    are found in ``X``
    (:func:`~plyds_sklearn._core._demonstrations.recover_demonstrations`). A
    single demonstration is cut into ``n_blocks`` contiguous segments of
    equal length and each fold holds one out, so the score measures how well
    a field bridges a stretch of the motion it has not seen.

    **Prior settings.** With a velocity scoring (the default), more than
    one prior setting in the grid and several demonstrations, each
    setting's best-scored candidate (mean over the folds) is rolled out from
    the starts of each fold's held-out demonstrations, for twice their
    duration, on a clock of about 200 steps per duration
    (:func:`~plyds_sklearn._core._rollout.held_out_rollout_errors`). The
    default priors of :class:`PolynomialDSRegressor` are kept unless another
    setting's rollouts beat theirs by more than 25% and by more than one
    standard error of the fold-by-fold difference (the one-standard-error
    rule, :func:`~plyds_sklearn._core._folds.rank_prior_settings`); within the
    chosen setting the best-scored candidate is refitted. Velocities choose
    the degrees and the smoothing, rollouts the priors: the tube and the
    lead-in act *beside and behind* the demonstrations, where held-out
    velocities do not look, and a difference within the folds' noise keeps
    the defaults. With a single demonstration only the default priors'
    candidates are searched (when the grid has them): the held-out segments
    start on the demonstration itself, and their rollouts cannot see what
    the priors do beside and behind it. With ``scoring="rollout"`` or
    ``"rollout_mse"`` every candidate is ranked by its rollouts already.
    When ``fold_fits="auto"`` turns to certified fold fits, the second
    search keeps the prior setting the first one chose and refits only its
    candidates. The Theory page of the documentation gives the argument;
    the measurements behind the margin are in
    ``benchmarks/results/tuning/tune_prior_margin.md``.

    What the candidates of a fold share is computed once per fold and prior
    setting (tube width, lead-in, start trim): the training data with its
    priors, the monomial
    features of the highest degree (lower degrees are its first columns) and
    the data V-steps of each ``beta``, which depend on neither the degree of
    ``f`` nor the smoothing
    (:class:`~plyds_sklearn._core._certified_fit.SearchCache`). Every
    candidate starts from those same two V-steps, so the candidates are
    compared on equal terms.

    With unconstrained fold fits a fold's candidate is the minimiser of the
    certified fit's objective without the decrease condition
    (:func:`~plyds_sklearn._core._certified_fit.unconstrained_coefficients`;
    the scorer receives a complete model whose ``certificate_`` says it is
    not certified). Where the condition does not bind the two fields
    coincide, and the search ranks the candidates as certified fold fits
    would at a fraction of the cost; where it binds, the unconstrained
    fields are more flexible than any certified one and favour weak
    smoothing, so ``fold_fits="auto"`` then fits the folds certified
    (measured in ``benchmarks/results/tuning/tune_cv_folds.md``).

    Examples
    --------
    >>> from plyds_sklearn import PolynomialDSRegressorCV
    >>> from plyds_sklearn.datasets import load_lasa
    >>> sine = load_lasa("Sine")
    >>> X, y, groups = sine.data[::10], sine.target[::10], sine.groups[::10]
    >>> model = PolynomialDSRegressorCV(alphas=[2, 3], smoothings=[1e-6, 1e-4], betas=[1])
    >>> model.fit(X, y, groups=groups).certificate_.verified
    True
    >>> model.alpha_ in (2, 3), len(model.cv_results_["params"])  # x 4 prior settings
    (True, 16)
    >>> model.tube_width_, [row["tube_width"] for row in model.prior_scores_][0]
    (0.05, 0.05)
    """

    _parameter_constraints = {
        **_BasePolynomialDS._parameter_constraints,
        "alphas": ["array-like", StrOptions({"auto"})],
        "smoothings": ["array-like"],
        "betas": ["array-like", StrOptions({"auto"})],
        "tube_widths": ["array-like"],
        "lead_ins": ["array-like"],
        "trim_starts": ["array-like"],
        "cv": ["cv_object"],
        "scoring": [str, callable, None],
        "n_blocks": [Interval(Integral, 2, None, closed="left")],
        "n_jobs": [Integral, None],
        "fold_fits": [StrOptions({"auto", "certified", "unconstrained"})],
        "warm_start": ["boolean"],
    }

    def __init__(
        self,
        alphas="auto",
        smoothings=(1e-6, 1e-5, 1e-4),
        betas="auto",
        tube_widths=(0.0, 0.05),
        trim_starts=(0.05,),
        lead_ins=(0.0, "auto"),
        *,
        cv=3,
        scoring=None,
        n_blocks=5,
        n_jobs=None,
        fold_fits="auto",
        lyapunov="learned",
        attractor="auto",
        lambda1=0.0,
        lambda2=0.0,
        tube_gain=6.0,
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
        self.alphas = alphas
        self.smoothings = smoothings
        self.betas = betas
        self.tube_widths = tube_widths
        self.trim_starts = trim_starts
        self.lead_ins = lead_ins
        self.cv = cv
        self.scoring = scoring
        self.n_blocks = n_blocks
        self.n_jobs = n_jobs
        self.fold_fits = fold_fits
        self.lyapunov = lyapunov
        self.attractor = attractor
        self.lambda1 = lambda1
        self.lambda2 = lambda2
        self.tube_gain = tube_gain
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

    def _grid(self, n_dims):
        """The candidates: every combination of the grids' values, each value
        checked against the constraint of its parameter of
        :class:`PolynomialDSRegressor`."""
        auto_alpha, auto_beta = default_degrees(n_dims)
        auto = {"alphas": [auto_alpha], "betas": [auto_beta]}
        grids = {}
        for name, single in (("alphas", "alpha"), ("betas", "beta"),
                             ("tube_widths", "tube_width"), ("lead_ins", "lead_in"),
                             ("trim_starts", "trim_start"), ("smoothings", "smoothing")):
            given = getattr(self, name)
            if isinstance(given, str):
                values = auto[name] if given == "auto" and name in auto else [given]
            else:
                values = np.ravel(np.asarray(given, dtype=object)).tolist()
            if not values:
                raise ValueError(f"{name} must be a non-empty list; got {given!r}.")
            for value in values:
                try:
                    validate_parameter_constraints(
                        {single: _BasePolynomialDS._grid_constraints[single]},
                        {single: value}, caller_name=type(self).__name__)
                except InvalidParameterError as error:
                    raise ValueError(
                        f"{name} must be a list of values each valid as {single}: "
                        f"{error}") from None
            grids[name] = [default_lead_in(n_dims) if isinstance(v, str) else v
                           for v in values]
        return _candidates(grids["alphas"], grids["betas"], grids["tube_widths"],
                           grids["lead_ins"], grids["trim_starts"], grids["smoothings"])

    def _scorer(self):
        if self.scoring is None:
            return paper_mse_scorer
        rollout_metrics = {"rollout": "relative_dtw", "rollout_mse": "mse"}
        if isinstance(self.scoring, str) and self.scoring in rollout_metrics:
            # a segment of one demonstration stops short of the target
            horizon = 1.0 if self.single_demonstration_ else 2.0
            return make_rollout_scorer(rollout_metrics[self.scoring], dt="infer",
                                       horizon=horizon)
        return check_scoring(self, scoring=self.scoring)

    def _base_estimator(self, data_kind=None):
        # the candidates' estimator: the parameters the two estimators share
        # as given (data_kind as resolved on all the data, when given), the
        # searched ones set per candidate
        params = {key: getattr(self, key) for key in _BasePolynomialDS._parameter_constraints}
        if data_kind is not None:
            params["data_kind"] = data_kind
        return PolynomialDSRegressor(**params)

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, sample_weight=None, groups=None):
        """Choose the hyperparameters by cross-validation, then refit on all data.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
            Demonstrated positions.
        y : array-like of shape (n_samples, n_dims)
            Demonstrated velocities.
        sample_weight : array-like of shape (n_samples,), default=None
            Weights of the samples in every fit's loss.
        groups : array-like of shape (n_samples,), default=None
            Demonstration of each sample; ``None`` finds them in ``X`` (see
            Notes). In a :class:`~sklearn.model_selection.GridSearchCV` or
            ``cross_validate``, ``set_fit_request(groups=True)`` (with
            scikit-learn's metadata routing enabled) passes them on.

        Returns
        -------
        self : PolynomialDSRegressorCV
            Fitted with the best hyperparameters, certificate verified.
        """
        check_solver(self.solver, self.solver_options)
        previous = self._warm_start_state()
        X, y = self._validate_xy(X, y)
        candidates = self._grid(X.shape[1])
        self._check_margin(max(c["beta"] for c in candidates))
        if sample_weight is not None:
            sample_weight = np.asarray(sample_weight, dtype=float)
        labels, self.single_demonstration_ = demonstration_groups(
            X, y, groups, n_blocks=self.n_blocks
        )
        if self.single_demonstration_ and self._velocity_scored_settings(candidates):
            # segments of one demonstration start on it: their rollouts cannot
            # tell what the priors do beside and behind it, so the default
            # priors stay (benchmarks/results/tuning/tune_prior_margin.md)
            default = [c for c in candidates
                       if _setting(c) == self._default_priors()]
            candidates = default or candidates
        folds = demonstration_folds(X, y, labels, self.cv)
        scorer = self._scorer()
        certified = self._certified_folds()
        self.n_splits_ = len(folds)
        demo_labels = None if self.single_demonstration_ else labels
        demos = self._normalise(X, y, sample_weight, demo_labels, validated=True)
        flow = self._flow(demos[0], demos[1], demos[3])
        if flow:
            # trajectories of a flow get no tube and no lead-in: the prior
            # settings collapse to one (each fold keeps this reading)
            candidates = _without_tube_and_lead_in(candidates)
        data_kind = "flow" if flow else "recordings"
        data = (X, y, sample_weight, labels, demo_labels, folds, scorer)
        refits = {}  # candidate (its parameters) -> its fit on all the data
        self.prior_scores_ = []
        self._search(candidates, *data, certified=certified, data_kind=data_kind)
        params, result, cost = self._refit(demos, certified, refits, previous)
        if not certified and self.fold_fits == "auto" and cost > BINDING_COST:
            # the certificate binds on these data: unconstrained fields may rank
            # the candidates in an order the certified fit cannot follow; the
            # prior setting stays the one the rollouts chose
            certified = True
            same = [c for c in candidates if _setting(c) == _setting(params)]
            self._search(same, *data, certified=certified, data_kind=data_kind,
                         compare_priors=False)
            params, result, cost = self._refit(demos, certified, refits, previous)
        self.fold_fits_ = "certified" if certified else "unconstrained"
        self.constraint_cost_ = cost
        return self._store_fit(result, params["smoothing"], demos)

    def _default_priors(self):
        """The prior setting of :class:`PolynomialDSRegressor`'s defaults (the
        reference of :func:`~._core._folds.rank_prior_settings`), lead-in resolved."""
        defaults = PolynomialDSRegressor().get_params()
        lead_in = defaults["lead_in"]
        if isinstance(lead_in, str):
            lead_in = default_lead_in(self.n_features_in_)
        return (float(defaults["tube_width"]), float(lead_in), float(defaults["trim_start"]))

    def _velocity_scored_settings(self, candidates):
        """Whether the grid has several prior settings and a velocity scoring
        (a rollout scoring ranks every candidate by its rollouts already)."""
        rollout = isinstance(self.scoring, str) and self.scoring in ("rollout", "rollout_mse")
        settings = {_setting(c) for c in candidates}
        return not rollout and len(settings) > 1

    def _compares_priors(self, candidates):
        """Whether the prior settings are compared by held-out rollouts:
        several of them, a velocity scoring, several demonstrations."""
        return self._velocity_scored_settings(candidates) and not self.single_demonstration_

    def _search(self, candidates, X, y, sample_weight, labels, demo_labels, folds, scorer,
                *, certified, data_kind, compare_priors=True):
        """Score every candidate on every fold; set ``cv_results_`` and
        ``selection_order_`` (the candidates in the order they are preferred:
        see Notes). ``data_kind``: what the data were read as on all of them,
        which every fold keeps."""
        base = self._base_estimator(data_kind)
        results = Parallel(n_jobs=self.n_jobs)(
            delayed(_fold_scores)(base, candidates, X, y, sample_weight, demo_labels, train,
                                  test, scorer, certified)
            for train, test in folds
        )
        scores = np.column_stack([r[0] for r in results])  # (n_candidates, n_splits)
        self.cv_results_ = _cv_results(candidates, scores,
                                       np.column_stack([r[1] for r in results]),
                                       np.column_stack([r[2] for r in results]))
        mean = self.cv_results_["mean_test_score"]
        if not np.any(np.isfinite(mean)):
            raise CertificateError(
                "no combination of alphas, betas and smoothings gave certified fits "
                "on every fold; try smaller alphas or beta=1."
            )
        by_score = [int(k) for k in np.argsort(self.cv_results_["rank_test_score"])
                    if np.isfinite(mean[k])]
        rollout_errors = np.full(scores.shape, np.nan)
        if compare_priors and self._compares_priors(candidates):
            # each prior setting's best-scored candidate, rolled out from the
            # held-out demonstrations' starts, for twice their duration
            winners = {}
            for index in by_score:
                winners.setdefault(_setting(candidates[index]), index)
            for split, ((_, test), result) in enumerate(zip(folds, results)):
                # the winners of one fold share its normalisation; one batch per
                # field basis (the degree)
                by_basis = {}
                for index in winners.values():
                    basis = result[3][index].field_exponents_.tobytes()
                    by_basis.setdefault(basis, []).append(index)
                for indices in by_basis.values():
                    errors = _fold_rollout_errors(
                        [result[3][k] for k in indices], X[test], y[test], labels[test],
                        horizon=2.0)
                    rollout_errors[indices, split] = errors.mean(axis=1)
            fold_errors = {key: rollout_errors[index] for key, index in winners.items()}
            ranked = rank_prior_settings(fold_errors, reference=self._default_priors(),
                                         margin=PRIOR_MARGIN)
            self.prior_scores_ = [
                {**dict(zip(PRIOR_KEYS, key)), "smoothing": candidates[winners[key]]["smoothing"],
                 "alpha": candidates[winners[key]]["alpha"],
                 "beta": candidates[winners[key]]["beta"],
                 "rollout_error": float(np.mean(fold_errors[key])),
                 "split_rollout_errors": fold_errors[key].copy()}
                for key in ranked]
            # settings in that order, then candidates by their score
            position = {key: rank for rank, key in enumerate(ranked)}
            by_score = sorted(by_score, key=lambda k: position[
                _setting(candidates[k])])
        self.cv_results_.update(
            {f"split{k}_rollout_error": rollout_errors[:, k] for k in range(len(folds))})
        self.cv_results_["mean_rollout_error"] = rollout_errors.mean(axis=1)
        self.selection_order_ = np.array(by_score, dtype=int)

    def _refit(self, demos, certified, refits, previous=None):
        """Fit the first candidate of ``selection_order_`` on all the data
        (with unconstrained folds, the next ones until one certifies;
        ``refits`` keeps the fits made, by candidate parameters, for a second
        search to reuse; ``previous``: the warm start's state, used by a
        candidate of the previous fit's degrees); set ``best_index_``, ``best_score_``,
        ``tube_width_``, ``lead_in_``, ``trim_start_``. Returns its parameters,
        the :class:`CertifiedField` and its :func:`constraint_cost`."""
        candidates = self.cv_results_["params"]
        order = self.selection_order_.tolist()
        for attempt, index in enumerate(order[:1] if certified else order):
            params = candidates[index]
            key = tuple(sorted(params.items()))
            if key not in refits:
                Z, Zdot, weights = self._training_data(
                    *demos, **{name: params[name] for name in PRIOR_KEYS})
                warm = self._warm_start_cache(previous, params["alpha"], params["beta"])
                refits[key] = fit_certified_field(
                    Z, Zdot, sample_weight=weights, cache=warm, stop_at_floor=warm is not None,
                    **self._fit_options(params["alpha"], params["beta"],
                                         params["smoothing"], demos),
                )
            result = refits[key]
            if result.certificate.verified:
                break
        if attempt > 0 and result.certificate.verified:
            warn_user(
                f"the first {attempt} candidate(s) could not be certified on all "
                f"the data; refitted the next, {params}.", UserWarning,
            )
        self.best_index_ = index
        self.best_score_ = float(self.cv_results_["mean_test_score"][index])
        self.tube_width_ = params["tube_width"]
        self.lead_in_ = params["lead_in"]
        self.trim_start_ = params["trim_start"]
        return params, result, float(constraint_cost(result.field_loss, result.coef))

    def _certified_folds(self):
        """Whether the folds' candidates are certified fits to begin with (see
        ``fold_fits``)."""
        rollout = isinstance(self.scoring, str) and self.scoring in ("rollout", "rollout_mse")
        if self.fold_fits == "unconstrained" and rollout:
            raise ValueError(
                f"fold_fits='unconstrained' scores fields that may be unstable; "
                f"scoring={self.scoring!r} rolls them out: use fold_fits='certified' "
                "or 'auto'."
            )
        if self.fold_fits == "auto":
            return self.scoring is not None
        return self.fold_fits == "certified"


def _cv_results(candidates, scores, times, certified):
    """GridSearchCV-shaped results; a candidate with a failed fold scores NaN."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows
        mean = np.mean(scores, axis=1)
        std = np.std(scores, axis=1)
    order = np.argsort(np.where(np.isfinite(mean), -mean, np.inf), kind="stable")
    rank = np.empty(len(candidates), dtype=int)
    rank[order] = np.arange(1, len(candidates) + 1)
    results = {
        "params": candidates,
        **{f"param_{key}": np.array([c[key] for c in candidates]) for key in GRID_KEYS},
        **{f"split{k}_test_score": scores[:, k] for k in range(scores.shape[1])},
        "mean_test_score": mean,
        "std_test_score": std,
        "rank_test_score": rank,
        "mean_fit_time": times.mean(axis=1),
        "certified_fraction": certified.mean(axis=1),
    }
    return results
