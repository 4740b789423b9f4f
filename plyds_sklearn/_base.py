"""What every dynamical-system estimator of the package shares.

:class:`DynamicalSystemMixin` validates demonstrations, fixes the attractor
and the isotropic scale of the normalised coordinates
``z = (x - attractor_) / scale_``, predicts velocities in the user's units
from a ``_normalised_velocity(Z)`` hook, and integrates rollouts. An
estimator then writes only its own mathematics.
"""

import copy
import warnings

import numpy as np

from ._core._demonstrations import recover_demonstrations
from ._core._rollout import check_rollout_arguments, one_state_speed_limit, rk4_rollout
from ._core._targets import demonstration_warnings, final_positions, resolve_attractor
from ._version import __version__
from .exceptions import DemonstrationWarning
from .utils._sklearn import check_is_fitted, validate_data
from .utils._warnings import warn_user

__all__ = ["DynamicalSystemMixin", "check_velocity_shape", "unchecked_velocity"]


def unchecked_velocity(estimator):
    """``x -> f(x)`` of a fitted estimator, for arrays already checked.

    The package's estimators skip scikit-learn's input validation (half the
    cost of a one-state control step); anything else goes through ``predict``.
    """
    if isinstance(estimator, DynamicalSystemMixin):
        return estimator._velocity
    return estimator.predict


def check_velocity_shape(X, y):
    """``y`` as an array of ``X``'s shape (a vector for 1-D ``X``), or a ValueError."""
    if y.ndim == 1 and X.shape[1] == 1:
        y = y.reshape(-1, 1)
    if y.shape != X.shape:
        raise ValueError(
            "y must have the same shape as X (one velocity per position); got "
            f"X {X.shape} and y {y.shape}."
        )
    return y


class DynamicalSystemMixin:
    """Mixin for estimators of a velocity field ``xdot = f(x)`` with an attractor.

    Subclasses implement ``_normalised_velocity(Z)`` (velocities in
    normalised units for normalised positions) and call
    ``_validate_demonstrations`` at the start of ``fit``.

    Fitted attributes set by ``_validate_demonstrations``: ``attractor_``,
    ``scale_``, ``max_demo_speed_``, ``n_features_in_`` and, for DataFrames,
    ``feature_names_in_``.
    """

    def __getstate__(self):
        state = super().__getstate__()
        state = dict(state) if isinstance(state, dict) else state
        if isinstance(state, dict) and hasattr(self, "n_features_in_"):
            state["_plyds_version"] = __version__
        return state

    def __setstate__(self, state):
        if isinstance(state, dict):
            pickled = state.pop("_plyds_version", __version__)
            if pickled != __version__:
                warnings.warn(
                    f"this {type(self).__name__} was pickled by plyds-sklearn {pickled} "
                    f"and is loaded by {__version__}; its predictions use this "
                    "version's code: re-check its certificate with "
                    "plyds_sklearn.verify_certificate(model), or refit it.",
                    UserWarning, stacklevel=2,
                )
        super().__setstate__(state)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = False
        return tags

    def _validate_demonstrations(self, X, y, sample_weight=None, groups=None, *,
                                 validated=False):
        """Validate (X, y), set the normalisation; return ``(Z, Zdot, weights, demos)``.

        ``demos`` are the demonstrations' rows in time order
        (:func:`~plyds_sklearn._core._demonstrations.recover_demonstrations`:
        from ``groups``, else found in the data, in any row order).
        ``validated=True``: ``X`` and ``y`` are arrays that
        :meth:`_validate_xy` returned (a search's folds), not checked again.
        """
        if validated:
            self.n_features_in_ = X.shape[1]
        else:
            X, y = self._validate_xy(X, y)
        speeds = np.linalg.norm(y, axis=1)
        if not np.any(speeds > 0):
            raise ValueError(
                "y (the velocities) is zero everywhere: there is no motion to learn."
            )
        weights = self._validate_sample_weight(sample_weight, X.shape[0])
        if not np.any(np.ptp(X, axis=0) > 0):
            raise ValueError(
                "every position in X is the same point: a velocity field cannot be "
                "learned from one position (the demonstrations do not move)."
            )
        demos, _ = recover_demonstrations(X, y, groups)
        attractor = resolve_attractor(self.attractor, final_positions(X, y, demos),
                                      X.shape[1])
        # positive: X is not one point
        scale = float(np.max(np.abs(X - attractor)))
        for message in demonstration_warnings(X, y, demos, attractor):
            warn_user(message, DemonstrationWarning)
        self.attractor_ = attractor
        self.scale_ = scale
        self.max_demo_speed_ = float(speeds.max())
        return (X - attractor) / scale, y / scale, weights, demos

    def _validate_xy(self, X, y):
        """``(X, y)`` checked as scikit-learn does (``n_features_in_`` set),
        velocities of the positions' shape."""
        X, y = validate_data(
            self, X, y, multi_output=True, y_numeric=True, ensure_min_samples=2,
            dtype=np.float64,
        )
        return X, check_velocity_shape(X, y)

    @staticmethod
    def _validate_sample_weight(sample_weight, n_samples):
        if sample_weight is None:
            return np.full(n_samples, 1.0 / n_samples)
        weights = np.asarray(sample_weight, dtype=float)
        if weights.shape != (n_samples,):
            raise ValueError(
                f"sample_weight must have shape ({n_samples},), one weight per "
                f"sample; got {weights.shape}."
            )
        if not np.all(np.isfinite(weights)) or np.any(weights < 0):
            raise ValueError("sample_weight must be finite and non-negative.")
        if not weights.sum() > 0:
            raise ValueError("sample_weight is zero everywhere; some weights must be positive.")
        return weights / weights.sum()

    def _validate_positions(self, X):
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return (X - self.attractor_) / self.scale_

    def _velocity(self, X):
        # velocity in user units at already-validated positions
        return self.scale_ * self._normalised_velocity((X - self.attractor_) / self.scale_)

    def predict(self, X):
        """Velocity of the learned field at each position.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
            Positions, in the units of the training data.

        Returns
        -------
        y : ndarray of shape (n_samples, n_dims)
            Velocities, in the units of the training data.
        """
        Z = self._validate_positions(X)
        return self.scale_ * self._normalised_velocity(Z)

    def rollout(self, X0, *, dt, n_steps, max_speed=None):
        """Integrate the learned field from one or more start positions.

        Uses fourth-order Runge-Kutta with a fixed step on the speed-limited
        field ``f(x) * min(1, max_speed / |f(x)|)``. The limit rescales time
        only (same orbits, same convergence) and keeps the integration sound
        far from the data, where a polynomial field grows quickly.

        Parameters
        ----------
        X0 : array-like of shape (n_starts, n_dims) or (n_dims,)
            Start positions.
        dt : float
            Time step, in the time units of the training velocities.
        n_steps : int
            Number of steps.
        max_speed : float, default=None
            Speed limit; ``None`` means twice the fastest demonstrated speed,
            ``np.inf`` no limit.

        Returns
        -------
        paths : ndarray of shape (n_starts, n_steps + 1, n_dims)
            Positions at times ``0, dt, ..., n_steps * dt``.
        """
        check_is_fitted(self)
        X0, dt, n_steps, max_speed = check_rollout_arguments(
            X0, dt, n_steps, max_speed, n_dims=self.n_features_in_,
            owner=type(self).__name__, demo_speed=self.max_demo_speed_,
        )
        offset, unit, field = self._rollout_frame()
        return rk4_rollout(field, (X0 - offset) / unit, dt=dt, n_steps=n_steps,
                           max_speed=max_speed, offset=offset, unit=unit)

    def _rollout_frame(self):
        """``(offset, unit, field)``: rollouts integrate ``du/dt = field(u)`` with
        ``x = offset + unit * u``, the model's own normalised coordinates."""
        unit = np.full(self.n_features_in_, self.scale_)
        return self.attractor_, unit, self._normalised_velocity

    def with_attractor(self, attractor):
        """The same fitted model, translated so that it converges to ``attractor``.

        Every estimator of the package holds its field in coordinates relative
        to ``attractor_`` (``z = (x - attractor_) / scale_``), so moving the
        target moves the whole field with it and changes nothing else: the
        coefficients, the Lyapunov function and the certificate's Gram
        matrices are the same numbers, and ``verify_certificate`` proves the
        moved model exactly as it proved this one. A translation maps the
        trajectories of one field onto those of the other.

        Parameters
        ----------
        attractor : array-like of shape (n_dims,)
            The new target, in the training data's units.

        Returns
        -------
        moved : estimator
            A copy of this fitted estimator with ``attractor_`` (and the
            ``attractor`` parameter, so that a refit aims there too) set to
            ``attractor``; this model is unchanged.

        Examples
        --------
        >>> import numpy as np
        >>> from plyds_sklearn import PolynomialDSRegressor, verify_certificate
        >>> from plyds_sklearn.datasets import load_lasa
        >>> sine = load_lasa("Sine")
        >>> model = PolynomialDSRegressor(alpha=2, beta=1).fit(sine.data, sine.target)
        >>> moved = model.with_attractor([10.0, -5.0])
        >>> bool(np.allclose(moved.predict([[10.0, -5.0]]), 0.0))
        True
        >>> verify_certificate(moved).verified
        True
        """
        check_is_fitted(self)
        if attractor is None or isinstance(attractor, str):
            raise ValueError(f"attractor must be a finite point with {self.n_features_in_} "
                             f"coordinates; got {attractor!r}.")
        point = resolve_attractor(attractor, None, self.n_features_in_)
        moved = copy.deepcopy(self)
        moved.attractor_ = point
        moved.attractor = point.copy()
        return moved

    def velocity_function(self, *, max_speed=None, target=None):
        """A fast ``x -> xdot`` for one state at a time (a control loop's step).

        The checks run once here; the returned function skips them (no
        scikit-learn validation, no shape checks) and equals ``predict`` on
        one state up to rounding. It takes an array of shape ``(n_dims,)``
        in the training data's units and returns the velocity, of the same
        shape. It evaluates this fit: a later ``fit`` does not change it.

        Parameters
        ----------
        max_speed : float, default=None
            Speed limit in the training data's units: the velocity ``v`` is
            returned as ``v * min(1, max_speed / |v|)``. ``None``: no limit.
            The limit multiplies the field by a positive scalar function of
            the state, so it keeps every orbit and, for the certified
            estimators, the Lyapunov decrease: ``dV/dt`` along the limited
            field is ``min(1, max_speed / |v|)`` times the certified
            ``dV/dt < 0``; only the time along the orbits changes.
        target : callable, default=None
            A target that moves at run time: ``target()`` is called on every
            step and returns the current target (shape ``(n_dims,)``, the
            training data's units), and the field is the fitted one
            translated there (:meth:`with_attractor`), ``f(x - target() +
            attractor_)``. Each translated field is certified; while the
            target moves, the state follows it with the field's own
            dynamics (convergence is proved once it stops). ``None``: the
            fitted ``attractor_``.

        Returns
        -------
        velocity : callable
            ``velocity(x) -> xdot``, both of shape ``(n_dims,)``.

        Examples
        --------
        >>> import numpy as np
        >>> from plyds_sklearn import PolynomialDSRegressor
        >>> from plyds_sklearn.datasets import load_lasa
        >>> sine = load_lasa("Sine")
        >>> model = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target)
        >>> step = model.velocity_function(max_speed=50.0)
        >>> x = sine.data[100]
        >>> bool(np.allclose(step(x), model.predict(x[None])[0]))
        True
        >>> round(float(np.linalg.norm(step(np.array([-100.0, 40.0])))), 9)  # the limit
        50.0
        """
        check_is_fitted(self)
        limited = one_state_speed_limit(max_speed)
        if target is not None and not callable(target):
            raise TypeError(f"target must be a callable returning the current target "
                            f"or None; got {type(target).__name__}.")
        offset, unit, one_state = self._one_state_frame()
        offset, unit = np.array(offset, dtype=float), np.array(unit, dtype=float)
        # the frame's origin relative to the target, carried to the current one
        shift = offset - self.attractor_
        origin = (lambda: offset) if target is None else (
            lambda: np.asarray(target(), dtype=float) + shift)

        def velocity(x):
            return limited(unit * one_state((np.asarray(x, dtype=float) - origin()) / unit))

        return velocity

    def _one_state_frame(self):
        """``(offset, unit, field)`` as :meth:`_rollout_frame`, with ``field``
        taking and returning one state of shape ``(n_dims,)``: of a copy of
        this fit, which a later ``fit`` does not change."""
        offset, unit, field = copy.deepcopy(self)._rollout_frame()
        return offset, unit, lambda u: field(u[None])[0]
