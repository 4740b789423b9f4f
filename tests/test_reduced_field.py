"""The f-step with the coefficients eliminated: same optimum, same certificate."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn._core import _certified_fit
from plyds_sklearn._core._certified_fit import _Fitter
from plyds_sklearn._core._conic import SOLVER_TOLERANCE, solve_conic
from plyds_sklearn._core._lyapunov import quadratic_lyapunov_gram
from plyds_sklearn._core._reduced_field import prefer_reduced_program
from plyds_sklearn._core._sos import decrease_structure

from conftest import simulate

# Both programs are solved by the interior point to a relative gap of
# SOLVER_TOLERANCE; on a strongly convex loss that moves the minimiser by
# O(sqrt(gap)) in the loss metric (as for the change-of-units test).
TOL = 10 * np.sqrt(SOLVER_TOLERANCE)


def _cubic_system(n_dims, seed=0):
    # xdot = -(I + S) x - 0.3 x^3 with S skew: globally stable, not polynomial of degree 1
    rng = np.random.default_rng(seed)
    S = rng.normal(size=(n_dims, n_dims))
    A = np.eye(n_dims) + 0.5 * (S - S.T)
    starts = rng.uniform(-1, 1, size=(8, n_dims))
    starts /= np.linalg.norm(starts, axis=1, keepdims=True)
    X, y, _ = simulate(lambda Z: -Z @ A.T - 0.3 * Z**3, starts, dt=0.04, n_steps=60)
    return X, y


def _fitter(X, y, alpha, **kwargs):
    structure = decrease_structure(X.shape[1], alpha, 1)
    weights = np.full(len(X), 1.0 / len(X))
    return _Fitter(X, y, weights, structure, eps=1e-2, lambda1=0.0, lambda2=0.0,
                   solver="CLARABEL", solver_options=None, **kwargs)


@pytest.mark.parametrize("output_scale", [None, [1.0, 3.0, 0.5]])
def test_eliminated_coefficients_give_the_full_programs_optimum(output_scale):
    X, y = _cubic_system(4)
    fitter = _fitter(X, y, alpha=2, output_scale=[1.0, 3.0, 0.5, 2.0] if output_scale else None,
                     smoothing=1e-5)
    assert fitter.eliminate_coefficients  # 136 coefficients, 105 Gram entries
    Q = quadratic_lyapunov_gram(fitter.structure.lyapunov_exponents, min_eigenvalue=2e-2)

    reduced = fitter.field_step(Q, "reduced")
    fitter.eliminate_coefficients = False
    full = fitter.field_step(Q, "full")
    for candidate in (reduced, full):
        assert candidate.certificate.verified, candidate.certificate.message
    assert_allclose(reduced.objective, full.objective, rtol=TOL)  # the f-step's objective
    speed = np.sqrt(np.mean(np.sum(y**2, axis=1)))
    features = fitter.field_loss.features
    difference = features @ (reduced.coef - full.coef)
    assert np.sqrt(np.mean(np.sum(difference**2, axis=1))) < TOL * speed
    # only the Gram matrix went to the solver
    assert fitter.history[0]["step"] == "f-step (reduced)"


def test_fit_with_eliminated_coefficients_matches_the_full_fit(monkeypatch):
    X, y = _cubic_system(4, seed=1)
    # a known system: its equilibrium, where the trajectories head, is the origin
    eliminated = PolynomialDSRegressor(alpha=2, beta=1, attractor=np.zeros(4)).fit(X, y)
    monkeypatch.setattr(_certified_fit, "prefer_reduced_program", lambda *a, **k: False)
    full = PolynomialDSRegressor(alpha=2, beta=1, attractor=np.zeros(4)).fit(X, y)
    assert eliminated.certificate_.verified and full.certificate_.verified
    speed = np.sqrt(np.mean(np.sum(y**2, axis=1)))
    difference = eliminated.predict(X) - full.predict(X)
    assert np.sqrt(np.mean(np.sum(difference**2, axis=1))) < TOL * speed
    # the trajectories of a known system, read as a flow (no tube, no lead-in), are
    # fitted almost exactly: the losses are ~1e-8 of speed**2, where the solvers'
    # own accuracy (relative to the objective's scale, speed**2) dominates
    assert_allclose(eliminated.training_loss_, full.training_loss_, rtol=TOL,
                    atol=1e-8 * speed**2)
    # the certified field converges from far outside the data
    paths = eliminated.rollout(3 * X[::60], dt=0.05, n_steps=400)
    assert np.abs(paths[:, -1]).max() < 1e-2


def test_elimination_is_chosen_where_it_shrinks_the_program():
    seven = decrease_structure(7, 2, 1)  # 833 coefficients, 630 Gram entries
    assert prefer_reduced_program(seven, lambda1=0.0, lambda2=0.0)
    # the elastic net is not a pure least squares in the coefficients
    assert not prefer_reduced_program(seven, lambda1=1e-3, lambda2=0.0)
    assert not prefer_reduced_program(seven, lambda1=0.0, lambda2=1e-3)
    # 2-D defaults: 108 coefficients, 378 Gram entries
    assert not prefer_reduced_program(decrease_structure(2, 5, 2), lambda1=0.0, lambda2=0.0)


def test_a_singular_factor_keeps_the_full_program():
    X, y = _cubic_system(4)
    # three samples for 34 monomials: the loss factor is singular
    fitter = _fitter(X[:3], y[:3], alpha=2)
    assert prefer_reduced_program(fitter.structure, lambda1=0.0, lambda2=0.0)
    assert not fitter.eliminate_coefficients
