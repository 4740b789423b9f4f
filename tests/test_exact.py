"""Exact (rational) proofs: the arithmetic, the certificates, and what they prove."""

import json
import warnings
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plyds_sklearn import (
    LPVDSRegressor,
    PolynomialDSRegressor,
    SEDSRegressor,
    verify_certificate,
)
from plyds_sklearn._core._exact import (
    exact_array,
    exact_decrease_certificate,
    exact_quadratic_check,
    is_positive_definite,
    _bareiss_positive_definite,
)
from plyds_sklearn._core._sos import check_decrease_certificate, decrease_structure

from conftest import NO_PRIORS, simulate


def _fractions(exact):
    scale = Fraction(2) ** exact.exponent / exact.denominator
    return [[Fraction(int(v)) * scale for v in row] for row in np.atleast_2d(exact.values)]


def _reference_positive_definite(rows):
    # Gaussian elimination in Fractions: positive definite iff every pivot is > 0
    A = [list(r) for r in rows]
    n = len(A)
    for k in range(n):
        if A[k][k] <= 0:
            return False
        for i in range(k + 1, n):
            factor = A[i][k] / A[k][k]
            for j in range(k, n):
                A[i][j] -= factor * A[k][j]
    return True


def test_exact_array_reads_floats_as_the_rationals_they_are():
    values = np.array([0.1, -3.5, 0.0, 5e-324, 1e300, -2.0**-1074, 1.0 / 3.0])
    exact = exact_array(values)
    assert [exact.fraction(k) for k in range(len(values))] == [Fraction(v) for v in values]


def test_positive_definiteness_is_decided_exactly_at_the_boundary():
    # singular (PSD, not PD): floats cannot tell it from a tiny positive eigenvalue
    assert not is_positive_definite(exact_array([[1.0, 1.0], [1.0, 1.0]]))[0]
    # determinant 2**-52 > 0: positive definite, decided by the exact fallback
    tiny = exact_array([[1.0, 1.0], [1.0, 1.0 + 2.0**-52]])
    assert is_positive_definite(tiny) == (True, "bareiss")
    assert not is_positive_definite(exact_array([[1.0, 1.0], [1.0, 1.0 - 2.0**-53]]))[0]


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 6), st.integers(0, 2**32 - 1), st.floats(-1e-3, 1e-3))
def test_positive_definiteness_agrees_with_fraction_elimination(n, seed, shift):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    # eigenvalues near zero, of either sign: both ways of deciding are exercised
    A = M @ M.T / n
    A = A - (np.linalg.eigvalsh(A)[0] - shift) * np.eye(n)
    A = (A + A.T) / 2
    exact = exact_array(A)
    expected = _reference_positive_definite(_fractions(exact))
    assert is_positive_definite(exact)[0] == expected
    assert _bareiss_positive_definite(exact.values) == expected


def _linear_pair(A):
    # V = |z|^2 / 2 on R^2, f = A z: -Vdot = w^T G w with G = -(A + A^T) / 2
    s = decrease_structure(2, alpha=1, beta=1)
    C = np.asarray(A, dtype=float).T.copy()
    return s, np.eye(2) / 2, C, -(C + C.T) / 2


def test_exact_certificate_of_a_linear_field_and_its_decay_rate():
    s, Q, C, G = _linear_pair([[-1.0, 3.0], [-3.0, -2.0]])
    cert = exact_decrease_certificate(s, Q, C, G, eps=1e-2)
    assert cert.verified and cert.proof == "exact", cert.message
    # -Vdot = z0^2 + 2 z1^2 >= |z|^2 = 2 V: the best rate is 2, proved to 2**-10
    assert 2.0 * (1 - 2.0**-9) <= cert.decay_rate < 2.0
    assert cert.time_to(0.01) == pytest.approx(np.log(100) / cert.decay_rate, rel=1e-9)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=4, max_size=4))
def test_exact_and_floating_point_checks_agree_away_from_the_tolerance(entries):
    # the two checks may differ only where the float check's relative floor
    # (1e-9) decides: a smallest eigenvalue within that band of zero
    s, Q, C, G = _linear_pair(np.reshape(entries, (2, 2)))
    exact = exact_decrease_certificate(s, Q, C, G, eps=1e-2)
    floating = check_decrease_certificate(s, Q, C, G, eps=1e-2)
    smallest = np.linalg.eigvalsh(G)[0]
    if abs(smallest) > 1e-6 * max(1.0, np.abs(G).max()):
        assert exact.verified == floating.verified == (smallest > 0)
    if exact.verified:
        assert exact.proof == "exact" and smallest > -1e-12


def test_even_degree_field_with_a_tiny_top_coefficient_fails_only_the_exact_check():
    # a field of the paper's even degree: f = -z + 1e-15 (z0^2, 0) has a z0^3
    # term in grad V . f that no sum of squares on w = z can produce
    s = decrease_structure(2, alpha=1, beta=1, top_degree=2)
    C = np.zeros((s.n_field, 2))
    C[:2] = -np.eye(2)
    C[2, 0] = 1e-15
    Q, G = np.eye(2) / 2, np.eye(2)
    assert check_decrease_certificate(s, Q, C, G, eps=1e-2).verified  # within 1e-9
    exact = exact_decrease_certificate(s, Q, C, G, eps=1e-2)
    assert not exact.verified and exact.proof == "none"
    assert "exactly zero" in exact.message
    # the smallest float: its coefficient in grad V . f rounds to 0.0 as a
    # float, and is still not zero
    C[2, 0] = 5e-324
    assert not exact_decrease_certificate(s, Q, C, G, eps=1e-2).verified


def test_positive_definiteness_refuses_a_non_symmetric_matrix():
    # row dominance proves nothing for a non-symmetric matrix
    with pytest.raises(ValueError, match="symmetric"):
        is_positive_definite(exact_array([[1.0, 0.0], [-5.0, 5.0]]))


def _cubic_system(n_dims, seed):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n_dims, n_dims))
    A = -np.eye(n_dims) + 0.4 * (M - M.T)

    def field(X):
        return X @ A.T - 0.3 * X**3

    starts = rng.uniform(-1.0, 1.0, size=(3, n_dims))
    return simulate(field, starts, dt=0.05, n_steps=60)


@pytest.mark.parametrize("n_dims, alpha, beta", [
    (1, 1, 1), (1, 3, 2), (2, 2, 1), (2, 3, 2), (3, 2, 1), (3, 3, 1), (4, 2, 1), (7, 2, 1),
])
def test_fitted_fields_are_proved_exactly(n_dims, alpha, beta):
    X, Y, groups = _cubic_system(n_dims, seed=n_dims)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = PolynomialDSRegressor(alpha=alpha, beta=beta, attractor=np.zeros(n_dims),
                                      **NO_PRIORS).fit(X, Y, groups=groups)
    cert = model.certificate_
    assert cert.verified and cert.proof == "exact", cert.message
    assert cert.top_degree_residual == 0.0 and cert.decay_rate > 0
    again = verify_certificate(model)
    assert again.verified and again.proof == "exact"
    assert verify_certificate(model, exact=False).proof == "floating-point"


def test_lasa_default_fit_is_proved_exactly_and_an_edit_breaks_it(lasa):
    sine = lasa("Sine")
    model = PolynomialDSRegressor().fit(sine.data, sine.target, groups=sine.groups)
    assert model.certificate_.proof == "exact"
    model.coef_ = model.coef_.copy()
    model.coef_[0, 0] += 100.0  # f now pushes away from the target along x
    cert = verify_certificate(model)
    assert not cert.verified and cert.proof == "none"


def test_json_round_trip_keeps_the_exact_proof_and_tampering_fails(lasa):
    from plyds_sklearn.exceptions import CertificateError

    sine = lasa("Sine")
    model = PolynomialDSRegressor(alpha=3, beta=1).fit(sine.data, sine.target,
                                                       groups=sine.groups)
    data = json.loads(json.dumps(model.to_dict()))
    again = PolynomialDSRegressor.from_dict(data)
    assert np.array_equal(again.coef_, model.coef_)  # every bit
    assert again.certificate_.proof == "exact"
    # re-proved from the stored (rounded) repaired G: the same rate up to rounding
    assert again.certificate_.decay_rate == pytest.approx(model.certificate_.decay_rate,
                                                          rel=1e-9)
    data["coef"][0][0] += 50.0
    with pytest.raises(CertificateError, match="does not verify"):
        PolynomialDSRegressor.from_dict(data)


def test_decay_bound_holds_along_sampled_rollouts(lasa):
    sine = lasa("Sine")
    model = PolynomialDSRegressor(alpha=3, beta=1).fit(sine.data, sine.target,
                                                       groups=sine.groups)
    gamma = model.certificate_.decay_rate
    assert gamma > 0
    rng = np.random.default_rng(0)
    low, high = sine.data.min(axis=0), sine.data.max(axis=0)
    starts = rng.uniform(low, high, size=(20, 2))
    dt, n_steps = 0.01, 600
    # no speed limit: it slows the motion (rescales time), which the bound does not cover
    paths = model.rollout(starts, dt=dt, n_steps=n_steps, max_speed=np.inf)
    V = model.lyapunov_value(paths.reshape(-1, 2)).reshape(paths.shape[:2])
    bound = V[:, :1] * np.exp(-gamma * dt * np.arange(n_steps + 1))
    # RK4 at this step is accurate to far below this slack
    assert np.all(V <= bound * (1 + 1e-6) + 1e-12 * V[:, :1])


@pytest.mark.parametrize("Estimator", [LPVDSRegressor, SEDSRegressor])
def test_mixture_certificates_are_proved_exactly(Estimator, lasa):
    sine = lasa("Sine")
    model = Estimator(n_components=3, random_state=0).fit(sine.data, sine.target)
    cert = model.certificate_
    assert cert.verified and cert.proof == "exact" and cert.decay_rate > 0, cert.message
    P = cert.lyapunov_matrix
    unstable = model.A_.copy()
    unstable[0] = -unstable[0]  # one linear system pushing away
    lyapunov_ok, decreases, rate = exact_quadratic_check(P, unstable)
    assert lyapunov_ok and not decreases[0] and rate == 0.0


def test_verify_command_proves_exports_and_fails_tampered_ones(lasa, tmp_path, capsys):
    import subprocess
    import sys

    from plyds_sklearn._cli import main as plyds_main
    from plyds_sklearn.verify import main

    sine = lasa("Sine")
    model = PolynomialDSRegressor(alpha=2, beta=1).fit(sine.data, sine.target,
                                                       groups=sine.groups)
    good, bad, junk = tmp_path / "good.json", tmp_path / "bad.json", tmp_path / "junk.json"
    data = model.to_dict()
    good.write_text(json.dumps(data))
    data["coef"][0][0] += 50.0
    bad.write_text(json.dumps(data))
    junk.write_text("{}")
    assert main([str(good)]) == 0
    out = capsys.readouterr().out
    assert "proof: exact (verified)" in out and "proved: dV/dt <= -" in out
    assert main([str(good), str(bad)]) == 1
    assert "NOT verified" in capsys.readouterr().out
    assert main([str(junk)]) == 2
    assert plyds_main(["verify", str(good)]) == 0
    # as a module, in a fresh interpreter: no conic solver is imported
    code = ("import sys, runpy; sys.argv = ['verify', sys.argv[1]]\n"
            "try:\n    runpy.run_module('plyds_sklearn.verify', run_name='__main__')\n"
            "except SystemExit as e:\n"
            "    assert e.code == 0, e.code\n"
            "assert not any(m.split('.')[0] in ('clarabel', 'cvxpy', 'osqp') "
            "for m in sys.modules), 'a solver was imported'\n")
    subprocess.run([sys.executable, "-c", code, str(good)], check=True)


def test_a_requested_decay_rate_is_proved_and_bounds_the_rollouts(lasa):
    sine = lasa("Sine")
    rate = 0.3  # per second; Sine's demonstrations last about 5.4 s
    model = PolynomialDSRegressor(alpha=3, beta=1, decay_rate=rate).fit(
        sine.data, sine.target, groups=sine.groups)
    cert = model.certificate_
    assert cert.proof == "exact"
    # proved to within the 2**-10 of proved_lower_bound's first try
    assert cert.decay_rate >= rate * (1 - 2.0**-9)
    starts = sine.data[sine.groups == 0][:1] * 1.5
    paths = model.rollout(starts, dt=0.01, n_steps=500, max_speed=np.inf)
    V = model.lyapunov_value(paths[0])
    assert np.all(V <= V[0] * np.exp(-cert.decay_rate * 0.01 * np.arange(501)) * (1 + 1e-6))


def test_decay_rate_auto_follows_the_demonstrations_time_scale(lasa):
    from plyds_sklearn._core._scales import rate_per_duration, typical_duration

    sine = lasa("Sine")
    demos = [np.flatnonzero(sine.groups == g) for g in range(7)]
    duration = typical_duration(sine.data, sine.target, demos)
    assert duration == pytest.approx(np.median([d.dt * (len(d.pos) - 1) for d in sine.demos]),
                                     rel=0.02)
    # twice as fast a recording: half the duration, twice the rate
    fast = rate_per_duration(sine.data, 2 * sine.target, demos, 1.0)
    assert fast == pytest.approx(2.0 / duration, rel=1e-9)
    with pytest.raises(ValueError, match="decay_rate"):
        PolynomialDSRegressor(decay_rate=-1.0).fit(sine.data, sine.target)


def test_time_to_target_holds_from_the_corners_of_the_data_box(lasa):
    sine = lasa("Sine")
    model = PolynomialDSRegressor(alpha=3, beta=1, decay_rate=1.0).fit(
        sine.data, sine.target, groups=sine.groups)
    bound = model.time_to_target(0.01)
    assert np.isfinite(bound)
    # the box's corners and random points inside it
    signs = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], dtype=float)
    inside = np.random.default_rng(0).uniform(-1, 1, size=(16, 2))
    starts = model.attractor_ + np.vstack([signs, inside]) * model.axis_scale_
    dt = 0.01
    paths = model.rollout(starts, dt=dt, n_steps=int(np.ceil(bound / dt)), max_speed=np.inf)
    distance = np.linalg.norm(paths[:, -1] - model.attractor_, axis=1)
    assert np.all(distance <= 0.01 * model.axis_scale_.max())
    assert model.time_to_target(0.1) < bound  # a larger ball is reached sooner
    # without a requested rate the margins alone prove a slower decay: a longer bound
    # (for a linear field and a quadratic V, terminal_rate is a global rate: off too)
    no_rate = PolynomialDSRegressor(alpha=1, beta=1, terminal_rate=0.0).fit(
        sine.data, sine.target, groups=sine.groups)
    assert bound < no_rate.time_to_target(0.01) < np.inf


def test_fit_falls_back_to_the_next_verified_pair_when_the_exact_proof_fails(
        lasa, monkeypatch):
    import dataclasses

    from plyds_sklearn._core import _certified_fit

    sine = lasa("Sine")
    proved = []

    def refuse_the_first(structure, Q, coef, gram, **kwargs):
        certificate = exact_decrease_certificate(structure, Q, coef, gram, **kwargs)
        proved.append(coef)
        if len(proved) == 1:
            return dataclasses.replace(certificate, verified=False)
        return certificate

    monkeypatch.setattr(_certified_fit, "exact_decrease_certificate", refuse_the_first)
    model = PolynomialDSRegressor(alpha=2).fit(sine.data, sine.target, groups=sine.groups)
    assert len(proved) == 2 and not np.array_equal(proved[0], proved[1])
    assert model.certificate_.verified and model.certificate_.proof == "exact"
    assert verify_certificate(model).verified  # the fallback pair, proved anew
