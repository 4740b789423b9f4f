"""The tube, lead-in and start-trim priors: samples that shape the field beside and behind the data."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.distance import cdist

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn._core._tube import (
    corrective_samples,
    flow_trajectories,
    lead_in_samples,
    perpendicular_directions,
    prior_samples,
    start_transient_mask,
    starts_from_rest,
)


def _two_demos():
    # two demonstrations that start at rest, speed up, then stop at the origin
    t = np.linspace(0, 1, 200)
    demos = []
    for start in ([4.0, 1.0], [3.0, -2.0]):
        s = 3 * t**2 - 2 * t**3  # smooth start and stop
        pos = np.outer(1 - s, start)
        vel = np.outer(-(6 * t - 6 * t**2), start)
        demos.append((pos, vel))
    X = np.vstack([p for p, _ in demos])
    V = np.vstack([v for _, v in demos])
    return X, V, demos


def test_perpendicular_directions_are_orthonormal_complements():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(50, 4))
    D = perpendicular_directions(v)
    assert D.shape == (50, 3, 4)
    assert_allclose(np.einsum("sjd,sd->sj", D, v), 0.0, atol=1e-12)
    assert_allclose(np.einsum("sjd,skd->sjk", D, D), np.broadcast_to(np.eye(3), (50, 3, 3)),
                    atol=1e-12)


def test_corrective_copies_pull_back_toward_their_sample():
    X, V, _ = _two_demos()
    w = np.full(len(X), 1 / len(X))
    Xc, Vc, wc = corrective_samples(X, V, w, width=0.05, gain=6.0)
    moving = np.linalg.norm(V, axis=1) > 0
    assert len(Xc) == 2 * moving.sum()
    assert wc.sum() == pytest.approx(w[moving].sum())
    offsets = Xc.reshape(-1, 2, 2) - X[moving][:, None]
    extent = np.ptp(X, axis=0).max()
    assert_allclose(np.linalg.norm(offsets, axis=2), 0.05 * extent)
    # the extra velocity points back to the sample, at gain * speed per extent
    extra = Vc.reshape(-1, 2, 2) - V[moving][:, None]
    speeds = np.linalg.norm(V[moving], axis=1)[:, None, None]
    assert_allclose(extra, -6.0 * speeds * offsets / extent, atol=1e-12)


def test_lead_in_reflects_each_demonstration_through_its_own_start():
    X, V, demos = _two_demos()
    w = np.full(len(X), 1 / len(X))
    Xl, Vl, wl = lead_in_samples(X, V, w, length=0.1, demos=[np.arange(200), np.arange(200, 400)])
    reach = 0.1 * np.ptp(X, axis=0).max()
    assert len(Xl) > 0 and wl.sum() < w.sum()
    n_first = 0
    for pos, vel in demos:
        start = pos[0]
        travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0),
                                                                     axis=1))])
        near = (travelled > 0) & (travelled <= reach)
        block = slice(n_first, n_first + near.sum())
        # 2 s - x with the velocity of x: the motion continued backward in time
        assert_allclose(Xl[block], 2 * start - pos[near])
        assert_allclose(Vl[block], vel[near])
        assert_allclose(wl[block], 0.25 / len(X))  # a quarter of the data's weight
        n_first += near.sum()
        # behind the start: further from the target than the start
        assert np.all(np.linalg.norm(Xl[block], axis=1) > np.linalg.norm(start))
    assert n_first == len(Xl)


def test_lead_in_off_and_degenerate_inputs_give_no_samples():
    X, V, _ = _two_demos()
    w = np.full(len(X), 1 / len(X))
    for args in ((X, V, w, 0.0), (X[:1], V[:1], w[:1], 0.1)):
        Xl, Vl, wl = lead_in_samples(*args[:3], length=args[3], demos=[np.arange(len(args[0]))])
        assert Xl.shape == (0, 2) and Vl.shape == (0, 2) and wl.shape == (0,)


def test_lead_in_leaves_out_what_another_demonstration_covers():
    # the second demonstration runs straight through the region behind the
    # first one's start: reflected samples there are dropped, the others kept
    t = np.linspace(0, 1, 101)[:, None]
    first = np.hstack([1 - t, 0 * t])  # (1, 0) -> (0, 0)
    second = np.hstack([1.5 - 1.5 * t, 0.03 - 0.03 * t])  # just beside, from further out
    X = np.vstack([first, second])
    V = np.vstack([np.gradient(first, axis=0), np.gradient(second, axis=0)])
    w = np.full(len(X), 1 / len(X))
    demos = [np.arange(101), np.arange(101, 202)]
    every, _, _ = lead_in_samples(X, V, w, length=0.2, demos=demos)
    clear, _, _ = lead_in_samples(X, V, w, length=0.2, clearance=0.05, demos=demos)
    extent = np.ptp(X, axis=0).max()
    n_first = np.sum(every[:, 0] < 1.4)  # the first's reflection: x in (1, 1.3]
    gap_to_second = cdist(every[:n_first], second).min(axis=1)
    gap_to_first = cdist(every[n_first:], first).min(axis=1)
    kept = np.concatenate([gap_to_second, gap_to_first]) > 0.05 * extent
    assert 0 < kept.sum() < len(every)
    assert_allclose(clear, every[kept])


def test_start_trim_cuts_each_demonstration_until_it_reaches_its_speed_threshold():
    X, V, demos = _two_demos()
    # the second demonstration twice as fast: each is cut against its own peak
    V[200:] *= 2.0
    keep = start_transient_mask(V, fraction=0.1, demos=[np.arange(200), np.arange(200, 400)])
    for k in range(2):
        block = slice(200 * k, 200 * (k + 1))
        speeds = np.linalg.norm(V[block], axis=1)
        first = np.flatnonzero(speeds >= 0.1 * speeds.max())[0]
        assert first > 0
        assert not keep[block][:first].any() and keep[block][first:].all()
    # the deceleration into the target is kept: only the start is cut
    assert keep[199] and keep[-1]


def test_start_trim_measured_per_axis_extent_ignores_a_stretched_axis():
    # a start that accelerates along y, then a fast stretch along x: stretching
    # x tenfold moves the isotropic threshold, not the one per axis extent
    t = np.linspace(0.0, 1.0, 100)
    V = np.c_[np.where(t > 0.3, -1.0, 0.0), np.where(t <= 0.3, -t / 0.3 * 0.5, 0.0)]
    demos = [np.arange(100)]
    stretch = np.array([10.0, 1.0])
    per_axis = start_transient_mask(V, fraction=0.3, demos=demos, axis_extent=np.ones(2))
    stretched = start_transient_mask(V * stretch, fraction=0.3, demos=demos,
                                     axis_extent=stretch)
    assert_array_equal(per_axis, stretched)
    isotropic = start_transient_mask(V * stretch, fraction=0.3, demos=demos)
    assert isotropic.sum() < per_axis.sum()


def test_start_trim_off_or_at_rest_keeps_every_sample():
    X, V, _ = _two_demos()
    assert start_transient_mask(V, fraction=0.0, demos=[np.arange(200), np.arange(200, 400)]).all()
    assert start_transient_mask(np.zeros_like(V), fraction=0.5, demos=[np.arange(200), np.arange(200, 400)]).all()


def test_corrective_samples_yield_where_another_route_passes():
    # route A along the x axis; route B crosses its corrective copies at 60
    # degrees; route C runs parallel to A, half the tube's width beside it
    t = np.linspace(0, 1, 201)[:, None]
    a = np.hstack([2 - 2 * t, 0 * t])
    b = np.hstack([1.5 - 1.0 * t, 0.05 + 1.732 * (1 - t) - 1.732 * 0.5])
    c = np.hstack([2 - 2 * t, 0.05 + 0 * t])
    for other, kept_all in ((b, False), (c, True)):
        X = np.vstack([a, other])
        V = np.vstack([np.gradient(a, axis=0), np.gradient(other, axis=0)])
        w = np.full(len(X), 1 / len(X))
        labels = np.repeat([0, 1], 201)
        every = corrective_samples(X, V, w, width=0.05, gain=6.0)
        yielded = corrective_samples(X, V, w, width=0.05, gain=6.0, labels=labels)
        assert len(yielded[0]) <= len(every[0])
        assert (len(yielded[0]) == len(every[0])) == kept_all
        if not kept_all:
            # every copy left out has a sample within half the width (its own route
            # is a full width away: the other's), moving in another direction
            extent = np.ptp(X, axis=0).max()
            dropped = np.array([not np.any(np.all(np.isclose(p, yielded[0]), axis=1))
                                for p in every[0]])
            near = cdist(every[0], X).min(axis=1) <= 0.025 * extent * (1 + 1e-9)
            assert np.all(near[dropped]) and dropped.sum() > 0


def _cubic_flow(z):
    # globally stable: V = |z|^2 decreases at rate at least 2 |z|^2
    A = np.array([[-1.0, 1.5], [-1.5, -1.0]])
    return z @ A.T - np.sum(z**2, axis=1, keepdims=True) * z


def _flow_trajectories(n=5, n_samples=300, duration=5.0, seed=0):
    # trajectories of the flow from scattered starts, sampled while in motion
    from scipy.integrate import solve_ivp

    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n_samples)
    X, V, groups = [], [], []
    for k in range(n):
        start = rng.uniform(-1.0, 1.0, size=2)
        start *= 0.9 / np.abs(start).max()  # on the edge of the box
        path = solve_ivp(lambda _, z: _cubic_flow(z[None])[0], (0.0, duration), start,
                         t_eval=t, rtol=1e-10, atol=1e-12).y.T
        X.append(50.0 * path)
        V.append(50.0 * _cubic_flow(path))
        groups.append(np.full(n_samples, k))
    return np.vstack(X), np.vstack(V), np.concatenate(groups)


def test_starts_from_rest_tells_recordings_from_trajectories_cut_from_a_flow():
    X, V, _ = _two_demos()
    demos = [np.arange(200), np.arange(200, 400)]
    assert starts_from_rest(V, demos).tolist() == [True, True]
    assert not flow_trajectories(X, V, demos)
    Xf, Vf, groups = _flow_trajectories(n=3)
    flow_demos = [np.flatnonzero(groups == g) for g in range(3)]
    assert not np.any(starts_from_rest(Vf, flow_demos))
    assert flow_trajectories(Xf, Vf, flow_demos)
    assert not flow_trajectories(Xf, Vf, flow_demos[:1])  # one trajectory: no evidence
    assert np.all(starts_from_rest(Vf, flow_demos, fraction=0.0))  # the rule switched off
    # a demonstration that never moves is at rest; fragments do not vote
    still = np.zeros((50, 2))
    assert starts_from_rest(still, [np.arange(50)]).tolist() == [True]
    pieces = np.vstack([X, Xf[:20], Xf[300:320]])
    assert not flow_trajectories(pieces, np.vstack([V, Vf[:20], Vf[300:320]]),
                                 demos + [np.arange(400, 420), np.arange(420, 440)])
    # one in motion of three is not most of them
    assert not flow_trajectories(np.vstack([X, Xf[:300]]), np.vstack([V, Vf[:300]]),
                                 demos + [flow_demos[0] + 400])
    # trajectories in motion that start close together are a bundle, not scattered
    # (recordings that began late): the same start, shifted by 1% of its distance
    bundle = np.vstack([Xf[:300], Xf[:300] + 0.01 * Xf[0]])
    assert not flow_trajectories(bundle, np.vstack([Vf[:300]] * 2),
                                 [np.arange(300), np.arange(300, 600)])


def test_trajectories_of_a_flow_get_no_tube_and_no_lead_in():
    Xf, Vf, groups = _flow_trajectories(n=3)
    demos = [np.flatnonzero(groups == g) for g in range(3)]
    w = np.full(len(Xf), 1.0 / len(Xf))
    Xp, Vp, wp = prior_samples(Xf, Vf, w, demos, trim_start=0.05, lead_in=0.1,
                               tube_width=0.05, tube_gain=6.0)
    assert_array_equal(Xp, Xf)
    assert_array_equal(Vp, Vf)
    X, V, _ = _two_demos()  # recordings from rest do get both
    assert len(prior_samples(X, V, np.full(400, 1 / 400), [np.arange(200), np.arange(200, 400)],
                             trim_start=0.0, lead_in=0.1, tube_width=0.05,
                             tube_gain=6.0)[0]) > 2 * 400


def test_default_fit_of_a_flow_from_scattered_starts_recovers_the_field():
    X, V, groups = _flow_trajectories()
    model = PolynomialDSRegressor().fit(X, V, groups=groups)
    assert model.flow_data_ and model.certificate_.verified
    free = PolynomialDSRegressor(tube_width=0.0, lead_in=0.0).fit(X, V, groups=groups)
    assert_allclose(model.predict(X), free.predict(X), rtol=0, atol=1e-9 * np.abs(V).max())
    # the field between and beyond the trajectories, on the data's box
    points = np.random.default_rng(1).uniform(X.min(axis=0), X.max(axis=0), size=(4000, 2))
    truth = 50.0 * _cubic_flow(points / 50.0)

    def field_error(fitted):
        error = fitted.predict(points) - truth
        return np.sqrt(np.mean(np.sum(error**2, axis=1)) / np.mean(np.sum(truth**2, axis=1)))

    # the priors of recordings, forced onto the same trajectories, bend the field
    forced = PolynomialDSRegressor(data_kind="recordings").fit(X, V, groups=groups)
    assert not forced.flow_data_
    assert field_error(model) < 0.5 * field_error(forced)
    X2, V2, _ = _two_demos()
    recorded = PolynomialDSRegressor().fit(X2, V2, groups=np.repeat([0, 1], 200))
    assert not recorded.flow_data_
    as_flow = PolynomialDSRegressor(data_kind="flow").fit(X2, V2, groups=np.repeat([0, 1], 200))
    assert as_flow.flow_data_
    assert_allclose(as_flow.predict(X2), PolynomialDSRegressor(tube_width=0.0, lead_in=0.0).fit(
        X2, V2, groups=np.repeat([0, 1], 200)).predict(X2), rtol=0, atol=1e-9 * np.abs(V2).max())
