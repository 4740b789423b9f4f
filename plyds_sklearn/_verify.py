"""Re-check a fitted estimator's stability proof from its coefficients alone."""

import numpy as np

from ._core._exact import exact_decrease_certificate
from ._core._sos import (
    check_decrease_certificate,
    decrease_structure,
    half_degree_of_field,
    unverified_certificate,
)
from .utils._sklearn import check_is_fitted

__all__ = ["verify_certificate", "verify_polynomial_certificate"]


def _failed(message, exponents):
    return unverified_certificate("not verified: " + message, gram_exponents=exponents)


def verify_polynomial_certificate(estimator, *, exact=True):
    """The check of :func:`verify_certificate` for a fitted polynomial
    estimator (``field_exponents_``, ``coef_``, ``lyapunov_``, ``certificate_``)."""
    field = np.asarray(estimator.field_exponents_)
    basis = np.asarray(estimator.lyapunov_.exponents)
    n_dims = field.shape[1]
    alpha = half_degree_of_field(field)
    beta = int(basis.sum(axis=1).max())
    # the stored degree, odd or not: a field of even degree (an export of an
    # older version) leaves top-degree monomials that must be exactly zero
    degree = int(field.sum(axis=1).max())
    structure = decrease_structure(n_dims, alpha, beta, top_degree=degree)
    # the proof needs the full bases: every monomial of degree 1..2*alpha - 1
    # in f (none of degree 0, so f(0) = 0) and of degree 1..beta in V
    if not (np.array_equal(field, structure.field_exponents)
            and np.array_equal(basis, structure.lyapunov_exponents)):
        return _failed("the monomial bases are not the full bases of a polynomial "
                       f"field of degree {degree} and a Lyapunov function of "
                       f"degree {2 * beta}", structure.gram_exponents)
    gram = np.asarray(estimator.certificate_.gram, dtype=float)
    if gram.shape != (len(structure.gram_exponents),) * 2:
        return _failed(f"the decrease Gram matrix has shape {gram.shape}, expected "
                       f"{(len(structure.gram_exponents),) * 2}", structure.gram_exponents)
    coef = np.asarray(estimator.coef_, dtype=float)
    Q = np.asarray(estimator.lyapunov_.gram, dtype=float)
    if not (np.all(np.isfinite(coef)) and np.all(np.isfinite(Q)) and np.all(np.isfinite(gram))):
        return _failed("non-finite coefficients", structure.gram_exponents)
    if not (np.array_equal(Q, Q.T) and np.array_equal(gram, gram.T)):
        return _failed("a Gram matrix is not symmetric", structure.gram_exponents)
    eps = estimator.certificate_.eps
    if exact:
        return exact_decrease_certificate(structure, Q, coef, gram, eps=eps)
    return check_decrease_certificate(structure, Q, coef, gram, eps=eps)


def verify_certificate(estimator, *, exact=True):
    """Re-check the stability certificate of a fitted estimator.

    Nothing of the fit is trusted but the model itself: for
    :class:`PolynomialDSRegressor` (and its CV variant) the field's
    coefficients, the Lyapunov Gram matrix ``Q`` and the decrease Gram matrix
    ``G``. The polynomial identity ``-(grad V . f) = w^T G w`` is rebuilt
    coefficient by coefficient from the coefficients, the mismatch is
    projected out of ``G``, and ``Q`` and the repaired ``G`` must be positive
    definite. A model whose coefficients were edited afterwards is verified
    only if the edited field is still provably stable with these ``V`` and
    ``G``. For :class:`SEDSRegressor` (``P = I``) and :class:`LPVDSRegressor`
    (learned ``P``), ``P`` must be positive definite and ``P A_k + A_k^T P``
    negative definite for every linear system of the mixture.

    With ``exact=True`` (the default, and what ``fit`` does) every step is
    done in rational arithmetic on the stored floats, with no tolerance
    anywhere (:func:`plyds_sklearn._core._exact.exact_decrease_certificate`):
    a verified certificate then proves global asymptotic stability of the
    polynomial with exactly these coefficients. ``exact=False`` is the
    floating-point check with a relative tolerance of ``1e-9``
    (:func:`plyds_sklearn._core._sos.check_decrease_certificate`). The
    certificate's ``proof`` says which was done.

    Parameters
    ----------
    estimator : fitted estimator
        A fitted (or unpickled) ``PolynomialDSRegressor``,
        ``PolynomialDSRegressorCV``, ``SEDSRegressor`` or ``LPVDSRegressor``.
    exact : bool, default=True
        Prove in exact arithmetic (milliseconds) or check in floating point.

    Returns
    -------
    certificate : Certificate or QuadraticCertificate
        A new certificate; ``verified`` says whether the proof holds.

    Raises
    ------
    TypeError
        The estimator has no stability certificate (behavioural cloning, the
        unconstrained polynomial).

    Examples
    --------
    >>> import pickle
    >>> from plyds_sklearn import PolynomialDSRegressor, verify_certificate
    >>> from plyds_sklearn.datasets import load_lasa
    >>> sine = load_lasa("Sine")
    >>> model = PolynomialDSRegressor(alpha=2, beta=1).fit(sine.data, sine.target)
    >>> verify_certificate(pickle.loads(pickle.dumps(model))).verified
    True
    >>> model.coef_[0, 0] += 100.0  # f now pushes away from the target along x
    >>> verify_certificate(model).verified
    False
    """
    check_is_fitted(estimator)
    verify = getattr(estimator, "_verify_certificate", None)
    if verify is None:
        raise TypeError(
            f"{type(estimator).__name__} has no stability certificate to verify; "
            "certified estimators are PolynomialDSRegressor(CV), SEDSRegressor and "
            "LPVDSRegressor."
        )
    return verify(exact=exact)
