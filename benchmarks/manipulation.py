"""The paper's Table 1 on the simulated arm: three 3-D manipulation tasks, all methods.

For each task (prolonged sine, root parabola, pick and place), 50
demonstrations are recorded on the simulated Franka Panda
(:func:`plyds_sklearn.datasets.make_manipulation_demos`). Each method is
scored by ``cross_validate`` over random splits of whole demonstrations
(``GroupShuffleSplit``, 70 % train), mean +- std over splits: the paper's
Table 1 metric, the rollout reproduction MSE (the policy rolled out from
each held-out demonstration's start and compared with it point by point in
time, :func:`plyds_sklearn.metrics.rollout_mse`), the held-out velocity MSE
``1/(2N) sum |error|^2``, the rollouts' relative DTW and final error, and the
fit time. PLYDS runs with its defaults, PLYDS-CV chooses its degree and
smoothing by its own ``GroupKFold`` over the training demonstrations, SEDS
and LPV-DS their components by BIC. The policies fitted on the first split
are then executed on the arm, closed loop, from held-out demonstration
starts: the rollout MSE of the end-effector path against the demonstration
(time-aligned), final distance to the target, whether it came within 1 cm,
the DTW distance, and the same after a push.

Run from the repository root::

    python -m benchmarks.manipulation --n-jobs 2 --out benchmarks/results
"""

import argparse
import warnings
from pathlib import Path
from time import perf_counter

import numpy as np
from joblib import Parallel, delayed
from sklearn.model_selection import GroupShuffleSplit, cross_validate

from plyds_sklearn.datasets import make_manipulation_demos, manipulation_task_names
from plyds_sklearn.metrics import (
    dtw_distance,
    make_rollout_scorer,
    paper_mse_scorer,
    rollout_mse,
)

from .lasa import (DEFAULT_METHODS, METHODS, _certified, _takes_groups, make_methods,
                   read_rows, summarise, write_csv)

PUSH = (0.0, 0.08, 0.0)  # 8 cm sideways, after 2 s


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


def arm_figures(model, data, test_demos, *, duration):
    """Arm figures of a fitted policy from held-out starts, plain and pushed (one arm)."""
    from plyds_sklearn.sim import PandaArm, Push, run_policy

    model = getattr(model, "best_estimator_", model)
    plain, pushed = [], []
    with PandaArm() as arm:
        for demo in test_demos:
            start = data.demos[demo].pos[0]
            plain.append(run_policy(model, start, arm=arm, task_map=data.workspace_map,
                                    duration=duration))
            pushed.append(run_policy(model, start, arm=arm, task_map=data.workspace_map,
                                     duration=duration,
                                     pushes=[Push(time=2.0, displacement=PUSH)]))
    final_mm = 1e3 * np.array([r.final_error for r in plain])
    demos = [data.demos[d] for d in test_demos]
    return {
        "arm_rollout_mse": float(np.mean([
            rollout_mse(_time_aligned(r.time, r.policy_position, demo), demo.pos)
            for r, demo in zip(plain, demos)])),
        "arm_final_error_mm": float(final_mm.mean()),
        "arm_max_final_error_mm": float(final_mm.max()),
        "arm_reached": float(np.mean([r.reached for r in plain])),
        "arm_dtw": float(np.mean([dtw_distance(r.policy_position, data.demos[d].pos)
                                  for r, d in zip(plain, test_demos)])),
        "pushed_reached": float(np.mean([r.recovered for r in pushed])),
        "pushed_max_final_error_mm": float(1e3 * max(r.final_error for r in pushed)),
    }


def evaluate(task, method, estimator, data, *, n_splits, n_rollouts, duration, seed):
    """Rows of one (task, method): one per split, arm figures on split 0."""
    splitter = GroupShuffleSplit(n_splits=n_splits, test_size=0.3, random_state=seed)
    cv = list(splitter.split(data.data, groups=data.groups))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = cross_validate(
            estimator, data.data, data.target, groups=data.groups, cv=cv,
            scoring={"mse": paper_mse_scorer,
                     "rollout_mse": make_rollout_scorer("mse"),
                     "rollout_dtw": make_rollout_scorer("relative_dtw"),
                     "rollout_final": make_rollout_scorer("final_error")},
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
               "certified": _certified(result["estimator"][i])}
        if np.isnan(row["test_mse"]):
            row["status"] = "failed"
        if i == 0 and row["status"] == "ok":
            test_demos = np.unique(data.groups[test_idx])[:n_rollouts]
            row.update(arm_figures(result["estimator"][i], data, test_demos,
                                   duration=duration))
        rows.append(row)
    return rows


ARM_METRICS = ["arm_rollout_mse", "arm_final_error_mm", "arm_max_final_error_mm", "arm_reached", "arm_dtw",
               "pushed_reached", "pushed_max_final_error_mm"]


def arm_table(rows):
    lines = ["| task | method | " + " | ".join(ARM_METRICS) + " |",
             "|---|---|" + "---|" * len(ARM_METRICS)]
    for row in sorted(rows, key=lambda r: (r["motion"], r["method"])):
        if "arm_reached" in row:
            cells = [f"{row[m]:.3g}" for m in ARM_METRICS]
            lines.append(f"| {row['motion']} | {row['method']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_paths(datasets, out, *, quick):
    """Figure: PLYDS on the arm for each task, from held-out starts, with a push."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from plyds_sklearn import PolynomialDSRegressor
    from plyds_sklearn.plotting import plot_arm_paths
    from plyds_sklearn.sim import PandaArm, Push, run_policy

    fig = plt.figure(figsize=(15, 5))
    with PandaArm() as arm:
        for k, (task, data) in enumerate(datasets.items()):
            n_train = int(0.7 * len(data.demos))
            train = data.groups < n_train
            model = PolynomialDSRegressor()
            model.fit(data.data[train], data.target[train])
            starts = [demo.pos[0] for demo in data.demos[n_train:n_train + 3]]
            rollouts = [run_policy(model, s, arm=arm, task_map=data.workspace_map,
                                   duration=20.0, pushes=[Push(2.0, PUSH)] if j == 0 else [])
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
    parser.add_argument("--n-rollouts", type=int, default=5,
                        help="held-out starts run on the arm per method (split 0)")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true",
                        help="6 demonstrations, 1 split, small models: a smoke test")
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--no-plot", action="store_true")
    parser.add_argument("--from-csv", action="store_true",
                        help="only rebuild the tables from <out>/manipulation.csv (no figure)")
    args = parser.parse_args(argv)
    if args.quick:
        args.n_demos, args.n_samples, args.n_splits, args.n_rollouts = 6, 100, 1, 1
        args.duration = 10.0

    start = perf_counter()
    if args.from_csv:
        # arm figures are on split 0 only: the other rows have them empty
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
                                  n_splits=args.n_splits, n_rollouts=args.n_rollouts,
                                  duration=args.duration, seed=args.seed)
                for task in args.tasks for method in args.methods]
        rows = [row for rows in Parallel(n_jobs=args.n_jobs)(jobs) for row in rows]
    elapsed = perf_counter() - start
    table = summarise(rows, ["test_rollout_mse", "test_mse", "test_rollout_dtw",
                             "test_rollout_final", "fit_time"])
    arm = arm_table(rows)
    write_csv(rows, args.out / "manipulation.csv")
    text = (f"# Manipulation tasks on the simulated arm (Table 1 protocol)\n\n"
            f"{args.n_demos} demonstrations x {args.n_samples} samples per task, "
            f"{args.n_splits} splits (70 % train). test_rollout_mse: the paper's Table 1 "
            f"metric, rollouts from the held-out demonstrations' starts compared with "
            f"them point by point in time, 1/(2N) sum |error|^2 in mm^2; test_mse: "
            f"velocity MSE in (mm/s)^2; test_rollout_dtw: relative DTW (mean matched "
            f"distance / path length) of rollouts for twice the demonstration's "
            f"duration; test_rollout_final: their final distance to the target (mm); "
            f"fit time in s.\n\n{table}\n## On the arm (split 0, {args.n_rollouts} held-out "
            f"starts, {args.duration:g} s; pushed: {PUSH} m after 2 s)\n\n{arm}")
    (args.out / "manipulation.md").write_text(text)
    print(text)
    figures = [] if args.no_plot else [plot_paths(datasets, args.out, quick=args.quick)]
    print(f"{len(rows)} fits in {elapsed:.1f} s; wrote {args.out / 'manipulation.csv'}, "
          f"{args.out / 'manipulation.md'}" + "".join(f", {p}" for p in figures))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
