"""C export: the header compiles cleanly and agrees with predict and V on 10 000 states."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn import (
    BCRegressor,
    LPVDSRegressor,
    PolynomialDSRegressor,
    PolynomialDSRegressorCV,
    SEDSRegressor,
)
from plyds_sklearn.export import to_c
from plyds_sklearn.export._build import compiled_header, find_compiler

pytestmark = pytest.mark.skipif(find_compiler() is None,
                                reason="no C compiler (cc) on this machine")

def compile_header(source, prefix, n_dims, directory):
    velocity, lyapunov, printed = compiled_header(source, prefix, n_dims, directory)
    assert printed == "", printed  # -Wall -Wextra -pedantic: not one warning
    return velocity, lyapunov


def _spiral_3d(n=4, seed=0):
    rng = np.random.default_rng(seed)
    A = np.array([[-1.0, 2.0, 0.0], [-2.0, -1.0, 0.5], [0.0, -0.5, -0.8]])
    X, V, groups = [], [], []
    for k in range(n):
        x = 40.0 * rng.uniform(-1, 1, size=3)
        for _ in range(150):
            v = x @ A.T - 1e-3 * np.sum(x**2) * x
            X.append(x.copy())
            V.append(v)
            groups.append(k)
            x = x + 0.02 * v
    return np.array(X), np.array(V), np.array(groups)


def _states(X, n=10_000, seed=0):
    low, high = X.min(axis=0), X.max(axis=0)
    center, half = (low + high) / 2, 1.5 * (high - low)
    rng = np.random.default_rng(seed)
    return np.vstack([X[:: max(1, len(X) // 500)],
                      rng.uniform(center - half, center + half, size=(n, X.shape[1]))])


@pytest.fixture(scope="module")
def models(lasa):
    sine = lasa("Sine")
    X2, y2 = sine.data[sine.groups < 4], sine.target[sine.groups < 4]
    X3, y3, g3 = _spiral_3d()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {
            "PLYDS 2-D": (PolynomialDSRegressor().fit(X2, y2), X2),
            "PLYDS 3-D": (PolynomialDSRegressor().fit(X3, y3, groups=g3), X3),
            "PLYDS-CV": (PolynomialDSRegressorCV(alphas=[3], betas=[2], smoothings=[1e-5])
                         .fit(X2, y2), X2),
            "LPV-DS": (LPVDSRegressor(random_state=0).fit(X2, y2), X2),
            "SEDS": (SEDSRegressor(n_components=3, max_iter=50, random_state=0).fit(X2, y2), X2),
        }


@pytest.mark.parametrize("name", ["PLYDS 2-D", "PLYDS 3-D", "PLYDS-CV", "LPV-DS", "SEDS"])
def test_compiled_header_agrees_with_predict_and_lyapunov(models, name, tmp_path):
    model, X = models[name]
    velocity, lyapunov = compile_header(to_c(model, prefix="policy"), "policy",
                                        model.n_features_in_, tmp_path)
    states = _states(X)
    expected = model.predict(states)
    assert_allclose(velocity(states), expected, rtol=0, atol=1e-10 * np.abs(expected).max())
    if isinstance(model, LPVDSRegressor):
        Z = (states - model.attractor_) / model.scale_
        V = np.einsum("si,ij,sj->s", Z, model.lyapunov_matrix_, Z)
    elif isinstance(model, SEDSRegressor):
        V = np.sum(((states - model.attractor_) / model.scale_) ** 2, axis=1)
    else:
        V = model.lyapunov_value(states)
    assert_allclose(lyapunov(states), V, rtol=0, atol=1e-10 * V.max())
    assert lyapunov(model.attractor_[None])[0] == 0.0
    assert_allclose(velocity(model.attractor_[None]), 0.0, atol=1e-12)


def test_the_speed_limit_is_baked_in(models, tmp_path):
    model, X = models["PLYDS 2-D"]
    velocity, _ = compile_header(to_c(model, prefix="capped", max_speed=25.0), "capped", 2,
                                 tmp_path)
    states = _states(X, n=2000)
    step = model.velocity_function(max_speed=25.0)
    expected = np.array([step(x) for x in states])
    got = velocity(states)
    assert_allclose(got, expected, rtol=0, atol=1e-10 * 25.0)
    assert np.linalg.norm(got, axis=1).max() <= 25.0 * (1 + 1e-12)


def test_the_header_is_written_and_names_its_proof(models, tmp_path):
    model, _ = models["PLYDS 2-D"]
    path = tmp_path / "sine.h"
    source = to_c(model, path, prefix="sine")
    assert path.read_text() == source
    assert "certificate verified (exact proof)" in source
    assert "#ifndef SINE_H_" in source and "double sine_lyapunov(const double *x)" in source


def test_bad_requests_are_rejected(models, lasa):
    model, X = models["PLYDS 2-D"]
    for prefix in ("2fast", "my-policy", "", None):
        with pytest.raises(ValueError, match="prefix must be a C identifier"):
            to_c(model, prefix=prefix)
    for bad in (0.0, -1.0, np.inf):
        with pytest.raises(ValueError, match="max_speed must be positive"):
            to_c(model, max_speed=bad)
    sine = lasa("Sine")
    bc = BCRegressor(hidden_layer_sizes=(8,), max_iter=5, random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bc.fit(sine.data[:500], sine.target[:500])
    with pytest.raises(TypeError, match="to_c exports"):
        to_c(bc)
    with pytest.raises(Exception, match="not fitted"):
        to_c(PolynomialDSRegressor())


def test_a_field_without_some_coordinate_builds_without_warnings(models, tmp_path):
    # the second component zero: u1 may go unused; the header must still build
    # cleanly and evaluate what predict does (the certificate no longer holds)
    import copy

    model = copy.deepcopy(models["PLYDS 2-D"][0])
    model.coef_[:, 1] = 0.0
    model.coef_[model.field_exponents_[:, 1] > 0, :] = 0.0
    velocity, _ = compile_header(to_c(model, prefix="flat"), "flat", 2, tmp_path)
    states = _states(models["PLYDS 2-D"][1], n=500)
    expected = model.predict(states)
    assert_allclose(velocity(states), expected, rtol=0, atol=1e-10 * np.abs(expected).max())
