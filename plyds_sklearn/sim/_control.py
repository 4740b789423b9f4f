"""Resolved-rate control: task-space velocity to joint velocity, within limits.

Pure numpy, so it is tested without a simulator. The arm's simulation calls
:func:`joint_velocity_command` once per control step with the Jacobian of
the end effector.
"""

import numpy as np

__all__ = ["joint_velocity_command", "orientation_error"]


def orientation_error(current, desired):
    """Rotation vector taking orientation ``current`` to ``desired``.

    Parameters
    ----------
    current, desired : array-like of shape (4,)
        Unit quaternions ``(x, y, z, w)`` (pybullet's order).

    Returns
    -------
    error : ndarray of shape (3,)
        Axis times angle (rad) of ``desired * conj(current)``, in the world
        frame, the angle in ``[0, pi]``.

    Examples
    --------
    >>> import numpy as np
    >>> half = np.sqrt(0.5)
    >>> orientation_error([0, 0, 0, 1], [0, 0, half, half]).round(4)  # 90 deg about z
    array([0.    , 0.    , 1.5708])
    """
    x1, y1, z1, w1 = np.asarray(desired, dtype=float)
    x0, y0, z0, w0 = np.asarray(current, dtype=float) * np.array([-1.0, -1.0, -1.0, 1.0])
    # quaternion product desired * conj(current)
    w = w1 * w0 - x1 * x0 - y1 * y0 - z1 * z0
    vec = np.array([
        w1 * x0 + x1 * w0 + y1 * z0 - z1 * y0,
        w1 * y0 - x1 * z0 + y1 * w0 + z1 * x0,
        w1 * z0 + x1 * y0 - y1 * x0 + z1 * w0,
    ])
    if w < 0:  # the shorter of the two rotations
        w, vec = -w, -vec
    sin_half = np.linalg.norm(vec)
    if sin_half < 1e-12:
        return np.zeros(3)
    return vec * (2.0 * np.arctan2(sin_half, w) / sin_half)


def joint_velocity_command(
    jacobian, twist, q, *, lower, upper, max_velocity, rest=None, damping=0.02,
    null_gain=1.0, limit_margin=0.05,
):
    """Joint velocities that realise a task-space twist, within the joint limits.

    Damped least squares ``qdot = J^T (J J^T + d^2 I)^-1 twist`` (well-posed
    near singularities) plus a null-space pull towards a rest posture, so the
    redundant joint of a 7-DoF arm does not drift. Joints within
    ``limit_margin`` of a position limit may not move further towards it, and
    the whole vector is scaled down uniformly (keeping its direction in task
    space) when a joint would exceed its speed limit.

    Parameters
    ----------
    jacobian : ndarray of shape (6, n_joints)
        Linear (rows 0-2) and angular (rows 3-5) Jacobian of the end effector.
    twist : ndarray of shape (6,)
        Desired linear (m/s) and angular (rad/s) velocity.
    q : ndarray of shape (n_joints,)
        Joint positions (rad).
    lower, upper, max_velocity : ndarray of shape (n_joints,)
        Position limits (rad) and speed limits (rad/s).
    rest : ndarray of shape (n_joints,), default=None
        Posture the null-space term pulls towards; ``None`` disables it.
    damping : float, default=0.02
        Damping ``d`` of the least squares.
    null_gain : float, default=1.0
        Gain (1/s) of the null-space pull.
    limit_margin : float, default=0.05
        Distance (rad) from a position limit at which motion towards it stops.

    Returns
    -------
    qdot : ndarray of shape (n_joints,)

    Examples
    --------
    >>> import numpy as np
    >>> J = np.vstack([np.eye(3), np.zeros((3, 3))])  # a Cartesian robot
    >>> big = np.full(3, 10.0)
    >>> joint_velocity_command(J, [0.1, 0, 0, 0, 0, 0], np.zeros(3), lower=-big,
    ...                        upper=big, max_velocity=big, damping=0.0).round(6)
    array([0.1, 0. , 0. ])
    """
    J = np.asarray(jacobian, dtype=float)
    q = np.asarray(q, dtype=float)
    twist = np.asarray(twist, dtype=float)
    JJt = J @ J.T + damping**2 * np.eye(J.shape[0])
    # damped: J J^T + d^2 I is positive definite; undamped it may be singular
    J_pinv = np.linalg.solve(JJt, J).T if damping > 0 else J.T @ np.linalg.pinv(JJt)
    qdot = J_pinv @ twist
    if rest is not None:
        # the exact projector onto the null space of J (the damped inverse's
        # would leak the posture pull into the task: an offset at the target)
        null = np.eye(J.shape[1]) - np.linalg.pinv(J) @ J
        qdot = qdot + null @ (null_gain * (np.asarray(rest, dtype=float) - q))
    blocked = ((q <= lower + limit_margin) & (qdot < 0)) | (
        (q >= upper - limit_margin) & (qdot > 0)
    )
    qdot = np.where(blocked, 0.0, qdot)
    ratio = np.max(np.abs(qdot) / max_velocity)
    if ratio > 1.0:
        qdot = qdot / ratio
    return qdot
