"""scikit-learn conformance of the estimators."""

import importlib.util
import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, GroupKFold, cross_val_score
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer
from sklearn.utils.estimator_checks import parametrize_with_checks

from plyds_sklearn import (
    BCRegressor,
    LPVDSRegressor,
    PolynomialDSRegressor,
    PolynomialDSRegressorCV,
    PolynomialLSRegressor,
    SEDSRegressor,
)
from plyds_sklearn.neural import SDSEFRegressor
from plyds_sklearn.safety import SafetyFilter

# small, fast instances of every estimator (one table, as in imbalanced-learn)
ESTIMATORS = [
    PolynomialDSRegressor(alpha=1),
    SEDSRegressor(n_components=2, max_iter=50, random_state=0),
    LPVDSRegressor(n_components=2, random_state=0),
    BCRegressor(hidden_layer_sizes=(16,), learning_rate_init=1e-2, max_iter=50,
                random_state=0),
    PolynomialLSRegressor(alpha=1),
    PolynomialDSRegressorCV(alphas=[1], smoothings=[1e-4, 1e-3], betas=[1], cv=2,
                            n_blocks=2),
    SafetyFilter(PolynomialDSRegressor(alpha=1)),
]
# each estimator's own hyperparameter grid for GridSearchCV
GRIDS = {
    "PolynomialDSRegressor": {"alpha": [1, 2]},
    "SEDSRegressor": {"n_components": [1, 2]},
    "LPVDSRegressor": {"n_components": [1, 2]},
    "BCRegressor": {"hidden_layer_sizes": [(8,), (16,)]},
    "PolynomialLSRegressor": {"alpha": [1, 2]},
    "PolynomialDSRegressorCV": {"smoothings": [[1e-4], [1e-3]]},
    "SafetyFilter": {"policy__alpha": [1, 2]},
}
# with the neural extra, SDS-EF too (GAIL's PPO is too slow for the checks; its
# shared API is tested in tests/neural)
if importlib.util.find_spec("torch") is not None:
    ESTIMATORS.append(SDSEFRegressor(n_layers=2, n_features=10, speed_hidden=(8,),
                                     max_iter=5, random_state=0))
    GRIDS["SDSEFRegressor"] = {"n_layers": [2, 4]}

# A dynamical system maps positions to velocities of the same dimension, so
# fit rejects y whose shape differs from X's with "y must have the same shape
# as X". Each check below fails for that reason alone (it feeds y of shape
# (n_samples,) or (n_samples, k) with k != n_features), except where noted.
_Y_SHAPE = "feeds y of another shape than X; fit requires y.shape == X.shape"
EXPECTED_FAILED_CHECKS = {
    name: _Y_SHAPE
    for name in [
        "check_fit_score_takes_y",
        "check_estimators_overwrite_params",
        "check_dont_overwrite_parameters",
        "check_estimators_fit_returns_self",
        "check_readonly_memmap_input",
        "check_n_features_in_after_fitting",
        "check_positive_only_tag_during_fit",
        "check_estimators_dtypes",
        "check_sample_weights_pandas_series",
        "check_sample_weights_not_an_array",
        "check_sample_weights_list",
        "check_all_zero_sample_weights_error",
        "check_sample_weights_shape",
        "check_sample_weights_not_overwritten",
        "check_sample_weight_equivalence_on_dense_data",
        "check_dtype_object",
        "check_pipeline_consistency",
        "check_estimators_nan_inf",
        "check_estimators_pickle",
        "check_f_contiguous_array_estimator",
        "check_regressor_data_not_an_array",
        "check_regressor_multioutput",
        "check_regressors_no_decision_function",
        "check_regressors_int",
        "check_non_transformer_estimators_n_iter",
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_dict_unchanged",
        "check_fit_idempotent",
        "check_fit_check_is_fitted",
        "check_n_features_in",
        "check_fit2d_predict1d",
    ]
}
EXPECTED_FAILED_CHECKS["check_regressors_train"] = _Y_SHAPE


# estimators whose alpha is the integer half-degree of a polynomial
_HALF_DEGREE_ALPHA = (PolynomialDSRegressor, PolynomialLSRegressor)


def _has_half_degree_alpha(estimator):
    # (the CV estimator has alphas, a grid, and no alpha)
    return isinstance(estimator, _HALF_DEGREE_ALPHA) and "alpha" in estimator.get_params()


def _expected_failed_checks(estimator):
    expected = dict(EXPECTED_FAILED_CHECKS)
    if _has_half_degree_alpha(estimator):
        expected["check_regressors_train"] = (
            _Y_SHAPE + "; it also sets alpha = 0.01, taking alpha for a penalty, "
            "while here alpha is the integer half-degree of the polynomial"
        )
    if not hasattr(estimator, "max_iter"):
        # this check only runs for estimators with a max_iter parameter
        del expected["check_non_transformer_estimators_n_iter"]
    return expected


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=_expected_failed_checks)
def test_sklearn_compatible_estimator(estimator, check):
    check(estimator)


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda est: type(est).__name__)
def test_expected_failures_fail_for_the_stated_reason(estimator):
    # guard the list above: run each check and read the error that fit raised
    from sklearn.utils.estimator_checks import check_estimator

    results = check_estimator(clone(estimator), on_fail=None)
    failed = {r["check_name"]: r["exception"] for r in results if r["status"] == "failed"}
    assert set(failed) == set(_expected_failed_checks(estimator))
    for name, exc in failed.items():
        text = f"{exc} {exc.__cause__ or ''} {exc.__context__ or ''}"
        if name == "check_regressors_train" and _has_half_degree_alpha(estimator):
            assert "'alpha' parameter" in text
        else:
            assert "same shape as X" in text, (name, text)


@pytest.fixture(scope="module")
def demos(spiral_demos):
    return spiral_demos


def test_clone_and_params():
    model = PolynomialDSRegressor(alpha=2, beta=2, eps=0.05, attractor=[1.0, 2.0])
    params = model.get_params()
    assert params["alpha"] == 2 and params["beta"] == 2 and params["eps"] == 0.05
    twin = clone(model)
    assert twin.get_params() == params and twin is not model
    twin.set_params(alpha=3, lyapunov="quadratic")
    assert twin.alpha == 3 and model.alpha == 2


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda est: type(est).__name__)
def test_grid_search_over_own_hyperparameters(estimator, demos):
    X, y, groups = demos
    grid = GRIDS[type(estimator).__name__]
    search = GridSearchCV(clone(estimator), grid, cv=GroupKFold(n_splits=3))
    search.fit(X, y, groups=groups)
    (name, values), = grid.items()
    assert search.best_params_[name] in values
    assert search.cv_results_["mean_test_score"].shape == (2,)
    assert np.all(np.isfinite(search.cv_results_["mean_test_score"]))
    if hasattr(search.best_estimator_, "certificate_"):
        assert search.best_estimator_.certificate_.verified


def test_grid_search_over_alpha_with_group_kfold(demos):
    X, y, groups = demos
    search = GridSearchCV(
        PolynomialDSRegressor(), {"alpha": [1, 2]}, cv=GroupKFold(n_splits=3)
    )
    search.fit(X, y, groups=groups)
    assert search.best_estimator_.certificate_.verified
    assert search.best_score_ > 0.99  # the spiral is linear: R^2 ~ 1


def test_cross_val_score_splits_whole_demonstrations(demos):
    X, y, groups = demos
    scores = cross_val_score(PolynomialDSRegressor(alpha=1), X, y, groups=groups,
                             cv=GroupKFold(n_splits=3))
    assert np.all(scores > 0.99)


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda est: type(est).__name__)
def test_inside_a_pipeline(estimator, demos):
    X, y, _ = demos
    # positions given in cm, converted to the units of y (m) by a first step
    to_m = FunctionTransformer(lambda X: X / 100.0)
    pipe = make_pipeline(to_m, clone(estimator))
    pipe.fit(100.0 * X, y)
    direct = clone(estimator).fit(X, y)
    assert_allclose(pipe.predict(100.0 * X[:20]), direct.predict(X[:20]), rtol=1e-6,
                    atol=1e-9)


@pytest.mark.parametrize(
    "estimator", [est for est in ESTIMATORS if "max_iter" in est.get_params()],
    ids=lambda est: type(est).__name__)
def test_max_iter_comes_with_n_iter(estimator, demos):
    # CONTRIBUTING.md's vocabulary: n_iter_ is the number of iterations run
    X, y, _ = demos
    model = clone(estimator).fit(X, y)
    assert isinstance(model.n_iter_, (int, np.integer))
    assert 0 <= model.n_iter_ <= estimator.max_iter
    capped = clone(estimator).set_params(max_iter=1).fit(X, y)
    assert capped.n_iter_ <= 1


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda est: type(est).__name__)
def test_pickle_round_trip(estimator, demos):
    X, y, _ = demos
    model = clone(estimator).fit(X, y)
    restored = pickle.loads(pickle.dumps(model))
    assert_allclose(restored.predict(X), model.predict(X), rtol=0, atol=0)
    assert_allclose(restored.rollout(X[:3], dt=0.01, n_steps=20),
                    model.rollout(X[:3], dt=0.01, n_steps=20))
    if hasattr(model, "certificate_"):
        assert restored.certificate_.verified


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda est: type(est).__name__)
def test_shared_validation_errors(estimator, demos):
    X, y, _ = demos
    with pytest.raises(ValueError, match="same shape as X"):
        clone(estimator).fit(X, y[:, :1])
    with pytest.raises(ValueError, match="NaN"):
        clone(estimator).fit(np.where(X > 2, np.nan, X), y)
    with pytest.raises(ValueError, match="zero everywhere"):
        clone(estimator).fit(X, np.zeros_like(y))
    # a SafetyFilter passes the policy's own parameters on
    prefix = "policy__" if isinstance(estimator, SafetyFilter) else ""
    with pytest.raises(ValueError, match="attractor must be a finite point"):
        clone(estimator).set_params(**{f"{prefix}attractor": [0.0]}).fit(X, y)


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda est: type(est).__name__)
def test_unfitted_use_raises(estimator, demos):
    from sklearn.exceptions import NotFittedError

    X, _, _ = demos
    model = clone(estimator)
    with pytest.raises(NotFittedError):
        model.predict(X)
    with pytest.raises(NotFittedError):
        model.rollout(X[:1], dt=0.1, n_steps=2)


def test_polynomial_methods_need_a_fit(demos):
    from sklearn.exceptions import NotFittedError

    X, _, _ = demos
    model = PolynomialDSRegressor()
    for method in (model.lyapunov_value, model.lyapunov_derivative):
        with pytest.raises(NotFittedError):
            method(X)
    with pytest.raises(NotFittedError):
        model.equations()
