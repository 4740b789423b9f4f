"""Obstacle avoidance: how often filtered rollouts stay safe and reach the target.

For each motion a ball (a disc in 2-D) of radius 8% of the data's extent is
placed on the demonstrations (at 40% of the mean demonstration's path), and
each method, fitted on all demonstrations, is wrapped in a
:class:`plyds_sklearn.safety.SafetyFilter`. Rollouts (:meth:`SafetyFilter.rollout`,
the data's time step, three times a demonstration's duration) start from
random points near the demonstrations' starts (a demonstration's start plus
Gaussian noise of 5% of the extent), the starts whose path runs into the
obstacle. Printed per motion and method: the fraction of rollouts with
``h >= 0`` at every step ("safe"), the fraction ending within 1% of the
extent from the target ("reached"), the same without the escape term and
for the unfiltered policy, the smallest clearance, and the extra time per
control step (one state, the filter's :meth:`~SafetyFilter.velocity_function`
against the policy alone, medians measured in the same run)::

    python -m benchmarks.safety [--quick] [--n-starts 50] [--motions ...]
        [--out benchmarks/results]

2-D: the eight LASA motions of the paper protocol; 3-D: the three
manipulation tasks (10 demonstrations each, needs pybullet).
"""

import argparse
import importlib.util
import sys
import warnings
from time import perf_counter

import numpy as np

from plyds_sklearn import BCRegressor, LPVDSRegressor, PolynomialDSRegressor, SEDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.safety import SafetyFilter, Sphere

from ._provenance import provenance, table_header
from .bench_speed import median_time
from .lasa import PAPER_MOTIONS, read_rows, write_csv

MANIPULATION_TASKS = ["prolonged_sine", "root_parabola", "pick_and_place"]


def methods(quick):
    return {
        "PLYDS": PolynomialDSRegressor(),
        "LPV-DS": LPVDSRegressor(random_state=0),
        "SEDS": SEDSRegressor(max_iter=100 if quick else 500, random_state=0),
        "BC": BCRegressor(hidden_layer_sizes=(64, 64) if quick else (256, 256),
                          max_iter=20 if quick else 200, random_state=0),
    }


def obstacle_on_demonstrations(demos, fraction=0.4, radius=0.08):
    """A ball on the mean demonstration, ``fraction`` along it."""
    shortest = min(len(d) for d in demos)
    mean = np.mean([d[:shortest] for d in demos], axis=0)
    extent = np.ptp(np.vstack(demos), axis=0).max()
    return Sphere(mean[int(fraction * (len(mean) - 1))], radius * extent)


def starts_near_demonstrations(demos, obstacle, n_starts, rng, spread=0.05):
    """Random starts: a demonstration's start plus noise, outside the obstacle."""
    extent = np.ptp(np.vstack(demos), axis=0).max()
    starts = []
    while len(starts) < n_starts:
        start = demos[rng.integers(len(demos))][0] + rng.normal(0, spread * extent,
                                                                 demos[0].shape[1])
        if not obstacle.contains(start[None], 0.0)[0]:
            starts.append(start)
    return np.array(starts)


def _clearances(obstacle, paths):
    """``h`` along each path, shape (n_starts, n_steps + 1)."""
    return obstacle.barrier(paths.reshape(-1, paths.shape[2])).reshape(paths.shape[:2])


def _reached(paths, target, extent):
    """The fraction of paths that end within 1% of ``extent`` from ``target``."""
    return float(np.mean(np.linalg.norm(paths[:, -1] - target, axis=1) < 0.01 * extent))


def evaluate(motion, demos, dt, estimator, method, *, n_starts, quick, seed=0):
    """One row: safety, reach and cost figures for one motion and method."""
    X = np.vstack([d[:-1] for d in demos])
    Xdot = np.vstack([np.diff(d, axis=0) / dt for d in demos])
    start = perf_counter()
    policy = estimator.fit(X, Xdot)
    fit_time = perf_counter() - start
    obstacle = obstacle_on_demonstrations(demos)
    starts = starts_near_demonstrations(demos, obstacle, n_starts, np.random.default_rng(seed))
    extent = np.ptp(X, axis=0).max()
    n_steps = 3 * max(len(d) for d in demos)
    row = {"motion": motion, "method": method, "split": 0, "n_starts": len(starts),
           "fit_time": fit_time, "obstacle_radius": obstacle.radius}
    for label, escape in (("", 1.0), ("_no_escape", 0.0)):
        safe = SafetyFilter(policy, [obstacle], escape=escape)
        paths = safe.rollout(starts, dt=dt, n_steps=n_steps)
        h = _clearances(obstacle, paths)
        row[f"safe{label}"] = float(np.mean(h.min(axis=1) >= 0))
        row[f"reached{label}"] = _reached(paths, policy.attractor_, extent)
        if not label:  # the default filter, with the escape
            row["min_clearance"] = float(h.min())
    plain = policy.rollout(starts, dt=dt, n_steps=n_steps)
    row["reached_unfiltered"] = _reached(plain, policy.attractor_, extent)
    row["safe_unfiltered"] = float(np.mean(_clearances(obstacle, plain).min(axis=1) >= 0))
    # one control step where the barrier binds (a path's closest approach) and far away
    safe = SafetyFilter(policy, [obstacle])
    step = safe.velocity_function()
    near = paths[0][np.argmin(h[0])]
    n_calls = 200 if quick else 2000
    base = median_time(lambda: policy._velocity(near[None]), n_calls)
    row["step_policy_us"] = 1e6 * base
    row["step_extra_near_us"] = 1e6 * (median_time(lambda: step(near), n_calls) - base)
    row["step_extra_far_us"] = 1e6 * (median_time(lambda: step(starts[0]), n_calls) - base)
    return row


def datasets(quick, names=None):
    """``(name, demonstrations, dt)`` of the LASA motions, then of the 3-D tasks."""
    if names is None:
        names = (PAPER_MOTIONS[:2] + MANIPULATION_TASKS[:1] if quick
                 else PAPER_MOTIONS + MANIPULATION_TASKS)
    for name in names:
        if name not in MANIPULATION_TASKS:
            data = load_lasa(name)
            yield name, [d.pos for d in data.demos], data.dt
        elif importlib.util.find_spec("pybullet") is None:
            print(f"skipping {name}: the 3-D tasks are recorded on the simulated arm "
                  "and need pybullet (pip install '.[sim]')", file=sys.stderr)
        else:
            from plyds_sklearn.datasets import make_manipulation_demos

            data = make_manipulation_demos(name, n_demos=4 if quick else 10,
                                           n_samples=250, random_state=0)
            yield name, [d.pos for d in data.demos], data.dt


COLUMNS = ["safe", "reached", "reached_no_escape", "reached_unfiltered", "safe_unfiltered",
           "min_clearance", "step_policy_us", "step_extra_near_us", "step_extra_far_us",
           "fit_time"]


def summarise(rows):
    lines = ["| motion | method | starts | " + " | ".join(COLUMNS) + " |",
             "|---|---|---|" + "---|" * len(COLUMNS)]
    for r in rows:
        lines.append(f"| {r['motion']} | {r['method']} | {r['n_starts']} | "
                     + " | ".join(f"{r[c]:.3g}" for c in COLUMNS) + " |")
    for method in dict.fromkeys(r["method"] for r in rows):
        group = [r for r in rows if r["method"] == method]
        total = sum(r["n_starts"] for r in group)
        lines.append(
            f"| **all** | {method} | {total} | "
            + " | ".join(
                f"{sum(r[c] * r['n_starts'] for r in group) / total:.3g}"
                if c.startswith(("safe", "reached")) else
                f"{min(r[c] for r in group):.3g}" if c == "min_clearance" else
                f"{np.median([r[c] for r in group]):.3g}" for c in COLUMNS) + " |")
    lines.append("")
    lines.append("**all**: fractions over every start, the smallest clearance, medians of "
                 "the times.")
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.safety",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two motions, one 3-D task")
    parser.add_argument("--n-starts", type=int, default=50)
    parser.add_argument("--methods", nargs="+", default=list(methods(False)),
                        choices=list(methods(False)))
    parser.add_argument("--motions", nargs="+", default=None,
                        choices=PAPER_MOTIONS + MANIPULATION_TASKS,
                        help="default: the paper's eight LASA motions and the 3-D tasks")
    parser.add_argument("--out", default=None)
    parser.add_argument("--from-csv", action="store_true",
                        help="only rebuild the table from <out>/safety.csv (after "
                             "benchmarks.merge_rows)")
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)
    if args.from_csv:
        from pathlib import Path

        if args.out is None:
            parser.error("--from-csv needs --out")
        out = Path(args.out)
        rows = sorted(read_rows(out / "safety.csv"),
                      key=lambda r: (str(r["motion"]), str(r["method"])))
        for r in rows:
            r["n_starts"] = int(r["n_starts"])
        planar = [r for r in rows if r["motion"] in PAPER_MOTIONS]
        spatial = [r for r in rows if r["motion"] not in PAPER_MOTIONS]
        table = "\n".join(f"## {title}\n\n{summarise(part)}" for title, part in (
            ("2-D: the paper's eight LASA motions", planar),
            ("3-D: the manipulation tasks (10 demonstrations each)", spatial)) if part)
        print(table)
        (out / "safety.md").write_text(
            table_header(out / "safety.csv", record, rebuilt=True) + table)
        return 0
    n_starts = 10 if args.quick else args.n_starts
    rows = []
    start = perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for motion, demos, dt in datasets(args.quick, args.motions):
            for method, estimator in methods(args.quick).items():
                if method in args.methods:
                    rows.append(evaluate(motion, demos, dt, estimator, method,
                                         n_starts=n_starts, quick=args.quick))
    table = summarise(rows)
    print(table)
    print(f"{len(rows)} rows in {perf_counter() - start:.1f} s")
    if args.out:
        from pathlib import Path

        out = Path(args.out)
        write_csv(rows, out / "safety.csv")
        (out / "safety.md").write_text(table_header(out / "safety.csv", record) + table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
