"""Orientation and full-pose policies: unit quaternions, certified in the tangent space.

Conventions: quaternions are scalar-last ``(x, y, z, w)`` as scipy's
:class:`~scipy.spatial.transform.Rotation`; angular velocities ``W`` are in
the world frame (rad/s), ``q(t + dt) ~ exp(W dt) * q(t)``; ``q`` and ``-q``
are the same orientation.
"""

from ._quaternion import (
    angular_velocities,
    average_orientation,
    geodesic_angle,
    make_continuous,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_multiply,
)
from ._pose_ds import PoseDSRegressor
from ._quaternion_ds import QuaternionDSRegressor

__all__ = [
    "PoseDSRegressor",
    "QuaternionDSRegressor",
    "angular_velocities",
    "average_orientation",
    "geodesic_angle",
    "make_continuous",
    "quaternion_conjugate",
    "quaternion_exp",
    "quaternion_log",
    "quaternion_multiply",
]
