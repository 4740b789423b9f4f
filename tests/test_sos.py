import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn._core._conic import triangle_indices
from plyds_sklearn._core._lyapunov import lyapunov_gradients
from plyds_sklearn._core._polynomial import evaluate_monomials
from plyds_sklearn._core._sos import check_decrease_certificate, decrease_structure


def _random_spd(n, rng):
    M = rng.normal(size=(n, n))
    return M @ M.T + n * np.eye(n)


def _evaluate(structure, coefficients, Z):
    return evaluate_monomials(Z, structure.monomials.exponents) @ coefficients


@pytest.mark.parametrize("n_dims, alpha, beta", [(1, 2, 1), (2, 3, 1), (2, 2, 2), (3, 2, 2)])
def test_derivative_maps_match_pointwise_derivative(n_dims, alpha, beta):
    rng = np.random.default_rng(alpha + 10 * beta + 100 * n_dims)
    s = decrease_structure(n_dims, alpha, beta)
    Q = _random_spd(s.lyapunov_exponents.shape[0], rng)
    C = rng.normal(size=(s.n_field, n_dims))
    rows, cols = triangle_indices(Q.shape[0])
    by_field = s.derivative_map_for_lyapunov(Q[rows, cols]) @ C.ravel()
    by_lyapunov = s.derivative_map_for_field(C) @ Q[rows, cols]
    assert_allclose(by_field, by_lyapunov, rtol=1e-12, atol=1e-12)

    Z = rng.uniform(-1.5, 1.5, size=(40, n_dims))
    pointwise = np.sum(
        lyapunov_gradients(Z, s.lyapunov_exponents, Q)
        * (evaluate_monomials(Z, s.field_exponents) @ C),
        axis=1,
    )
    assert_allclose(_evaluate(s, by_field, Z), pointwise, rtol=1e-10, atol=1e-9)


def test_gram_map_matches_quadratic_form():
    rng = np.random.default_rng(0)
    s = decrease_structure(2, 2, 2)
    k = s.gram_exponents.shape[0]
    G = rng.normal(size=(k, k))
    G = G + G.T
    rows, cols = triangle_indices(k)
    Z = rng.normal(size=(30, 2))
    w = evaluate_monomials(Z, s.gram_exponents)
    expected = np.einsum("sa,ab,sb->s", w, G, w)
    assert_allclose(_evaluate(s, s.gram_map @ G[rows, cols], Z), expected, rtol=1e-10)


@pytest.mark.parametrize("n_dims, alpha, beta", [(1, 1, 1), (2, 3, 2), (3, 2, 1), (7, 2, 1)])
def test_odd_field_leaves_no_monomial_unmatched(n_dims, alpha, beta):
    # f of degree 2*alpha - 1: grad V . f has even degree 2*(alpha + beta - 1),
    # and every one of its monomials is a product w_a w_b
    s = decrease_structure(n_dims, alpha=alpha, beta=beta)
    assert s.field_exponents.sum(axis=1).max() == 2 * alpha - 1
    assert s.gram_exponents.sum(axis=1).max() == alpha + beta - 1
    assert not s.unmatched.any()
    assert s.monomials.exponents.sum(axis=1).max() == 2 * (alpha + beta - 1)


def test_even_field_leaves_the_odd_top_degree_unmatched():
    s = decrease_structure(2, alpha=3, beta=2, top_degree=6)
    top = s.monomials.exponents[s.unmatched].sum(axis=1)
    assert set(top.tolist()) == {2 * 3 + 2 * 2 - 1}


def _linear_pair(A):
    # V = |z|^2 / 2 on R^2, f = A z (alpha = 1): -Vdot = -z^T A z, G = -(A + A^T)/2
    s = decrease_structure(2, alpha=1, beta=1)
    Q = np.eye(2) / 2
    C = np.zeros((s.n_field, 2))
    C[:2] = A.T  # rows of C are the linear monomials z0, z1
    G = -(A + A.T) / 2
    return s, Q, C, G


def test_valid_certificate_verifies():
    s, Q, C, G = _linear_pair(np.array([[-1.0, 3.0], [-3.0, -2.0]]))
    cert = check_decrease_certificate(s, Q, C, G, eps=1e-2)
    assert cert.verified, cert.message
    assert_allclose(cert.gram_min_eigenvalue, 1.0)
    assert_allclose(cert.lyapunov_min_eigenvalue, 0.5)
    assert cert.matching_residual < 1e-14


def test_solver_mismatch_is_repaired_exactly():
    s, Q, C, G = _linear_pair(np.array([[-1.0, 0.5], [0.0, -2.0]]))
    noisy = G + 1e-7 * np.array([[1.0, -2.0], [-2.0, 3.0]])
    cert = check_decrease_certificate(s, Q, C, noisy, eps=1e-2)
    assert cert.verified and cert.matching_residual > 1e-8
    assert_allclose(cert.gram, G, atol=1e-14)


def test_unstable_field_is_rejected():
    s, Q, C, G = _linear_pair(np.array([[0.5, 0.0], [0.0, -1.0]]))
    cert = check_decrease_certificate(s, Q, C, G, eps=1e-2)
    assert not cert.verified
    assert "eigenvalue of G" in cert.message


def test_indefinite_lyapunov_is_rejected():
    s, _, C, G = _linear_pair(-np.eye(2))
    cert = check_decrease_certificate(s, np.diag([1.0, -0.1]), C, G, eps=1e-2)
    assert not cert.verified
    assert "eigenvalue of Q" in cert.message


def _even_pair():
    # the linear pair in a field of degree 2 (the paper's even degree)
    s = decrease_structure(2, alpha=1, beta=1, top_degree=2)
    _, Q, C_linear, G = _linear_pair(-np.eye(2))
    C = np.zeros((s.n_field, 2))
    C[:2] = C_linear
    return s, Q, C, G


def test_unmatched_top_degree_term_is_rejected():
    # f = -z + (z0^2, 0): grad V . f has a z0^3 term that no SOS in w = z can
    # produce; dropping it (the published code's bug) would "prove" stability
    s, Q, C, G = _even_pair()
    C[2, 0] = 0.3  # coefficient of z0^2 in f_0
    cert = check_decrease_certificate(s, Q, C, G, eps=1e-2)
    assert not cert.verified
    assert cert.top_degree_residual == pytest.approx(0.3)
    assert "top-degree" in cert.message
