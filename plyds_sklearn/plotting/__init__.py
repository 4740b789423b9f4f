"""Plots of learned fields, arm rollouts and orientation paths (needs the ``plot``
extra: matplotlib)."""

from ._arm import plot_arm_paths
from ._fields import plot_field
from ._orientation import plot_orientation_paths

__all__ = ["plot_arm_paths", "plot_field", "plot_orientation_paths"]
