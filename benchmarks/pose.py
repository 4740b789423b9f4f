"""Full-pose policies: position and orientation learned from demonstrations on the arm.

Run from the repository root::

    python -m benchmarks.pose [--quick] [--methods ...] [--tasks ...] [--no-arm]
        [--n-jobs N] [--out benchmarks/results]

Protocol. Per task of :func:`plyds_sklearn.datasets.pose_task_names` (pouring,
regrasp), ``N_DEMOS`` demonstrations recorded on the simulated Panda
(:func:`~plyds_sklearn.datasets.make_pose_demos`, ``random_state=0``): every
other one is held out (train 0, 2, 4, ...; test 1, 3, 5, ...). States are
``[p, q]`` (mm in the arm's base frame, unit quaternions), velocities ``[v, W]``
(mm/s, world-frame rad/s). No attractor is passed: every method finds the
target pose from the demonstrations' ends.

Methods (:func:`make_methods`), each a :class:`~plyds_sklearn.orientation.PoseDSRegressor`:

- ``PLYDS``: its defaults (``PolynomialDSRegressor()`` for the position,
  ``QuaternionDSRegressor()`` for the orientation: the Cayley chart; the
  orientation's pace a positive factor of the position, ``coupling="pace"``);
- ``PLYDS-uncoupled``: the same with ``coupling="none"`` (independent parts);
- ``PLYDS-log``: the defaults with the orientation in the log chart;
- ``LPV-DS``: LPV-DS for the position and in the log chart for the
  orientation, the parts independent (``coupling="none"``): the tangent-space
  construction of Quaternion-DS, the reference of the ratios;
- ``LPV-DS-pace``: the same with the package's pace coupling;
- ``SEDS``: as ``LPV-DS``, with SEDS.

Metrics per (task, method), on the held-out demonstrations:

- ``velocity_mse``: the paper's ``1/(2N) sum |vhat - v|^2``, (mm/s)^2;
- ``angular_mse``: the same for ``W``, (rad/s)^2;
- rollouts (``reproduction_errors``, each demonstration's own step, twice its
  duration): ``rdtw`` (position relative DTW), ``angle`` (time-aligned
  geodesic angle, degrees), ``angle_dtw`` (mean matched angle, degrees),
  ``final_mm`` and ``final_deg`` (the worst held-out rollout's distance and
  angle to the target at the end);
- ``random_converged``: of 200 uniformly random orientations (scipy's
  ``Rotation.random``, seed 0), the fraction within 1 degree of the target
  after 10 times the typical duration (step 0.02 s);
- on the arm (``run_policy``, closed loop on position and orientation, from
  every held-out start, twice the duration): ``arm_final_mm``, ``arm_final_deg``
  (worst), ``arm_angle`` (time-aligned angle to the demonstration, degrees);
- ``certified`` (both parts), ``fit_time`` (s).

The summary gives, per method, the geometric mean over tasks of each metric's
ratio to LPV-DS's. ``--quick``: one task, 4 demonstrations, PLYDS and LPV-DS.
"""

import argparse
import csv
import sys
import warnings
from pathlib import Path
from time import perf_counter

import numpy as np
from joblib import Parallel, delayed
from scipy.spatial.transform import Rotation
from sklearn.base import clone

from plyds_sklearn import LPVDSRegressor, PolynomialDSRegressor, SEDSRegressor
from plyds_sklearn.datasets import make_pose_demos, pose_task_names
from plyds_sklearn.metrics import paper_mse, reproduction_errors
from plyds_sklearn.orientation import PoseDSRegressor, QuaternionDSRegressor, geodesic_angle

from ._provenance import provenance, strip_header, table_header

N_DEMOS = 12
METHODS = ["PLYDS", "PLYDS-uncoupled", "PLYDS-log", "LPV-DS", "LPV-DS-pace", "SEDS"]
QUICK_METHODS = ["PLYDS", "LPV-DS"]
REFERENCE = "LPV-DS"
METRICS = ["velocity_mse", "angular_mse", "rdtw", "angle", "angle_dtw", "final_mm",
           "final_deg", "random_converged", "arm_final_mm", "arm_final_deg", "arm_angle",
           "fit_time"]
# lower is better for every metric but this one
HIGHER_IS_BETTER = {"random_converged"}


def make_methods():
    """The methods, unfitted."""
    def tangent(estimator):
        return QuaternionDSRegressor(estimator, chart="log")

    return {
        "PLYDS": PoseDSRegressor(),
        "PLYDS-uncoupled": PoseDSRegressor(coupling="none"),
        "PLYDS-log": PoseDSRegressor(orientation=QuaternionDSRegressor(chart="log")),
        "LPV-DS": PoseDSRegressor(LPVDSRegressor(random_state=0),
                                  tangent(LPVDSRegressor(random_state=0)), coupling="none"),
        "LPV-DS-pace": PoseDSRegressor(LPVDSRegressor(random_state=0),
                                       tangent(LPVDSRegressor(random_state=0))),
        "SEDS": PoseDSRegressor(SEDSRegressor(random_state=0),
                                tangent(SEDSRegressor(random_state=0)), coupling="none"),
    }


def split(demos):
    """Every other demonstration held out: (train, test) index lists."""
    indices = list(range(len(demos)))
    return indices[0::2], indices[1::2]


def stack(demos, indices):
    X = np.vstack([demos[i].pos7 for i in indices])
    y = np.vstack([demos[i].vel6 for i in indices])
    groups = np.concatenate([np.full(len(demos[i].pos7), i) for i in indices])
    return X, y, groups


def load(task, n_demos):
    """The task's demonstrations, each with ``pos7`` = [p, q] and ``vel6`` = [v, W]."""
    bunch = make_pose_demos(task, n_demos=n_demos, random_state=0)
    for demo in bunch.demos:
        demo.pos7 = np.hstack([demo.pos, demo.quat])
        demo.vel6 = np.hstack([demo.vel, demo.angvel])
    return bunch


def random_convergence(model, duration, n_starts=200, dt=0.02):
    """Fraction of uniformly random orientations within 1 degree of the target
    after 10 durations."""
    starts = Rotation.random(n_starts, random_state=0).as_quat()
    paths = model.orientation_estimator_.rollout(starts, dt=dt,
                                                 n_steps=int(np.ceil(10 * duration / dt)))
    final = geodesic_angle(paths[:, -1], model.attractor_[3:])
    return float(np.mean(np.degrees(final) < 1.0))


def arm_rollouts(model, bunch, test, horizon=2.0):
    """Worst final distance (mm) and angle (deg) on the arm, mean time-aligned angle."""
    from plyds_sklearn.sim import PandaArm, run_policy

    finals, angles, aligned = [], [], []
    with PandaArm() as arm:
        for i in test:
            demo = bunch.demos[i]
            duration = demo.t[-1] - demo.t[0]
            n_steps = int(np.ceil(horizon * duration / arm.dt))
            result = run_policy(model, demo.pos7[0], arm=arm, task_map=bunch.workspace_map,
                                n_steps=n_steps)
            finals.append(np.linalg.norm(result.policy_position[-1] - model.attractor_[:3]))
            angles.append(np.degrees(geodesic_angle(result.orientation[-1],
                                                    model.attractor_[3:])))
            # the arm's orientation at the demonstration's sample times
            k = np.clip(np.searchsorted(result.time, demo.t - demo.t[0]), 0,
                        len(result.time) - 1)
            aligned.append(np.degrees(np.mean(geodesic_angle(result.orientation[k],
                                                             demo.quat))))
    return float(np.max(finals)), float(np.max(angles)), float(np.mean(aligned))


def evaluate(task, method, estimator, bunch, *, arm=True):
    """Fit one method on one task's training demonstrations and score it: one CSV row."""
    train, test = split(bunch.demos)
    X, y, groups = stack(bunch.demos, train)
    row = {"task": task, "method": method, "n_train": len(train), "n_test": len(test)}
    model = clone(estimator)
    start = perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the mixtures' convergence warnings
            model.fit(X, y, groups=groups)
    except Exception as error:  # a failed fit is a result, not a crash
        row.update(status=f"failed to fit: {type(error).__name__}: {error}"[:300],
                   certified="False", fit_time=perf_counter() - start)
        return row
    row["fit_time"] = perf_counter() - start
    certificates = (model.position_certificate_, model.orientation_certificate_)
    row["certified"] = str(all(c is not None and c.verified for c in certificates))
    Xt, yt, _ = stack(bunch.demos, test)
    predicted = model.predict(Xt)
    row["velocity_mse"] = float(paper_mse(yt[:, :3], predicted[:, :3]))
    row["angular_mse"] = float(paper_mse(yt[:, 3:], predicted[:, 3:]))
    demos = [bunch.demos[i] for i in test]
    errors = reproduction_errors(model, [d.pos7 for d in demos],
                                 dt=[d.t[1] - d.t[0] for d in demos])
    row["rdtw"] = float(np.mean(errors["relative_dtw"]))
    row["angle"] = float(np.degrees(np.mean(errors["angle"])))
    row["angle_dtw"] = float(np.degrees(np.mean(errors["angle_dtw"])))
    row["final_mm"] = float(np.max(errors["final_error"]))
    row["final_deg"] = float(np.degrees(np.max(errors["final_angle"])))
    duration = float(np.median([d.t[-1] - d.t[0] for d in bunch.demos]))
    row["random_converged"] = random_convergence(model, duration)
    if arm:
        row["arm_final_mm"], row["arm_final_deg"], row["arm_angle"] = arm_rollouts(
            model, bunch, test)
    row["status"] = "ok"
    print(f"{task} {method}: {row['fit_time']:.1f} s fit, {perf_counter() - start:.1f} s "
          "in all", file=sys.stderr, flush=True)
    return row


def _value(row, metric):
    try:
        return float(row.get(metric, "nan"))
    except (TypeError, ValueError):
        return float("nan")


def _geo_ratio(rows, method, metric):
    """Geometric mean over tasks of ``metric`` / the reference's, and tasks where better."""
    ratios, better = [], 0
    for task in dict.fromkeys(r["task"] for r in rows):
        mine = [r for r in rows if r["task"] == task and r["method"] == method]
        theirs = [r for r in rows if r["task"] == task and r["method"] == REFERENCE]
        if not mine or not theirs:
            continue
        a, b = _value(mine[0], metric), _value(theirs[0], metric)
        if not (np.isfinite(a) and np.isfinite(b) and a > 0 and b > 0):
            continue
        ratios.append(a / b)
        better += (a > b) if metric in HIGHER_IS_BETTER else (a < b)
    if not ratios:
        return "-"
    return f"{np.exp(np.mean(np.log(ratios))):.3g} ({better}/{len(ratios)})"


def summarise(rows):
    """Markdown: one line per (task, method), then the ratios to the reference."""
    def cell(row, metric):
        value = _value(row, metric)
        return f"{value:.3g}" if np.isfinite(value) else "-"

    methods = [m for m in METHODS if any(r["method"] == m for r in rows)]
    lines = ["| task | method | " + " | ".join(METRICS) + " | certified | status |",
             "|" + "---|" * (len(METRICS) + 4)]
    for task in dict.fromkeys(r["task"] for r in rows):
        for method in methods:
            for row in rows:
                if row["task"] == task and row["method"] == method:
                    cells = [cell(row, m) for m in METRICS]
                    cells += [row.get("certified", "-"), row["status"][:60]]
                    lines.append(f"| {task} | {method} | " + " | ".join(cells) + " |")
    compared = ["velocity_mse", "angular_mse", "rdtw", "angle", "angle_dtw", "arm_angle"]
    lines += ["", f"Geometric mean over tasks of the ratio to {REFERENCE} (tasks where "
              "the method is better):", "",
              "| method | certified | " + " | ".join(compared) + " |",
              "|" + "---|" * (len(compared) + 2)]
    for method in methods:
        group = [r for r in rows if r["method"] == method]
        certified = sum(r.get("certified") == "True" for r in group)
        lines.append(f"| {method} | {certified}/{len(group)} | "
                     + " | ".join(_geo_ratio(rows, method, m) for m in compared) + " |")
    return "\n".join(lines) + "\n"


def write_csv(rows, path):
    fields = list(dict.fromkeys(key for row in rows for key in row))
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)


def main(argv=None):
    """Run the protocol (``python -m benchmarks.pose --help``)."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.pose",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=None, choices=METHODS)
    parser.add_argument("--tasks", nargs="+", default=None, choices=pose_task_names())
    parser.add_argument("--quick", action="store_true",
                        help="one task, 4 demonstrations, two methods: a smoke test")
    parser.add_argument("--no-arm", action="store_true", help="skip the arm's rollouts")
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--from-csv", action="store_true",
                        help="only rebuild the tables from <out>/pose.csv")
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)
    csv_path, md_path = args.out / "pose.csv", args.out / "pose.md"
    if args.from_csv:
        rows = list(csv.DictReader(open(csv_path, newline="")))
        table = summarise(rows)
        text = strip_header(md_path.read_text())
        header = text[:text.index("| task |")] if "| task |" in text else ""
        md_path.write_text(table_header(csv_path, record, rebuilt=True) + header + table)
        print(table)
        return 0
    start = perf_counter()
    tasks = args.tasks or (pose_task_names()[:1] if args.quick else pose_task_names())
    names = args.methods or (QUICK_METHODS if args.quick else METHODS)
    methods = {name: make_methods()[name] for name in names}
    bunches = {task: load(task, 4 if args.quick else N_DEMOS) for task in tasks}
    jobs = [delayed(evaluate)(task, method, estimator, bunches[task], arm=not args.no_arm)
            for task in tasks for method, estimator in methods.items()]
    rows = Parallel(n_jobs=args.n_jobs)(jobs)
    elapsed = perf_counter() - start
    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, csv_path)
    table = summarise(rows)
    md_path.write_text(
        table_header(csv_path, record) + "# Full-pose policies\n\n"
        f"{len(rows)} fits, {elapsed:.0f} s. Held out: every other demonstration of "
        f"{N_DEMOS if not args.quick else 4} per task; see the module docstring for the "
        "protocol.\n\n" + table)
    print(table)
    print(f"{len(rows)} fits in {elapsed:.1f} s; wrote {csv_path}, {md_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
