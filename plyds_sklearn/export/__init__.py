"""Export of fitted policies for a controller: C99 headers.

:func:`to_c` writes a fitted :class:`~plyds_sklearn.PolynomialDSRegressor`
(or its CV variant), :class:`~plyds_sklearn.LPVDSRegressor` or
:class:`~plyds_sklearn.SEDSRegressor` as a header-only C99 file with
``<prefix>_velocity`` and ``<prefix>_lyapunov`` (the numeric part is in
:mod:`plyds_sklearn.export._c`). For a numpy controller, and to carry the
proof exactly, see ``to_dict()``.
"""

import re
from pathlib import Path

import numpy as np

from .._polynomial_base import _BasePolynomialDS
from .._version import __version__
from ..baselines import LPVDSRegressor, SEDSRegressor
from ..utils._sklearn import check_is_fitted
from ._c import mixture_c_source, polynomial_c_source

__all__ = ["to_c"]

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def to_c(model, path=None, *, prefix="plyds", max_speed=None):
    """Write a fitted policy as a header-only C99 file.

    The header defines ``void <prefix>_velocity(const double *x, double
    *xdot)`` and ``double <prefix>_lyapunov(const double *x)`` in the training
    data's units, with the attractor, the per-axis scaling and the optional
    speed limit baked in; it needs ``<math.h>`` only and allocates nothing.
    The coefficients are printed so that they read back as the same doubles:
    the compiled code agrees with ``predict`` to rounding (tested to
    ``1e-10`` of the largest velocity on 10 000 states). The certificate is
    not re-proved in C: re-prove the model (``verify_certificate``, or
    ``python -m plyds_sklearn.verify`` on its ``to_dict()`` JSON) and export
    that model.

    Parameters
    ----------
    model : fitted estimator
        :class:`~plyds_sklearn.PolynomialDSRegressor`,
        :class:`~plyds_sklearn.PolynomialDSRegressorCV`,
        :class:`~plyds_sklearn.LPVDSRegressor` or
        :class:`~plyds_sklearn.SEDSRegressor`.
    path : str or path-like, default=None
        Where to write the header; ``None`` only returns it.
    prefix : str, default="plyds"
        A C identifier, the prefix of every name the header defines (use
        one per policy to include several in one program).
    max_speed : float, default=None
        Speed limit of ``<prefix>_velocity``: ``xdot * min(1, max_speed /
        |xdot|)`` (orbits and the Lyapunov decrease are kept; see
        ``velocity_function``). ``None``: none.

    Returns
    -------
    source : str
        The header's text.

    Raises
    ------
    TypeError
        For an estimator that has no C export.
    ValueError
        For a prefix that is not a C identifier or a bad ``max_speed``.

    Examples
    --------
    >>> from plyds_sklearn import PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> from plyds_sklearn.export import to_c
    >>> sine = load_lasa("Sine")
    >>> model = PolynomialDSRegressor(alpha=2, beta=1).fit(sine.data, sine.target)
    >>> source = to_c(model, prefix="sine")
    >>> "void sine_velocity(const double *x, double *xdot)" in source
    True
    """
    if not isinstance(prefix, str) or not _IDENTIFIER.match(prefix):
        raise ValueError(f"prefix must be a C identifier; got {prefix!r}.")
    if max_speed is not None and not (np.isfinite(max_speed) and max_speed > 0):
        raise ValueError(f"max_speed must be positive and finite or None; got {max_speed!r}.")
    if not isinstance(model, (_BasePolynomialDS, LPVDSRegressor, SEDSRegressor)):
        raise TypeError(
            f"to_c exports PolynomialDSRegressor(CV), LPVDSRegressor and SEDSRegressor; "
            f"got {type(model).__name__}.")
    check_is_fitted(model)
    certificate = model.certificate_
    description = (
        f"{type(model).__name__}, plyds-sklearn {__version__}; certificate "
        f"{'verified' if certificate.verified else 'NOT verified'}"
        f" ({certificate.proof} proof).")
    if isinstance(model, _BasePolynomialDS):
        description += (f"\nalpha={model.alpha_}, beta={model.beta_}: f of degree "
                        f"{2 * model.alpha_ - 1}, V of degree {2 * model.beta_}.")
        source = polynomial_c_source(
            prefix=prefix, attractor=model.attractor_, axis_scale=model.axis_scale_,
            field_exponents=model.field_exponents_, coef=model.coef_,
            lyapunov_exponents=model.lyapunov_.exponents,
            lyapunov_gram=model.lyapunov_.gram, max_speed=max_speed,
            description=description)
    else:
        P = (model.lyapunov_matrix_ if isinstance(model, LPVDSRegressor)
             else np.eye(model.n_features_in_))
        description += f"\n{len(model.priors_)} linear systems blended by a Gaussian mixture."
        source = mixture_c_source(
            prefix=prefix, attractor=model.attractor_, scale=model.scale_,
            priors=model.priors_, means=model.means_,
            chols=np.linalg.cholesky(model.covariances_), A=model.A_, P=P,
            max_speed=max_speed, description=description)
    if path is not None:
        Path(path).write_text(source)
    return source
