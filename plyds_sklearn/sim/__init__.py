"""Robot simulation: run fitted policies on a simulated Franka Panda arm.

Position policies drive the end effector with the gripper held down;
full-pose policies (position and unit quaternion in, linear and world-frame
angular velocity out, :mod:`plyds_sklearn.orientation`) drive its
orientation too.

Needs pybullet (``pip install 'plyds-sklearn[sim]'``). This module imports
without it; creating a :class:`PandaArm` raises an ImportError naming the
extra.
"""

from ._control import joint_velocity_command, orientation_error
from ._panda import PandaArm
from ._policy import ArmRollout, Push, run_policy
from ._workspace import LASA_SCALE, TaskSpaceMap

__all__ = [
    "ArmRollout",
    "LASA_SCALE",
    "PandaArm",
    "Push",
    "TaskSpaceMap",
    "joint_velocity_command",
    "orientation_error",
    "run_policy",
]
