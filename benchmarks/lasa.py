"""LASA benchmarks: PLYDS against SEDS, LPV-DS and BC, with scikit-learn model selection.

Run from the repository root::

    python -m benchmarks.lasa EXPERIMENT [--methods ...] [--motions ...]
        [--n-splits N] [--n-jobs J] [--backend loky|dask] [--scheduler ADDRESS]
        [--select fixed|grid] [--quick] [--out results/]

Experiments (DESIGN, section 4); every one reports, besides its velocity
errors, the rollouts from the held-out demonstrations' starts (twice their
duration, one set of rollouts per fit): relative DTW (``test_rdtw``, mean
matched distance over path length), the paper's time-aligned rollout MSE,
DTW, SEA and the final distance to the target:

- ``paper``: the paper's 8 motions, random train/test splits of whole
  demonstrations (``GroupShuffleSplit``), velocity MSE ``1/(2N) sum |e|^2``
  mean +- std and fit time;
- ``ds-opt``: the 26 single-pattern motions, demonstrations 1-4 train and
  5-7 test, raw units: velocity RMSE, e_dot, rollout errors, stability
  rate, fit time;
- ``one-demo``: sample efficiency, one demonstration for training
  (``LeaveOneGroupOut`` reversed: train on one, test on the six others);
- ``degree``: PLYDS with alpha in {2, 3, 4, 5};
- ``ablation``: unconstrained polynomial least squares against certified
  PLYDS, same monomials (stability rate, streamline plots);
- ``lyapunov``: PLYDS with beta in {1, 2, 3};
- ``noise``: uniform additive noise on the training positions;
- ``size``: fit time against the number of training samples.

Every experiment writes ``<out>/<experiment>.csv`` (one row per fit),
``<out>/<experiment>.provenance.json`` (the command, commit and date of the
run), ``<out>/<experiment>.md`` (the summary table under that provenance; a
``--from-csv`` rebuild keeps the run's and adds its own) and PNG figures. While it runs,
each finished (method, motion) job's rows go to
``<out>/<experiment>.checkpoint.jsonl``; ``--resume`` continues a stopped run
from it (the neural baselines' runs take hours). Jobs run with
joblib (``--n-jobs``); ``--backend dask`` runs the same jobs on a
``dask.distributed`` cluster (a ``LocalCluster``, or ``--scheduler``).
"""

import argparse
import csv
import json
import sys
import warnings
from pathlib import Path
from time import perf_counter

import numpy as np
from joblib import Parallel, delayed, parallel_config
from sklearn.base import BaseEstimator, clone
from sklearn.exceptions import ConvergenceWarning
from sklearn.model_selection import (
    GridSearchCV,
    GroupKFold,
    GroupShuffleSplit,
    cross_validate,
)

from plyds_sklearn import (
    BCRegressor,
    LPVDSRegressor,
    PolynomialDSRegressor,
    PolynomialDSRegressorCV,
    PolynomialLSRegressor,
    SEDSRegressor,
)
from plyds_sklearn.datasets import lasa_motion_names, load_lasa
from plyds_sklearn.neural import GAILRegressor, SDSEFRegressor
from plyds_sklearn.metrics import (
    make_rollout_scorer,
    make_stability_scorer,
    paper_mse_scorer,
    velocity_cosine_scorer,
    velocity_rmse_scorer,
)

from ._provenance import provenance, table_header

PAPER_MOTIONS = ["GShape", "PShape", "Sine", "Worm", "Angle", "CShape", "NShape",
                 "DoubleBendedLine"]
METHODS = ["PLYDS", "PLYDS-CV", "PLYDS-CV-rollout", "PLYDS-CV-timed", "SEDS", "LPV-DS", "BC",
           "SDS-EF", "GAIL"]
DEFAULT_METHODS = ["PLYDS", "PLYDS-CV", "SEDS", "LPV-DS", "BC"]
# the summaries give each method's geometric-mean ratio to this one
REFERENCE_METHOD = "LPV-DS"
EXPERIMENTS = ["paper", "ds-opt", "one-demo", "degree", "ablation", "lyapunov", "noise",
               "size"]


def make_methods(quick, select, grid_methods=()):
    """The estimators to compare; those in ``grid_methods`` wrapped in a nested
    GridSearchCV (GroupKFold over the training demonstrations) when ``select``
    is ``"grid"``. SEDS and LPV-DS choose their number of components by BIC;
    PLYDS-CV chooses its degree and smoothing by its own GroupKFold over the
    training demonstrations (segments of one with a single demonstration).
    """
    bc_size = (64, 64) if quick else (256, 256)
    methods = {
        "PLYDS": (PolynomialDSRegressor(), None),
        "PLYDS-CV": (PolynomialDSRegressorCV(alphas=(3, 4), smoothings=(1e-5, 1e-4))
                     if quick else PolynomialDSRegressorCV(), None),
        # the same search scored by held-out rollouts, over two tube widths (the
        # lead-in kept, as before the default grid compared it)
        "PLYDS-CV-rollout": (PolynomialDSRegressorCV(
            alphas=(3,), smoothings=(1e-5,), tube_widths=(0.03, 0.06), lead_ins=("auto",),
            scoring="rollout")
            if quick else PolynomialDSRegressorCV(tube_widths=(0.03, 0.06), lead_ins=("auto",),
                                                  scoring="rollout"), None),
        # the start trim chosen per task on time-aligned held-out rollouts (the
        # Table 1 metric), smoothing as chosen on the 3-D tuning data
        # (results/tuning/tune_trim_start.md)
        "PLYDS-CV-timed": (PolynomialDSRegressorCV(
            alphas=(3,) if quick else "auto", smoothings=(1e-6,), trim_starts=(0.02, 0.05, 0.1),
            tube_widths=(0.05,), lead_ins=("auto",), scoring="rollout_mse"), None),
        "SEDS": (SEDSRegressor(max_iter=100 if quick else 500, random_state=0),
                 {"n_components": [3, 5]}),
        "LPV-DS": (LPVDSRegressor(random_state=0), {"n_components": [3, 5, 7]}),
        "BC": (BCRegressor(hidden_layer_sizes=bc_size, max_iter=20 if quick else 200,
                           random_state=0), None),
        # the neural extra's baselines (fitting needs PyTorch)
        "SDS-EF": (SDSEFRegressor(max_iter=50 if quick else 1000, random_state=0), None),
        "GAIL": (GAILRegressor(n_timesteps=2048 if quick else 200_000, random_state=0),
                 None),
    }
    out = {}
    for name, (estimator, grid) in methods.items():
        if select == "grid" and grid and name in grid_methods:
            estimator = GridSearchCV(estimator, grid, cv=GroupKFold(n_splits=3),
                                     scoring=paper_mse_scorer)
        out[name] = estimator
    return out


class TrainingNoise(BaseEstimator):
    """Fit ``estimator`` on positions with uniform noise in [-noise, noise].

    Predictions, rollouts and fitted attributes are those of the fitted copy
    (``estimator_``), so held-out scoring sees the clean test data.
    """

    def __init__(self, estimator, noise=0.0, random_state=0):
        self.estimator = estimator
        self.noise = noise
        self.random_state = random_state

    def fit(self, X, y, **fit_params):
        X = np.asarray(X, dtype=float)
        rng = np.random.default_rng(self.random_state)
        noisy = X + rng.uniform(-self.noise, self.noise, size=X.shape)
        self.estimator_ = clone(self.estimator).fit(noisy, y, **fit_params)
        return self

    def __getattr__(self, name):
        fitted = self.__dict__.get("estimator_")
        if fitted is None or name.startswith("__"):
            raise AttributeError(name)
        return getattr(fitted, name)


def _scoring(stability_starts):
    """Velocity errors, and rollout errors from the held-out demonstrations'
    starts (one set of rollouts for twice each one's duration, at each one's
    time step)."""
    scoring = {"mse": paper_mse_scorer, "rmse": velocity_rmse_scorer,
               "e_dot": velocity_cosine_scorer}
    scoring.update({name: make_rollout_scorer(metric) for name, metric in (
        ("rdtw", "relative_dtw"), ("rollout_mse", "mse"), ("dtw", "dtw"), ("sea", "sea"),
        ("final_error", "final_error"))})
    if stability_starts:
        scoring["stability_rate"] = make_stability_scorer(n_starts=stability_starts)
    return scoring


def _takes_groups(estimator):
    # searches over demonstrations are given the demonstration labels
    if isinstance(estimator, TrainingNoise):
        estimator = estimator.estimator
    return isinstance(estimator, (GridSearchCV, PolynomialDSRegressorCV))


def _certified(model):
    model = getattr(model, "best_estimator_", model)
    model = model.__dict__.get("estimator_", model)
    cert = getattr(model, "certificate_", None)
    return "none" if cert is None else str(bool(cert.verified))


def evaluate(experiment, method, estimator, motion_name, splits, *, stability_starts=0,
             noise=0.0):
    """``cross_validate`` one method on one motion over splits of whole demonstrations.

    ``splits`` maps each split's number in the protocol to its (train
    demonstrations, test demonstrations); the returned rows (one per split)
    carry the fit and score times of ``cross_validate``, the velocity and
    rollout errors on the held-out demonstrations (and the stability rate
    when asked) and whether each fit is certified.
    """
    motion = load_lasa(motion_name)
    X, y, groups = motion.data, motion.target, motion.groups
    split_ids = list(splits)
    cv = [(np.flatnonzero(np.isin(groups, tr)), np.flatnonzero(np.isin(groups, te)))
          for tr, te in splits.values()]
    if noise:
        estimator = TrainingNoise(estimator, noise=noise)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # convergence and fit-failure warnings
        result = cross_validate(
            estimator, X, y, groups=groups, cv=cv,
            scoring=_scoring(stability_starts),
            return_estimator=True, error_score=np.nan,
            params={"groups": groups} if _takes_groups(estimator) else None,
        )
    rows = []
    for i, (train_idx, _) in enumerate(cv):
        row = {"experiment": experiment, "method": method, "motion": motion_name,
               "split": int(split_ids[i]), "n_train": len(train_idx), "noise": noise,
               "fit_time": float(result["fit_time"][i]),
               "score_time": float(result["score_time"][i])}
        for key, values in result.items():
            if key.startswith(("test_", "train_")):
                sign = 1.0 if key.endswith("stability_rate") else -1.0
                row[key] = sign * float(values[i])
        row["status"] = "failed" if np.isnan(row["test_mse"]) else "ok"
        row["certified"] = _certified(result["estimator"][i])
        rows.append(row)
    return rows


def plan(args):
    """The list of job keyword arguments of an experiment (one per method and motion)."""
    quick = args.quick
    # one training demonstration cannot be split for a nested search
    select = "fixed" if args.experiment == "one-demo" else args.select
    methods = make_methods(quick, select, args.grid_methods)
    chosen = {name: methods[name] for name in args.methods}
    demos = np.arange(7)
    ds_opt_split = [(demos[:4], demos[4:])]
    experiment = args.experiment
    single = lasa_motion_names(multi_models=False)
    default_motions = {"ds-opt": single[:2] if quick else single}
    motions = args.motions or default_motions.get(
        experiment, PAPER_MOTIONS[:2] if quick else PAPER_MOTIONS
    )
    stability = 20 if quick else 200
    variants = [(name, est, {}) for name, est in chosen.items()]
    if experiment == "paper":
        n_splits = args.n_splits or (2 if quick else 20)
        splitter = GroupShuffleSplit(n_splits=n_splits, test_size=2, random_state=0)
        splits = [(demos[tr], demos[te]) for tr, te in splitter.split(demos, groups=demos)]
    elif experiment == "ds-opt":
        splits = ds_opt_split
        variants = [(n, e, {"stability_starts": stability}) for n, e, _ in variants]
    elif experiment == "one-demo":
        n_splits = args.n_splits or (1 if quick else 7)
        splits = [([d], np.delete(demos, d)) for d in range(n_splits)]
    elif experiment == "size":
        splits = [(demos[:k], demos[k:]) for k in (1, 2, 4, 6)]
    else:
        splits = ds_opt_split
        if experiment == "degree":
            variants = [(f"PLYDS alpha={a}", PolynomialDSRegressor(alpha=a), {})
                        for a in (2, 3, 4, 5)]
        elif experiment == "lyapunov":
            variants = [(f"PLYDS beta={b}", PolynomialDSRegressor(beta=b), {})
                        for b in (1, 2, 3)]
        elif experiment == "ablation":
            variants = [(name, est, {"stability_starts": stability}) for name, est in (
                ("least squares (alpha=5)", PolynomialLSRegressor(alpha=5)),
                ("PLYDS (alpha=5)", PolynomialDSRegressor(alpha=5)))]
        elif experiment == "noise":
            variants = [(f"{name} noise={level}", est, {"noise": level})
                        for level in (0.0, 1.0, 2.0, 5.0) for name, est in chosen.items()]
    # resume a run: the protocol's splits from ``first_split`` on, numbered as in it
    first = getattr(args, "first_split", 0)
    if not 0 <= first < len(splits):
        raise ValueError(f"--first-split {first}: the experiment has {len(splits)} splits")
    splits = {k: split for k, split in enumerate(splits) if k >= first}
    return [dict(experiment=experiment, method=name, estimator=est, motion_name=motion,
                 splits=splits, **extra)
            for motion in motions for name, est, extra in variants]


def _progress(iterable, total, enabled):
    if not enabled:
        return iterable
    try:
        from tqdm import tqdm
    except ImportError:
        return iterable
    return tqdm(iterable, total=total, file=sys.stderr, desc="method x motion")


def execute(jobs, *, n_jobs=1, backend="loky", scheduler=None, progress=True,
            checkpoint=None):
    """Run the jobs with joblib, locally or on a dask.distributed cluster.

    ``checkpoint``, a path, receives each finished job's rows as JSON lines
    the moment it finishes, so a long run that is stopped keeps them
    (:func:`finished_rows`, ``--resume``).
    """
    calls = (delayed(evaluate)(**job) for job in jobs)

    def collect(results):
        rows = []
        for job_rows in _progress(results, len(jobs), progress):
            if checkpoint is not None:
                with open(checkpoint, "a") as handle:
                    handle.writelines(json.dumps(row) + "\n" for row in job_rows)
            rows.extend(job_rows)
        return rows

    if backend == "dask":
        from dask.distributed import Client, LocalCluster

        cluster = None if scheduler else LocalCluster(n_workers=max(1, n_jobs),
                                                      threads_per_worker=1)
        with Client(scheduler or cluster):
            with parallel_config(backend="dask"):
                rows = collect(Parallel(n_jobs=-1, return_as="generator_unordered")(calls))
        if cluster is not None:
            cluster.close()
        return rows
    return collect(Parallel(n_jobs=n_jobs, return_as="generator_unordered")(calls))


def finished_rows(checkpoint):
    """The rows a stopped run's checkpoint kept, and the (method, motion) jobs they finish."""
    rows = [json.loads(line) for line in Path(checkpoint).read_text().splitlines() if line]
    return rows, {(r["method"], r["motion"]) for r in rows}


def _mean(rows, metric):
    values = np.array([r[metric] for r in rows if r["status"] == "ok" and metric in r
                       and r[metric] not in ("", None)], dtype=float)
    return values


def summarise(rows, metrics):
    """Markdown tables: mean +- std of each metric per (motion, method), with the
    rank of each method on the first metric within its motion (1 = best), then
    means over motions and the number of motions each method wins."""
    higher_is_better = metrics[0].endswith("stability_rate")
    methods = sorted({r["method"] for r in rows})
    motions = sorted({r["motion"] for r in rows})
    header = ("| motion | method | fits | " + " | ".join(metrics)
              + f" | rank on {metrics[0]} | certified |")
    lines = [header, "|" + "---|" * (len(metrics) + 5)]
    wins = dict.fromkeys(methods, 0)
    for motion in motions:
        by_method = {m: [r for r in rows if r["method"] == m and r["motion"] == motion]
                     for m in methods}
        first = {m: _mean(group, metrics[0]) for m, group in by_method.items()}
        scored = {m: v.mean() for m, v in first.items() if v.size}
        order = sorted(scored, key=scored.get, reverse=higher_is_better)
        if order:
            wins[order[0]] += 1
        for method in methods:
            group = by_method[method]
            if not group:
                continue
            ok = [r for r in group if r["status"] == "ok"]
            cells = []
            for metric in metrics:
                values = _mean(group, metric)
                cells.append(f"{values.mean():.3g} +- {values.std():.2g}" if values.size
                             else "-")
            certified = "/".join(sorted({str(r.get("certified", "-")) for r in ok})) or "-"
            failed = len(group) - len(ok)
            fits = f"{len(ok)}" + (f" ({failed} failed)" if failed else "")
            rank = order.index(method) + 1 if method in order else "-"
            lines.append(f"| {motion} | {method} | {fits} | " + " | ".join(cells)
                         + f" | {rank} | {certified} |")
    reference = REFERENCE_METHOD if REFERENCE_METHOD in methods else None
    ratio_metrics = [m for m in dict.fromkeys([metrics[0], "test_rdtw"]) if m in metrics
                     and not m.endswith(("stability_rate", "fit_time"))] if reference else []
    ratio_header = "".join(f" geo-mean ratio to {reference} on {m} |" for m in ratio_metrics)
    lines += ["", f"| method | fits | motions won on {metrics[0]} | "
              + " | ".join(f"mean {m}" for m in metrics) + " |" + ratio_header,
              "|---|---|---|" + "---|" * (len(metrics) + len(ratio_metrics))]
    for method in methods:
        group = [r for r in rows if r["method"] == method]
        ok = [r for r in group if r["status"] == "ok"]
        cells = [f"{_mean(group, m).mean():.3g}" if _mean(group, m).size else "-"
                 for m in metrics]
        cells += [_ratio_cell(rows, method, reference, m, motions) for m in ratio_metrics]
        lines.append(f"| {method} | {len(ok)}/{len(group)} | {wins[method]} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _ratio_cell(rows, method, reference, metric, motions):
    """Geometric mean over motions of (method's mean / reference's mean), with
    the largest ratio and its motion."""
    ratios = {}
    for motion in motions:
        ours = _mean([r for r in rows if r["method"] == method and r["motion"] == motion],
                     metric)
        theirs = _mean([r for r in rows if r["method"] == reference
                        and r["motion"] == motion], metric)
        if ours.size and theirs.size and theirs.mean() > 0:
            ratios[motion] = ours.mean() / theirs.mean()
    if not ratios:
        return "-"
    worst = max(ratios, key=ratios.get)
    geo = np.exp(np.mean(np.log(list(ratios.values()))))
    return f"{geo:.3g} (max {ratios[worst]:.3g}, {worst})"


METRICS = {
    "paper": ["test_mse", "test_rdtw", "test_rollout_mse", "test_final_error", "fit_time"],
    "ds-opt": ["test_rmse", "test_e_dot", "test_rdtw", "test_dtw", "test_sea",
               "test_final_error", "test_stability_rate", "fit_time"],
    "one-demo": ["test_mse", "test_rdtw", "test_rollout_mse", "test_final_error",
                 "fit_time"],
    "degree": ["test_mse", "test_rdtw", "fit_time"],
    "lyapunov": ["test_mse", "test_rdtw", "fit_time"],
    "ablation": ["test_mse", "test_rdtw", "test_stability_rate", "fit_time"],
    "noise": ["test_mse", "test_rdtw", "fit_time"],
    "size": ["fit_time", "test_mse", "test_rdtw"],
}


def read_rows(path):
    """Rows of a results CSV, numbers parsed back."""
    rows = []
    with open(path, newline="") as handle:
        for row in csv.DictReader(handle):
            for key, value in row.items():
                try:
                    row[key] = float(value) if key not in ("split",) else int(value)
                except ValueError:
                    pass
            rows.append(row)
    return rows


def write_csv(rows, path):
    """Rows (dicts with ``motion``, ``method``, ``split``) as a CSV, sorted."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = sorted({key for row in rows for key in row})
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        writer.writerows(sorted(rows, key=lambda r: (r["motion"], r["method"], r["split"])))


def write_results(rows, experiment, out, record=None, rebuilt=False):
    """Write ``<experiment>.csv`` and ``.md``, the table under the provenance
    header of ``record`` (this run's, :func:`benchmarks._provenance.provenance`);
    ``rebuilt``: the rows were read from the CSV, whose sidecar is kept."""
    write_csv(rows, out / f"{experiment}.csv")
    table = summarise(rows, METRICS[experiment])
    if record is None:
        record = provenance("python -m benchmarks.lasa")
    head = table_header(out / f"{experiment}.csv", record, rebuilt=rebuilt)
    (out / f"{experiment}.md").write_text(head + table)
    return table


def plot_results(rows, experiment, out, quick):
    """A bar chart of the first metric per method and motion; streamlines for the ablation."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    metric = METRICS[experiment][0]
    methods = sorted({r["method"] for r in rows})
    motions = sorted({r["motion"] for r in rows})
    fig, ax = plt.subplots(figsize=(max(6, 0.8 * len(motions) * len(methods) / 2), 4))
    width = 0.8 / max(1, len(methods))
    for i, method in enumerate(methods):
        means, stds = [], []
        for motion in motions:
            values = [r[metric] for r in rows if r["method"] == method
                      and r["motion"] == motion and r["status"] == "ok" and metric in r]
            means.append(np.mean(values) if values else np.nan)
            stds.append(np.std(values) if values else 0.0)
        ax.bar(np.arange(len(motions)) + i * width, means, width, yerr=stds, label=method)
    ax.set_xticks(np.arange(len(motions)) + 0.4 - width / 2, motions, rotation=45,
                  ha="right")
    ax.set_ylabel(metric)
    ax.set_yscale("log")
    ax.legend(fontsize="small")
    ax.set_title(f"{experiment}: {metric}")
    fig.tight_layout()
    paths = [out / f"{experiment}_{metric}.png"]
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)
    if experiment == "ablation":
        from plyds_sklearn.plotting import plot_field

        for motion in motions[:3]:
            data = load_lasa(motion)
            fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
            for ax, model, title in zip(
                axes,
                (PolynomialLSRegressor(alpha=5), PolynomialDSRegressor(alpha=5)),
                ("unconstrained least squares", "certified PLYDS"),
            ):
                model.fit(data.data, data.target)
                plot_field(model, [d.pos for d in data.demos], ax=ax, margin=1.0,
                           grid_size=40 if quick else 80, lyapunov_levels=0,
                           title=f"{motion}: {title}")
            fig.tight_layout()
            path = out / f"ablation_{motion}_streamlines.png"
            fig.savefig(path, dpi=110)
            plt.close(fig)
            paths.append(path)
    return paths


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.lasa", description=__doc__.splitlines()[0]
    )
    parser.add_argument("experiment", choices=EXPERIMENTS)
    parser.add_argument("--methods", nargs="+", default=DEFAULT_METHODS, choices=METHODS)
    parser.add_argument("--motions", nargs="+", default=None)
    parser.add_argument("--n-splits", type=int, default=None)
    parser.add_argument("--first-split", type=int, default=0,
                        help="skip the protocol's first splits (resume a run; rows keep "
                             "the protocol's split numbers)")
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--backend", choices=["loky", "dask"], default="loky")
    parser.add_argument("--scheduler", default=None,
                        help="address of a running dask scheduler (with --backend dask)")
    parser.add_argument("--select", choices=["fixed", "grid"], default="fixed",
                        help="fixed hyperparameters (BIC for mixtures) or a nested "
                             "GridSearchCV with GroupKFold over the training demos")
    parser.add_argument("--grid-methods", nargs="+", default=["SEDS", "LPV-DS"],
                        choices=["SEDS", "LPV-DS"],
                        help="methods tuned by a nested GridSearchCV over their number "
                             "of components with --select grid (PLYDS-CV is its own "
                             "search)")
    parser.add_argument("--quick", action="store_true",
                        help="few motions and splits, small models: a smoke test")
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--from-csv", action="store_true",
                        help="only rebuild the table and figures from <out>/EXPERIMENT.csv")
    parser.add_argument("--resume", action="store_true",
                        help="keep the jobs that <out>/EXPERIMENT.checkpoint.jsonl of a "
                             "stopped run finished, run the others")
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)

    start = perf_counter()
    if args.from_csv:
        rows = read_rows(args.out / f"{args.experiment}.csv")
    else:
        args.out.mkdir(parents=True, exist_ok=True)
        checkpoint = args.out / f"{args.experiment}.checkpoint.jsonl"
        jobs, rows = plan(args), []
        if args.resume and checkpoint.exists():
            rows, finished = finished_rows(checkpoint)
            jobs = [j for j in jobs if (j["method"], j["motion_name"]) not in finished]
        else:
            checkpoint.unlink(missing_ok=True)
        rows += execute(jobs, n_jobs=args.n_jobs, backend=args.backend,
                        scheduler=args.scheduler, progress=not args.no_progress,
                        checkpoint=checkpoint)
        checkpoint.unlink(missing_ok=True)  # the CSV below has every row
    elapsed = perf_counter() - start
    table = write_results(rows, args.experiment, args.out, record,
                          rebuilt=args.from_csv)
    figures = plot_results(rows, args.experiment, args.out, args.quick)
    print(table)
    print(f"{len(rows)} fits in {elapsed:.1f} s; wrote {args.out / (args.experiment + '.csv')}, "
          f"{args.out / (args.experiment + '.md')}"
          + "".join(f", {p}" for p in figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
