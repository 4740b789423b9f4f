"""Plots of learned fields and arm rollouts (needs the ``plot`` extra: matplotlib)."""

from ._arm import plot_arm_paths
from ._fields import plot_field

__all__ = ["plot_arm_paths", "plot_field"]
