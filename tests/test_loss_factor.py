"""The loss factor: exact by blocks, reusable across degrees, singular when it must be."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn._core import _loss_factor, _threads
from plyds_sklearn._core._loss_factor import (
    _QR_BLOCK_ROWS,
    leading_factor,
    regression_factor,
    sample_factor,
)
from plyds_sklearn._core._polynomial import evaluate_monomials, monomial_exponents


@pytest.mark.parametrize("threads", [1, 2])
def test_factor_by_blocks_gives_the_loss_of_every_coefficient(threads, monkeypatch):
    # more samples than three QR blocks, uneven weights and column scales:
    # 1/2 |R C - B|^2 differs from the weighted loss by a constant only,
    # with the blocks factored in one thread or in parallel
    monkeypatch.setattr(_threads, "blas_threads", lambda: threads)
    monkeypatch.setattr(_loss_factor, "_PARALLEL_BLOCKS", 2)  # threads from 2 blocks on
    rng = np.random.default_rng(1)
    n = 3 * _QR_BLOCK_ROWS + 17
    features = evaluate_monomials(rng.uniform(-2, 2, size=(n, 2)),
                                  monomial_exponents(2, 0, 5))
    targets = rng.normal(size=(n, 2))
    weights = rng.uniform(0.1, 1.0, size=n) / n
    R, B, _, whitened = regression_factor(features, targets, weights)
    assert whitened

    def loss(C):
        return 0.5 * weights @ np.sum((features @ C - targets) ** 2, axis=1)

    constant = loss(np.zeros_like(B)) - 0.5 * np.sum(B**2)
    for _ in range(3):
        C = rng.normal(size=B.shape)
        assert_allclose(0.5 * np.sum((R @ C - B) ** 2) + constant, loss(C), rtol=1e-9)


def test_factor_of_the_highest_degree_serves_every_lower_degree():
    # a search factors the samples once: the leading columns of the factor at
    # degree 8, with a penalty folded in afterwards, give the loss at degree 4
    rng = np.random.default_rng(2)
    Z = rng.uniform(-1, 1, size=(500, 2))
    high = evaluate_monomials(Z, monomial_exponents(2, 1, 8))
    n_low = monomial_exponents(2, 1, 4).shape[0]
    low = high[:, :n_low]
    targets = rng.normal(size=(500, 2))
    weights = rng.uniform(0.1, 1.0, size=500)
    weights /= weights.sum()
    penalty = rng.normal(size=(n_low, n_low))
    direct = regression_factor(low, targets, weights, penalty)
    samples = leading_factor(sample_factor(high, targets, weights), high.shape[1], n_low)
    reused = regression_factor(low, targets, weights, penalty, samples=samples)
    for _ in range(3):
        C = rng.normal(size=(n_low, 2))
        assert_allclose(np.sum((reused[0] @ C - reused[1]) ** 2),
                        np.sum((direct[0] @ C - direct[1]) ** 2), rtol=1e-9)


def test_fewer_samples_than_monomials_give_a_singular_square_factor():
    rng = np.random.default_rng(3)
    features = evaluate_monomials(rng.uniform(-1, 1, size=(3, 2)), monomial_exponents(2, 1, 4))
    factor = regression_factor(features, rng.normal(size=(3, 2)), np.full(3, 1 / 3))
    assert factor.R.shape == (14, 14) and factor.B.shape == (14, 2)
    assert not factor.whitened
    # the preconditioner falls back to a column scaling
    transform = factor.transform
    assert np.count_nonzero(transform - np.diag(np.diag(transform))) == 0


def test_unconstrained_field_minimises_the_objective_a_certified_field_is_held_to():
    # field_loss folds the weighted samples and the curvature prior into one
    # factor; its unconstrained minimiser is the weighted ridge-like least
    # squares of the stacked rows, and no certified field does better on it
    from plyds_sklearn._core._certified_fit import (
        constraint_cost,
        field_loss,
        field_objective,
        fit_certified_field,
        unconstrained_coefficients,
    )
    from plyds_sklearn._core._smoothness import curvature_factor, smoothing_box

    rng = np.random.default_rng(3)
    Z = rng.uniform(-1, 1, size=(400, 2))
    Zdot = -Z + 0.3 * np.c_[Z[:, 1] ** 2, -Z[:, 0] * Z[:, 1]] + 0.01 * rng.normal(size=Z.shape)
    weights = rng.uniform(0.5, 1.0, size=len(Z))
    weights /= weights.sum()
    output_scale, smoothing = np.array([1.0, 0.5]), 1e-4
    exponents = monomial_exponents(2, 1, 3)  # the field of alpha=2
    loss = field_loss(Z, Zdot, weights, exponents, output_scale=output_scale,
                      smoothing=smoothing)
    coef = unconstrained_coefficients(loss)

    features = evaluate_monomials(Z, exponents)
    penalty = np.sqrt(2 * smoothing) * curvature_factor(exponents, *smoothing_box(Z))
    rows = np.vstack([np.sqrt(weights)[:, None] * features, penalty])
    targets = np.vstack([np.sqrt(weights)[:, None] * Zdot * output_scale / loss.speed_scale,
                         np.zeros((len(penalty), 2))])
    expected = np.linalg.lstsq(rows, targets, rcond=None)[0] * loss.speed_scale / output_scale
    assert_allclose(coef, expected, rtol=1e-8, atol=1e-10 * np.abs(expected).max())

    def objective(c):
        return 0.5 * np.sum((loss.factor.R @ (c / loss.speed_scale * output_scale)
                             - loss.factor.B) ** 2)

    certified = fit_certified_field(Z, Zdot, alpha=2, beta=1, sample_weight=weights,
                                    output_scale=output_scale, smoothing=smoothing)
    assert certified.certificate.verified
    assert objective(coef) <= objective(certified.coef)
    # constraint_cost measures the same objective from the minimiser's
    assert constraint_cost(loss, coef) == pytest.approx(0.0, abs=1e-12)
    cost = constraint_cost(loss, certified.coef)
    free = field_objective(loss, coef)
    assert cost == pytest.approx((objective(certified.coef) - objective(coef)) / free,
                                 rel=1e-6, abs=1e-9)
