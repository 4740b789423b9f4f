"""Re-check a fitted estimator's stability proof from its coefficients alone."""

import numpy as np

from ._core._sos import decrease_structure, unverified_certificate
from ._core._sos import check_decrease_certificate
from .utils._sklearn import check_is_fitted

__all__ = ["verify_certificate", "verify_polynomial_certificate"]


def _failed(message, exponents):
    return unverified_certificate("not verified: " + message, gram_exponents=exponents)


def verify_polynomial_certificate(estimator):
    """The check of :func:`verify_certificate` for a fitted polynomial
    estimator (``field_exponents_``, ``coef_``, ``lyapunov_``, ``certificate_``)."""
    field = np.asarray(estimator.field_exponents_)
    basis = np.asarray(estimator.lyapunov_.exponents)
    n_dims = field.shape[1]
    alpha = int(field.sum(axis=1).max()) // 2
    beta = int(basis.sum(axis=1).max())
    structure = decrease_structure(n_dims, alpha, beta)
    # the proof needs the full bases: every monomial of degree 1..2*alpha in
    # f (none of degree 0, so f(0) = 0) and of degree 1..beta in V
    if not (np.array_equal(field, structure.field_exponents)
            and np.array_equal(basis, structure.lyapunov_exponents)):
        return _failed("the monomial bases are not the full bases of a polynomial "
                       f"field of degree {2 * alpha} and a Lyapunov function of "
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
    return check_decrease_certificate(structure, Q, coef, gram, eps=estimator.certificate_.eps)


def verify_certificate(estimator):
    """Re-check the stability certificate of a fitted estimator, in numpy.

    Nothing of the fit is trusted but the model itself: for
    :class:`PolynomialDSRegressor` (and its CV variant) the field's
    coefficients, the Lyapunov Gram matrix ``Q`` and the decrease Gram matrix
    ``G``. The polynomial identity ``-(grad V . f) = w^T G w`` is rebuilt
    coefficient by coefficient from the coefficients, the mismatch is
    projected out of ``G``, and ``Q`` and the repaired ``G`` must be positive
    definite (:func:`plyds_sklearn._core._sos.check_decrease_certificate`). A model whose
    coefficients were edited afterwards is verified only if the edited field
    is still provably stable with these ``V`` and ``G``. For
    :class:`SEDSRegressor` (``P = I``) and :class:`LPVDSRegressor` (learned
    ``P``), ``P A_k + A_k^T P`` must be negative definite for every linear
    system of the mixture.

    Parameters
    ----------
    estimator : fitted estimator
        A fitted (or unpickled) ``PolynomialDSRegressor``,
        ``PolynomialDSRegressorCV``, ``SEDSRegressor`` or ``LPVDSRegressor``.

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
    return verify()
