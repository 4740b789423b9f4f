"""Fit a polynomial field with a verified Lyapunov certificate (pure core).

:func:`fit_certified_field` works in normalised coordinates (``z`` at the
origin, data inside the unit box; the estimator does the change of units).
It alternates convex steps on the bilinear decrease condition:

1. V-steps on the data (:func:`~._lyapunov.lyapunov_data_program`) at degree
   ``beta`` and at degree 1 (lifted to ``beta``), or the fixed quadratic ``V``
   when ``lyapunov="quadratic"``;
2. an f-step for each: elastic-net least squares subject to the SOS decrease
   condition for that ``V`` (:func:`field_program`); the best certified pair
   is kept. If none is feasible, the quadratic ``V`` (which always admits a
   certified field) is the start instead;
3. refinement: a V-step giving the current field the largest margin
   (:func:`~._lyapunov.lyapunov_margin_program`; the current field stays
   feasible), then an f-step, while the f-step's objective (the loss plus
   the curvature prior and the elastic net) improves. It never increases
   along the way.

Every candidate pair is verified by :func:`~._sos.check_decrease_certificate` after
its solve, whatever the solver's status, and only verified pairs are kept.
"""

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy import linalg, sparse

from ._conic import ProgramBuilder, solve_conic, triangle_indices, triangle_to_matrix
from ._exact import exact_decrease_certificate
from ._loss_factor import LossFactor, leading_factor, regression_factor
from ._lyapunov import (
    lyapunov_data_program,
    lyapunov_margin_program,
    quadratic_lyapunov_gram,
)
from ._polynomial import evaluate_monomials, monomial_exponents
from ._scales import rms_speed
from ._reduced_field import (
    eliminate_coefficients,
    prefer_reduced_program,
    reduced_field_program,
)
from ._smoothness import curvature_factor, smoothing_box
from ..exceptions import CertificateError
from ._sos import (
    HIGH_DEGREE_MARGIN,
    check_decrease_certificate,
    decrease_structure,
    gram_margins,
)
from ._threads import map_in_threads

__all__ = [
    "CertifiedField",
    "FieldLoss",
    "SearchCache",
    "constraint_cost",
    "data_loss",
    "data_lyapunov_starts",
    "field_loss",
    "field_objective",
    "field_program",
    "fit_certified_field",
    "unconstrained_coefficients",
]

@dataclass(frozen=True)
class CertifiedField:
    """Result of :func:`fit_certified_field` (normalised coordinates).

    Attributes
    ----------
    coef : ndarray of shape (n_field, n_dims)
        ``zdot_i = sum_k coef[k, i] z^field_exponents[k]``.
    lyapunov_gram : ndarray of shape (n_lyap, n_lyap)
        ``Q`` of ``V = m^T Q m``.
    certificate : Certificate
        The independent check of the pair (may be unverified: callers decide).
    structure : DecreaseStructure
        Monomial bases of ``f``, ``V`` and the decrease Gram matrix.
    lyapunov_path : str
        How ``V`` was obtained: ``"quadratic"`` or ``"data (beta=k)"``, with
        ``"+refined"`` when refinement lowered the loss.
    history : list of dict
        One entry per solve: step, solver status, solve time, loss, verified.
    field_loss : FieldLoss
        The f-steps' factored objective on the samples fitted (for
        :func:`constraint_cost` and :func:`unconstrained_coefficients`).
    n_iter : int
        Rounds of refinement run (a margin V-step and an f-step each; at
        most ``max_iter``).
    """

    coef: np.ndarray
    lyapunov_gram: np.ndarray
    certificate: object
    structure: object
    lyapunov_path: str
    history: list = field(default_factory=list)
    field_loss: object = None
    n_iter: int = 0


@dataclass(frozen=True)
class SearchCache:
    """What a search over degrees and smoothings computes once for its data.

    Each attribute is optional (``None``: computed by the fit).

    Attributes
    ----------
    features : ndarray of shape (n_samples, n_monomials)
        The monomials of ``Z`` at this or a higher degree than the fit's
        (only the first ``n_field`` columns are used).
    factored_samples : ndarray
        :func:`~._loss_factor.sample_factor` of ``(features, Zdot, weights)``,
        ``features`` as above (:func:`~._loss_factor.leading_factor` takes
        its leading part).
    lyapunov_starts : list of (ndarray, str)
        :func:`data_lyapunov_starts` of the same data and ``beta``.
    """

    features: object = None
    factored_samples: object = None
    lyapunov_starts: object = None


@dataclass(frozen=True)
class _Candidate:
    """One certified-or-not pair tried by the alternation (normalised
    coordinates): the field, the ``Q`` it was fitted for and how ``Q`` was
    found, its certificate, its data loss and the f-step's objective."""

    coef: np.ndarray
    lyapunov_gram: np.ndarray
    path: str
    certificate: object
    loss: float
    objective: float


class _Selection:
    """The best verified candidate so far, the last one tried and every
    verified one (the fallbacks of the exact proof)."""

    def __init__(self):
        self.best = None
        self.last = None
        self.verified = []

    def consider(self, candidate):
        """Keep ``candidate`` (None: its solve failed) if it verifies and
        lowers the objective; return whether it was kept."""
        if candidate is None:
            return False
        self.last = candidate
        if not candidate.certificate.verified:
            return False
        self.verified.append(candidate)
        if self.best is not None and candidate.objective >= self.best.objective:
            return False
        self.best = candidate
        return True

    def proved(self, prove):
        """The verified candidate of lowest objective whose certificate
        ``prove(candidate)`` verifies, with that certificate; when none does,
        the best candidate and its failed certificate."""
        first = None
        for candidate in sorted(self.verified, key=lambda c: c.objective):
            certificate = prove(candidate)
            if certificate.verified:
                return candidate, certificate
            first = first or (candidate, certificate)
        return first


def decrease_shift(structure, lyapunov_gram, *, eps, high_degree_margin=HIGH_DEGREE_MARGIN,
                   decay=0.0):
    """The matrix ``G`` must exceed in an f-step: ``diag(margins) + decay * E_Q``.

    With ``-grad V . f = w^T G w`` and ``V = w^T E_Q w``
    (:meth:`~._sos.DecreaseStructure.lyapunov_embedding`),
    ``G - decay E_Q >= diag(margins)`` proves ``Vdot <= -decay V`` on top of
    the margins' ``Vdot <= -eps |z|^2``.
    """
    margins = np.diag(gram_margins(structure.gram_exponents, eps, high_degree_margin))
    if decay == 0:
        return margins
    return margins + decay * structure.lyapunov_embedding(lyapunov_gram)


def add_terminal_rate(builder, structure, lyapunov_gram, rate):
    """Constrain the linear block of ``G`` to exceed ``2 rate Q_1``.

    ``Q_1`` is ``Q``'s block on the linear monomials, so ``z^T Q_1 z`` is the
    quadratic part of ``V`` and ``z^T G_1 z`` that of ``-grad V . f``: the
    constraint is on the field's linearisation ``A`` at the target alone,
    ``A^T Q_1 + Q_1 A <= -2 rate Q_1``, so that near the target ``|z|_{Q_1}``
    decays at least as ``exp(-rate t)``. Far from it nothing changes.
    """
    if rate == 0:
        return
    gram_linear = np.flatnonzero(structure.gram_exponents.sum(axis=1) == 1)
    n_gram = structure.gram_exponents.shape[0]
    size = gram_linear.size
    rows, cols = triangle_indices(size)
    full_rows, full_cols = triangle_indices(n_gram)
    lookup = {(int(r), int(c)): k for k, (r, c) in enumerate(zip(full_rows, full_cols))}
    picked = [lookup[(int(gram_linear[r]), int(gram_linear[c]))] for r, c in zip(rows, cols)]
    select = sparse.csr_matrix((np.ones(len(picked)), (np.arange(len(picked)), picked)),
                               shape=(len(picked), structure.n_gram_tri))
    embedded = structure.lyapunov_embedding(lyapunov_gram)[np.ix_(gram_linear, gram_linear)]
    builder.add_variables("terminal", len(picked))
    builder.add_equality({"terminal": sparse.identity(len(picked)), "gram": -select},
                         np.zeros(len(picked)))
    builder.add_psd_triangle("terminal", size, shift=2.0 * rate * embedded)


def field_program(structure, lyapunov_gram, R, B, transform, *, eps, lambda1, lambda2,
                  high_degree_margin=HIGH_DEGREE_MARGIN, output_scale=None, decay=0.0):
    """The f-step: regression of the field subject to the decrease condition.

    Parameters
    ----------
    structure : DecreaseStructure
    lyapunov_gram : ndarray of shape (n_lyap, n_lyap)
        Fixed ``Q``.
    R, B : ndarray of shape (n_field, n_field) and (n_field, n_dims)
        Loss factor: the loss is ``1/2 |R C - B|^2`` + const.
    transform : ndarray of shape (n_field, n_field)
        The program's variables are ``D`` with ``C = transform @ D``.
    eps : float
        Margin of ``G`` (see :func:`~._sos.gram_margins`).
    lambda1, lambda2 : float
        Elastic-net weights on ``C``: ``lambda1 |C|_1 + lambda2 |C|_F^2``.
    high_degree_margin : float, default=HIGH_DEGREE_MARGIN
        Margin of ``G`` on the monomials of degree >= 2, relative to ``eps``.
    output_scale : ndarray of shape (n_dims,), default=None
        Weight of each velocity component in the loss: the loss is
        ``1/2 |R C diag(output_scale) - B|^2`` (``None``: all ones).
    decay : float, default=0.0
        Decay rate ``gamma`` to prove on top, ``Vdot <= -gamma V``, in the
        program's time unit (:func:`decrease_shift`).

    Returns
    -------
    builder : ProgramBuilder
        Blocks ``"coef"`` (``D`` row-major) and ``"gram"`` (triangle of ``G``).
    """
    n_dims, n_coef = structure.n_dims, structure.n_field * structure.n_dims
    rows, cols = triangle_indices(lyapunov_gram.shape[0])
    to_coef = sparse.kron(sparse.csr_matrix(transform), sparse.identity(n_dims))
    builder = ProgramBuilder()
    builder.add_variables("coef", n_coef)
    builder.add_variables("gram", structure.n_gram_tri)
    output_scale = np.ones(n_dims) if output_scale is None else output_scale
    builder.add_least_squares(
        {"coef": sparse.kron(sparse.csr_matrix(R @ transform), sparse.diags(output_scale))},
        B.ravel(),
    )
    if lambda2 > 0:
        builder.add_least_squares(
            {"coef": np.sqrt(2.0 * lambda2) * to_coef}, np.zeros(n_coef)
        )
    if lambda1 > 0:
        identity = sparse.identity(n_coef)
        builder.add_variables("abs_coef", n_coef)
        builder.add_inequality({"coef": to_coef, "abs_coef": -identity}, np.zeros(n_coef))
        builder.add_inequality({"coef": -to_coef, "abs_coef": -identity}, np.zeros(n_coef))
        builder.add_linear_cost("abs_coef", lambda1)
    # -(grad V . f) = w^T G w, monomial by monomial
    derivative = structure.derivative_map_for_lyapunov(lyapunov_gram[rows, cols])
    builder.add_equality(
        {"coef": derivative @ to_coef, "gram": structure.gram_map},
        np.zeros(derivative.shape[0]),
    )
    builder.add_psd_triangle(
        "gram", structure.gram_exponents.shape[0],
        shift=decrease_shift(structure, lyapunov_gram, eps=eps,
                             high_degree_margin=high_degree_margin, decay=decay),
    )
    return builder


def _lift_gram(Q, basis, eps):
    """Embed a quadratic ``V1 = z^T Q z`` into the basis ``m`` of degree <= beta.

    The lifted ``V = V1 + V1^2 + (eps-sized terms)`` has the level sets of
    ``V1`` up to the small terms (``V1^2`` is ``m2^T q q^T m2`` with ``q`` the
    coefficients of ``V1`` on the degree-2 monomials ``m2``), so a field that
    ``V1`` certifies nearly satisfies the higher-degree condition too.
    A ``Q`` already of the basis' size is only renormalised to trace 1.
    """
    degrees = basis.sum(axis=1)
    if Q.shape[0] == basis.shape[0]:
        return Q / np.trace(Q)
    lifted = np.eye(basis.shape[0]) * 2 * eps
    linear = np.flatnonzero(degrees == 1)
    lifted[np.ix_(linear, linear)] = Q
    square = np.flatnonzero(degrees == 2)
    pair = basis[square]
    # coefficient of z_i z_j in z^T Q z: Q_ii, or 2 Q_ij for i != j
    i = np.argmax(pair, axis=1)
    j = pair.shape[1] - 1 - np.argmax(pair[:, ::-1], axis=1)
    q = np.where(i == j, 1.0, 2.0) * Q[i, j]
    lifted[np.ix_(square, square)] += np.outer(q, q) / (q @ q)
    return lifted / np.trace(lifted)


class FieldLoss(NamedTuple):
    """The f-step's objective for one data set, factored (:func:`field_loss`).

    Attributes
    ----------
    features : ndarray of shape (n_samples, n_field)
        The field's monomials at the samples.
    targets : ndarray of shape (n_samples, n_dims)
        The samples' velocities.
    weights : ndarray of shape (n_samples,)
        Their weights (summing to one).
    output_scale : ndarray of shape (n_dims,)
    speed_scale : float
        The f-step solves for ``coef / speed_scale`` (RMS demonstrated speed).
    penalty_rows : ndarray of shape (n_rows, n_field) or None
        Factor of the curvature prior on ``coef / speed_scale * output_scale``.
    factor : LossFactor
        ``1/2 |R W - B|^2``, ``W = coef / speed_scale * output_scale``, the
        data term and the prior together.
    """

    features: np.ndarray
    targets: np.ndarray
    weights: np.ndarray
    output_scale: np.ndarray
    speed_scale: float
    penalty_rows: object
    factor: LossFactor


def field_loss(Z, Zdot, weights, field_exponents, *, output_scale=None, smoothing=0.0,
               features=None, factored_samples=None, curvature=None):
    """The f-step's least-squares objective, factored once (see :class:`FieldLoss`).

    ``weights`` sum to one; the curvature prior's region is
    :func:`~._smoothness.smoothing_box` of ``Z``; ``features`` and
    ``factored_samples`` are those of a search at this or a higher degree
    (see :class:`SearchCache`); ``curvature`` is
    :func:`~._smoothness.curvature_factor` of ``field_exponents`` on that box,
    when a search over smoothings has computed it (it does not depend on the
    smoothing).
    """
    n_field = field_exponents.shape[0]
    output_scale = (np.ones(Z.shape[1]) if output_scale is None
                    else np.asarray(output_scale, dtype=float))
    features = (evaluate_monomials(Z, field_exponents) if features is None
                else features[:, :n_field])
    # solve for f / speed_scale so that eps and the penalties are relative
    scaled_targets = Zdot * output_scale
    speed_scale = rms_speed(scaled_targets, weights)
    penalty_rows = None
    if smoothing > 0:
        if curvature is None:
            curvature = curvature_factor(field_exponents, *smoothing_box(Z))
        penalty_rows = np.sqrt(2.0 * smoothing) * curvature
    samples = None
    if factored_samples is not None:  # of (features at some degree, Zdot)
        samples = leading_factor(factored_samples, factored_samples.shape[1] - Z.shape[1],
                                 n_field)
        samples[:, n_field:] *= output_scale / speed_scale
    factor = regression_factor(features, scaled_targets / speed_scale, weights, penalty_rows,
                               samples=samples)
    return FieldLoss(features, Zdot, weights, output_scale, speed_scale, penalty_rows, factor)


def data_loss(loss, coef):
    """``1/2 sum_s w_s |(f(z_s) - zdot_s) * output_scale|^2`` of a field."""
    residual = (loss.features @ coef - loss.targets) * loss.output_scale
    return 0.5 * float(loss.weights @ np.sum(residual**2, axis=1))


def field_objective(loss, coef, data=None):
    """The f-step's objective without the elastic net: the data loss
    (``data``, when already computed) relative to ``speed_scale**2`` plus the
    curvature prior."""
    value = (data_loss(loss, coef) if data is None else data) / loss.speed_scale**2
    if loss.penalty_rows is not None:
        scaled = coef / loss.speed_scale * loss.output_scale
        value += 0.5 * float(np.sum((loss.penalty_rows @ scaled) ** 2))
    return value


def constraint_cost(loss, coef):
    """How much the decrease condition costs a field: the relative increase of
    its :func:`field_objective` over the unconstrained minimiser's (0 when the
    condition does not bind)."""
    free = field_objective(loss, unconstrained_coefficients(loss))
    return field_objective(loss, coef) / max(free, np.finfo(float).tiny) - 1.0


def unconstrained_coefficients(loss):
    """The minimiser of a :class:`FieldLoss` without the decrease condition:
    the field the same data and prior give when stability is not asked for
    (a least-squares solve on the small factor)."""
    scaled = linalg.lstsq(loss.factor.R, loss.factor.B, check_finite=False)[0]
    return scaled * loss.speed_scale / loss.output_scale


class _Fitter:
    """State of one call of :func:`fit_certified_field`."""

    def __init__(self, Z, Zdot, weights, structure, eps, lambda1, lambda2, solver,
                 solver_options, output_scale=None, smoothing=0.0, cache=SearchCache(),
                 decay_rate=0.0, terminal_rate=0.0):
        self.Z, self.Zdot, self.weights = Z, Zdot, weights
        self.structure = structure
        self.eps, self.lambda1, self.lambda2 = eps, lambda1, lambda2
        self.solver, self.solver_options = solver, solver_options
        self.field_loss = field_loss(Z, Zdot, weights, structure.field_exponents,
                                     output_scale=output_scale, smoothing=smoothing,
                                     features=cache.features,
                                     factored_samples=cache.factored_samples)
        self.output_scale = self.field_loss.output_scale
        self.speed_scale = self.field_loss.speed_scale
        # the programs' time unit is the data's divided by speed_scale
        self.decay = float(decay_rate) / self.speed_scale
        self.terminal = float(terminal_rate) / self.speed_scale
        factor = self.field_loss.factor
        self.R, self.B, self.transform = factor.R, factor.B, factor.transform
        # the elimination inverts R: only where the preconditioner could
        self.eliminate_coefficients = factor.whitened and prefer_reduced_program(
            structure, lambda1=lambda1, lambda2=lambda2)
        self.history = []

    def _solve(self, builder, step, history=None):
        return _solve_recorded(builder, step, self.solver, self.solver_options,
                               self.history if history is None else history)

    def loss(self, coef):
        return data_loss(self.field_loss, coef)

    def objective(self, coef, loss=None):
        """What the f-step minimises (velocities relative to ``speed_scale``):
        the data loss (``loss``, when already computed) plus the curvature
        prior and the elastic net."""
        scaled = coef / self.speed_scale
        return (field_objective(self.field_loss, coef, loss)
                + self.lambda2 * float(np.sum(scaled**2))
                + self.lambda1 * float(np.sum(np.abs(scaled))))

    def _field_program(self, lyapunov_gram, margin, elimination):
        # the f-step's program and the map from its solution to C / speed_scale:
        # over the Gram matrix alone when the coefficients were eliminated,
        # else over (C, G)
        if elimination is not None:
            shift = decrease_shift(self.structure, lyapunov_gram, eps=self.eps,
                                   high_degree_margin=margin, decay=self.decay)
            reduced = reduced_field_program(self.structure, elimination, eps=self.eps,
                                            high_degree_margin=margin, shift=shift)
            add_terminal_rate(reduced.builder, self.structure, lyapunov_gram, self.terminal)
            return reduced.builder, reduced.coefficients
        builder = field_program(
            self.structure, lyapunov_gram, self.R, self.B, self.transform,
            eps=self.eps, lambda1=self.lambda1, lambda2=self.lambda2,
            high_degree_margin=margin, output_scale=self.output_scale, decay=self.decay,
        )
        add_terminal_rate(builder, self.structure, lyapunov_gram, self.terminal)
        n_dims = self.structure.n_dims
        return builder, lambda x: self.transform @ builder.block(x, "coef").reshape(-1, n_dims)

    def field_step(self, lyapunov_gram, path, history=None):
        """f-step for fixed Q found by ``path``; returns a :class:`_Candidate`
        or None (the solve failed).

        When the solve succeeds but the repaired Gram matrix falls short of
        positive definite (an ill-conditioned problem whose solver error
        exceeds the small high-degree margin), the step is solved once more
        with a 10 times larger high-degree margin.
        """
        elimination = None
        if self.eliminate_coefficients:  # independent of the margin: once per step
            elimination = eliminate_coefficients(self.structure, lyapunov_gram, self.R, self.B,
                                                 output_scale=self.output_scale)
        for margin in (HIGH_DEGREE_MARGIN, 10 * HIGH_DEGREE_MARGIN):
            builder, coefficients = self._field_program(lyapunov_gram, margin, elimination)
            solution, record = self._solve(builder, f"f-step ({path})", history)
            if not solution.success:
                record["verified"] = False
                return None
            coef = coefficients(solution.x) * self.speed_scale
            gram = triangle_to_matrix(
                builder.block(solution.x, "gram"), self.structure.gram_exponents.shape[0]
            )
            certificate = check_decrease_certificate(
                self.structure, lyapunov_gram, coef, gram * self.speed_scale, eps=self.eps
            )
            record["verified"] = certificate.verified
            record["loss"] = self.loss(coef)
            record["objective"] = self.objective(coef, record["loss"])
            if certificate.verified:
                break
        return _Candidate(coef, lyapunov_gram, path, certificate, record["loss"],
                          record["objective"])

    def field_steps(self, steps):
        """:meth:`field_step` for each ``(lyapunov_gram, path)``: independent
        solves, run in parallel threads (Clarabel releases the GIL); results
        and history records in the order given."""
        def run(args):
            records = []
            return self.field_step(*args, history=records), records

        results = map_in_threads(run, steps)
        for _, records in results:
            self.history.extend(records)
        return [attempt for attempt, _ in results]

    def lyapunov_step(self, builder, n_basis, step):
        """A V-step on a basis of ``n_basis`` monomials; returns Q or None."""
        return _lyapunov_solve(builder, n_basis, step, self.solver, self.solver_options,
                               self.history)


def _solve_recorded(builder, step, solver, solver_options, history):
    # solve a built program and append what happened to history
    solution = solve_conic(builder.build(), solver, solver_options=solver_options)
    record = {"step": step, "status": solution.status, "retried": solution.retried,
              "solve_time": solution.solve_time, "setup_time": solution.setup_time}
    history.append(record)
    return solution, record


def _lyapunov_solve(builder, n_basis, step, solver, solver_options, history):
    solution, _ = _solve_recorded(builder, step, solver, solver_options, history)
    if not solution.success:
        return None
    return triangle_to_matrix(builder.block(solution.x, "lyap"), n_basis)


def data_lyapunov_starts(Z, Zdot, weights, *, beta, eps, solver="CLARABEL",
                         solver_options=None):
    """Lyapunov functions learned from the data alone: the starts of the alternation.

    V-steps (:func:`~._lyapunov.lyapunov_data_program`) at degree ``beta``
    and at degree 1, each lifted to the basis of degree ``beta``. They
    depend on the data and ``(beta, eps)`` only, not on the field's degree
    or penalties, so a search over those computes them once
    (``lyapunov_starts`` of :func:`fit_certified_field`).

    Parameters
    ----------
    Z, Zdot : ndarray of shape (n_samples, n_dims)
    weights : ndarray of shape (n_samples,)
        Sample weights summing to one.
    beta : int
    eps : float
    solver, solver_options : see :func:`fit_certified_field`

    Returns
    -------
    starts : list of (ndarray, str)
        ``(Q, path)`` pairs for the solves that succeeded, ``Q`` on the
        basis of degree ``1..beta``.
    history : list of dict
        One record per solve.
    """
    n_dims = Z.shape[1]
    basis = monomial_exponents(n_dims, 1, beta)
    starts, history = [], []
    for degree in sorted({beta, 1}, reverse=True):
        # the V learned at degree 1 lifted to beta: a second start that
        # can only help, as the data V of higher degree may fit f badly
        degree_basis = monomial_exponents(n_dims, 1, degree)
        Q_data = _lyapunov_solve(
            lyapunov_data_program(Z, Zdot, weights, degree_basis, eps=eps),
            len(degree_basis), f"V-step (data, beta={degree})", solver, solver_options,
            history,
        )
        if Q_data is not None:
            starts.append((_lift_gram(Q_data, basis, eps), f"data (beta={degree})"))
    return starts, history


def fit_certified_field(
    Z,
    Zdot,
    *,
    alpha,
    beta,
    lyapunov="learned",
    eps=1e-2,
    lambda1=0.0,
    lambda2=0.0,
    sample_weight=None,
    max_iter=5,
    tol=1e-2,
    solver="CLARABEL",
    solver_options=None,
    output_scale=None,
    smoothing=0.0,
    cache=None,
    exact=True,
    decay_rate=0.0,
    terminal_rate=0.0,
    stop_at_floor=False,
):
    """Fit ``zdot = f(z)`` and a Lyapunov function certifying ``z -> 0``.

    Parameters
    ----------
    Z, Zdot : ndarray of shape (n_samples, n_dims)
        Positions and velocities in normalised coordinates (attractor at 0).
    alpha, beta : int
        Half-degrees of ``f`` (degree ``2*alpha - 1``) and ``V`` (``2*beta``).
    lyapunov : {"learned", "quadratic"}, default="learned"
        Learn ``Q`` or fix ``V = |z|^2`` (``beta`` is then ignored).
    eps : float, default=1e-2
        Margins ``Q >= eps I`` and, on the linear monomials, ``G >= eps I``
        (so ``Vdot <= -eps |z|^2`` with velocities divided by their RMS); see
        :func:`~._sos.gram_margins`.
    lambda1, lambda2 : float, default=0.0
        Elastic-net weights on the coefficients of ``f / rms_speed``.
    sample_weight : ndarray of shape (n_samples,), default=None
    max_iter : int, default=5
        Maximum rounds of (margin V-step, f-step) refinement.
    tol : float, default=1e-2
        Refinement stops when the objective improves by less than this fraction.
    solver : str, default="CLARABEL"
    solver_options : dict, default=None
    output_scale : ndarray of shape (n_dims,), default=None
        Weight of each velocity component in the loss, ``1/2 sum_s w_s
        |(f(z_s) - zdot_s) * output_scale|^2``: with coordinates scaled per
        axis, ``z = u / output_scale``, this is the loss in the isotropic
        coordinates ``u``. ``None``: all ones.
    smoothing : float, default=0.0
        Weight of the curvature prior (:mod:`~._smoothness`), over
        :func:`~._smoothness.smoothing_box` of ``Z``.
    cache : SearchCache, default=None
        What a search has computed once for these data (features, their
        factor, the data V-steps); ``None``: everything is computed here.
    exact : bool, default=True
        Prove the chosen pair in exact arithmetic
        (:func:`~._exact.exact_decrease_certificate`, milliseconds); the
        steps of the search are checked in floating point
        (:func:`~._sos.check_decrease_certificate`). ``False`` (a search's
        fold fits) keeps the floating-point certificate.
    decay_rate : float, default=0.0
        A rate ``gamma >= 0`` (per unit of the data's time) to prove on top:
        ``Vdot <= -gamma V`` everywhere (:func:`decrease_shift`), so that
        ``V`` falls by ``exp(-gamma t)`` from any start.
    terminal_rate : float, default=0.0
        A rate ``r >= 0`` (per unit of the data's time) asked of the field's
        linearisation at the target (:func:`add_terminal_rate`): near the
        target the distance decays at least as ``exp(-r t)``. It shapes the
        fit only; the proof does not depend on it.
    stop_at_floor : bool, default=False
        Start no refinement round that cannot pass its own test: the
        objective cannot fall below the unconstrained minimum of the same
        loss (:func:`unconstrained_coefficients`; the decrease condition and
        the elastic net only add to it), so once the best pair is within
        ``tol`` of it no round can lower it by more than ``tol``. A warm
        start (``warm_start=True``) sets it: from the previous ``V`` the
        first f-step is often there already.

    Returns
    -------
    result : CertifiedField
        The verified pair with the lowest objective; if no pair verified,
        the last one tried, with ``certificate.verified`` False.
    """
    Z = np.asarray(Z, dtype=float)
    Zdot = np.asarray(Zdot, dtype=float)
    n_samples, n_dims = Z.shape
    weights = np.ones(n_samples) if sample_weight is None else np.asarray(sample_weight, float)
    weights = weights / weights.sum()
    cache = SearchCache() if cache is None else cache
    quadratic = lyapunov == "quadratic"
    structure = decrease_structure(n_dims, alpha, 1 if quadratic else beta)
    fitter = _Fitter(Z, Zdot, weights, structure, eps, lambda1, lambda2, solver,
                     solver_options, output_scale, smoothing, cache, decay_rate=decay_rate,
                     terminal_rate=terminal_rate)
    # V = |x - x*|^2 (isotropic in the user's coordinates) plus small higher terms
    Q_quadratic = quadratic_lyapunov_gram(
        structure.lyapunov_exponents, higher_weight=10 * eps,
        axis_weight=fitter.output_scale, min_eigenvalue=2 * eps,
    )
    selection, n_iter = _Selection(), 0
    if quadratic:
        selection.consider(fitter.field_step(Q_quadratic, "quadratic"))
    else:
        starts = cache.lyapunov_starts
        if starts is None:
            starts, records = data_lyapunov_starts(
                Z, Zdot, weights, beta=beta, eps=eps, solver=solver,
                solver_options=solver_options,
            )
            fitter.history.extend(records)
        # the starts' f-steps do not depend on each other: solved side by side
        for candidate in fitter.field_steps(starts):
            selection.consider(candidate)
        if selection.best is None:
            # the data V left no certified field: start from a feasible pair
            selection.consider(fitter.field_step(Q_quadratic, "quadratic"))
        if selection.best is not None:
            n_iter = _refine(fitter, selection, max_iter=max_iter, tol=tol,
                             stop_at_floor=stop_at_floor)
    chosen = selection.best if selection.best is not None else selection.last
    if chosen is None:
        statuses = "; ".join(f"{h['step']}: {h['status']}" for h in fitter.history)
        raise CertificateError(
            f"could not certify stability for alpha={alpha}, beta={beta}: every "
            f"solve failed ({statuses}). Try a smaller alpha or another solver."
        )
    certificate = chosen.certificate
    if exact and certificate.verified:
        # the floating-point check passed; should the exact proof not, the next
        # verified candidate is tried before the fit is called uncertified
        chosen, certificate = selection.proved(lambda c: exact_decrease_certificate(
            structure, c.lyapunov_gram, c.coef, c.certificate.gram, eps=eps))
    return CertifiedField(
        coef=chosen.coef,
        lyapunov_gram=chosen.lyapunov_gram,
        certificate=certificate,
        structure=structure,
        lyapunov_path=chosen.path,
        history=fitter.history,
        field_loss=fitter.field_loss,
        n_iter=n_iter,
    )


def _refine(fitter, selection, *, max_iter, tol, stop_at_floor=False):
    """Alternate margin V-steps and f-steps from the best pair while each
    round lowers the objective by more than ``tol`` (at most ``max_iter``);
    returns the number of rounds run. ``stop_at_floor``: no round once the
    best objective is within ``tol`` of the unconstrained minimum, which no
    round can go below (see :func:`fit_certified_field`)."""
    floor = (field_objective(fitter.field_loss, unconstrained_coefficients(fitter.field_loss))
             if stop_at_floor else -np.inf)
    for n_iter in range(1, max_iter + 1):
        best = selection.best
        if best.objective - floor <= tol * best.objective:
            return n_iter - 1
        Q = fitter.lyapunov_step(
            lyapunov_margin_program(fitter.structure, best.coef / fitter.speed_scale,
                                    eps=fitter.eps, decay=fitter.decay),
            len(fitter.structure.lyapunov_exponents),
            "V-step (margin for f)",
        )
        path = best.path if best.path.endswith("+refined") else best.path + "+refined"
        if (Q is None or not selection.consider(fitter.field_step(Q, path))
                or selection.best.objective > best.objective * (1 - tol)):
            return n_iter
    return max_iter
