import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.metrics import mean_squared_error
from sklearn.model_selection import GroupKFold, cross_validate

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.metrics import (
    dtw_distance,
    final_point_error,
    make_rollout_scorer,
    paper_mse,
    paper_mse_scorer,
    path_length,
    relative_dtw_distance,
    reproduction_errors,
    rollout_mse,
    sample_interval,
    split_demonstrations,
    stability_rate,
    swept_error_area,
    velocity_cosine_error,
    velocity_cosine_scorer,
    velocity_rmse,
    velocity_rmse_scorer,
)

from conftest import NO_PRIORS


@pytest.mark.parametrize("n_dims", [1, 2, 3])
def test_paper_mse_is_half_dims_times_sklearn_mse(n_dims):
    rng = np.random.default_rng(n_dims)
    y, yhat = rng.normal(size=(100, n_dims)), rng.normal(size=(100, n_dims))
    assert_allclose(paper_mse(y, yhat), n_dims / 2 * mean_squared_error(y, yhat))


def test_velocity_rmse_and_cosine_by_hand():
    y = np.array([[3.0, 4.0], [1.0, 0.0], [0.0, 0.0]])
    yhat = np.array([[3.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    per_point = [np.sqrt(16 / 2), np.sqrt(2 / 2), np.sqrt(2 / 2)]
    assert_allclose(velocity_rmse(y, yhat), np.mean(per_point))
    # the zero velocity has no direction and is left out
    assert_allclose(velocity_cosine_error(y, yhat), np.mean([1 - 3 / 5, 1.0]))
    assert velocity_cosine_error(y, 2.0 * y) == pytest.approx(0.0)
    assert velocity_cosine_error(y[:2], -y[:2]) == pytest.approx(2.0)


def test_metric_errors():
    with pytest.raises(ValueError, match="same shape"):
        paper_mse(np.zeros((3, 2)), np.zeros((3, 1)))
    with pytest.raises(ValueError, match="zero velocity"):
        velocity_cosine_error(np.zeros((3, 2)), np.ones((3, 2)))
    with pytest.raises(ValueError, match="time-aligned"):
        swept_error_area(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="metric must be"):
        make_rollout_scorer("frechet", dt=0.1)


def test_swept_error_area_of_parallel_segments():
    t = np.linspace(0, 1, 11)
    reference = np.column_stack([t, np.zeros_like(t)])
    shifted = reference + [0.0, 0.5]
    assert swept_error_area(shifted, reference) == pytest.approx(0.5)
    assert swept_error_area(reference, reference) == 0.0
    # any dimension: the same strip lifted into 3-D
    lift = np.column_stack([reference, np.zeros_like(t)])
    assert swept_error_area(lift + [0, 0.5, 0], lift) == pytest.approx(0.5)


def test_dtw_is_zero_for_identical_curves_and_ignores_timing():
    t = np.linspace(0, 1, 500)
    curve = np.column_stack([np.cos(3 * t), np.sin(3 * t)])
    assert dtw_distance(curve, curve) == pytest.approx(0.0)
    slower = np.column_stack([np.cos(3 * t**2), np.sin(3 * t**2)])  # same path
    assert dtw_distance(slower, curve) < 0.1 * dtw_distance(curve + 0.5, curve)


def test_split_and_final_error(spiral_demos):
    X, _, groups = spiral_demos
    parts = split_demonstrations(X)
    assert len(parts) == len(np.unique(groups))
    for idx, g in zip(parts, np.unique(groups)):
        assert np.all(groups[idx] == g)
    paths = np.zeros((2, 5, 2))
    paths[1, -1] = [3.0, 4.0]
    assert_allclose(final_point_error(paths, [0.0, 0.0]), [0.0, 5.0])


def test_reproduction_errors_and_stability_rate(spiral_demos):
    X, y, groups = spiral_demos
    # no priors: the exact field is linear, and the tube would pull toward the data
    model = PolynomialDSRegressor(alpha=1, beta=1, **NO_PRIORS).fit(X, y)
    demos = [X[groups == g] for g in np.unique(groups)]
    errors = reproduction_errors(model, demos, dt=0.02, horizon=1.0)
    # a linear system learned from its own trajectories reproduces them
    assert np.all(errors["sea"] < 1e-3) and np.all(errors["dtw"] < 1e-2)
    assert np.all(errors["mse"] < 1e-8) and np.all(errors["relative_dtw"] < 1e-4)
    # the demonstrations stop short of the target; so do the reproductions
    own_final = [np.linalg.norm(d[-1]) for d in demos]
    assert_allclose(errors["final_error"], own_final, rtol=1e-2)
    # twice the duration: the same aligned errors, and closer to the target
    longer = reproduction_errors(model, demos, dt=0.02)
    assert_allclose(longer["mse"], errors["mse"], atol=1e-12)
    assert np.all(longer["final_error"] < 0.1 * errors["final_error"])
    assert all(len(p) == 2 * len(d) - 1 for p, d in zip(longer["paths"], demos))
    assert stability_rate(model, X, factor=5.0, n_starts=100, random_state=0) == 1.0


def test_stability_rate_rollouts_have_dt_and_n_steps(spiral_demos, monkeypatch):
    X, y, _ = spiral_demos
    model = PolynomialDSRegressor(alpha=1).fit(X, y)
    calls, rollout = [], model.rollout

    def recorded(X0, *, dt, n_steps):
        calls.append((dt, n_steps))
        return rollout(X0, dt=dt, n_steps=n_steps)

    monkeypatch.setattr(model, "rollout", recorded)
    # T: 20 times the time to cross the box (factor 3) at the fastest demonstrated speed
    half = 3.0 * np.ptp(X, axis=0) / 2
    length = 20.0 * 2 * np.linalg.norm(half) / model.max_demo_speed_
    assert stability_rate(model, X, n_starts=10, random_state=0) == 1.0
    stability_rate(model, X, n_starts=10, n_steps=500, random_state=0)
    stability_rate(model, X, n_starts=10, dt=length / 800, random_state=0)
    stability_rate(model, X, n_starts=10, n_steps=300, dt=0.01, random_state=0)
    assert_allclose([dt for dt, _ in calls],
                    [length / 2000, length / 500, length / 800, 0.01])
    # n_steps=None: ceil(T / dt), one more than T / dt where the division rounds up
    assert calls[0][1] in (2000, 2001) and calls[2][1] in (800, 801)
    assert (calls[1][1], calls[3][1]) == (500, 300)
    # arrived means within target_radius (units of X) at the end
    assert stability_rate(model, X, n_starts=10, n_steps=1, target_radius=1e-9,
                          random_state=0) == 0.0


def test_stability_rate_detects_an_unstable_field(spiral_demos):
    X, y, _ = spiral_demos

    class Unstable(PolynomialDSRegressor):
        def _normalised_velocity(self, Z):
            return Z  # xdot = x: every start leaves the attractor

    model = Unstable(alpha=1).fit(X, y)
    assert stability_rate(model, X, n_starts=50, random_state=0) == 0.0


def test_scorers_work_in_cross_validate(spiral_demos):
    X, y, groups = spiral_demos
    scoring = {
        "mse": paper_mse_scorer,
        "rmse": velocity_rmse_scorer,
        "e_dot": velocity_cosine_scorer,
        # these demonstrations stop short of the target: no longer rollouts
        "dtw": make_rollout_scorer("dtw", dt=0.02, horizon=1.0),
        "sea": make_rollout_scorer("sea", dt=0.02, horizon=1.0),
    }
    exact = PolynomialDSRegressor(alpha=1, beta=1, **NO_PRIORS)
    result = cross_validate(exact, X, y, groups=groups,
                            cv=GroupKFold(n_splits=3), scoring=scoring)
    for key in scoring:
        scores = result[f"test_{key}"]
        assert np.all(scores <= 0) and np.all(scores > -0.05), key


def test_rollout_scorers_see_through_a_grid_search(spiral_demos):
    # the benchmark's nested search hands GridSearchCV objects to the scorers
    from sklearn.model_selection import GridSearchCV

    X, y, groups = spiral_demos
    search = GridSearchCV(PolynomialDSRegressor(), {"alpha": [1]}, cv=GroupKFold(2))
    search.fit(X, y, groups=groups)
    assert np.isfinite(make_rollout_scorer("dtw", dt=0.02)(search, X, y))
    from plyds_sklearn.metrics import make_stability_scorer

    assert make_stability_scorer(n_starts=20)(search, X, y) == 1.0


def test_rollout_mse_aligns_by_time():
    t = np.linspace(0, 1, 11)[:, None]
    reference = np.hstack([t, np.zeros_like(t)])
    late = np.vstack([reference[:1], reference])  # the same path, one step late
    assert rollout_mse(reference, reference) == 0.0
    assert rollout_mse(late, reference) == pytest.approx(0.5 * 10 / 11 * 0.1**2)
    assert dtw_distance(late, reference) == pytest.approx(0.0)  # DTW ignores timing
    with pytest.raises(ValueError, match="at least as long"):
        rollout_mse(reference[:5], reference)


def test_rollout_scorers_of_one_scoring_dict_roll_out_once(spiral_demos, monkeypatch):
    X, y, groups = spiral_demos
    model = PolynomialDSRegressor(alpha=1).fit(X, y)
    calls = []
    original = PolynomialDSRegressor.rollout

    def counted(self, *args, **kwargs):
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(PolynomialDSRegressor, "rollout", counted)
    scorers = [make_rollout_scorer(m, dt=0.02) for m in ("dtw", "mse", "final_error")]
    values = [scorer(model, X, y) for scorer in scorers]
    assert len(calls) == 1  # the six demonstrations have one length: one rollout
    assert all(v <= 0 for v in values)
    refit = PolynomialDSRegressor(alpha=1).fit(X, y)  # another estimator rolls out anew
    scorers[0](refit, X, y)
    assert len(calls) == 2


@pytest.mark.parametrize("name", ["CShape", "DoubleBendedLine", "Sine"])
def test_sample_interval_recovers_each_demonstrations_time_step(lasa, name):
    # LASA's demonstrations of one motion are not sampled alike (CShape: 1.57x)
    motion = lasa(name)
    recorded = np.array([d.dt for d in motion.demos])
    estimated = np.array([sample_interval(d.pos, d.vel) for d in motion.demos])
    assert recorded.max() / recorded.min() > 1.1
    assert_allclose(estimated, recorded, rtol=2e-3)
    with pytest.raises(ValueError, match="does not move"):
        sample_interval(np.zeros((5, 2)), np.zeros((5, 2)))


def test_reproduction_errors_use_each_demonstrations_time_step(spiral_demos):
    X, y, groups = spiral_demos
    model = PolynomialDSRegressor(alpha=1, beta=1, **NO_PRIORS).fit(X, y)
    # the second demonstration resampled every other step: dt 0.04, half the points
    demos = [X[groups == 0], X[groups == 1][::2]]
    errors = reproduction_errors(model, demos, dt=[0.02, 0.04], horizon=1.0)
    assert [len(p) for p in errors["paths"]] == [len(d) for d in demos]
    assert np.all(errors["mse"] < 1e-8)  # aligned at each one's own times
    # one common step misaligns the coarser demonstration
    common = reproduction_errors(model, demos, dt=0.02, horizon=1.0)
    assert common["mse"][1] > 1e3 * max(errors["mse"][1], 1e-12)
    assert common["mse"][0] == pytest.approx(errors["mse"][0], abs=1e-12)
    with pytest.raises(ValueError, match="one per demonstration"):
        reproduction_errors(model, demos, dt=[0.02, 0.04, 0.02])


def test_rollout_scorer_infers_each_demonstrations_time_step(spiral_demos):
    X, y, groups = spiral_demos
    model = PolynomialDSRegressor(alpha=1, beta=1, **NO_PRIORS).fit(X, y)
    coarse = groups == 1
    X2 = np.vstack([X[groups == 0], X[coarse][::2]])
    y2 = np.vstack([y[groups == 0], y[coarse][::2]])
    inferred = make_rollout_scorer("mse", horizon=1.0)(model, X2, y2)
    demos = [X[groups == 0], X[coarse][::2]]
    exact = reproduction_errors(model, demos, dt=[0.02, 0.04], horizon=1.0)
    assert inferred == pytest.approx(-np.mean(exact["mse"]), abs=1e-6)
    with pytest.raises(ValueError, match="needs the velocities"):
        make_rollout_scorer("mse")(model, X2)
    with pytest.raises(ValueError, match="'infer'"):
        make_rollout_scorer("mse", dt="auto")


def test_rollout_scorer_aggregates_by_the_worst_demonstration(spiral_demos):
    X, y, groups = spiral_demos
    model = PolynomialDSRegressor(alpha=1, beta=1, **NO_PRIORS).fit(X, y)
    errors = reproduction_errors(model, [X[groups == g] for g in np.unique(groups)],
                                 dt=0.02, horizon=1.0)
    worst = make_rollout_scorer("dtw", dt=0.02, horizon=1.0, aggregate="max")
    mean = make_rollout_scorer("dtw", dt=0.02, horizon=1.0)
    assert worst(model, X, y) == pytest.approx(-errors["dtw"].max(), rel=1e-12)
    assert worst(model, X, y) < mean(model, X, y)  # the demonstrations' errors differ
    assert worst.__name__ == "neg_max_dtw"
    with pytest.raises(ValueError, match="aggregate"):
        make_rollout_scorer("dtw", aggregate="median")


def test_relative_dtw_is_the_dtw_per_matched_point_and_path_length(spiral_demos):
    X, y, groups = spiral_demos
    model = PolynomialDSRegressor(alpha=1, beta=1, **NO_PRIORS).fit(X, y)
    demos = [X[groups == g] for g in np.unique(groups)]
    errors = reproduction_errors(model, demos, dt=0.02, max_points=50)
    for path, demo, dtw, relative in zip(errors["paths"], demos, errors["dtw"],
                                         errors["relative_dtw"]):
        value = relative_dtw_distance(path, demo, max_points=50)
        assert value == pytest.approx(relative, rel=1e-12)
        assert value == pytest.approx(dtw / 50 / path_length(demo), rel=1e-12)


def test_dtw_distance_equals_the_reference_implementation():
    # the vectorised scan computes the same recurrence as similaritymeasures'
    # cell-by-cell loop; sums of up to 400 distances agree to rounding
    similaritymeasures = pytest.importorskip("similaritymeasures")
    rng = np.random.default_rng(0)
    for n, m in [(1, 1), (1, 7), (9, 1), (57, 200), (200, 143)]:
        path = np.cumsum(rng.normal(size=(n, 2)), axis=0)
        reference = np.cumsum(rng.normal(size=(m, 2)), axis=0)
        expected = similaritymeasures.dtw(path, reference)[0]
        assert dtw_distance(path, reference) == pytest.approx(expected, rel=1e-12, abs=1e-12)
