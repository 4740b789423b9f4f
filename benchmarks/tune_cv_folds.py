"""How PolynomialDSRegressorCV's folds are fitted: certified, or unconstrained.

The search scores each candidate on held-out demonstrations. Fitting every
fold's candidates with the certificate costs one certified fit per candidate
and fold (nine on the default grid); the unconstrained minimiser of the same
objective (``fold_fits="unconstrained"``) is one small least-squares solve.
The question is whether it chooses as well, and whether ``"auto"`` (unconstrained
unless the certificate binds on the data, then certified) does. Tuning set of
:mod:`benchmarks.tune_defaults` (the 18 LASA motions outside the paper
protocol's eight, demonstrations 1-4 only): train on three demonstrations
(the search's folds inside them), validate the refit on the fourth, each in
turn (72 folds), or with ``--demos 1`` train on one (the search's folds its
contiguous segments) and validate on the other three. Printed: the geometric mean of the held-out velocity MSE
ratio to LPV-DS fitted on the same demonstrations, the folds where the two
choices agree, and the searches' fit times::

    python -m benchmarks.tune_cv_folds [--demos 3 1] [--every 4] [--n-jobs 2]
        [--out benchmarks/results/tuning]
"""

import argparse
import sys
import warnings
from collections import defaultdict
from pathlib import Path
from time import perf_counter

import numpy as np
from joblib import Parallel, delayed

from plyds_sklearn import LPVDSRegressor, PolynomialDSRegressorCV
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse

from ._provenance import provenance
from .tune_defaults import report, tuning_folds

FOLD_FITS = ("certified", "unconstrained", "auto")


def _fold(motion_name, train, validation):
    motion = load_lasa(motion_name)
    X, y, groups = motion.data, motion.target, motion.groups
    tr, va = np.isin(groups, train), np.isin(groups, validation)
    row = {"motion": motion_name, "n_train": len(train)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        start = perf_counter()
        reference = LPVDSRegressor(random_state=0).fit(X[tr], y[tr])
        row["lpvds_time"] = perf_counter() - start
        reference = paper_mse(y[va], reference.predict(X[va]))
        for fold_fits in FOLD_FITS:
            start = perf_counter()
            search = PolynomialDSRegressorCV(fold_fits=fold_fits).fit(
                X[tr], y[tr], groups=groups[tr])
            row[f"{fold_fits}_time"] = perf_counter() - start
            row[f"{fold_fits}_choice"] = search.best_index_
            row[f"{fold_fits}_certified"] = bool(search.certificate_.verified)
            row[f"{fold_fits}_used"] = search.fold_fits_
            row[f"{fold_fits}_cost"] = search.constraint_cost_
            row[fold_fits] = paper_mse(y[va], search.predict(X[va])) / reference
    return row


def _geo(values):
    return float(np.exp(np.mean(np.log(values))))


def summarise(rows):
    lines = []
    for n_train in dict.fromkeys(r["n_train"] for r in rows):
        lines += [f"### {n_train} training demonstration{'s' if n_train > 1 else ''}", "",
                  *_summary(rows=[r for r in rows if r["n_train"] == n_train]), ""]
    return "\n".join(lines)


def _summary(rows):
    lines = ["| fold fits | MSE ratio to LPV-DS | refits certified | folds fitted certified "
             "| mean search time (s) | ratio to one LPV-DS fit |",
             "|---|---|---|---|---|---|"]
    lpvds_time = np.mean([r["lpvds_time"] for r in rows])
    for fold_fits in FOLD_FITS:
        time = np.mean([r[f"{fold_fits}_time"] for r in rows])
        lines.append(f"| `{fold_fits}` | {_geo([r[fold_fits] for r in rows]):.4f} "
                     f"| {sum(r[f'{fold_fits}_certified'] for r in rows)}/{len(rows)} "
                     f"| {sum(r[f'{fold_fits}_used'] == 'certified' for r in rows)}/{len(rows)} "
                     f"| {time:.2f} | {time / lpvds_time:.2f} |")
    same = sum(r["certified_choice"] == r["unconstrained_choice"] for r in rows)
    better = sum(r["unconstrained"] < r["certified"] for r in rows)
    worse = sum(r["unconstrained"] > r["certified"] for r in rows)
    lines += ["", f"Same choice on {same} of {len(rows)} folds; where they differ the "
              f"unconstrained folds' choice has the lower held-out MSE on {better}, "
              f"the higher on {worse}.", "",
              "| motion | certified | unconstrained | auto | constraint cost of the refit |",
              "|---|---|---|---|---|"]
    by_motion = defaultdict(list)
    for r in rows:
        by_motion[r["motion"]].append(r)
    lines += [f"| {m} | {_geo([r['certified'] for r in g]):.3f} "
              f"| {_geo([r['unconstrained'] for r in g]):.3f} | {_geo([r['auto'] for r in g]):.3f} "
              f"| {min(r['auto_cost'] for r in g):.3f}-{max(r['auto_cost'] for r in g):.3f} |"
              for m, g in by_motion.items()]
    return lines


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.tune_cv_folds",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, nargs="+", default=[3], choices=[1, 3],
                        help="training demonstrations per fold")
    parser.add_argument("--every", type=int, default=1,
                        help="every k-th fold only (4: one per motion and condition)")
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="two folds of one motion")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)
    folds = [f for n in args.demos
             for f in [f for f in tuning_folds() if len(f[1]) == n][::args.every]]
    folds = folds[:2] if args.quick else folds
    rows = Parallel(n_jobs=args.n_jobs)(delayed(_fold)(*fold) for fold in folds)
    report(summarise(rows), args.out, "tune_cv_folds.md", record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
