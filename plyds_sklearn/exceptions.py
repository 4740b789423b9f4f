"""Exceptions and warnings of plyds-sklearn."""

__all__ = ["CertificateError"]


class CertificateError(RuntimeError):
    """A fit could not prove that its dynamical system is globally stable.

    Raised by ``fit`` when the Lyapunov certificate of the fitted field does
    not verify (or no solve succeeded). The message says which check failed
    and what to try next.

    Examples
    --------
    >>> from plyds_sklearn import CertificateError, PolynomialDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> sine = load_lasa("Sine")
    >>> try:
    ...     model = PolynomialDSRegressor().fit(sine.data, sine.target)
    ... except CertificateError as exc:  # no certificate: no model to use
    ...     print(exc)
    >>> model.certificate_.verified
    True
    """
