"""What PolynomialDSRegressor and PolynomialDSRegressorCV share.

The two estimators are siblings, as :class:`~sklearn.linear_model.Ridge`
and :class:`~sklearn.linear_model.RidgeCV` are: :class:`_BasePolynomialDS`
holds the normalisation, the training samples with their priors, the
storing of a certified fit and everything a fitted field does (predict,
roll out, export, evaluate ``V``); each estimator's ``fit`` chooses the
hyperparameters and calls the numeric core
(:func:`~plyds_sklearn._core._certified_fit.fit_certified_field`).
"""

from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.exceptions import ConvergenceWarning

from ._base import DynamicalSystemMixin
from ._core._certified_fit import SearchCache
from ._core._demonstrations import canonical_demonstrations
from ._core._exact import time_to_ball
from ._core._lyapunov import (lyapunov_gradients, lyapunov_values,
                               rescaled_lyapunov_gram)
from ._core._polynomial import (evaluate_monomials, format_polynomial, monomial_exponents,
                               single_point_monomials)
from ._core._scales import (DECAY_PER_DURATION, axis_ratios, default_terminal_rate,
                            rate_per_duration)
from ._core._sos import half_degree_of_field, unverified_certificate
from ._core._tube import flow_trajectories, training_samples
from ._verify import verify_polynomial_certificate
from ._version import __version__
from .exceptions import CertificateError
from .utils._sklearn import Interval, StrOptions, check_is_fitted
from .utils._warnings import warn_user

__all__ = ["PolynomialLyapunov"]


# version of the layout of to_dict(); from_dict reads only this one
_EXPORT_FORMAT_VERSION = 1

@dataclass(frozen=True)
class PolynomialLyapunov:
    """A polynomial Lyapunov function ``V(z) = m(z)^T Q m(z)``.

    Attributes
    ----------
    gram : ndarray of shape (n_basis, n_basis)
        ``Q``, symmetric positive definite, ``trace(Q) = 1``.
    exponents : ndarray of shape (n_basis, n_dims)
        Monomial basis ``m`` (degrees ``1..beta``) in normalised coordinates.
    path : str
        How ``Q`` was found: ``"quadratic"`` (fixed or fallback),
        ``"data (beta=k)"`` (the data V-step of degree ``2k``, lifted to
        ``beta``), with ``"+refined"`` when alternating margin V-steps and
        f-steps lowered the loss further.

    Examples
    --------
    >>> import numpy as np
    >>> from plyds_sklearn import PolynomialLyapunov
    >>> V = PolynomialLyapunov(gram=np.eye(2) / 2, exponents=np.eye(2, dtype=int),
    ...                        path="quadratic")
    >>> V(np.array([[2.0, 0.0]])), V.gradient(np.array([[2.0, 0.0]]))
    (array([2.]), array([[2., 0.]]))
    """

    gram: np.ndarray
    exponents: np.ndarray
    path: str

    def __call__(self, Z):
        """``V`` at normalised positions.

        Parameters
        ----------
        Z : ndarray of shape (n_points, n_dims)

        Returns
        -------
        V : ndarray of shape (n_points,)
        """
        return lyapunov_values(Z, self.exponents, self.gram)

    def gradient(self, Z):
        """``grad V`` at normalised positions.

        Parameters
        ----------
        Z : ndarray of shape (n_points, n_dims)

        Returns
        -------
        grad : ndarray of shape (n_points, n_dims)
        """
        return lyapunov_gradients(Z, self.exponents, self.gram)


class _BasePolynomialDS(DynamicalSystemMixin, RegressorMixin, BaseEstimator):
    """Base of the certified polynomial estimators; not meant to be used directly.

    Subclasses define their hyperparameters and ``fit``, which validates and
    normalises the data with :meth:`_normalise`, builds the training samples
    with :meth:`_training_data`, calls the numeric core with
    :meth:`_fit_options` and stores the result with :meth:`_store_fit`.
    """

    # the parameters both estimators have, with the same meaning and bounds
    _parameter_constraints = {
        "lyapunov": [StrOptions({"learned", "quadratic"})],
        "attractor": ["array-like", StrOptions({"auto"}), None],
        "lambda1": [Interval(Real, 0, None, closed="left")],
        "lambda2": [Interval(Real, 0, None, closed="left")],
        "tube_gain": [Interval(Real, 0, None, closed="left")],
        "eps": [Interval(Real, 0, None, closed="neither")],
        "max_iter": [Interval(Integral, 0, None, closed="left")],
        "tol": [Interval(Real, 0, None, closed="left")],
        "solver": [str],
        "solver_options": [dict, None],
        "on_uncertified": [StrOptions({"raise", "warn"})],
        "decay_rate": [Interval(Real, 0, None, closed="left"), StrOptions({"auto"})],
        "terminal_rate": [Interval(Real, 0, None, closed="left"), StrOptions({"auto"})],
        "data_kind": [StrOptions({"auto", "recordings", "flow"})],
    }
    # the per-fit hyperparameters that PolynomialDSRegressorCV searches over
    _grid_constraints = {
        "alpha": [Interval(Integral, 1, None, closed="left")],
        "beta": [Interval(Integral, 1, None, closed="left")],
        "smoothing": [Interval(Real, 0, None, closed="left")],
        "tube_width": [Interval(Real, 0, 0.5, closed="left")],
        "lead_in": [Interval(Real, 0, 0.5, closed="both"), StrOptions({"auto"})],
        "trim_start": [Interval(Real, 0, 1, closed="left")],
    }

    def _normalise(self, X, y, sample_weight, groups=None, *, validated=False):
        """Validate (unless ``validated``), set the normalisation attributes;
        return per-axis ``(Z, Zdot, w, demos)``, the rows in a canonical
        order (:func:`~._core._demonstrations.canonical_demonstrations`: no
        order of the rows changes the fit)."""
        Z, Zdot, weights, demos = self._validate_demonstrations(
            X, y, sample_weight, groups, validated=validated)
        order, demos = canonical_demonstrations(Z, Zdot, demos)
        Z, Zdot, weights = Z[order], Zdot[order], weights[order]
        # z of the mixin is isotropic; refine it per axis (see axis_scale_)
        axis_ratio = axis_ratios(Z)
        self.axis_scale_ = self.scale_ * axis_ratio
        return Z / axis_ratio, Zdot / axis_ratio, weights, demos

    def _training_data(self, Z, Zdot, weights, demos, *, tube_width, lead_in, trim_start):
        """The demonstrations with their priors, in per-axis coordinates
        (:func:`~._core._tube.training_samples`)."""
        return training_samples(Z, Zdot, weights, demos, axis_ratio=self._axis_ratio(),
                                tube_width=tube_width, tube_gain=self.tube_gain,
                                lead_in=lead_in, trim_start=trim_start,
                                flow=self._flow(Z, Zdot, demos))

    def _flow(self, Z, Zdot, demos):
        """Whether the demonstrations are read as trajectories of a running flow
        (``data_kind`` resolved; per-axis ``Z``, ``Zdot`` read as the priors read
        them, :func:`~._core._tube.training_samples`)."""
        if self.data_kind == "auto":
            ratio = self._axis_ratio()
            return flow_trajectories(Z * ratio, Zdot * ratio, demos, axis_extent=ratio)
        return self.data_kind == "flow"

    def _check_margin(self, beta):
        beta = 1 if self.lyapunov == "quadratic" else beta
        n_basis = monomial_exponents(self.n_features_in_, 1, beta).shape[0]
        if self.eps * n_basis >= 1:
            raise ValueError(
                f"eps={self.eps} is too large for a Lyapunov basis of {n_basis} "
                f"monomials (Q has trace 1 and Q >= eps I): use eps < {1 / n_basis:.3g}."
            )

    def _warm_start_state(self):
        """What a warm refit (``warm_start=True``) reuses of the previous fit
        (None: a cold fit). Read before ``fit`` overwrites the attributes."""
        if not (self.warm_start and self.lyapunov == "learned"
                and getattr(self, "lyapunov_", None) is not None):
            return None
        return dict(attractor=self.attractor_.copy(), axis_scale=self.axis_scale_.copy(),
                    n_dims=self.n_features_in_, alpha=self.alpha_, beta=self.beta_,
                    exponents=self.lyapunov_.exponents, gram=self.lyapunov_.gram)

    def _warm_start_cache(self, previous, alpha, beta):
        """The previous ``V``, in the new per-axis coordinates, as the only
        Lyapunov start: no data V-steps (a cold fit where the dimension or the
        degrees changed, or the attractor moved by more than a tenth of the
        data's scale: an added demonstration moves the ``"auto"`` target a
        little, and ``V`` relative to it is still a start near the new one)."""
        if (previous is None or previous["n_dims"] != self.n_features_in_
                or (previous["alpha"], previous["beta"]) != (alpha, beta)
                or np.linalg.norm(previous["attractor"] - self.attractor_)
                > 0.1 * self.scale_):
            return None
        gram = rescaled_lyapunov_gram(previous["exponents"], previous["gram"],
                                      self.axis_scale_ / previous["axis_scale"])
        return SearchCache(lyapunov_starts=[(gram, "warm start")])

    def _fit_options(self, alpha, beta, smoothing, demos):
        """The keyword arguments of :func:`~._core._certified_fit.fit_certified_field`
        for one candidate (``demos``: the per-axis demonstrations of
        :meth:`_normalise`, which the ``"auto"`` rates read)."""
        return dict(
            alpha=alpha, beta=beta, lyapunov=self.lyapunov, eps=self.eps,
            lambda1=self.lambda1, lambda2=self.lambda2, smoothing=smoothing,
            max_iter=self.max_iter, tol=self.tol, solver=self.solver,
            solver_options=self.solver_options, output_scale=self._axis_ratio(),
            decay_rate=(rate_per_duration(demos[0], demos[1], demos[3], DECAY_PER_DURATION)
                        if self.decay_rate == "auto" else float(self.decay_rate)),
            terminal_rate=(default_terminal_rate(demos[0], demos[1], demos[3], alpha)
                           if self.terminal_rate == "auto" else float(self.terminal_rate)),
        )

    def _store_fit(self, result, smoothing, demos):
        """Set the fitted attributes from a :class:`CertifiedField` (``demos``:
        the per-axis ``(Z, Zdot, weights)`` of the demonstrations alone); raise
        or warn as ``on_uncertified`` says when it did not verify."""
        lyapunov = PolynomialLyapunov(
            gram=result.lyapunov_gram,
            exponents=result.structure.lyapunov_exponents,
            path=result.lyapunov_path,
        )
        alpha, beta = result.structure.alpha, result.structure.beta
        self._set_field(result.coef, result.structure.field_exponents, alpha=alpha, beta=beta,
                        lyapunov=lyapunov, certificate=result.certificate,
                        smoothing=smoothing, history=result.history, demos=demos)
        self.n_iter_ = result.n_iter
        if not result.certificate.verified:
            message = (
                f"could not certify stability for alpha={alpha}, "
                f"beta={beta}: {result.certificate.message}. Try a smaller "
                "alpha, beta=1 or a larger eps."
            )
            if self.on_uncertified == "raise":
                raise CertificateError(message)
            warn_user(message, UserWarning)
        elif self.lyapunov == "learned" and result.lyapunov_path.startswith("quadratic"):
            warn_user(
                f"the Lyapunov functions learned from the data left no certifiable "
                f"field for alpha={alpha}, beta={beta}; fitted from the "
                "quadratic one with alternating refinement instead "
                f"(lyapunov_.path == {result.lyapunov_path!r}). The certificate is "
                "verified.",
                ConvergenceWarning,
            )
        return self


    def _set_field(self, coef, field_exponents, *, alpha, beta, lyapunov, certificate,
                   smoothing, history, demos):
        """Set the fitted attributes of a field (``demos`` as for
        :meth:`_store_fit`); ``lyapunov`` is None for a field fitted without
        the decrease condition (a search's fold fit)."""
        self.smoothing_ = float(smoothing)
        self.coef_ = coef
        self.field_exponents_ = field_exponents
        self.alpha_, self.beta_ = int(alpha), int(beta)
        self.lyapunov_ = lyapunov
        self.certificate_ = certificate
        Z, Zdot, weights = demos[:3]
        self.flow_data_ = self._flow(Z, Zdot, demos[3])
        residual = (self._field(Z) - Zdot) * self._axis_ratio()
        self.training_loss_ = 0.5 * float(weights @ np.sum(residual**2, axis=1)) * self.scale_**2
        self.fit_history_ = history
        self.n_iter_ = 0

    def _axis_ratio(self):
        return self.axis_scale_ / self.scale_

    def _field(self, U):
        # the field in the per-axis coordinates of coef_; the monomials come
        # monomial-major (.T undoes the view), the product with coef_ is then
        # contiguous: a third faster in a rollout's thousands of calls
        features = evaluate_monomials(U, self.field_exponents_).T
        return (self.coef_.T @ features).T

    def _normalised_velocity(self, Z):
        ratio = self._axis_ratio()
        return self._field(Z / ratio) * ratio

    def _rollout_frame(self):
        # integrate in the per-axis coordinates of coef_ (x = attractor + axis_scale * u),
        # which spares two conversions per evaluation; a subclass that redefines
        # the field gets the generic frame
        if type(self)._normalised_velocity is not _BasePolynomialDS._normalised_velocity:
            return super()._rollout_frame()
        return self.attractor_, self.axis_scale_, self._field

    def _one_state_frame(self):
        # the field's monomials for one state from a table of powers, the
        # indices built once (a control loop's step)
        if type(self)._normalised_velocity is not _BasePolynomialDS._normalised_velocity:
            return super()._one_state_frame()
        monomials = single_point_monomials(self.field_exponents_)
        coef = np.array(self.coef_, dtype=float)
        return self.attractor_, self.axis_scale_, lambda u: monomials(u) @ coef

    def _axis_coordinates(self, X):
        return self._validate_positions(X) / self._axis_ratio()

    def to_dict(self):
        """The fitted model as plain numbers and lists (JSON-serialisable).

        Everything a numpy-only controller needs to evaluate ``f`` and ``V``
        and to re-check the certificate, with no import of this package. In
        the user's units, with ``z = (x - attractor) / axis_scale``:

        - ``xdot = axis_scale * (prod_j z_j ** field_exponents[k, j]) @ coef``
          (a sum over the monomials ``k``; one column of ``coef`` per axis);
        - ``V = m^T lyapunov_gram m`` with ``m_k = prod_j z_j ** lyapunov_exponents[k, j]``;
        - the certificate: ``-(grad_z V . f(z)) = w^T decrease_gram w`` with
          ``w`` the monomials ``gram_exponents``, coefficient by coefficient,
          ``lyapunov_gram`` and ``decrease_gram`` positive definite.

        Returns
        -------
        data : dict
            Keys ``format``, ``format_version``, ``package_version``,
            ``params`` (the constructor's, JSON-safe ones), ``attractor``,
            ``scale``, ``axis_scale``, ``max_demo_speed``, ``field_exponents``,
            ``coef``, ``lyapunov_exponents``, ``lyapunov_gram``,
            ``lyapunov_path``, ``gram_exponents``, ``decrease_gram``, ``eps``,
            ``smoothing``, ``training_loss``, ``flow_data``.

        See Also
        --------
        from_dict : The inverse; it re-checks the certificate.

        Examples
        --------
        >>> import json
        >>> import numpy as np
        >>> from plyds_sklearn import PolynomialDSRegressor
        >>> from plyds_sklearn.datasets import load_lasa
        >>> sine = load_lasa("Sine")
        >>> model = PolynomialDSRegressor(alpha=2, beta=1).fit(sine.data, sine.target)
        >>> data = json.loads(json.dumps(model.to_dict()))
        >>> # a numpy-only controller
        >>> x = sine.data[:3]
        >>> z = (x - data["attractor"]) / data["axis_scale"]
        >>> monomials = np.prod(z[:, None, :] ** np.array(data["field_exponents"]), axis=2)
        >>> xdot = data["axis_scale"] * (monomials @ np.array(data["coef"]))
        >>> bool(np.allclose(xdot, model.predict(x)))
        True
        >>> PolynomialDSRegressor.from_dict(data).certificate_.verified
        True
        """
        check_is_fitted(self)
        params = {key: value for key, value in self.get_params(deep=False).items()
                  if value is None or isinstance(value, (bool, int, float, str))}
        if self.attractor is not None and not isinstance(self.attractor, str):
            params["attractor"] = np.asarray(self.attractor, dtype=float).tolist()
        cert = self.certificate_
        return {
            "format": "plyds-sklearn PolynomialDSRegressor",
            "format_version": _EXPORT_FORMAT_VERSION,
            "package_version": __version__,
            "params": params,
            "attractor": self.attractor_.tolist(),
            "scale": float(self.scale_),
            "axis_scale": self.axis_scale_.tolist(),
            "max_demo_speed": float(self.max_demo_speed_),
            "field_exponents": self.field_exponents_.tolist(),
            "coef": self.coef_.tolist(),
            "lyapunov_exponents": self.lyapunov_.exponents.tolist(),
            "lyapunov_gram": self.lyapunov_.gram.tolist(),
            "lyapunov_path": self.lyapunov_.path,
            "gram_exponents": np.asarray(cert.gram_exponents).tolist(),
            "decrease_gram": np.asarray(cert.gram).tolist(),
            "eps": float(cert.eps),
            "smoothing": float(self.smoothing_),
            "training_loss": float(self.training_loss_),
            "flow_data": bool(self.flow_data_),
        }

    @classmethod
    def from_dict(cls, data):
        """A fitted model from :meth:`to_dict`'s output, its certificate re-checked.

        Parameters
        ----------
        data : dict
            As returned by :meth:`to_dict` (possibly through JSON).

        Returns
        -------
        model : PolynomialDSRegressor
            Fitted; ``certificate_`` is proved anew, in exact arithmetic, by
            :func:`~plyds_sklearn.verify_certificate` (the floats read from
            JSON are the exported ones bit for bit, so the proof is of the
            very model that was exported).

        Raises
        ------
        ValueError
            ``data`` is not such a dict, or of a format version this package
            does not read.
        CertificateError
            The certificate of the model described does not verify.
        """
        model = cls._read_export(data)
        if not model.certificate_.verified:
            raise CertificateError(
                f"the exported model's certificate does not verify: "
                f"{model.certificate_.message}"
            )
        return model

    @classmethod
    def _read_export(cls, data):
        """:meth:`from_dict` without raising: the model, with ``certificate_``
        proved anew (exactly) whether or not it verifies."""
        if not isinstance(data, dict) or data.get("format") != (
                "plyds-sklearn PolynomialDSRegressor"):
            raise ValueError("data is not a PolynomialDSRegressor exported by to_dict().")
        if data.get("format_version") != _EXPORT_FORMAT_VERSION:
            raise ValueError(
                f"data has export format version {data.get('format_version')!r} (written "
                f"by plyds-sklearn {data.get('package_version')}); this version reads "
                f"format {_EXPORT_FORMAT_VERSION}: export it again with the version "
                "that wrote it, or refit."
            )
        model = cls(**{key: value for key, value in data["params"].items()
                       if key in cls().get_params()})
        model.attractor_ = np.asarray(data["attractor"], dtype=float)
        model.scale_ = float(data["scale"])
        model.axis_scale_ = np.asarray(data["axis_scale"], dtype=float)
        model.max_demo_speed_ = float(data["max_demo_speed"])
        model.n_features_in_ = len(model.attractor_)
        model.field_exponents_ = np.asarray(data["field_exponents"], dtype=int)
        model.coef_ = np.asarray(data["coef"], dtype=float)
        model.lyapunov_ = PolynomialLyapunov(
            gram=np.asarray(data["lyapunov_gram"], dtype=float),
            exponents=np.asarray(data["lyapunov_exponents"], dtype=int),
            path=str(data["lyapunov_path"]),
        )
        model.alpha_ = half_degree_of_field(model.field_exponents_)
        model.beta_ = int(model.lyapunov_.exponents.sum(axis=1).max())
        model.smoothing_ = float(data["smoothing"])
        model.training_loss_ = float(data["training_loss"])
        # exports written before 21 December 2026 do not say: read as recordings
        model.flow_data_ = bool(data.get("flow_data", False))
        model.fit_history_ = []
        model.n_iter_ = 0
        # the exported G, checked (not trusted) by verify_certificate
        model.certificate_ = unverified_certificate(
            "not yet verified", gram=data["decrease_gram"],
            gram_exponents=data["gram_exponents"], eps=data["eps"])
        model.certificate_ = model._verify_certificate()
        return model

    def time_to_target(self, fraction=0.01):
        """A proved time within which every start in the data's box gets close.

        The data lie in the box ``|x_i - attractor_i| <= axis_scale_[i]``.
        From every start in it, the exact motion (no speed limit) is within
        ``fraction * max(axis_scale_)`` of ``attractor_`` after the returned
        time, in the time units of the training velocities. It follows from
        the proved ``Vdot <= -certificate_.decay_rate * V``, a proved lower
        bound of ``V`` and a bound of ``V`` on the box, all exact
        (:func:`~plyds_sklearn._core._exact.time_to_ball`). The bound is
        global, hence loose; ``decay_rate`` (the parameter) tightens it.

        Parameters
        ----------
        fraction : float in (0, 1), default=0.01

        Returns
        -------
        time : float
            ``inf`` when no decay rate is proved.

        Examples
        --------
        >>> from plyds_sklearn import PolynomialDSRegressor
        >>> from plyds_sklearn.datasets import load_lasa
        >>> sine = load_lasa("Sine")
        >>> model = PolynomialDSRegressor(alpha=2, decay_rate=0.5).fit(sine.data, sine.target)
        >>> bool(model.time_to_target(0.01) < 60.0)  # seconds
        True
        """
        check_is_fitted(self)
        fraction = float(fraction)
        if not 0.0 < fraction < 1.0:
            raise ValueError(f"fraction must be in (0, 1), got {fraction!r}.")
        cert = self.certificate_
        if not cert.verified or self.lyapunov_ is None:
            return float("inf")
        # in the per-axis coordinates u the data fill |u_i| <= 1, and
        # |x - attractor| <= max(axis_scale_) |u|
        return time_to_ball(self.lyapunov_.exponents, self.lyapunov_.gram, cert.decay_rate,
                            np.ones(self.n_features_in_), fraction)

    def lyapunov_value(self, X):
        """The Lyapunov function ``V`` at positions ``X`` (units of ``X``).

        ``V(x) = m(z)^T Q m(z)`` with ``z = (x - attractor_) / axis_scale_``;
        it is zero at the attractor and positive elsewhere.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
            Positions, in the units of the training data.

        Returns
        -------
        V : ndarray of shape (n_samples,)
        """
        U = self._axis_coordinates(X)  # checks the fit first
        return self.lyapunov_(U)

    def lyapunov_derivative(self, X):
        """Time derivative of ``V`` along the learned field at positions ``X``.

        ``Vdot(x) = grad_z V(z) . f(z)`` (per unit of the training data's
        time); the certificate proves it negative away from the attractor.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_dims)
            Positions, in the units of the training data.

        Returns
        -------
        Vdot : ndarray of shape (n_samples,)
        """
        U = self._axis_coordinates(X)
        return np.sum(self.lyapunov_.gradient(U) * self._field(U), axis=1)

    def equations(self, *, precision=4):
        """The learned field and Lyapunov function as readable formulas.

        Parameters
        ----------
        precision : int, default=4
            Significant digits of the coefficients.

        Returns
        -------
        text : str
            One line for the normalisation, one per component of ``f`` and
            one for ``V``.
        """
        check_is_fitted(self)
        n_dims = self.n_features_in_
        names = [f"z{i}" for i in range(n_dims)]
        raw = getattr(self, "feature_names_in_", [f"x{i}" for i in range(n_dims)])
        lines = [
            f"{z} = ({x} - {a:.{precision}g}) / {s:.{precision}g}"
            for z, x, a, s in zip(names, raw, self.attractor_, self.axis_scale_)
        ]
        for i, name in enumerate(names):
            poly = format_polynomial(
                self.field_exponents_, self.coef_[:, i], names, precision=precision
            )
            lines.append(f"d{name}/dt = {poly}")
        expanded = _expand_gram(self.lyapunov_.exponents, self.lyapunov_.gram)
        lines.append(
            "V = " + format_polynomial(*expanded, names, precision=precision)
        )
        return "\n".join(lines)



    def _verify_certificate(self, exact=True):
        # the proof re-checked from the fitted coefficients alone (verify_certificate)
        return verify_polynomial_certificate(self, exact=exact)


def _expand_gram(exponents, gram):
    # m^T Q m as (exponents, coefficients), like monomials merged
    pairs = exponents[:, None, :] + exponents[None, :, :]
    flat = pairs.reshape(-1, exponents.shape[1])
    unique, inverse = np.unique(flat, axis=0, return_inverse=True)
    coef = np.bincount(inverse.ravel(), weights=gram.ravel(), minlength=len(unique))
    order = np.lexsort((-unique.T[::-1]).tolist() + [unique.sum(axis=1)])
    return unique[order], coef[order]
