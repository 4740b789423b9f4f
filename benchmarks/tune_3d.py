"""How the 3-D defaults were chosen, on manipulation demonstrations no benchmark tests on.

The manipulation benchmark (``benchmarks/manipulation.py``) records its 50
demonstrations per task with ``random_state=0``; the tuning data here are
recorded with ``random_state=1`` (same tasks, other demonstrations), and
split twice (70 % train) by ``GroupShuffleSplit(random_state=1)``. For each
configuration it prints, against LPV-DS fitted on the same demonstrations,
the geometric mean over the 6 task-splits of the held-out time-aligned
rollout MSE ratio (the paper's Table 1 metric), of the relative-DTW ratio
and of the velocity MSE ratio, the per-split rollout MSE ratios and the
largest distance to the target at the end of a rollout (twice the
demonstration's duration)::

    python -m benchmarks.tune_3d [--configs degree|lead_in|...] [--n-jobs 2]
"""

import argparse
import json
import sys
import warnings

import numpy as np
from joblib import Parallel, delayed
from sklearn.model_selection import GroupShuffleSplit

from plyds_sklearn import LPVDSRegressor, PolynomialDSRegressor, PolynomialDSRegressorCV
from plyds_sklearn.datasets import make_manipulation_demos, manipulation_task_names
from plyds_sklearn.metrics import paper_mse, reproduction_errors

from .tune_defaults import smoothing_rule, with_decay_rate

TUNING_SEED = 1  # the benchmark's demonstrations are recorded with seed 0
CONFIGS = {
    "degree": [{"alpha": 3, "beta": 2, "lead_in": 0.1}, {"alpha": 3, "beta": 2, "lead_in": 0.0},
               {"alpha": 4, "beta": 1, "lead_in": 0.1}, {"alpha": 3, "beta": 2, "lead_in": 0.2},
               {"alpha": 3, "beta": 2, "tube_width": 0.03, "tube_gain": 10}],
    "priors": [{"alpha": 4, "beta": 1, "lead_in": 0.2},
               {"alpha": 4, "beta": 1, "tube_width": 0.08, "tube_gain": 4},
               {"alpha": 4, "beta": 1, "smoothing": 1e-5},
               {"alpha": 4, "beta": 1, "smoothing": 1e-6},
               {"alpha": 4, "beta": 1, "lead_in": 0.0}],
    # the acceleration from rest left out (results/tuning/tune_trim_start.md)
    "trim_start": [{"trim_start": t} for t in (0.0, 0.02, 0.05, 0.1, 0.2)],
    "trim_priors": [{"trim_start": 0.05, "lead_in": 0.2},
                    {"trim_start": 0.05, "tube_width": 0.08, "tube_gain": 4},
                    {"trim_start": 0.05, "smoothing": 1e-6},
                    {"trim_start": 0.05, "alpha": 3, "beta": 2}],
    "trim_lead_in": [{"trim_start": 0.05, "lead_in": 0.2, "smoothing": 1e-6},
                     {"trim_start": 0.1, "lead_in": 0.2},
                     {"trim_start": 0.05, "lead_in": 0.3}],
    # the tube on top of today's defaults (trim, 3-D lead-in, smoothing 1e-6)
    "trim_tube": [{"tube_width": 0.03, "tube_gain": 10}, {"tube_width": 0.08, "tube_gain": 6}],
    # the start trim chosen per task by the search, scored on time-aligned
    # rollouts from the held-out training demonstrations' starts ("search": the
    # keywords of PolynomialDSRegressorCV)
    "search_trim": [{"search": {"scoring": "rollout_mse", "trim_starts": [0.02, 0.05, 0.1],
                                "smoothings": [1e-6]}},
                    {"search": {"scoring": "rollout_mse", "trim_starts": [0.02, 0.05, 0.1]}}],
    # the same search reaching the longer trims that suit demonstrations that
    # linger at rest (pick-and-place: results/tuning/tune_trim_start.md, 0.1-0.2 best)
    "search_trim_wide": [{"search": {"scoring": "rollout_mse",
                                     "trim_starts": [0.02, 0.05, 0.1, 0.2],
                                     "smoothings": [1e-6]}},
                         {"search": {"scoring": "rollout_mse",
                                     "trim_starts": [0.05, 0.1, 0.2, 0.3],
                                     "smoothings": [1e-6]}}],
    "default": [{}],
    # the proved decay Vdot <= -gamma V (tune_defaults' "decay")
    "decay": [{"decay_per_duration": c} for c in (0.0, 0.3, 1.0, 2.0, 4.0)],
    # tune_defaults' "terminal"
    "terminal": [{"terminal_per_duration": c} for c in (0.0, 5.0, 10.0, 20.0)],
    # tune_defaults' "smoothing_constant"
    "smoothing_constant": [{"smoothing_constant": c} for c in (3e-5, 3e-6, 3e-7, 0.0)],
    "smoothing_power": [{"smoothing_power": p} for p in (1.0, 2.0, 3.0, 4.0)],
    # ... with the final approach's rate asked as well
    "smoothing_power_terminal": [{"smoothing_power": p, "terminal_per_duration": 5.0}
                                 for p in (2.0, 3.0, 4.0)],
    # the search offered no trim at all too (each demonstration's own time step)
    "search_trim_none": [{"search": {"scoring": "rollout_mse", "trim_starts": [0.02, 0.05, 0.1],
                                     "smoothings": [1e-6]}},
                         {"search": {"scoring": "rollout_mse",
                                     "trim_starts": [0.0, 0.02, 0.05, 0.1],
                                     "smoothings": [1e-6]}}],
}


def _estimator(config):
    if config is None:
        return LPVDSRegressor(random_state=0)
    if "search" in config:
        return PolynomialDSRegressorCV(**config["search"])
    return PolynomialDSRegressor(**config)


def _split(task, split, configs):
    data = make_manipulation_demos(task, n_demos=50, n_samples=250, random_state=TUNING_SEED)
    splitter = GroupShuffleSplit(n_splits=2, train_size=0.7, random_state=TUNING_SEED)
    train, test = list(splitter.split(data.data, groups=data.groups))[split]
    held_out = [data.demos[k] for k in np.unique(data.groups[test])]
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for config in [None, *configs]:
            params = None if config is None else with_decay_rate(
                config, data.data[train], data.target[train], data.groups[train])
            rule = ({} if params is None else
                    {"constant": params.pop("smoothing_constant", None),
                     "power": params.pop("smoothing_power", None)})
            model = _estimator(params)
            # the search's folds are whole demonstrations
            groups = ({"groups": data.groups[train]}
                      if isinstance(model, PolynomialDSRegressorCV) else {})
            with smoothing_rule(**rule):
                model.fit(data.data[train], data.target[train], **groups)
            errors = reproduction_errors(model, [d.pos for d in held_out],
                                         dt=[d.dt for d in held_out])
            rows.append({"config": "LPV-DS" if config is None else json.dumps(config),
                         "task": task, "split": split,
                         "rollout_mse": float(np.mean(errors["mse"])),
                         "dtw": float(np.mean(errors["relative_dtw"])),
                         "mse": paper_mse(data.target[test], model.predict(data.data[test])),
                         "final": float(np.max(errors["final_error"]))})
    return rows


def summarise(rows):
    reference = {(r["task"], r["split"]): r for r in rows if r["config"] == "LPV-DS"}

    def geo(config, key):
        ratios = [r[key] / reference[(r["task"], r["split"])][key]
                  for r in rows if r["config"] == config]
        return float(np.exp(np.mean(np.log(ratios)))), ratios

    lines = ["| configuration | rollout MSE ratio | DTW ratio | velocity MSE ratio "
             "| rollout MSE ratio per task-split | largest final distance (mm) |",
             "|---|---|---|---|---|---|"]
    for config in dict.fromkeys(r["config"] for r in rows):
        rollout, per_split = geo(config, "rollout_mse")
        final = max(r["final"] for r in rows if r["config"] == config)
        lines.append(f"| `{config}` | {rollout:.3f} | {geo(config, 'dtw')[0]:.3f} "
                     f"| {geo(config, 'mse')[0]:.3f} "
                     f"| {' '.join(f'{v:.2f}' for v in per_split)} | {final:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.tune_3d",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--configs", nargs="+", default=["default"], choices=list(CONFIGS))
    parser.add_argument("--n-jobs", type=int, default=1)
    args = parser.parse_args(argv)
    configs = [c for name in args.configs for c in CONFIGS[name]]
    results = Parallel(n_jobs=args.n_jobs)(
        delayed(_split)(task, split, configs)
        for task in manipulation_task_names() for split in range(2))
    print(summarise([row for rows in results for row in rows]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
