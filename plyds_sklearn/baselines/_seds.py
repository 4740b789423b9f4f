"""SEDS: Stable Estimator of Dynamical Systems (Khansari-Zadeh & Billard, 2011)."""

from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from scipy import optimize
from scipy.special import logsumexp, softmax
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.mixture import GaussianMixture

from .._base import DynamicalSystemMixin
from .._core._scales import rms_speed
from .._mixture import (
    LinearMixtureFieldMixin,
    gaussian_log_density,
    gaussian_log_density_gradients,
    resolve_n_components,
    verify_quadratic_certificate,
)
from ..exceptions import CertificateError
from ..utils._sklearn import Interval, StrOptions, _fit_context

__all__ = ["SEDSRegressor", "fit_seds"]


_LOG_MIN_SCALE = np.log(1e-4)  # smallest standard deviation, normalised units


class _Parameters:
    """SEDS parameters as one unconstrained vector.

    ``A_k = -(M_k M_k^T + eps I) + (U_k - U_k^T)`` with ``M_k`` lower
    triangular and ``U_k`` strictly upper triangular: every such ``A_k`` has
    ``A_k + A_k^T <= -2 eps I``, and every matrix with that property has this
    form, so the stability constraints hold by construction. Priors are a
    softmax of logits; covariances ``L L^T`` with ``log`` diagonal of ``L``;
    ``Omega_k = C_k C_k^T`` is the covariance of ``zdot - A_k z`` (likelihood).
    """

    def __init__(self, n_components, n_dims, eps):
        self.K, self.n, self.eps = n_components, n_dims, eps
        self.tril = np.tril_indices(n_dims)
        self.triu = np.triu_indices(n_dims, 1)
        n_tri, n_up = len(self.tril[0]), len(self.triu[0])
        sizes = [("logits", 1), ("means", n_dims), ("chol", n_tri), ("M", n_tri),
                 ("U", n_up), ("C", n_tri)]
        self.slices, start = {}, 0
        for name, size in sizes:
            self.slices[name] = slice(start, start + n_components * size)
            start += n_components * size
        self.size = start

    def _lower(self, values, log_diagonal):
        L = np.zeros((self.K, self.n, self.n))
        L[:, self.tril[0], self.tril[1]] = values.reshape(self.K, -1)
        if log_diagonal:
            d = np.arange(self.n)
            # floor the scale: a component collapsing onto a curve (one
            # demonstration) must not make its covariance singular
            L[:, d, d] = np.exp(np.maximum(L[:, d, d], _LOG_MIN_SCALE))
        return L

    def unpack(self, theta):
        s = self.slices
        M = self._lower(theta[s["M"]], log_diagonal=False)
        U = np.zeros((self.K, self.n, self.n))
        U[:, self.triu[0], self.triu[1]] = theta[s["U"]].reshape(self.K, -1)
        A = -(M @ np.transpose(M, (0, 2, 1)) + self.eps * np.eye(self.n))
        A += U - np.transpose(U, (0, 2, 1))
        return {
            "logits": theta[s["logits"]],
            "means": theta[s["means"]].reshape(self.K, self.n),
            "chol": self._lower(theta[s["chol"]], log_diagonal=True),
            "M": M,
            "A": A,
            "C": self._lower(theta[s["C"]], log_diagonal=True),
        }

    def pack(self, logits, means, chol, A, C):
        """Vector of (projected) parameters; ``A`` is moved into the feasible set."""
        theta = np.empty(self.size)
        s = self.slices
        theta[s["logits"]] = logits
        theta[s["means"]] = np.ravel(means)
        theta[s["chol"]] = self._lower_values(chol)
        theta[s["C"]] = self._lower_values(C)
        Ms, Us = [], []
        for A_k in A:
            sym = (A_k + A_k.T) / 2
            vals, vecs = np.linalg.eigh(-sym - self.eps * np.eye(self.n))
            # nearest feasible symmetric part, then a triangular factor of it
            psd = (vecs * np.maximum(vals, 1e-6)) @ vecs.T
            Ms.append(np.linalg.cholesky(psd)[self.tril])
            Us.append(((A_k - A_k.T) / 2)[self.triu])
        theta[s["M"]] = np.ravel(Ms)
        theta[s["U"]] = np.ravel(Us)
        return theta

    def _lower_values(self, L):
        L = np.array(L, dtype=float)
        d = np.arange(self.n)
        L[:, d, d] = np.log(L[:, d, d])
        return L[:, self.tril[0], self.tril[1]].ravel()

    def gradient(self, theta, parts, grads):
        """Chain gradients wrt (logits, means, chol, A, C) to ``theta``."""
        s, d = self.slices, np.arange(self.n)
        out = np.zeros(self.size)
        out[s["logits"]] = grads["logits"]
        out[s["means"]] = grads["means"].ravel()
        for name in ("chol", "C"):
            g = grads[name].copy()
            g[:, d, d] *= parts[name][:, d, d]  # d/d log(L_ii)
            out[s[name]] = g[:, self.tril[0], self.tril[1]].ravel()
        G = grads["A"]
        Gt = np.transpose(G, (0, 2, 1))
        out[s["M"]] = (-(G + Gt) @ parts["M"])[:, self.tril[0], self.tril[1]].ravel()
        out[s["U"]] = (G - Gt)[:, self.triu[0], self.triu[1]].ravel()
        return out


def _objective(theta, params, Z, Zdot, weights, objective):
    p = params.unpack(theta)
    log_priors = p["logits"] - logsumexp(p["logits"])
    deviations = Z[None] - p["means"][:, None]  # (K, N, n)
    log_joint = log_priors + gaussian_log_density(deviations, p["chol"])  # (N, K)
    predictions = Z @ np.transpose(p["A"], (0, 2, 1))  # A_k z, shape (K, N, n)
    grads = {"C": np.zeros_like(p["C"])}
    if objective == "mse":
        h = np.exp(log_joint - logsumexp(log_joint, axis=1, keepdims=True))
        residual = np.sum(h.T[:, :, None] * predictions, axis=0) - Zdot
        value = float(weights @ np.sum(residual**2, axis=1))
        weighted_residual = 2.0 * weights[:, None] * residual
        g = np.sum(predictions * weighted_residual, axis=2).T
        c = h * (g - np.sum(h * g, axis=1, keepdims=True))  # d value / d log_joint
        grads["A"] = np.transpose(h.T[:, :, None] * weighted_residual, (0, 2, 1)) @ Z
    else:  # negative log-likelihood of (z, zdot): position x residual Gaussians
        errors = Zdot[None] - predictions
        log_joint = log_joint + gaussian_log_density(errors, p["C"])
        total = logsumexp(log_joint, axis=1)
        value = float(-weights @ total)
        c = -weights[:, None] * np.exp(log_joint - total[:, None])
        grad_errors, grads["C"] = gaussian_log_density_gradients(errors, p["C"], c)
        grads["A"] = -np.transpose(grad_errors, (0, 2, 1)) @ Z
    grads["logits"] = c.sum(axis=0) - softmax(p["logits"]) * c.sum()
    grad_deviations, grads["chol"] = gaussian_log_density_gradients(
        deviations, p["chol"], c
    )
    grads["means"] = -grad_deviations.sum(axis=1)
    return value, params.gradient(theta, p, grads)


@dataclass(frozen=True)
class SEDSFit:
    """Result of :func:`fit_seds` (normalised coordinates, scaled velocities)."""

    priors: np.ndarray
    means: np.ndarray
    chols: np.ndarray
    A: np.ndarray
    objective_value: float
    n_iter: int
    converged: bool
    message: str


def fit_seds(Z, Zdot, weights, *, n_components, objective="mse", eps=1e-2,
             max_iter=500, tol=1e-8, random_state=None):
    """Fit SEDS by L-BFGS on the constrained-by-construction parameters.

    The mixture is initialised by scikit-learn's :class:`GaussianMixture` on
    ``(z, zdot)``; each ``A_k = Sigma_zdot,z Sigma_z,z^-1`` of the initial
    mixture is projected onto ``A_k + A_k^T <= -2 eps I``. ``b_k = -A_k x*``
    is exact: the attractor is the origin of ``z`` and no offset is fitted.
    """
    n_samples, n_dims = Z.shape
    gmm = GaussianMixture(n_components, covariance_type="full", reg_covar=1e-6,
                          random_state=random_state).fit(np.hstack([Z, Zdot]))
    x, v = slice(0, n_dims), slice(n_dims, 2 * n_dims)
    A0, C0 = [], []
    for cov in gmm.covariances_:
        A_k = np.linalg.solve(cov[x, x], cov[x, v]).T
        residual = cov[v, v] - A_k @ cov[x, x] @ A_k.T
        vals, vecs = np.linalg.eigh((residual + residual.T) / 2)
        C0.append(np.linalg.cholesky((vecs * np.maximum(vals, 1e-4)) @ vecs.T))
        A0.append(A_k)
    chol0 = np.linalg.cholesky(gmm.covariances_[:, x, x])
    params = _Parameters(n_components, n_dims, eps)
    theta0 = params.pack(np.log(gmm.weights_), gmm.means_[:, x], chol0, np.array(A0),
                         np.array(C0))
    result = optimize.minimize(
        _objective, theta0, args=(params, Z, Zdot, weights, objective), jac=True,
        method="L-BFGS-B", options={"maxiter": max_iter, "ftol": tol, "gtol": 1e-10},
    )
    p = params.unpack(result.x)
    return SEDSFit(
        priors=softmax(p["logits"]),
        means=p["means"],
        chols=p["chol"],
        A=p["A"],
        objective_value=float(result.fun),
        n_iter=int(result.nit),
        converged=bool(result.success),
        message=str(result.message),
    )


class SEDSRegressor(LinearMixtureFieldMixin, DynamicalSystemMixin, RegressorMixin,
                    BaseEstimator):
    """SEDS: a Gaussian mixture of linear systems, stable by construction.

    The field is Gaussian mixture regression on ``(x, xdot)``:
    ``f(x) = sum_k h_k(x) A_k (x - x*)``, with priors, means and covariances
    optimised (velocity MSE or likelihood) under SEDS's stability
    constraints: ``A_k + A_k^T`` negative definite with a margin and
    ``b_k = -A_k x*``, so ``V = |x - x*|^2`` is a Lyapunov function
    (Khansari-Zadeh & Billard, 2011). The constraints are built into the
    parametrisation (see Notes), so the optimiser (L-BFGS with analytic
    gradients) is unconstrained.

    Parameters
    ----------
    n_components : int or "auto", default="auto"
        Number of Gaussian components; ``"auto"`` picks it by BIC of a
        :class:`~sklearn.mixture.GaussianMixture` on ``(x, xdot)``, from 1 to
        ``max_components``.
    objective : {"mse", "likelihood"}, default="mse"
        Velocity mean squared error, or negative log-likelihood of
        ``(x, xdot)`` under the mixture.
    attractor : "auto", array-like of shape (n_dims,) or None, default="auto"
        The target, in the units of ``X``: ``"auto"`` is the mean of the
        demonstrations' final positions, an array is used as given, ``None``
        is the origin (as :class:`~plyds_sklearn.PolynomialDSRegressor`).
    eps : float, default=1e-2
        Margin: ``A_k + A_k^T <= -2 eps I`` (normalised units, velocities
        divided by their RMS).
    max_components : int, default=10
        Largest number of components tried by ``n_components="auto"``.
    max_iter : int, default=500
        L-BFGS iterations.
    tol : float, default=1e-8
        L-BFGS relative tolerance on the objective.
    random_state : int, RandomState instance or None, default=None
        Seed of the Gaussian mixture initialisation.

    Attributes
    ----------
    priors_ : ndarray of shape (n_components,)
    means_ : ndarray of shape (n_components, n_dims)
        Position means, normalised coordinates.
    covariances_ : ndarray of shape (n_components, n_dims, n_dims)
        Position covariances, normalised coordinates.
    A_ : ndarray of shape (n_components, n_dims, n_dims)
        Linear systems ``zdot = A_k z`` in the isotropic normalised
        coordinates ``z = (x - attractor_) / scale_`` (one scale for every
        axis), time units of the data.
    n_components_ : int
    certificate_ : QuadraticCertificate
        ``V = |z|^2`` (``P = I``) and the eigenvalues of ``A_k + A_k^T``,
        checked after the fit.
    n_iter_ : int
        Iterations of L-BFGS run (at most ``max_iter``).
    attractor_, scale_, max_demo_speed_, n_features_in_, feature_names_in_
        As in :class:`~plyds_sklearn.PolynomialDSRegressor`.

    See Also
    --------
    LPVDSRegressor : Learns a quadratic Lyapunov function instead of ``|x|^2``.
    PolynomialDSRegressor : Polynomial field, polynomial Lyapunov function.

    Notes
    -----
    A symmetric part ``-(M M^T + eps I)`` with ``M`` lower triangular plus a
    free skew-symmetric part parametrises exactly the matrices with
    ``A + A^T <= -2 eps I``. With ``V = |z|^2``, ``Vdot = sum_k h_k z^T (A_k +
    A_k^T) z <= -2 eps |z|^2``. SEDS cannot follow motions whose distance to
    the target grows for a while (LASA "Angle").

    References
    ----------
    S. M. Khansari-Zadeh and A. Billard, "Learning Stable Nonlinear Dynamical
    Systems With Gaussian Mixture Models", IEEE Transactions on Robotics, 2011.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn import SEDSRegressor
    >>> X = np.random.default_rng(0).uniform(-1, 1, size=(200, 2))
    >>> model = SEDSRegressor(n_components=2, random_state=0).fit(X, -X)
    >>> model.certificate_.verified
    True
    """

    _parameter_constraints = {
        "n_components": [Interval(Integral, 1, None, closed="left"), StrOptions({"auto"})],
        "objective": [StrOptions({"mse", "likelihood"})],
        "attractor": ["array-like", StrOptions({"auto"}), None],
        "eps": [Interval(Real, 0, None, closed="neither")],
        "max_components": [Interval(Integral, 1, None, closed="left")],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "tol": [Interval(Real, 0, None, closed="left")],
        "random_state": ["random_state"],
    }

    def __init__(self, n_components="auto", *, objective="mse", attractor="auto", eps=1e-2,
                 max_components=10, max_iter=500, tol=1e-8, random_state=None):
        self.n_components = n_components
        self.objective = objective
        self.attractor = attractor
        self.eps = eps
        self.max_components = max_components
        self.max_iter = max_iter
        self.tol = tol
        self.random_state = random_state

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, sample_weight=None, groups=None):
        """Fit the mixture under the stability constraints.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
            Positions.
        y : array-like of shape (n_samples, n_dims)
            Velocities.
        sample_weight : array-like of shape (n_samples,), default=None
        groups : array-like of shape (n_samples,), default=None
            The demonstration of each sample (for ``attractor="auto"``, the
            mean of their final positions); ``None`` finds them in the data.

        Returns
        -------
        self : SEDSRegressor

        Raises
        ------
        CertificateError
            If the checked margins fail (not expected: they hold by
            construction).
        """
        Z, Zdot, weights, _ = self._validate_demonstrations(X, y, sample_weight, groups)
        speed_scale = rms_speed(Zdot, weights)
        scaled = Zdot / speed_scale
        n_components = resolve_n_components(
            self.n_components, np.hstack([Z, scaled]), self.max_components,
            random_state=self.random_state,
        )
        result = fit_seds(Z, scaled, weights, n_components=n_components,
                          objective=self.objective, eps=self.eps, max_iter=self.max_iter,
                          tol=self.tol, random_state=self.random_state)
        self.n_components_ = n_components
        self.priors_ = result.priors
        self.means_ = result.means
        self.covariances_ = result.chols @ np.transpose(result.chols, (0, 2, 1))
        self.A_ = result.A * speed_scale
        self.n_iter_ = result.n_iter
        self.certificate_ = self._verify_certificate()
        if not self.certificate_.verified:
            raise CertificateError(f"SEDS fit is not certified: {self.certificate_.message}")
        return self

    def _verify_certificate(self, exact=True):
        # A_k + A_k^T negative definite for every linear system (verify_certificate)
        return verify_quadratic_certificate(np.eye(self.A_.shape[1]), self.A_, exact=exact)
