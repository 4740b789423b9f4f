"""Plots of learned fields (needs the ``plot`` extra: matplotlib)."""

from ._fields import plot_field

__all__ = ["plot_field"]
