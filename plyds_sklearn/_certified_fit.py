"""Fit a polynomial field with a verified Lyapunov certificate (pure core).

:func:`fit_certified_field` works in normalised coordinates (``z`` at the
origin, data inside the unit box; the estimator does the change of units).
It alternates convex steps on the bilinear decrease condition:

1. V-step on the data (:func:`~._lyapunov.lyapunov_data_program`), or the
   fixed quadratic ``V`` when ``lyapunov="quadratic"``;
2. f-step: elastic-net least squares subject to the SOS decrease condition
   for that ``V`` (:func:`field_program`);
3. if the f-step was infeasible for the data ``V``, restart from the quadratic
   ``V`` (always feasible, e.g. with ``f = -z``) and alternate: a V-step that
   keeps the current field certified (so the next f-step is feasible), then an
   f-step. Training loss never increases along the way.

Every candidate pair is verified by :func:`~._sos.verify_certificate` after
its solve, whatever the solver's status, and only verified pairs are kept.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy import linalg, sparse

from ._conic import ProgramBuilder, solve_conic, triangle_indices, triangle_to_matrix
from ._lyapunov import (
    lyapunov_data_program,
    lyapunov_sos_program,
    quadratic_lyapunov_gram,
)
from ._polynomial import evaluate_monomials
from .exceptions import CertificateError
from ._sos import decrease_structure, verify_certificate

__all__ = ["CertifiedField", "fit_certified_field", "field_program"]

# beyond this condition number of the scaled factor, do not invert it
_MAX_CONDITION = 1e8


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
    training_loss : float
        Weighted ``1/2 mean |f(z) - zdot|^2`` on the training data.
    lyapunov_path : str
        How ``V`` was obtained: ``"quadratic"``, ``"data"`` or
        ``"quadratic+refined"`` (the data V-step left no feasible field).
    history : list of dict
        One entry per solve: step, solver status, solve time, loss, verified.
    """

    coef: np.ndarray
    lyapunov_gram: np.ndarray
    certificate: object
    structure: object
    training_loss: float
    lyapunov_path: str
    history: list = field(default_factory=list)


def _regression_factor(features, targets, weights):
    """Small factor of the weighted least-squares loss, and a preconditioner.

    Returns ``(R, B, transform)`` with ``1/2 sum_s w_s |features_s C - targets_s|^2
    = 1/2 |R C - B|^2 + const`` (one QR of ``[features | targets]``; the SDP
    never sees the samples), and ``transform`` such that ``C = transform @ D``
    makes the loss ``1/2 |R transform D - B|^2`` well conditioned: it is
    ``R^-1`` after column equilibration, unless ``R`` is near-singular.
    """
    root_w = np.sqrt(weights)[:, None]
    column_scale = 1.0 / np.maximum(np.sqrt(weights @ features**2), 1e-300)
    n_features = features.shape[1]
    stacked = root_w * np.hstack([features * column_scale, targets])
    upper = linalg.qr(stacked, mode="r", overwrite_a=True, check_finite=False)[0]
    R_scaled = upper[:n_features, :n_features]
    B = upper[:n_features, n_features:]
    R = R_scaled / column_scale  # factor for the unscaled coefficients
    if np.linalg.cond(R_scaled) < _MAX_CONDITION:
        inverse = linalg.solve_triangular(R_scaled, np.eye(n_features))
        transform = column_scale[:, None] * inverse
    else:  # too few distinct samples for the degree: scale columns only
        transform = np.diag(column_scale)
    return R, B, transform


def field_program(structure, lyapunov_gram, R, B, transform, *, eps, lambda1, lambda2):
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
        Margin ``G >= eps I``.
    lambda1, lambda2 : float
        Elastic-net weights on ``C``: ``lambda1 |C|_1 + lambda2 |C|_F^2``.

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
    builder.add_least_squares(
        {"coef": sparse.kron(sparse.csr_matrix(R @ transform), sparse.identity(n_dims))},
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
    # -(grad V . f) = w^T G w, monomial by monomial (odd top degree against 0)
    derivative = structure.derivative_map_for_lyapunov(lyapunov_gram[rows, cols])
    builder.add_equality(
        {"coef": derivative @ to_coef, "gram": structure.gram_map},
        np.zeros(derivative.shape[0]),
    )
    builder.add_psd_triangle("gram", structure.gram_exponents.shape[0], shift=eps)
    return builder


def _remove_top_degree(structure, lyapunov_gram, coef):
    # Project C (min-norm) so the coefficients of grad V . f that no sum of
    # squares can match are zero up to rounding, not merely to solver tolerance.
    rows, cols = triangle_indices(lyapunov_gram.shape[0])
    derivative = structure.derivative_map_for_lyapunov(lyapunov_gram[rows, cols])
    top = derivative[np.flatnonzero(structure.unmatched)].toarray()
    if top.shape[0] == 0:
        return coef
    c = coef.ravel()
    correction = np.linalg.lstsq(top, top @ c, rcond=None)[0]
    return (c - correction).reshape(coef.shape)


class _Fitter:
    """State of one call of :func:`fit_certified_field`."""

    def __init__(self, Z, Zdot, weights, structure, eps, lambda1, lambda2, solver,
                 solver_options):
        self.Z, self.Zdot, self.weights = Z, Zdot, weights
        self.structure = structure
        self.eps, self.lambda1, self.lambda2 = eps, lambda1, lambda2
        self.solver, self.solver_options = solver, solver_options
        self.features = evaluate_monomials(Z, structure.field_exponents)
        # solve for f / speed_scale so that eps and the penalties are relative
        self.speed_scale = float(np.sqrt(weights @ np.sum(Zdot**2, axis=1)))
        self.R, self.B, self.transform = _regression_factor(
            self.features, Zdot / self.speed_scale, weights
        )
        self.history = []

    def _solve(self, builder, step):
        solution = solve_conic(
            builder.build(), self.solver, solver_options=self.solver_options
        )
        record = {"step": step, "status": solution.status,
                  "solve_time": solution.solve_time, "setup_time": solution.setup_time}
        self.history.append(record)
        return solution, record

    def loss(self, coef):
        residual = self.features @ coef - self.Zdot
        return 0.5 * float(self.weights @ np.sum(residual**2, axis=1))

    def field_step(self, lyapunov_gram, step):
        """f-step for fixed Q; returns (coef, certificate) or None."""
        builder = field_program(
            self.structure, lyapunov_gram, self.R, self.B, self.transform,
            eps=self.eps, lambda1=self.lambda1, lambda2=self.lambda2,
        )
        solution, record = self._solve(builder, step)
        if not solution.success:
            record["verified"] = False
            return None
        coef = self.transform @ builder.block(solution.x, "coef").reshape(
            -1, self.structure.n_dims
        )
        coef = _remove_top_degree(self.structure, lyapunov_gram, coef * self.speed_scale)
        gram = triangle_to_matrix(
            builder.block(solution.x, "gram"), self.structure.gram_exponents.shape[0]
        )
        certificate = verify_certificate(
            self.structure, lyapunov_gram, coef, gram * self.speed_scale, eps=self.eps
        )
        record["verified"] = certificate.verified
        record["loss"] = self.loss(coef)
        return coef, certificate

    def lyapunov_step(self, builder, step):
        """A V-step; returns Q or None."""
        solution, record = self._solve(builder, step)
        if not solution.success:
            return None
        n_basis = self.structure.lyapunov_exponents.shape[0]
        return triangle_to_matrix(builder.block(solution.x, "lyap"), n_basis)


def fit_certified_field(
    Z,
    Zdot,
    *,
    alpha,
    beta,
    lyapunov="learned",
    eps=1e-3,
    lambda1=0.0,
    lambda2=0.0,
    sample_weight=None,
    max_iter=5,
    tol=1e-4,
    solver="CLARABEL",
    solver_options=None,
):
    """Fit ``zdot = f(z)`` and a Lyapunov function certifying ``z -> 0``.

    Parameters
    ----------
    Z, Zdot : ndarray of shape (n_samples, n_dims)
        Positions and velocities in normalised coordinates (attractor at 0).
    alpha, beta : int
        Half-degrees of ``f`` (degree ``2*alpha``) and ``V`` (``2*beta``).
    lyapunov : {"learned", "quadratic"}, default="learned"
        Learn ``Q`` or fix ``V = |z|^2`` (``beta`` is then ignored).
    eps : float, default=1e-3
        Margins ``Q >= eps I`` and ``G >= eps I`` (``G`` scaled by the RMS
        demonstrated speed).
    lambda1, lambda2 : float, default=0.0
        Elastic-net weights on the coefficients of ``f / rms_speed``.
    sample_weight : ndarray of shape (n_samples,), default=None
    max_iter : int, default=5
        Maximum (V, f) refinement rounds after a fallback to quadratic ``V``.
    tol : float, default=1e-4
        Refinement stops when the loss improves by less than this fraction.
    solver : str, default="CLARABEL"
    solver_options : dict, default=None

    Returns
    -------
    result : CertifiedField
        The verified pair with the lowest training loss; if no pair verified,
        the last one tried, with ``certificate.verified`` False.
    """
    Z = np.asarray(Z, dtype=float)
    Zdot = np.asarray(Zdot, dtype=float)
    n_samples, n_dims = Z.shape
    weights = np.ones(n_samples) if sample_weight is None else np.asarray(sample_weight, float)
    weights = weights / weights.sum()
    quadratic = lyapunov == "quadratic"
    structure = decrease_structure(n_dims, alpha, 1 if quadratic else beta)
    fitter = _Fitter(Z, Zdot, weights, structure, eps, lambda1, lambda2, solver,
                     solver_options)

    basis = structure.lyapunov_exponents
    Q_quadratic = quadratic_lyapunov_gram(basis, higher_weight=10 * eps)
    best, last = None, None

    def consider(Q, attempt, path):
        nonlocal best, last
        if attempt is None:
            return False
        coef, certificate = attempt
        last = (coef, Q, certificate, path)
        if not certificate.verified:
            return False
        loss = fitter.loss(coef)
        if best is None or loss < best[4]:
            best = (coef, Q, certificate, path, loss)
        return True

    if quadratic:
        consider(Q_quadratic, fitter.field_step(Q_quadratic, "f-step"), "quadratic")
    else:
        Q_data = fitter.lyapunov_step(
            lyapunov_data_program(Z, Zdot, weights, basis, eps=eps), "V-step (data)"
        )
        if Q_data is not None:
            consider(Q_data, fitter.field_step(Q_data, "f-step"), "data")
        if best is None:
            # the data V left no certified field: start from a feasible pair
            consider(Q_quadratic, fitter.field_step(Q_quadratic, "f-step"), "quadratic")
            for _ in range(max_iter if best is not None else 0):
                coef, Q_prev, _, _, loss = best
                Q = fitter.lyapunov_step(
                    lyapunov_sos_program(
                        Z, Zdot, weights, structure, coef / fitter.speed_scale, eps=eps
                    ),
                    "V-step (keeps f certified)",
                )
                if Q is None or not consider(
                    Q, fitter.field_step(Q, "f-step"), "quadratic+refined"
                ):
                    break
                if best[4] > loss * (1 - tol):
                    break

    chosen = best if best is not None else last
    if chosen is None:
        statuses = "; ".join(f"{h['step']}: {h['status']}" for h in fitter.history)
        raise CertificateError(
            f"could not certify stability for alpha={alpha}, beta={beta}: every "
            f"solve failed ({statuses}). Try a smaller alpha or another solver."
        )
    coef, Q, certificate, path = chosen[:4]
    return CertifiedField(
        coef=coef,
        lyapunov_gram=Q,
        certificate=certificate,
        structure=structure,
        training_loss=fitter.loss(coef),
        lyapunov_path=path,
        history=fitter.history,
    )
