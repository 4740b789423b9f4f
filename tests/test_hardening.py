"""Bad input gets a precise error; unusual but valid input a certified fit; the
certificate can be re-checked by anyone; fits persist and are deterministic."""

import json
import pickle
import subprocess
import sys
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from sklearn.base import clone

from plyds_sklearn import (
    BCRegressor,
    CertificateError,
    LPVDSRegressor,
    PolynomialDSRegressor,
    PolynomialLSRegressor,
    SEDSRegressor,
    verify_certificate,
)

from conftest import simulate

FAST = {
    "PLYDS": PolynomialDSRegressor(alpha=1, beta=1),
    "SEDS": SEDSRegressor(n_components=2, max_iter=50, random_state=0),
    "LPV-DS": LPVDSRegressor(n_components=2, random_state=0),
    "BC": BCRegressor(hidden_layer_sizes=(8,), max_iter=20, random_state=0),
    "LS": PolynomialLSRegressor(alpha=1),
}
CERTIFIED = ("PLYDS", "SEDS", "LPV-DS")


@pytest.fixture(scope="module")
def data(spiral_demos):
    X, y, _ = spiral_demos
    return X[::3], y[::3]


def _with(array, index, value):
    out = np.array(array, dtype=float)
    out[index] = value
    return out


# (case, estimators it applies to, builder of the fit arguments, error, match)
BAD_FITS = [
    ("NaN in X", None, lambda X, y: (_with(X, (3, 1), np.nan), y), "NaN"),
    ("inf in X", None, lambda X, y: (_with(X, (3, 0), np.inf), y), "infinity"),
    ("NaN in y", None, lambda X, y: (X, _with(y, (0, 0), np.nan)), "NaN"),
    ("inf in y", None, lambda X, y: (X, _with(y, (5, 1), -np.inf)), "infinity"),
    ("empty", None, lambda X, y: (X[:0], y[:0]), "0 sample"),
    ("one sample", None, lambda X, y: (X[:1], y[:1]), "minimum of 2"),
    ("lengths differ", None, lambda X, y: (X, y[:-1]), "inconsistent numbers"),
    ("1-D y for 2-D X", None, lambda X, y: (X, y[:, 0]), "same shape"),
    ("y of another width", None, lambda X, y: (X, np.hstack([y, y])), "same shape"),
    ("complex X", None, lambda X, y: (X + 1j, y), "[Cc]omplex"),
    ("object strings", None, lambda X, y: (np.full(X.shape, "a", dtype=object), y),
     "could not convert"),
    ("constant X", None, lambda X, y: (np.ones_like(X), y), "same point"),
    ("zero velocities", None, lambda X, y: (X, np.zeros_like(y)), "zero everywhere"),
]
BAD_PARAMS = [
    ("attractor of the wrong length", None, {"attractor": [0.0, 0.0, 0.0]},
     ValueError, "attractor must be"),
    ("non-finite attractor", None, {"attractor": [np.nan, 0.0]}, ValueError,
     "attractor must be"),
    ("non-integer degree", ("PLYDS", "LS"), {"alpha": 2.5}, ValueError, "alpha"),
    ("negative degree", ("PLYDS", "LS"), {"alpha": -1}, ValueError, "alpha"),
    ("beta zero", ("PLYDS",), {"beta": 0}, ValueError, "beta"),
    ("unknown solver", ("PLYDS", "LPV-DS"), {"solver": "NO_SUCH_SOLVER"}, ValueError,
     "CLARABEL, SCS"),
    ("unknown solver option", ("PLYDS", "LPV-DS"), {"solver_options": {"bogus": 1}},
     ValueError, "valid settings: .*max_iter"),
    ("missing optional solver", ("PLYDS",), {"solver": "MOSEK"}, ValueError,
     "not installed"),
    ("eps too large", ("PLYDS",), {"eps": 0.9}, ValueError, "eps"),
    ("negative tube", ("PLYDS",), {"tube_width": -0.1}, ValueError, "tube_width"),
    ("lead-in too long", ("PLYDS",), {"lead_in": 0.8}, ValueError, "lead_in"),
    ("trim of the whole start", ("PLYDS",), {"trim_start": 1.0}, ValueError, "trim_start"),
]


@pytest.mark.parametrize("name", list(FAST))
@pytest.mark.parametrize("case, only, build, match", BAD_FITS, ids=[c[0] for c in BAD_FITS])
def test_bad_data_is_rejected_before_any_work(name, case, only, build, match, data):
    X, y = build(*data)
    with pytest.raises(ValueError, match=match):
        clone(FAST[name]).fit(X, y)


@pytest.mark.parametrize("name", list(FAST))
@pytest.mark.parametrize("case, only, params, error, match", BAD_PARAMS,
                         ids=[c[0] for c in BAD_PARAMS])
def test_bad_parameters_are_rejected(name, case, only, params, error, match, data):
    if only is not None and name not in only:
        pytest.skip(f"{name} has no such parameter")
    if "MOSEK" in str(params):
        import cvxpy

        if "MOSEK" in cvxpy.installed_solvers():
            pytest.skip("MOSEK is installed here")
    with pytest.raises(error, match=match):
        clone(FAST[name]).set_params(**params).fit(*data)


def test_unknown_solver_fails_before_solving(data, monkeypatch):
    import plyds_sklearn._core._certified_fit as core

    calls = []
    monkeypatch.setattr(core, "solve_conic", lambda *a, **k: calls.append(1))
    with pytest.raises(ValueError, match="no_such"):
        PolynomialDSRegressor(alpha=1, solver="no_such").fit(*data)
    assert calls == []


@pytest.mark.parametrize("name", list(FAST))
def test_bad_prediction_and_rollout_inputs(name, data):
    X, y = data
    model = clone(FAST[name]).fit(X, y)
    with pytest.raises(ValueError, match="features"):
        model.predict(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="NaN"):
        model.predict(_with(X[:4], (1, 1), np.nan))
    with pytest.raises(ValueError, match="coordinates"):
        model.rollout(np.zeros((2, 3)), dt=0.1, n_steps=3)
    with pytest.raises(ValueError, match="infinity|NaN"):
        model.rollout([[np.inf, 0.0]], dt=0.1, n_steps=3)
    with pytest.raises(ValueError, match="dt"):
        model.rollout(X[:1], dt=-1.0, n_steps=3)


def _line(n=200):
    t = np.linspace(1.0, 0.0, n)[:, None]
    return np.hstack([3 * t, -2 * t]), np.tile([-3.0, 2.0], (n, 1))


UNUSUAL = {
    "data on a line in 2-D": lambda X, y: _line(),
    "huge units": lambda X, y: (1e9 * X, 1e9 * y),
    "tiny units": lambda X, y: (1e-9 * X, 1e-9 * y),
    "duplicated rows": lambda X, y: (np.vstack([X, X]), np.vstack([y, y])),
    "a list of lists": lambda X, y: (X.tolist(), y.tolist()),
}


@pytest.mark.parametrize("name", CERTIFIED)
@pytest.mark.parametrize("case", list(UNUSUAL))
def test_unusual_but_valid_input_gives_a_certified_fit(name, case, data):
    X, y = UNUSUAL[case](*data)
    model = clone(FAST[name]).fit(X, y)
    assert model.certificate_.verified and verify_certificate(model).verified
    X = np.asarray(X, dtype=float)
    prediction = model.predict(X[:10])
    assert np.all(np.isfinite(prediction))
    path = model.rollout(X[:1], dt=0.05, n_steps=400)[0]
    assert np.linalg.norm(path[-1]) < 0.5 * np.linalg.norm(path[0])


def test_a_far_attractor_is_certified_or_refused_clearly(data):
    X, y = data
    model = PolynomialDSRegressor(alpha=1, beta=1, attractor=[50.0, 50.0])
    try:
        model.fit(X, y)
    except CertificateError as exc:
        assert "could not certify" in str(exc)
    else:
        assert verify_certificate(model).verified


# --- the certificate, re-checked from the coefficients alone ----------------


@pytest.mark.parametrize("name", CERTIFIED)
def test_verify_certificate_rechecks_a_pickled_model(name, data):
    model = pickle.loads(pickle.dumps(clone(FAST[name]).fit(*data)))
    certificate = verify_certificate(model)
    assert certificate.verified
    assert certificate.decrease_rate == pytest.approx(model.certificate_.decrease_rate,
                                                      rel=1e-6)


def test_tampered_coefficients_fail_the_recheck(data):
    model = PolynomialDSRegressor(alpha=2, beta=1).fit(*data)
    model.coef_ = model.coef_.copy()
    model.coef_[0] += 10 * np.abs(model.coef_).max()  # push outward along the axes
    assert not verify_certificate(model).verified
    top = PolynomialDSRegressor(alpha=2, beta=1).fit(*data)
    top.coef_ = top.coef_.copy()
    top.coef_[-1, 0] += 1.0  # a top-degree term no sum of squares can match
    assert not verify_certificate(top).verified
    seds = clone(FAST["SEDS"]).fit(*data)
    seds.A_ = -seds.A_  # every linear system unstable
    assert not verify_certificate(seds).verified


def test_estimators_without_a_certificate_say_so(data):
    with pytest.raises(TypeError, match="no stability certificate"):
        verify_certificate(clone(FAST["BC"]).fit(*data))


def test_portable_export_round_trips_through_json(data):
    model = PolynomialDSRegressor(alpha=2, beta=2, attractor=[0.0, 0.0]).fit(*data)
    exported = json.loads(json.dumps(model.to_dict()))
    loaded = PolynomialDSRegressor.from_dict(exported)
    X = data[0]
    assert_allclose(loaded.predict(X), model.predict(X), rtol=1e-12, atol=1e-12)
    assert_allclose(loaded.lyapunov_value(X), model.lyapunov_value(X), rtol=1e-12)
    assert loaded.certificate_.verified
    # the certificate in the file is checked, not trusted
    broken = json.loads(json.dumps(exported))
    broken["coef"][0][0] += 100.0
    with pytest.raises(CertificateError, match="does not verify"):
        PolynomialDSRegressor.from_dict(broken)
    with pytest.raises(ValueError, match="format version"):
        PolynomialDSRegressor.from_dict({**exported, "format_version": 99})


# --- persistence and determinism across processes ----------------------------

_CHILD = """
import pickle, sys, numpy as np
from threadpoolctl import threadpool_limits
model, X, threads = pickle.loads(sys.stdin.buffer.read())
with threadpool_limits(threads):
    fitted = pickle.loads(pickle.dumps(model)).fit(*X) if X is not None else None
sys.stdout.buffer.write(pickle.dumps(fitted))
"""


def _in_child(payload):
    result = subprocess.run([sys.executable, "-c", _CHILD], input=pickle.dumps(payload),
                            capture_output=True, check=True)
    return pickle.loads(result.stdout)


@pytest.mark.parametrize("name", ["PLYDS", "SEDS", "LPV-DS"])
def test_fits_are_deterministic_across_processes_and_thread_counts(name, data):
    here = clone(FAST[name]).fit(*data)
    one = _in_child((clone(FAST[name]), data, 1))
    two = _in_child((clone(FAST[name]), data, 2))
    X = data[0]
    assert_allclose(one.predict(X), here.predict(X), rtol=1e-9, atol=1e-12)
    assert_allclose(two.predict(X), here.predict(X), rtol=1e-9, atol=1e-12)


def test_a_model_pickled_by_another_version_says_so(data):
    model = PolynomialDSRegressor(alpha=1, beta=1).fit(*data)
    state = model.__getstate__()
    state["_plyds_version"] = "0.0.1"
    loaded = PolynomialDSRegressor.__new__(PolynomialDSRegressor)
    with pytest.warns(UserWarning, match="pickled by plyds-sklearn 0.0.1.*verify_certificate"):
        loaded.__setstate__(state)
    assert_allclose(loaded.predict(data[0]), model.predict(data[0]))


# --- properties over random stable systems ------------------------------------


def _stable_matrix(draw, n_dims):
    values = draw(st.lists(st.floats(-1, 1), min_size=2 * n_dims * n_dims,
                           max_size=2 * n_dims * n_dims))
    M = np.reshape(values[: n_dims * n_dims], (n_dims, n_dims))
    S = np.reshape(values[n_dims * n_dims:], (n_dims, n_dims))
    # -(M M^T + I/2) + a skew part: every eigenvalue has real part <= -1/2
    return -(M @ M.T + 0.5 * np.eye(n_dims)) + (S - S.T)


@st.composite
def stable_systems(draw):
    n_dims = draw(st.integers(2, 3))
    A = _stable_matrix(draw, n_dims)
    cubic = draw(st.floats(0.0, 0.5))
    starts = draw(st.lists(st.lists(st.floats(-3, 3), min_size=n_dims, max_size=n_dims),
                           min_size=n_dims, max_size=n_dims + 2))
    return A, cubic, np.asarray(starts)


# derandomized: the same examples on every machine and run (no flaky CI)
@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(stable_systems())
def test_random_stable_systems_give_certified_models_that_converge(system):
    A, cubic, starts = system
    # demonstrations that span the space (one straight line leaves the field
    # along the other axes to the prior: certified, but slow there)
    assume(np.linalg.matrix_rank(starts, tol=0.5) == starts.shape[1])

    def field(X):
        # x^T A x < 0 and -cubic |x|^2 x: globally stable
        return X @ A.T - cubic * np.sum(X**2, axis=1, keepdims=True) * X

    X, y, _ = simulate(field, starts, dt=0.02, n_steps=150)
    # a known system: the trajectories stop short of its equilibrium, the origin
    model = PolynomialDSRegressor(alpha=2, beta=1, attractor=np.zeros(X.shape[1])).fit(X, y)
    assert model.certificate_.verified and verify_certificate(model).verified
    rng = np.random.default_rng(0)
    extent = np.abs(X).max()
    far = rng.uniform(-3 * extent, 3 * extent, size=(20, X.shape[1]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow anywhere
        paths = model.rollout(far, dt=0.05, n_steps=3000)
    assert np.all(np.isfinite(paths))
    # V decreases along every rollout, and every rollout converges
    V = model.lyapunov_value(paths.reshape(-1, X.shape[1])).reshape(len(far), -1)
    assert np.all(np.diff(V, axis=1) <= 1e-9 * V[:, :1])
    assert np.all(np.linalg.norm(paths[:, -1], axis=1) < 1e-2 * extent)
    grid = rng.uniform(-30 * extent, 30 * extent, size=(50, X.shape[1]))
    assert np.all(np.isfinite(model.predict(grid)))
    assert np.all(model.lyapunov_derivative(grid) < 0)


@pytest.mark.parametrize("options, status", [
    ({"max_iter": 1}, "MaxIterations"),
    ({"time_limit": 1e-9}, "MaxTime"),
])
def test_solver_trouble_ends_in_a_clear_error(options, status, data):
    with pytest.raises(CertificateError, match=f"{status}.*Try"):
        PolynomialDSRegressor(alpha=2, beta=1, solver_options=options).fit(*data)
    with pytest.raises(CertificateError, match=status):
        LPVDSRegressor(n_components=2, random_state=0, solver_options=options).fit(*data)


def test_a_solver_exception_is_reported(data, monkeypatch):
    import cvxpy

    def broken(self, *args, **kwargs):
        raise cvxpy.error.SolverError("the solver crashed")

    monkeypatch.setattr(cvxpy.Problem, "solve", broken)
    with pytest.raises(CertificateError, match="the solver crashed"):
        PolynomialDSRegressor(alpha=1, beta=1, solver="SCS").fit(*data)


_PREDICT_CHILD = """
import pickle, sys
import joblib
path, X = pickle.loads(sys.stdin.buffer.read())
sys.stdout.buffer.write(pickle.dumps(joblib.load(path).predict(X)))
"""


@pytest.mark.parametrize("name", list(FAST))
def test_a_saved_model_predicts_the_same_in_another_process(name, data, tmp_path):
    import joblib

    model = clone(FAST[name]).fit(*data)
    path = tmp_path / "model.joblib"
    joblib.dump(model, path)
    result = subprocess.run([sys.executable, "-c", _PREDICT_CHILD],
                            input=pickle.dumps((str(path), data[0])),
                            capture_output=True, check=True)
    assert_allclose(pickle.loads(result.stdout), model.predict(data[0]), rtol=0, atol=0)
