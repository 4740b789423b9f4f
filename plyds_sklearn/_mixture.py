"""Gaussian mixtures of linear systems and their quadratic certificates.

SEDS and LPV-DS both predict, in normalised coordinates (attractor at 0),

    f(z) = sum_k h_k(z) A_k z,   h_k(z) = pi_k N(z; mu_k, S_k) / sum_j pi_j N(z; mu_j, S_j),

which converges to 0 whenever ``V(z) = z^T P z`` with ``P > 0`` and
``P A_k + A_k^T P < 0`` for every ``k``: then
``Vdot = sum_k h_k z^T (P A_k + A_k^T P) z <= max_k lambda_max(...) |z|^2``.
SEDS uses ``P = I``; LPV-DS learns ``P``.

Covariances are handled through lower Cholesky factors ``S = L L^T``.
"""

from dataclasses import dataclass

import numpy as np
from scipy.special import logsumexp
from sklearn.mixture import GaussianMixture

from ._core._exact import exact_quadratic_check
from ._core._sos import decay_time

__all__ = [
    "QuadraticCertificate",
    "gaussian_log_density",
    "gaussian_log_density_gradients",
    "mixture_weights",
    "mixture_linear_velocity",
    "LinearMixtureFieldMixin",
    "resolve_n_components",
    "single_point_mixture_velocity",
    "select_n_components",
    "verify_quadratic_certificate",
]

_LOG_2PI = np.log(2 * np.pi)


def select_n_components(data, max_components, *, random_state=None):
    """Number of Gaussian components with the lowest BIC (1..max_components)."""
    max_components = int(min(max_components, max(1, data.shape[0] // 10)))
    bics = [
        GaussianMixture(k, covariance_type="full", random_state=random_state, reg_covar=1e-6)
        .fit(data)
        .bic(data)
        for k in range(1, max_components + 1)
    ]
    return int(np.argmin(bics)) + 1


def resolve_n_components(n_components, data, max_components, *, random_state=None):
    """``n_components`` itself, or by BIC when it is ``"auto"``; checked against the data."""
    if n_components == "auto":
        return select_n_components(data, max_components, random_state=random_state)
    if n_components > data.shape[0]:
        raise ValueError(
            f"n_components={n_components} exceeds the number of samples ({data.shape[0]})."
        )
    return n_components


def gaussian_log_density(D, chol):
    """``log N(d; 0, L_k L_k^T)`` for a batch of components.

    Parameters
    ----------
    D : ndarray of shape (n_components, n_points, n_dims)
        Deviations from each component's mean.
    chol : ndarray of shape (n_components, n_dims, n_dims)
        Lower Cholesky factors ``L_k`` of the covariances.

    Returns
    -------
    log_density : ndarray of shape (n_points, n_components)
    """
    inverse = np.linalg.inv(chol)
    Y = D @ np.transpose(inverse, (0, 2, 1))
    log_det = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)
    return (-0.5 * (np.sum(Y**2, axis=2) + log_det[:, None] + D.shape[2] * _LOG_2PI)).T


def gaussian_log_density_gradients(D, chol, weights):
    """Gradients of ``sum_s weights[s, k] log N(d_ks; 0, L_k L_k^T)``, per component.

    Parameters
    ----------
    D : ndarray of shape (n_components, n_points, n_dims)
    chol : ndarray of shape (n_components, n_dims, n_dims)
    weights : ndarray of shape (n_points, n_components)

    Returns
    -------
    grad_deviation : ndarray of shape (n_components, n_points, n_dims)
        ``-weights[s, k] S_k^-1 d_ks`` (minus the gradient wrt the means).
    grad_chol : ndarray of shape (n_components, n_dims, n_dims)
        Gradients wrt the lower factors ``L_k`` (lower triangles).
    """
    inverse = np.linalg.inv(chol)
    precision = np.transpose(inverse, (0, 2, 1)) @ inverse
    precision_D = D @ precision
    weighted = precision_D * weights.T[:, :, None]
    grad_cov = 0.5 * np.transpose(weighted, (0, 2, 1)) @ precision_D
    grad_cov -= 0.5 * weights.sum(axis=0)[:, None, None] * precision
    return -weighted, np.tril(2.0 * grad_cov @ chol)


def mixture_weights(Z, priors, means, chols):
    """Activations ``h_k(z)`` of the mixture at every point, shape (n_points, K)."""
    log_joint = np.log(priors) + gaussian_log_density(Z[None] - means[:, None], chols)
    return np.exp(log_joint - logsumexp(log_joint, axis=1, keepdims=True))


def mixture_linear_velocity(Z, priors, means, chols, A):
    """``f(z) = sum_k h_k(z) A_k z`` at every row of ``Z``."""
    h = mixture_weights(Z, priors, means, chols)
    return np.sum(h.T[:, :, None] * (Z @ np.transpose(A, (0, 2, 1))), axis=0)


def single_point_mixture_velocity(priors, means, chols, A):
    """A fast ``z -> f(z)`` of :func:`mixture_linear_velocity` for one point.

    The inverse Cholesky factors and the components' log normalisers are
    computed once here; the returned function evaluates the activations and
    the blend for ``z`` of shape (n_dims,) with a handful of small array
    operations (a control loop's step).

    Examples
    --------
    >>> import numpy as np
    >>> priors, means = np.array([0.5, 0.5]), np.array([[1.0, 0.0], [-1.0, 0.0]])
    >>> chols, A = np.stack([np.eye(2)] * 2), np.stack([-np.eye(2), -2 * np.eye(2)])
    >>> z = np.array([0.3, -0.2])
    >>> one = single_point_mixture_velocity(priors, means, chols, A)
    >>> bool(np.allclose(one(z), mixture_linear_velocity(z[None], priors, means, chols, A)[0]))
    True
    """
    inverse = np.linalg.inv(chols)
    n_components, n_dims = means.shape
    log_det = 2.0 * np.sum(np.log(np.diagonal(chols, axis1=1, axis2=2)), axis=1)
    log_weight = np.log(priors) - 0.5 * (log_det + n_dims * _LOG_2PI)
    blend = np.asarray(A, dtype=float).reshape(n_components, n_dims * n_dims)

    def velocity(z):
        Y = np.einsum("kij,kj->ki", inverse, z - means)
        log_joint = log_weight - 0.5 * np.einsum("ki,ki->k", Y, Y)
        h = np.exp(log_joint - log_joint.max())
        return ((h / h.sum()) @ blend).reshape(n_dims, n_dims) @ z

    return velocity


class LinearMixtureFieldMixin:
    """The field of SEDS and LPV-DS, from the fitted ``priors_``, ``means_``,
    ``covariances_`` and ``A_`` (normalised coordinates, attractor at 0)."""

    def _normalised_velocity(self, Z):
        chols = np.linalg.cholesky(self.covariances_)
        return mixture_linear_velocity(Z, self.priors_, self.means_, chols, self.A_)

    def _one_state_frame(self):
        offset, unit, _ = self._rollout_frame()
        one = single_point_mixture_velocity(self.priors_, self.means_,
                                            np.linalg.cholesky(self.covariances_), self.A_)
        return offset, unit, one


@dataclass(frozen=True)
class QuadraticCertificate:
    """A checked proof that ``V(z) = z^T P z`` decreases along a mixture of linear systems.

    Attributes
    ----------
    verified : bool
        True when ``P`` is positive definite and every ``P A_k + A_k^T P`` is
        negative definite (all checked in numpy after the fit).
    lyapunov_matrix : ndarray of shape (n_dims, n_dims)
        ``P`` (normalised coordinates).
    lyapunov_min_eigenvalue : float
        Smallest eigenvalue of ``P``.
    max_eigenvalues : ndarray of shape (n_components,)
        Largest eigenvalue of ``P A_k + A_k^T P`` for each component.
    decrease_rate : float
        ``-max(max_eigenvalues)``: ``Vdot(z) <= -decrease_rate |z|^2``.
    message : str
    proof : {"exact", "floating-point", "none"}, default="floating-point"
        ``"exact"``: ``P > 0`` and every ``P A_k + A_k^T P < 0`` decided in
        rational arithmetic on the stored floats
        (:func:`~plyds_sklearn._core._exact.exact_quadratic_check`);
        ``"floating-point"``: eigenvalues against a relative tolerance.
    decay_rate : float, default=0.0
        A proved ``gamma`` with ``Vdot <= -gamma V`` (exact proofs only).

    Examples
    --------
    >>> from plyds_sklearn import LPVDSRegressor
    >>> from plyds_sklearn.datasets import load_lasa
    >>> sine = load_lasa("Sine")
    >>> model = LPVDSRegressor(n_components=3, random_state=0).fit(sine.data, sine.target)
    >>> model.certificate_.verified, bool(model.certificate_.decrease_rate > 0)
    (True, True)
    """

    verified: bool
    lyapunov_matrix: np.ndarray
    lyapunov_min_eigenvalue: float
    max_eigenvalues: np.ndarray
    decrease_rate: float
    message: str
    proof: str = "floating-point"
    decay_rate: float = 0.0

    def time_to(self, fraction):
        """A proved bound on the time for ``V`` to fall to ``fraction`` of its
        value from any start (see :meth:`plyds_sklearn.Certificate.time_to`)."""
        return decay_time(self.decay_rate if self.verified else 0.0, fraction)


def verify_quadratic_certificate(P, A, *, exact=True):
    """Check ``P > 0`` and ``P A_k + A_k^T P < 0`` for all ``k``.

    Parameters
    ----------
    P : ndarray of shape (n_dims, n_dims)
    A : ndarray of shape (n_components, n_dims, n_dims)
    exact : bool, default=True
        Decide both in exact arithmetic (no tolerance) and prove a decay
        rate; ``False``: eigenvalues in numpy against ``1e-12`` relative.

    Returns
    -------
    certificate : QuadraticCertificate
    """
    P = np.asarray(P, dtype=float)
    A = np.asarray(A, dtype=float)
    p_min = float(np.linalg.eigvalsh(P)[0])
    sym = P @ A + np.transpose(A, (0, 2, 1)) @ P
    max_eigs = np.array([np.linalg.eigvalsh(M)[-1] for M in sym])
    floor = 1e-12 * max(1.0, float(np.abs(sym).max(initial=0.0)))
    failures = []
    decay = 0.0
    if exact:
        lyapunov_ok, decreases, decay = exact_quadratic_check(P, A)
        if not lyapunov_ok:
            failures.append(f"P is not positive definite in exact arithmetic "
                            f"(smallest eigenvalue {p_min:.3g})")
        bad = np.flatnonzero(~decreases)
    else:
        if p_min <= 1e-12 * max(1.0, float(np.abs(P).max())):
            failures.append(f"smallest eigenvalue of P is {p_min:.3g}")
        bad = np.flatnonzero(max_eigs >= -floor)
    if bad.size:
        failures.append(
            f"P A_k + A_k^T P is not negative definite for components {bad.tolist()} "
            f"(largest eigenvalue {max_eigs.max():.3g})"
        )
    rate = float(-max_eigs.max()) if max_eigs.size else 0.0
    if failures:
        message = "not verified: " + "; ".join(failures)
    else:
        message = (
            f"{'exact proof' if exact else 'floating-point check'}: V = z^T P z >= "
            f"{p_min:.3g}*|z|^2 and Vdot <= -{rate:.3g}*|z|^2 ({len(A)} linear systems)"
        )
    verified = not failures
    return QuadraticCertificate(
        verified=verified,
        lyapunov_matrix=P,
        lyapunov_min_eigenvalue=p_min,
        max_eigenvalues=max_eigs,
        decrease_rate=rate,
        message=message,
        proof=("exact" if exact else "floating-point") if verified else "none",
        decay_rate=decay if verified else 0.0,
    )
