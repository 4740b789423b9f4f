"""PolynomialDSRegressorCV: the search over held-out demonstrations, and its refit."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.model_selection import GroupKFold, LeaveOneGroupOut

from plyds_sklearn import PolynomialDSRegressor, PolynomialDSRegressorCV
from plyds_sklearn._core._folds import demonstration_folds, demonstration_groups
from plyds_sklearn.metrics import paper_mse


# one prior setting: the search over degrees and smoothing alone (the default
# grid also compares tube widths and lead-ins, by rollouts: tested below)
ONE_PRIOR = dict(tube_widths=[0.05], lead_ins=["auto"])


@pytest.fixture(scope="module")
def sine(lasa):
    motion = lasa("Sine")
    keep = np.arange(len(motion.data)) % 4 == 0  # 250 samples per demonstration
    return motion.data[keep], motion.target[keep], motion.groups[keep]


def test_scores_every_candidate_on_held_out_demonstrations(sine):
    X, y, groups = sine
    train = groups < 5
    model = PolynomialDSRegressorCV(alphas=[2, 3], smoothings=[1e-6, 1e-4], betas=[1], cv=5,
                                    fold_fits="certified", **ONE_PRIOR)
    model.fit(X[train], y[train], groups=groups[train])
    results = model.cv_results_
    assert len(results["params"]) == 4 and model.n_splits_ == 5
    assert np.all(np.isfinite(results["mean_test_score"]))
    assert_allclose(results["certified_fraction"], 1.0)
    best = int(np.argmin(results["rank_test_score"]))
    assert results["rank_test_score"][best] == 1
    assert model.best_index_ == best
    assert (model.alpha_, model.smoothing_) == (results["param_alpha"][best],
                                                 results["param_smoothing"][best])
    assert model.best_score_ == pytest.approx(results["mean_test_score"][best])

    # one fold's score is that of a plain fit on the fold's training demonstrations
    fold_train, fold_test = demonstration_folds(X[train], y[train], groups[train],
                                                GroupKFold(5))[0]
    params = results["params"][best]
    plain = PolynomialDSRegressor(**params).fit(X[train][fold_train], y[train][fold_train])
    expected = -paper_mse(y[train][fold_test], plain.predict(X[train][fold_test]))
    speed2 = np.mean(np.sum(y**2, axis=1))
    assert results["split0_test_score"][best] == pytest.approx(expected, abs=1e-5 * speed2)

    # the refit is a certified PolynomialDSRegressor fit with the chosen values
    refit = PolynomialDSRegressor(**params).fit(X[train], y[train])
    assert model.certificate_.verified
    assert_allclose(model.predict(X[~train]), refit.predict(X[~train]),
                    atol=1e-4 * np.sqrt(speed2))
    paths = model.rollout(X[~train][:1], dt=0.01, n_steps=2000)
    assert np.linalg.norm(paths[0, -1]) < 0.5


def test_unconstrained_fold_fits_score_like_certified_ones(sine):
    # the default search scores each fold's candidates from the same objective
    # without the decrease condition; the refit alone is certified
    X, y, groups = sine
    train = groups < 5
    grid = dict(alphas=[2, 3], smoothings=[1e-6, 1e-4], betas=[1], cv=5, **ONE_PRIOR)
    fast = PolynomialDSRegressorCV(**grid).fit(X[train], y[train], groups=groups[train])
    full = PolynomialDSRegressorCV(**grid, fold_fits="certified").fit(
        X[train], y[train], groups=groups[train])
    assert np.all(np.isnan(fast.cv_results_["certified_fraction"]))
    assert_allclose(fast.cv_results_["mean_test_score"], full.cv_results_["mean_test_score"],
                    rtol=0.05)
    assert fast.certificate_.verified
    params = fast.cv_results_["params"][fast.best_index_]
    assert (fast.alpha_, fast.smoothing_) == (params["alpha"], params["smoothing"])


@pytest.mark.parametrize("binding_cost, used", [(np.inf, "unconstrained"), (-1.0, "certified")])
def test_auto_fold_fits_turn_certified_where_the_certificate_binds(sine, monkeypatch,
                                                                   binding_cost, used):
    # fold_fits="auto" refits from unconstrained folds, and searches again with
    # certified ones when the certificate raises the refit's objective too much
    from plyds_sklearn import _polynomial_ds_cv

    X, y, groups = sine
    monkeypatch.setattr(_polynomial_ds_cv, "BINDING_COST", binding_cost)
    fit, refitted = _polynomial_ds_cv.fit_certified_field, []

    def recording(*args, **kwargs):
        if kwargs.get("cache") is None:  # a fit on all the data, not a fold's
            refitted.append(kwargs["smoothing"])
        return fit(*args, **kwargs)

    monkeypatch.setattr(_polynomial_ds_cv, "fit_certified_field", recording)
    model = PolynomialDSRegressorCV(alphas=[2], smoothings=[1e-6, 1e-4], betas=[1], cv=3,
                                    **ONE_PRIOR)
    model.fit(X[groups < 3], y[groups < 3], groups=groups[groups < 3])
    assert model.fold_fits_ == used and model.certificate_.verified
    # a candidate refitted by the first search is not refitted by the second
    assert len(refitted) == len(set(refitted)) and model.smoothing_ == refitted[-1]
    fraction = model.cv_results_["certified_fraction"]
    assert np.all(np.isnan(fraction)) if used == "unconstrained" else np.all(fraction == 1)
    # the certificate can only raise the objective (up to the solver's tolerance)
    assert model.constraint_cost_ > -1e-6


def test_the_next_candidate_is_refitted_when_the_best_does_not_certify(sine, monkeypatch):
    import dataclasses

    from plyds_sklearn import _polynomial_ds_cv

    X, y, groups = sine
    fit = _polynomial_ds_cv.fit_certified_field
    calls = []

    def first_uncertified(*args, **kwargs):
        result = fit(*args, **kwargs)
        calls.append(kwargs["smoothing"])
        if len(calls) == 1:
            return dataclasses.replace(result, certificate=dataclasses.replace(
                result.certificate, verified=False))
        return result

    monkeypatch.setattr(_polynomial_ds_cv, "fit_certified_field", first_uncertified)
    model = PolynomialDSRegressorCV(alphas=[2], smoothings=[1e-6, 1e-4], betas=[1], cv=3,
                                    fold_fits="unconstrained", **ONE_PRIOR)
    with pytest.warns(UserWarning, match="could not be certified on all the data"):
        model.fit(X[groups < 3], y[groups < 3], groups=groups[groups < 3])
    ranks = model.cv_results_["rank_test_score"]
    assert ranks[model.best_index_] == 2 and len(calls) == 2
    assert model.certificate_.verified and model.smoothing_ == calls[1]


def test_unconstrained_fold_fits_refuse_rollout_scoring(sine):
    X, y, groups = sine
    model = PolynomialDSRegressorCV(alphas=[2], smoothings=[1e-5], betas=[1],
                                    scoring="rollout", fold_fits="unconstrained")
    with pytest.raises(ValueError, match="fold_fits='unconstrained'.*rolls them out"):
        model.fit(X, y, groups=groups)


def test_demonstrations_found_without_groups(sine):
    X, y, groups = sine
    labels, single = demonstration_groups(X, y)
    assert not single
    assert_allclose(labels, groups)
    grid = dict(alphas=[2], smoothings=[1e-5, 1e-4], betas=[1], cv=3)
    with_groups, without = PolynomialDSRegressorCV(**grid), PolynomialDSRegressorCV(**grid)
    with_groups.fit(X, y, groups=groups)
    without.fit(X, y)
    assert_allclose(with_groups.cv_results_["mean_test_score"],
                    without.cv_results_["mean_test_score"])
    assert_allclose(with_groups.cv_results_["mean_rollout_error"],
                    without.cv_results_["mean_rollout_error"], equal_nan=True)


def test_one_demonstration_is_cut_into_blocks(sine):
    X, y, groups = sine
    one = groups == 2
    model = PolynomialDSRegressorCV(alphas=[2, 3], smoothings=[1e-5, 1e-3], betas=[1], n_blocks=4,
                                    cv=4, **ONE_PRIOR)
    model.fit(X[one], y[one])
    assert model.single_demonstration_ and model.n_splits_ == 4
    assert model.certificate_.verified
    labels, single = demonstration_groups(X[one], y[one], n_blocks=4)
    assert single and np.all(np.diff(labels) >= 0) and np.bincount(labels).min() >= 62


def test_one_demonstration_keeps_the_default_priors(sine):
    # the held-out segments start on the demonstration: their rollouts cannot
    # judge the priors, so only the default priors' candidates are searched
    X, y, groups = sine
    one = groups == 2
    model = PolynomialDSRegressorCV(alphas=[2], smoothings=[1e-5, 1e-4], betas=[1], n_blocks=4,
                                    cv=4).fit(X[one], y[one])
    assert model.single_demonstration_ and model.prior_scores_ == []
    assert_allclose(model.cv_results_["param_tube_width"], 0.05)
    assert len(model.cv_results_["params"]) == 2 and model.lead_in_ > 0
    assert model.certificate_.verified


def test_splitter_and_scoring_are_honoured(sine):
    X, y, groups = sine
    calls = []

    def neg_max_error(estimator, X_test, y_test):
        calls.append(len(X_test))
        return -float(np.max(np.abs(estimator.predict(X_test) - y_test)))

    model = PolynomialDSRegressorCV(alphas=[2], smoothings=[1e-5], betas=[1], cv=LeaveOneGroupOut(),
                                    scoring=neg_max_error, **ONE_PRIOR)
    model.fit(X[groups < 3], y[groups < 3], groups=groups[groups < 3])
    assert model.n_splits_ == 3 and sorted(calls) == [250, 250, 250]
    assert model.best_score_ < 0


@pytest.mark.parametrize("params, match", [
    ({"alphas": []}, "alphas must be a non-empty"),
    ({"alphas": [0]}, "alphas must be"),
    ({"smoothings": [-1.0]}, "smoothings must be"),
    ({"betas": [1.5]}, "betas must be"),
    ({"trim_starts": [0.05, 1.0]}, r"trim_starts must be .*trim_start.*\[0(\.0)?, 1(\.0)?\)"),
    # the same bounds as PolynomialDSRegressor's tube_width and lead_in
    ({"tube_widths": [0.0, 0.5]}, r"tube_widths must be .*tube_width.*\[0(\.0)?, 0\.5\)"),
    ({"lead_ins": ["auto", "long"]}, "lead_ins must be .*lead_in"),
])
def test_bad_grids_are_rejected(sine, params, match):
    X, y, _ = sine
    with pytest.raises(ValueError, match=match):
        PolynomialDSRegressorCV(**params).fit(X, y)


def test_groups_of_the_wrong_length_are_rejected(sine):
    X, y, groups = sine
    with pytest.raises(ValueError, match="one label per sample"):
        PolynomialDSRegressorCV(alphas=[1]).fit(X, y, groups=groups[:10])


def test_rollout_scoring_chooses_on_held_out_rollouts(sine, lasa):
    X, y, groups = sine
    train = groups < 4
    model = PolynomialDSRegressorCV(alphas=[2], smoothings=[1e-5], betas=[1],
                                    tube_widths=[0.0, 0.05], lead_ins=["auto"], cv=4,
                                    scoring="rollout")
    model.fit(X[train], y[train], groups=groups[train])
    scores = model.cv_results_["mean_test_score"]
    assert np.all(np.isfinite(scores)) and np.all(scores < 0)
    # every candidate is ranked by its rollouts: no separate comparison of priors
    assert model.prior_scores_ == []
    assert model.best_index_ == int(np.argmin(model.cv_results_["rank_test_score"]))
    # the score is minus the mean relative DTW of the held-out rollouts
    assert np.all(scores > -0.2)
    assert model.tube_width_ in (0.0, 0.05)


def test_start_trims_scored_on_time_aligned_rollouts(sine, lasa):
    # scoring="rollout_mse": minus the held-out rollouts' time-aligned MSE
    # (Table 1), over a grid of start trims; each trim is its own training set
    from plyds_sklearn.metrics import reproduction_errors, sample_interval

    X, y, groups = sine
    train = groups < 4
    X, y, groups = X[train], y[train], groups[train]
    model = PolynomialDSRegressorCV(alphas=[2], smoothings=[1e-5], betas=[1],
                                    trim_starts=[0.0, 0.3], cv=4, scoring="rollout_mse",
                                    **ONE_PRIOR)
    model.fit(X, y, groups=groups)
    results = model.cv_results_
    assert_allclose(results["param_trim_start"], [0.0, 0.3])
    assert np.all(np.isfinite(results["mean_test_score"]))
    assert model.trim_start_ == results["params"][int(np.argmin(results["rank_test_score"]))][
        "trim_start"]

    # a fold's score is minus the mean rollout MSE of a plain fit with that trim
    fold_train, fold_test = demonstration_folds(X, y, groups, GroupKFold(4))[0]
    params = results["params"][1]
    plain = PolynomialDSRegressor(**params).fit(X[fold_train], y[fold_train])
    held_out = [X[fold_test][groups[fold_test] == g] for g in np.unique(groups[fold_test])]
    held_out_y = [y[fold_test][groups[fold_test] == g] for g in np.unique(groups[fold_test])]
    errors = reproduction_errors(plain, held_out, dt=[
        sample_interval(x, v) for x, v in zip(held_out, held_out_y)])
    assert results["split0_test_score"][1] == pytest.approx(-np.mean(errors["mse"]), rel=1e-3)

    # the refit trims as chosen
    refit = PolynomialDSRegressor(**results["params"][int(np.argmin(results["rank_test_score"]))])
    refit.fit(X, y)
    speed = np.sqrt(np.mean(np.sum(y**2, axis=1)))
    assert_allclose(model.predict(X[::25]), refit.predict(X[::25]), atol=1e-4 * speed)


def _saturated_spiral(n_trajectories, seed):
    # trajectories of a known globally stable field (not polynomial) from starts
    # on the border of a box: they cover the box from every side
    from scipy.integrate import solve_ivp

    A = np.array([[-0.6, -1.5], [1.5, -1.2]])

    def field(Z):
        return 50.0 * np.tanh(2.0 * Z / 50.0) @ A.T / 2.0

    starts = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n_trajectories, 2))
    starts = 50.0 * starts / np.abs(starts).max(axis=1, keepdims=True)
    t = np.linspace(0.0, 12.0, 200)
    paths = [solve_ivp(lambda _, z: field(z[None])[0], (0.0, 12.0), z0, t_eval=t,
                       rtol=1e-9, atol=1e-9).y.T for z0 in starts]
    X = np.vstack(paths)
    return X, field(X), np.repeat(np.arange(n_trajectories), len(t)), field


def test_trajectories_of_a_flow_are_searched_without_the_priors():
    X, y, groups, field = _saturated_spiral(4, seed=1)
    grid = dict(alphas=[3], betas=[1], smoothings=[1e-5])
    model = PolynomialDSRegressorCV(**grid).fit(X, y, groups=groups)
    assert model.flow_data_ and model.certificate_.verified
    assert (model.tube_width_, model.lead_in_) == (0.0, 0.0)
    assert {(p["tube_width"], p["lead_in"]) for p in model.cv_results_["params"]} == {(0.0, 0.0)}
    # the refit is the default estimator's on these data
    single = PolynomialDSRegressor(alpha=3, beta=1, smoothing=1e-5).fit(X, y, groups=groups)
    assert_allclose(model.predict(X[::10]), single.predict(X[::10]),
                    rtol=0, atol=1e-6 * np.abs(y).max())


def test_prior_settings_are_chosen_by_held_out_rollouts(sine):
    # trajectories of a known field from scattered starts: the tube and the
    # lead-in only bias the field, and the held-out rollouts say so
    X, y, groups, field = _saturated_spiral(4, seed=1)
    # read as recordings, so that the priors apply and the rollouts must decide
    # (with data_kind="auto" these trajectories are read as a flow: no priors)
    grid = dict(alphas=[3], betas=[1], smoothings=[1e-5], data_kind="recordings")
    model = PolynomialDSRegressorCV(**grid).fit(X, y, groups=groups)
    assert not model.flow_data_
    settings = model.prior_scores_
    assert len(settings) == 4  # tube widths (0, 0.05) x lead-ins (0, "auto")
    errors = [row["rollout_error"] for row in settings]
    # the chosen setting first (it beat the default priors by more than the
    # folds' noise), then the others by their mean error
    assert errors[1:] == sorted(errors[1:]) and np.all(np.isfinite(errors))
    assert (model.tube_width_, model.lead_in_) == (settings[0]["tube_width"],
                                                   settings[0]["lead_in"]) == (0.0, 0.0)
    assert model.certificate_.verified
    # ... and the field it recovers on the data's box is closer to the truth
    points = np.random.default_rng(0).uniform(X.min(axis=0), X.max(axis=0), size=(4000, 2))
    tube = PolynomialDSRegressorCV(**grid, **ONE_PRIOR).fit(X, y, groups=groups)

    def field_error(m):
        return np.linalg.norm(m.predict(points) - field(points))

    assert field_error(model) < 0.6 * field_error(tube)

    # on LASA the rollouts from new starts need the tube and the lead-in
    X, y, groups = sine
    train = groups % 2 == 0
    model = PolynomialDSRegressorCV(**grid).fit(X[train], y[train], groups=groups[train])
    assert model.tube_width_ == 0.05 and model.lead_in_ > 0
    best = model.cv_results_["params"][model.best_index_]
    assert model.prior_scores_[0]["smoothing"] == best["smoothing"]
    rolled = np.isfinite(model.cv_results_["mean_rollout_error"])
    assert rolled.sum() == 4 and rolled[model.best_index_]


def test_held_out_rollout_errors_are_those_of_the_model_rollouts(sine):
    from plyds_sklearn._core._rollout import ROLLOUT_POINTS, held_out_rollout_errors
    from plyds_sklearn.metrics import relative_dtw_distance, sample_interval

    X, y, groups = sine
    fits = [PolynomialDSRegressor(alpha=2, beta=1, tube_width=w).fit(X[groups < 4],
                                                                      y[groups < 4])
            for w in (0.0, 0.05)]
    # the same data: one normalisation, which the batch shares
    assert_allclose(fits[1].axis_scale_, fits[0].axis_scale_)
    demos = [X[groups == g] for g in (4, 5)]
    steps = [sample_interval(X[groups == g], y[groups == g]) for g in (4, 5)]
    errors = held_out_rollout_errors(
        np.stack([m.coef_ for m in fits]), fits[0].field_exponents_, demos, steps,
        offset=fits[0].attractor_, unit=fits[0].axis_scale_, max_speed=np.inf, horizon=2.0)
    assert errors.shape == (2, 2)
    for m, row in zip(fits, errors):
        for demo, step, error in zip(demos, steps, row):
            stride = max(1, (len(demo) - 1) // ROLLOUT_POINTS)
            reference = demo[::stride]
            path = m.rollout(demo[0], dt=stride * step, n_steps=2 * (len(reference) - 1),
                             max_speed=np.inf)[0]
            assert error == pytest.approx(relative_dtw_distance(path, reference), rel=1e-9)


def test_the_cv_estimator_and_the_base_share_their_parameters():
    from plyds_sklearn._polynomial_base import _BasePolynomialDS
    from plyds_sklearn._polynomial_ds_cv import GRID_KEYS

    base = set(PolynomialDSRegressor().get_params())
    shared = set(_BasePolynomialDS._parameter_constraints)
    # every parameter of the base is either shared (same name, same constraint)
    # or searched by the CV estimator (a grid of it), but warm_start: a refit
    # of one fit starts from it, a search has many
    assert base == shared | set(GRID_KEYS) | {"warm_start"}
    assert shared <= set(PolynomialDSRegressorCV().get_params())
    for key in shared:
        assert (PolynomialDSRegressorCV._parameter_constraints[key]
                == PolynomialDSRegressor._parameter_constraints[key])
    params = dict(lambda2=1e-3, tube_gain=4.0, eps=5e-3, on_uncertified="warn")
    candidate = PolynomialDSRegressorCV(**params)._base_estimator()
    assert {key: candidate.get_params()[key] for key in params} == params
