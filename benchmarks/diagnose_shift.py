"""Where PLYDS's held-out velocity error comes from, on tuning data only.

The ds-opt protocol trains on LASA demonstrations 1-4 and tests on 5-7; there
PLYDS loses to LPV-DS on several motions while it wins on all of them when
validated within demonstrations 1-4. This script asks, on the tuning set of
:mod:`benchmarks.tune_defaults` (the 18 motions outside the paper protocol's
eight, demonstrations 1-4 only; 5-7 are never read), train on three and
validate on the fourth, each in turn:

- what the certificate costs: the same f-step (data term, curvature prior,
  lead-in and corrective samples) solved without the Lyapunov constraint;
- whether any validation pattern reproduces a loss: the validation
  demonstration by its index (1-4, as recorded: a later demonstration
  standing for a later session), and by its distance from the training
  demonstrations (mean distance of its samples to the nearest training
  sample, a fraction of the data's extent).

It prints the geometric means of the held-out velocity MSE ratio to LPV-DS
fitted on the same demonstrations::

    python -m benchmarks.diagnose_shift [--n-jobs 2] [--out benchmarks/results/tuning]
"""

import argparse
import sys
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from scipy.spatial import cKDTree

from plyds_sklearn import LPVDSRegressor, PolynomialDSRegressor
from plyds_sklearn._core._certified_fit import field_loss, unconstrained_coefficients
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse

from ._provenance import provenance
from .tune_defaults import report, tuning_folds


def unconstrained_field(model, X, y):
    """The minimiser of ``model``'s f-step objective without the Lyapunov
    constraint: the same samples (start trim, lead-in, corrective copies) and
    curvature prior, in the coordinates of ``model.coef_``."""
    Z, Zdot, weights = model._training_data(*model._normalise(X, y, None))
    loss = field_loss(Z, Zdot, weights / weights.sum(), model.field_exponents_,
                      output_scale=model._axis_ratio(), smoothing=model.smoothing_)
    return unconstrained_coefficients(loss)


def _fold(motion_name, train, validation):
    motion = load_lasa(motion_name)
    X, y, groups = motion.data, motion.target, motion.groups
    tr, va = np.isin(groups, train), np.isin(groups, validation)
    distance = cKDTree(X[tr]).query(X[va])[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reference = paper_mse(y[va], LPVDSRegressor(random_state=0).fit(X[tr], y[tr])
                              .predict(X[va]))
        model = PolynomialDSRegressor().fit(X[tr], y[tr])
        certified = paper_mse(y[va], model.predict(X[va]))
        model.coef_ = unconstrained_field(model, X[tr], y[tr])
        free = paper_mse(y[va], model.predict(X[va]))
    return {"motion": motion_name, "validation": int(validation[0]) + 1,
            "offset": float(np.mean(distance) / np.ptp(X, axis=0).max()),
            "certified": certified / reference, "unconstrained": free / reference}


def _geo(values):
    return float(np.exp(np.mean(np.log(values))))


def _row(label, group):
    return (f"| {label} | {len(group)} | {_geo([r['certified'] for r in group]):.3f} "
            f"| {_geo([r['unconstrained'] for r in group]):.3f} "
            f"| {sum(r['certified'] > 1 for r in group)} |")


def summarise(rows):
    header = ("| {} | folds | PLYDS (certified) | same f-step, unconstrained "
              "| folds lost to LPV-DS |\n|---|---|---|---|---|")
    by_motion = defaultdict(list)
    for r in rows:
        by_motion[r["motion"]].append(r)
    lines = [header.format("motion"), _row("all", rows)]
    lines += [_row(m, g) for m, g in by_motion.items()]
    lines += ["", header.format("validation demonstration")]
    lines += [_row(str(k), [r for r in rows if r["validation"] == k]) for k in range(1, 5)]
    offsets = np.array([r["offset"] for r in rows])
    edges = np.quantile(offsets, [0, 1 / 3, 2 / 3, 1])
    tercile = np.clip(np.searchsorted(edges, offsets, side="right") - 1, 0, 2)
    lines += ["", header.format("offset from the training demonstrations (of the extent)")]
    for k in range(3):
        group = [r for r, t in zip(rows, tercile) if t == k]
        lines.append(_row(f"{edges[k]:.3f}-{edges[k + 1]:.3f}", group))
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.diagnose_shift",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="four folds of one motion")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)
    folds = [f for f in tuning_folds() if len(f[1]) == 3]
    folds = folds[:4] if args.quick else folds
    rows = Parallel(n_jobs=args.n_jobs)(delayed(_fold)(*fold) for fold in folds)
    report(summarise(rows), args.out, "diagnose_shift.md", record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
