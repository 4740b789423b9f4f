"""Exceptions and warnings of plyds-sklearn."""

__all__ = ["CertificateError", "DemonstrationWarning"]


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


class DemonstrationWarning(UserWarning):
    """The demonstrations disagree with the attractor or with themselves.

    Warned by ``fit`` (:func:`~plyds_sklearn._core._targets.demonstration_warnings`):
    no sample near the attractor or no slowing down there, demonstrations at
    rest elsewhere, or velocities whose time scale differs from axis to axis
    (a per-axis scaler in front of the estimator). A subclass of
    ``UserWarning``, so that it can be filtered on its own.
    """
