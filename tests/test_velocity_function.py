"""velocity_function: the control loop's one-state path, equal to predict, with a speed limit."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn import (
    BCRegressor,
    LPVDSRegressor,
    PolynomialDSRegressor,
    PolynomialDSRegressorCV,
    PolynomialLSRegressor,
    SEDSRegressor,
)
from plyds_sklearn._core._polynomial import (
    evaluate_monomials,
    monomial_exponents,
    single_point_monomials,
)
from plyds_sklearn.exceptions import DemonstrationWarning
from plyds_sklearn.safety import SafetyFilter, Sphere

ESTIMATORS = {
    "PLYDS": lambda: PolynomialDSRegressor(),
    "PLYDS alpha=2": lambda: PolynomialDSRegressor(alpha=2, beta=1),
    "PLYDS-CV": lambda: PolynomialDSRegressorCV(alphas=[2], betas=[1], smoothings=[1e-5]),
    "LPV-DS": lambda: LPVDSRegressor(random_state=0),
    "SEDS": lambda: SEDSRegressor(n_components=3, max_iter=50, random_state=0),
    "BC": lambda: BCRegressor(hidden_layer_sizes=(16,), max_iter=30, random_state=0),
    "LS": lambda: PolynomialLSRegressor(alpha=2),
}


@pytest.fixture(scope="module")
def sine(lasa):
    data = lasa("Sine")
    keep = data.groups < 3
    return data.data[keep][::4], data.target[keep][::4]


@pytest.fixture(scope="module")
def fitted(sine):
    X, y = sine
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # small fits of the baselines may not converge
        return {name: make().fit(X, y) for name, make in ESTIMATORS.items()}


def _states(X, n=10_000, seed=0):
    # the data and a box three times their range
    low, high = X.min(axis=0), X.max(axis=0)
    center, half = (low + high) / 2, 1.5 * (high - low)
    rng = np.random.default_rng(seed)
    return np.vstack([X, rng.uniform(center - half, center + half, size=(n, X.shape[1]))])


def test_single_point_monomials_match_the_batch_evaluation():
    rng = np.random.default_rng(0)
    for n_dims, degree in [(1, 5), (2, 9), (3, 7), (7, 3)]:
        E = monomial_exponents(n_dims, 0, degree)
        U = rng.uniform(-2.0, 2.0, size=(50, n_dims))
        U[0] = 0.0  # 0 ** 0 is 1
        one = single_point_monomials(E)
        batch = evaluate_monomials(U, E)
        single = np.array([one(u) for u in U])
        assert_allclose(single, batch, rtol=1e-13, atol=1e-13 * np.abs(batch).max())


@pytest.mark.parametrize("name", list(ESTIMATORS))
def test_velocity_function_equals_predict(fitted, sine, name):
    model = fitted[name]
    X = _states(sine[0])
    step = model.velocity_function()
    expected = model.predict(X)
    got = np.array([step(x) for x in X])
    assert got.shape == expected.shape
    # the same polynomial (or mixture) evaluated in another order: rounding only
    assert_allclose(got, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


@pytest.mark.parametrize("name", ["PLYDS", "LPV-DS", "SEDS"])
def test_the_speed_limit_keeps_the_direction_and_the_lyapunov_decrease(fitted, sine, name):
    model = fitted[name]
    X = _states(sine[0], n=2000)
    free, limited = model.velocity_function(), model.velocity_function(max_speed=20.0)
    V_free = np.array([free(x) for x in X])
    V_limited = np.array([limited(x) for x in X])
    speed = np.linalg.norm(V_free, axis=1)
    factor = np.minimum(1.0, 20.0 / speed)
    assert_allclose(V_limited, V_free * factor[:, None], rtol=1e-12, atol=1e-12)
    assert np.all(np.linalg.norm(V_limited, axis=1) <= 20.0 * (1 + 1e-12))
    assert np.any(factor < 1) and np.any(factor == 1)
    if name == "PLYDS":
        # dV/dt along the limited field: the certified one times a positive factor,
        # so a small step along it lowers V wherever the field is slowed
        moving = np.linalg.norm(X - model.attractor_, axis=1) > 1.0
        h = 1e-4
        before = model.lyapunov_value(X[moving])
        after = model.lyapunov_value(X[moving] + h * V_limited[moving])
        assert np.all(after < before)


@pytest.mark.parametrize("make", [lambda: PolynomialDSRegressor(alpha=2, beta=1),
                                  lambda: PolynomialLSRegressor(alpha=2),
                                  lambda: LPVDSRegressor(random_state=0)],
                         ids=["PLYDS", "LS", "LPV-DS"])
def test_the_function_evaluates_the_fit_it_was_made_from(sine, make):
    X, y = sine
    model = make().fit(X, y)
    step = model.velocity_function()
    before = step(X[5]).copy()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # half the rows stop short of the target
        model.fit(X[: len(X) // 2], y[: len(X) // 2])
    assert_allclose(step(X[5]), before, rtol=0, atol=0)


def test_safety_filter_velocity_function_takes_a_speed_limit(fitted, sine):
    X, _ = sine
    policy = fitted["PLYDS"]
    extent = np.ptp(X, axis=0).max()
    disc = Sphere(X[len(X) // 3], 0.05 * extent)
    safe = SafetyFilter(policy, [disc]).fit(X, policy.predict(X))
    step, limited = safe.velocity_function(), safe.velocity_function(max_speed=10.0)
    for x in X[::25]:
        u = step(x)
        assert_allclose(u, safe.predict(x[None])[0], atol=1e-9 * max(1.0, np.abs(u).max()))
        speed = np.linalg.norm(u)
        assert_allclose(limited(x), u * min(1.0, 10.0 / speed), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan])
def test_a_bad_speed_limit_is_rejected(fitted, bad):
    with pytest.raises(ValueError, match="max_speed must be positive"):
        fitted["PLYDS"].velocity_function(max_speed=bad)


@pytest.mark.parametrize("name", ["PLYDS", "PLYDS-CV", "LPV-DS", "SEDS"])
def test_with_attractor_translates_the_field_and_keeps_the_proof_exactly(fitted, sine, name):
    from plyds_sklearn import verify_certificate

    model = fitted[name]
    shift = np.array([12.5, -7.25])
    moved = model.with_attractor(model.attractor_ + shift)
    X = _states(sine[0], n=500)
    # the same field, carried along: f_moved(x + shift) = f(x)
    assert_allclose(moved.predict(X + shift), model.predict(X), rtol=0,
                    atol=1e-12 * np.abs(model.predict(X)).max())
    assert_allclose(moved.predict(moved.attractor_[None]), 0.0, atol=1e-12)
    proof = verify_certificate(moved)
    assert proof.verified and proof.proof == "exact"
    assert_allclose(model.attractor_ + shift, moved.attractor_)
    assert np.array_equal(moved.attractor, moved.attractor_)  # a refit aims there too
    assert not np.allclose(model.attractor_, moved.attractor_)  # the original is kept


def test_with_attractor_rejects_what_is_not_a_point(fitted):
    for bad in (None, "auto", [1.0, 2.0, 3.0], [np.nan, 0.0]):
        with pytest.raises(ValueError, match="attractor must be a finite point"):
            fitted["PLYDS"].with_attractor(bad)


def test_a_moving_target_is_followed_and_reached_once_it_stops(fitted, sine):
    model = fitted["PLYDS"]
    X, _ = sine
    extent = np.ptp(X, axis=0).max()
    where = {"target": model.attractor_.copy()}
    step = model.velocity_function(target=lambda: where["target"])
    moved = model.with_attractor(model.attractor_ + [5.0, 3.0])
    x = X[len(X) // 2]
    assert_allclose(step(x), model.predict(x[None])[0], rtol=1e-12, atol=1e-12)
    where["target"] = moved.attractor_
    assert_allclose(step(x), moved.predict(x[None])[0], rtol=1e-12,
                    atol=1e-12 * np.abs(moved.predict(x[None])).max())
    # Euler steps of 10 ms while the target slides 10 mm, then stays
    x, dt = X[0].copy(), 0.01
    goal = model.attractor_ + np.array([10.0, 0.0])
    for k in range(3000):
        where["target"] = model.attractor_ + min(k / 1000, 1.0) * (goal - model.attractor_)
        x = x + dt * step(x)
    assert np.linalg.norm(x - goal) < 0.01 * extent
    with pytest.raises(TypeError, match="target must be a callable"):
        model.velocity_function(target=goal)


def test_a_safety_filter_moves_its_policy_and_keeps_its_obstacles(fitted, sine):
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import FunctionTransformer

    X, _ = sine
    policy = fitted["PLYDS"]
    extent = np.ptp(X, axis=0).max()
    disc = Sphere(X[len(X) // 3], 0.05 * extent)
    safe = SafetyFilter(policy, [disc])
    new = policy.attractor_ + [6.0, -4.0]
    moved = safe.with_attractor(new)
    assert_allclose(moved.predict(new[None]), 0.0, atol=1e-12)
    assert_allclose(safe.policy.attractor_, policy.attractor_)  # the original is kept
    assert moved.obstacles == safe.obstacles
    # the reference is the moved policy's, the obstacles where they were
    states = X[::20]
    reference = SafetyFilter(policy.with_attractor(new), [disc]).predict(states)
    assert_allclose(moved.predict(states), reference, rtol=0, atol=1e-12 * extent)
    # a target followed at run time gives the moved filter's velocity
    where = {"target": new}
    step = safe.velocity_function(target=lambda: where["target"])
    for x in states[::5]:
        u = moved.predict(x[None])[0]
        assert_allclose(step(x), u, rtol=0, atol=1e-9 * max(1.0, np.abs(u).max()))
    with pytest.raises(ValueError, match="lies inside obstacles"):
        safe.with_attractor(disc.center)
    # a filter fitted from its own policy: the moved one refits towards the new target
    fitted_filter = SafetyFilter(PolynomialDSRegressor(alpha=2, beta=1), [disc]).fit(
        X, policy.predict(X))
    with pytest.warns(DemonstrationWarning):  # the data do not end there: it says so
        refitted = fitted_filter.with_attractor(new).fit(X, policy.predict(X))
    assert_allclose(refitted.policy_.attractor_, new)
    piped = SafetyFilter(make_pipeline(FunctionTransformer(), PolynomialDSRegressor(
        alpha=2, beta=1)), [disc], gamma=1.0).fit(X, policy.predict(X))
    with pytest.raises(TypeError, match="has no with_attractor"):
        piped.with_attractor(new)
    with pytest.raises(TypeError, match="a moving target needs"):
        piped.velocity_function(target=lambda: new)
