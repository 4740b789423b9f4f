"""SEDS, LPV-DS and behavioural cloning: certificates, convergence, accuracy."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import approx_fprime

from plyds_sklearn import BCRegressor, LPVDSRegressor, PolynomialDSRegressor, SEDSRegressor
from plyds_sklearn._mixture import select_n_components
from plyds_sklearn.baselines._seds import _objective, _Parameters
from plyds_sklearn.metrics import paper_mse

MOTIONS = ["Sine", "CShape", "GShape"]
STABLE = {
    "SEDS": lambda: SEDSRegressor(n_components=4, max_iter=150, random_state=0),
    "LPVDS": lambda: LPVDSRegressor(n_components=4, random_state=0),
}


def _box(X, factor):
    low, high = X.min(axis=0), X.max(axis=0)
    center, half = (low + high) / 2, factor * (high - low) / 2
    return center - half, center + half


@pytest.mark.parametrize("objective", ["mse", "likelihood"])
def test_seds_gradient_matches_finite_differences(objective):
    rng = np.random.default_rng(0)
    Z = rng.normal(size=(80, 2))
    Zdot = -Z @ np.array([[1.0, 2.0], [-1.0, 1.0]]).T + 0.1 * rng.normal(size=(80, 2))
    weights = np.full(80, 1 / 80)
    params = _Parameters(3, 2, eps=0.01)
    theta = 0.5 * rng.normal(size=params.size)

    def value(t):
        return _objective(t, params, Z, Zdot, weights, objective)[0]

    analytic = _objective(theta, params, Z, Zdot, weights, objective)[1]
    assert_allclose(analytic, approx_fprime(theta, value, 1e-7), atol=2e-5)


def test_seds_parametrisation_is_exactly_the_stable_set():
    rng = np.random.default_rng(1)
    params = _Parameters(4, 3, eps=0.05)
    A = params.unpack(rng.normal(size=params.size))["A"]
    for A_k in A:
        assert np.linalg.eigvalsh(A_k + A_k.T).max() <= -2 * 0.05 + 1e-12
    # and any stable A is representable: pack then unpack returns it
    stable = np.array([-np.eye(3) * 0.5 + np.triu(rng.normal(size=(3, 3)), 1)])
    stable -= np.transpose(np.triu(stable[0], 1))[None]  # make the extra part skew
    params1 = _Parameters(1, 3, eps=0.05)
    theta = params1.pack([0.0], np.zeros((1, 3)), np.eye(3)[None], stable, np.eye(3)[None])
    assert_allclose(params1.unpack(theta)["A"], stable, atol=1e-10)


@pytest.mark.parametrize("method", sorted(STABLE))
@pytest.mark.parametrize("name", MOTIONS)
def test_stable_baselines_are_certified_and_converge(method, name, lasa):
    motion = lasa(name)
    model = STABLE[method]().fit(motion.data, motion.target)
    cert = model.certificate_
    assert cert.verified, cert.message
    assert np.all(cert.max_eigenvalues < 0)
    P = cert.lyapunov_matrix
    rng = np.random.default_rng(0)
    # independently: Vdot = 2 z^T P f(z) < 0 on a box 20x the data range
    low, high = _box(motion.data, 20.0)
    X = rng.uniform(low, high, size=(5000, 2))
    Z = (X - model.attractor_) / model.scale_
    vdot = 2 * np.sum((Z @ P) * model.predict(X), axis=1)
    assert np.all(vdot < 0)
    assert_allclose(model.predict(model.attractor_[None]), 0.0, atol=1e-12)
    low, high = _box(motion.data, 5.0)
    paths = model.rollout(rng.uniform(low, high, size=(500, 2)), dt=0.05, n_steps=3000)
    assert np.linalg.norm(paths[:, -1] - model.attractor_, axis=1).max() < 0.5


def test_seds_is_a_special_case_with_identity_lyapunov(lasa):
    motion = lasa("Sine")
    model = STABLE["SEDS"]().fit(motion.data, motion.target)
    assert_allclose(model.certificate_.lyapunov_matrix, np.eye(2))
    assert_allclose(model.priors_.sum(), 1.0)
    assert model.covariances_.shape == (4, 2, 2)


def test_lpvds_learned_lyapunov_helps_on_angle(lasa):
    # Angle moves away from its target for a while: |x|^2 (SEDS) cannot
    # decrease along it, a learned quadratic V can
    motion = lasa("Angle")
    seds = SEDSRegressor(n_components=5, max_iter=150, random_state=0)
    lpvds = LPVDSRegressor(n_components=5, random_state=0)
    mse = {}
    for model in (seds, lpvds):
        model.fit(motion.data, motion.target)
        mse[type(model).__name__] = paper_mse(motion.target, model.predict(motion.data))
    P = lpvds.lyapunov_matrix_
    assert np.linalg.eigvalsh(P)[0] < 0.9 * np.linalg.eigvalsh(P)[-1]  # not isotropic
    assert mse["LPVDSRegressor"] < mse["SEDSRegressor"]


def test_seds_likelihood_objective(spiral_demos):
    X, y, _ = spiral_demos
    model = SEDSRegressor(n_components=2, objective="likelihood", random_state=0).fit(X, y)
    assert model.certificate_.verified
    assert model.score(X, y) > 0.95


def test_auto_components_use_bic(spiral_demos):
    X, y, _ = spiral_demos
    model = LPVDSRegressor(max_components=4, random_state=0).fit(X, y)
    Z = (X - model.attractor_) / model.scale_
    assert model.n_components_ == select_n_components(Z, 4, random_state=0)
    assert 1 <= model.n_components_ <= 4


def test_too_many_components(spiral_demos):
    X, y, _ = spiral_demos
    with pytest.raises(ValueError, match="exceeds the number of samples"):
        LPVDSRegressor(n_components=5000).fit(X, y)


def test_bc_fits_training_data_and_has_no_guarantee(lasa):
    motion = lasa("Sine")
    X, y = motion.data[::5], motion.target[::5]
    model = BCRegressor(hidden_layer_sizes=(128, 128), learning_rate_init=1e-3,
                        max_iter=200, random_state=0).fit(X, y)
    # the accuracy-only baseline fits the training data at least as well as
    # the certified polynomial (R^2 ~ 0.9 is the ceiling: the 7 demonstrations
    # pass the same places at different speeds)
    certified = PolynomialDSRegressor(alpha=3).fit(X, y)
    assert paper_mse(y, model.predict(X)) <= 1.05 * paper_mse(y, certified.predict(X))
    assert model.score(X, y) > 0.85
    assert not hasattr(model, "certificate_")
    assert "no stability guarantee" in BCRegressor.__doc__
    # nothing pins the attractor: the network does not vanish there
    assert np.linalg.norm(model.predict(np.zeros((1, 2)))) > 1e-6


def test_seds_on_one_demonstration(lasa):
    # components collapsing onto one curve made a covariance singular
    # (LinAlgError, found by the one-demo benchmark); scales are now floored
    motion = lasa("GShape")
    train = motion.groups == 1
    model = SEDSRegressor(max_iter=200, random_state=0).fit(
        motion.data[train], motion.target[train]
    )
    assert model.certificate_.verified
    assert np.all(np.isfinite(model.predict(motion.data)))
