"""The curvature prior: exact Hessian energy, its factor, and its effect on fits."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn._core._loss_factor import regression_factor
from plyds_sklearn._core._polynomial import evaluate_monomials, monomial_exponents
from plyds_sklearn._core._smoothness import (curvature_factor, curvature_gram, default_smoothing,
                                             smoothing_box)
from plyds_sklearn.metrics import paper_mse


def _hessian_energy_by_quadrature(exponents, coef, lower, upper, n_nodes=12):
    # Gauss-Legendre on a tensor grid: exact for the polynomial degrees here
    nodes, weights = np.polynomial.legendre.leggauss(n_nodes)
    axes = [0.5 * (u - l) * nodes + 0.5 * (u + l) for l, u in zip(lower, upper)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(lower))
    w = np.prod(np.stack(np.meshgrid(*[weights / 2] * len(lower), indexing="ij"),
                         axis=-1).reshape(-1, len(lower)), axis=1)
    n_dims = exponents.shape[1]
    energy = np.zeros(len(grid))
    for a in range(n_dims):
        for b in range(n_dims):
            lowered = exponents.copy()
            lowered[:, a] -= 1
            lowered[:, b] -= 1
            scale = exponents[:, a] * (exponents[:, b] - (a == b))
            active = scale != 0
            second = evaluate_monomials(grid, lowered[active]) @ (scale[active] * coef[active])
            energy += second**2
    return float(w @ energy)


@pytest.mark.parametrize("n_dims, degree", [(1, 5), (2, 4), (3, 3)])
def test_curvature_gram_is_the_mean_hessian_energy(n_dims, degree):
    rng = np.random.default_rng(n_dims)
    exponents = monomial_exponents(n_dims, 1, degree)
    coef = rng.normal(size=len(exponents))
    lower = -rng.uniform(0.2, 1.5, n_dims)
    upper = rng.uniform(0.2, 1.5, n_dims)
    S = curvature_gram(exponents, lower, upper)
    assert_allclose(S, S.T, atol=0)
    expected = _hessian_energy_by_quadrature(exponents, coef, lower, upper)
    assert_allclose(coef @ S @ coef, expected, rtol=1e-10)
    L = curvature_factor(exponents, lower, upper)
    assert_allclose(L.T @ L, S, atol=1e-10 * np.abs(S).max())
    # linear monomials have no curvature: the null space
    linear = exponents.sum(axis=1) == 1
    assert_allclose(S[linear], 0.0, atol=0)
    assert L.shape[0] == np.count_nonzero(~linear)


def test_curvature_gram_rejects_an_empty_box():
    with pytest.raises(ValueError, match="upper > lower"):
        curvature_gram(np.array([[2]]), np.zeros(1), np.zeros(1))


def test_smoothing_box_holds_the_data_and_the_attractor():
    Z = np.array([[0.3, 0.5], [1.0, 0.9]])
    lower, upper = smoothing_box(Z)
    assert np.all(lower < 0) and np.all(upper > Z.max(axis=0))
    assert_allclose(upper - lower, 1.2 * np.array([1.0, 0.9]))


def test_penalty_folded_into_the_factor_is_the_penalised_least_squares():
    rng = np.random.default_rng(0)
    exponents = monomial_exponents(2, 1, 4)
    Z = rng.uniform(-1, 1, size=(300, 2))
    features = evaluate_monomials(Z, exponents)
    targets = rng.normal(size=(300, 2))
    weights = np.full(300, 1 / 300)
    penalty = np.sqrt(2 * 1e-2) * curvature_factor(exponents, -np.ones(2), np.ones(2))
    R, B, transform, _ = regression_factor(features, targets, weights, penalty)
    from_factor = np.linalg.solve(R.T @ R, R.T @ B)
    normal = features.T @ (weights[:, None] * features) + penalty.T @ penalty
    direct = np.linalg.solve(normal, features.T @ (weights[:, None] * targets))
    assert_allclose(from_factor, direct, rtol=1e-8, atol=1e-10)
    # the preconditioner whitens the factor
    assert np.linalg.cond(R @ transform) < 1 + 1e-6


def test_smoothing_tames_extrapolation_from_one_demonstration(lasa):
    motion = lasa("CShape")
    train, test = motion.groups == 0, motion.groups != 0
    X, y = motion.data[train], motion.target[train]
    # the lead-in prior off: it tames the extrapolation behind the start as well
    free = PolynomialDSRegressor(alpha=5, smoothing=0, lead_in=0).fit(X, y)
    smooth = PolynomialDSRegressor(alpha=5, lead_in=0).fit(X, y)
    assert free.certificate_.verified and smooth.certificate_.verified
    error_free = paper_mse(motion.target[test], free.predict(motion.data[test]))
    error_smooth = paper_mse(motion.target[test], smooth.predict(motion.data[test]))
    # measured (degree 9): 3.7e6 against 4.4e2 (mm/s)^2
    assert error_smooth < 1e-2 * error_free
    assert smooth.smoothing_ > 0


def test_strong_smoothing_approaches_the_best_linear_field(spiral_demos):
    X, y, _ = spiral_demos
    linear = PolynomialDSRegressor(alpha=1, smoothing=0).fit(X, y)
    stiff = PolynomialDSRegressor(alpha=3, smoothing=1e3).fit(X, y)
    assert stiff.certificate_.verified
    grid = np.random.default_rng(0).uniform(-3, 3, size=(200, 2))
    speed = np.sqrt(np.mean(np.sum(y**2, axis=1)))
    error = np.sqrt(np.mean(np.sum((stiff.predict(grid) - linear.predict(grid)) ** 2, 1)))
    assert error < 1e-2 * speed


def test_auto_smoothing_follows_the_ground_covered_not_the_count(lasa):
    # three demonstrations, then each recorded three times a little apart: the
    # nine recordings cover the ground of three, and are smoothed like them
    from plyds_sklearn._core._demonstrations import covered_demonstrations

    motion = lasa("Sine")
    extent = np.ptp(motion.data, axis=0).max()
    rng = np.random.default_rng(0)
    parts = []
    for demo in motion.demos[:3]:
        for repeat in range(3):
            direction = rng.normal(size=2)
            offset = 0.003 * extent * direction / np.linalg.norm(direction)
            parts.append((demo.pos[::4] + (repeat > 0) * offset, demo.vel[::4]))
    groups = np.repeat(np.arange(9), [len(p) for p, _ in parts])
    X, y = np.vstack([p for p, _ in parts]), np.vstack([v for _, v in parts])
    distinct = groups % 3 == 0
    demos = [np.flatnonzero(groups[distinct] == g) for g in (0, 3, 6)]
    n_covered = covered_demonstrations(X[distinct], demos)
    assert 1.5 < n_covered <= 3.0  # they share their ends near the target
    once = PolynomialDSRegressor(alpha=3, beta=1).fit(X[distinct], y[distinct],
                                                      groups=groups[distinct])
    thrice = PolynomialDSRegressor(alpha=3, beta=1).fit(X, y, groups=groups)
    assert once.smoothing_ == pytest.approx(default_smoothing(n_covered))
    # a count would have given default_smoothing(9), several times less
    assert thrice.smoothing_ == pytest.approx(once.smoothing_, rel=0.2)
    held_out = motion.demos[5]
    speed = np.sqrt(np.mean(np.sum(held_out.vel**2, axis=1)))
    gap = np.sqrt(np.mean(np.sum((once.predict(held_out.pos) - thrice.predict(held_out.pos))**2,
                                 axis=1)))
    assert gap < 0.1 * speed
