"""Polynomial Lyapunov candidates ``V(z) = m(z)^T Q m(z)`` and the V-steps.

``Q`` is normalised to ``trace(Q) = 1`` (the certificate is invariant to a
positive factor of ``V``, and the fixed trace stops the V-steps from shrinking
``V`` to meet the margins) and kept ``Q >= eps I``.

Two convex V-steps learn ``Q``:

- :func:`lyapunov_data_program` makes ``V`` decrease along the demonstrations:
  a hinge loss on ``grad V(z_s) . u_s / |z_s|`` with ``u_s`` the demonstrated
  direction of motion, linear in ``Q``;
- :func:`lyapunov_margin_program` keeps a given field ``f`` certified by ``V``
  with the largest margin, so the f-step that follows is feasible (a ``V``
  fitted to the data alone may leave none; see "The alternating solve" on
  the Theory page of the documentation) and has room to fit the data better.
"""

import numpy as np
from scipy import sparse

from ._conic import ProgramBuilder, triangle_indices
from ._polynomial import evaluate_monomials, monomial_jacobian
from ._sos import gram_margins

__all__ = [
    "quadratic_lyapunov_gram",
    "rescaled_lyapunov_gram",
    "lyapunov_values",
    "lyapunov_gradients",
    "lyapunov_data_program",
    "lyapunov_margin_program",
]

# demanded decrease of the normalised directional derivative along the data
_HINGE_MARGIN = 0.05
# the hinge loss is evaluated on at most this many evenly spaced samples:
# demonstrations are dense in time, and the V-step's cost grows with them
_MAX_HINGE_SAMPLES = 500


def quadratic_lyapunov_gram(lyapunov_exponents, *, higher_weight=0.0, axis_weight=None,
                            min_eigenvalue=0.0):
    """``Q`` of ``V = sum_i (a_i z_i)^2 + higher_weight * |higher monomials|^2``, trace 1.

    With only linear monomials and ``axis_weight=None`` (all ``a_i = 1``) this
    is ``V = |z|^2 / n_dims``. With per-axis coordinates ``z_i = x_i / a_i``,
    ``axis_weight=a`` makes the quadratic part ``|x|^2``, isotropic in the
    original coordinates. Diagonal entries are raised to at least
    ``min_eigenvalue`` (after the trace normalisation, approximately).
    """
    exponents = np.asarray(lyapunov_exponents)
    degrees = exponents.sum(axis=1)
    linear = degrees == 1
    diagonal = np.full(len(exponents), float(higher_weight))
    if axis_weight is None:
        diagonal[linear] = 1.0
    else:
        axis = np.argmax(exponents[linear], axis=1)
        diagonal[linear] = np.asarray(axis_weight, dtype=float)[axis] ** 2
    diagonal = diagonal / diagonal.sum()
    diagonal = np.maximum(diagonal, min_eigenvalue)
    return np.diag(diagonal / diagonal.sum())


def rescaled_lyapunov_gram(lyapunov_exponents, lyapunov_gram, ratio):
    """The same ``V`` in rescaled coordinates, its Gram matrix at trace one.

    With ``z_old = ratio * z_new`` (per axis), every monomial scales by
    ``prod_j ratio_j ** e_j``: ``V = m(z_new)^T (L Q L) m(z_new)`` with ``L``
    the diagonal of those factors. A warm refit starts from it when new data
    change the per-axis scales but not the attractor.

    Parameters
    ----------
    lyapunov_exponents : ndarray of shape (n_basis, n_dims)
    lyapunov_gram : ndarray of shape (n_basis, n_basis)
    ratio : ndarray of shape (n_dims,)
        ``new scale / old scale`` per axis.

    Returns
    -------
    gram : ndarray of shape (n_basis, n_basis)

    Examples
    --------
    >>> import numpy as np
    >>> rescaled_lyapunov_gram(np.eye(2, dtype=int), np.eye(2) / 2, np.array([2.0, 1.0]))
    array([[0.8, 0. ],
           [0. , 0.2]])
    """
    factors = np.prod(np.asarray(ratio, dtype=float) ** np.asarray(lyapunov_exponents), axis=1)
    gram = factors[:, None] * np.asarray(lyapunov_gram, dtype=float) * factors[None, :]
    gram = (gram + gram.T) / 2
    return gram / np.trace(gram)


def lyapunov_values(Z, lyapunov_exponents, lyapunov_gram):
    """``V(z) = m(z)^T Q m(z)`` at every row of ``Z``."""
    m = evaluate_monomials(Z, lyapunov_exponents)
    return np.einsum("sa,ab,sb->s", m, lyapunov_gram, m)


def lyapunov_gradients(Z, lyapunov_exponents, lyapunov_gram):
    """``grad V(z) = 2 J_m(z)^T Q m(z)`` at every row of ``Z``, shape (n, n_dims)."""
    m = evaluate_monomials(Z, lyapunov_exponents)
    jac = monomial_jacobian(Z, lyapunov_exponents)
    return 2.0 * np.einsum("sai,ab,sb->si", jac, lyapunov_gram, m)


def _directional_derivative_rows(Z, Zdot, weights, lyapunov_exponents):
    # rows H_s with H_s @ triu(Q) = grad V(z_s) . u_s / |z_s|
    if Z.shape[0] > _MAX_HINGE_SAMPLES:
        keep = np.linspace(0, Z.shape[0] - 1, _MAX_HINGE_SAMPLES).round().astype(int)
        Z, Zdot, weights = Z[keep], Zdot[keep], weights[keep]
    norm_z = np.linalg.norm(Z, axis=1)
    speed = np.linalg.norm(Zdot, axis=1)
    keep = (norm_z > 1e-6) & (speed > 1e-9 * max(speed.max(), 1e-300))
    Z, U, w = Z[keep], Zdot[keep] / speed[keep, None], weights[keep]
    m = evaluate_monomials(Z, lyapunov_exponents)
    ju = np.einsum("sai,si->sa", monomial_jacobian(Z, lyapunov_exponents), U)
    rows, cols = triangle_indices(lyapunov_exponents.shape[0])
    H = m[:, rows] * ju[:, cols] + m[:, cols] * ju[:, rows]
    H *= np.where(rows == cols, 1.0, 2.0)
    return H / norm_z[keep, None], w / w.sum()


def _add_lyapunov_block(builder, n_basis, eps):
    rows, cols = triangle_indices(n_basis)
    builder.add_variables("lyap", rows.size)
    builder.add_equality({"lyap": (rows == cols)[None, :].astype(float)}, [1.0])
    builder.add_psd_triangle("lyap", n_basis, shift=eps)


def _add_hinge(builder, H, w):
    # slack_s >= H_s q + margin, slack_s >= 0; minimise sum_s w_s slack_s
    n = H.shape[0]
    builder.add_variables("slack", n)
    identity = sparse.identity(n, format="csr")
    builder.add_inequality({"lyap": H, "slack": -identity}, np.full(n, -_HINGE_MARGIN))
    builder.add_inequality({"slack": -identity}, np.zeros(n))
    builder.add_linear_cost("slack", w)


def lyapunov_data_program(Z, Zdot, weights, lyapunov_exponents, *, eps):
    """The data V-step: ``Q`` minimising the decrease hinge loss on the data.

    Returns
    -------
    builder : ProgramBuilder
        Its ``"lyap"`` block holds the upper triangle of ``Q``.
    """
    H, w = _directional_derivative_rows(Z, Zdot, weights, lyapunov_exponents)
    builder = ProgramBuilder()
    _add_lyapunov_block(builder, lyapunov_exponents.shape[0], eps)
    _add_hinge(builder, H, w)
    return builder


def lyapunov_margin_program(structure, coef, *, eps, decay=0.0):
    """The V-step that keeps the field ``coef`` certified, with the most room.

    Maximises ``t`` subject to ``-(grad V . f) - decay V = w^T H w`` for the
    fixed field (linear in ``Q``), ``H`` above its margins plus ``t`` on the
    linear monomials, ``Q >= eps I`` and ``trace(Q) = 1``; ``decay > 0`` keeps
    the proved ``Vdot <= -decay V`` of the f-steps (``G = H + decay E_Q``).
    The current field stays feasible for the next f-step, which can then move
    towards the data by the extra margin ``t``.

    Returns
    -------
    builder : ProgramBuilder
        Blocks ``"lyap"`` (triangle of ``Q``), ``"gram"`` and ``"margin"``.
    """
    builder = ProgramBuilder()
    _add_lyapunov_block(builder, structure.lyapunov_exponents.shape[0], eps)
    builder.add_variables("gram", structure.n_gram_tri)
    builder.add_variables("margin", 1)
    builder.add_linear_cost("margin", -1.0)
    derivative = structure.derivative_map_for_field(coef)
    if decay:
        derivative = derivative + decay * structure.lyapunov_map()
    builder.add_equality(
        {"lyap": derivative, "gram": structure.gram_map}, np.zeros(derivative.shape[0])
    )
    margins = gram_margins(structure.gram_exponents, eps)
    builder.add_psd_triangle(
        "gram", structure.gram_exponents.shape[0], shift=margins, margin="margin",
        margin_mask=margins == eps,
    )
    return builder
