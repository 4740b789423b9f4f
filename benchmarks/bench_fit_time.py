"""Fit time of PolynomialDSRegressor against unconstrained polynomial least squares.

Measures, in one run and on the same data (one whole LASA motion, 7 x 1000
samples), the median wall-clock time of

- ``PolynomialDSRegressor(alpha, beta).fit`` (learned V, certificate verified);
- scikit-learn ``PolynomialFeatures(2 * alpha - 1) + LinearRegression`` (the same
  monomials, no stability constraint), the baseline of the ratio;
- one f-step program solved by Clarabel directly and through cvxpy (same
  solver), to show what cvxpy's compilation would cost.

Usage::

    python benchmarks/bench_fit_time.py [--motions Angle Sine] [--alpha 3] [--beta 1]
"""

import argparse
import warnings
from time import perf_counter

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import LinearRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn._core._certified_fit import _Fitter, field_program
from plyds_sklearn._core._conic import solve_conic
from plyds_sklearn._core._lyapunov import quadratic_lyapunov_gram
from plyds_sklearn._core._sos import decrease_structure, field_degree
from plyds_sklearn.datasets import load_lasa

try:  # run as a script from benchmarks/, or imported as benchmarks.bench_fit_time
    from bench_speed import median_time
except ImportError:
    from benchmarks.bench_speed import median_time


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--motions", nargs="+", default=["Angle", "Sine", "CShape"])
    parser.add_argument("--alpha", type=int, default=3)
    parser.add_argument("--beta", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args(argv)

    header = (f"{'motion':<10} {'PLYDS fit':>10} {'LS fit':>9} {'ratio':>6} "
              f"{'f-step clarabel':>16} {'f-step cvxpy':>13} {'verified':>9}")
    print(f"alpha={args.alpha}, beta={args.beta}, median of {args.repeats} runs, "
          "one whole motion (7 x 1000 samples)")
    print(header)
    ratios = []
    for name in args.motions:
        motion = load_lasa(name)
        X, y = motion.data, motion.target
        model = PolynomialDSRegressor(alpha=args.alpha, beta=args.beta)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            model.fit(X, y)  # warm-up: imports, caches
            plyds = median_time(lambda: model.fit(X, y), args.repeats)
        least_squares = make_pipeline(PolynomialFeatures(field_degree(args.alpha)),
                                      LinearRegression())
        least_squares.fit(X, y)
        ls = median_time(lambda: least_squares.fit(X, y), args.repeats)

        # one f-step, Clarabel's own interface against cvxpy + Clarabel
        Z, Zdot = X / model.scale_, y / model.scale_
        structure = decrease_structure(2, args.alpha, 1)
        fitter = _Fitter(Z, Zdot, np.full(len(Z), 1 / len(Z)), structure, model.eps,
                         0.0, 0.0, "CLARABEL", None)
        Q = quadratic_lyapunov_gram(structure.lyapunov_exponents)

        def f_step(backend):
            program = field_program(structure, Q, fitter.R, fitter.B, fitter.transform,
                                    eps=model.eps, lambda1=0.0, lambda2=0.0).build()
            return solve_conic(program, backend=backend)

        f_step("cvxpy")  # warm-up
        direct = median_time(lambda: f_step("clarabel"), args.repeats)
        through_cvxpy = median_time(lambda: f_step("cvxpy"), args.repeats)
        ratios.append(plyds / ls)
        print(f"{name:<10} {plyds * 1e3:>8.1f}ms {ls * 1e3:>7.1f}ms {plyds / ls:>6.1f} "
              f"{direct * 1e3:>14.1f}ms {through_cvxpy * 1e3:>11.1f}ms "
              f"{str(model.certificate_.verified):>9}")
    print(f"median ratio PLYDS / least squares: {np.median(ratios):.1f} (target <= 10)")


if __name__ == "__main__":
    main()
