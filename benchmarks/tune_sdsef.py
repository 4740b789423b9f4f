"""How SDSEFRegressor's ``min_speed`` was chosen, on LASA motions the paper protocol does not test.

For each motion and value: train on demonstrations 1-4, print the CPU time
of the fit, the velocity MSE on demonstrations 5-7 (LPV-DS's on the same
split beside it), the stability rate from 40 starts in a box 3x the data
(:func:`plyds_sklearn.metrics.stability_rate`) and the relative DTW of
rollouts from the held-out starts (twice their duration)::

    python -m benchmarks.tune_sdsef --motions Leaf_2 Trapezoid --min-speeds 1e-12 0.05 0.2 0.5
"""

import argparse
import json
import sys
import time
import warnings

import numpy as np

from plyds_sklearn import LPVDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import reproduction_errors, stability_rate


def evaluate(motion_name, min_speed):
    """One row: fit time, held-out MSE (and LPV-DS's), stability rate, rollout DTW."""
    import torch

    from plyds_sklearn.neural import SDSEFRegressor

    torch.set_num_threads(1)
    motion = load_lasa(motion_name)
    train, test = motion.groups < 4, motion.groups >= 4
    X, y = motion.data, motion.target
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        start = time.process_time()
        model = SDSEFRegressor(min_speed=min_speed, random_state=0).fit(X[train], y[train])
        cpu = time.process_time() - start
        lpv = LPVDSRegressor(random_state=0).fit(X[train], y[train])
    def mse(m):
        return float(np.mean(np.sum((m.predict(X[test]) - y[test]) ** 2, axis=1)) / 2)
    held_out = motion.demos[4:]
    errors = reproduction_errors(model, [d.pos for d in held_out],
                                 dt=[d.dt for d in held_out])
    return {"motion": motion_name, "min_speed": min_speed, "cpu_s": round(cpu, 1),
            "mse": round(mse(model), 2), "lpv_mse": round(mse(lpv), 2),
            "stability": stability_rate(model, X, factor=3.0, n_starts=40, random_state=0),
            "rdtw": round(float(np.mean(errors["relative_dtw"])), 4)}


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.tune_sdsef",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--motions", nargs="+", default=["Leaf_2", "Trapezoid"])
    parser.add_argument("--min-speeds", nargs="+", type=float,
                        default=[1e-12, 0.05, 0.2, 0.5])
    args = parser.parse_args(argv)
    for motion in args.motions:
        for value in args.min_speeds:
            print(json.dumps(evaluate(motion, value)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
