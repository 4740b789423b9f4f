"""The f-step with the field's coefficients eliminated in closed form.

For a fixed ``V`` the f-step (:func:`~._certified_fit.field_program`) is

    minimise    1/2 |R C S - B|^2
    subject to  derivative @ vec(C) = -gram_map @ g,   G(g) >= margins,

a least squares in ``C`` under linear equalities that tie it to the Gram
matrix. With ``Y = R C S`` the equalities read ``A vec(Y) = -M g`` and, for a
fixed ``g``, the best ``Y`` is the projection of ``B`` onto that affine set:
with ``A^T = Q1 R1`` (thin QR), ``Y = B - Q1 (R1^-T M g + Q1^T B)`` and the
loss is ``1/2 |R1^-T M g + Q1^T B|^2`` + const. The program left to the conic
solver has only the Gram matrix's variables; it has the same optimum.

This pays when the coefficients outnumber the Gram matrix's entries (many
dimensions at a moderate degree: 7-D at ``alpha=2`` has 833 coefficients
and 630 Gram entries) and costs more than it saves otherwise (2-D at
``alpha=5``: 108 coefficients, 378 Gram entries), so
:func:`prefer_reduced_program` decides. It needs a pure least squares with an
invertible factor: no elastic net, ``R`` well conditioned.
"""

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import linalg
from scipy.linalg import lapack

from ._conic import ProgramBuilder, triangle_indices
from ._sos import HIGH_DEGREE_MARGIN, gram_margins

__all__ = ["CoefficientElimination", "ReducedFieldProgram", "eliminate_coefficients",
           "prefer_reduced_program", "reduced_field_program"]

# below this reciprocal condition number of R1, the equalities are treated as
# nearly dependent and the full program is solved instead
_MIN_RCOND = 1e-10


@dataclass(frozen=True)
class CoefficientElimination:
    """The coefficient matching of one ``Q``, solved for ``Y = R C S``.

    What :func:`reduced_field_program` needs and does not depend on the
    Gram matrix's margins: computed once per f-step, reused when the step is
    solved again with a larger margin.

    Attributes
    ----------
    gram_weights : ndarray of shape (n_reached, n_gram_tri)
        ``R1^-T M`` on the reached monomials.
    projected_target : ndarray of shape (n_reached,)
        ``Q1^T vec(B)``.
    basis : ndarray of shape (n_field * n_dims, n_reached)
        ``Q1``.
    unreached : sparse matrix
        Rows of the Gram map at monomials ``grad V . f`` cannot reach (their
        Gram terms must vanish).
    R, B : ndarray
        The loss factor the elimination was computed for.
    output_scale : ndarray of shape (n_dims,)
    """

    gram_weights: np.ndarray
    projected_target: np.ndarray
    basis: np.ndarray
    unreached: object
    R: np.ndarray
    B: np.ndarray
    output_scale: np.ndarray

    def coefficients(self, g):
        """``C`` (shape ``(n_field, n_dims)``) of the best ``Y`` for Gram entries ``g``."""
        Y = self.B.ravel() - self.basis @ (self.gram_weights @ g + self.projected_target)
        return linalg.solve_triangular(self.R, Y.reshape(self.B.shape) / self.output_scale)


@dataclass(frozen=True)
class ReducedFieldProgram:
    """An f-step over the Gram matrix alone.

    Attributes
    ----------
    builder : ProgramBuilder
        One block, ``"gram"`` (triangle of ``G``).
    coefficients : callable
        Maps the solution vector to ``C`` of shape ``(n_field, n_dims)``.
    """

    builder: ProgramBuilder
    coefficients: Callable


def prefer_reduced_program(structure, *, lambda1, lambda2):
    """Whether the f-step should eliminate the coefficients: no elastic net,
    and more coefficients than Gram entries."""
    n_coef = structure.n_field * structure.n_dims
    return lambda1 == 0 and lambda2 == 0 and n_coef > structure.n_gram_tri


def eliminate_coefficients(structure, lyapunov_gram, R, B, *, output_scale=None):
    """Solve the coefficient matching of a fixed ``Q`` for ``Y`` (module docstring).

    Parameters
    ----------
    structure, lyapunov_gram, R, B, output_scale
        As for :func:`~._certified_fit.field_program`; ``R`` must be
        invertible.

    Returns
    -------
    elimination : CoefficientElimination or None
        ``None`` when the equalities are nearly dependent for this ``Q``
        (the full program handles that case).
    """
    n_dims = structure.n_dims
    output_scale = np.ones(n_dims) if output_scale is None else np.asarray(output_scale)
    rows, cols = triangle_indices(lyapunov_gram.shape[0])
    derivative = structure.derivative_map_for_lyapunov(lyapunov_gram[rows, cols]).tocsc()
    # A = derivative @ kron(R^-1, S^-1): the equalities in terms of Y = R C S
    A = np.empty(derivative.shape)
    for i in range(n_dims):
        block = derivative[:, i::n_dims].toarray()
        A[:, i::n_dims] = linalg.solve_triangular(R, block.T, trans="T").T / output_scale[i]
    # monomials that grad V . f cannot reach: w^T G w must vanish there
    reached = np.abs(A).max(axis=1) > 0
    if np.count_nonzero(reached) > A.shape[1]:
        return None  # more equalities than coefficients: dependent
    Q1, R1 = linalg.qr(A[reached].T, mode="economic", check_finite=False)
    rcond, info = lapack.dtrcon(R1, norm="1", uplo="U")
    if info != 0 or rcond < _MIN_RCOND:
        return None
    gram_map = structure.gram_map
    unreached = gram_map[~reached]
    return CoefficientElimination(
        gram_weights=linalg.solve_triangular(R1, gram_map[reached].toarray(), trans="T"),
        projected_target=Q1.T @ B.ravel(),
        basis=Q1,
        unreached=unreached[unreached.getnnz(axis=1) > 0],
        R=R, B=B, output_scale=output_scale,
    )


def reduced_field_program(structure, elimination, *, eps,
                          high_degree_margin=HIGH_DEGREE_MARGIN, shift=None):
    """The f-step for a fixed ``Q`` with ``C`` eliminated (see module docstring).

    Parameters
    ----------
    structure : DecreaseStructure
    elimination : CoefficientElimination
        From :func:`eliminate_coefficients` for that ``Q``.
    eps, high_degree_margin
        As for :func:`~._certified_fit.field_program`.
    shift : ndarray of shape (n_gram, n_gram), default=None
        What ``G`` must exceed (:func:`~._certified_fit.decrease_shift`);
        ``None``: the diagonal margins.

    Returns
    -------
    program : ReducedFieldProgram
    """
    builder = ProgramBuilder()
    builder.add_variables("gram", structure.n_gram_tri)
    builder.add_least_squares({"gram": elimination.gram_weights},
                              -elimination.projected_target)
    if elimination.unreached.shape[0]:
        builder.add_equality({"gram": elimination.unreached},
                             np.zeros(elimination.unreached.shape[0]))
    if shift is None:
        shift = gram_margins(structure.gram_exponents, eps, high_degree_margin)
    builder.add_psd_triangle("gram", structure.gram_exponents.shape[0], shift=shift)
    return ReducedFieldProgram(
        builder=builder,
        coefficients=lambda x: elimination.coefficients(builder.block(x, "gram")),
    )
