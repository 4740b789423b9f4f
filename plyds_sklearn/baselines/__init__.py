"""Baseline motion learners with the same API as PolynomialDSRegressor.

- :class:`SEDSRegressor`: Gaussian mixture of linear systems, ``V = |x|^2``.
- :class:`LPVDSRegressor`: LPV-DS with a learned quadratic Lyapunov function.
- :class:`BCRegressor`: behavioural cloning with an MLP (no stability).
- :class:`PolynomialLSRegressor`: the PLYDS monomials by plain least squares
  (no stability; the ablation).
"""

from ._bc import BCRegressor
from ._lpvds import LPVDSRegressor
from ._polynomial_ls import PolynomialLSRegressor
from ._seds import SEDSRegressor

__all__ = ["BCRegressor", "LPVDSRegressor", "PolynomialLSRegressor", "SEDSRegressor"]
