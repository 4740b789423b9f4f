"""Demonstrations read from the data: any row order, groups routed, the target found."""

import warnings

import numpy as np
import pytest
import sklearn
from numpy.testing import assert_allclose
from sklearn.model_selection import GroupKFold, cross_validate
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from plyds_sklearn import (
    LPVDSRegressor,
    PolynomialDSRegressor,
    PolynomialDSRegressorCV,
    SEDSRegressor,
)
from plyds_sklearn._core._demonstrations import (
    chain_in_time,
    recover_demonstrations,
    split_at_jumps,
    time_order_consistency,
)
from plyds_sklearn._core._targets import (
    axis_sample_intervals,
    demonstration_warnings,
    final_positions,
)
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.exceptions import DemonstrationWarning

# predictions of two fits of the same data whose rows differ only in order:
# the same convex programs up to the summation order of their data (1e-16
# relative), which Clarabel's tolerance (1e-8) dominates
ORDER_RTOL = 1e-6


@pytest.fixture(scope="module")
def sine():
    motion = load_lasa("Sine")
    # every 5th sample of four demonstrations, each ending at rest at the target
    keep = (motion.groups < 4) & (np.arange(len(motion.data)) % 5 == 4)
    return motion.data[keep], motion.target[keep], motion.groups[keep], motion


def _relative_gap(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_rows_in_recording_order_are_split_at_jumps(sine):
    X, y, groups, _ = sine
    demos, in_order = recover_demonstrations(X, y)
    assert in_order
    assert [d.tolist() for d in demos] == [d.tolist() for d in split_at_jumps(X)]
    assert time_order_consistency(X, y, demos) > 0.99


def test_noisy_recordings_in_order_are_not_taken_for_shuffled_rows(lasa):
    # 1 mm of position noise on Sine, whose samples are 0.1 mm apart: consecutive
    # rows look random, stretches of a few dozen still follow the velocities
    # (before: 104 fragments "recovered", the attractor among their ends)
    motion = lasa("Sine")
    keep = motion.groups < 4
    X = motion.data[keep] + np.random.default_rng(0).uniform(-1, 1, (keep.sum(), 2))
    y = motion.target[keep]
    demos, in_order = recover_demonstrations(X, y)
    assert in_order and len(demos) == 4
    assert time_order_consistency(X, y, demos, lags=(1,)) < 0.5 < time_order_consistency(X, y, demos)
    shuffled = np.random.default_rng(1).permutation(len(X))
    assert abs(time_order_consistency(X[shuffled], y[shuffled], [np.arange(len(X))])) < 0.1


def test_groups_recover_each_demonstrations_time_order(sine):
    X, y, groups, _ = sine
    shuffled = np.random.default_rng(0).permutation(len(X))
    demos, in_order = recover_demonstrations(X[shuffled], y[shuffled], groups[shuffled])
    assert not in_order
    for label, demo in enumerate(demos):
        assert_allclose(shuffled[demo], np.flatnonzero(groups == label))


@pytest.mark.parametrize("name", ["Angle", "GShape", "CShape"])
def test_noisy_velocities_at_rest_keep_each_shuffled_demonstration_in_time_order(lasa, name):
    # 0.5 (mm/s) of velocity noise, as on the simulated arm: a sample at rest
    # (the start) has no velocity to chain it by and is a piece of its own;
    # the pieces go in the order of the shortest joined path, so that the
    # demonstration still ends where it ends (before: the resting start was
    # put last, and the "auto" attractor moved 13 mm on Angle, 11 on GShape)
    motion = lasa(name)
    y = motion.target + np.random.default_rng(0).normal(scale=0.5, size=motion.target.shape)
    shuffled = np.random.default_rng(2).permutation(len(y))
    demos, _ = recover_demonstrations(motion.data[shuffled], y[shuffled],
                                      motion.groups[shuffled])
    for label, demo in enumerate(demos):
        rows = shuffled[demo]
        start, end = np.flatnonzero(motion.groups == label)[[0, -1]]
        # the first and last tenth of the recovered order are the recording's
        tenth = len(rows) // 10
        assert np.all(rows[:tenth] < start + 2 * tenth), label
        assert np.all(rows[-tenth:] > end - 2 * tenth), label
    ends = final_positions(motion.data[shuffled], y[shuffled], demos)
    assert np.linalg.norm(ends.mean(axis=0)) < 0.5  # mm: LASA ends at the origin


def test_chains_follow_the_velocities():
    t = np.linspace(0, 3, 300)[:, None]
    X = np.hstack([np.cos(t), np.sin(2 * t)])
    V = np.hstack([-np.sin(t), 2 * np.cos(2 * t)])
    shuffled = np.random.default_rng(1).permutation(len(X))
    (chain,) = chain_in_time(X[shuffled], V[shuffled])
    assert shuffled[chain].tolist() == list(range(len(X)))


def test_shuffled_rows_without_groups_are_chained(sine):
    X, y, groups, _ = sine
    shuffled = np.random.default_rng(2).permutation(len(X))
    demos, in_order = recover_demonstrations(X[shuffled], y[shuffled])
    assert not in_order
    assert sorted(np.concatenate(demos).tolist()) == list(range(len(X)))
    # most links join consecutive samples of one demonstration
    original = [shuffled[d] for d in demos]
    links = np.concatenate([np.diff(d) for d in original])
    assert np.mean(links == 1) > 0.9


def test_fit_does_not_depend_on_the_row_order(sine):
    X, y, groups, _ = sine
    model = PolynomialDSRegressor(alpha=2, beta=1)
    reference = model.fit(X, y).predict(X)
    # demonstrations in another order, and rows shuffled with their groups
    reversed_demos = np.concatenate([np.flatnonzero(groups == g) for g in (3, 1, 0, 2)])
    shuffled = np.random.default_rng(3).permutation(len(X))
    for rows, grouped in ((reversed_demos, False), (shuffled, True)):
        fitted = PolynomialDSRegressor(alpha=2, beta=1).fit(
            X[rows], y[rows], groups=groups[rows] if grouped else None)
        assert fitted.certificate_.verified
        assert _relative_gap(fitted.predict(X), reference) < ORDER_RTOL
        assert fitted.smoothing_ == model.smoothing_


def test_groups_are_routed_through_model_selection(sine):
    X, y, groups, _ = sine
    shuffled = np.random.default_rng(4).permutation(len(X))
    Xs, ys, gs = X[shuffled], y[shuffled], groups[shuffled]
    with sklearn.config_context(enable_metadata_routing=True):
        model = PolynomialDSRegressor(alpha=2, beta=1).set_fit_request(groups=True)
        routed = cross_validate(model, Xs, ys, cv=GroupKFold(2), params={"groups": gs},
                                return_estimator=True)
    for (train, _), fitted in zip(GroupKFold(2).split(Xs, ys, gs), routed["estimator"]):
        order = np.argsort(shuffled[train], kind="stable")
        direct = PolynomialDSRegressor(alpha=2, beta=1).fit(Xs[train][order], ys[train][order])
        assert _relative_gap(fitted.predict(X), direct.predict(X)) < ORDER_RTOL


@pytest.mark.parametrize("estimator", [
    PolynomialDSRegressor(alpha=2, beta=1),
    LPVDSRegressor(n_components=3, random_state=0),
    SEDSRegressor(n_components=3, random_state=0),
], ids=["PLYDS", "LPV-DS", "SEDS"])
def test_the_attractor_is_where_the_demonstrations_end(sine, estimator):
    X, y, _, _ = sine
    offset = np.array([360.0, -410.0])
    moved = sklearn.clone(estimator).fit(X + offset, y)
    assert_allclose(moved.attractor_, offset)
    if not isinstance(estimator, SEDSRegressor):  # SEDS's local search is not: 1e-14 moves it
        at_origin = sklearn.clone(estimator).fit(X, y)
        # a translation of the data translates the field: the same convex fit
        assert _relative_gap(moved.predict(X + offset), at_origin.predict(X)) < ORDER_RTOL
    paths = moved.rollout(X[:1] + offset, dt=0.05, n_steps=4000)
    assert np.linalg.norm(paths[0, -1] - offset) < 1e-2 * moved.scale_


def test_an_explicit_attractor_is_used_as_given_and_checked(sine):
    X, y, _, _ = sine
    target = np.array([0.0, 0.0])
    model = PolynomialDSRegressor(alpha=2, beta=1, attractor=target).fit(X, y)
    assert_allclose(model.attractor_, target)
    with pytest.warns(DemonstrationWarning, match="come to rest away from the attractor"):
        PolynomialDSRegressor(alpha=1, beta=1, attractor=[-3.0, 4.0]).fit(X, y)


def test_recordings_that_stop_short_warn(sine):
    X, y, groups, _ = sine
    # the last 50 samples of each recording (of 1000) cut: the motion still goes on
    moving = np.concatenate([np.flatnonzero(groups == g)[:-10] for g in range(4)])
    with pytest.warns(DemonstrationWarning, match="do not vanish near the attractor"):
        PolynomialDSRegressor(alpha=1, beta=1).fit(X[moving], y[moving])
    with pytest.warns(DemonstrationWarning, match="never reach"):
        PolynomialDSRegressor(alpha=1, beta=1, attractor=[-30.0, 40.0]).fit(X, y)


def test_a_per_axis_scaler_in_front_warns(sine):
    X, y, _, _ = sine
    steps = axis_sample_intervals(StandardScaler().fit_transform(X), y,
                                  split_at_jumps(X))
    assert np.nanmax(steps / steps[:, :1]) > 1.25
    pipeline = make_pipeline(StandardScaler(), PolynomialDSRegressor(alpha=1, beta=1))
    with pytest.warns(DemonstrationWarning, match="same units on every axis"):
        pipeline.fit(X, y)
    # one scale for every axis keeps the units consistent: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        PolynomialDSRegressor(alpha=1, beta=1).fit(X / 7.0, y / 7.0)
    assert demonstration_warnings(X, y, split_at_jumps(X), np.zeros(2)) == []


def test_shuffled_rows_without_groups_fit_about_as_recorded(sine):
    X, y, groups, motion = sine
    ordered = PolynomialDSRegressor(alpha=2, beta=1).fit(X, y)
    shuffled = np.random.default_rng(5).permutation(len(X))
    chained = PolynomialDSRegressor(alpha=2, beta=1).fit(X[shuffled], y[shuffled])
    assert chained.certificate_.verified
    # the chains cover the ground the demonstrations cover (the curvature
    # prior's weight follows it): a short fragment adds no ground of its own
    assert chained.smoothing_ == pytest.approx(ordered.smoothing_, rel=0.05)
    held_out = motion.groups >= 4
    errors = [np.mean(np.sum((m.predict(motion.data[held_out])
                              - motion.target[held_out]) ** 2, axis=1))
              for m in (ordered, chained)]
    assert errors[1] == pytest.approx(errors[0], rel=0.02)


def test_the_search_warns_once_not_per_fold(sine):
    X, y, groups, _ = sine
    moving = np.concatenate([np.flatnonzero(groups == g)[:-10] for g in range(4)])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        PolynomialDSRegressorCV(alphas=[1], betas=[1], smoothings=[1e-4], cv=2).fit(
            X[moving], y[moving], groups=groups[moving])
    data_warnings = [w for w in caught if issubclass(w.category, DemonstrationWarning)]
    assert len(data_warnings) == 1 and "do not vanish" in str(data_warnings[0].message)


def test_data_warnings_point_at_the_users_fit_call(lasa):
    # the warning names the line that called fit, not the package's internals
    from plyds_sklearn import PolynomialDSRegressorCV, SEDSRegressor

    sine = lasa("Sine")
    X, y = sine.data[::10], sine.target[::10]
    for estimator in (PolynomialDSRegressor(alpha=1, beta=1, attractor=[30.0, 30.0]),
                      SEDSRegressor(n_components=2, attractor=[30.0, 30.0]),
                      PolynomialDSRegressorCV(alphas=[1], betas=[1], smoothings=[1e-5],
                                              attractor=[30.0, 30.0])):
        with pytest.warns(DemonstrationWarning) as caught:
            estimator.fit(X, y)
        assert {record.filename for record in caught
                if issubclass(record.category, DemonstrationWarning)} == {__file__}
