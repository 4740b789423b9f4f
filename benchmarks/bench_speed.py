"""Speed of the certified fit, of the cross-validated search and of rollouts.

Prints, in one run on this machine (medians of ``--repeats`` runs):

1. per configuration, the certified fit (``PolynomialDSRegressor`` with the
   defaults, or the stated ``alpha``), plain least squares on the same
   monomial features (``PolynomialFeatures(2 * alpha - 1, include_bias=False) +
   LinearRegression``), their ratio, and a per-stage profile of one more fit
   (cProfile, cumulative seconds: features, factorisation, V-step, problem
   build, the closed-form elimination of the field's coefficients where the
   f-step uses it, solve, the floating-point checks of the search's steps,
   the exact proof of the pair returned and its share of the fit; and the
   number of conic solves);
   configurations: LASA Angle (7 x 1000), the same tiled 10x with jitter
   (70 000), and a stable nonlinear system in 2-D..7-D (20 demonstrations x
   200 samples) at alpha 1..3 where the Gram matrix stays small;
2. the certified fit with Clarabel's QDLDL factorisation against the
   default one (:func:`~plyds_sklearn._core._conic.default_direct_solve_method`,
   faer where Clarabel has it), on LASA Angle at the defaults and on 7-D at
   alpha=2;
3. ``PolynomialDSRegressorCV()`` (default grid, whose four prior settings
   are compared by rollouts; folds scored from unconstrained fits), the
   same with one prior setting (the grid before the comparison), and with
   ``fold_fits="certified"``, against one ``LPVDSRegressor`` fit on the
   same data, and what the comparison of prior settings costs;
4. a rollout of 10 000 starts x 1000 steps of a 2-D alpha=3 field;
5. one state, as a control loop asks it: ``velocity_function()`` against
   ``predict`` on one row, microseconds per call (median of ``--repeats``
   batches of 2000 calls), for the 2-D default, 7-D at alpha=2 and LPV-DS;
6. the C export (:func:`plyds_sklearn.export.to_c`, built with ``cc -O2``):
   nanoseconds per state over a batch of 100 000 states in one call, against
   ``velocity_function`` (skipped without a C compiler);
7. a warm refit (``warm_start=True``) after one more demonstration (LASA
   demonstrations 0-3, then 0-4) against a cold fit on 0-4: time, conic
   solves and the held-out velocity MSE on 5-6;
8. with the ``neural`` extra, one RK4 step of 200 starts of ``SDSEFRegressor``
   against one of the default ``PolynomialDSRegressor``, on Sine and NShape
   (issue "SDS-EF faithful": at most 50x).

Targets (issue "Speed"): ratio <= 3 at the defaults on 7 000 and 70 000
samples, 7-D alpha=2 certified in <= 5 s, the CV search with one prior setting <=
1 LPV-DS fit, the comparison of prior settings <= 1.5 more (issue "Defaults
that read the user's data"), the rollout <= 3 s; ``velocity_function`` at most 10 us per state for the
2-D default and 30 us for 7-D at alpha=2, the C export at most 1 us, a warm
refit within 1% of the cold fit's accuracy (issue "On the robot"); the exact
proof inside ``fit``
at most 0.5 s on the 2-D default and 2 s on 7-D at alpha=2, and at most 10% of a
default fit (issue "A proof worth the name")::

    python benchmarks/bench_speed.py [--quick] [--repeats 5]
"""

import argparse
import cProfile
import pstats
import tempfile
import warnings
from time import perf_counter

import numpy as np
from sklearn.linear_model import LinearRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures

from plyds_sklearn import LPVDSRegressor, PolynomialDSRegressor, PolynomialDSRegressorCV
from plyds_sklearn._core._conic import default_direct_solve_method
from plyds_sklearn._core._rollout import rk4_rollout
from plyds_sklearn._core._sos import default_degrees, field_degree
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse
from plyds_sklearn.export import to_c
from plyds_sklearn.export._build import compiled_header, find_compiler

try:
    from ._provenance import header, provenance
except ImportError:  # run as a script, ``python benchmarks/bench_speed.py``
    from _provenance import header, provenance

# cProfile entries whose cumulative time is each stage's
STAGES = {
    "features": "evaluate_monomials",
    "factor": "regression_factor",
    "V-step": "data_lyapunov_starts",
    "build": "build",
    "reduce": "eliminate_coefficients",
    "solve": "_solve_clarabel",
    "check": "check_decrease_certificate",
    "exact": "exact_decrease_certificate",
    "tube": "corrective_samples",
    "prior": "curvature_factor",
}


def median_time(function, repeats):
    times = []
    for _ in range(repeats):
        start = perf_counter()
        function()
        times.append(perf_counter() - start)
    return float(np.median(times))


def stage_profile(function):
    """Cumulative seconds per stage of one call (under cProfile)."""
    profile = cProfile.Profile()
    profile.enable()
    function()
    profile.disable()
    stats = pstats.Stats(profile).stats
    out = {}
    for stage, name in STAGES.items():
        # cumulative time of every function of that name (none is recursive)
        out[stage] = sum(entry[3] for (_, _, fname), entry in stats.items() if fname == name)
    return out


def stable_system(n_dims, n_demos=20, n_samples=200, seed=0):
    """Demonstrations of ``xdot = -(I + S) x - 0.3 x^3`` (S skew): globally stable."""
    rng = np.random.default_rng(seed)
    S = rng.normal(size=(n_dims, n_dims))
    S = 0.5 * (S - S.T)
    A = np.eye(n_dims) + S

    def field(X):
        return -X @ A.T - 0.3 * X**3

    starts = rng.uniform(-1, 1, size=(n_demos, n_dims))
    starts /= np.linalg.norm(starts, axis=1, keepdims=True)
    paths = rk4_rollout(field, starts, dt=4.0 / n_samples, n_steps=n_samples - 1,
                        max_speed=np.inf)
    positions = paths.reshape(-1, n_dims)
    return positions, field(positions)


def fit_row(name, X, y, repeats, **params):
    model = PolynomialDSRegressor(**params)
    alpha, beta = default_degrees(X.shape[1], model.alpha, model.beta)
    least_squares = make_pipeline(PolynomialFeatures(field_degree(alpha), include_bias=False),
                                  LinearRegression())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.fit(X, y)  # warm-up
        least_squares.fit(X, y)
        # interleaved, so that a slow spell of the machine hits both alike
        times = [(median_time(lambda: model.fit(X, y), 1),
                  median_time(lambda: least_squares.fit(X, y), 1)) for _ in range(repeats)]
        profile = stage_profile(lambda: model.fit(X, y))
    certified, ls = np.median(times, axis=0)
    return {"config": name, "n": len(X), "alpha": alpha, "beta": beta,
            "certified_s": certified, "ls_s": ls, "ratio": certified / ls,
            "verified": model.certificate_.verified, "solves": len(model.fit_history_),
            **profile}


def print_fit_rows(rows):
    stages = list(STAGES)
    print(f"{'configuration':<24} {'n':>6} {'a,b':>4} {'certified':>10} {'LS':>8} "
          f"{'ratio':>6} {'ok':>3} {'solves':>6} " + " ".join(f"{s:>8}" for s in stages)
          + f" {'exact %':>8}")
    for r in rows:
        print(f"{r['config']:<24} {r['n']:>6} {r['alpha']},{r['beta']:<2} "
              f"{r['certified_s']:>9.3f}s {r['ls_s'] * 1e3:>6.1f}ms {r['ratio']:>6.1f} "
              f"{'yes' if r['verified'] else 'NO':>3} {r['solves']:>6} "
              + " ".join(f"{r[s]:>7.3f}s" for s in stages)
              + f" {100 * r['exact'] / r['certified_s']:>7.1f}%")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="few configurations, 1 repeat")
    args = parser.parse_args(argv)
    repeats = 1 if args.quick else args.repeats
    # the first lines of the output (results/speed.txt): command, commit, date
    print(header(provenance("python benchmarks/bench_speed.py", argv)), end="")

    angle = load_lasa("Angle")
    X, y = angle.data, angle.target
    rows = [fit_row("LASA Angle, defaults", X, y, repeats)]
    if not args.quick:
        rng = np.random.default_rng(0)
        X10 = np.vstack([X + rng.normal(scale=0.05, size=X.shape) for _ in range(10)])
        rows.append(fit_row("Angle x10, defaults", X10, np.tile(y, (10, 1)), repeats))
        rows.append(fit_row("LASA Angle, alpha=3,b=1", X, y, repeats, alpha=3, beta=1))
    dims = [2, 3] if args.quick else [2, 3, 4, 5, 6, 7]
    for n_dims in dims:
        Xs, ys = stable_system(n_dims)
        for alpha in ([1, 2] if args.quick else [1, 2, 3]):
            if n_dims >= 6 and alpha == 3:
                continue  # a Gram matrix of several hundred rows: minutes
            rows.append(fit_row(f"{n_dims}-D system, alpha={alpha}", Xs, ys, repeats,
                                alpha=alpha, beta=1))
    print(f"certified fit vs least squares, median of {repeats} (stages: one more fit "
          "under cProfile, cumulative s)")
    print_fit_rows(rows)

    # the KKT factorisation: QDLDL against the default, interleaved
    method = default_direct_solve_method()
    print(f"\nKKT factorisation: qdldl vs {method} (default), median of {repeats}")
    cases = [("LASA Angle, defaults", X, y, {})]
    if not args.quick:
        cases.append(("7-D system, alpha=2", *stable_system(7), {"alpha": 2, "beta": 1}))
    for name, Xc, yc, params in cases:
        qdldl = PolynomialDSRegressor(**params, solver_options={"direct_solve_method": "qdldl"})
        default = PolynomialDSRegressor(**params)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            times = [(median_time(lambda: qdldl.fit(Xc, yc), 1),
                      median_time(lambda: default.fit(Xc, yc), 1)) for _ in range(repeats)]
        slow, fast = np.median(times, axis=0)
        print(f"{name:<24} qdldl {slow:7.3f} s  {method} {fast:7.3f} s  speed-up {slow / fast:4.2f}"
              f"  (losses {qdldl.training_loss_:.6g} / {default.training_loss_:.6g})")

    # the cross-validated search against one LPV-DS fit, same data
    n_train = 3 if args.quick else 5
    train = angle.groups < n_train
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lpvds = LPVDSRegressor(random_state=0)
        lpv_time = median_time(lambda: lpvds.fit(X[train], y[train]), repeats)
        print()
        # --quick: a smoke run, the searches over one degree only
        grid = dict(alphas=(3,), betas=(1,)) if args.quick else {}
        if args.quick:
            print(f"(--quick: every search with {grid})")
        one_prior = dict(tube_widths=(0.05,), lead_ins=("auto",))
        searches = {"PolynomialDSRegressorCV()": PolynomialDSRegressorCV(**grid),
                    "one prior setting": PolynomialDSRegressorCV(**one_prior, **grid),
                    "PolynomialDSRegressorCV(fold_fits='certified')":
                        PolynomialDSRegressorCV(fold_fits="certified", **grid)}
        cv_times = {}
        for name, search in searches.items():
            cv_times[name] = median_time(lambda: search.fit(X[train], y[train],
                                                            groups=angle.groups[train]),
                                         repeats)
            print(f"{name} on Angle ({n_train} demos): {cv_times[name]:.2f} s, "
                  f"{len(search.cv_results_['params'])} candidates x {search.n_splits_} "
                  f"folds; one LPV-DS fit {lpv_time:.2f} s: ratio "
                  f"{cv_times[name] / lpv_time:.2f}")
        extra = cv_times["PolynomialDSRegressorCV()"] - cv_times["one prior setting"]
        print(f"comparing the four prior settings (tube 0 / 0.05 x lead-in 0 / auto) by "
              f"rollouts costs {extra / lpv_time:.2f} LPV-DS fits (target <= 1.5)")

    # rollout of 10 000 starts x 1000 steps
    model = PolynomialDSRegressor(alpha=3, beta=1).fit(X, y)
    n_starts, n_steps = (1000, 100) if args.quick else (10_000, 1000)
    starts = X[np.random.default_rng(1).integers(len(X), size=n_starts)]
    model.rollout(starts[:100], dt=angle.dt, n_steps=10)  # warm-up, not timed
    rollout = median_time(lambda: model.rollout(starts, dt=angle.dt, n_steps=n_steps), repeats)
    print(f"rollout {n_starts} starts x {n_steps} steps (alpha=3): {rollout:.2f} s "
          f"(target <= 3 s at 10 000 x 1000)")

    # one state at a time, as in a control loop
    print(f"\none state: velocity_function() vs predict on one row, us per call "
          f"(median of {repeats} x 2000 calls)")
    X7, y7 = stable_system(7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        policies = [("2-D default (LASA Angle)", PolynomialDSRegressor().fit(X, y), X[123],
                     10.0),
                    ("7-D, alpha=2", PolynomialDSRegressor(alpha=2, beta=1).fit(X7, y7), X7[45],
                     30.0),
                    ("LPV-DS (LASA Angle)", LPVDSRegressor(random_state=0).fit(X, y), X[123],
                     None)]
    for name, policy, x, target in policies:
        step, row = policy.velocity_function(), x[None]
        fast = median_time(lambda: [step(x) for _ in range(2000)], repeats) / 2000 * 1e6
        slow = median_time(lambda: [policy.predict(row) for _ in range(2000)], repeats) / 2000 * 1e6
        goal = f" (target <= {target:g} us)" if target else ""
        print(f"{name:<26} velocity_function {fast:7.2f} us  predict {slow:7.2f} us  "
              f"ratio {fast / slow:5.3f}{goal}")
    print_c_export_speed(policies, repeats)
    print_warm_refits(["Sine"] if args.quick else ["Sine", "CShape", "Angle", "NShape", "GShape", "Worm"],
                      repeats)
    if not args.quick:
        print_sdsef_steps(["Sine", "NShape"], repeats)
    return rows


def _solves(model):
    n = len(model.fit_history_)
    return f"{n} solve" + ("" if n == 1 else "s")


def print_warm_refits(motions, repeats):
    """A warm refit after one more demonstration against a cold fit (section 7)."""
    print(f"\nwarm refit after one more demonstration (0-3, then 0-4) vs a cold fit on "
          f"0-4, median of {repeats}; held-out MSE on 5-6")
    for name in motions:
        motion = load_lasa(name)
        X, y, g = motion.data, motion.target, motion.groups
        first, more, test = g < 4, g < 5, g >= 5
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            warm = PolynomialDSRegressor(warm_start=True)
            cold = PolynomialDSRegressor()

            def refit():
                warm.set_params(warm_start=False).fit(X[first], y[first], groups=g[first])
                warm.set_params(warm_start=True)
                start = perf_counter()
                warm.fit(X[more], y[more], groups=g[more])
                return perf_counter() - start

            warm_time = float(np.median([refit() for _ in range(repeats)]))
            cold_time = median_time(lambda: cold.fit(X[more], y[more], groups=g[more]),
                                    repeats)
        warm_mse = paper_mse(y[test], warm.predict(X[test]))
        cold_mse = paper_mse(y[test], cold.predict(X[test]))
        print(f"{name:<8} warm {warm_time:6.2f} s ({_solves(warm)})  cold "
              f"{cold_time:6.2f} s ({_solves(cold)})  speed-up "
              f"{cold_time / warm_time:4.2f}  held-out MSE {warm_mse:.4g} vs {cold_mse:.4g} "
              f"({100 * (warm_mse / cold_mse - 1):+.2f}%)")


def print_sdsef_steps(motions, repeats, n_starts=200, n_steps=20):
    """One RK4 step of SDS-EF against one of the default PLYDS field (section 8).

    The cost of evaluating the flow depends on its architecture only, not on
    its trained weights, so SDS-EF is fitted for 20 epochs here (seconds, not
    a minute); its defaults otherwise. Skipped without the neural extra.
    """
    try:
        from plyds_sklearn.neural import SDSEFRegressor

        SDSEFRegressor(max_iter=1).fit(np.array([[1.0, 0.0], [0.5, 0.0], [0.0, 0.0]]),
                                       np.array([[-1.0, 0.0], [-1.0, 0.0], [0.0, 0.0]]))
    except ImportError as error:
        print(f"\nSDS-EF step cost: skipped ({error})")
        return
    print(f"\nSDS-EF vs PolynomialDSRegressor: one RK4 step of {n_starts} starts (rollouts of "
          f"{n_steps} steps, median of {repeats}), ms per step (target <= 50x)")
    for name in motions:
        motion = load_lasa(name)
        X, y, g = motion.data, motion.target, motion.groups
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            plyds = PolynomialDSRegressor().fit(X, y, groups=g)
            sdsef = SDSEFRegressor(max_iter=20, random_state=0).fit(X, y, groups=g)
        starts = X[np.random.default_rng(2).integers(len(X), size=n_starts)]
        for model in (sdsef, plyds):
            model.rollout(starts, dt=motion.dt, n_steps=2)  # warm-up, not timed
        # interleaved, so that a slow spell of the machine hits both alike
        times = np.array([[median_time(lambda: model.rollout(starts, dt=motion.dt,
                                                             n_steps=n_steps), 1) / n_steps
                           for model in (sdsef, plyds)] for _ in range(repeats)])
        slow, fast = np.median(times, axis=0)
        print(f"{name:<8} SDS-EF {1e3 * slow:7.3f} ms  PLYDS {1e3 * fast:7.3f} ms  ratio "
              f"{np.median(times[:, 0] / times[:, 1]):6.1f} (median of the {repeats} ratios)")


def print_c_export_speed(policies, repeats, n_states=100_000):
    """Nanoseconds per state of each policy's compiled C export (section 6)."""
    print(f"\nC export (cc -O2), ns per state over {n_states} states in one call "
          f"(median of {repeats})")
    if find_compiler() is None:
        print("no C compiler (cc): skipped")
        return
    with tempfile.TemporaryDirectory() as directory:
        for k, (name, policy, x, _) in enumerate(policies):
            velocity, _, _ = compiled_header(to_c(policy, prefix=f"p{k}"), f"p{k}",
                                             policy.n_features_in_, directory)
            states = x + np.random.default_rng(k).normal(scale=1.0, size=(n_states, x.size))
            c_time = median_time(lambda: velocity(states), repeats) / n_states * 1e9
            step = policy.velocity_function()
            python = median_time(lambda: [step(s) for s in states[:2000]], repeats) / 2000 * 1e9
            goal = " (target <= 1000 ns)" if k == 0 else ""
            print(f"{name:<26} C {c_time:8.1f} ns  velocity_function {python:9.1f} ns  "
                  f"speed-up {python / c_time:6.1f}{goal}")


if __name__ == "__main__":
    main()
