"""Multi-route benchmark: one motion demonstrated along several routes to its target.

Run from the repository root::

    python -m benchmarks.multi_route [--set evaluation|tuning] [--methods ...]
        [--motions ...] [--quick] [--n-jobs N] [--out benchmarks/results]

Protocol. Each motion has 7 demonstrations that end at one target (the origin,
every estimator's default attractor) but start in different regions and take
different routes there. Every method is fitted once per motion on
demonstrations 0, 2, 4 and 6 and tested on 1, 3 and 5, so that every route
is represented in both the training and the test demonstrations.

- ``evaluation``: LASA's four ``Multi_Models_1`` .. ``Multi_Models_4`` (two or
  three routes each). For evaluation only: nothing is tuned on them.
- ``tuning``: multi-route motions composed from single-route LASA motions that
  are not among the paper protocol's eight (GShape, PShape, Sine, Worm,
  Angle, CShape, NShape, DoubleBendedLine). Of a motion's 7 demonstrations,
  2, 3 and 6 are mirrored through a line through the target: positions and
  velocities ``x -> R x``, ``xdot -> R xdot`` with ``R`` the reflection
  ``[[cos 2a, sin 2a], [sin 2a, -cos 2a]]`` across the line at angle ``a``
  (times ``t`` and step ``dt`` unchanged). Demonstrations 0, 1, 4, 5 keep
  route A, 2, 3, 6 take route B (A, A, B, B, A, A, B): training has two of
  each, testing two of A and one of B. The lines (``COMPOSED``) were chosen
  so that the two routes do not cross outside 15% of the data's extent
  around the target; the angle between the routes' mean starts is given:

  ===================  ===========  =====================  ==================
  composed motion      source       line (``a``)            routes' starts
  ===================  ===========  =====================  ==================
  Khamesh-mirror0      Khamesh      0 deg: y -> -y          54 deg apart
  LShape-mirror90      LShape       90 deg: x -> -x         72 deg apart
  Sharpc-mirror45      Sharpc       45 deg: x <-> y         87 deg apart
  WShape-mirror135     WShape       135 deg: (x, y) ->      84 deg apart
                                    (-y, -x)
  Saeghe-mirror0       Saeghe       0 deg: y -> -y          113 deg apart
  Zshape-mirror45      Zshape       45 deg: x <-> y         177 deg apart
  ===================  ===========  =====================  ==================

  The composed motions span 74-99 mm (both routes), the Multi_Models about 50.

Methods: ``PLYDS`` is ``PolynomialDSRegressor()`` with its defaults;
``PLYDS-no-prior`` the same with the curvature, tube, lead-in priors and the
start trim off; ``PLYDS-CV`` is ``PolynomialDSRegressorCV()`` fitted with the
demonstration labels as groups (its grid has no tube and no lead-in too,
compared with the default priors by held-out rollouts); ``LPV-DS`` (the reference) and ``SEDS`` with
``random_state=0`` and their defaults (components by BIC); ``BC`` with the
settings of ``benchmarks.lasa.make_methods``.

Metrics per (motion, method), on the held-out demonstrations: the paper's
velocity MSE ``1/(2N) sum |fhat(x) - xdot|^2`` ((mm/s)^2); rollouts from each
test demonstration's first point at its own time step for twice its duration
(``plyds_sklearn.metrics.reproduction_errors``): relative DTW (mean over the
three, and the worst), the time-aligned rollout MSE (mm^2, mean) and the
worst final distance to the target in % of the data's extent (the largest
range of the 7 demonstrations' positions over the axes); whether the
certificate is verified (``certificate_.verified``; ``rechecked``: the
independent ``plyds_sklearn.verify_certificate``; BC has none); the fit time.
A fit or rollout that raises is recorded as ``failed`` with its error.

Writes ``<out>/multi_route_<set>.csv`` (one row per motion x method) and
``.md``: the rows, then per method the geometric mean over motions of its
ratio to LPV-DS of the rollouts' relative DTW and of the velocity MSE, the
motions on which it beats LPV-DS on each, and its worst motion (largest
ratio). ``--quick`` (a smoke test, files ``multi_route_<set>_quick.*``): the
set's first motion, PLYDS and LPV-DS, every 8th sample.
"""

import argparse
import csv
import sys
import warnings
from pathlib import Path
from time import perf_counter

import numpy as np
from joblib import Parallel, delayed
from sklearn.base import clone
from sklearn.utils import Bunch
from threadpoolctl import threadpool_limits

from benchmarks._provenance import provenance, table_header
from benchmarks.lasa import make_methods as lasa_methods
from plyds_sklearn import (
    LPVDSRegressor,
    PolynomialDSRegressor,
    PolynomialDSRegressorCV,
    SEDSRegressor,
    verify_certificate,
)
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import paper_mse, reproduction_errors

TRAIN = (0, 2, 4, 6)
TEST = (1, 3, 5)
EVALUATION_MOTIONS = [f"Multi_Models_{k}" for k in range(1, 5)]
# composed motion -> (single-route LASA source, angle of the mirror line in degrees)
COMPOSED = {
    "Khamesh-mirror0": ("Khamesh", 0),
    "LShape-mirror90": ("LShape", 90),
    "Sharpc-mirror45": ("Sharpc", 45),
    "WShape-mirror135": ("WShape", 135),
    "Saeghe-mirror0": ("Saeghe", 0),
    "Zshape-mirror45": ("Zshape", 45),
}
# route B: one in each training pair and one held out, so both routes are in both
MIRRORED = (2, 3, 6)
SETS = {"evaluation": EVALUATION_MOTIONS, "tuning": list(COMPOSED)}
PAPER_MOTIONS = {"GShape", "PShape", "Sine", "Worm", "Angle", "CShape", "NShape",
                 "DoubleBendedLine"}
METHODS = ["PLYDS", "PLYDS-no-prior", "PLYDS-CV", "LPV-DS", "SEDS", "BC"]
QUICK_METHODS = ["PLYDS", "LPV-DS"]
REFERENCE_METHOD = "LPV-DS"
QUICK_SUBSAMPLE = 8
METRICS = ["fit_time", "test_mse", "test_rdtw", "test_rdtw_max", "test_rollout_mse",
           "test_final_error_pct"]
FIELDS = (["set", "motion", "method", "status", "certified", "rechecked"] + METRICS
          + ["n_train", "n_test", "subsample", "error"])


def reflection(angle):
    """The 2-D reflection across the line through the origin at ``angle`` degrees.

    Parameters
    ----------
    angle : float
        Angle of the mirror line with the first axis, in degrees.

    Returns
    -------
    R : ndarray of shape (2, 2)
        Symmetric and orthogonal, ``R @ R = I``.
    """
    c, s = np.cos(np.radians(2 * angle)), np.sin(np.radians(2 * angle))
    # exact zeros and ones for the multiples of 45 degrees used here
    return np.round(np.array([[c, s], [s, -c]]), 12)


def _bunch(name, demos, attractor, dt):
    # the layout of load_lasa: stacked samples with demonstration labels
    return Bunch(name=name, demos=demos, attractor=attractor, dt=dt,
                 data=np.vstack([d.pos for d in demos]),
                 target=np.vstack([d.vel for d in demos]),
                 groups=np.repeat(np.arange(len(demos)), [len(d.pos) for d in demos]))


def compose_multi_route(name):
    """A two-route motion composed from a single-route LASA motion (``COMPOSED``).

    Demonstrations ``MIRRORED`` are reflected across the mirror line through
    the target: ``x -> a + R (x - a)``, ``xdot -> R xdot`` with ``a`` the
    target; the others are kept.

    Parameters
    ----------
    name : str
        A key of ``COMPOSED``.

    Returns
    -------
    motion : Bunch
        As :func:`plyds_sklearn.datasets.load_lasa`: ``demos`` (each with
        ``pos``, ``vel``, ``t``, ``dt``), ``data``, ``target``, ``groups``,
        ``attractor``, ``dt``, ``name``.
    """
    source, angle = COMPOSED[name]
    if source in PAPER_MOTIONS:  # the paper protocol tests on these
        raise ValueError(f"{source} is one of the paper protocol's motions")
    base = load_lasa(source)
    R, target = reflection(angle), np.asarray(base.attractor, dtype=float)
    demos = []
    for k, demo in enumerate(base.demos):
        if k in MIRRORED:
            demo = Bunch(pos=target + (demo.pos - target) @ R.T, vel=demo.vel @ R.T,
                         t=demo.t, dt=demo.dt)
        demos.append(demo)
    return _bunch(name, demos, target, base.dt)


def load_motion(name, subsample=1):
    """A motion of either set, optionally keeping every ``subsample``-th sample.

    Parameters
    ----------
    name : str
        A LASA motion name or a key of ``COMPOSED``.
    subsample : int, default=1
        Keep samples ``0, subsample, 2 subsample, ...`` of every demonstration;
        its time step is multiplied by ``subsample`` so that rollouts keep its
        clock.

    Returns
    -------
    motion : Bunch
        As :func:`plyds_sklearn.datasets.load_lasa`.
    """
    motion = compose_multi_route(name) if name in COMPOSED else load_lasa(name)
    if subsample == 1:
        return motion
    demos = [Bunch(pos=d.pos[::subsample], vel=d.vel[::subsample], t=d.t[::subsample],
                   dt=d.dt * subsample) for d in motion.demos]
    return _bunch(motion.name, demos, motion.attractor, motion.dt * subsample)


def make_methods(quick=False):
    """The estimators compared, by name (each fitted as a fresh clone).

    Parameters
    ----------
    quick : bool, default=False
        BC as in the LASA benchmark's quick mode (smaller, fewer epochs).

    Returns
    -------
    methods : dict of str to estimator
    """
    return {
        "PLYDS": PolynomialDSRegressor(),
        "PLYDS-no-prior": PolynomialDSRegressor(smoothing=0.0, tube_width=0.0,
                                                lead_in=0.0, trim_start=0.0),
        "PLYDS-CV": PolynomialDSRegressorCV(),
        "LPV-DS": LPVDSRegressor(random_state=0),
        "SEDS": SEDSRegressor(random_state=0),
        # the LASA benchmark's settings, so that the two benchmarks' BC agree
        "BC": lasa_methods(quick, "fixed")["BC"],
    }


def _certified(model):
    cert = getattr(model, "certificate_", None)
    if cert is None:
        return "none", "none"
    return str(bool(cert.verified)), str(bool(verify_certificate(model).verified))


def evaluate(set_name, method, estimator, motion_name, *, subsample=1, blas_threads=1):
    """Fit one method on a motion's training demonstrations, score it on the others.

    Parameters
    ----------
    set_name : str
        ``"evaluation"`` or ``"tuning"`` (recorded in the row).
    method : str
        The method's name (``PLYDS-CV`` is given the demonstration labels).
    estimator : estimator
        Cloned before fitting.
    motion_name : str
        A motion of the set (:func:`load_motion`).
    subsample : int, default=1
        See :func:`load_motion`.
    blas_threads : int, default=1
        BLAS threads during the job.

    Returns
    -------
    row : dict
        The ``FIELDS`` of the CSV; ``status`` is ``"failed"`` (metrics NaN,
        ``error`` set) when the fit or the scoring raised.
    """
    motion = load_motion(motion_name, subsample)
    train = [motion.demos[k] for k in TRAIN]
    test = [motion.demos[k] for k in TEST]
    X, y = np.vstack([d.pos for d in train]), np.vstack([d.vel for d in train])
    groups = np.repeat(TRAIN, [len(d.pos) for d in train])
    X_test, y_test = np.vstack([d.pos for d in test]), np.vstack([d.vel for d in test])
    extent = np.ptp(motion.data, axis=0).max()
    row = dict.fromkeys(FIELDS, "")
    row.update({"set": set_name, "motion": motion_name, "method": method,
                "n_train": len(X), "n_test": len(X_test), "subsample": subsample})
    row.update(dict.fromkeys(METRICS, np.nan))
    model = clone(estimator)
    # one BLAS thread, as in loky's workers with --n-jobs 2 on 2 cores: the small
    # dense algebra gains nothing from more, and on a shared machine spinning BLAS
    # threads made LPV-DS's BIC loop 7x slower
    blas = threadpool_limits(limits=blas_threads, user_api="blas")
    with blas, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # convergence warnings of the baselines
        try:
            start = perf_counter()
            if method.startswith("PLYDS-CV"):
                model.fit(X, y, groups=groups)
            else:
                model.fit(X, y)
            row["fit_time"] = perf_counter() - start
            row["certified"], row["rechecked"] = _certified(model)
            row["test_mse"] = paper_mse(y_test, model.predict(X_test))
            errors = reproduction_errors(model, [d.pos for d in test],
                                         dt=[d.dt for d in test])
        except Exception as exc:  # a benchmark records failures (CertificateError, ...)
            row.update(status="failed", error=f"{type(exc).__name__}: {exc}"[:300])
            return row
    row.update(status="ok", test_rdtw=float(np.mean(errors["relative_dtw"])),
               test_rdtw_max=float(np.max(errors["relative_dtw"])),
               test_rollout_mse=float(np.mean(errors["mse"])),
               test_final_error_pct=float(100 * np.max(errors["final_error"]) / extent))
    return row


def plan(args):
    """The jobs (keyword arguments of :func:`evaluate`), one per motion x method."""
    motions = args.motions or SETS[args.set][:1 if args.quick else None]
    methods = make_methods(args.quick)
    chosen = args.methods or (QUICK_METHODS if args.quick else METHODS)
    subsample = QUICK_SUBSAMPLE if args.quick else 1
    return [dict(set_name=args.set, method=name, estimator=methods[name], motion_name=m,
                 subsample=subsample, blas_threads=args.blas_threads)
            for m in motions for name in chosen]


def execute(jobs, n_jobs=1, progress=True):
    """Run the jobs with joblib; rows in the order of the jobs."""
    calls = (delayed(evaluate)(**job) for job in jobs)
    rows = []
    for row in Parallel(n_jobs=n_jobs, return_as="generator_unordered")(calls):
        rows.append(row)
        if progress:
            print(f"[{len(rows)}/{len(jobs)}] {row['motion']} {row['method']}: "
                  f"{row['status']} {row['error']}", file=sys.stderr, flush=True)
    order = {(j["motion_name"], j["method"]): k for k, j in enumerate(jobs)}
    return sorted(rows, key=lambda r: order[(r["motion"], r["method"])])


def _ratios(rows, method, reference, metric):
    """Per motion, the method's metric over the reference's (both fits ok)."""
    ok = {(r["motion"], r["method"]): r[metric] for r in rows if r["status"] == "ok"}
    return {motion: ok[motion, method] / ok[motion, reference]
            for motion in dict.fromkeys(r["motion"] for r in rows)
            if (motion, method) in ok and (motion, reference) in ok
            and np.isfinite(ok[motion, method]) and ok[motion, reference] > 0}


def _ratio_cells(ratios, n_motions):
    if not ratios:
        return ["-", "-", "-"]
    geo = float(np.exp(np.mean(np.log(list(ratios.values())))))
    worst = max(ratios, key=ratios.get)
    beats = sum(v < 1 for v in ratios.values())
    return [f"{geo:.3g}", f"{beats}/{n_motions}", f"{worst} ({ratios[worst]:.3g})"]


def summarise(rows, set_name):
    """The markdown tables: the rows, then the ratios to LPV-DS per method.

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`evaluate`.
    set_name : str

    Returns
    -------
    table : str
    """
    def num(value, fmt=".3g"):
        if value in ("", None) or not np.isfinite(value):
            return "-"
        return f"{value:{fmt}}"

    lines = [f"Multi-route benchmark, {set_name} set: train on demonstrations "
             "0, 2, 4, 6, test on 1, 3, 5 (`python -m benchmarks.multi_route`).", "",
             "| motion | method | velocity MSE | rollout rel. DTW (mean) "
             "| (worst demo) | rollout MSE | worst final dist. (% extent) "
             "| certified | rechecked | fit time (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        status = "" if r["status"] == "ok" else f" **{r['status']}**: {r['error']}"
        lines.append(
            f"| {r['motion']} | {r['method']}{status} | {num(r['test_mse'])} "
            f"| {num(r['test_rdtw'])} | {num(r['test_rdtw_max'])} "
            f"| {num(r['test_rollout_mse'])} | {num(r['test_final_error_pct'], '.2g')} "
            f"| {r['certified'] or '-'} | {r['rechecked'] or '-'} "
            f"| {num(r['fit_time'], '.1f')} |")
    present = set(r["method"] for r in rows)
    methods = [m for m in METHODS if m in present] + sorted(present - set(METHODS))
    n_motions = len({r["motion"] for r in rows})
    reference = REFERENCE_METHOD if REFERENCE_METHOD in methods else None
    lines += ["", f"Ratios to {reference or REFERENCE_METHOD} per motion (below 1: "
              "better): geometric mean over motions, motions where the method beats "
              "it, and the worst motion (largest ratio).", "",
              "| method | fits ok | certified | rel. DTW: geo-mean ratio | beats "
              "| worst | velocity MSE: geo-mean ratio | beats | worst "
              "| mean fit time (s) |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for method in methods:
        group = [r for r in rows if r["method"] == method]
        ok = [r for r in group if r["status"] == "ok"]
        certified = [r["certified"] for r in ok]
        cert = "none" if certified and set(certified) == {"none"} else \
            f"{certified.count('True')}/{len(group)}"
        cells = []
        for metric in ("test_rdtw", "test_mse"):
            if reference is None or method == reference:
                cells += ["1 (reference)" if reference else "-", "-", "-"]
            else:
                ratios = _ratios(rows, method, reference, metric)
                cells += _ratio_cells(ratios, n_motions)
        fit = np.mean([r["fit_time"] for r in ok]) if ok else np.nan
        lines.append(f"| {method} | {len(ok)}/{len(group)} | {cert} | "
                     + " | ".join(cells) + f" | {num(fit, '.1f')} |")
    return "\n".join(lines) + "\n"


def write_csv(rows, path):
    """The rows as a CSV, columns ``FIELDS``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(rows)


def _from_text(value):
    # a CSV cell back to the number or text it was written from
    try:
        return float(value)
    except ValueError:
        return value


def main(argv=None):
    """Run a set of the multi-route benchmark and write its CSV and markdown table.

    Parameters
    ----------
    argv : list of str, default=None
        Command-line arguments (``sys.argv[1:]`` when None).

    Returns
    -------
    status : int
        0.
    """
    parser = argparse.ArgumentParser(prog="python -m benchmarks.multi_route",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=list(SETS), default="evaluation")
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=None,
                        help=f"default: all ({', '.join(QUICK_METHODS)} with --quick)")
    parser.add_argument("--motions", nargs="+", default=None,
                        help="a subset of the set's motions")
    parser.add_argument("--quick", action="store_true",
                        help="first motion, PLYDS and LPV-DS, every "
                             f"{QUICK_SUBSAMPLE}th sample: a smoke test")
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--blas-threads", type=int, default=1,
                        help="BLAS threads per job (default 1)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--from-csv", action="store_true",
                        help="only rebuild the table from <out>/multi_route_<set>.csv")
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)
    if args.from_csv:
        stem = f"multi_route_{args.set}"
        rows = [{key: _from_text(value) for key, value in row.items()}
                for row in csv.DictReader(open(args.out / f"{stem}.csv", newline=""))]
        table = summarise(rows, args.set)
        head = table_header(args.out / f"{stem}.csv", record, rebuilt=True)
        (args.out / f"{stem}.md").write_text(head + table)
        print(table)
        return 0
    unknown = set(args.motions or ()) - set(SETS[args.set])
    if unknown:
        parser.error(f"not in the {args.set} set: {sorted(unknown)}; "
                     f"it has {SETS[args.set]}")

    start = perf_counter()
    rows = execute(plan(args), n_jobs=args.n_jobs, progress=not args.no_progress)
    elapsed = perf_counter() - start
    stem = f"multi_route_{args.set}" + ("_quick" if args.quick else "")
    write_csv(rows, args.out / f"{stem}.csv")
    table = summarise(rows, args.set)
    head = table_header(args.out / f"{stem}.csv", record)
    (args.out / f"{stem}.md").write_text(head + table)
    print(table)
    print(f"{len(rows)} fits in {elapsed:.1f} s; wrote {args.out / (stem + '.csv')}, "
          f"{args.out / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
