"""LPV-DS with a learned quadratic Lyapunov function (Figueroa & Billard, 2018)."""

from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from scipy import sparse
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.mixture import GaussianMixture

from .._base import DynamicalSystemMixin
from .._core._scales import rms_speed
from .._core._loss_factor import regression_factor
from .._core._conic import (
    ProgramBuilder,
    check_solver,
    solve_conic,
    triangle_indices,
    triangle_to_matrix,
)
from .._core._lyapunov import lyapunov_data_program
from .._mixture import (
    LinearMixtureFieldMixin,
    mixture_weights,
    resolve_n_components,
    verify_quadratic_certificate,
)
from ..exceptions import CertificateError
from ..utils._sklearn import Interval, StrOptions, _fit_context

__all__ = ["LPVDSRegressor", "fit_lpvds"]


@dataclass(frozen=True)
class LPVDSFit:
    """Result of :func:`fit_lpvds` (normalised coordinates)."""

    A: np.ndarray
    lyapunov_matrix: np.ndarray
    status: str


def _lyapunov_condition_map(P, n_components):
    """Matrix from ``vec(C)`` to the triangles of ``P A_k + A_k^T P``, all ``k``.

    ``C`` (rows ``(k, j)``, columns ``i``, row-major) holds ``A_k[i, j]``.
    """
    n = P.shape[0]
    rows, cols = triangle_indices(n)
    n_tri = rows.size
    M = np.zeros((n_components * n_tri, n_components * n * n))
    for k in range(n_components):
        for i in range(n):
            for j in range(n):
                E = np.zeros((n, n))
                E[i, j] = 1.0  # A_k = E
                S = P @ E + E.T @ P
                M[k * n_tri:(k + 1) * n_tri, (k * n + j) * n + i] = S[rows, cols]
    return M


def fit_lpvds(Z, Zdot, weights, activations, lyapunov_matrix, *, eps=1e-2,
              solver="CLARABEL", solver_options=None):
    """The LPV-DS convex step: the ``A_k`` for fixed activations and ``P``.

    Minimises ``1/2 sum_s w_s |sum_k h_k(z_s) A_k z_s - zdot_s|^2`` subject to
    ``P A_k + A_k^T P <= -eps I`` for every ``k`` (``b_k = -A_k x* = 0``).
    """
    n_samples, n_dims = Z.shape
    n_components = activations.shape[1]
    # features h_k(z) z_j, one coefficient per (k, j) and output i
    features = (activations[:, :, None] * Z[:, None, :]).reshape(n_samples, -1)
    R, B, transform, _ = regression_factor(features, Zdot, weights)
    n_coef = features.shape[1] * n_dims
    to_coef = sparse.kron(sparse.csr_matrix(transform), sparse.identity(n_dims))
    rows, _ = triangle_indices(n_dims)
    builder = ProgramBuilder()
    builder.add_variables("coef", n_coef)
    builder.add_least_squares(
        {"coef": sparse.kron(sparse.csr_matrix(R @ transform), sparse.identity(n_dims))},
        B.ravel(),
    )
    condition = _lyapunov_condition_map(lyapunov_matrix, n_components) @ to_coef
    for k in range(n_components):
        name = f"slack{k}"  # -(P A_k + A_k^T P), kept >= eps I
        block = slice(k * rows.size, (k + 1) * rows.size)
        builder.add_variables(name, rows.size)
        builder.add_equality(
            {"coef": condition[block], name: sparse.identity(rows.size)}, np.zeros(rows.size)
        )
        builder.add_psd_triangle(name, n_dims, shift=eps)
    solution = solve_conic(builder.build(), solver, solver_options=solver_options)
    if not solution.success:
        raise CertificateError(
            f"the LPV-DS program failed ({solution.status}); try fewer components "
            "or a smaller eps."
        )
    coef = transform @ builder.block(solution.x, "coef").reshape(-1, n_dims)
    A = coef.reshape(n_components, n_dims, n_dims).transpose(0, 2, 1)
    return LPVDSFit(A=A, lyapunov_matrix=lyapunov_matrix, status=solution.status)


class LPVDSRegressor(LinearMixtureFieldMixin, DynamicalSystemMixin, RegressorMixin,
                     BaseEstimator):
    """LPV-DS: linear systems blended by a position mixture, with a learned quadratic V.

    The field is ``f(x) = sum_k h_k(x) A_k (x - x*)``, ``h_k`` the posteriors
    of a Gaussian mixture over the positions. A quadratic Lyapunov function
    ``V = (x - x*)^T P (x - x*)`` is first fitted to the data, then the
    ``A_k`` minimise the velocity error subject to ``A_k^T P + P A_k``
    negative definite with a margin: a convex semidefinite program, solved
    with Clarabel (Figueroa & Billard, 2018).

    Parameters
    ----------
    n_components : int or "auto", default="auto"
        Number of Gaussian components over the positions; ``"auto"`` picks
        it by BIC, from 1 to ``max_components``.
    attractor : "auto", array-like of shape (n_dims,) or None, default="auto"
        The target, in the units of ``X``: ``"auto"`` is the mean of the
        demonstrations' final positions, an array is used as given, ``None``
        is the origin (as :class:`~plyds_sklearn.PolynomialDSRegressor`).
    eps : float, default=1e-2
        Margins: ``P >= eps I`` and ``A_k^T P + P A_k <= -eps I``
        (normalised units, velocities divided by their RMS).
    max_components : int, default=10
        Largest number of components tried by ``n_components="auto"``.
    solver : str, default="CLARABEL"
        cvxpy SDP solver name (``"CLARABEL"`` through its own interface).
    solver_options : dict, default=None
    random_state : int, RandomState instance or None, default=None
        Seed of the Gaussian mixture.

    Attributes
    ----------
    priors_, means_, covariances_ : ndarray
        The position mixture (normalised coordinates).
    A_ : ndarray of shape (n_components, n_dims, n_dims)
        Linear systems ``zdot = A_k z`` in the isotropic normalised
        coordinates ``z = (x - attractor_) / scale_`` (one scale for every
        axis), time units of the data.
    lyapunov_matrix_ : ndarray of shape (n_dims, n_dims)
        ``P`` of ``V(z) = z^T P z`` (trace 1).
    n_components_ : int
    certificate_ : QuadraticCertificate
        Eigenvalues of ``P`` and of ``A_k^T P + P A_k``, checked after the fit.
    attractor_, scale_, max_demo_speed_, n_features_in_, feature_names_in_
        As in :class:`~plyds_sklearn.PolynomialDSRegressor`.

    See Also
    --------
    SEDSRegressor : Fixed ``V = |x|^2``, mixture over positions and velocities.
    PolynomialDSRegressor : Polynomial field and Lyapunov function.

    Notes
    -----
    Departures from the original, for a dependable fit: the mixture is
    scikit-learn's :class:`~sklearn.mixture.GaussianMixture` with BIC instead
    of the physically-consistent Bayesian mixture of the paper, and ``P`` is
    fitted by a convex hinge loss on the decrease of ``V`` along the data
    (the package's data V-step) instead of the paper's non-convex P-QLF
    objective. The certificate is the same: ``Vdot = sum_k h_k z^T (A_k^T P
    + P A_k) z <= -eps |z|^2``.

    References
    ----------
    N. Figueroa and A. Billard, "A Physically-Consistent Bayesian
    Non-Parametric Mixture Model for Dynamical System Learning", CoRL 2018.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn import LPVDSRegressor
    >>> X = np.random.default_rng(0).uniform(-1, 1, size=(200, 2))
    >>> model = LPVDSRegressor(n_components=2, random_state=0).fit(X, -X)
    >>> model.certificate_.verified
    True
    """

    _parameter_constraints = {
        "n_components": [Interval(Integral, 1, None, closed="left"), StrOptions({"auto"})],
        "attractor": ["array-like", StrOptions({"auto"}), None],
        "eps": [Interval(Real, 0, None, closed="neither")],
        "max_components": [Interval(Integral, 1, None, closed="left")],
        "solver": [str],
        "solver_options": [dict, None],
        "random_state": ["random_state"],
    }

    def __init__(self, n_components="auto", *, attractor="auto", eps=1e-2, max_components=10,
                 solver="CLARABEL", solver_options=None, random_state=None):
        self.n_components = n_components
        self.attractor = attractor
        self.eps = eps
        self.max_components = max_components
        self.solver = solver
        self.solver_options = solver_options
        self.random_state = random_state

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, sample_weight=None, groups=None):
        """Fit the position mixture, ``P``, then the ``A_k``.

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
        self : LPVDSRegressor

        Raises
        ------
        CertificateError
            If a convex step fails or the checked certificate does not hold.
        """
        check_solver(self.solver, self.solver_options)
        Z, Zdot, weights, _ = self._validate_demonstrations(X, y, sample_weight, groups)
        n_dims = Z.shape[1]
        if self.eps * n_dims >= 1:
            raise ValueError(
                f"eps={self.eps} is too large for {n_dims} dimensions (P has trace 1 "
                f"and P >= eps I): use eps < {1 / n_dims:.3g}."
            )
        speed_scale = rms_speed(Zdot, weights)
        n_components = resolve_n_components(
            self.n_components, Z, self.max_components, random_state=self.random_state
        )
        gmm = GaussianMixture(n_components, covariance_type="full", reg_covar=1e-6,
                              random_state=self.random_state).fit(Z)
        activations = mixture_weights(
            Z, gmm.weights_, gmm.means_, np.linalg.cholesky(gmm.covariances_)
        )
        linear = np.eye(n_dims, dtype=int)
        builder = lyapunov_data_program(Z, Zdot, weights, linear, eps=self.eps)
        solution = solve_conic(builder.build(), self.solver,
                               solver_options=self.solver_options)
        if not solution.success:
            raise CertificateError(
                f"fitting the quadratic Lyapunov function failed ({solution.status})."
            )
        P = triangle_to_matrix(builder.block(solution.x, "lyap"), n_dims)
        result = fit_lpvds(Z, Zdot / speed_scale, weights, activations, P, eps=self.eps,
                           solver=self.solver, solver_options=self.solver_options)
        self.n_components_ = n_components
        self.priors_ = gmm.weights_
        self.means_ = gmm.means_
        self.covariances_ = gmm.covariances_
        self.A_ = result.A * speed_scale
        self.lyapunov_matrix_ = P
        self.certificate_ = self._verify_certificate()
        if not self.certificate_.verified:
            raise CertificateError(f"LPV-DS fit is not certified: {self.certificate_.message}")
        return self

    def _verify_certificate(self, exact=True):
        # P A_k + A_k^T P negative definite for every linear system (verify_certificate)
        return verify_quadratic_certificate(self.lyapunov_matrix_, self.A_, exact=exact)
