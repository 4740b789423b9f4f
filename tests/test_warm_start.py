"""warm_start: a refit after one more demonstration starts from the previous V."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn import PolynomialDSRegressor, verify_certificate
from plyds_sklearn.exceptions import DemonstrationWarning
from plyds_sklearn._core._lyapunov import lyapunov_values, rescaled_lyapunov_gram
from plyds_sklearn.metrics import paper_mse


def test_rescaled_gram_is_the_same_function_in_the_new_coordinates():
    from plyds_sklearn._core._polynomial import monomial_exponents

    rng = np.random.default_rng(0)
    E = monomial_exponents(3, 1, 2)
    M = rng.normal(size=(len(E), len(E)))
    Q = M @ M.T + np.eye(len(E))
    Q /= np.trace(Q)
    ratio = np.array([1.3, 0.8, 1.05])  # new scale / old scale
    Z_new = rng.uniform(-1, 1, size=(200, 3))
    rescaled = rescaled_lyapunov_gram(E, Q, ratio)
    assert_allclose(np.trace(rescaled), 1.0)
    old = lyapunov_values(Z_new * ratio, E, Q)
    new = lyapunov_values(Z_new, E, rescaled)
    assert_allclose(new / old, (new / old)[0], rtol=1e-12)  # one positive factor


@pytest.mark.parametrize("name", ["Sine", "Angle"])
def test_refit_after_one_more_demonstration_is_as_good_as_a_cold_fit(lasa, name):
    motion = lasa(name)
    X, y, g = motion.data, motion.target, motion.groups
    first, more, test = g < 4, g < 5, g >= 5
    warm = PolynomialDSRegressor(warm_start=True).fit(X[first], y[first], groups=g[first])
    assert not warm.lyapunov_.path.startswith("warm start")  # the first fit is cold
    warm.fit(X[more], y[more], groups=g[more])
    cold = PolynomialDSRegressor().fit(X[more], y[more], groups=g[more])
    assert warm.lyapunov_.path.startswith("warm start")
    assert warm.certificate_.verified and warm.certificate_.proof == "exact"
    assert verify_certificate(warm).verified
    # no data V-steps: fewer conic solves than the cold fit's
    assert len(warm.fit_history_) < len(cold.fit_history_)
    warm_mse = paper_mse(y[test], warm.predict(X[test]))
    cold_mse = paper_mse(y[test], cold.predict(X[test]))
    assert warm_mse <= 1.01 * cold_mse, (warm_mse, cold_mse)


def test_warm_start_falls_back_to_a_cold_fit_when_nothing_carries_over(lasa):
    motion = lasa("Sine")
    X, y = motion.data[motion.groups < 3], motion.target[motion.groups < 3]
    model = PolynomialDSRegressor(alpha=2, beta=1, warm_start=True).fit(X, y)
    model.set_params(alpha=3).fit(X, y)  # other degrees: another basis
    assert not model.lyapunov_.path.startswith("warm start")
    with pytest.warns(DemonstrationWarning):  # a target far off
        model.set_params(attractor=np.array([20.0, 10.0])).fit(X, y)
    assert not model.lyapunov_.path.startswith("warm start")
    model.set_params(attractor="auto", warm_start=False).fit(X, y)
    assert not model.lyapunov_.path.startswith("warm start")
    model.set_params(warm_start=True).fit(X, y)
    assert model.lyapunov_.path.startswith("warm start")


def test_a_target_moved_a_little_by_the_new_demonstration_still_starts_warm(lasa):
    # recordings that end a little apart: the "auto" target, their mean final
    # position, moves with every demonstration added
    motion = lasa("Sine")
    offsets = np.array([[0.4, -0.3], [-0.2, 0.5], [0.3, 0.2], [-0.5, -0.1], [0.1, 0.4],
                        [0.0, -0.4], [-0.3, 0.0]])
    X, y, g = motion.data + offsets[motion.groups], motion.target, motion.groups
    first, more, test = g < 4, g < 5, g >= 5
    warm = PolynomialDSRegressor(alpha=2, beta=1, warm_start=True)
    before = warm.fit(X[first], y[first], groups=g[first]).attractor_.copy()
    warm.fit(X[more], y[more], groups=g[more])
    assert np.linalg.norm(warm.attractor_ - before) > 1e-3  # the target moved ...
    assert warm.lyapunov_.path.startswith("warm start")  # ... and V carried over
    cold = PolynomialDSRegressor(alpha=2, beta=1).fit(X[more], y[more], groups=g[more])
    assert_allclose(warm.attractor_, cold.attractor_)
    assert warm.certificate_.verified and warm.certificate_.proof == "exact"
    warm_mse = paper_mse(y[test], warm.predict(X[test]))
    cold_mse = paper_mse(y[test], cold.predict(X[test]))
    assert warm_mse <= 1.01 * cold_mse, (warm_mse, cold_mse)


def test_the_cv_refit_starts_warm_and_chooses_as_a_cold_search(lasa):
    from plyds_sklearn import PolynomialDSRegressorCV

    motion = lasa("Angle")
    X, y, g = motion.data[::2], motion.target[::2], motion.groups[::2]
    first, more, test = g < 4, g < 5, g >= 5
    grid = dict(alphas=[2], betas=[1], smoothings=[1e-5, 1e-4])
    warm = PolynomialDSRegressorCV(**grid, warm_start=True)
    warm.fit(X[first], y[first], groups=g[first])
    assert not warm.lyapunov_.path.startswith("warm start")
    warm.fit(X[more], y[more], groups=g[more])
    cold = PolynomialDSRegressorCV(**grid).fit(X[more], y[more], groups=g[more])
    # the search is the same; only the refit of the chosen candidate starts warm
    assert warm.best_index_ == cold.best_index_
    assert warm.lyapunov_.path.startswith("warm start")
    assert len(warm.fit_history_) < len(cold.fit_history_)
    assert warm.certificate_.verified and warm.certificate_.proof == "exact"
    warm_mse = paper_mse(y[test], warm.predict(X[test]))
    cold_mse = paper_mse(y[test], cold.predict(X[test]))
    assert warm_mse <= 1.01 * cold_mse, (warm_mse, cold_mse)


def test_no_refinement_round_starts_once_the_objective_is_at_its_floor():
    from plyds_sklearn._core._certified_fit import (
        field_objective,
        fit_certified_field,
        unconstrained_coefficients,
    )

    # samples of a stable linear field: the unconstrained fit is certified already
    rng = np.random.default_rng(0)
    Z = rng.uniform(-1, 1, size=(400, 2))
    Zdot = Z @ np.array([[-1.0, 0.4], [-0.4, -0.8]]).T + 0.01 * rng.normal(size=Z.shape)
    options = dict(alpha=2, beta=1, tol=1e-2)
    full = fit_certified_field(Z, Zdot, **options)
    short = fit_certified_field(Z, Zdot, stop_at_floor=True, **options)
    assert full.n_iter >= 1 and short.n_iter == 0
    assert len(short.history) < len(full.history)
    assert short.certificate.verified and short.certificate.proof == "exact"
    floor = field_objective(short.field_loss, unconstrained_coefficients(short.field_loss))
    reached = field_objective(short.field_loss, short.coef)
    # within tol of the floor, hence within tol of what any round could reach
    assert floor <= reached <= floor / (1 - options["tol"])
    assert field_objective(full.field_loss, full.coef) >= floor * (1 - 1e-9)
