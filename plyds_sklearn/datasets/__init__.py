"""Demonstration datasets in the package's (X, y, groups) format."""

from ._lasa import lasa_motion_names, load_lasa

__all__ = ["lasa_motion_names", "load_lasa"]
