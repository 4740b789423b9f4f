"""Demonstration datasets in the package's (X, y, groups) format."""

from ._lasa import lasa_motion_names, load_lasa
from ._manipulation import make_manipulation_demos, manipulation_task_names
from ._pose import make_pose_demos, pose_task_names

__all__ = [
    "lasa_motion_names",
    "load_lasa",
    "make_manipulation_demos",
    "make_pose_demos",
    "manipulation_task_names",
    "pose_task_names",
]
