"""Where the tangent chart's certificate holds on the orientations (pure functions).

The inner certificate proves convergence of ``rdot = g(r)`` in all of R^3;
the chart ``r = log(q * conj(q*))`` is a diffeomorphism only on the open
ball ``|r| < pi``. A sublevel set ``{V < c}`` with ``c`` the minimum of
``V`` on the sphere ``|r| = pi`` is forward invariant and lies in the ball
(``V`` decreases along paths and cannot reach ``c`` inside), so every start
of the ball of radius ``rho`` with ``max_{|r| <= rho} V < c`` converges.
"""

import numpy as np

__all__ = ["chart_region_angle", "chart_lyapunov", "sphere_directions"]


def sphere_directions(n):
    """``n`` nearly uniform unit vectors of R^3 (a Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    azimuth = np.pi * (1.0 + 5.0**0.5) * k
    ring = np.sqrt(1.0 - z**2)
    return np.column_stack([ring * np.cos(azimuth), ring * np.sin(azimuth), z])


def chart_lyapunov(estimator):
    """``r -> V(r)`` of a fitted certified estimator, or ``None`` if it has none.

    Polynomial estimators expose ``lyapunov_value``; the mixtures' quadratic
    ``V(z) = z^T P z`` is in their normalised coordinates ``z = (r -
    attractor_) / scale_``.
    """
    certificate = getattr(estimator, "certificate_", None)
    if certificate is None or not certificate.verified:
        return None
    if hasattr(estimator, "lyapunov_value"):
        return estimator.lyapunov_value
    P = getattr(certificate, "lyapunov_matrix", None)
    if P is None:
        return None

    def quadratic(R):
        Z = (R - estimator.attractor_) / estimator.scale_
        return np.einsum("ni,ij,nj->n", Z, P, Z)

    return quadratic


def chart_region_angle(estimator, chart="log", *, n_directions=2000, n_radii=64):
    """The angle (rad) below which every orientation is proved to converge.

    For the Cayley chart, which maps all of R^3 onto the orientations less
    than pi from the target, pi whenever the certificate is verified. For
    the log chart, ``rho`` with ``max_{|r| = s} V < min_{|r| = pi} V`` for every ``s <=
    rho``, both sides sampled on ``n_directions`` directions and ``n_radii``
    radii: an estimate, not an exact bound (a sample can miss the extremes
    between its points). 0 without a verified Lyapunov function.

    Parameters
    ----------
    estimator : fitted estimator
        The inner, tangent-space estimator.
    chart : {"log", "cayley"}
    n_directions, n_radii : int

    Returns
    -------
    angle : float
        In ``[0, pi]``.
    """
    lyapunov = chart_lyapunov(estimator)
    if lyapunov is None:
        return 0.0
    if chart == "cayley":
        return float(np.pi)
    directions = sphere_directions(n_directions)
    boundary = float(np.min(lyapunov(np.pi * directions)))
    radii = np.linspace(0.0, np.pi, n_radii + 1)[1:]
    largest = np.array([np.max(lyapunov(s * directions)) for s in radii])
    inside = largest < boundary
    if inside.all():
        return float(np.pi)
    first_out = int(np.argmin(inside))
    return float(radii[first_out - 1]) if first_out > 0 else 0.0
