"""The orientation's pace as a function of the position (pure functions).

A pose policy ``v = f(p)``, ``W = kappa(p) g(q)``: the learned orientation
field ``g``, certified, is rescaled by a positive scalar of the position.
A positive scalar factor changes the speed along the orientation's orbits,
not the orbits, and its Lyapunov function still decreases, at ``kappa(p(t))``
times the certified rate. With ``kappa`` bounded below by a positive
constant, every orientation still converges, whatever the position does.
What the factor adds is timing: a demonstration that holds its orientation
while it carries, and turns on arrival, is reproduced in time, which a field
of the orientation alone cannot do (its pace can depend on the orientation
only).

``kappa(p) = exp(clip(phi(z) . w, log kappa_min, log kappa_max))`` with
``phi`` the monomials of degree at most 2 of ``z = (p - p*) / extent``: a
weighted least-squares fit of ``log kappa_i``, the ratio of each sample's
demonstrated angular velocity to ``g``'s along ``g``.
"""

import numpy as np

__all__ = ["PaceModel", "fit_pace"]

# samples whose fitted angular speed is below this fraction of the largest
# have no reliable ratio (the target, rests)
_MIN_SPEED_FRACTION = 0.05
# the widest range of the factor, whatever the data say
_FACTOR_RANGE = (0.05, 20.0)


def _features(Z):
    """1, z_i and z_i z_j (i <= j): the monomials of degree at most 2."""
    n, d = Z.shape
    columns = [np.ones(n)] + [Z[:, i] for i in range(d)]
    columns += [Z[:, i] * Z[:, j] for i in range(d) for j in range(i, d)]
    return np.column_stack(columns)


class PaceModel:
    """``kappa(p)``: a positive, bounded factor of the orientation's speed.

    Attributes
    ----------
    center, extent : ndarray of shape (3,) and float
        ``z = (p - center) / extent``.
    weights : ndarray of shape (n_features,)
        Coefficients of ``log kappa`` on the monomials of ``z``.
    bounds : tuple of float
        ``(kappa_min, kappa_max)``, ``kappa_min > 0``.
    """

    def __init__(self, center, extent, weights, bounds):
        self.center = np.asarray(center, dtype=float)
        self.extent = float(extent)
        self.weights = np.asarray(weights, dtype=float)
        self.bounds = (float(bounds[0]), float(bounds[1]))

    def __call__(self, P):
        """``kappa`` at positions ``P`` of shape (n, 3) (or one of shape (3,))."""
        P = np.asarray(P, dtype=float)
        single = P.ndim == 1
        Z = (np.atleast_2d(P) - self.center) / self.extent
        log_factor = np.clip(_features(Z) @ self.weights, *np.log(self.bounds))
        factor = np.exp(log_factor)
        return factor[0] if single else factor


def fit_pace(P, W, W_fitted, center, *, ridge=1e-3):
    """Fit ``kappa(p)`` so that ``kappa(p_i) g(q_i)`` matches the demonstrated ``W_i``.

    Parameters
    ----------
    P : ndarray of shape (n, 3)
        Demonstrated positions.
    W : ndarray of shape (n, 3)
        Demonstrated angular velocities.
    W_fitted : ndarray of shape (n, 3)
        The orientation field ``g`` at the demonstrated orientations.
    center : ndarray of shape (3,)
        The target position.
    ridge : float, default=1e-3
        Ridge penalty on the coefficients (relative to the weighted Gram
        matrix's mean diagonal).

    Returns
    -------
    pace : PaceModel
        Its bounds are the 5th and 95th percentiles of the samples' ratios,
        within ``(0.05, 20)``.
    """
    P = np.asarray(P, dtype=float)
    speed2 = np.sum(W_fitted**2, axis=1)
    reliable = speed2 > (_MIN_SPEED_FRACTION**2) * speed2.max()
    ratio = np.sum(W * W_fitted, axis=1)[reliable] / speed2[reliable]
    ratio = np.clip(ratio, *_FACTOR_RANGE)
    low, high = np.percentile(ratio, [5.0, 95.0])
    bounds = (max(low, _FACTOR_RANGE[0]), min(max(high, low * 1.0001), _FACTOR_RANGE[1]))
    extent = float(np.max(np.abs(P - center))) or 1.0
    X = _features((P[reliable] - center) / extent)
    # weighted by |g|^2: the ratio's reliability (its error is W's over |g|)
    weight = speed2[reliable]
    gram = X.T @ (weight[:, None] * X)
    gram += ridge * np.mean(np.diag(gram)) * np.eye(len(gram))
    weights = np.linalg.solve(gram, X.T @ (weight * np.log(ratio)))
    return PaceModel(center, extent, weights, bounds)
