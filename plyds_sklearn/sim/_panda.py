"""A headless PyBullet simulation of the Franka Emika Panda under velocity control.

The arm comes from ``pybullet_data`` (its URDF and meshes ship in the
pybullet wheel). The end effector is the point between the fingertips
(``panda_grasptarget``): kept pointing down for position tasks, or turned
at a commanded angular velocity for full-pose ones. Each instance owns its
own physics client, so several arms (and parallel jobs) never share state.
"""

import numpy as np

from ..utils._optional import import_optional
from ._control import joint_velocity_command, orientation_error

__all__ = ["PandaArm"]

_N_ARM_JOINTS = 7
_EE_LINK = 11  # panda_grasptarget: between the fingertips
_FINGER_JOINTS = (9, 10)  # the only other movable joints
_FINGER_OPENING = 0.02  # m, each finger: held half open
_FINGER_TRAVEL = 0.04  # m, each finger's range
# a comfortable posture, elbow up, gripper down, in front of the base
_REST_POSTURE = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, np.pi / 4])
# gripper pointing straight down: a half turn about the world x axis
_DOWN = np.array([1.0, 0.0, 0.0, 0.0])


def _pybullet():
    return import_optional("pybullet", extra="sim", caller="plyds_sklearn.sim")


class PandaArm:
    """A 7-DoF Franka Panda in a headless (``DIRECT``) PyBullet world.

    Joints are driven by PyBullet's velocity motors, with gravity, at
    ``1 / dt`` Hz. :meth:`step` turns a task-space velocity of the end
    effector into joint velocities (:func:`joint_velocity_command`: damped
    least squares, null-space posture, joint position and speed limits from
    the URDF) and advances the physics by one step. The gripper is held
    pointing down unless an angular velocity is commanded too.

    Parameters
    ----------
    dt : float, default=1/240
        Time step (s) of the physics and of the control.
    orientation_gain : float, default=5.0
        Gain (1/s) of the correction that keeps the gripper pointing down
        when :meth:`step` is given no angular velocity.
    damping : float, default=0.02
        Damping of the least squares near singularities.
    null_gain : float, default=1.0
        Gain (1/s) of the pull towards the rest posture in the null space.

    Attributes
    ----------
    lower_limits_, upper_limits_ : ndarray of shape (7,)
        Joint position limits (rad), from the URDF.
    max_joint_velocity_ : ndarray of shape (7,)
        Joint speed limits (rad/s), from the URDF.
    max_joint_force_ : ndarray of shape (7,)
        Joint torque limits (N m) of the velocity motors, from the URDF.
    down_orientation_ : ndarray of shape (4,)
        The gripper-down orientation held during control (quaternion x, y, z, w).

    Examples
    --------
    >>> from plyds_sklearn.sim import PandaArm
    >>> import numpy as np
    >>> with PandaArm() as arm:
    ...     error = arm.move_to([0.5, 0.0, 0.3])
    ...     position = arm.end_effector_position()
    >>> bool(error < 1e-5), bool(np.allclose(position, [0.5, 0.0, 0.3], atol=1e-5))
    (True, True)
    """

    def __init__(self, *, dt=1.0 / 240.0, orientation_gain=5.0, damping=0.02,
                 null_gain=1.0):
        if not (np.isfinite(dt) and 0 < dt <= 0.1):
            raise ValueError(f"dt must be in (0, 0.1] s; got {dt!r}.")
        self.dt = float(dt)
        self.orientation_gain = float(orientation_gain)
        self.damping = float(damping)
        self.null_gain = float(null_gain)
        self._p = _pybullet()
        pybullet_data = import_optional(
            "pybullet_data", extra="sim", caller="plyds_sklearn.sim"
        )
        self._client = self._p.connect(self._p.DIRECT)
        p, cid = self._p, self._client
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=cid)
        p.setTimeStep(self.dt, physicsClientId=cid)
        # the floor, for the camera only: it collides with nothing, so a policy
        # whose path dips below z = 0 is not stopped by it
        floor = p.loadURDF("plane.urdf", physicsClientId=cid)
        p.setCollisionFilterGroupMask(floor, -1, 0, 0, physicsClientId=cid)
        self._robot = p.loadURDF(
            "franka_panda/panda.urdf", useFixedBase=True, physicsClientId=cid,
        )
        info = [p.getJointInfo(self._robot, j, physicsClientId=cid)
                for j in range(_N_ARM_JOINTS)]
        self.lower_limits_ = np.array([i[8] for i in info])
        self.upper_limits_ = np.array([i[9] for i in info])
        self.max_joint_force_ = np.array([i[10] for i in info])
        self.max_joint_velocity_ = np.array([i[11] for i in info])
        self.reset_joints(_REST_POSTURE)
        self.down_orientation_ = _DOWN.copy()

    def add_ball(self, center, radius, rgba=(0.85, 0.2, 0.2, 0.6)):
        """Draw a ball in the scene (visual only: nothing collides with it).

        Obstacles are the policy's business (:mod:`plyds_sklearn.safety`);
        the ball shows them in :meth:`render`. A ball already drawn at the
        same place and size is not drawn twice.

        Parameters
        ----------
        center : array-like of shape (3,)
            World position (m).
        radius : float
            Radius (m).
        rgba : tuple of 4 floats, default=(0.85, 0.2, 0.2, 0.6)

        Returns
        -------
        body : int
            The pybullet body id.
        """
        key = (tuple(np.round(np.asarray(center, dtype=float), 9)), round(float(radius), 9))
        balls = self.__dict__.setdefault("_balls", {})
        if key not in balls:
            p, cid = self._p, self._client
            shape = p.createVisualShape(p.GEOM_SPHERE, radius=float(radius),
                                        rgbaColor=list(rgba), physicsClientId=cid)
            balls[key] = p.createMultiBody(baseMass=0, baseVisualShapeIndex=shape,
                                           basePosition=list(key[0]), physicsClientId=cid)
        return balls[key]

    # -- lifecycle -----------------------------------------------------------
    def close(self):
        """Disconnect the physics client (idempotent)."""
        if getattr(self, "_client", None) is not None:
            if self._p.isConnected(self._client):
                self._p.disconnect(self._client)
            self._client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: pybullet may be gone
            pass

    # -- state ---------------------------------------------------------------
    def joint_positions(self):
        """Positions of the seven arm joints.

        Returns
        -------
        q : ndarray of shape (7,)
            Joint angles (rad).
        """
        states = self._p.getJointStates(self._robot, range(_N_ARM_JOINTS),
                                        physicsClientId=self._client)
        return np.array([s[0] for s in states])

    def joint_velocities(self):
        """Velocities of the seven arm joints.

        Returns
        -------
        qdot : ndarray of shape (7,)
            Joint velocities (rad/s).
        """
        states = self._p.getJointStates(self._robot, range(_N_ARM_JOINTS),
                                        physicsClientId=self._client)
        return np.array([s[1] for s in states])

    def end_effector_position(self):
        """Position of the end effector.

        Returns
        -------
        position : ndarray of shape (3,)
            World (base) frame, m.
        """
        state = self._p.getLinkState(self._robot, _EE_LINK, computeForwardKinematics=1,
                                     physicsClientId=self._client)
        return np.asarray(state[4])

    def end_effector_velocity(self):
        """Linear velocity of the end effector.

        Returns
        -------
        velocity : ndarray of shape (3,)
            World frame, m/s.
        """
        state = self._p.getLinkState(self._robot, _EE_LINK, computeLinkVelocity=1,
                                     computeForwardKinematics=1,
                                     physicsClientId=self._client)
        return np.asarray(state[6])

    def end_effector_angular_velocity(self):
        """Angular velocity of the end effector.

        Returns
        -------
        angular_velocity : ndarray of shape (3,)
            World frame, rad/s: the orientation ``q`` turns as
            ``q(t + dt) ~ exp(W dt) * q(t)``.
        """
        state = self._p.getLinkState(self._robot, _EE_LINK, computeLinkVelocity=1,
                                     computeForwardKinematics=1,
                                     physicsClientId=self._client)
        return np.asarray(state[7])

    def end_effector_orientation(self):
        """Orientation of the end effector.

        Returns
        -------
        quaternion : ndarray of shape (4,)
            ``(x, y, z, w)``, world frame.
        """
        state = self._p.getLinkState(self._robot, _EE_LINK, computeForwardKinematics=1,
                                     physicsClientId=self._client)
        return np.asarray(state[5])

    def reset_joints(self, q):
        """Set the arm's joints to ``q`` at rest (no physics) and hold the fingers.

        Parameters
        ----------
        q : array-like of shape (7,)
            Joint angles (rad).
        """
        q = np.asarray(q, dtype=float)
        for j in range(_N_ARM_JOINTS):
            self._p.resetJointState(self._robot, j, q[j], 0.0, physicsClientId=self._client)
        for j in _FINGER_JOINTS:
            self._p.resetJointState(self._robot, j, _FINGER_OPENING, 0.0,
                                    physicsClientId=self._client)
        self._p.setJointMotorControlArray(
            self._robot, list(_FINGER_JOINTS), self._p.POSITION_CONTROL,
            targetPositions=[_FINGER_OPENING] * len(_FINGER_JOINTS),
            physicsClientId=self._client,
        )
        self._p.setJointMotorControlArray(
            self._robot, list(range(_N_ARM_JOINTS)), self._p.VELOCITY_CONTROL,
            targetVelocities=np.zeros(_N_ARM_JOINTS), forces=self.max_joint_force_,
            physicsClientId=self._client,
        )

    def move_to(self, position, orientation=None, *, max_error=1e-5, max_iter=100,
                max_angle_error=1e-3):
        """Place the end effector at ``position`` (and ``orientation``) by inverse kinematics.

        The joints are set directly (no physics): PyBullet's IK from the rest
        posture gives a first guess, which Gauss-Newton steps on the position
        and orientation errors (with the controller's damped least squares
        and joint limits) refine until the position error is below
        ``max_error`` and the orientation error below ``max_angle_error``.

        Parameters
        ----------
        position : array-like of shape (3,)
            Target position (m) in the world frame.
        orientation : array-like of shape (4,), default=None
            Target orientation, a unit quaternion ``(x, y, z, w)`` in the
            world frame (``q`` and ``-q`` are the same); ``None`` is the
            gripper pointing down (:attr:`down_orientation_`).
        max_error : float, default=1e-5
            Accepted position error (m).
        max_iter : int, default=100
            Refinement steps before giving up.
        max_angle_error : float, default=1e-3
            Accepted orientation error (rad).

        Returns
        -------
        error : float
            Final position error (m).

        Raises
        ------
        ValueError
            If the pose cannot be reached within ``max_error`` and
            ``max_angle_error`` (outside the arm's workspace, or an
            orientation the wrist cannot take there), or ``orientation`` is
            not a unit quaternion.
        """
        position = np.asarray(position, dtype=float)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise ValueError(f"position must be 3 finite coordinates; got {position!r}.")
        if orientation is None:
            desired = self.down_orientation_
        else:
            desired = np.asarray(orientation, dtype=float)
            if (desired.shape != (4,) or not np.all(np.isfinite(desired))
                    or abs(np.linalg.norm(desired) - 1.0) > 1e-6):
                raise ValueError("orientation must be a unit quaternion (x, y, z, w); "
                                 f"got {orientation!r}.")
            desired = desired / np.linalg.norm(desired)
        self.reset_joints(_REST_POSTURE)
        n_fingers = len(_FINGER_JOINTS)
        guess = self._p.calculateInverseKinematics(
            self._robot, _EE_LINK, position.tolist(), desired.tolist(),
            lowerLimits=list(self.lower_limits_) + [0.0] * n_fingers,
            upperLimits=list(self.upper_limits_) + [_FINGER_TRAVEL] * n_fingers,
            jointRanges=list(self.upper_limits_ - self.lower_limits_)
            + [_FINGER_TRAVEL] * n_fingers,
            restPoses=list(_REST_POSTURE) + [_FINGER_OPENING] * n_fingers,
            maxNumIterations=100, physicsClientId=self._client,
        )
        q = np.clip(np.asarray(guess[:_N_ARM_JOINTS]), self.lower_limits_, self.upper_limits_)
        unlimited = np.full(_N_ARM_JOINTS, np.inf)
        error = angle = np.inf
        for _ in range(max_iter):
            self.reset_joints(q)
            offset = position - self.end_effector_position()
            error = float(np.linalg.norm(offset))
            twist = np.concatenate([offset, orientation_error(
                self.end_effector_orientation(), desired)])
            angle = float(np.linalg.norm(twist[3:]))
            if error < max_error and angle < max_angle_error:
                return error
            q = q + joint_velocity_command(
                self._jacobian(q), twist, q, lower=self.lower_limits_,
                upper=self.upper_limits_, max_velocity=unlimited, rest=_REST_POSTURE,
                damping=1e-3, null_gain=0.1, limit_margin=0.0,
            )
            q = np.clip(q, self.lower_limits_, self.upper_limits_)
        if orientation is None:
            raise ValueError(
                f"the arm cannot reach {position.round(4).tolist()} m with the gripper "
                f"down (position error {error:.3g} m after {max_iter} steps): outside "
                "its workspace."
            )
        raise ValueError(
            f"the arm cannot reach {position.round(4).tolist()} m with orientation "
            f"{desired.round(4).tolist()} (position error {error:.3g} m, orientation "
            f"error {np.degrees(angle):.3g} degrees after {max_iter} steps): outside "
            "its workspace, or beyond the wrist's joint limits there."
        )

    def render(self, *, width=320, height=240, target=(0.5, 0.0, 0.3), distance=1.4,
               yaw=50.0, pitch=-30.0):
        """A camera image of the arm from PyBullet's software renderer (headless).

        Parameters
        ----------
        width, height : int, default=320, 240
            Image size (pixels).
        target : array-like of shape (3,), default=(0.5, 0.0, 0.3)
            Point the camera looks at (m).
        distance, yaw, pitch : float, default=1.4, 50.0, -30.0
            Camera distance (m) and angles (degrees) around ``target``.

        Returns
        -------
        image : ndarray of shape (height, width, 3), dtype uint8
            RGB pixels.
        """
        p = self._p
        view = p.computeViewMatrixFromYawPitchRoll(
            list(target), distance, yaw, pitch, 0.0, 2, physicsClientId=self._client
        )
        projection = p.computeProjectionMatrixFOV(
            60.0, width / height, 0.05, 5.0, physicsClientId=self._client
        )
        _, _, rgba, _, _ = p.getCameraImage(
            int(width), int(height), view, projection, renderer=p.ER_TINY_RENDERER,
            physicsClientId=self._client,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(int(height), int(width), 4)[..., :3]

    # -- control ---------------------------------------------------------------
    def _jacobian(self, q):
        p = self._p
        # pybullet wants every movable joint: the arm's, then the fingers'
        positions = list(q) + [_FINGER_OPENING] * len(_FINGER_JOINTS)
        zeros = [0.0] * len(positions)
        linear, angular = p.calculateJacobian(
            self._robot, _EE_LINK, [0.0, 0.0, 0.0], positions, zeros, zeros,
            physicsClientId=self._client,
        )
        return np.vstack([np.asarray(linear)[:, :_N_ARM_JOINTS],
                          np.asarray(angular)[:, :_N_ARM_JOINTS]])

    def step(self, velocity, angular_velocity=None):
        """Drive the end effector at ``velocity`` for one time step.

        Parameters
        ----------
        velocity : array-like of shape (3,)
            Commanded linear velocity (m/s) of the end effector.
        angular_velocity : array-like of shape (3,), default=None
            Commanded angular velocity (rad/s, world frame), the twist's
            angular part as is. ``None`` holds the gripper pointing down (the
            angular part is ``orientation_gain`` times the orientation error
            to :attr:`down_orientation_`).

        Returns
        -------
        qdot : ndarray of shape (7,)
            The joint velocities commanded to the motors (rad/s), after the
            limits.
        """
        q = self.joint_positions()
        if angular_velocity is None:
            angular = self.orientation_gain * orientation_error(
                self.end_effector_orientation(), self.down_orientation_
            )
        else:
            angular = np.asarray(angular_velocity, dtype=float)
            if angular.shape != (3,):
                raise ValueError("angular_velocity must have 3 components (rad/s); got "
                                 f"shape {angular.shape}.")
        twist = np.concatenate([np.asarray(velocity, dtype=float), angular])
        qdot = joint_velocity_command(
            self._jacobian(q), twist, q, lower=self.lower_limits_,
            upper=self.upper_limits_, max_velocity=self.max_joint_velocity_,
            rest=_REST_POSTURE, damping=self.damping, null_gain=self.null_gain,
        )
        self._p.setJointMotorControlArray(
            self._robot, list(range(_N_ARM_JOINTS)), self._p.VELOCITY_CONTROL,
            targetVelocities=qdot, forces=self.max_joint_force_,
            physicsClientId=self._client,
        )
        self._p.stepSimulation(physicsClientId=self._client)
        return qdot
