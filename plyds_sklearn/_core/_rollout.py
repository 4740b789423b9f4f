"""Integration of learned fields, numerically sound far from the data.

A certified polynomial field of degree ``2*alpha - 1`` grows like ``|x|^(2*alpha - 1)``
away from the demonstrations; fixed-step explicit integration of it blows up
numerically although the true system converges. The rollouts here integrate
the speed-limited field ``f(x) * min(1, max_speed / |f(x)|)`` instead: that is
``f`` times a positive scalar function, i.e. a time rescaling, so its orbits
(and their convergence) are those of ``f``; robots clip commanded speed too.
"""

import numpy as np

from ._dtw import relative_dtw
from ._polynomial import evaluate_monomials

__all__ = ["check_rollout_arguments", "default_max_speed", "held_out_rollout_errors",
           "one_state_speed_limit", "speed_limited", "rk4_rollout"]

# the rollouts that compare fields on held-out demonstrations: each
# demonstration subsampled to about this many steps over its duration (its
# relative DTW compares 200 points)
ROLLOUT_POINTS = 200

# the default speed limit of rollouts, in multiples of the fastest demonstrated speed
ROLLOUT_SPEED_FACTOR = 2.0


def default_max_speed(demo_speed):
    """The default speed limit: ``ROLLOUT_SPEED_FACTOR`` times the fastest
    demonstrated speed, none (``inf``) when it is unknown (``None``)."""
    return np.inf if demo_speed is None else ROLLOUT_SPEED_FACTOR * demo_speed


def check_rollout_arguments(X0, dt, n_steps, max_speed, *, n_dims, owner, demo_speed):
    """Validated ``(X0 of shape (n_starts, n_dims), dt, n_steps, max_speed)``.

    ``max_speed=None`` becomes :func:`default_max_speed` of ``demo_speed``;
    ``owner`` names the model in messages.
    """
    from sklearn.utils import check_array

    X0 = check_array(np.atleast_2d(X0), dtype=np.float64, input_name="X0")
    if X0.shape[1] != n_dims:
        raise ValueError(
            f"X0 has {X0.shape[1]} coordinates, but {owner} was fitted on {n_dims}."
        )
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number; got {dt!r}.")
    if int(n_steps) != n_steps or n_steps < 1:
        raise ValueError(f"n_steps must be a positive integer; got {n_steps!r}.")
    if max_speed is None:
        max_speed = default_max_speed(demo_speed)
    if not max_speed > 0:
        raise ValueError(f"max_speed must be positive; got {max_speed!r}.")
    return X0, float(dt), int(n_steps), max_speed


def speed_limited(velocity, max_speed, unit=None):
    """``velocity * min(1, max_speed / |unit * velocity|)``, row by row.

    ``unit`` (default ones) converts the velocity to the units in which the
    limit holds (a rollout integrated in normalised coordinates).
    """
    velocity = np.asarray(velocity, dtype=float)
    if not max_speed < np.inf:
        return velocity
    scaled = velocity if unit is None else velocity * unit
    # |v| <= sqrt(n_dims) max_i |v_i|: a cheap test for the common case near
    # the data, where nothing is limited
    if np.sqrt(scaled.shape[-1]) * np.max(np.abs(scaled), initial=0.0) <= max_speed:
        return velocity
    speed2 = np.einsum("...i,...i->...", scaled, scaled)[..., None]
    too_fast = speed2 > max_speed**2
    speed = np.sqrt(np.where(too_fast, speed2, 1.0))
    return np.where(too_fast, velocity * (max_speed / speed), velocity)


def one_state_speed_limit(max_speed):
    """``v -> v * min(1, max_speed / |v|)`` for one velocity of shape (n_dims,).

    The control loop's speed limit (``velocity_function``); ``None`` is no
    limit (the identity). A positive scalar function times a field keeps its
    orbits, its Lyapunov decrease and barrier constraints ``grad h . v >=
    -gamma h`` with ``h > 0``: only the timing changes.

    Examples
    --------
    >>> limit = one_state_speed_limit(5.0)
    >>> limit(np.array([6.0, 8.0])).tolist(), limit(np.array([3.0, 0.0])).tolist()
    ([3.0, 4.0], [3.0, 0.0])
    """
    if max_speed is None:
        return lambda v: v
    if not max_speed > 0:
        raise ValueError(f"max_speed must be positive or None; got {max_speed!r}.")
    limit = float(max_speed)

    def limited(v):
        speed = float(np.sqrt(v @ v))
        if speed == np.inf:  # |v| beyond 1e154: v @ v overflows
            speed = float(np.hypot.reduce(v))
        return v * (limit / speed) if speed > limit else v

    return limited


def rk4_rollout(velocity, X0, *, dt, n_steps, max_speed, offset=None, unit=None):
    """Classical Runge-Kutta 4 on the speed-limited field, all starts at once.

    Parameters
    ----------
    velocity : callable
        Maps positions of shape (n_starts, n_dims) to velocities of that shape.
    X0 : ndarray of shape (n_starts, n_dims)
        Start positions.
    dt : float or ndarray of shape (n_starts,)
        Time step, one for all starts or one per start (each start then
        takes ``n_steps`` steps of its own).
    n_steps : int
        Number of steps.
    max_speed : float
        Speed limit (units of ``velocity``, times ``unit``); ``np.inf``
        integrates ``f`` itself.
    offset, unit : ndarray of shape (n_dims,), default=None
        When given, ``velocity`` and ``X0`` are in coordinates ``u`` with
        ``x = offset + unit * u`` (a model's normalised frame, which spares
        the conversion at every evaluation); the paths are returned in ``x``.

    Returns
    -------
    paths : ndarray of shape (n_starts, n_steps + 1, n_dims)
        ``paths[:, 0]`` is ``X0`` (in ``x``). A view of the time-major
        buffer filled while integrating (``paths[:, k]`` is contiguous):
        copying 10 000 x 1000 steps to start-major order would cost a sixth
        of the rollout.
    """
    X = np.array(X0, dtype=float)
    # time-major while integrating: each step writes one contiguous block
    paths = np.empty((n_steps + 1, X.shape[0], X.shape[1]))
    offset = np.zeros(X.shape[1]) if offset is None else np.asarray(offset, dtype=float)
    scale = np.ones(X.shape[1]) if unit is None else np.asarray(unit, dtype=float)
    paths[0] = offset + scale * X

    def field(points):
        return speed_limited(velocity(points), max_speed, unit)

    dt = np.asarray(dt, dtype=float)
    dt = dt[:, None] if dt.ndim == 1 else dt  # one step per start
    half, sixth = 0.5 * dt, dt / 6.0
    for step in range(1, n_steps + 1):
        k1 = field(X)
        k2 = field(X + half * k1)
        k3 = field(X + half * k2)
        k4 = field(X + dt * k3)
        X = X + sixth * (k1 + 2.0 * (k2 + k3) + k4)
        paths[step] = offset + scale * X
    return paths.transpose(1, 0, 2)


def held_out_rollout_errors(coefs, exponents, demos, dt, *, offset, unit, max_speed,
                            horizon):
    """Relative DTW of several polynomial fields' rollouts from each demonstration's start.

    Each demonstration is subsampled to about ``ROLLOUT_POINTS`` samples, its
    time step multiplied alike, and every field is rolled out from its first
    sample for ``horizon`` times its duration on that coarser clock: all
    fields and demonstrations in one batch (each start with its own step),
    the monomials evaluated once per step for all of them. The fields need
    not be stable: a rollout that leaves the motion scores badly, as it
    should.

    Parameters
    ----------
    coefs : ndarray of shape (n_fields, n_monomials, n_dims)
        Coefficients of each field on the monomials ``exponents``, in the
        coordinates ``u`` with ``x = offset + unit * u``.
    exponents : ndarray of shape (n_monomials, n_dims)
    demos : list of ndarray of shape (n_samples_k, n_dims)
        Demonstrated positions, in time order.
    dt : array-like of shape (n_demos,)
        Each demonstration's time step.
    offset, unit : ndarray of shape (n_dims,)
    max_speed : float
        Speed limit of the rollouts (units of ``x`` per time).
    horizon : float
        Length of each rollout as a multiple of its demonstration's duration.

    Returns
    -------
    errors : ndarray of shape (n_fields, n_demos)
        :func:`~._dtw.relative_dtw` of each rollout and its subsampled
        demonstration.

    Examples
    --------
    >>> import numpy as np
    >>> line = np.column_stack([np.linspace(1.0, 0.0, 101), np.zeros(101)])
    >>> decay = -np.eye(2)[None]  # f(u) = -u on the monomials u1, u2
    >>> errors = held_out_rollout_errors(decay, np.eye(2, dtype=int), [line], [0.01],
    ...     offset=np.zeros(2), unit=np.ones(2), max_speed=np.inf, horizon=2.0)
    >>> errors.shape, bool(errors[0, 0] < 0.05)
    ((1, 1), True)
    """
    strides = [max(1, (len(demo) - 1) // ROLLOUT_POINTS) for demo in demos]
    references = [np.asarray(demo, dtype=float)[::stride]
                  for demo, stride in zip(demos, strides)]
    steps = np.asarray(dt, dtype=float) * strides
    n_steps = [max(1, int(np.ceil(horizon * (len(ref) - 1)))) for ref in references]
    n_fields, n_demos = len(coefs), len(references)
    # row r of the batch: field r // n_demos from demonstration r % n_demos's start
    row_coefs = np.asarray(coefs, dtype=float)[np.repeat(np.arange(n_fields), n_demos)]

    def field(U):
        return np.einsum("nf,nfd->nd", evaluate_monomials(U, exponents), row_coefs)

    starts = np.tile([ref[0] for ref in references], (n_fields, 1))
    paths = rk4_rollout(field, (starts - offset) / unit, dt=np.tile(steps, n_fields),
                        n_steps=max(n_steps), max_speed=max_speed, offset=offset, unit=unit)
    paths = paths.reshape(n_fields, n_demos, *paths.shape[1:])
    return np.array([[relative_dtw(path[: n + 1], ref)
                      for path, n, ref in zip(rows, n_steps, references)] for rows in paths])
