"""PLYDS against SEDS, LPV-DS and behavioural cloning on LASA motions.

For each motion: demonstrations 1-4 train, 5-7 test (the ds-opt split), raw
units (mm, mm/s). Prints, per estimator, the median fit time over repeats, the
paper's velocity MSE (``1/(2N) sum |error|^2``) on the training and held-out
demonstrations, and whether the fit carries a verified stability certificate.

Usage::

    python benchmarks/bench_baselines.py [--motions Sine Angle] [--repeats 3]
"""

import argparse
import warnings
from time import perf_counter

import numpy as np
from sklearn.base import clone
from sklearn.exceptions import ConvergenceWarning

from plyds_sklearn import BCRegressor, LPVDSRegressor, PolynomialDSRegressor, SEDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse

ESTIMATORS = {
    "PLYDS (alpha=3, beta=1)": PolynomialDSRegressor(alpha=3, beta=1),
    "SEDS (BIC, MSE)": SEDSRegressor(random_state=0),
    "LPV-DS (BIC)": LPVDSRegressor(random_state=0),
    "BC (MLP 256x256)": BCRegressor(random_state=0),
}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--motions", nargs="+",
                        default=["Sine", "Angle", "CShape", "GShape", "PShape", "Worm"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--methods", nargs="+", default=list(ESTIMATORS))
    args = parser.parse_args(argv)
    print("| motion | method | fit time (s, median) | train MSE | test MSE | certified |")
    print("|---|---|---|---|---|---|")
    for name in args.motions:
        motion = load_lasa(name)
        train = motion.groups < 4
        for method in args.methods:
            times = []
            for _ in range(args.repeats):
                model = clone(ESTIMATORS[method])
                start = perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ConvergenceWarning)
                    model.fit(motion.data[train], motion.target[train])
                times.append(perf_counter() - start)
            train_mse = paper_mse(motion.target[train], model.predict(motion.data[train]))
            test_mse = paper_mse(motion.target[~train], model.predict(motion.data[~train]))
            cert = getattr(model, "certificate_", None)
            certified = "no guarantee" if cert is None else str(cert.verified)
            print(f"| {name} | {method} | {np.median(times):.3f} | {train_mse:.2f} | "
                  f"{test_mse:.2f} | {certified} |", flush=True)


if __name__ == "__main__":
    main()
