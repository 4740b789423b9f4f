"""Obstacles as smooth convex barrier functions ``h(x)``: safe where ``h >= 0``.

Every barrier here is a norm of an affine map of ``x`` minus a constant,
scaled so that ``h`` is roughly the distance to the obstacle's surface near
it: ``h`` is convex, so an explicit Euler step ``x + dt u`` whose velocity
satisfies ``grad h(x) . u >= -gamma h(x)`` keeps ``h(x + dt u) >=
(1 - gamma dt) h(x) >= 0`` whenever ``gamma dt <= 1`` (a convex function lies
above its tangent). That is the discrete-time safety guarantee of
:class:`~plyds_sklearn.safety.SafetyFilter`.
"""

import numbers

import numpy as np

__all__ = ["Box", "Ellipsoid", "Obstacle", "Sphere"]


def _point(value, name):
    point = np.asarray(value, dtype=float)
    if point.ndim != 1 or point.size == 0 or not np.all(np.isfinite(point)):
        raise ValueError(f"{name} must be a finite 1-D point; got {value!r}.")
    return point


def _positive(value, name):
    if (not isinstance(value, numbers.Real) or isinstance(value, bool)
            or not np.isfinite(value) or value <= 0):
        raise ValueError(f"{name} must be a positive finite number; got {value!r}.")
    return float(value)


class Obstacle:
    """A convex obstacle given by a barrier ``h``: inside where ``h(x) < 0``.

    Subclasses set ``center`` (shape ``(n_dims,)``), ``size`` (its smallest
    half-width, the length scale of ``h``) and implement
    ``_barrier_and_gradient(X, margin)``.
    """

    @property
    def n_dims(self):
        """Dimension of the space the obstacle lives in."""
        return self.center.size

    def barrier(self, X, margin=0.0):
        """``h`` at each row of ``X``: positive outside the obstacle grown by
        ``margin``, zero on its surface, negative inside.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
        margin : float, default=0.0
            Distance added to every half-width.

        Returns
        -------
        h : ndarray of shape (n_samples,)
        """
        return self.barrier_and_gradient(X, margin)[0]

    def barrier_and_gradient(self, X, margin=0.0):
        """``h`` and its gradient at each row of ``X`` (see :meth:`barrier`).

        Returns
        -------
        h : ndarray of shape (n_samples,)
        gradient : ndarray of shape (n_samples, n_dims)
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != self.n_dims:
            raise ValueError(
                f"{type(self).__name__} lives in {self.n_dims}-D; got points with "
                f"{X.shape[1]} coordinates."
            )
        return self._barrier_and_gradient(X, float(margin))

    def contains(self, X, margin=0.0):
        """Whether each row of ``X`` lies inside the obstacle grown by ``margin``."""
        return self.barrier(X, margin) < 0


class Sphere(Obstacle):
    """A ball (a disc in 2-D): ``h(x) = |x - center| - radius``.

    Parameters
    ----------
    center : array-like of shape (n_dims,)
    radius : float

    Examples
    --------
    >>> from plyds_sklearn.safety import Sphere
    >>> Sphere([0.0, 0.0], 1.0).barrier([[3.0, 4.0], [0.5, 0.0]]).tolist()
    [4.0, -0.5]
    """

    def __init__(self, center, radius):
        self.center = _point(center, "center")
        self.radius = _positive(radius, "radius")
        self.size = self.radius

    def __repr__(self):
        return f"Sphere(center={self.center.tolist()}, radius={self.radius:g})"

    def _barrier_and_gradient(self, X, margin):
        offset = X - self.center
        distance = np.linalg.norm(offset, axis=1)
        # at the centre any unit vector is a (sub)gradient
        safe = np.where(distance > 0, distance, 1.0)
        gradient = np.where(distance[:, None] > 0, offset / safe[:, None], 0.0)
        gradient[distance == 0, 0] = 1.0
        return distance - (self.radius + margin), gradient


class Ellipsoid(Obstacle):
    """An ellipsoid ``{x : (x - c)^T A^-2 (x - c) <= 1}``, ``A`` symmetric positive definite.

    ``h(x) = a_min * (|A^-1 (x - c)| - 1)``, with ``a_min`` the smallest
    semi-axis, so that ``h`` is the distance to the surface along the
    shortest axis (and at most the true distance elsewhere).

    Parameters
    ----------
    center : array-like of shape (n_dims,)
    axes : array-like of shape (n_dims,) or (n_dims, n_dims)
        Semi-axis lengths along the coordinate axes, or the matrix ``A``
        itself (its eigenvectors are the axes' directions, its eigenvalues
        their lengths).

    Examples
    --------
    >>> from plyds_sklearn.safety import Ellipsoid
    >>> Ellipsoid([0.0, 0.0], [2.0, 1.0]).contains([[1.5, 0.0], [0.0, 1.5]]).tolist()
    [True, False]
    """

    def __init__(self, center, axes):
        self.center = _point(center, "center")
        n_dims = self.center.size
        A = np.asarray(axes, dtype=float)
        if A.shape == (n_dims,):
            A = np.diag(A)
        if A.shape != (n_dims, n_dims) or not np.all(np.isfinite(A)) or not np.allclose(A, A.T):
            raise ValueError(
                f"axes must be {n_dims} semi-axis lengths or a symmetric {n_dims}x{n_dims} "
                f"matrix; got shape {A.shape}."
            )
        lengths, directions = np.linalg.eigh(A)
        if not np.all(lengths > 0):
            raise ValueError(f"axes must be positive definite; eigenvalues {lengths.tolist()}.")
        self.axes = A
        self._lengths, self._directions = lengths, directions
        self.size = float(lengths.min())

    def __repr__(self):
        return f"Ellipsoid(center={self.center.tolist()}, axes={self.axes.tolist()})"

    def _barrier_and_gradient(self, X, margin):
        # coordinates along the (grown) axes, divided by their lengths
        lengths = self._lengths + margin
        u = ((X - self.center) @ self._directions) / lengths
        norm = np.linalg.norm(u, axis=1)
        safe = np.where(norm > 0, norm, 1.0)
        scale = lengths.min()
        gradient = scale * ((u / safe[:, None]) / lengths) @ self._directions.T
        gradient[norm == 0] = self._directions[:, 0]
        return scale * (norm - 1.0), gradient


class Box(Obstacle):
    """An axis-aligned box ``lower <= x <= upper``, with a smooth barrier.

    A box's own distance function has kinks; the barrier is the ``p``-norm
    superellipsoid ``h(x) = s_min * (|(x - c) / s|_p - 1)`` with half-widths
    ``s`` grown by ``n_dims^(1/p)`` so that it *contains* the box (the
    corners touch it); with ``p=16`` the faces bulge out by at most
    ``n_dims^(1/16) - 1`` of their half-width (4.4% in 2-D, 7.1% in 3-D).

    Parameters
    ----------
    lower, upper : array-like of shape (n_dims,)
        Opposite corners, ``lower < upper``.
    p : float, default=16
        Exponent of the norm (``>= 2``): larger is tighter and less smooth.

    Examples
    --------
    >>> from plyds_sklearn.safety import Box
    >>> Box([0.0, 0.0], [2.0, 1.0]).contains([[1.9, 0.9], [2.2, 0.5]]).tolist()
    [True, False]
    """

    def __init__(self, lower, upper, p=16):
        self.lower = _point(lower, "lower")
        self.upper = _point(upper, "upper")
        if self.lower.shape != self.upper.shape or not np.all(self.upper > self.lower):
            raise ValueError(
                f"lower and upper must be points of one dimension with lower < upper; "
                f"got {lower!r} and {upper!r}."
            )
        if not (isinstance(p, numbers.Real) and p >= 2):
            raise ValueError(f"p must be a number >= 2; got {p!r}.")
        self.p = float(p)
        self.center = 0.5 * (self.lower + self.upper)
        self._half = 0.5 * (self.upper - self.lower) * self.center.size ** (1.0 / self.p)
        self.size = float(self._half.min())

    def __repr__(self):
        return f"Box(lower={self.lower.tolist()}, upper={self.upper.tolist()})"

    def _barrier_and_gradient(self, X, margin):
        half = self._half + margin
        u = (X - self.center) / half
        # scale by the largest |u_i| first: |u|_p without overflow for large p
        peak = np.max(np.abs(u), axis=1)
        safe_peak = np.where(peak > 0, peak, 1.0)
        ratio = np.abs(u) / safe_peak[:, None]
        norm = safe_peak * np.sum(ratio ** self.p, axis=1) ** (1.0 / self.p)
        safe = np.where(norm > 0, norm, 1.0)
        scale = half.min()
        # d|u|_p / du_i = sign(u_i) (|u_i| / |u|_p)^(p - 1)
        gradient = scale * np.sign(u) * (np.abs(u) / safe[:, None]) ** (self.p - 1) / half
        gradient[norm == 0] = np.eye(self.n_dims)[0]
        return scale * (np.where(peak > 0, norm, 0.0) - 1.0), gradient
