"""How much better another prior setting's rollouts must be to replace the default priors.

``PolynomialDSRegressorCV`` compares its prior settings (tube width 0 or
0.05, lead-in 0 or "auto") by the held-out rollouts of each setting's best
candidate, and keeps the default priors unless another setting beats them
by more than a relative ``margin`` and more than one standard error over
the folds (:func:`plyds_sklearn._core._folds.rank_prior_settings`). This
script measures the choice of ``margin`` on data no benchmark tests on:

- ``lasa``: the tuning set of ``benchmarks/tune_defaults.py`` (the 18
  single-pattern LASA motions outside the paper protocol's eight,
  demonstrations 1-4 only), trained on one demonstration (validated on
  the other three) and on three (validated on the fourth);
- ``scattered``: trajectories of known globally stable fields from
  scattered starts with other seeds than ``benchmarks/known_systems.py``'s
  (its 2-D and 3-D systems; five training and three validation
  trajectories).

One search per fold gives every setting's fold errors; for each margin the
setting it would choose is refitted by the search restricted to that
setting (what the search does once it has chosen), and scored against
LPV-DS fitted on the same data: held-out velocity MSE and rollout relative
DTW (geometric means of the ratios), and how often the default priors were
replaced::

    python -m benchmarks.tune_prior_margin [--n-jobs 2]
        [--out benchmarks/results/tuning]
"""

import argparse
import sys
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

from plyds_sklearn import LPVDSRegressor, PolynomialDSRegressorCV
from plyds_sklearn._core._folds import rank_prior_settings
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse, reproduction_errors, sample_interval

from .known_systems import make_systems, simulate
from ._provenance import provenance
from .tune_defaults import _geo, report, tuning_folds

MARGINS = (0.0, 0.05, 0.1, 0.25, np.inf)
PRIOR_KEYS = ("tube_width", "lead_in", "trim_start")
# seeds of the scattered starts (known_systems.py uses the dimension)
SEEDS = (11, 12)


def lasa_sets():
    """(name, X, y, groups, validation demos) of the LASA tuning folds."""
    for motion_name, train, validation in tuning_folds():
        motion = load_lasa(motion_name)
        keep = np.isin(motion.groups, train)
        yield (f"{motion_name} {len(train)}", len(train), motion.data[keep],
               motion.target[keep], motion.groups[keep],
               [(motion.demos[k].pos, motion.demos[k].vel) for k in validation])


def scattered_sets():
    """The same for trajectories of known fields from scattered starts."""
    for name, system in make_systems().items():
        if system.n_dims > 3:
            continue
        for seed in SEEDS:
            data = simulate(system, n_train=5, n_test=3, n_samples=400, seed=seed)
            yield (f"{name} seed {seed}", 5, data["X"], data["y"], data["groups"],
                   data["test"])


def _errors(model, validation):
    positions = [p for p, _ in validation]
    rollouts = reproduction_errors(model, positions,
                                   dt=[sample_interval(p, v) for p, v in validation])
    mse = paper_mse(np.vstack([v for _, v in validation]), model.predict(np.vstack(positions)))
    return mse, float(np.mean(rollouts["relative_dtw"]))


def _evaluate(set_name, name, n_train, X, y, groups, validation):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reference = _errors(LPVDSRegressor(random_state=0).fit(X, y), validation)
        search = PolynomialDSRegressorCV().fit(X, y, groups=groups)
        fold_errors = {tuple(row[k] for k in PRIOR_KEYS): row["split_rollout_errors"]
                       for row in search.prior_scores_}
        default = search._default_priors()
        scored = {}
        rows = []
        for margin in MARGINS:
            chosen = rank_prior_settings(fold_errors, reference=default, margin=margin)[0]
            if chosen not in scored:
                grid = {"tube_widths": [chosen[0]], "lead_ins": [chosen[1]],
                        "trim_starts": [chosen[2]]}
                refit = PolynomialDSRegressorCV(**grid).fit(X, y, groups=groups)
                scored[chosen] = _errors(refit, validation)
            mse, dtw = scored[chosen]
            rows.append({"set": set_name, "name": name, "n_train": n_train,
                         "margin": margin, "replaced": chosen != default,
                         "mse_ratio": mse / reference[0], "dtw_ratio": dtw / reference[1]})
    return rows


def summarise(rows):
    """Per set, training size and margin: geometric-mean ratios to LPV-DS."""
    groups = defaultdict(list)
    for row in rows:
        groups[(row["set"], row["n_train"], row["margin"])].append(row)
    lines = ["| set | training demos | margin | fits | priors replaced | MSE ratio "
             "| DTW ratio |", "|---|---|---|---|---|---|---|"]
    for (set_name, n_train, margin), group in groups.items():
        geo = {key: _geo([r[key] for r in group]) for key in ("mse_ratio", "dtw_ratio")}
        replaced = sum(r["replaced"] for r in group)
        label = "never" if not np.isfinite(margin) else f"{margin:g}"
        lines.append(f"| {set_name} | {n_train} | {label} | {len(group)} | {replaced} "
                     f"| {geo['mse_ratio']:.3f} | {geo['dtw_ratio']:.3f} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.tune_prior_margin",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--sets", nargs="+", default=["lasa", "scattered"],
                        choices=["lasa", "scattered"])
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="two folds of each set")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)
    makers = {"lasa": lasa_sets, "scattered": scattered_sets}
    jobs = []
    for set_name in args.sets:
        sets = list(makers[set_name]())
        for data in sets[:2] if args.quick else sets:
            jobs.append(delayed(_evaluate)(set_name, *data))
    results = Parallel(n_jobs=args.n_jobs)(jobs)
    report(summarise([row for rows in results for row in rows]), args.out,
           "tune_prior_margin.md", record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
