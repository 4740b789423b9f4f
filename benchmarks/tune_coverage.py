"""The smoothing default by covered ground against by count, on the tuning motions.

``smoothing="auto"`` was ``3e-5`` divided by the number of demonstrations;
it is now divided by the demonstrations' worth of ground the data cover
(:func:`plyds_sklearn._core._demonstrations.covered_demonstrations`). The two
agree on distinct routes and differ where demonstrations repeat the same
ground. Measured on the tuning set of ``benchmarks/tune_defaults.py`` (the
18 single-pattern LASA motions outside the paper protocol's eight,
demonstrations 1-4 only: train three, validate on the fourth, each in turn)
in two conditions:

- ``distinct``: the three training demonstrations as recorded;
- ``repeated``: each of them three times, the repeats displaced by a
  constant offset of 0.3% of the extent in a random direction (nine
  recordings along three routes, as when a user records one motion many
  times).

For each, ``PolynomialDSRegressor()`` with the smoothing by count
(``smoothing = 3e-5 / n``, given explicitly) and by covered ground (the
default), against LPV-DS fitted on the same training data: the geometric
mean over folds of the held-out velocity MSE ratio and of the rollout
relative-DTW ratio, and the mean smoothing weight::

    python -m benchmarks.tune_coverage [--n-jobs 2] [--out benchmarks/results/tuning]
"""

import argparse
import sys
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

from plyds_sklearn import LPVDSRegressor, PolynomialDSRegressor
from plyds_sklearn._core._smoothness import default_smoothing
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse, reproduction_errors

from ._provenance import provenance
from .tune_defaults import _geo, report, tuning_folds

N_REPEATS = 3
# the repeats' displacement, as a fraction of the motion's extent
OFFSET = 0.003


def _training_data(motion, train, condition, seed):
    """Stacked positions, velocities and demonstration labels of one condition."""
    extent = np.ptp(motion.data, axis=0).max()
    rng = np.random.default_rng(seed)
    parts = []
    for k in train:
        demo = motion.demos[k]
        parts.append((demo.pos, demo.vel))
        if condition == "repeated":
            for _ in range(N_REPEATS - 1):
                direction = rng.normal(size=demo.pos.shape[1])
                offset = OFFSET * extent * direction / np.linalg.norm(direction)
                parts.append((demo.pos + offset, demo.vel))
    X = np.vstack([p for p, _ in parts])
    y = np.vstack([v for _, v in parts])
    groups = np.repeat(np.arange(len(parts)), [len(p) for p, _ in parts])
    return X, y, groups


def _errors(model, motion, validation):
    demos = [motion.demos[k] for k in validation]
    rollouts = reproduction_errors(model, [d.pos for d in demos], dt=[d.dt for d in demos])
    X = np.vstack([d.pos for d in demos])
    y = np.vstack([d.vel for d in demos])
    return paper_mse(y, model.predict(X)), float(np.mean(rollouts["relative_dtw"]))


def _fold(motion_name, train, validation, seed):
    if len(train) < 2:  # one demonstration: coverage and count agree (1)
        return []
    motion = load_lasa(motion_name)
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for condition in ("distinct", "repeated"):
            X, y, groups = _training_data(motion, train, condition, seed)
            n_demos = len(np.unique(groups))
            reference = _errors(LPVDSRegressor(random_state=0).fit(X, y, groups=groups),
                                motion, validation)
            for rule, smoothing in (("count", default_smoothing(n_demos)),
                                    ("coverage", "auto")):
                model = PolynomialDSRegressor(smoothing=smoothing).fit(X, y, groups=groups)
                mse, dtw = _errors(model, motion, validation)
                rows.append({"motion": motion_name, "condition": condition, "rule": rule,
                             "smoothing": model.smoothing_,
                             "mse_ratio": mse / reference[0],
                             "dtw_ratio": dtw / reference[1]})
    return rows


def summarise(rows):
    """A markdown table: per condition and rule, the geometric-mean ratios."""
    groups = defaultdict(list)
    for row in rows:
        groups[(row["condition"], row["rule"])].append(row)
    lines = ["| condition | smoothing by | folds | mean smoothing | MSE ratio | DTW ratio |",
             "|---|---|---|---|---|---|"]
    for (condition, rule), group in groups.items():
        geo = {key: _geo([r[key] for r in group]) for key in ("mse_ratio", "dtw_ratio")}
        smoothing = np.mean([r["smoothing"] for r in group])
        lines.append(f"| {condition} | {rule} | {len(group)} | {smoothing:.2g} "
                     f"| {geo['mse_ratio']:.3f} | {geo['dtw_ratio']:.3f} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.tune_coverage",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="two folds of one motion")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)
    folds = [fold for fold in tuning_folds() if len(fold[1]) > 1]
    folds = folds[:2] if args.quick else folds
    results = Parallel(n_jobs=args.n_jobs)(
        delayed(_fold)(*fold, seed) for seed, fold in enumerate(folds))
    report(summarise([row for rows in results for row in rows]), args.out,
           "tune_coverage.md", record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
