"""SafetyFilter: a fitted policy's velocity, minimally changed to avoid obstacles."""

import copy
import numbers

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.exceptions import NotFittedError
from sklearn.utils import check_array

from .._base import unchecked_velocity
from .._core._rollout import check_rollout_arguments, one_state_speed_limit, speed_limited
from ..utils._sklearn import HasMethods, Interval, StrOptions, _fit_context, check_is_fitted
from ._obstacles import Obstacle
from ._qp import BarrierQP, escape_velocity, filter_velocities

__all__ = ["SafetyFilter"]


class SafetyFilter(RegressorMixin, BaseEstimator):
    """Obstacle avoidance for any fitted policy, by control barrier functions.

    At each position ``x`` the filter returns the velocity closest to the
    policy's ``u_ref = f(x)`` that satisfies, for every obstacle ``j`` with
    barrier ``h_j`` (:mod:`plyds_sklearn.safety` obstacles: ``h_j >= 0``
    outside),::

        grad h_j(x) . u >= -gamma * h_j(x),

    a small quadratic program: the projection onto one half-space in closed
    form when one constraint binds, OSQP (set up once, warm-started) when
    several do. Far from the obstacles (every constraint slack, outside the
    escape region) the filter returns the policy's velocity exactly.

    Safety: the barriers are convex, so an explicit Euler step of length
    ``dt`` with ``gamma * dt <= 1`` never enters an obstacle
    (``h(x + dt u) >= (1 - gamma dt) h(x)``); :meth:`rollout` integrates that
    way. Convergence: far from the obstacles the motion is the policy's, so
    a certified policy still converges; near one, a policy that pushes
    straight into it would stall on its surface (the barrier and the policy
    cancel), so an *escape* term slides the reference along the surface
    before the QP (``escape``, ``escape_distance``; it changes only the
    reference, never the constraints). The benchmark
    ``python -m benchmarks.safety`` reports how often rollouts reach the
    target; no convergence proof is claimed with obstacles.

    Parameters
    ----------
    policy : estimator
        A velocity field with ``predict``: any estimator of this package or a
        pipeline ending in one. Used as it is if already fitted; :meth:`fit`
        fits a clone of it. For a policy without ``attractor_`` (a pipeline)
        the target is not checked against the obstacles and ``gamma`` must
        be a number.
    obstacles : sequence of Obstacle, default=()
        :class:`Sphere`, :class:`Ellipsoid`, :class:`Box`, in the policy's
        coordinates.
    gamma : float or "auto", default="auto"
        Rate of the barrier condition, in ``1 / time`` of the policy's
        velocities: the approach speed toward an obstacle is limited to
        ``gamma * h``. ``"auto"`` is the policy's fastest demonstrated speed
        divided by the smallest obstacle's size, so that a motion at full
        speed starts to yield about one obstacle size from the surface.
    margin : float, default=0.0
        Distance added to every obstacle's half-widths (policy units): room
        for tracking error of the robot that executes the velocity.
    escape : float, default=1.0
        Gain of the tangential escape term (``0`` turns it off).
    escape_distance : float, default=1.0
        Reach of the escape term from an obstacle's surface, in units of its
        size.

    Attributes
    ----------
    policy_ : estimator
        The fitted policy (set by :meth:`fit`; before it, the ``policy``
        given, if fitted, is used).
    n_features_in_ : int
        Dimension of the positions.

    See Also
    --------
    Sphere, Ellipsoid, Box : the obstacles.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> from plyds_sklearn.safety import SafetyFilter, Sphere
    >>> sine = load_lasa("Sine")
    >>> policy = PolynomialDSRegressor().fit(sine.data, sine.target)
    >>> disc = Sphere(sine.demos[0].pos[400], 4.0)
    >>> safe = SafetyFilter(policy, [disc])
    >>> paths = safe.rollout(sine.demos[0].pos[0], dt=sine.dt, n_steps=2000)
    >>> bool(np.all(disc.barrier(paths[0]) >= 0))
    True
    """

    _parameter_constraints = {
        "policy": [HasMethods(["predict"])],
        "obstacles": ["array-like", list, tuple],
        "gamma": [Interval(numbers.Real, 0, None, closed="neither"), StrOptions({"auto"})],
        "margin": [Interval(numbers.Real, 0, None, closed="left")],
        "escape": [Interval(numbers.Real, 0, None, closed="left")],
        "escape_distance": [Interval(numbers.Real, 0, None, closed="neither")],
    }

    def __init__(self, policy, obstacles=(), *, gamma="auto", margin=0.0, escape=1.0,
                 escape_distance=1.0):
        self.policy = policy
        self.obstacles = obstacles
        self.gamma = gamma
        self.margin = margin
        self.escape = escape
        self.escape_distance = escape_distance

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y, sample_weight=None, **fit_params):
        """Fit a clone of ``policy`` on ``(X, y)`` and check the obstacles against it.

        Parameters
        ----------
        X, y : array-like of shape (n_samples, n_dims)
            Demonstrated positions and velocities.
        sample_weight : array-like of shape (n_samples,), default=None
            Passed to the policy's ``fit`` when given.
        **fit_params : dict
            Passed to the policy's ``fit``.

        Returns
        -------
        self : SafetyFilter
        """
        if sample_weight is not None:
            fit_params["sample_weight"] = sample_weight
        self.policy_ = clone(self.policy).fit(X, y, **fit_params)
        self._setup()
        return self

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        # a velocity per position, as the policies (DynamicalSystemMixin)
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = False
        return tags

    def __sklearn_is_fitted__(self):
        if hasattr(self, "policy_"):
            return True
        try:
            check_is_fitted(self.policy)
        except (NotFittedError, TypeError):
            return False
        return True

    @property
    def n_features_in_(self):
        return self._fitted_policy().n_features_in_

    @property
    def max_demo_speed_(self):
        # the policy's (AttributeError if it has none), so that rollouts and
        # run_policy cap the speed as they would for the policy itself
        return self._fitted_policy().max_demo_speed_

    def _fitted_policy(self):
        if hasattr(self, "policy_"):
            return self.policy_
        check_is_fitted(self.policy)
        return self.policy

    def _setup(self):
        """Validated ``(policy, obstacles, gamma, sizes)``; raise on bad obstacles."""
        self._validate_params()
        policy = self._fitted_policy()
        obstacles = tuple(self.obstacles)
        n_dims = policy.n_features_in_
        for j, obstacle in enumerate(obstacles):
            if not isinstance(obstacle, Obstacle):
                raise TypeError(
                    f"obstacles must be Sphere, Ellipsoid or Box objects; obstacles[{j}] "
                    f"is a {type(obstacle).__name__}."
                )
            if obstacle.n_dims != n_dims:
                raise ValueError(
                    f"obstacles[{j}] is {obstacle.n_dims}-D but the policy's positions "
                    f"are {n_dims}-D."
                )
        # the policy's own attributes only: a pipeline's last step may work in
        # other coordinates than the pipeline's input, where the obstacles are
        target = getattr(policy, "attractor_", None)
        if target is not None:
            for j, obstacle in enumerate(obstacles):
                if obstacle.contains(target[None], self.margin)[0]:
                    raise ValueError(
                        f"the policy's target {np.asarray(target).tolist()} lies inside "
                        f"obstacles[{j}] = {obstacle!r} (margin {self.margin:g}): no safe "
                        "motion can reach it; move the obstacle or the target."
                    )
        sizes = np.array([o.size + self.margin for o in obstacles])
        if self.gamma == "auto":
            speed = getattr(policy, "max_demo_speed_", None)
            if speed is None:
                raise ValueError(
                    "gamma='auto' needs the policy's max_demo_speed_ (estimators of this "
                    f"package have it; {type(policy).__name__} has not): give gamma as a "
                    "number (1 / time)."
                )
            gamma = speed / sizes.min() if len(sizes) else 1.0
        else:
            gamma = float(self.gamma)
        return policy, obstacles, float(gamma), sizes

    def _barriers(self, X, obstacles):
        H = np.empty((X.shape[0], len(obstacles)))
        G = np.empty((X.shape[0], len(obstacles), X.shape[1]))
        for j, obstacle in enumerate(obstacles):
            H[:, j], G[:, j] = obstacle.barrier_and_gradient(X, self.margin)
        return H, G

    @staticmethod
    def _workspace(setup):
        # one OSQP problem for a loop of calls, when several constraints can bind
        policy, obstacles = setup[:2]
        return BarrierQP(policy.n_features_in_, len(obstacles)) if len(obstacles) > 1 else None

    def _filtered(self, X, U_ref, setup, qp=None):
        _, obstacles, gamma, sizes = setup
        if not obstacles:
            return U_ref
        H, G = self._barriers(X, obstacles)
        reference = U_ref + escape_velocity(U_ref, H, G, sizes, gain=self.escape,
                                            distance=self.escape_distance)
        return filter_velocities(reference, H, G, gamma, qp)[0]

    def predict(self, X):
        """The filtered velocity at each position.

        Inside an obstacle (``h < 0``) the constraint asks for ``grad h . u >=
        gamma |h|``: the velocity leads out.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)

        Returns
        -------
        y : ndarray of shape (n_samples, n_dims)
        """
        setup = self._setup()
        U_ref = setup[0].predict(X)
        X = check_array(X, dtype=np.float64)
        return self._filtered(X, np.asarray(U_ref, dtype=float), setup)

    def with_attractor(self, attractor):
        """The filter around its policy translated to ``attractor``.

        The policy is moved by its own ``with_attractor`` (the same
        coefficients, Lyapunov function and proof, translated); the obstacles
        stay where they are in the workspace, so the filtered field is not a
        translation of this one.

        Parameters
        ----------
        attractor : array-like of shape (n_dims,)
            The new target, in the policy's units.

        Returns
        -------
        moved : SafetyFilter
            A copy of this filter whose fitted policy converges to
            ``attractor`` (its ``policy`` parameter too, so that a refit
            aims there); this filter is unchanged.

        Raises
        ------
        TypeError
            If the policy has no ``with_attractor`` (a pipeline).
        ValueError
            If the new target lies inside an obstacle (with ``margin``).

        Examples
        --------
        >>> from plyds_sklearn import PolynomialDSRegressor
        >>> from plyds_sklearn.datasets import load_lasa
        >>> from plyds_sklearn.safety import SafetyFilter, Sphere
        >>> sine = load_lasa("Sine")
        >>> policy = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target)
        >>> safe = SafetyFilter(policy, [Sphere(sine.demos[0].pos[400], 4.0)])
        >>> safe.with_attractor([5.0, 5.0]).predict([[5.0, 5.0]]).round(12).tolist()
        [[0.0, 0.0]]
        """
        policy = self._fitted_policy()
        if not hasattr(policy, "with_attractor"):
            raise TypeError(
                f"the policy ({type(policy).__name__}) has no with_attractor: only the "
                "package's estimators can be moved (a pipeline's steps may change the "
                "coordinates the target is in)."
            )
        moved = copy.copy(self)
        # the parameter too, so that a refit aims there (the moved policy's
        # attractor parameter is the new target)
        moved.policy = policy.with_attractor(attractor)
        if hasattr(self, "policy_"):
            moved.policy_ = moved.policy
        moved._setup()  # the new target must lie outside the obstacles
        return moved

    def velocity_function(self, *, max_speed=None, target=None):
        """A fast ``x -> u`` for one state at a time (a control loop's step).

        The checks run once here; the returned function skips them, and
        reuses one OSQP workspace. It takes and returns arrays of shape
        ``(n_dims,)``.

        Parameters
        ----------
        max_speed : float, default=None
            Speed limit on the filtered velocity, ``u * min(1, max_speed /
            |u|)``; ``None``: no limit. Scaling ``u`` down keeps every
            barrier's constraint ``grad h . u >= -gamma h`` (``h > 0``
            outside the obstacles), as it keeps the policy's Lyapunov
            decrease.
        target : callable, default=None
            A target that moves at run time, ``target() -> (n_dims,)``: the
            policy's reference velocity is its field translated there (the
            policy's ``velocity_function(target=target)``), then filtered
            against the obstacles, which do not move. A target inside an
            obstacle cannot be reached; nothing checks it at run time.
            ``None``: the policy's ``attractor_``.

        Returns
        -------
        step : callable

        Raises
        ------
        TypeError
            If ``target`` is given and the policy has no
            ``velocity_function(target=...)`` (a pipeline).
        """
        limited = one_state_speed_limit(max_speed)
        setup = self._setup()
        if target is None:
            fast = unchecked_velocity(setup[0])
        elif not hasattr(setup[0], "velocity_function"):
            raise TypeError(
                f"a moving target needs the policy's velocity_function(target=...); "
                f"{type(setup[0]).__name__} has none."
            )
        else:
            moving = setup[0].velocity_function(target=target)

            def fast(x):
                return moving(x[0])[None]
        qp = self._workspace(setup)

        def step(x):
            x = np.asarray(x, dtype=float).reshape(1, -1)
            return limited(self._filtered(x, np.asarray(fast(x), dtype=float), setup, qp)[0])

        return step

    def rollout(self, X0, *, dt, n_steps, max_speed=None):
        """Integrate the filtered field from start positions (explicit Euler).

        Euler, not the Runge-Kutta of the policies' own ``rollout``: with
        convex barriers and ``gamma * dt <= 1`` each Euler step provably stays
        outside every obstacle (the speed limit only scales ``u`` down, which
        keeps the constraint). The policy's velocities must be in the units
        of its input positions per unit of time (as the package's estimators'
        are).

        Parameters
        ----------
        X0 : array-like of shape (n_starts, n_dims) or (n_dims,)
            Start positions, outside every obstacle.
        dt : float
            Time step; ``gamma * dt`` must be at most 1.
        n_steps : int
        max_speed : float, default=None
            Speed limit; ``None`` means twice the policy's fastest
            demonstrated speed (no limit if it has none).

        Returns
        -------
        paths : ndarray of shape (n_starts, n_steps + 1, n_dims)

        Raises
        ------
        ValueError
            If a start lies inside an obstacle, or ``gamma * dt > 1``.
        """
        setup = self._setup()
        policy, obstacles, gamma, _ = setup
        X, dt, n_steps, max_speed = check_rollout_arguments(
            X0, dt, n_steps, max_speed, n_dims=policy.n_features_in_,
            owner=type(policy).__name__, demo_speed=getattr(policy, "max_demo_speed_", None),
        )
        if obstacles:
            if gamma * dt > 1:
                raise ValueError(
                    f"gamma * dt = {gamma * dt:.3g} > 1: an Euler step may enter an "
                    f"obstacle; use dt <= {1 / gamma:.3g} or a smaller gamma."
                )
            H, _ = self._barriers(X, obstacles)
            inside = np.flatnonzero(np.any(H < 0, axis=1))
            if inside.size:
                raise ValueError(
                    f"start {inside[0]} ({X[inside[0]].tolist()}) lies inside an obstacle "
                    f"(margin {self.margin:g})."
                )
        fast, qp = unchecked_velocity(policy), self._workspace(setup)
        paths = np.empty((X.shape[0], n_steps + 1, X.shape[1]))
        paths[:, 0] = X
        for k in range(1, n_steps + 1):
            U = self._filtered(X, np.asarray(fast(X), dtype=float), setup, qp)
            X = X + dt * speed_limited(U, max_speed)
            paths[:, k] = X
        return paths
