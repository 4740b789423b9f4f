"""Monomial bases and dense polynomial arithmetic on exponent arrays.

A polynomial in ``n_dims`` variables is a pair ``(exponents, coef)``: an int
array of shape (n_terms, n_dims) whose rows are monomial exponents, and the
coefficients of those monomials (a trailing axis may hold several polynomials
with the same support). Bases are in graded order, and within one degree in
the order of :class:`sklearn.preprocessing.PolynomialFeatures`.
"""

from functools import lru_cache
from itertools import combinations_with_replacement

import numpy as np

__all__ = [
    "monomial_exponents",
    "evaluate_monomials",
    "single_point_monomials",
    "monomial_jacobian",
    "MonomialIndex",
    "format_polynomial",
]


def monomial_exponents(n_dims, min_degree, max_degree):
    """All monomials of total degree ``min_degree..max_degree``.

    Parameters
    ----------
    n_dims : int
        Number of variables.
    min_degree, max_degree : int
        Smallest and largest total degree (inclusive).

    Returns
    -------
    exponents : ndarray of shape (n_monomials, n_dims), dtype int
        One row per monomial, graded by degree.

    Examples
    --------
    >>> monomial_exponents(2, 1, 2).tolist()
    [[1, 0], [0, 1], [2, 0], [1, 1], [0, 2]]
    """
    rows = []
    for degree in range(min_degree, max_degree + 1):
        for combo in combinations_with_replacement(range(n_dims), degree):
            rows.append(np.bincount(combo, minlength=n_dims))
    if not rows:
        return np.zeros((0, n_dims), dtype=int)
    return np.asarray(rows, dtype=int)


def _power_table(Z, max_power):
    # powers[s, i, p] = Z[s, i] ** p, built by repeated multiplication
    powers = np.empty(Z.shape + (max_power + 1,), dtype=float)
    powers[..., 0] = 1.0
    for p in range(1, max_power + 1):
        powers[..., p] = powers[..., p - 1] * Z
    return powers


def evaluate_monomials(Z, exponents):
    """Evaluate every monomial of a basis at every point.

    Parameters
    ----------
    Z : ndarray of shape (n_points, n_dims)
        Points.
    exponents : ndarray of shape (n_monomials, n_dims)
        Monomial exponents.

    Returns
    -------
    features : ndarray of shape (n_points, n_monomials)
    """
    Z = np.asarray(Z, dtype=float)
    exponents = np.asarray(exponents)
    if exponents.size == 0:
        return np.ones((Z.shape[0], exponents.shape[0]))
    if Z.shape[0] >= _RECURRENCE_MIN_POINTS:
        # the cache key: the exponents' bytes, in the dtype the plan reads back
        plan = _recurrence_plan(exponents.astype(np.int64).tobytes(), exponents.shape)
        if plan is not None:
            return _evaluate_by_recurrence(Z, plan)
    return _evaluate_from_powers(_power_table(Z, int(exponents.max())), exponents)


def single_point_monomials(exponents):
    """A fast ``u -> monomials(u)`` for one point at a time (a control loop's step).

    The index tables are built once here; the returned function does no
    checking and allocates two small arrays per call: a table of the powers
    ``u_j ** p`` (by ``**`` on floats, exact for ``p <= 1`` and within an
    ulp or two above) and the products of its entries per monomial.

    Parameters
    ----------
    exponents : ndarray of shape (n_monomials, n_dims)

    Returns
    -------
    monomials : callable
        ``monomials(u)`` for ``u`` of shape (n_dims,) returns an ndarray of
        shape (n_monomials,), as a row of :func:`evaluate_monomials`.

    Examples
    --------
    >>> import numpy as np
    >>> E = monomial_exponents(2, 0, 2)
    >>> single_point_monomials(E)(np.array([2.0, 3.0])).tolist()
    [1.0, 2.0, 3.0, 4.0, 6.0, 9.0]
    """
    exponents = np.asarray(exponents, dtype=np.intp)
    n_dims = exponents.shape[1]
    powers = np.arange(int(exponents.max(initial=0)) + 1, dtype=float)[:, None]
    # entry (p, j) of the flattened power table is at p * n_dims + j
    flat = (exponents * n_dims + np.arange(n_dims)).T.copy()

    def monomials(u):
        # 0.0 ** 0.0 is 1.0, so the table's first row is ones; one take and
        # one product were measured the fastest of the numpy forms
        return (u ** powers).ravel().take(flat).prod(axis=0)

    return monomials


# below this many points the per-monomial loop of the recurrence costs more
# than it saves (a control loop evaluates one point at a time)
_RECURRENCE_MIN_POINTS = 64


@lru_cache(maxsize=64)
def _recurrence_plan(exponent_bytes, shape):
    """``(parent, variable)`` per monomial, parents first, or None.

    Each monomial is its parent (one degree lower, in the basis, or the
    constant ``-1``) times one variable, so a whole basis costs one vector
    product per monomial. None when a parent is missing from the basis.
    """
    exponents = np.frombuffer(exponent_bytes, dtype=np.int64).reshape(shape)
    index = {tuple(e): k for k, e in enumerate(exponents)}
    order = np.argsort(exponents.sum(axis=1), kind="stable")
    steps = []
    for k in order:
        e = exponents[k]
        if not e.any():
            steps.append((k, -2, -1))  # the constant monomial
            continue
        for i in np.flatnonzero(e)[::-1]:
            lower = e.copy()
            lower[i] -= 1
            parent = -1 if not lower.any() else index.get(tuple(lower))
            if parent is not None:
                steps.append((k, parent, i))
                break
        else:
            return None
    return tuple(steps)


def _evaluate_by_recurrence(Z, plan):
    columns = Z.T.copy()  # rows of one coordinate: contiguous products
    F = np.empty((len(plan), Z.shape[0]))
    for k, parent, i in plan:
        if parent == -2:
            F[k] = 1.0
        elif parent == -1:
            F[k] = columns[i]
        else:
            np.multiply(F[parent], columns[i], out=F[k])
    return F.T


def monomial_jacobian(Z, exponents):
    """Partial derivatives of every monomial of a basis at every point.

    Returns
    -------
    jacobian : ndarray of shape (n_points, n_monomials, n_dims)
        ``jacobian[s, k, i]`` is ``d z^e_k / d z_i`` at ``Z[s]``.
    """
    Z = np.asarray(Z, dtype=float)
    exponents = np.asarray(exponents)
    n_points, n_dims = Z.shape
    jacobian = np.zeros((n_points, exponents.shape[0], n_dims))
    if exponents.size == 0:
        return jacobian
    powers = _power_table(Z, int(exponents.max()))
    for i in range(n_dims):
        lowered = exponents.copy()
        lowered[:, i] = np.maximum(lowered[:, i] - 1, 0)
        jacobian[:, :, i] = _evaluate_from_powers(powers, lowered) * exponents[:, i]
    return jacobian


def _evaluate_from_powers(powers, exponents):
    # monomials from a table of powers built by _power_table
    features = np.ones((powers.shape[0], exponents.shape[0]))
    for i in range(powers.shape[1]):
        features *= powers[:, i, exponents[:, i]]
    return features


class MonomialIndex:
    """Integer ids for exponent rows, so monomials can be matched by lookup.

    Exponent rows are packed into one integer each (mixed radix with base
    ``max_degree + 1``); ``ids`` maps any array of rows to positions in the
    sorted list of known monomials.

    Parameters
    ----------
    exponents : ndarray of shape (n_monomials, n_dims)
        The monomials to index (duplicates are merged).
    max_degree : int
        An upper bound on any single exponent of any monomial to be looked up.
    """

    def __init__(self, exponents, max_degree):
        exponents = np.asarray(exponents, dtype=np.int64)
        self.base = int(max_degree) + 1
        self.n_dims = exponents.shape[1]
        keys, first = np.unique(self._pack(exponents), return_index=True)
        self.keys = keys
        self.exponents = exponents[first]

    def _pack(self, exponents):
        weights = self.base ** np.arange(self.n_dims, dtype=np.int64)
        return np.asarray(exponents, dtype=np.int64) @ weights

    def __len__(self):
        return len(self.keys)

    def ids(self, exponents):
        """Positions of ``exponents`` rows in the index; KeyError if unknown."""
        exponents = np.asarray(exponents)
        if exponents.size and (exponents.min() < 0 or exponents.max() >= self.base):
            raise KeyError("some monomials are not in the index")
        packed = self._pack(exponents)
        pos = np.searchsorted(self.keys, packed)
        pos = np.minimum(pos, len(self.keys) - 1)
        if not np.array_equal(self.keys[pos], packed):
            raise KeyError("some monomials are not in the index")
        return pos


def format_polynomial(exponents, coef, names, *, precision=4, threshold=0.0):
    """A readable string of a polynomial, e.g. ``-1.2*z0 + 0.5*z0^2*z1``.

    Parameters
    ----------
    exponents : ndarray of shape (n_terms, n_dims)
    coef : ndarray of shape (n_terms,)
    names : sequence of str
        Variable names, one per dimension.
    precision : int, default=4
        Significant digits of each coefficient.
    threshold : float, default=0.0
        Terms with ``|coef| <= threshold`` are left out.
    """
    terms = []
    for row, c in zip(exponents, coef):
        if abs(c) <= threshold:
            continue
        factors = [
            name if e == 1 else f"{name}^{e}" for name, e in zip(names, row) if e > 0
        ]
        monomial = "*".join(factors)
        value = f"{abs(c):.{precision}g}"
        body = f"{value}*{monomial}" if monomial else value
        sign = "-" if c < 0 else "+"
        terms.append((sign, body))
    if not terms:
        return "0"
    first_sign, first_body = terms[0]
    text = ("-" if first_sign == "-" else "") + first_body
    for sign, body in terms[1:]:
        text += f" {sign} {body}"
    return text
