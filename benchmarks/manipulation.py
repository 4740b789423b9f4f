"""The paper's Table 1 on the simulated arm: three 3-D manipulation tasks, all methods.

For each task (prolonged sine, root parabola, pick and place), 50
demonstrations are recorded on the simulated Franka Panda
(:func:`plyds_sklearn.datasets.make_manipulation_demos`). Each method is
scored by ``cross_validate`` over random splits of whole demonstrations
(``GroupShuffleSplit``, 70 % train), mean +- std over splits. The paper's
Table 1 metric is the policy rollout reproduction MSE in PyBullet: each
fitted policy drives the arm closed loop from every held-out
demonstration's start, and the end-effector path is compared with the
demonstration point by point in time (:func:`plyds_sklearn.metrics.rollout_mse`),
with its relative DTW, final distance to the target and whether it came
within 1 cm. The same is reported for the plain rollout of the field (no
arm), beside the held-out velocity MSE ``1/(2N) sum |error|^2`` and the fit
time. Rollouts last twice the demonstration's duration; the worst final
distance of a split is given in % of the data's extent. On the first split a
few starts are also run with a push. PLYDS runs with its defaults,
PLYDS-CV chooses its degree and smoothing by its own ``GroupKFold`` over
the training demonstrations, SEDS and LPV-DS their components by BIC.

Run from the repository root::

    python -m benchmarks.manipulation --n-jobs 2 --out benchmarks/results
"""

import argparse
import inspect
import warnings
from pathlib import Path
from time import perf_counter

import numpy as np
from joblib import Parallel, delayed
from sklearn.model_selection import GroupShuffleSplit, cross_validate

from plyds_sklearn.datasets import make_manipulation_demos, manipulation_task_names
from plyds_sklearn.sim import PandaArm
from plyds_sklearn.metrics import (
    make_rollout_scorer,
    paper_mse_scorer,
    relative_dtw_distance,
    rollout_mse,
)

from ._provenance import provenance, table_header
from .lasa import (DEFAULT_METHODS, METHODS, _certified, _takes_groups, make_methods,
                   read_rows, summarise, write_csv)

PUSH = (0.0, 0.08, 0.0)  # 8 cm sideways, after 2 s
ARM_DT = inspect.signature(PandaArm).parameters["dt"].default  # the arm's step (s)


def make_estimators(quick):
    """The methods of :func:`benchmarks.lasa.make_methods`: PLYDS with its
    defaults, PLYDS-CV with its own search over the training demonstrations,
    SEDS and LPV-DS by BIC, BC."""
    return make_methods(quick, "fixed")


def _time_aligned(times, path, demo):
    # the arm's path at the demonstration's sample times (from its start)
    t = demo.t - demo.t[0]
    t = t[t <= times[-1]]
    return np.column_stack([np.interp(t, times, path[:, k]) for k in range(path.shape[1])])


def arm_figures(model, data, test_demos, *, horizon):
    """Table 1 on the arm: the fitted policy executed closed loop from each
    held-out demonstration's start for ``horizon`` times its duration."""
    from plyds_sklearn.sim import run_policy

    model = getattr(model, "best_estimator_", model)
    demos = [data.demos[d] for d in test_demos]
    with PandaArm() as arm:
        plain = [run_policy(model, demo.pos[0], arm=arm, task_map=data.workspace_map,
                            n_steps=round(horizon * (demo.t[-1] - demo.t[0]) / arm.dt))
                 for demo in demos]
    final_mm = 1e3 * np.array([r.final_error for r in plain])
    return {
        "arm_rollout_mse": float(np.mean([
            rollout_mse(_time_aligned(r.time, r.policy_position, demo), demo.pos)
            for r, demo in zip(plain, demos)])),
        "arm_final_error_mm": float(final_mm.mean()),
        "arm_worst_final_pct": float(100 * final_mm.max() / _extent_mm(data)),
        "arm_reached": float(np.mean([r.reached for r in plain])),
        "arm_rdtw": float(np.mean([relative_dtw_distance(r.policy_position, demo.pos)
                                   for r, demo in zip(plain, demos)])),
    }


def pushed_figures(model, data, test_demos, *, n_steps):
    """The policy on the arm from held-out starts, pushed 8 cm sideways after 2 s,
    for ``n_steps`` control steps."""
    from plyds_sklearn.sim import Push, run_policy

    model = getattr(model, "best_estimator_", model)
    with PandaArm() as arm:
        pushed = [run_policy(model, data.demos[d].pos[0], arm=arm,
                             task_map=data.workspace_map, n_steps=n_steps,
                             pushes=[Push(time=2.0, displacement=PUSH)])
                  for d in test_demos]
    return {"pushed_recovered": float(np.mean([r.recovered for r in pushed])),
            "pushed_max_final_error_mm": float(1e3 * max(r.final_error for r in pushed))}


def _extent_mm(data):
    # the data's range: its largest extent along an axis (the demonstrations are in mm)
    return float(np.ptp(data.data, axis=0).max())


def evaluate(task, method, estimator, data, *, n_splits, n_pushed, push_n_steps,
             horizon, seed):
    """Rows of one (task, method), one per split: plain rollouts and the arm
    from every held-out start; pushes on split 0."""
    splitter = GroupShuffleSplit(n_splits=n_splits, test_size=0.3, random_state=seed)
    cv = list(splitter.split(data.data, groups=data.groups))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = cross_validate(
            estimator, data.data, data.target, groups=data.groups, cv=cv,
            scoring={"mse": paper_mse_scorer,
                     "rollout_mse": make_rollout_scorer("mse", horizon=horizon),
                     "rollout_dtw": make_rollout_scorer("relative_dtw", horizon=horizon),
                     "rollout_final": make_rollout_scorer("final_error", horizon=horizon),
                     "rollout_worst_final": make_rollout_scorer(
                         "final_error", horizon=horizon, aggregate="max")},
            return_train_score=False, return_estimator=True, error_score=np.nan,
            params={"groups": data.groups} if _takes_groups(estimator) else None,
        )
    rows = []
    for i, (train_idx, test_idx) in enumerate(cv):
        row = {"motion": task, "method": method, "split": i, "status": "ok",
               "fit_time": float(result["fit_time"][i]),
               "test_mse": -float(result["test_mse"][i]),
               "test_rollout_mse": -float(result["test_rollout_mse"][i]),
               "test_rollout_dtw": -float(result["test_rollout_dtw"][i]),
               "test_rollout_final": -float(result["test_rollout_final"][i]),
               "test_worst_final_pct": -100 * float(result["test_rollout_worst_final"][i])
               / _extent_mm(data),
               "certified": _certified(result["estimator"][i])}
        if np.isnan(row["test_mse"]):
            row["status"] = "failed"
        if row["status"] == "ok":
            test_demos = np.unique(data.groups[test_idx])
            model = result["estimator"][i]
            row.update(arm_figures(model, data, test_demos, horizon=horizon))
            if i == 0:
                row.update(pushed_figures(model, data, test_demos[:n_pushed],
                                          n_steps=push_n_steps))
        rows.append(row)
    return rows


PLAIN_METRICS = ["test_rollout_mse", "test_mse", "test_rollout_dtw", "test_rollout_final",
                 "test_worst_final_pct", "fit_time"]
ARM_METRICS = ["arm_rollout_mse", "arm_rdtw", "arm_final_error_mm", "arm_worst_final_pct",
               "arm_reached"]
PUSHED_METRICS = ["pushed_recovered", "pushed_max_final_error_mm"]


def pushed_table(rows):
    lines = ["| task | method | " + " | ".join(PUSHED_METRICS) + " |",
             "|---|---|" + "---|" * len(PUSHED_METRICS)]
    for row in sorted(rows, key=lambda r: (r["motion"], r["method"])):
        if "pushed_recovered" in row:
            cells = [f"{row[m]:.3g}" for m in PUSHED_METRICS]
            lines.append(f"| {row['motion']} | {row['method']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_paths(datasets, out, *, quick):
    """Figure: PLYDS on the arm for each task, from held-out starts, with a push."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from plyds_sklearn import PolynomialDSRegressor
    from plyds_sklearn.plotting import plot_arm_paths
    from plyds_sklearn.sim import Push, run_policy

    fig = plt.figure(figsize=(15, 5))
    with PandaArm() as arm:
        for k, (task, data) in enumerate(datasets.items()):
            n_train = int(0.7 * len(data.demos))
            train = data.groups < n_train
            model = PolynomialDSRegressor()
            model.fit(data.data[train], data.target[train])
            starts = [demo.pos[0] for demo in data.demos[n_train:n_train + 3]]
            rollouts = [run_policy(model, s, arm=arm, task_map=data.workspace_map,
                                   n_steps=round(20.0 / arm.dt),
                                   pushes=[Push(2.0, PUSH)] if j == 0 else [])
                        for j, s in enumerate(starts)]
            ax = fig.add_subplot(1, len(datasets), k + 1, projection="3d")
            plot_arm_paths(rollouts, [d.pos for d in data.demos[:10]], ax=ax, title=task)
    fig.tight_layout()
    path = out / "manipulation_arm.png"
    fig.savefig(path, dpi=110)
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.manipulation", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--tasks", nargs="+", default=manipulation_task_names(),
                        choices=manipulation_task_names())
    parser.add_argument("--methods", nargs="+", default=DEFAULT_METHODS, choices=METHODS)
    parser.add_argument("--n-demos", type=int, default=50)
    parser.add_argument("--n-samples", type=int, default=250,
                        help="samples per demonstration (default 250; the paper's "
                             "recordings have 1000)")
    parser.add_argument("--n-splits", type=int, default=5)
    parser.add_argument("--horizon", type=float, default=2.0,
                        help="rollouts (plain and on the arm) last this many times the "
                             "held-out demonstration's duration")
    parser.add_argument("--n-pushed", type=int, default=5,
                        help="held-out starts of split 0 run on the arm with a push")
    parser.add_argument("--push-n-steps", type=int, default=round(20.0 / ARM_DT),
                        help="control steps of the pushed rollouts (default: 20 s of "
                             "the arm's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true",
                        help="6 demonstrations, 1 split, small models: a smoke test")
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--no-plot", action="store_true")
    parser.add_argument("--from-csv", action="store_true",
                        help="only rebuild the tables from <out>/manipulation.csv (no figure)")
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)
    if args.quick:
        args.n_demos, args.n_samples, args.n_splits, args.n_pushed = 6, 100, 1, 1
        args.push_n_steps = round(10.0 / ARM_DT)

    start = perf_counter()
    if args.from_csv:
        # pushes are on split 0 only: the other rows have them empty
        rows = [{key: value for key, value in row.items() if value != ""}
                for row in read_rows(args.out / "manipulation.csv")]
        args.no_plot = True
    else:
        estimators = make_estimators(args.quick)
        datasets = {task: make_manipulation_demos(task, n_demos=args.n_demos,
                                                  n_samples=args.n_samples,
                                                  random_state=args.seed)
                    for task in args.tasks}
        jobs = [delayed(evaluate)(task, method, estimators[method], datasets[task],
                                  n_splits=args.n_splits, n_pushed=args.n_pushed,
                                  push_n_steps=args.push_n_steps, horizon=args.horizon,
                                  seed=args.seed)
                for task in args.tasks for method in args.methods]
        rows = [row for rows in Parallel(n_jobs=args.n_jobs)(jobs) for row in rows]
    elapsed = perf_counter() - start
    plain = summarise(rows, PLAIN_METRICS)
    arm = summarise(rows, ARM_METRICS)
    write_csv(rows, args.out / "manipulation.csv")
    horizon = f"{args.horizon:g} times the demonstration's duration"
    text = (table_header(args.out / "manipulation.csv", record, rebuilt=args.from_csv)
            + f"# Manipulation tasks on the simulated arm (Table 1 protocol)\n\n"
            f"{args.n_demos} demonstrations x {args.n_samples} samples per task, "
            f"{args.n_splits} splits (70 % train); every held-out demonstration's start "
            f"is rolled out, each for {horizon}, in the plain rollout and on the arm.\n\n"
            f"## Table 1 on the arm (the paper's: policy rollout reproduction MSE in PyBullet)"
            f"\n\nThe policy drives the simulated arm closed loop (commanded speed capped at "
            f"twice the fastest demonstrated); arm_rollout_mse: its end-effector path "
            f"compared with the demonstration point by point in time, 1/(2N) sum |error|^2 "
            f"in mm^2; arm_rdtw: relative DTW (mean matched distance / path length); "
            f"arm_final_error_mm: distance to the target at the end; arm_worst_final_pct: "
            f"the largest of a split's, in % of the data's extent; arm_reached: fraction "
            f"within 1 cm.\n\n{arm}\n"
            f"## The plain rollout (the fitted field integrated, no arm)\n\n"
            f"test_rollout_mse: the same time-aligned metric; test_mse: velocity MSE in "
            f"(mm/s)^2; test_rollout_dtw: relative DTW; test_rollout_final: final distance "
            f"to the target (mm); test_worst_final_pct: the largest of a split's, in % of "
            f"the data's extent; fit time in s.\n\n{plain}\n"
            f"## Pushed on the arm (split 0, {args.n_pushed} held-out starts, "
            f"{args.push_n_steps} control steps, {args.push_n_steps * ARM_DT:g} s; "
            f"{PUSH} m after 2 s)\n\n{pushed_table(rows)}")
    (args.out / "manipulation.md").write_text(text)
    print(text)
    figures = [] if args.no_plot else [plot_paths(datasets, args.out, quick=args.quick)]
    print(f"{len(rows)} fits in {elapsed:.1f} s; wrote {args.out / 'manipulation.csv'}, "
          f"{args.out / 'manipulation.md'}" + "".join(f", {p}" for p in figures))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
