"""Exact (rational) arithmetic for stability proofs: no tolerance anywhere.

Every float is a rational ``m * 2**e``, so an array of floats is exactly an
array of Python integers times one power of two. On that representation the
decrease identity ``-grad V . f = w^T G w`` is rebuilt coefficient by
coefficient without rounding, the solver's mismatch is spread over ``G``
exactly (the entries of the repaired ``G`` are rationals whose denominators
divide ``2**k * lcm(pair counts)``), and positive definiteness is decided
exactly.

Positive definiteness, two ways (the first that decides wins):

1. a floating-point Cholesky factor ``L`` of ``M - delta I`` is read as an
   exact rational matrix, and ``E = M - L L^T`` is computed exactly; if
   ``E`` is diagonally dominant with a nonnegative diagonal it is positive
   semidefinite, and ``M = L L^T + E`` is positive definite because ``L`` is
   triangular with a positive diagonal (a few milliseconds at 35 x 35);
2. otherwise, fraction-free Gaussian elimination (Bareiss) gives every
   leading principal minor exactly, and ``M`` is positive definite iff all
   are positive (Sylvester's criterion; slower, the numbers grow).

References: H. Peyrl and P. A. Parrilo, "Computing sum of squares
decompositions with rational coefficients", Theoretical Computer Science 409
(2008), for the exact repair of a numerical Gram matrix.
"""

from dataclasses import dataclass
from fractions import Fraction
from math import lcm

import numpy as np
from scipy import linalg

from ._conic import triangle_indices
from ._sos import Certificate, _decrease_rate

__all__ = [
    "ExactArray",
    "exact_decrease_certificate",
    "exact_quadratic_check",
    "proved_lower_bound",
    "time_to_ball",
    "exact_array",
    "exact_decrease_coefficients",
    "exact_repaired_gram",
    "is_positive_definite",
]


@dataclass(frozen=True)
class ExactArray:
    """``values * 2**exponent / denominator`` exactly (``values`` Python ints).

    Attributes
    ----------
    values : ndarray of dtype object
        Python integers.
    exponent : int
    denominator : int, default=1
    """

    values: np.ndarray
    exponent: int
    denominator: int = 1

    def fraction(self, index):
        """One entry as a :class:`fractions.Fraction`."""
        value = Fraction(int(self.values[index]), self.denominator)
        return value * Fraction(2) ** self.exponent

    def with_exponent(self, exponent):
        """The same numbers with a smaller (or equal) common exponent."""
        shift = self.exponent - exponent
        if shift < 0:
            raise ValueError("can only lower the exponent exactly")
        scale = 1 << shift
        return ExactArray(self.values * scale, exponent, self.denominator)


def exact_array(array):
    """The floats of ``array`` as integers times one power of two, exactly.

    Examples
    --------
    >>> e = exact_array([0.5, 3.0, -0.25])
    >>> e.values.tolist(), e.exponent
    ([2, 12, -1], -2)
    """
    array = np.asarray(array, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ValueError("exact arithmetic needs finite numbers")
    mantissa, exponent = np.frexp(array)
    # m in [0.5, 1): m * 2**53 is an integer of at most 53 bits
    integers = np.ldexp(mantissa, 53).astype(np.int64)
    exponent = exponent.astype(np.int64) - 53
    nonzero = integers != 0
    if not nonzero.any():
        return ExactArray(np.zeros(array.shape, dtype=object), 0)
    # strip trailing zero bits so the common exponent (and the integers) stay small
    low_bits = np.zeros_like(integers)
    work = np.abs(integers[nonzero])
    trailing = np.zeros(work.shape, dtype=np.int64)
    for bit in (32, 16, 8, 4, 2, 1):
        mask = (work & ((1 << bit) - 1)) == 0
        work = np.where(mask, work >> bit, work)
        trailing += np.where(mask, bit, 0)
    low_bits[nonzero] = trailing
    integers = np.where(nonzero, integers >> low_bits, 0)
    exponent = exponent + low_bits
    common = int(exponent[nonzero].min())
    shifts = np.where(nonzero, exponent - common, 0)
    values = np.empty(array.shape, dtype=object)
    flat_values = values.reshape(-1)
    for k, (m, s) in enumerate(zip(integers.ravel().tolist(), shifts.ravel().tolist())):
        flat_values[k] = m << s
    return ExactArray(values, common)


def _align(*arrays):
    if any(a.denominator != 1 for a in arrays):
        raise ValueError("can only align arrays without a denominator")
    exponent = min(a.exponent for a in arrays)
    return [a.with_exponent(exponent) for a in arrays], exponent


def exact_decrease_coefficients(structure, lyapunov_gram, coef):
    """Coefficients of ``p = -grad V . f``, exactly.

    Parameters
    ----------
    structure : DecreaseStructure
    lyapunov_gram : ndarray of shape (n_lyap, n_lyap)
        ``Q`` (its upper triangle is read).
    coef : ndarray of shape (n_field, n_dims)
        ``C``.

    Returns
    -------
    p : ExactArray of shape (n_monomials,)
    """
    rows, cols = triangle_indices(np.asarray(lyapunov_gram).shape[0])
    q = exact_array(np.asarray(lyapunov_gram, dtype=float)[rows, cols])
    c = exact_array(np.ravel(coef))
    terms = (structure._values.astype(np.int64).astype(object)
             * q.values[structure._lyap_tri] * c.values[structure._field_coef])
    p = np.zeros(len(structure.monomials), dtype=object)
    # unbuffered sum of Python integers per monomial
    np.add.at(p, structure._rows, -terms)
    return ExactArray(p, q.exponent + c.exponent)


def exact_repaired_gram(structure, p, gram):
    """``G`` changed exactly so that ``w^T G w`` has the coefficients ``p``.

    Each monomial's mismatch is spread evenly over the ordered pairs
    ``(a, b)`` with ``w_a w_b`` equal to it (the minimum-Frobenius-norm
    repair of :func:`~._sos.check_decrease_certificate`, done in rationals).

    Parameters
    ----------
    structure : DecreaseStructure
    p : ExactArray of shape (n_monomials,)
        Coefficients of ``-grad V . f`` (:func:`exact_decrease_coefficients`).
    gram : ndarray of shape (n_gram, n_gram)
        The numerical ``G`` (its upper triangle is read).

    Returns
    -------
    repaired : ExactArray of shape (n_gram, n_gram)
        Symmetric, with a common denominator.
    unmatched : ExactArray
        ``p`` on the monomials no pair ``w_a w_b`` produces (the proof needs
        these to be exactly zero).
    """
    n = structure.gram_exponents.shape[0]
    rows, cols = triangle_indices(n)
    g = exact_array(np.asarray(gram, dtype=float)[rows, cols])
    (p, g), exponent = _align(p, g)
    gram_map = structure.gram_map.tocoo()
    produced = np.zeros(len(structure.monomials), dtype=object)
    multiplicity = gram_map.data.astype(np.int64).astype(object)
    np.add.at(produced, gram_map.row, multiplicity * g.values[gram_map.col])
    residual = p.values - produced
    counts = np.rint(structure.pair_counts).astype(np.int64)
    matched = counts > 0
    denominator = lcm(*counts[matched].tolist()) if matched.any() else 1
    products = structure.gram_exponents[rows] + structure.gram_exponents[cols]
    ids = structure.monomials.ids(products)
    per_pair = np.zeros(len(residual), dtype=object)
    per_pair[matched] = residual[matched] * (denominator // counts[matched]).astype(object)
    upper = g.values * denominator + per_pair[ids]
    full = np.empty((n, n), dtype=object)
    full[rows, cols] = upper
    full[cols, rows] = upper
    unmatched = ExactArray(residual[~matched], exponent)
    return ExactArray(full, exponent, denominator), unmatched


def is_positive_definite(matrix):
    """Whether a symmetric exact matrix is positive definite, decided exactly.

    Parameters
    ----------
    matrix : ExactArray of shape (n, n)
        Symmetric (a ``ValueError`` otherwise: the remainder test is sound
        for symmetric matrices only).

    Returns
    -------
    positive_definite : bool
    method : str
        ``"cholesky+diagonal-dominance"`` or ``"bareiss"``, the argument
        that decided.

    Examples
    --------
    >>> m = exact_array([[2.0, 1.0], [1.0, 2.0]])
    >>> is_positive_definite(m)
    (True, 'cholesky+diagonal-dominance')
    >>> is_positive_definite(exact_array([[1.0, 2.0], [2.0, 1.0]]))[0]
    False
    """
    values = matrix.values
    n = values.shape[0]
    if n == 0:
        return True, "empty"
    if any(values[i, j] != values[j, i] for i in range(n) for j in range(i + 1, n)):
        raise ValueError("is_positive_definite decides symmetric matrices only")
    verdict = _remainder_test(values)
    if verdict is not None:
        return verdict, "cholesky+diagonal-dominance"
    return _bareiss_positive_definite(values), "bareiss"


def _remainder_test(M):
    # M: integer matrix (any positive scale). True when proved positive
    # definite, None when the test cannot decide (Bareiss then does).
    n = M.shape[0]
    magnitude = max(abs(int(v)) for v in M.ravel())
    if magnitude == 0:
        return False
    shift = max(magnitude.bit_length() - 60, 0)
    approx = np.array([[float(int(v) >> shift) if shift else float(v) for v in row]
                       for row in M])
    top = float(np.abs(approx).max())
    A = approx / top
    eigenvalue = float(np.linalg.eigvalsh((A + A.T) / 2)[0])
    if eigenvalue <= 0:
        return None  # negative or too close to call in floats: decide exactly
    try:
        L = np.linalg.cholesky(A - 0.5 * eigenvalue * np.eye(n))
    except np.linalg.LinAlgError:
        return None
    # exact: E = M - t * L L^T with t = top * 2**shift, all as integers
    el = exact_array(L)
    et = exact_array(np.array([top]))
    LLt = el.values.dot(el.values.T)
    factor_exponent = 2 * el.exponent + et.exponent + shift
    t_int = int(et.values[0])
    if factor_exponent >= 0:
        E = M - (LLt * t_int) * (1 << factor_exponent)
    else:
        E = M * (1 << -factor_exponent) - LLt * t_int
    diagonal = np.array([E[i, i] for i in range(n)], dtype=object)
    off = np.array([sum(abs(E[i, j]) for j in range(n) if j != i) for i in range(n)],
                   dtype=object)
    if all(d >= o for d, o in zip(diagonal, off)):
        return True
    return None


def _bareiss_positive_definite(M):
    # Sylvester: positive definite iff every leading principal minor is > 0;
    # Bareiss' fraction-free elimination yields them as its pivots
    A = [[int(v) for v in row] for row in M]
    n = len(A)
    previous = 1
    for k in range(n):
        pivot = A[k][k]
        if pivot <= 0:
            return False
        for i in range(k + 1, n):
            Ai, Ak = A[i], A[k]
            aik = Ai[k]
            for j in range(k + 1, n):
                Ai[j] = (Ai[j] * pivot - aik * Ak[j]) // previous
        previous = pivot
    return True


def _combine(terms):
    """``sum_k c_k * M_k`` exactly, for ExactArrays ``M_k`` and int ``c_k``;
    returns the integer matrix of the sum up to one positive factor."""
    denominator = lcm(*[m.denominator for _, m in terms])
    exponent = min(m.exponent for _, m in terms)
    total = 0
    for c, m in terms:
        total = total + m.values * (c * (denominator // m.denominator)
                                    * (1 << (m.exponent - exponent)))
    return ExactArray(total, exponent, denominator)


def _scaled(matrix, factor):
    # ExactArray matrix times the float factor, exactly
    f = exact_array(np.array([factor]))
    return ExactArray(matrix.values * int(f.values[0]), matrix.exponent + f.exponent,
                      matrix.denominator)


def _embedded(matrix, positions, size):
    # an n x n ExactArray placed at rows/cols ``positions`` of a zero size x size one
    values = np.zeros((size, size), dtype=object)
    values[np.ix_(positions, positions)] = matrix.values
    return ExactArray(values, matrix.exponent, matrix.denominator)


def proved_lower_bound(matrix, shift_matrix, estimate):
    """The largest of ``estimate * (1 - 2**-k)``, ``k = 10, 4, 1``, for which
    ``matrix - c * shift_matrix`` is proved positive definite; 0.0 if none.

    ``matrix`` and ``shift_matrix`` are ExactArrays; ``c`` is a float, read
    exactly, so the bound returned is a proved one.
    """
    if not (np.isfinite(estimate) and estimate > 0):
        return 0.0
    for k in (10, 4, 1):
        c = float(estimate * (1.0 - 2.0 ** -k))
        if c <= 0:
            continue
        difference = _combine([(1, matrix), (-1, _scaled(shift_matrix, c))])
        if is_positive_definite(difference)[0]:
            return c
    return 0.0


def _to_float(value):
    # the nearest float of a rational, +-inf beyond the float range (figures only)
    try:
        return float(value)
    except OverflowError:
        return float("inf") if value > 0 else float("-inf")


def _float_matrix(exact):
    # the nearest floats (for the reported figures only, never for the proof)
    scale = Fraction(2) ** exact.exponent / exact.denominator
    return np.array([[_to_float(int(v) * scale) for v in row] for row in exact.values])


def _max_abs(exact):
    if exact.values.size == 0:
        return 0.0
    largest = max(abs(int(v)) for v in exact.values.ravel())
    return _to_float(Fraction(largest, exact.denominator) * Fraction(2) ** exact.exponent)


def exact_decrease_certificate(structure, lyapunov_gram, coef, gram, *, eps):
    """Prove ``V > 0`` and ``-grad V . f = w^T G w`` with ``G > 0`` in exact arithmetic.

    The stored floats ``Q`` (``lyapunov_gram``), ``C`` (``coef``) and the
    numerical ``G`` are read as the rationals they are; ``p = -grad V . f``
    is computed exactly; every coefficient of ``p`` that no product
    ``w_a w_b`` produces must be exactly zero; the mismatch is spread over
    ``G`` exactly; and ``Q`` and the repaired ``G`` must be positive definite,
    decided exactly (:func:`is_positive_definite`). No tolerance is used.

    On top, the decay rate ``gamma`` with ``G - gamma E_Q`` proved positive
    definite (``E_Q``: ``Q`` on the monomials of ``m`` inside ``w``) gives
    ``Vdot <= -gamma V`` everywhere, hence ``V(t) <= V(0) exp(-gamma t)``.

    Parameters
    ----------
    structure : DecreaseStructure
    lyapunov_gram : ndarray of shape (n_lyap, n_lyap)
    coef : ndarray of shape (n_field, n_dims)
    gram : ndarray of shape (n_gram, n_gram)
    eps : float
        Margin the program was solved with (recorded).

    Returns
    -------
    certificate : Certificate
        ``proof="exact"``; ``gram`` holds the nearest floats of the exactly
        repaired ``G`` (the proof itself is not rounded).
    """
    Q = np.asarray(lyapunov_gram, dtype=float)
    p = exact_decrease_coefficients(structure, Q, coef)
    repaired, unmatched = exact_repaired_gram(structure, p, gram)
    exact_q = exact_array(Q)
    # decided on the integers: a float of a nonzero coefficient may round to 0
    top_nonzero = any(int(v) != 0 for v in unmatched.values)
    top_residual = _max_abs(unmatched)
    q_ok = bool(np.array_equal(Q, Q.T)) and is_positive_definite(exact_q)[0]
    g_ok, method = is_positive_definite(repaired)
    G = _float_matrix(repaired)
    q_min = float(np.linalg.eigvalsh(Q)[0])
    g_min = float(np.linalg.eigvalsh(G)[0])
    matching = float(np.max(np.abs(_float_vector(p) - _produced_float(structure, gram)),
                            initial=0.0))
    failures = []
    if not q_ok:
        failures.append(f"Q is not positive definite in exact arithmetic "
                        f"(smallest eigenvalue {q_min:.3g})")
    if top_nonzero:
        failures.append(f"grad V . f has a coefficient {top_residual:.3g} that no sum of "
                        "squares on w can produce (it must be exactly zero)")
    if not g_ok:
        failures.append(f"the repaired G is not positive definite in exact arithmetic "
                        f"(smallest eigenvalue {g_min:.3g})")
    verified = not failures
    rate = decay = 0.0
    if verified:
        rate = _decrease_rate(G, structure.gram_exponents)
        positions = structure.lyapunov_positions
        embedded = _embedded(exact_q, positions, G.shape[0])
        decay = proved_lower_bound(repaired, embedded, _decay_estimate(G, Q, positions))
        message = (f"exact proof ({method}): V > 0, -Vdot = w^T G w with G > 0, "
                   f"Vdot <= -{decay:.3g} V; smallest eigenvalues Q {q_min:.3g}, G {g_min:.3g}")
    else:
        message = "not verified: " + "; ".join(failures)
    return Certificate(
        verified=verified, lyapunov_min_eigenvalue=q_min, gram_min_eigenvalue=g_min,
        decrease_rate=rate, matching_residual=matching, top_degree_residual=top_residual,
        gram=G, gram_exponents=structure.gram_exponents, eps=float(eps), message=message,
        proof="exact" if verified else "none", decay_rate=decay,
    )


def _float_vector(exact):
    scale = Fraction(2) ** exact.exponent / exact.denominator
    return np.array([_to_float(int(v) * scale) for v in exact.values])


def _produced_float(structure, gram):
    rows, cols = triangle_indices(np.asarray(gram).shape[0])
    return structure.gram_map @ np.asarray(gram, dtype=float)[rows, cols]


def _decay_estimate(G, Q, positions):
    # largest gamma with G - gamma E_Q >= 0, in floats: the smallest generalised
    # eigenvalue of (Schur complement of G on m's rows, Q)
    rest = np.setdiff1d(np.arange(G.shape[0]), positions)
    A = G[np.ix_(positions, positions)]
    try:
        if rest.size:
            B = G[np.ix_(positions, rest)]
            A = A - B @ np.linalg.solve(G[np.ix_(rest, rest)], B.T)
        return float(linalg.eigh((A + A.T) / 2, Q, eigvals_only=True)[0])
    except (np.linalg.LinAlgError, ValueError):
        return 0.0


def exact_quadratic_check(P, A):
    """Decide ``V = z^T P z > 0`` and ``Vdot < 0`` along every ``A_k`` exactly.

    ``V`` reads the symmetric part of ``P``; with ``S = P + P^T`` (exact),
    ``2 Vdot = z^T (S A_k + A_k^T S) z`` along ``zdot = A_k z``, so the
    checks are ``S > 0`` and ``-(S A_k + A_k^T S) > 0``.

    Parameters
    ----------
    P : ndarray of shape (n_dims, n_dims)
    A : ndarray of shape (n_components, n_dims, n_dims)

    Returns
    -------
    lyapunov_ok : bool
    decrease_ok : ndarray of bool, shape (n_components,)
    decay_rate : float
        A proved ``gamma`` with ``-(S A_k + A_k^T S) - gamma S`` positive
        definite for every ``k``, so ``Vdot <= -gamma V`` along any convex
        combination of the ``A_k`` (the mixture); 0.0 if none is proved.
    """
    P = np.asarray(P, dtype=float)
    A = np.asarray(A, dtype=float)
    exact_p = exact_array(P)
    S = ExactArray(exact_p.values + exact_p.values.T, exact_p.exponent)
    S_float = P + P.T
    lyapunov_ok = is_positive_definite(S)[0]
    decreases, rates = [], []
    for A_k in A:
        exact_a = exact_array(A_k)
        SA = S.values.dot(exact_a.values)
        negative = ExactArray(-(SA + SA.T), S.exponent + exact_a.exponent)
        ok = is_positive_definite(negative)[0]
        decreases.append(ok)
        rate = 0.0
        if ok and lyapunov_ok:
            M = -(S_float @ A_k + A_k.T @ S_float)
            try:
                estimate = float(linalg.eigh((M + M.T) / 2, S_float, eigvals_only=True)[0])
            except (np.linalg.LinAlgError, ValueError):
                estimate = 0.0
            rate = proved_lower_bound(negative, S, estimate)
        rates.append(rate)
    proved = lyapunov_ok and all(decreases) and len(rates) > 0
    return lyapunov_ok, np.array(decreases, dtype=bool), float(min(rates)) if proved else 0.0


def time_to_ball(lyapunov_exponents, lyapunov_gram, decay_rate, box, radius):
    """A proved time after which every start in a box is within ``radius`` of 0.

    With ``Vdot <= -decay_rate V`` (proved), ``V >= lam |z|^2`` (``lam`` a
    proved lower bound of ``Q``'s smallest eigenvalue; ``m`` holds every
    ``z_i``) and ``V <= V_box`` on the box (a bound from ``|Q|`` and the box's
    corners, in rationals), ``|z(t)| <= radius`` for every start in the box
    once ``t >= log(V_box / (lam radius^2)) / decay_rate``.

    Parameters
    ----------
    lyapunov_exponents : ndarray of shape (n_lyap, n_dims)
    lyapunov_gram : ndarray of shape (n_lyap, n_lyap)
    decay_rate : float
        A proved rate (``Certificate.decay_rate``).
    box : ndarray of shape (n_dims,)
        Half-widths of the box ``|z_i| <= box[i]`` around 0.
    radius : float

    Returns
    -------
    time : float
        Rounded up; 0.0 if the box is inside the ball already, ``inf``
        without a rate or a proved lower bound of ``Q``.
    """
    Q = np.asarray(lyapunov_gram, dtype=float)
    if not np.array_equal(Q, Q.T):
        raise ValueError("the Lyapunov Gram matrix must be symmetric")
    exponents = np.asarray(lyapunov_exponents)
    box = np.abs(np.asarray(box, dtype=float))
    n = Q.shape[0]
    identity = ExactArray(np.eye(n, dtype=int).astype(object), 0)
    lam = proved_lower_bound(exact_array(Q), identity, float(np.linalg.eigvalsh(Q)[0]))
    if lam <= 0:
        return float("inf")
    corners = [Fraction(float(b)) for b in box]
    upper = Fraction(0)
    for a in range(n):
        for b in range(n):
            power = exponents[a] + exponents[b]
            term = Fraction(abs(float(Q[a, b])))
            for corner, p in zip(corners, power):
                term *= corner ** int(p)
            upper += term
    ratio = upper / (Fraction(lam) * Fraction(float(radius)) ** 2)
    if ratio <= 1:
        return 0.0  # V <= lam r^2 on the box already, and V does not grow
    if not decay_rate > 0:
        return float("inf")
    return _rounded_up_log(_to_float(ratio)) / decay_rate * (1.0 + 1e-12)


def _rounded_up_log(value):
    # log(value) for value > 1, rounded up: an absolute margin covers a value
    # near 1 (where log's relative error is large), a relative one the rest
    return float(np.log(value)) * (1.0 + 1e-12) + 1e-15
