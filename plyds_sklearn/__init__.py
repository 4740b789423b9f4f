"""plyds-sklearn: motion policies learned from demonstrations, with a proof of stability.

The estimators fit a velocity field ``xdot = f(x)`` to demonstrated positions
and velocities and follow scikit-learn's API (``fit`` / ``predict`` /
``score``, ``get_params`` / ``set_params``, pipelines and model selection).
:class:`PolynomialDSRegressor` proves inside ``fit`` that every trajectory
converges to the attractor; the baselines :class:`SEDSRegressor` and
:class:`LPVDSRegressor` are stable by their own quadratic certificates, and
:class:`BCRegressor` (behavioural cloning) and :class:`PolynomialLSRegressor`
(the same polynomial without the constraint) have no stability guarantee.

Loaders live in :mod:`plyds_sklearn.datasets` and plots in
:mod:`plyds_sklearn.plotting`; neither is imported here, so ``import
plyds_sklearn`` stays fast and quiet.
"""

from ._mixture import QuadraticCertificate
from ._polynomial_ds import PolynomialDSRegressor, PolynomialLyapunov
from ._polynomial_ds_cv import PolynomialDSRegressorCV
from ._core._sos import Certificate
from .baselines import BCRegressor, LPVDSRegressor, PolynomialLSRegressor, SEDSRegressor
from .exceptions import CertificateError, DemonstrationWarning
from ._verify import verify_certificate

from ._version import __version__

__all__ = [
    "BCRegressor",
    "Certificate",
    "CertificateError",
    "DemonstrationWarning",
    "LPVDSRegressor",
    "PolynomialDSRegressor",
    "PolynomialDSRegressorCV",
    "PolynomialLSRegressor",
    "PolynomialLyapunov",
    "QuadraticCertificate",
    "SEDSRegressor",
    "__version__",
    "verify_certificate",
]
