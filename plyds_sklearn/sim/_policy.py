"""Closed-loop execution of a fitted velocity field on the simulated arm.

At every control step the arm's measured end-effector position is mapped
into the policy's coordinates, the policy's velocity there is mapped back to
the workspace, and the arm is driven at it. The loop closes through the
robot's own state, so tracking errors and pushes are corrected by the policy
itself, the property a stable dynamical system is learned for. A full-pose
policy (7 inputs: position and quaternion) reads the end effector's
orientation too and commands its angular velocity.
"""

import numbers
from dataclasses import dataclass, field

import numpy as np

from .._base import unchecked_velocity
from .._core._rollout import default_max_speed, speed_limited
from ..orientation._quaternion import geodesic_angle
from ..safety import SafetyFilter, Sphere
from ._workspace import TaskSpaceMap

__all__ = ["Push", "ArmRollout", "run_policy"]

# gain (1/s) holding a 2-D policy's end effector on its plane
_PLANE_GAIN = 5.0
# inputs of a full-pose policy: position (3) and quaternion (4)
_POSE_DIMS = 7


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
        World position (m) of the policy's attractor (the target's last
        position, for a moving target).
    pushes : tuple of Push
        The perturbations applied.
    target_radius : float
        Distance (m) within which the target counts as reached.
    final_error : float
        Distance (m) of the last position from the target.
    reach_time : float
        First time after the last push ends (after 0 with no pushes) from
        which the end effector stays within ``target_radius`` of the target
        (and, for a pose, within ``target_angle`` of its orientation) until
        the end; ``nan`` if it never settles.
    orientation : ndarray of shape (n_steps + 1, 4) or None
        End-effector orientations (quaternions ``(x, y, z, w)``, world frame,
        continuous along the path) of a full-pose rollout; ``None`` for a
        position policy (the gripper held down).
    angular_command : ndarray of shape (n_steps, 3) or None
        Angular velocity commanded at each step (rad/s, world frame) of a
        full-pose rollout; ``None`` for a position policy.
    target_orientation : ndarray of shape (4,) or None
        The pose policy's attractor orientation; ``None`` for a position
        policy.
    target_angle : float
        Angle (degrees) to ``target_orientation`` that counts as reached.
    final_angle_error : float
        Angle (degrees) of the last orientation from ``target_orientation``;
        ``nan`` for a position policy.
    target_path : ndarray of shape (n_steps + 1, 3) or None
        World position (m) of a moving target at each time (``run_policy``'s
        ``target``); ``None`` for a fixed one. ``final_error`` and
        ``reach_time`` are then measured to it.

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
    orientation: np.ndarray = None
    angular_command: np.ndarray = None
    target_orientation: np.ndarray = None
    target_angle: float = 2.0
    final_angle_error: float = np.nan
    target_path: np.ndarray = None

    @property
    def reached(self):
        """Whether the arm ended, and stayed after the last push, within
        ``target_radius`` (and ``target_angle`` for a pose)."""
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


def _velocity_function(estimator, start, target=None):
    """``predict`` of the estimator, checked once on ``start``; with ``target``
    (``() -> current target``), its field translated there at every call.

    For the package's own estimators the per-step call skips scikit-learn's
    input validation (half the cost of a control step): the loop only ever
    passes one finite row of the fitted dimension.
    """
    estimator.predict(start[None])  # not fitted or wrong dimension: raise here
    if target is not None:
        if not hasattr(estimator, "velocity_function"):
            raise TypeError(
                "a moving target needs the estimator's velocity_function(target=...) "
                f"(every estimator of this package has it); {type(estimator).__name__} "
                "has none."
            )
        moving = estimator.velocity_function(target=target)
        return lambda z: moving(z[0])[None]
    if isinstance(estimator, SafetyFilter):
        return estimator.velocity_function()
    return unchecked_velocity(estimator)


def _target_path(target, time, n_dims):
    """A moving target's positions at ``time`` (policy units), checked."""
    path = np.array([np.asarray(target(t), dtype=float).ravel() for t in time])
    if path.shape != (len(time), n_dims) or not np.all(np.isfinite(path)):
        raise ValueError(
            f"target(t) must return a finite position of {n_dims} coordinates at every "
            f"time; got {path.shape[1:] if path.ndim > 1 else path.shape} or non-finite "
            "values."
        )
    return path


def run_policy(estimator, start, *, arm, task_map, n_steps=2400, pushes=(),
               max_speed=None, target_radius=0.01, obstacles=(), max_angular_speed=None,
               target_angle=2.0, target=None):
    """Drive the arm with a fitted velocity field, closed loop, from ``start``.

    A position policy drives the end effector's position, the gripper held
    pointing down. A full-pose policy (``n_features_in_ == 7``, or a start
    of 7 entries) maps a pose ``[p, q]`` (position in the policy's units,
    quaternion ``(x, y, z, w)`` in the world frame) to a twist ``[v, W]``
    (policy units per second, world-frame rad/s): at each step the arm's
    measured pose is passed to it, ``v`` is mapped to the workspace by
    ``task_map`` and ``W`` is commanded as is (:meth:`PandaArm.step`).

    Parameters
    ----------
    estimator : fitted estimator
        Anything with ``predict(X) -> velocities`` in the policy's units
        (every estimator of this package, or a pipeline ending in one). A
        pose policy's ``predict`` returns twists of shape (n, 6); it must
        have ``attractor_`` (7,), its target pose, and its
        ``velocity_function()`` is used when it has one.
    start : array-like of shape (n_dims,) or (7,)
        Start position in the policy's coordinates (e.g. a demonstration's
        first point, in mm), or for a pose policy the start pose ``[p, q]``.
    arm : PandaArm
        The simulated arm; it is moved to ``start`` by inverse kinematics
        (with the start's orientation for a pose, else gripper down).
    task_map : TaskSpaceMap
        Where the policy's coordinates sit in the workspace. For a pose
        policy it must be 3-D and must not rotate (identity ``basis``): the
        policy's orientations are in the arm's base frame.
    n_steps : int, default=2400
        Number of control steps, each of the arm's time step ``arm.dt``: the
        default is 10 s at the default ``dt`` of 1/240 s.
    pushes : sequence of Push, default=()
        Perturbations.
    max_speed : float, default=None
        Cap on the commanded speed, in policy units per second; ``None``
        means twice ``estimator.max_demo_speed_`` when the estimator has it,
        no cap otherwise. The cap rescales time only. For a pose policy it
        caps the linear part of the twist.
    target_radius : float, default=0.01
        Distance (m) to the target that counts as reached.
    obstacles : sequence of Obstacle, default=()
        Obstacles in the policy's coordinates: the policy is wrapped in a
        :class:`~plyds_sklearn.safety.SafetyFilter` with its default settings
        (pass a ``SafetyFilter`` as ``estimator`` to choose them, e.g. a
        ``margin`` for the arm's tracking error), and the spheres are drawn
        in the scene (:meth:`PandaArm.add_ball`). Position policies only.
    max_angular_speed : float, default=None
        Pose policies: cap on the commanded angular speed (rad/s); ``None``
        means twice ``estimator.max_demo_angular_speed_`` when the estimator
        has it, no cap otherwise. The linear and the angular parts are
        rescaled separately: each keeps its direction (the path of the
        position and that of the orientation are the policy's), only the
        timing of one relative to the other changes.
    target_angle : float, default=2.0
        Pose policies: angle (degrees) to the target orientation that
        counts as reached, with ``target_radius``.
    target : callable, default=None
        Position policies: a target that moves during the motion,
        ``target(t)`` the target at time ``t`` (s) in the policy's
        coordinates. At every step the policy's field is translated there
        (its ``velocity_function(target=...)``, the translation of
        :meth:`~plyds_sklearn.PolynomialDSRegressor.with_attractor`: each
        translated field is certified, the tracking while the target moves
        is not). ``final_error`` and ``reach_time`` are measured to the
        moving target, whose path is ``ArmRollout.target_path``. ``None``:
        the fixed target at the task map's origin.

    Returns
    -------
    result : ArmRollout

    Raises
    ------
    ValueError
        If ``start`` does not match the map's dimension (or is not a pose
        for a pose policy) or lies outside the arm's workspace, or
        ``n_steps``, ``target_radius``, ``max_angular_speed`` or
        ``target_angle`` is not positive, or ``target(t)`` is not a finite
        position of the policy's dimension.
    TypeError
        If ``target`` is not callable, is given for a pose policy, or the
        estimator has no ``velocity_function(target=...)``.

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
    if target is not None and not callable(target):
        raise TypeError(f"target must be a callable t -> position or None; got "
                        f"{type(target).__name__}.")
    if _is_pose_policy(estimator, start):
        if target is not None:
            raise TypeError("a moving target is for position policies only; a pose "
                            "policy's target orientation cannot be moved by run_policy.")
        return _run_pose_policy(
            estimator, start, arm=arm, task_map=task_map, n_steps=n_steps,
            pushes=pushes, max_speed=max_speed, target_radius=target_radius,
            obstacles=obstacles, max_angular_speed=max_angular_speed,
            target_angle=target_angle,
        )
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
    n_steps = int(n_steps)
    time = arm.dt * np.arange(n_steps + 1)
    goal = None if target is None else _target_path(target, time, task_map.n_dims)
    current = [0]  # the step whose target the moving field follows
    velocity_of = _velocity_function(
        estimator, start, None if goal is None else (lambda: goal[current[0]]))
    arm.move_to(task_map.to_world(start)[0])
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
        current[0] = k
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

    target_path = None if goal is None else task_map.to_world(goal)
    aim = task_map.origin if goal is None else target_path
    distance = np.linalg.norm(position - aim, axis=1)
    last_push = max((p.time + p.duration for p in pushes), default=0.0)
    return ArmRollout(
        time=time, position=position, policy_position=task_map.to_policy(position),
        command=command, joint_positions=joints, joint_command=joint_command,
        target=(task_map.origin if goal is None else target_path[-1]).copy(), pushes=pushes,
        target_radius=float(target_radius),
        final_error=float(distance[-1]),
        reach_time=_settling_time(time, distance, target_radius, last_push),
        target_path=target_path,
    )


# -- full-pose policies ----------------------------------------------------------
def _is_pose_policy(estimator, start):
    """Whether ``estimator`` is driven as a full-pose policy from ``start``."""
    return getattr(estimator, "n_features_in_", None) == _POSE_DIMS or (
        start.size == _POSE_DIMS
    )


def _pose_velocity_function(estimator, start):
    """``pose (7,) -> twist (6,)`` of a pose policy, checked once on ``start``.

    The estimator's own ``velocity_function()`` (no speed limit: the loop
    limits each part) when it has one, else ``predict`` on one row.
    """
    twist = np.asarray(estimator.predict(start[None]), dtype=float)
    if twist.shape != (1, 6):
        raise ValueError(
            "a pose policy's predict must return twists [v, W] of shape (n, 6); "
            f"got shape {twist.shape} for one pose."
        )
    if hasattr(estimator, "velocity_function"):
        return estimator.velocity_function()

    def velocity_of(pose):
        return estimator.predict(pose[None])[0]

    return velocity_of


def _pose_attractor(estimator):
    """The pose policy's target: ``attractor_`` as (position, unit quaternion)."""
    attractor = getattr(estimator, "attractor_", None)
    attractor = None if attractor is None else np.asarray(attractor, dtype=float).ravel()
    if attractor is None or attractor.shape != (_POSE_DIMS,):
        raise ValueError(
            "a pose policy must have attractor_ of shape (7,), its target pose "
            f"[p, q]; {type(estimator).__name__} has "
            f"{'none' if attractor is None else f'shape {attractor.shape}'}."
        )
    return attractor[:3], attractor[3:] / np.linalg.norm(attractor[3:])


def _check_pose_arguments(estimator, start, task_map, n_steps, target_radius,
                          target_angle, pushes, obstacles):
    """Validate a pose rollout's arguments; the start's position and unit quaternion."""
    n_features = getattr(estimator, "n_features_in_", None)
    if n_features is not None and n_features != _POSE_DIMS:
        raise ValueError(
            f"start has {start.size} coordinates (a pose [p, q]) but the estimator was "
            f"fitted on {n_features}."
        )
    if start.shape != (_POSE_DIMS,):
        raise ValueError(
            "a pose policy starts from a pose [p (3, policy units), q (4, x y z w)]; "
            f"got {start.size} coordinates."
        )
    if not np.all(np.isfinite(start)):
        raise ValueError(f"start must be finite; got {start!r}.")
    norm = np.linalg.norm(start[3:])
    if abs(norm - 1.0) > 1e-3:
        raise ValueError(
            f"the start's orientation must be a unit quaternion; its norm is {norm:.6g}."
        )
    if task_map.n_dims != 3 or not np.allclose(task_map.basis, np.eye(3), atol=1e-12):
        raise ValueError(
            "a pose policy's orientations and angular velocities are in the arm's base "
            "frame: task_map must be 3-D and must not rotate (basis the identity); got "
            f"{task_map!r}."
        )
    if not (isinstance(n_steps, numbers.Integral) and n_steps >= 1):
        raise ValueError(f"n_steps must be a positive integer; got {n_steps!r}.")
    if not (np.isfinite(target_radius) and target_radius > 0):
        raise ValueError(f"target_radius must be a positive distance (m); "
                         f"got {target_radius!r}.")
    if not (np.isfinite(target_angle) and target_angle > 0):
        raise ValueError(f"target_angle must be a positive angle (degrees); "
                         f"got {target_angle!r}.")
    for push in pushes:
        if not isinstance(push, Push):
            raise TypeError(f"pushes must be Push objects; got {type(push).__name__}.")
    if obstacles or isinstance(estimator, SafetyFilter):
        raise ValueError("obstacles (a SafetyFilter) are not supported for pose "
                         "policies: filter the position policy instead.")
    return start[:3], start[3:] / norm


def _run_pose_policy(estimator, start, *, arm, task_map, n_steps, pushes, max_speed,
                     target_radius, obstacles, max_angular_speed, target_angle):
    """:func:`run_policy` for a full-pose policy (``start`` of 7 entries)."""
    pushes = tuple(pushes)
    start_position, start_orientation = _check_pose_arguments(
        estimator, start, task_map, n_steps, target_radius, target_angle, pushes,
        tuple(obstacles),
    )
    if max_speed is None:
        max_speed = default_max_speed(getattr(estimator, "max_demo_speed_", None))
    if max_angular_speed is None:
        max_angular_speed = default_max_speed(
            getattr(estimator, "max_demo_angular_speed_", None))
    if not max_angular_speed > 0:
        raise ValueError(f"max_angular_speed must be positive (rad/s); "
                         f"got {max_angular_speed!r}.")
    target_position, target_orientation = _pose_attractor(estimator)
    velocity_of = _pose_velocity_function(estimator, start)
    arm.move_to(task_map.to_world(start_position)[0], start_orientation)

    n_steps = int(n_steps)
    time = arm.dt * np.arange(n_steps + 1)
    position = np.empty((n_steps + 1, 3))
    orientation = np.empty((n_steps + 1, 4))
    joints = np.empty((n_steps + 1, 7))
    command = np.empty((n_steps, 3))
    angular_command = np.empty((n_steps, 3))
    joint_command = np.empty((n_steps, 7))
    previous = start_orientation  # the policy sees the start's sign, then a continuous path
    for k in range(n_steps + 1):
        position[k] = arm.end_effector_position()
        quaternion = arm.end_effector_orientation()
        orientation[k] = previous = quaternion if quaternion @ previous >= 0 else -quaternion
        joints[k] = arm.joint_positions()
        if k == n_steps:
            break
        push = next((p for p in pushes if p.active(time[k])), None)
        if push is not None:
            # the push replaces the whole command: shoved, the hand keeps its orientation
            velocity, angular = push.velocity, np.zeros(3)
        else:
            pose = np.concatenate([task_map.to_policy(position[k])[0], orientation[k]])
            twist = np.asarray(velocity_of(pose), dtype=float)
            velocity = task_map.velocity_to_world(speed_limited(twist[:3], max_speed))[0]
            angular = speed_limited(twist[3:], max_angular_speed)
        command[k] = velocity
        angular_command[k] = angular
        joint_command[k] = arm.step(velocity, angular)

    target = task_map.to_world(target_position)[0]
    distance = np.linalg.norm(position - target, axis=1)
    angle = np.degrees(geodesic_angle(orientation, target_orientation))
    last_push = max((p.time + p.duration for p in pushes), default=0.0)
    # settled: within the radius and the angle (a distance below 1 for both)
    closeness = np.maximum(distance / target_radius, angle / target_angle)
    return ArmRollout(
        time=time, position=position, policy_position=task_map.to_policy(position),
        command=command, joint_positions=joints, joint_command=joint_command,
        target=target, pushes=pushes, target_radius=float(target_radius),
        final_error=float(distance[-1]),
        reach_time=_settling_time(time, closeness, 1.0, last_push),
        orientation=orientation, angular_command=angular_command,
        target_orientation=target_orientation, target_angle=float(target_angle),
        final_angle_error=float(angle[-1]),
    )
