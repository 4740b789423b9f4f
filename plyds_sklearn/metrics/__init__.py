"""Metrics of motion-policy evaluation (DESIGN, section 4)."""

from ._scores import paper_mse

__all__ = ["paper_mse"]
