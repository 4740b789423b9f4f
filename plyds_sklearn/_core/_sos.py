"""Sum-of-squares decrease condition: coefficient matching and verification.

Notation (normalised coordinates ``z``; the Theory page of the documentation
states the formulation and what the check proves):

- field ``f_i(z) = sum_k C[k, i] z^phi_k``, ``phi`` = all monomials of degree
  ``1..2*alpha - 1`` (:func:`field_degree`; no constant term, so ``f(0) = 0``
  exactly);
- Lyapunov candidate ``V(z) = m(z)^T Q m(z)``, ``m`` = monomials of degree
  ``1..beta``;
- decrease certificate ``-(grad V . f)(z) = w(z)^T G w(z)`` with
  ``G >= diag(margins)``, ``w`` = monomials of degree ``1..alpha+beta-1``;
  the margin is ``eps`` on the degree-1 monomials (so ``-Vdot >= eps |z|^2``
  in the programs' unit, velocities divided by their RMS speed)
  and ``eps * HIGH_DEGREE_MARGIN`` on the others, which keeps ``G`` positive
  definite (robust to solver tolerance) without demanding a fast decrease
  far away.

Why the field has odd degree: ``grad V`` has odd degree ``2*beta - 1``, so
``grad V . f`` has even degree ``2*alpha + 2*beta - 2`` and every one of its
monomials is a product ``w_a w_b``: each coefficient has a partner in the
Gram matrix, and a proof can be completed exactly from floating-point
coefficients (:mod:`._exact`). A field of even degree ``2*alpha`` (the
paper's) makes ``grad V . f`` of odd degree, whose top coefficients no sum of
squares can match: they must vanish, which floating point achieves only to
rounding, and any nonzero one makes ``Vdot > 0`` far enough out (the proof
then holds in a ball only).

With these margins ``Vdot(z) <= -eps |z|^2`` for every ``z``; with ``Q >= eps I``,
``V(z) >= eps |z|^2`` is positive definite and radially unbounded, and
Lyapunov's theorem gives global asymptotic stability of ``z = 0``.
"""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import sparse

from ._conic import triangle_indices, triangle_to_matrix
from ._polynomial import MonomialIndex, monomial_exponents

__all__ = [
    "Certificate",
    "default_degrees",
    "field_degree",
    "half_degree_of_field",
    "DecreaseStructure",
    "decrease_structure",
    "gram_margins",
    "unverified_certificate",
    "check_decrease_certificate",
    "decay_time",
]

# margin of G on monomials of degree >= 2, relative to eps. The verification
# accepts G when its smallest eigenvalue exceeds 1e-9 of its largest entry,
# and G's entries reach 1e3..1e4 on LASA at alpha=5: at 1e-4 (eps * 1e-4 =
# 1e-6) the solver's G sat on that floor and one f-step in three failed
# verification and was solved again; at 1e-2 almost none do, and the
# training loss moved by 0.05% (benchmarks/README.md, "Speed").
HIGH_DEGREE_MARGIN = 1e-2
# alpha="auto" / beta="auto": the first of these pairs whose decrease Gram
# matrix has at most _MAX_AUTO_GRAM rows
_AUTO_DEGREES = ((5, 2), (4, 2), (4, 1), (3, 2), (3, 1), (2, 1), (1, 1))
_MAX_AUTO_GRAM = 35


def default_degrees(n_dims, alpha="auto", beta="auto"):
    """Half-degrees ``(alpha, beta)`` for ``"auto"``: as high as the SDP stays small.

    The cost of a fit is that of its semidefinite program, whose largest
    block is the decrease Gram matrix on the monomials of degree
    ``1..alpha+beta-1``. ``"auto"`` takes the first pair of
    ``(5, 2), (4, 2), (4, 1), (3, 2), (3, 1), (2, 1), (1, 1)`` that agrees with the values
    given and keeps that matrix at most 35 x 35 (a fit of a few tenths of a
    second to a few seconds): ``(5, 2)`` in 2-D, ``(4, 1)`` in 3-D,
    ``(3, 1)`` in 4-D, ``(2, 1)`` in 5-D to 7-D, ``(1, 1)`` beyond. A
    given value is kept as it is.

    Examples
    --------
    >>> [default_degrees(d) for d in (1, 2, 3, 4, 7, 8)]
    [(5, 2), (5, 2), (4, 1), (3, 1), (2, 1), (1, 1)]
    >>> default_degrees(3, alpha=4), default_degrees(2, beta=1)
    ((4, 1), (5, 1))
    """
    fixed_alpha, fixed_beta = alpha != "auto", beta != "auto"
    pairs = [(alpha if fixed_alpha else a, beta if fixed_beta else b)
             for a, b in _AUTO_DEGREES]
    for a, b in pairs:
        if monomial_exponents(n_dims, 1, a + b - 1).shape[0] <= _MAX_AUTO_GRAM:
            return int(a), int(b)
    return tuple(int(v) for v in pairs[-1])


def field_degree(alpha):
    """Degree of the certified field for the half-degree ``alpha``: ``2*alpha - 1``.

    Odd, so that ``grad V . f`` has even degree and the decrease identity
    can hold exactly (see the module docstring).

    Examples
    --------
    >>> [field_degree(a) for a in (1, 3, 5)]
    [1, 5, 9]
    """
    return 2 * int(alpha) - 1


def half_degree_of_field(field_exponents):
    """The ``alpha`` whose :func:`field_degree` is the exponents' top degree."""
    return (int(np.asarray(field_exponents).sum(axis=1).max()) + 1) // 2


@dataclass(frozen=True, eq=False)
class DecreaseStructure:
    """Index bookkeeping of the decrease condition for one ``(n_dims, alpha, beta)``.

    Attributes
    ----------
    field_exponents : ndarray of shape (n_field, n_dims)
        Monomials of each component of ``f`` (degree ``1..2*alpha - 1``).
    lyapunov_exponents : ndarray of shape (n_lyap, n_dims)
        Basis ``m`` of ``V = m^T Q m`` (degree ``1..beta``).
    gram_exponents : ndarray of shape (n_gram, n_dims)
        Basis ``w`` of the decrease Gram matrix (degree ``1..alpha+beta-1``).
    monomials : MonomialIndex
        Every monomial of either side of the coefficient matching.
    unmatched : ndarray of bool, shape (n_monomials,)
        Monomials of ``grad V . f`` that ``w^T G w`` cannot produce: none, for
        a field of odd degree (a test keeps it so); a check requires their
        coefficients to vanish.
    gram_map : sparse matrix of shape (n_monomials, n_gram_tri)
        Coefficients of ``w^T G w`` from the upper triangle of ``G``.
    pair_counts : ndarray of shape (n_monomials,)
        Number of ordered pairs ``(a, b)`` with ``w_a w_b`` equal to each
        monomial (zero for unmatched ones).
    """

    n_dims: int
    alpha: int
    beta: int
    field_exponents: np.ndarray
    lyapunov_exponents: np.ndarray
    gram_exponents: np.ndarray
    monomials: MonomialIndex
    unmatched: np.ndarray
    gram_map: sparse.csr_matrix
    pair_counts: np.ndarray
    # trilinear form: coef_gamma(grad V . f) = sum val * q[tri] * c[coef]
    _rows: np.ndarray
    _lyap_tri: np.ndarray
    _field_coef: np.ndarray
    _values: np.ndarray

    @property
    def n_field(self):
        return self.field_exponents.shape[0]

    @property
    def n_lyapunov_tri(self):
        k = self.lyapunov_exponents.shape[0]
        return k * (k + 1) // 2

    @property
    def n_gram_tri(self):
        k = self.gram_exponents.shape[0]
        return k * (k + 1) // 2

    def derivative_map_for_lyapunov(self, lyapunov_tri):
        """Matrix ``M`` with ``coef(grad V . f) = M @ C.ravel()`` for fixed ``Q``."""
        data = self._values * np.asarray(lyapunov_tri)[self._lyap_tri]
        shape = (len(self.monomials), self.n_field * self.n_dims)
        return sparse.csr_matrix((data, (self._rows, self._field_coef)), shape=shape)

    @property
    def lyapunov_positions(self):
        """Row of ``w`` (the decrease Gram basis) of each monomial of ``m``
        (``V``'s basis): ``V = w^T E_Q w`` with ``Q`` placed on these rows."""
        where = {tuple(row): i for i, row in enumerate(self.gram_exponents.tolist())}
        return np.array([where[tuple(row)] for row in self.lyapunov_exponents.tolist()])

    def lyapunov_embedding(self, lyapunov_gram):
        """``E_Q``: ``Q`` on the rows and columns :attr:`lyapunov_positions` of
        an ``n_gram x n_gram`` zero matrix, so ``V(z) = w(z)^T E_Q w(z)``."""
        positions = self.lyapunov_positions
        embedded = np.zeros((self.gram_exponents.shape[0],) * 2)
        embedded[np.ix_(positions, positions)] = lyapunov_gram
        return embedded

    def lyapunov_map(self):
        """Matrix ``L`` with ``coef(V) = L @ triu(Q)`` on the monomial index."""
        n = self.lyapunov_exponents.shape[0]
        rows, cols = triangle_indices(n)
        positions = self.lyapunov_positions
        # triangle entry (a, b) of Q is triangle entry (pos a, pos b) of E_Q,
        # whose coefficients gram_map holds (positions increase with a)
        gram_rows, gram_cols = triangle_indices(self.gram_exponents.shape[0])
        lookup = {(int(r), int(c)): k for k, (r, c) in enumerate(zip(gram_rows, gram_cols))}
        columns = [lookup[(int(positions[r]), int(positions[c]))] for r, c in zip(rows, cols)]
        return self.gram_map[:, columns]

    def derivative_map_for_field(self, coef):
        """Matrix ``N`` with ``coef(grad V . f) = N @ triu(Q)`` for fixed ``C``."""
        data = self._values * np.asarray(coef).ravel()[self._field_coef]
        shape = (len(self.monomials), self.n_lyapunov_tri)
        return sparse.csr_matrix((data, (self._rows, self._lyap_tri)), shape=shape)


def gram_margins(gram_exponents, eps, high_degree_margin=HIGH_DEGREE_MARGIN):
    """Lower bounds of the diagonal of ``G``: ``eps`` on linear monomials,
    ``eps * high_degree_margin`` on the others."""
    linear = np.asarray(gram_exponents).sum(axis=1) == 1
    return np.where(linear, eps, eps * high_degree_margin)


def _gram_products(exponents):
    rows, cols = triangle_indices(exponents.shape[0])
    products = exponents[rows] + exponents[cols]
    multiplicity = np.where(rows == cols, 1.0, 2.0)
    return products, multiplicity


@lru_cache(maxsize=64)
def decrease_structure(n_dims, alpha, beta, top_degree=None):
    """The :class:`DecreaseStructure` of ``(n_dims, alpha, beta)`` (cached).

    Parameters
    ----------
    n_dims, alpha, beta : int
    top_degree : int, default=None
        Degree of the field; ``None`` is :func:`field_degree` ``(alpha)``.
        An even degree (the paper's ``2*alpha``) leaves the odd top-degree
        monomials of ``grad V . f`` unmatched: the verifier reads models of
        that form (exports of version 0.1), and rejects them unless
        those coefficients are exactly zero.

    Examples
    --------
    >>> s = decrease_structure(2, alpha=3, beta=1)
    >>> s.field_exponents.shape, s.gram_exponents.shape, int(s.unmatched.sum())
    ((20, 2), (9, 2), 0)
    >>> int(decrease_structure(2, alpha=3, beta=1, top_degree=6).unmatched.sum())
    8
    """
    top_degree = field_degree(alpha) if top_degree is None else int(top_degree)
    field = monomial_exponents(n_dims, 1, top_degree)
    lyap = monomial_exponents(n_dims, 1, beta)
    gram = monomial_exponents(n_dims, 1, alpha + beta - 1)

    # grad V . f, term by term: V = sum_(a<=b) mult * Q_ab z^(m_a + m_b), so
    # d_i V . f_i contributes mult * mu_i * Q_ab * C_ki at z^(mu - e_i + phi_k)
    mu, mult = _gram_products(lyap)
    tri_idx, dim_idx, field_idx = np.meshgrid(
        np.arange(mu.shape[0]), np.arange(n_dims), np.arange(field.shape[0]),
        indexing="ij",
    )
    tri_idx, dim_idx, field_idx = tri_idx.ravel(), dim_idx.ravel(), field_idx.ravel()
    power = mu[tri_idx, dim_idx]
    keep = power > 0
    tri_idx, dim_idx, field_idx, power = (
        tri_idx[keep], dim_idx[keep], field_idx[keep], power[keep],
    )
    gamma = mu[tri_idx] + field[field_idx]
    gamma[np.arange(gamma.shape[0]), dim_idx] -= 1
    values = mult[tri_idx] * power

    gram_products, gram_mult = _gram_products(gram)
    max_degree = 2 * alpha + 2 * beta
    index = MonomialIndex(np.vstack([gamma, gram_products]), max_degree)
    rows = index.ids(gamma)
    gram_rows = index.ids(gram_products)
    gram_map = sparse.csr_matrix(
        (gram_mult, (gram_rows, np.arange(gram_products.shape[0]))),
        shape=(len(index), gram_products.shape[0]),
    )
    pair_counts = np.bincount(gram_rows, weights=gram_mult, minlength=len(index))
    return DecreaseStructure(
        n_dims=n_dims,
        alpha=alpha,
        beta=beta,
        field_exponents=field,
        lyapunov_exponents=lyap,
        gram_exponents=gram,
        monomials=index,
        unmatched=pair_counts == 0,
        gram_map=gram_map,
        pair_counts=pair_counts,
        _rows=rows,
        _lyap_tri=tri_idx,
        _field_coef=field_idx * n_dims + dim_idx,
        _values=values,
    )


@dataclass(frozen=True)
class Certificate:
    """A checked proof that ``V`` decreases along ``f`` (normalised coordinates).

    Attributes
    ----------
    verified : bool
        True when every check below passed: ``V`` is positive definite and
        ``-Vdot`` equals ``w^T G w`` with ``G`` positive definite.
    lyapunov_min_eigenvalue : float
        Smallest eigenvalue of ``Q`` (``V(z) >= this * |z|^2``).
    gram_min_eigenvalue : float
        Smallest eigenvalue of the repaired Gram matrix ``G``; positive means
        ``Vdot(z) < 0`` for every ``z != 0``.
    decrease_rate : float
        The largest ``c`` with ``G - c E`` positive semidefinite, ``E`` the
        identity on the linear monomials: ``Vdot(z) <= -c |z|^2``.
    matching_residual : float
        Largest coefficient mismatch between ``-grad V . f`` and the solver's
        ``w^T G w``, before the repair (a measure of solver accuracy).
    top_degree_residual : float
        Largest coefficient of ``grad V . f`` on monomials that no sum of
        squares in ``w`` can produce; zero up to rounding for a valid fit.
    gram : ndarray of shape (n_gram, n_gram)
        Gram matrix ``G`` repaired so that the identity holds exactly.
    gram_exponents : ndarray of shape (n_gram, n_dims)
        Its monomial basis ``w``.
    eps : float
        Margin the program was solved with.
    message : str
        A sentence saying what passed or failed.
    proof : {"exact", "floating-point", "none"}, default="floating-point"
        What kind of proof ``verified`` rests on: ``"exact"``, every step in
        rational arithmetic with no tolerance (:mod:`._exact`; what ``fit``
        and :func:`~plyds_sklearn.verify_certificate` do);
        ``"floating-point"``, eigenvalues and residuals computed in floats
        against a relative tolerance (:func:`check_decrease_certificate`, the
        check after each solve of a search); ``"none"``, nothing was proved.
    decay_rate : float, default=0.0
        A proved ``gamma >= 0`` with ``Vdot <= -gamma V`` everywhere, so
        ``V(x(t)) <= V(x(0)) exp(-gamma t)`` (``t`` in the time units of the
        data); see :meth:`time_to`. Zero when not proved (or not computed).

    Examples
    --------
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> sine = load_lasa("Sine")
    >>> cert = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target).certificate_
    >>> cert.verified, bool(cert.gram_min_eigenvalue > 0), bool(cert.decrease_rate > 0)
    (True, True, True)
    """

    verified: bool
    lyapunov_min_eigenvalue: float
    gram_min_eigenvalue: float
    decrease_rate: float
    matching_residual: float
    top_degree_residual: float
    gram: np.ndarray
    gram_exponents: np.ndarray
    eps: float
    message: str
    proof: str = "floating-point"
    decay_rate: float = 0.0

    def time_to(self, fraction):
        """A proved bound on the time for ``V`` to fall to ``fraction`` of its value.

        From ``Vdot <= -decay_rate * V``: ``V(x(t)) <= fraction * V(x(0))``
        for every start ``x(0)`` once ``t >= log(1 / fraction) / decay_rate``
        (in the time units of the data). The bound is rounded up.

        Parameters
        ----------
        fraction : float in (0, 1)

        Returns
        -------
        time : float
            ``inf`` when no decay rate is proved.
        """
        return decay_time(self.decay_rate if self.verified else 0.0, fraction)


def decay_time(decay_rate, fraction):
    """``log(1 / fraction) / decay_rate``, rounded up; ``inf`` for no rate.

    The time after which ``V <= fraction * V(start)`` when ``Vdot <= -decay_rate V``.
    """
    fraction = float(fraction)
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction must be in (0, 1), got {fraction!r}.")
    if not decay_rate > 0:
        return float("inf")
    # relative and absolute margins cover the rounding of log (whose relative
    # error is large near fraction = 1) and of the divisions
    log = float(-np.log(fraction)) * (1.0 + 1e-12) + 1e-15
    return log / decay_rate * (1.0 + 1e-12)


def unverified_certificate(message, *, gram=None, gram_exponents=None, eps=float("nan")):
    """A :class:`Certificate` that proves nothing (``verified`` False), with a reason."""
    return Certificate(
        verified=False, lyapunov_min_eigenvalue=float("nan"),
        gram_min_eigenvalue=float("nan"), decrease_rate=0.0,
        matching_residual=float("nan"), top_degree_residual=float("nan"),
        gram=np.zeros((0, 0)) if gram is None else np.asarray(gram, dtype=float),
        gram_exponents=np.zeros((0, 0), dtype=int) if gram_exponents is None
        else np.asarray(gram_exponents, dtype=int),
        eps=float(eps), message=message, proof="none",
    )


def check_decrease_certificate(structure, lyapunov_gram, coef, gram, *, eps, rtol=1e-9):
    """Check a decrease certificate in numpy, independently of any solver.

    The coefficients of ``p = -grad V . f`` are recomputed from ``Q`` and
    ``C``. Monomials that ``w^T G w`` cannot produce must have zero
    coefficients (up to ``rtol`` relative to the largest coefficient of
    ``p``). The remaining mismatch is projected out of ``G`` exactly (the
    minimum-norm change of ``G``, which is diagonal in monomials), and the
    repaired ``G`` and ``Q`` must be positive definite, so the identity
    ``-Vdot = w^T G w`` holds with a positive definite ``G`` up to rounding.

    Parameters
    ----------
    structure : DecreaseStructure
    lyapunov_gram : ndarray of shape (n_lyap, n_lyap)
        ``Q``.
    coef : ndarray of shape (n_field, n_dims)
        ``C``.
    gram : ndarray of shape (n_gram, n_gram)
        ``G`` as returned by the solver.
    eps : float
        Margin of the program (recorded, and used in the message).
    rtol : float, default=1e-9
        Relative tolerance of the zero-coefficient and eigenvalue checks.

    Returns
    -------
    certificate : Certificate
    """
    Q = np.asarray(lyapunov_gram, dtype=float)
    G = np.asarray(gram, dtype=float)
    rows_q, cols_q = triangle_indices(Q.shape[0])
    rows_g, cols_g = triangle_indices(G.shape[0])
    p = -(structure.derivative_map_for_lyapunov(Q[rows_q, cols_q]) @ np.ravel(coef))
    scale = max(1.0, float(np.max(np.abs(p), initial=0.0)))

    top_residual = float(np.max(np.abs(p[structure.unmatched]), initial=0.0))
    residual = p - structure.gram_map @ G[rows_g, cols_g]
    matching_residual = float(np.max(np.abs(residual), initial=0.0))
    # minimum-Frobenius-norm repair: spread each monomial's mismatch evenly
    # over the ordered pairs (a, b) with w_a w_b equal to that monomial
    matched = ~structure.unmatched
    per_pair = np.zeros_like(residual)
    per_pair[matched] = residual[matched] / structure.pair_counts[matched]
    gram_products = structure.gram_exponents[rows_g] + structure.gram_exponents[cols_g]
    repair = per_pair[structure.monomials.ids(gram_products)]
    G_repaired = G + triangle_to_matrix(repair, G.shape[0])

    q_min = float(np.linalg.eigvalsh(Q)[0])
    g_min = float(np.linalg.eigvalsh(G_repaired)[0])
    q_floor = rtol * max(1.0, float(np.abs(Q).max()))
    g_floor = rtol * max(1.0, float(np.abs(G_repaired).max()))
    failures = []
    if q_min <= q_floor:
        failures.append(f"smallest eigenvalue of Q is {q_min:.3g} (needs > {q_floor:.1g})")
    if top_residual > rtol * scale:
        failures.append(
            f"grad V . f has a top-degree coefficient {top_residual:.3g} that no sum "
            f"of squares can match (needs <= {rtol * scale:.1g})"
        )
    if g_min <= g_floor:
        failures.append(
            f"smallest eigenvalue of G is {g_min:.3g} (needs > {g_floor:.1g})"
        )
    verified = not failures
    rate = _decrease_rate(G_repaired, structure.gram_exponents) if verified else 0.0
    if verified:
        message = (
            f"V >= {q_min:.3g}*|z|^2 and Vdot <= -{rate:.3g}*|z|^2, "
            f"smallest Gram eigenvalue {g_min:.3g} (solver mismatch "
            f"{matching_residual:.1g} repaired)"
        )
    else:
        message = "not verified: " + "; ".join(failures)
    return Certificate(
        verified=verified,
        lyapunov_min_eigenvalue=q_min,
        gram_min_eigenvalue=g_min,
        decrease_rate=rate,
        matching_residual=matching_residual,
        top_degree_residual=top_residual,
        gram=G_repaired,
        gram_exponents=structure.gram_exponents,
        eps=float(eps),
        message=message,
        proof="floating-point" if verified else "none",
    )


def _decrease_rate(G, gram_exponents):
    # largest c with G - c E >= 0 (E: identity on the linear block), for a
    # positive definite G: the smallest eigenvalue of the Schur complement
    linear = np.asarray(gram_exponents).sum(axis=1) == 1
    A = G[np.ix_(linear, linear)]
    if linear.all():
        return float(np.linalg.eigvalsh(A)[0])
    B = G[np.ix_(linear, ~linear)]
    C = G[np.ix_(~linear, ~linear)]
    schur = A - B @ np.linalg.solve(C, B.T)
    return float(np.linalg.eigvalsh((schur + schur.T) / 2)[0])
