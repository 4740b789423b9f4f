"""A curvature prior on polynomial fields: exact Hessian energy over a box.

A polynomial of degree ``2*alpha - 1`` fitted to narrow tubes of demonstrations is
free between and beyond them; a ridge on monomial coefficients is a weak
prior on the *shape* of the field. The prior here is the mean squared
Frobenius norm of the Hessian of every component of ``f`` over a box ``B``
around the data,

    ``P(C) = sum_i mean_{z in B} |Hess f_i(z)|_F^2 = sum_i C[:, i]^T S C[:, i]``,

zero on linear fields (it penalises bending, not motion). It is exact: the
second derivatives of monomials are scaled monomials, and the mean of
``z^p`` over a box is a product of one-dimensional moments, so ``S`` is a
small dense matrix computed in closed form.
"""

import numpy as np

__all__ = ["curvature_gram", "curvature_factor", "default_smoothing", "smoothing_box"]

# the box of the prior reaches this fraction of the data's width beyond it
_BOX_WIDENING = 0.1
# smoothing="auto": this weight divided by a power of the demonstrations' covered
# ground (capped); benchmarks/results/tuning/tune_smoothing_power.md
_SMOOTHING_PER_DEMO = 3e-5
_SMOOTHING_POWER = 2.0
_MAX_COUNTED_DEMOS = 30


def smoothing_box(Z, widening=_BOX_WIDENING):
    """The region of the curvature prior: the data's bounding box, widened.

    Parameters
    ----------
    Z : ndarray of shape (n_samples, n_dims)
        Positions (normalised coordinates). The attractor (the origin) is
        always inside the box.
    widening : float, default=0.1
        Each side moves out by this fraction of the box's width on that axis.

    Returns
    -------
    lower, upper : ndarray of shape (n_dims,)

    Examples
    --------
    >>> import numpy as np
    >>> smoothing_box(np.array([[0.2, -1.0], [1.0, 0.5]]))
    (array([-0.1 , -1.15]), array([1.1 , 0.65]))
    """
    Z = np.asarray(Z, dtype=float)
    lower = np.minimum(Z.min(axis=0), 0.0)
    upper = np.maximum(Z.max(axis=0), 0.0)
    width = upper - lower
    return lower - widening * width, upper + widening * width


def _box_moment_table(lower, upper, max_power):
    # table[j, p] = mean over [lower_j, upper_j] of t^p
    p = np.arange(max_power + 1)
    lower, upper = np.asarray(lower, float)[:, None], np.asarray(upper, float)[:, None]
    width = upper - lower
    return (upper ** (p + 1) - lower ** (p + 1)) / ((p + 1) * width)


def curvature_gram(exponents, lower, upper):
    """``S`` with ``c^T S c`` the mean of ``|Hess p|_F^2`` over a box.

    Parameters
    ----------
    exponents : ndarray of shape (n_monomials, n_dims)
        Monomial basis of the polynomial ``p(z) = sum_k c_k z^exponents[k]``.
    lower, upper : ndarray of shape (n_dims,)
        The box, ``lower < upper`` on every axis.

    Returns
    -------
    S : ndarray of shape (n_monomials, n_monomials)
        Symmetric positive semidefinite; zero on the rows of monomials of
        degree <= 1.

    Examples
    --------
    On ``[0, 1]``, ``p = z^2`` has ``p'' = 2``: ``mean |p''|^2 = 4``.

    >>> import numpy as np
    >>> curvature_gram(np.array([[1], [2]]), np.zeros(1), np.ones(1))
    array([[0., 0.],
           [0., 4.]])
    """
    exponents = np.asarray(exponents, dtype=int)
    n_monomials, n_dims = exponents.shape
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if np.any(~(upper > lower)):
        raise ValueError(f"the box must have upper > lower on every axis; got {lower}, {upper}")
    max_power = max(2 * int(exponents.max(initial=0)), 0)
    moments = _box_moment_table(lower, upper, max_power)
    S = np.zeros((n_monomials, n_monomials))
    for a in range(n_dims):
        for b in range(a, n_dims):
            # d^2 z^e / dz_a dz_b = scale * z^(e - u_a - u_b)
            scale = exponents[:, a] * (exponents[:, b] - (a == b))
            lowered = exponents.copy()
            lowered[:, a] -= 1
            lowered[:, b] -= 1
            active = scale != 0
            if not np.any(active):
                continue
            low = lowered[active]
            mean = np.ones((low.shape[0], low.shape[0]))
            for j in range(n_dims):
                mean *= moments[j][low[:, None, j] + low[None, :, j]]
            block = np.outer(scale[active], scale[active]) * mean
            # the Frobenius norm counts an off-diagonal entry twice
            S[np.ix_(active, active)] += block if a == b else 2.0 * block
    return S


def curvature_factor(exponents, lower, upper):
    """A factor ``L`` with ``L^T L = curvature_gram(exponents, lower, upper)``.

    Rows of zero weight (the null space: polynomials of degree <= 1) are
    dropped, so ``L`` has ``rank(S)`` rows.

    Returns
    -------
    L : ndarray of shape (rank, n_monomials)

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn._core._polynomial import monomial_exponents
    >>> E = monomial_exponents(2, 1, 3)
    >>> L = curvature_factor(E, -np.ones(2), np.ones(2))
    >>> L.shape, bool(np.allclose(L.T @ L, curvature_gram(E, -np.ones(2), np.ones(2))))
    ((7, 9), True)
    """
    S = curvature_gram(exponents, lower, upper)
    values, vectors = np.linalg.eigh(S)
    keep = values > values.max(initial=0.0) * 1e-12
    return np.sqrt(values[keep])[:, None] * vectors[:, keep].T


def default_smoothing(n_demos):
    """The weight of the curvature prior for ``smoothing="auto"``.

    ``3e-5 / n_demos**2``, with ``n_demos`` the demonstrations' worth of
    ground the data cover
    (:func:`~plyds_sklearn._core._demonstrations.covered_demonstrations`:
    demonstrations along distinct routes count one each, ground that several
    pass within 1% of the extent of counts once), at most 30. From one
    demonstration the prior is what makes the field usable between and
    beyond it. Each further demonstration along new ground observes the field
    along its own path and also fixes what it must do between the paths, so
    the prior's weight shrinks faster than a Bayesian prior's against a
    likelihood of independent observations (``1 / n``). Measured on the
    tuning sets below (geometric-mean ratios to LPV-DS, powers 1 / 2 / 3):
    held-out rollout DTW from three LASA demonstrations 0.684 / 0.667 /
    0.646, on composed multi-route motions 0.861 / 0.828 / 0.799, on 3-D arm
    demonstrations 0.894 / 0.787 / 0.741 (time-aligned rollout MSE 0.944 /
    0.919 / 0.938), one demonstration unchanged; but from five trajectories
    of a known system from scattered starts the held-out velocity error
    grows 33 / 72 / 168 times LPV-DS's: there the tube and lead-in priors
    assert a contraction onto each trajectory that the system does not
    have, and the curvature prior was what held them in check (without
    those two priors the same fits give 9). The power 2 keeps most of the
    gains where demonstrations follow routes and costs the least where they
    do not. A demonstration repeated along the same ground observes the same
    stretch again and shrinks it less.

    The constant, the power and the cap were chosen on tuning data that no
    benchmark tests on: the 18 LASA motions outside the paper protocol's
    eight, demonstrations 1-4 only (``benchmarks/tune_defaults.py``), the six
    composed multi-route motions of ``benchmarks/multi_route.py`` (``--set
    routes``) and simulated-arm demonstrations recorded with another seed
    than the manipulation benchmark's (``benchmarks/tune_3d.py``). Records:
    ``benchmarks/results/tuning/tune_smoothing_power.md`` (the power),
    ``tune_smoothing_per_demo_degree.md`` (the constant),
    ``tune_coverage.md`` (covered ground rather than a count) and
    ``tune_3d.md`` (the cap).

    Parameters
    ----------
    n_demos : float
        Demonstrations (covered ground, or a count).

    Returns
    -------
    smoothing : float

    Examples
    --------
    >>> [float(f"{default_smoothing(n):.3g}") for n in (1, 3, 100)]
    [3e-05, 3.33e-06, 3.33e-08]
    """
    counted = min(max(float(n_demos), 1.0), _MAX_COUNTED_DEMOS)
    return _SMOOTHING_PER_DEMO / counted**_SMOOTHING_POWER
