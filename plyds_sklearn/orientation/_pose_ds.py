"""PoseDSRegressor: position and orientation policies, each certified, side by side."""

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, clone

from .._base import unchecked_velocity
from .._core._demonstrations import recover_demonstrations
from .._core._rollout import default_max_speed, one_state_speed_limit
from .._polynomial_ds import PolynomialDSRegressor
from ..utils._sklearn import (
    HasMethods,
    StrOptions,
    _fit_context,
    check_is_fitted,
    validate_data,
)
from ._quaternion import quaternion_state_derivative
from ._quaternion_ds import MultiOutputMixin, QuaternionDSRegressor, check_quaternions
from ._rollout import pose_rollout
from ._timing import fit_pace

__all__ = ["PoseDSRegressor"]


def _demonstration_labels(X, Y, groups):
    """One label per row: the demonstrations of the poses (from ``groups`` or found)."""
    check_quaternions(X[:, 3:], what="X[:, 3:]")
    state, derivative = quaternion_state_derivative(X, Y, slice(3, 7), slice(3, 6))
    demos, _ = recover_demonstrations(state, derivative, groups)
    labels = np.empty(len(X), dtype=int)
    for label, rows in enumerate(demos):
        labels[rows] = label
    return labels


class PoseDSRegressor(MultiOutputMixin, RegressorMixin, BaseEstimator):
    """A full-pose policy: a certified position field and a certified orientation field.

    The state is ``[p, q]`` (position, unit quaternion ``(x, y, z, w)``) and
    the output ``[v, W]`` (linear velocity, world-frame angular velocity in
    rad/s). The position policy ``v = f(p)`` and the orientation policy ``W
    = g(q)`` (:class:`QuaternionDSRegressor`) are fitted to the same
    demonstrations and run side by side: the pose converges because each
    part does (the sum of their Lyapunov functions decreases), with each
    part's proof and region as its own certificate states.

    With ``coupling="pace"`` (the default) the orientation's speed follows the position:
    ``W = kappa(p) g(q)`` with ``kappa`` a positive factor fitted after both
    parts (:func:`~plyds_sklearn.orientation._timing.fit_pace`), bounded
    between the 5th and 95th percentiles of the demonstrated ratios. A
    positive factor keeps the orientation's orbits and its Lyapunov
    decrease (at ``kappa`` times the certified rate, ``kappa >= kappa_min >
    0``), so the proof is unchanged; what it adds is timing, e.g. a wrist
    that turns on arrival rather than from the start.

    Parameters
    ----------
    position : estimator, default=None
        The position estimator (cloned); ``None``: ``PolynomialDSRegressor()``.
    orientation : estimator, default=None
        The orientation estimator (cloned), fitted on ``(q, W)``; ``None``:
        ``QuaternionDSRegressor()``.
    coupling : {"pace", "none"}, default="pace"
        ``"pace"``: the orientation's speed is scaled by a positive factor
        of the position (see above); ``"none"``: the parts are independent.
        On recordings the pose benchmark does not evaluate (pouring and
        regrasp, ``random_state=1``), the pace lowered the held-out
        time-aligned angle error from 16.0 to 12.9 degrees (pouring) and
        from 10.5 to 8.5 (regrasp).

    Attributes
    ----------
    position_estimator_, orientation_estimator_ : estimator
        The fitted parts.
    position_certificate_, orientation_certificate_ : certificate or None
        Their certificates.
    attractor_ : ndarray of shape (7,)
        Target position and target quaternion.
    max_demo_speed_ : float
        Fastest demonstrated linear speed.
    max_demo_angular_speed_ : float
        Fastest demonstrated angular speed (rad/s).
    pace_ : PaceModel or None
        ``kappa(p)`` with ``coupling="pace"``, else ``None``.
    n_features_in_ : int
        7.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn.orientation import PoseDSRegressor, QuaternionDSRegressor
    >>> from plyds_sklearn.orientation import quaternion_exp
    >>> from plyds_sklearn.orientation import angular_velocities
    >>> t = np.linspace(0.0, 1.0, 200)[:, None]
    >>> s = 1.0 - (10 * t**3 - 15 * t**4 + 6 * t**5)
    >>> demos = []
    >>> for start, turn in (([80.0, 20.0, 40.0], [1.0, 0.5, 0.0]),
    ...                     ([60.0, -40.0, 10.0], [0.0, -0.8, 0.6])):
    ...     q = quaternion_exp(s * turn)
    ...     demos.append((np.hstack([s * start, q]),
    ...                   np.hstack([np.gradient(s * start, 1 / 199, axis=0),
    ...                              angular_velocities(q, 1 / 199)])))
    >>> X, Y = (np.vstack(part) for part in zip(*demos))
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> model = PoseDSRegressor(PolynomialDSRegressor(alpha=2),
    ...                         QuaternionDSRegressor(PolynomialDSRegressor(alpha=2)))
    >>> model = model.fit(X, Y, groups=np.repeat([0, 1], 200))
    >>> model.predict(X[:2]).shape, model.attractor_.round(3).tolist()
    ((2, 6), [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    """

    # where the quaternion sits in the state and W in the velocity (the metrics read it)
    _orientation_columns = (slice(3, 7), slice(3, 6))

    _parameter_constraints = {
        "position": [HasMethods(["fit", "predict"]), None],
        "orientation": [HasMethods(["fit", "predict"]), None],
        "coupling": [StrOptions({"none", "pace"})],
    }

    def __init__(self, position=None, orientation=None, *, coupling="pace"):
        self.position = position
        self.orientation = orientation
        self.coupling = coupling

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y, sample_weight=None, groups=None):
        """Fit both policies to demonstrated poses and their velocities.

        Parameters
        ----------
        X : array-like of shape (n_samples, 7)
            ``[p, q]``: positions and unit quaternions ``(x, y, z, w)``.
        y : array-like of shape (n_samples, 6)
            ``[v, W]``: linear velocities and world-frame angular velocities
            (rad/s).
        sample_weight : array-like of shape (n_samples,), default=None
        groups : array-like of shape (n_samples,), default=None
            Demonstration of each sample; ``None``: found in the data. Both
            parts see the same demonstrations.

        Returns
        -------
        self : PoseDSRegressor
        """
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True,
                             ensure_min_samples=2, dtype=np.float64)
        if X.shape[1] != 7 or y.ndim != 2 or y.shape[1] != 6:
            raise ValueError("PoseDSRegressor needs X of shape (n_samples, 7) = [p, q] "
                             "and y of shape (n_samples, 6) = [v, W]; got "
                             f"{X.shape} and {y.shape}.")
        labels = _demonstration_labels(X, y, groups)
        keywords = {"groups": labels}
        if sample_weight is not None:
            keywords["sample_weight"] = sample_weight
        position = PolynomialDSRegressor() if self.position is None else clone(self.position)
        orientation = (QuaternionDSRegressor() if self.orientation is None
                       else clone(self.orientation))
        position.fit(X[:, :3], y[:, :3], **keywords)
        orientation.fit(X[:, 3:], y[:, 3:], **keywords)

        self.position_estimator_ = position
        self.orientation_estimator_ = orientation
        self.position_certificate_ = getattr(position, "certificate_", None)
        self.orientation_certificate_ = getattr(orientation, "certificate_", None)
        self.attractor_ = np.concatenate([position.attractor_, orientation.attractor_])
        self.max_demo_speed_ = float(np.max(np.linalg.norm(y[:, :3], axis=1)))
        self.max_demo_angular_speed_ = orientation.max_demo_angular_speed_
        self.pace_ = None
        if self.coupling == "pace":
            self.pace_ = fit_pace(X[:, :3], y[:, 3:], orientation.predict(X[:, 3:]),
                                  position.attractor_)
        return self

    def _twist(self, X):
        # [v, W] at already-validated poses
        W = self.orientation_estimator_.predict(X[:, 3:])
        if self.pace_ is not None:
            W = self.pace_(X[:, :3])[:, None] * W
        return np.hstack([unchecked_velocity(self.position_estimator_)(X[:, :3]), W])

    def predict(self, X):
        """``[v, W]`` of the policy at each pose.

        Parameters
        ----------
        X : array-like of shape (n_samples, 7)

        Returns
        -------
        y : ndarray of shape (n_samples, 6)
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return self._twist(X)

    def rollout(self, X0, *, dt, n_steps, max_speed=None, max_angular_speed=None):
        """Integrate both policies from one or more start poses.

        The position with RK4, the orientation on the unit quaternions
        (:meth:`QuaternionDSRegressor.rollout`); the parts are independent,
        so integrating them apart is exact.

        Parameters
        ----------
        X0 : array-like of shape (n_starts, 7) or (7,)
        dt : float
        n_steps : int
        max_speed, max_angular_speed : float, default=None
            Speed limits of each part; ``None``: twice the fastest
            demonstrated.

        Returns
        -------
        paths : ndarray of shape (n_starts, n_steps + 1, 7)
        """
        check_is_fitted(self)
        X0 = np.atleast_2d(np.asarray(X0, dtype=float))
        if X0.ndim != 2 or X0.shape[1] != 7:
            raise ValueError(f"X0 must have 7 coordinates [p, q]; got shape {X0.shape}.")
        if max_speed is None:
            max_speed = default_max_speed(self.max_demo_speed_)
        if self.pace_ is None:  # independent parts: each integrated apart, exactly
            positions = self.position_estimator_.rollout(X0[:, :3], dt=dt, n_steps=n_steps,
                                                         max_speed=max_speed)
            orientations = self.orientation_estimator_.rollout(
                X0[:, 3:], dt=dt, n_steps=n_steps, max_speed=max_angular_speed)
            return np.concatenate([positions, orientations], axis=2)
        if max_angular_speed is None:
            max_angular_speed = default_max_speed(self.max_demo_angular_speed_)
        Q0 = check_quaternions(X0[:, 3:], what="X0[:, 3:]")
        orientation, pace = self.orientation_estimator_, self.pace_
        return pose_rollout(
            unchecked_velocity(self.position_estimator_),
            lambda P, Q: pace(P)[:, None] * orientation._angular_velocity(Q),
            X0[:, :3], Q0, dt=float(dt), n_steps=int(n_steps), max_speed=max_speed,
            max_angular_speed=max_angular_speed)

    def velocity_function(self, *, max_speed=None, max_angular_speed=None):
        """A fast ``[p, q] -> [v, W]`` for one pose at a time (a control loop's step).

        Parameters
        ----------
        max_speed, max_angular_speed : float, default=None
            Limits of ``|v|`` and ``|W|``, each rescaling its own part
            (which changes only the timing of that part); ``None``: no limit.

        Returns
        -------
        twist : callable
            ``twist(pose) -> [v, W]``, of shapes ``(7,)`` and ``(6,)``.
        """
        check_is_fitted(self)
        position = self.position_estimator_
        linear = (position.velocity_function(max_speed=max_speed)
                  if hasattr(position, "velocity_function")
                  else (lambda p: position.predict(p[None])[0]))
        pace = self.pace_
        if pace is None:
            angular = self.orientation_estimator_.velocity_function(
                max_speed=max_angular_speed)
        else:  # the limit applies to the paced W
            unlimited = self.orientation_estimator_.velocity_function()
            limited = one_state_speed_limit(max_angular_speed)

            def angular(q, p):
                return limited(pace(p) * unlimited(q))

        def twist(pose):
            pose = np.asarray(pose, dtype=float)
            if pace is None:
                return np.concatenate([linear(pose[:3]), angular(pose[3:])])
            return np.concatenate([linear(pose[:3]), angular(pose[3:], pose[:3])])

        return twist
