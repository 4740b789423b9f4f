"""Baseline motion learners with the same API as PolynomialDSRegressor.

- :class:`SEDSRegressor`: Gaussian mixture of linear systems, ``V = |x|^2``.
- :class:`LPVDSRegressor`: LPV-DS with a learned quadratic Lyapunov function.
- :class:`BCRegressor`: behavioural cloning with an MLP (no stability).
"""

from ._bc import BCRegressor
from ._lpvds import LPVDSRegressor
from ._seds import SEDSRegressor

__all__ = ["BCRegressor", "LPVDSRegressor", "SEDSRegressor"]
