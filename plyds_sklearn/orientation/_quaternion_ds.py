"""QuaternionDSRegressor: a certified orientation policy in the tangent space at the target."""

import inspect

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, clone

from .._base import unchecked_velocity
from .._core._demonstrations import recover_demonstrations
from .._core._rollout import check_rollout_arguments, one_state_speed_limit
from .._core._targets import final_positions
from .._polynomial_ds import PolynomialDSRegressor
from ..utils._sklearn import HasMethods, StrOptions, _fit_context, check_is_fitted, validate_data
from ._charts import (
    CHARTS,
    chart_coordinates,
    chart_orientations,
    chart_velocities,
    world_velocities,
)
from ._quaternion import average_orientation, quaternion_state_derivative
from ._region import chart_region_angle
from ._rollout import rkmk4_rollout

__all__ = ["MultiOutputMixin", "QuaternionDSRegressor", "check_quaternions"]

# how far from unit norm an input quaternion may be before it is refused
# rather than normalised (float32 recordings are ~1e-7 off)
_NORM_TOLERANCE = 1e-3


def check_quaternions(Q, what="X"):
    """``Q`` as unit quaternions of shape (n, 4), normalised, or a ValueError."""
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != 4:
        raise ValueError(f"{what} must hold unit quaternions (x, y, z, w), shape "
                         f"(n_samples, 4); got shape {Q.shape}.")
    norms = np.linalg.norm(Q, axis=1)
    worst = float(np.max(np.abs(norms - 1.0))) if len(Q) else 0.0
    if not worst <= _NORM_TOLERANCE:
        raise ValueError(f"{what} must hold unit quaternions (x, y, z, w): a norm is "
                         f"{worst:.3g} away from 1 (at most {_NORM_TOLERANCE} is "
                         "normalised).")
    return Q / norms[:, None]


def _target_orientation(attractor, ends):
    """The target quaternion (scalar part >= 0) from the ``attractor`` parameter."""
    if isinstance(attractor, str):  # "auto": the mean final orientation
        return average_orientation(ends)
    if attractor is None:
        return np.array([0.0, 0.0, 0.0, 1.0])
    point = np.asarray(attractor, dtype=float)
    if point.shape != (4,) or not np.all(np.isfinite(point)):
        raise ValueError("attractor must be 'auto', None or a unit quaternion (x, y, z, "
                         f"w) of shape (4,); got {attractor!r}.")
    point = check_quaternions(point[None], what="attractor")[0]
    return point if point[3] >= 0 else -point


def _fit_keywords(estimator, sample_weight, groups):
    """The keyword arguments that ``estimator.fit`` takes of these."""
    accepted = inspect.signature(estimator.fit).parameters
    keywords = {"groups": groups}
    if sample_weight is not None:
        keywords["sample_weight"] = sample_weight
    return {key: value for key, value in keywords.items() if key in accepted}


class MultiOutputMixin:
    """The tags of an estimator whose targets have several columns (W, or [v, W])."""

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = False
        return tags


class QuaternionDSRegressor(MultiOutputMixin, RegressorMixin, BaseEstimator):
    """An orientation policy ``W = f(q)`` proved to converge to a target orientation.

    Orientations are unit quaternions ``q = (x, y, z, w)`` (scalar last, as
    scipy's :class:`~scipy.spatial.transform.Rotation`) and ``W`` is the
    angular velocity in the world frame (rad/s): ``q(t + dt) ~ exp(W dt) *
    q(t)``. The policy lives in the tangent space at the target ``q*``: with
    ``r = log(q * conj(q*))`` (the rotation vector that takes ``q*`` to
    ``q``, of angle at most pi) and the left Jacobian ``J_l`` of SO(3),
    ``W = J_l(r) rdot``, exactly. ``fit`` turns each demonstrated ``(q, W)``
    into ``(r, J_l(r)^-1 W)`` and fits the inner ``estimator`` to them with
    its attractor at ``r = 0``; ``predict`` returns ``J_l(r) g(r)`` for the
    inner field ``g``.

    **What is proved.** The inner estimator's certificate proves that every
    trajectory of ``rdot = g(r)`` in R^3 converges to 0. The tangent chart
    is a diffeomorphism from the open ball ``|r| < pi`` onto the
    orientations less than pi from the target, so every orientation path
    that stays in that ball converges to ``q*``. A path that starts in the
    sublevel set ``{V < min_{|r| = pi} V}`` of the inner Lyapunov function
    stays in it (``V`` decreases and is at least that minimum on the ball's
    boundary), so every start less than ``convergence_angle_`` from the
    target converges. ``convergence_angle_`` is estimated on a dense sample
    of spheres (not an exact bound). No continuous field on SO(3) is
    globally asymptotically stable (the group is not contractible): the
    rotations by exactly pi form a set that such a field cannot all bring
    home, and the policy's field is discontinuous there (``log`` jumps from
    ``r`` to ``-r``).

    ``q`` and ``-q`` are the same orientation: inputs are read modulo the
    sign (``log`` is taken in the target's hemisphere), so sign flips in a
    recording do no harm.

    Parameters
    ----------
    estimator : estimator, default=None
        The certified estimator fitted in the tangent space (any of the
        package's: :class:`~plyds_sklearn.PolynomialDSRegressor`,
        :class:`~plyds_sklearn.PolynomialDSRegressorCV`,
        :class:`~plyds_sklearn.LPVDSRegressor`,
        :class:`~plyds_sklearn.SEDSRegressor`, ...). It is cloned, and its
        ``attractor`` parameter is set to the origin of the chart. ``None``:
        ``PolynomialDSRegressor()``.
    attractor : "auto", None or array-like of shape (4,), default="auto"
        The target orientation. ``"auto"``: the mean of the demonstrations'
        final orientations (:func:`average_orientation`); ``None``: the
        identity; a quaternion is used as given (normalised).

    Attributes
    ----------
    estimator_ : estimator
        The fitted inner estimator, in rotation-vector coordinates (rad and
        rad/s).
    attractor_ : ndarray of shape (4,)
        The target orientation, scalar part >= 0.
    certificate_ : Certificate or QuadraticCertificate or None
        The inner estimator's certificate (``None`` if it has none).
    convergence_angle_ : float
        Angle (rad) below which every start is proved to converge (see
        above), estimated on spheres of 2000 directions; 0 when the inner
        estimator has no verified certificate or Lyapunov function.
    max_demo_angular_speed_ : float
        Fastest demonstrated angular speed (rad/s); rollouts limit the
        angular speed to twice it by default.
    n_features_in_ : int
        4.

    See Also
    --------
    PoseDSRegressor : position and orientation together.
    angular_velocities : ``W`` from a sampled orientation path.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn.orientation import QuaternionDSRegressor, quaternion_exp
    >>> from plyds_sklearn.orientation import angular_velocities
    >>> t = np.linspace(0.0, 1.0, 200)[:, None]
    >>> progress = 1.0 - (10 * t**3 - 15 * t**4 + 6 * t**5)
    >>> Q = np.vstack([quaternion_exp(progress * r) for r in ([1.0, 0.5, 0.0], [0.0, -0.8, 0.6])])
    >>> W = np.vstack([angular_velocities(q, 1.0 / 199) for q in np.split(Q, 2)])
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> model = QuaternionDSRegressor(PolynomialDSRegressor(alpha=2))
    >>> model = model.fit(Q, W, groups=np.repeat([0, 1], 200))
    >>> model.certificate_.verified, model.attractor_.round(3).tolist()
    (True, [0.0, 0.0, 0.0, 1.0])
    """

    # where the quaternion sits in the state and W in the velocity (the metrics read it)
    _orientation_columns = (slice(0, 4), slice(0, 3))

    _parameter_constraints = {
        "estimator": [HasMethods(["fit", "predict"]), None],
        "attractor": [StrOptions({"auto"}), "array-like", None],
        "chart": [StrOptions(set(CHARTS))],
    }

    def __init__(self, estimator=None, attractor="auto", *, chart="cayley"):
        self.estimator = estimator
        self.attractor = attractor
        self.chart = chart

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y, sample_weight=None, groups=None):
        """Fit the orientation policy to demonstrated orientations and angular velocities.

        Parameters
        ----------
        X : array-like of shape (n_samples, 4)
            Unit quaternions ``(x, y, z, w)``, in any row order and either sign.
        y : array-like of shape (n_samples, 3)
            World-frame angular velocities (rad/s).
        sample_weight : array-like of shape (n_samples,), default=None
            Passed on to the inner estimator.
        groups : array-like of shape (n_samples,), default=None
            Demonstration of each sample; ``None``: found in the data, as the
            package's other estimators do.

        Returns
        -------
        self : QuaternionDSRegressor
        """
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True,
                             ensure_min_samples=2, dtype=np.float64)
        Q = check_quaternions(X)
        if y.ndim != 2 or y.shape[1] != 3:
            raise ValueError("y must hold angular velocities (rad/s, world frame) of "
                             f"shape (n_samples, 3); got shape {y.shape}.")
        # one hemisphere for all rows, so that the demonstrations are
        # continuous paths in R^4 (the rows' own order does not matter)
        Q, Qdot = quaternion_state_derivative(Q, y, slice(0, 4), slice(0, 3))
        demos, _ = recover_demonstrations(Q, Qdot, groups)
        target = _target_orientation(self.attractor, final_positions(Q, Qdot, demos))

        P, R = chart_coordinates(Q, target, self.chart)
        labels = np.empty(len(Q), dtype=int)
        for label, rows in enumerate(demos):
            labels[rows] = label
        inner = PolynomialDSRegressor() if self.estimator is None else clone(self.estimator)
        if "attractor" in inner.get_params():
            inner.set_params(attractor=np.zeros(3))
        inner.fit(P, chart_velocities(R, y, self.chart),
                  **_fit_keywords(inner, sample_weight, labels))

        self.estimator_ = inner
        self.attractor_ = target
        self.certificate_ = getattr(inner, "certificate_", None)
        self.max_demo_angular_speed_ = float(np.max(np.linalg.norm(y, axis=1)))
        self.convergence_angle_ = chart_region_angle(inner, self.chart)
        return self

    def _check_orientations(self, X):
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return check_quaternions(X)

    def _angular_velocity(self, Q):
        # W at already-checked unit quaternions
        P, R = chart_coordinates(Q, self.attractor_, self.chart)
        return world_velocities(R, unchecked_velocity(self.estimator_)(P), self.chart)

    def predict(self, X):
        """World-frame angular velocity of the policy at each orientation.

        Parameters
        ----------
        X : array-like of shape (n_samples, 4)
            Unit quaternions ``(x, y, z, w)`` (either sign).

        Returns
        -------
        W : ndarray of shape (n_samples, 3)
            rad/s.
        """
        return self._angular_velocity(self._check_orientations(X))

    def chart_coordinates(self, X):
        """The chart's coordinates of orientations: where the inner estimator works.

        Parameters
        ----------
        X : array-like of shape (n_samples, 4)

        Returns
        -------
        p : ndarray of shape (n_samples, 3)
            ``log(q * conj(attractor_))`` (rad) for ``chart="log"``, that
            stretched to ``2 tan(angle / 2)`` for ``"cayley"``.
        """
        return chart_coordinates(self._check_orientations(X), self.attractor_, self.chart)[0]

    def lyapunov_value(self, X):
        """The inner Lyapunov function at the orientations' rotation vectors.

        Parameters
        ----------
        X : array-like of shape (n_samples, 4)

        Returns
        -------
        V : ndarray of shape (n_samples,)

        Raises
        ------
        AttributeError
            If the inner estimator has no ``lyapunov_value``.
        """
        return self.estimator_.lyapunov_value(self.chart_coordinates(X))

    def rollout(self, X0, *, dt, n_steps, max_speed=None):
        """Integrate the policy on the unit quaternions from one or more starts.

        A fourth-order Runge-Kutta-Munthe-Kaas method
        (:func:`~plyds_sklearn.orientation._rollout.rkmk4_rollout`): each
        step rotates the previous orientation, so the paths stay on the unit
        sphere of R^4 to rounding without renormalisation.

        Parameters
        ----------
        X0 : array-like of shape (n_starts, 4) or (4,)
            Start orientations.
        dt : float
            Time step (s).
        n_steps : int
        max_speed : float, default=None
            Angular speed limit (rad/s); ``None``: twice the fastest
            demonstrated angular speed; ``np.inf``: none. It rescales time
            only.

        Returns
        -------
        paths : ndarray of shape (n_starts, n_steps + 1, 4)
        """
        check_is_fitted(self)
        Q0, dt, n_steps, max_speed = check_rollout_arguments(
            X0, dt, n_steps, max_speed, n_dims=4, owner=type(self).__name__,
            demo_speed=self.max_demo_angular_speed_)
        return rkmk4_rollout(self._angular_velocity, check_quaternions(Q0, what="X0"),
                             dt=dt, n_steps=n_steps, max_speed=float(max_speed))

    def velocity_function(self, *, max_speed=None):
        """A fast ``q -> W`` for one orientation at a time (a control loop's step).

        Parameters
        ----------
        max_speed : float, default=None
            Angular speed limit (rad/s); ``None``: no limit.

        Returns
        -------
        angular_velocity : callable
            ``angular_velocity(q) -> W``, of shapes ``(4,)`` and ``(3,)``.
        """
        check_is_fitted(self)
        inner = self.estimator_
        tangent = (inner.velocity_function() if hasattr(inner, "velocity_function")
                   else (lambda r: inner.predict(r[None])[0]))
        limited = one_state_speed_limit(max_speed)
        target, chart = self.attractor_, self.chart

        def angular_velocity(q):
            p, r = chart_coordinates(np.asarray(q, dtype=float), target, chart)
            return limited(world_velocities(r, tangent(p), chart))

        return angular_velocity

    def orientations(self, p):
        """Orientations of chart coordinates (the inverse of :meth:`chart_coordinates`).

        Parameters
        ----------
        p : array-like of shape (n, 3)

        Returns
        -------
        Q : ndarray of shape (n, 4)
        """
        check_is_fitted(self)
        return chart_orientations(np.asarray(p, dtype=float), self.attractor_, self.chart)
