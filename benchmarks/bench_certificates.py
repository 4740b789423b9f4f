"""Certificates of PolynomialDSRegressor on LASA motions, checked independently.

For each (motion, alpha, beta) it fits on all 7 demonstrations and reports the
certificate (verified and by which proof, smallest eigenvalues, decrease rate,
the proved decay rate of V, solver mismatch),
how V was found, the training velocity MSE, and two checks that do not use the
certificate: the largest sampled Vdot at random points of a box 20x the data
range, and the largest final distance to the target of speed-limited rollouts
from random starts in a box 5x the data range.

Usage::

    python benchmarks/bench_certificates.py [--motions Sine Angle] [--starts 500]
"""

import argparse
import warnings
from time import perf_counter

import numpy as np
from sklearn.exceptions import ConvergenceWarning

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.datasets import load_lasa

PAPER_MOTIONS = ["GShape", "PShape", "Sine", "Worm", "Angle", "CShape", "NShape",
                 "DoubleBendedLine"]


def box(X, factor):
    low, high = X.min(axis=0), X.max(axis=0)
    center, half = (low + high) / 2, factor * (high - low) / 2
    return center - half, center + half


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--motions", nargs="+", default=PAPER_MOTIONS)
    parser.add_argument("--alphas", nargs="+", type=int, default=[1, 2, 3])
    parser.add_argument("--betas", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--starts", type=int, default=500)
    parser.add_argument("--samples", type=int, default=5000)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    print("| motion | alpha | beta | verified (proof) | min eig Q | decrease rate | "
          "decay rate of V (1/s) | mismatch | V found by | train MSE | fit s | "
          "max sampled Vdot | max final dist (mm) |")
    print("|" + "---|" * 13)
    for name in args.motions:
        motion = load_lasa(name)
        for alpha in args.alphas:
            for beta in args.betas:
                start = perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ConvergenceWarning)
                    model = PolynomialDSRegressor(alpha=alpha, beta=beta).fit(
                        motion.data, motion.target)
                fit_time = perf_counter() - start
                cert = model.certificate_
                low, high = box(motion.data, 20.0)
                vdot = model.lyapunov_derivative(
                    rng.uniform(low, high, size=(args.samples, 2))).max()
                low, high = box(motion.data, 5.0)
                paths = model.rollout(rng.uniform(low, high, size=(args.starts, 2)),
                                      dt=0.05, n_steps=3000)
                final = np.linalg.norm(paths[:, -1] - model.attractor_, axis=1).max()
                print(f"| {name} | {alpha} | {beta} | {cert.verified} ({cert.proof}) | "
                      f"{cert.lyapunov_min_eigenvalue:.3g} | {cert.decrease_rate:.3g} | "
                      f"{cert.decay_rate:.3g} | "
                      f"{cert.matching_residual:.1g} | {model.lyapunov_.path} | "
                      f"{model.training_loss_:.2f} | {fit_time:.2f} | {vdot:.3g} | "
                      f"{final:.2g} |", flush=True)


if __name__ == "__main__":
    main()
