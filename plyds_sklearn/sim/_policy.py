"""Closed-loop execution of a fitted velocity field on the simulated arm.

At every control step the arm's measured end-effector position is mapped
into the policy's coordinates, the policy's velocity there is mapped back to
the workspace, and the arm is driven at it. The loop closes through the
robot's own state, so tracking errors and pushes are corrected by the policy
itself, the property a stable dynamical system is learned for.
"""

import numbers
from dataclasses import dataclass, field

import numpy as np

from .._base import unchecked_velocity
from .._core._rollout import default_max_speed, speed_limited
from ..safety import SafetyFilter, Sphere
from ._workspace import TaskSpaceMap

__all__ = ["Push", "ArmRollout", "run_policy"]

# gain (1/s) holding a 2-D policy's end effector on its plane
_PLANE_GAIN = 5.0


@dataclass(frozen=True)
class Push:
    """A shove of the end effector: it is driven off course, then let go.

    During ``[time, time + duration]`` the policy's command is replaced by the
    constant velocity ``displacement / duration``, so the arm is displaced by
    (close to) ``displacement`` through its own dynamics, as by a person
    pushing a compliant arm; afterwards the policy takes over again.

    Parameters
    ----------
    time : float
        Start of the push (s after the start of the rollout).
    displacement : array-like of shape (3,)
        World displacement (m).
    duration : float, default=0.2
        Length of the push (s).

    Examples
    --------
    >>> from plyds_sklearn.sim import Push
    >>> Push(time=1.0, displacement=(0.0, 0.1, 0.0)).velocity
    array([0. , 0.5, 0. ])
    """

    time: float
    displacement: tuple
    duration: float = 0.2

    def __post_init__(self):
        displacement = np.asarray(self.displacement, dtype=float)
        if displacement.shape != (3,) or not np.all(np.isfinite(displacement)):
            raise ValueError(
                f"displacement must be 3 finite coordinates (m); got {self.displacement!r}."
            )
        if not (np.isfinite(self.time) and self.time >= 0):
            raise ValueError(f"time must be a non-negative number; got {self.time!r}.")
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration must be positive; got {self.duration!r}.")
        object.__setattr__(self, "displacement", tuple(displacement.tolist()))

    @property
    def velocity(self):
        """The velocity (m/s) imposed during the push."""
        return np.asarray(self.displacement) / self.duration

    def active(self, t):
        """Whether the push acts at time ``t``.

        Parameters
        ----------
        t : float
            Time (s) since the start of the rollout.

        Returns
        -------
        active : bool
        """
        return self.time <= t < self.time + self.duration


@dataclass
class ArmRollout:
    """What happened when a policy drove the arm.

    Attributes
    ----------
    time : ndarray of shape (n_steps + 1,)
        Times (s).
    position : ndarray of shape (n_steps + 1, 3)
        End-effector positions (m, world frame).
    policy_position : ndarray of shape (n_steps + 1, n_dims)
        The same positions in the policy's coordinates (e.g. mm).
    command : ndarray of shape (n_steps, 3)
        Task-space velocity commanded at each step (m/s), pushes included.
    joint_positions : ndarray of shape (n_steps + 1, 7)
        Joint positions (rad).
    joint_command : ndarray of shape (n_steps, 7)
        Joint velocities sent to the motors (rad/s), after the limits.
    target : ndarray of shape (3,)
        World position (m) of the policy's attractor.
    pushes : tuple of Push
        The perturbations applied.
    target_radius : float
        Distance (m) within which the target counts as reached.
    final_error : float
        Distance (m) of the last position from the target.
    reach_time : float
        First time after the last push ends (after 0 with no pushes) from
        which the end effector stays within ``target_radius`` of the target
        until the end; ``nan`` if it never settles.

    Examples
    --------
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> from plyds_sklearn.sim import PandaArm, Push, TaskSpaceMap, run_policy
    >>> sine = load_lasa("Sine")
    >>> policy = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target)
    >>> with PandaArm() as arm:
    ...     result = run_policy(policy, sine.demos[0].pos[0], arm=arm,
    ...                         task_map=TaskSpaceMap.lasa(), n_steps=1920,
    ...                         pushes=[Push(time=1.0, displacement=(0, 0, 0.1))])
    >>> result.recovered, result.position.shape
    (True, (1921, 3))
    """

    time: np.ndarray
    position: np.ndarray
    policy_position: np.ndarray
    command: np.ndarray
    joint_positions: np.ndarray
    joint_command: np.ndarray
    target: np.ndarray
    pushes: tuple = field(default_factory=tuple)
    target_radius: float = 0.01
    final_error: float = np.nan
    reach_time: float = np.nan

    @property
    def reached(self):
        """Whether the arm ended, and stayed after the last push, within
        ``target_radius``."""
        return bool(np.isfinite(self.reach_time))

    @property
    def recovered(self):
        """Whether the arm was pushed and still settled at the target."""
        return bool(self.pushes) and self.reached

    @property
    def recovery_time(self):
        """Time (s) from the end of the last push to settling within
        ``target_radius``."""
        if not self.pushes:
            return np.nan
        last = max(push.time + push.duration for push in self.pushes)
        return self.reach_time - last


def _settling_time(time, distance, target_radius, after):
    """First time >= ``after`` from which ``distance`` stays below ``target_radius``."""
    outside = np.flatnonzero((distance >= target_radius) | (time < after))
    if outside.size == 0:
        return float(time[0])
    if outside[-1] == len(time) - 1:
        return np.nan
    return float(time[outside[-1] + 1])


def _velocity_function(estimator, start):
    """``predict`` of the estimator, checked once on ``start``.

    For the package's own estimators the per-step call skips scikit-learn's
    input validation (half the cost of a control step): the loop only ever
    passes one finite row of the fitted dimension.
    """
    estimator.predict(start[None])  # not fitted or wrong dimension: raise here
    if isinstance(estimator, SafetyFilter):
        return estimator.velocity_function()
    return unchecked_velocity(estimator)


def run_policy(estimator, start, *, arm, task_map, n_steps=2400, pushes=(),
               max_speed=None, target_radius=0.01, obstacles=()):
    """Drive the arm with a fitted velocity field, closed loop, from ``start``.

    Parameters
    ----------
    estimator : fitted estimator
        Anything with ``predict(X) -> velocities`` in the policy's units
        (every estimator of this package, or a pipeline ending in one).
    start : array-like of shape (n_dims,)
        Start position in the policy's coordinates (e.g. a demonstration's
        first point, in mm).
    arm : PandaArm
        The simulated arm; it is moved to ``start`` by inverse kinematics.
    task_map : TaskSpaceMap
        Where the policy's coordinates sit in the workspace.
    n_steps : int, default=2400
        Number of control steps, each of the arm's time step ``arm.dt``: the
        default is 10 s at the default ``dt`` of 1/240 s.
    pushes : sequence of Push, default=()
        Perturbations.
    max_speed : float, default=None
        Cap on the commanded speed, in policy units per second; ``None``
        means twice ``estimator.max_demo_speed_`` when the estimator has it,
        no cap otherwise. The cap rescales time only.
    target_radius : float, default=0.01
        Distance (m) to the target that counts as reached.
    obstacles : sequence of Obstacle, default=()
        Obstacles in the policy's coordinates: the policy is wrapped in a
        :class:`~plyds_sklearn.safety.SafetyFilter` with its default settings
        (pass a ``SafetyFilter`` as ``estimator`` to choose them, e.g. a
        ``margin`` for the arm's tracking error), and the spheres are drawn
        in the scene (:meth:`PandaArm.add_ball`).

    Returns
    -------
    result : ArmRollout

    Raises
    ------
    ValueError
        If ``start`` does not match the map's dimension or lies outside the
        arm's workspace, or ``n_steps`` or ``target_radius`` is not positive.

    Examples
    --------
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> from plyds_sklearn.sim import PandaArm, TaskSpaceMap, run_policy
    >>> sine = load_lasa("Sine")
    >>> policy = PolynomialDSRegressor().fit(sine.data, sine.target)
    >>> with PandaArm() as arm:
    ...     result = run_policy(policy, sine.demos[0].pos[0], arm=arm,
    ...                         task_map=TaskSpaceMap.lasa())
    >>> result.reached, result.final_error < 0.01
    (True, True)
    """
    if not isinstance(task_map, TaskSpaceMap):
        raise TypeError(f"task_map must be a TaskSpaceMap; got {type(task_map).__name__}.")
    start = np.asarray(start, dtype=float).ravel()
    if start.shape != (task_map.n_dims,):
        raise ValueError(
            f"start has {start.size} coordinates but task_map maps {task_map.n_dims}."
        )
    if not (isinstance(n_steps, numbers.Integral) and n_steps >= 1):
        raise ValueError(f"n_steps must be a positive integer; got {n_steps!r}.")
    if not (np.isfinite(target_radius) and target_radius > 0):
        raise ValueError(f"target_radius must be a positive distance (m); "
                         f"got {target_radius!r}.")
    pushes = tuple(pushes)
    for push in pushes:
        if not isinstance(push, Push):
            raise TypeError(f"pushes must be Push objects; got {type(push).__name__}.")
    if max_speed is None:
        # a SafetyFilter passes on its policy's max_demo_speed_
        max_speed = default_max_speed(getattr(estimator, "max_demo_speed_", None))

    obstacles = tuple(obstacles)
    if obstacles:
        estimator = SafetyFilter(estimator, obstacles)
    if isinstance(estimator, SafetyFilter):
        for obstacle in estimator.obstacles:
            if isinstance(obstacle, Sphere):
                arm.add_ball(task_map.to_world(obstacle.center)[0],
                             obstacle.radius * task_map.scale)
    velocity_of = _velocity_function(estimator, start)
    arm.move_to(task_map.to_world(start)[0])
    n_steps = int(n_steps)
    time = arm.dt * np.arange(n_steps + 1)
    position = np.empty((n_steps + 1, 3))
    joints = np.empty((n_steps + 1, 7))
    command = np.empty((n_steps, 3))
    joint_command = np.empty((n_steps, 7))
    off_plane = np.eye(3) - task_map.basis.T @ task_map.basis
    for k in range(n_steps + 1):
        position[k] = arm.end_effector_position()
        joints[k] = arm.joint_positions()
        if k == n_steps:
            break
        push = next((p for p in pushes if p.active(time[k])), None)
        if push is not None:
            velocity = push.velocity
        else:
            z = task_map.to_policy(position[k])
            zdot = speed_limited(np.asarray(velocity_of(z), dtype=float), max_speed)
            velocity = task_map.velocity_to_world(zdot)[0]
            # a 2-D policy says nothing off its plane: hold the plane
            velocity = velocity - _PLANE_GAIN * off_plane @ (position[k] - task_map.origin)
        command[k] = velocity
        joint_command[k] = arm.step(velocity)

    distance = np.linalg.norm(position - task_map.origin, axis=1)
    last_push = max((p.time + p.duration for p in pushes), default=0.0)
    return ArmRollout(
        time=time, position=position, policy_position=task_map.to_policy(position),
        command=command, joint_positions=joints, joint_command=joint_command,
        target=task_map.origin.copy(), pushes=pushes,
        target_radius=float(target_radius),
        final_error=float(distance[-1]),
        reach_time=_settling_time(time, distance, target_radius, last_push),
    )
