import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.preprocessing import PolynomialFeatures

from plyds_sklearn._core._polynomial import (
    MonomialIndex,
    evaluate_monomials,
    format_polynomial,
    monomial_exponents,
    monomial_jacobian,
)


@pytest.mark.parametrize("n_dims, degree", [(1, 4), (2, 6), (3, 4)])
def test_monomials_match_polynomial_features(n_dims, degree):
    Z = np.random.default_rng(0).normal(size=(50, n_dims))
    exponents = monomial_exponents(n_dims, 1, degree)
    reference = PolynomialFeatures(degree, include_bias=False).fit(Z)
    assert_allclose(exponents, reference.powers_)
    assert_allclose(evaluate_monomials(Z, exponents), reference.transform(Z), rtol=1e-12)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    Z = rng.uniform(-1, 1, size=(20, 3))
    exponents = monomial_exponents(3, 1, 4)
    jac = monomial_jacobian(Z, exponents)
    h = 1e-6
    for i in range(3):
        step = np.zeros(3)
        step[i] = h
        numeric = (evaluate_monomials(Z + step, exponents)
                   - evaluate_monomials(Z - step, exponents)) / (2 * h)
        assert_allclose(jac[:, :, i], numeric, atol=1e-8)


def test_monomial_index_round_trip_and_unknown():
    exponents = monomial_exponents(2, 0, 3)
    index = MonomialIndex(exponents, max_degree=3)
    ids = index.ids(exponents)
    assert_allclose(index.exponents[ids], exponents)
    with pytest.raises(KeyError):
        index.ids(np.array([[4, 0]]))


def test_format_polynomial():
    exponents = np.array([[1, 0], [1, 1], [0, 2]])
    text = format_polynomial(exponents, [-1.5, 0.0, 2.0], ["x", "y"])
    assert text == "-1.5*x + 2*y^2"
    assert format_polynomial(exponents, [0, 0, 0], ["x", "y"]) == "0"


@pytest.mark.parametrize("n_dims, degree", [(1, 5), (2, 8), (3, 6), (7, 4)])
def test_recurrence_and_power_table_agree(n_dims, degree):
    # many points take the recurrence (one product per monomial), few the table
    from plyds_sklearn._core._polynomial import (
        _RECURRENCE_MIN_POINTS,
        _evaluate_from_powers,
        _power_table,
    )

    exponents = monomial_exponents(n_dims, 0, degree)
    Z = np.random.default_rng(0).uniform(-2, 2, size=(_RECURRENCE_MIN_POINTS + 5, n_dims))
    table = _evaluate_from_powers(_power_table(Z, degree), exponents)
    # products in another order: equal to a few roundings of each monomial
    assert_allclose(evaluate_monomials(Z, exponents), table, rtol=1e-13)
    assert_allclose(evaluate_monomials(Z[:3], exponents), table[:3], rtol=0)


def test_basis_without_its_lower_monomials_still_evaluates():
    exponents = np.array([[3, 0], [1, 2], [0, 5]])  # no parents in the basis
    Z = np.random.default_rng(1).uniform(-1, 1, size=(200, 2))
    expected = np.stack([Z[:, 0] ** 3, Z[:, 0] * Z[:, 1] ** 2, Z[:, 1] ** 5], axis=1)
    assert_allclose(evaluate_monomials(Z, exponents), expected, rtol=1e-13)
