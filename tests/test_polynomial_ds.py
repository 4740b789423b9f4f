"""Behaviour of PolynomialDSRegressor: certificates, convergence, units, errors."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.exceptions import ConvergenceWarning

from plyds_sklearn import CertificateError, PolynomialDSRegressor
from plyds_sklearn.metrics import dtw_distance, paper_mse, path_length
from plyds_sklearn._core._conic import SOLVER_TOLERANCE

from conftest import NO_PRIORS, simulate

MOTIONS = ["Sine", "Angle", "CShape"]


def _fit_quietly(model, X, y):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return model.fit(X, y)


def _box(X, factor):
    low, high = X.min(axis=0), X.max(axis=0)
    center, half = (low + high) / 2, factor * (high - low) / 2
    return center - half, center + half


@pytest.fixture(scope="module")
def fitted_lasa(lasa):
    """One fit per (motion, alpha, beta), shared by the tests below."""
    models = {}
    for name in MOTIONS:
        motion = lasa(name)
        for alpha in (1, 2, 3):
            for beta in (1, 2):
                models[name, alpha, beta] = _fit_quietly(
                    PolynomialDSRegressor(alpha=alpha, beta=beta),
                    motion.data, motion.target,
                )
    return models


@pytest.mark.parametrize("name", MOTIONS)
@pytest.mark.parametrize("alpha", [1, 2, 3])
@pytest.mark.parametrize("beta", [1, 2])
def test_certificate_holds_far_beyond_the_data(fitted_lasa, lasa, name, alpha, beta):
    model = fitted_lasa[name, alpha, beta]
    motion = lasa(name)
    assert model.certificate_.verified, model.certificate_.message
    assert model.certificate_.top_degree_residual < 1e-9
    assert np.linalg.eigvalsh(model.lyapunov_.gram)[0] > 0

    rng = np.random.default_rng(alpha + 10 * beta)
    # independently of the certificate: V > 0 and Vdot < 0 at random points
    # of a box 20 times the data range (and the field vanishes at the target)
    low, high = _box(motion.data, 20.0)
    X = rng.uniform(low, high, size=(5000, 2))
    assert np.all(model.lyapunov_value(X) > 0)
    assert np.all(model.lyapunov_derivative(X) < 0)
    assert_allclose(model.predict(model.attractor_[None]), 0.0, atol=1e-12)
    assert model.lyapunov_value(model.attractor_[None])[0] == 0.0

    # rollouts from 500 random starts in a box 5x the data range converge
    low, high = _box(motion.data, 5.0)
    starts = rng.uniform(low, high, size=(500, 2))
    paths = model.rollout(starts, dt=0.05, n_steps=3000)
    final_distance = np.linalg.norm(paths[:, -1] - model.attractor_, axis=1)
    assert np.all(np.isfinite(paths))
    assert final_distance.max() < 0.5  # mm; the data spans ~50 mm
    V = model.lyapunov_value(paths.reshape(-1, 2)).reshape(500, -1)
    assert np.all(np.diff(V, axis=1) <= 1e-12 * V[:, :1])


def test_speed_limit_is_what_keeps_far_rollouts_sound(fitted_lasa, lasa):
    # DESIGN section 6: fixed-step RK4 of the raw degree-6 field from far
    # starts blows up numerically although the system converges
    model = fitted_lasa["Sine", 3, 1]
    low, high = _box(lasa("Sine").data, 5.0)
    starts = np.random.default_rng(3).uniform(low, high, size=(200, 2))
    with np.errstate(all="ignore"):
        raw = model.rollout(starts, dt=0.05, n_steps=400, max_speed=np.inf)
        raw_distance = np.linalg.norm(raw[:, -1], axis=1)
    diverged = ~(raw_distance < 1.0)  # NaN counts as diverged
    assert diverged.mean() > 0.2
    capped = model.rollout(starts, dt=0.05, n_steps=3000)
    assert np.linalg.norm(capped[:, -1], axis=1).max() < 0.5


def test_learned_lyapunov_beats_quadratic_on_angle(lasa):
    # "Angle" moves away from its target for a while: |x|^2 cannot decrease
    motion = lasa("Angle")
    outward = np.mean(np.sum(motion.data * motion.target, axis=1) > 0)
    assert outward > 0.1
    learned = PolynomialDSRegressor(alpha=3).fit(motion.data, motion.target)
    quadratic = PolynomialDSRegressor(alpha=3, lyapunov="quadratic").fit(
        motion.data, motion.target
    )
    mse_learned = paper_mse(motion.target, learned.predict(motion.data))
    mse_quadratic = paper_mse(motion.target, quadratic.predict(motion.data))
    assert mse_learned < 0.9 * mse_quadratic
    assert_allclose(learned.training_loss_, mse_learned, rtol=1e-9)
    # the fixed V is |x - x*|^2 up to a factor, in the user's coordinates
    away = motion.data[np.linalg.norm(motion.data, axis=1) > 1.0]
    ratio = quadratic.lyapunov_value(away) / np.sum(away**2, axis=1)
    assert_allclose(ratio, ratio[0], rtol=1e-9)


def test_recovers_a_known_3d_linear_system():
    A = np.array([[-1.0, 2.0, 0.0], [-2.0, -1.0, 0.5], [0.0, -0.5, -0.8]])
    rng = np.random.default_rng(0)
    X, y, _ = simulate(lambda X: X @ A.T, rng.normal(size=(5, 3)) * 2, dt=0.02,
                       n_steps=200)
    # a known system: its equilibrium is the origin, where the trajectories head
    model = PolynomialDSRegressor(alpha=1, attractor=np.zeros(3), **NO_PRIORS).fit(X, y)
    assert model.certificate_.verified
    test_points = rng.normal(size=(100, 3))
    assert_allclose(model.predict(test_points), test_points @ A.T, atol=2e-3)
    paths = model.rollout(rng.uniform(-10, 10, size=(200, 3)), dt=0.05, n_steps=800)
    assert np.linalg.norm(paths[:, -1], axis=1).max() < 1e-3


def test_recovers_a_known_1d_cubic_system():
    def field(X):
        return -X - X**3

    X, y, _ = simulate(field, [[-2.0], [1.5], [2.5]], dt=0.01, n_steps=300)
    # no priors: the exact field is a cubic, which the curvature prior would bend
    model = PolynomialDSRegressor(alpha=2, attractor=[0.0], **NO_PRIORS).fit(X, y)
    assert model.certificate_.verified
    grid = np.linspace(-2, 2, 41)[:, None]
    assert_allclose(model.predict(grid), field(grid), atol=1e-3)
    # 1-D velocities may be given as a vector
    model_1d = PolynomialDSRegressor(alpha=2, attractor=[0.0], **NO_PRIORS).fit(X, y.ravel())
    assert_allclose(model_1d.coef_, model.coef_)
    assert model.predict(grid).shape == (41, 1)


def _rms(values):
    return float(np.sqrt(np.mean(np.sum(np.asarray(values) ** 2, axis=1))))


def test_change_of_units_gives_the_same_field(lasa):
    motion = lasa("Sine")
    X, y = motion.data[::5], motion.target[::5]
    base = PolynomialDSRegressor(alpha=2).fit(X, y)
    speed = _rms(y)
    # The programs are identical up to rounding, which the interior point
    # amplifies to about its own tolerance: Clarabel stops at a relative gap
    # of SOLVER_TOLERANCE, and on a strongly convex objective a gap of delta
    # moves the minimiser by O(sqrt(delta)) in the loss metric (RMS velocity
    # relative to the RMS speed); 10x that for the alternation's path.
    # Coefficients are not compared: a near-flat direction of the loss
    # moves them further with no effect on the field.
    max_rel = 10 * np.sqrt(SOLVER_TOLERANCE)
    scaled = PolynomialDSRegressor(alpha=2).fit(1000 * X, 1000 * y)
    assert _rms(scaled.predict(1000 * X) / 1000 - base.predict(X)) < max_rel * speed
    assert_allclose(scaled.training_loss_ / 1000**2, base.training_loss_, rtol=max_rel)

    shift = np.array([120.0, -40.0])
    shifted = PolynomialDSRegressor(alpha=2, attractor=base.attractor_ + shift).fit(
        X + shift, y)
    assert _rms(shifted.predict(X + shift) - base.predict(X)) < max_rel * speed
    assert_allclose(shifted.predict(shifted.attractor_[None]), 0.0, atol=1e-12)
    # the default target (the mean of the demonstrations' ends) moves with the data
    moved = PolynomialDSRegressor(alpha=2).fit(X + shift, y)
    assert_allclose(moved.attractor_, base.attractor_ + shift)
    assert _rms(moved.predict(X + shift) - base.predict(X)) < max_rel * speed


def test_sample_weight_equals_repetition(spiral_demos):
    X, y, _ = spiral_demos
    rng = np.random.default_rng(0)
    counts = rng.integers(1, 4, size=len(X))
    # fixed V: exact equivalence (the data V-step subsamples, so the learned V
    # sees other samples of a repeated data set)
    weighted = PolynomialDSRegressor(alpha=2, lyapunov="quadratic").fit(
        X, y, sample_weight=counts
    )
    repeated = PolynomialDSRegressor(alpha=2, lyapunov="quadratic").fit(
        np.repeat(X, counts, axis=0), np.repeat(y, counts, axis=0)
    )
    assert_allclose(weighted.predict(X), repeated.predict(X), rtol=1e-5, atol=1e-6)


def test_rollout_shape_speed_limit_and_single_start(spiral_demos):
    X, y, _ = spiral_demos
    model = PolynomialDSRegressor(alpha=2).fit(X, y)
    paths = model.rollout(X[:4], dt=0.01, n_steps=50)
    assert paths.shape == (4, 51, 2)
    assert_allclose(paths[:, 0], X[:4])
    assert model.rollout(X[0], dt=0.01, n_steps=5).shape == (1, 6, 2)
    far = model.rollout([[500.0, -300.0]], dt=0.01, n_steps=100, max_speed=2.0)
    steps = np.linalg.norm(np.diff(far[0], axis=0), axis=1)
    assert steps.max() <= 2.0 * 0.01 * (1 + 1e-9)


def test_lyapunov_derivative_is_the_time_derivative_of_v(spiral_demos):
    X, y, _ = spiral_demos
    model = PolynomialDSRegressor(alpha=2, beta=2).fit(X, y)
    path = model.rollout(X[:3], dt=1e-4, n_steps=2, max_speed=np.inf)
    V = model.lyapunov_value(path.reshape(-1, 2)).reshape(3, 3)
    numeric = (V[:, 2] - V[:, 0]) / 2e-4
    assert_allclose(model.lyapunov_derivative(path[:, 1]), numeric, rtol=1e-5)


def test_equations_are_readable(spiral_demos):
    X, y, _ = spiral_demos
    text = PolynomialDSRegressor(alpha=1, attractor=[0, 0]).fit(X, y).equations(precision=3)
    lines = text.splitlines()
    assert lines[0].startswith("z0 = (x0 - 0) /")
    assert lines[2].startswith("dz0/dt = ") and lines[3].startswith("dz1/dt = ")
    assert lines[4].startswith("V = ") and "z0^2" in lines[4]


def test_dataframe_feature_names(spiral_demos):
    pd = pytest.importorskip("pandas")
    X, y, _ = spiral_demos
    frame = pd.DataFrame(X, columns=["px", "py"])
    model = PolynomialDSRegressor(alpha=1, attractor=[0, 0]).fit(frame, y)
    assert list(model.feature_names_in_) == ["px", "py"]
    assert "(px - 0)" in model.equations()
    assert_allclose(model.predict(frame),
                    PolynomialDSRegressor(alpha=1, attractor=[0, 0]).fit(X, y).predict(X))


def test_fallback_to_quadratic_lyapunov_is_certified_and_warns(lasa, monkeypatch):
    # make every data V-step infeasible (as a V fitted to the data alone can
    # leave no certified field, DESIGN section 6): the fit must start from the
    # quadratic V, refine, stay certified and say so
    import plyds_sklearn._core._certified_fit as core

    def infeasible(*args, **kwargs):
        builder = data_program(*args, **kwargs)
        n_tri = builder.block(np.zeros(10**6), "lyap").size
        builder.add_equality({"lyap": np.zeros((1, n_tri))}, [1.0])  # 0 == 1
        return builder

    data_program = core.lyapunov_data_program
    monkeypatch.setattr(core, "lyapunov_data_program", infeasible)
    motion = lasa("Angle")
    with pytest.warns(ConvergenceWarning, match="quadratic"):
        # no priors: the objective is then the data loss the history records
        model = PolynomialDSRegressor(alpha=2, beta=2, **NO_PRIORS).fit(motion.data,
                                                                        motion.target)
    assert model.lyapunov_.path.startswith("quadratic")
    assert model.certificate_.verified
    assert [h["status"] for h in model.fit_history_][:2] == ["PrimalInfeasible"] * 2
    losses = [h["loss"] for h in model.fit_history_ if "loss" in h]
    accepted = np.minimum.accumulate(losses)
    assert model.training_loss_ == pytest.approx(accepted[-1] * model.scale_**2)


def test_refinement_never_increases_the_loss(lasa):
    motion = lasa("GShape")
    once = PolynomialDSRegressor(alpha=2, beta=2, max_iter=0, **NO_PRIORS).fit(
        motion.data, motion.target)
    refined = PolynomialDSRegressor(alpha=2, beta=2, max_iter=5, **NO_PRIORS).fit(
        motion.data, motion.target)
    assert refined.certificate_.verified
    assert refined.training_loss_ <= once.training_loss_ * (1 + 1e-9)


def test_other_cvxpy_solver(lasa):
    motion = lasa("Sine")
    X, y = motion.data[::10], motion.target[::10]
    clarabel = PolynomialDSRegressor(alpha=2).fit(X, y)
    scs = PolynomialDSRegressor(
        alpha=2, solver="SCS", solver_options={"eps": 1e-7, "max_iters": 20000}
    ).fit(X, y)
    assert scs.certificate_.verified
    # SCS (first order) is less accurate; the verifier does not care
    assert paper_mse(y, scs.predict(X)) == pytest.approx(
        paper_mse(y, clarabel.predict(X)), rel=0.05
    )


def test_solver_failure_raises_certificate_error(spiral_demos):
    X, y, _ = spiral_demos
    # a solver without semidefinite cones is refused before any work
    with pytest.raises(ValueError, match="not a semidefinite solver"):
        PolynomialDSRegressor(alpha=1, solver="OSQP").fit(X, y)
    # every solve stopping at the iteration limit ends in a clear error
    with pytest.raises(CertificateError, match="every solve failed.*MaxIterations"):
        PolynomialDSRegressor(alpha=1, solver_options={"max_iter": 1}).fit(X, y)


def test_unverified_certificate_raises_or_warns(spiral_demos, monkeypatch):
    import plyds_sklearn._core._certified_fit as core

    def tampered(structure, Q, coef, gram, *, eps):
        # hand the real verifier the reversed, unstable field
        return core_verify(structure, Q, -coef, gram, eps=eps)

    core_verify = core.check_decrease_certificate
    monkeypatch.setattr(core, "check_decrease_certificate", tampered)
    X, y, _ = spiral_demos
    with pytest.raises(CertificateError, match="smallest eigenvalue of G"):
        PolynomialDSRegressor(alpha=1).fit(X, y)
    with pytest.warns(UserWarning, match="could not certify"):
        model = PolynomialDSRegressor(alpha=1, on_uncertified="warn").fit(X, y)
    assert not model.certificate_.verified


@pytest.mark.parametrize(
    "X, y, match",
    [
        (np.full((10, 2), np.nan), np.ones((10, 2)), "NaN"),
        (np.ones((10, 2)), np.full((10, 2), np.inf), "infinity"),
        (np.ones((10, 2)), np.ones((10, 3)), "same shape as X"),
        (np.ones((10, 2)), np.ones(10), "same shape as X"),
        (np.ones((1, 2)), np.ones((1, 2)), "minimum of 2"),
        (np.random.default_rng(0).normal(size=(10, 2)), np.zeros((10, 2)), "zero everywhere"),
        (np.zeros((10, 2)), np.ones((10, 2)), "same point"),
    ],
)
def test_bad_data(X, y, match):
    with pytest.raises(ValueError, match=match):
        PolynomialDSRegressor(alpha=1).fit(X, y)


@pytest.mark.parametrize(
    "params, match",
    [
        ({"alpha": 0}, "'alpha' parameter"),
        ({"alpha": 1.5}, "'alpha' parameter"),
        ({"beta": 0}, "'beta' parameter"),
        ({"lyapunov": "cubic"}, "'lyapunov' parameter"),
        ({"eps": 0.0}, "'eps' parameter"),
        ({"lambda1": -1.0}, "'lambda1' parameter"),
        ({"on_uncertified": "ignore"}, "'on_uncertified' parameter"),
        ({"eps": 0.6}, "eps=0.6 is too large"),
        ({"attractor": [0.0, 0.0, 0.0]}, "attractor must be a finite point with 2"),
        ({"attractor": [np.nan, 0.0]}, "attractor must be a finite point"),
    ],
)
def test_bad_parameters(spiral_demos, params, match):
    X, y, _ = spiral_demos
    with pytest.raises(ValueError, match=match):
        PolynomialDSRegressor(**{"alpha": 1, **params}).fit(X, y)


def test_bad_sample_weight_and_rollout_arguments(spiral_demos):
    X, y, _ = spiral_demos
    model = PolynomialDSRegressor(alpha=1)
    with pytest.raises(ValueError, match="sample_weight must have shape"):
        model.fit(X, y, sample_weight=np.ones(3))
    with pytest.raises(ValueError, match="non-negative"):
        model.fit(X, y, sample_weight=-np.ones(len(X)))
    with pytest.raises(ValueError, match="zero everywhere"):
        model.fit(X, y, sample_weight=np.zeros(len(X)))
    model.fit(X, y)
    with pytest.raises(ValueError, match="2 features"):
        model.predict(np.ones((3, 3)))
    with pytest.raises(ValueError, match="X0 has 3 coordinates"):
        model.rollout(np.ones((2, 3)), dt=0.1, n_steps=3)
    with pytest.raises(ValueError, match="dt must be a positive"):
        model.rollout(X[:2], dt=0.0, n_steps=3)
    with pytest.raises(ValueError, match="n_steps must be a positive integer"):
        model.rollout(X[:2], dt=0.1, n_steps=2.5)
    with pytest.raises(ValueError, match="NaN"):
        model.rollout([[np.nan, 0.0]], dt=0.1, n_steps=3)


def test_one_demonstration_is_certified(lasa):
    # a single demonstration makes the regression ill-conditioned; the solver
    # error then exceeded the small high-degree Gram margin (found by the
    # one-demo benchmark) and the f-step retries with a larger one
    motion = lasa("DoubleBendedLine")
    train = motion.groups == 3
    model = PolynomialDSRegressor().fit(motion.data[train], motion.target[train])
    assert model.certificate_.verified
    assert model.certificate_.gram_min_eigenvalue > 0


def test_rollout_in_the_normalised_frame_is_rk4_in_user_units(lasa):
    # rollouts integrate in the model's per-axis coordinates; the paths must be
    # those of RK4 on the user-unit field, with the same speed limit
    from plyds_sklearn._core._rollout import rk4_rollout

    motion = lasa("Angle")
    model = PolynomialDSRegressor(alpha=2, beta=1).fit(motion.data, motion.target)
    starts = motion.data[::700]
    limit = 2.0 * model.max_demo_speed_
    direct = rk4_rollout(model._velocity, starts, dt=motion.dt, n_steps=300, max_speed=limit)
    scale = np.max(np.abs(motion.data))
    np.testing.assert_allclose(model.rollout(starts, dt=motion.dt, n_steps=300), direct,
                               rtol=0, atol=1e-9 * scale)
    # a speed limit that binds scales time only: same path, slower
    slow = model.rollout(starts, dt=motion.dt, n_steps=300, max_speed=0.1 * limit)
    assert np.all(np.linalg.norm(np.diff(slow, axis=1), axis=2)
                  <= 0.1 * limit * motion.dt * (1 + 1e-9))


def test_lead_in_leads_rollouts_from_behind_the_starts_into_the_motion(lasa):
    # demonstrations start at rest, so behind their starts the data say
    # nothing; the reflected lead-in stretch makes the field carry a rollout
    # from there into the motion (without it, two of these four leave the
    # S the wrong way round; the start trim is off, as it alone also mends
    # these four)
    motion = lasa("Sshape")
    train = motion.groups < 4
    X, y = motion.data[train][::4], motion.target[train][::4]
    extent = np.ptp(X, axis=0).max()
    starts, demos = [], [d.pos for d in motion.demos[:4]]
    for demo in demos:
        back = demo[0] - demo[40]  # against the initial direction of motion
        starts.append(demo[0] + 0.05 * extent * back / np.linalg.norm(back))
    errors = {}
    for lead_in in (0.0, 0.1):
        model = PolynomialDSRegressor(lead_in=lead_in, trim_start=0.0).fit(X, y)
        assert model.certificate_.verified
        paths = model.rollout(np.array(starts), dt=motion.dt, n_steps=2000)
        errors[lead_in] = np.array([dtw_distance(p, d) / 200 / path_length(d)
                                    for p, d in zip(paths, demos)])
    assert errors[0.1].max() < 0.03
    assert errors[0.1].max() < 0.5 * errors[0.0].max()


def test_trim_start_fits_the_demonstrations_without_their_acceleration_from_rest(lasa):
    # trim_start is the fit of the demonstrations from the sample where each
    # first reaches the threshold of its peak speed
    motion = lasa("Angle")
    demos = [(d.pos[::5], d.vel[::5]) for d in motion.demos[:3]]
    first = []
    for pos, vel in demos:
        speeds = np.linalg.norm(vel, axis=1)
        first.append(np.flatnonzero(speeds >= 0.3 * speeds.max())[0])
    # a last demonstration that moves from its first sample (nothing of it is
    # trimmed) and reaches furthest on both axes, so that both fits have the
    # same normalisation
    pos, vel = demos[0]
    demos.append((2.0 * pos[first[0]:], 2.0 * vel[first[0]:]))
    first.append(0)
    X, y = np.vstack([p for p, _ in demos]), np.vstack([v for _, v in demos])
    keep = np.concatenate([np.arange(len(p)) >= k for (p, _), k in zip(demos, first)])
    assert 0 < np.sum(~keep) < 0.5 * len(X)
    trimmed = PolynomialDSRegressor(alpha=3, trim_start=0.3).fit(X, y)
    reference = PolynomialDSRegressor(alpha=3, trim_start=0.0).fit(X[keep], y[keep])
    assert trimmed.certificate_.verified and reference.certificate_.verified
    assert_allclose(trimmed.axis_scale_, reference.axis_scale_)
    max_rel = 10 * np.sqrt(SOLVER_TOLERANCE)  # as for the change of units
    assert _rms(trimmed.predict(X) - reference.predict(X)) < max_rel * _rms(y)
    # and the trim changes the fit: at the trimmed starts the field no longer
    # rests (measured: 20-33% faster)
    untrimmed = PolynomialDSRegressor(alpha=3, trim_start=0.0).fit(X, y)
    starts = X[np.cumsum([0] + [len(p) for p, _ in demos[:-2]])]
    assert np.all(np.linalg.norm(trimmed.predict(starts), axis=1)
                  > np.linalg.norm(untrimmed.predict(starts), axis=1))


def _jacobian_at(model, point, step=1e-3):
    """Central differences of ``predict`` (a polynomial: error O(step^2))."""
    columns = []
    for axis in range(len(point)):
        shift = np.zeros(len(point))
        shift[axis] = step
        columns.append((model.predict([point + shift])[0]
                        - model.predict([point - shift])[0]) / (2 * step))
    return np.column_stack(columns)


@pytest.mark.parametrize("rate", [4.0, 8.0])
def test_terminal_rate_bounds_the_linearisation_at_the_target(lasa, rate):
    sine = lasa("Sine")
    free = PolynomialDSRegressor(alpha=3, terminal_rate=0.0).fit(
        sine.data, sine.target, groups=sine.groups)
    model = PolynomialDSRegressor(alpha=3, terminal_rate=rate).fit(
        sine.data, sine.target, groups=sine.groups)
    assert model.certificate_.verified and model.certificate_.proof == "exact"
    slowest_free = np.max(np.linalg.eigvals(_jacobian_at(free, free.attractor_)).real)
    slowest = np.max(np.linalg.eigvals(_jacobian_at(model, model.attractor_)).real)
    # the constraint binds: without it the final approach is slower than asked
    assert slowest_free > -rate
    # A^T Q1 + Q1 A <= -2 r Q1 holds to the solver's tolerance, relative
    assert slowest <= -rate * (1 - 1e3 * SOLVER_TOLERANCE)
    # away from the target the field still follows the data
    assert paper_mse(sine.target, model.predict(sine.data)) < 2 * paper_mse(
        sine.target, free.predict(sine.data))


def test_terminal_rate_auto_never_outpaces_the_demonstrations(spiral_demos):
    from plyds_sklearn._core._scales import approach_rate, default_terminal_rate

    X, y, groups = spiral_demos
    demos = [np.flatnonzero(groups == g) for g in np.unique(groups)]
    # a lightly damped spiral closes in on the target more slowly than
    # 5 / duration: "auto" asks half its own rate, which the system meets
    rate = default_terminal_rate(X, y, demos, alpha=3)
    assert 0 < rate == pytest.approx(0.5 * approach_rate(X, y, demos), rel=1e-12)
    auto = PolynomialDSRegressor(alpha=3).fit(X, y, groups=groups)
    off = PolynomialDSRegressor(alpha=3, terminal_rate=0.0).fit(X, y, groups=groups)
    assert auto.score(X, y) > 0.99 and off.score(X, y) > 0.99
    # a field of degree 3 is not asked for the rate: its linear part is all of it
    assert default_terminal_rate(X, y, demos, alpha=2) == 0.0
    assert_allclose(PolynomialDSRegressor(alpha=2).fit(X, y, groups=groups).coef_,
                    PolynomialDSRegressor(alpha=2, terminal_rate=0.0).fit(
                        X, y, groups=groups).coef_)
    with pytest.raises(ValueError, match="terminal_rate"):
        PolynomialDSRegressor(terminal_rate=-1.0).fit(X, y)
