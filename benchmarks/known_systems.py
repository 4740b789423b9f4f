"""Known systems: how well each method recovers a known globally stable field.

Run from the repository root::

    python -m benchmarks.known_systems [--quick] [--methods ...] [--systems ...]
        [--n-jobs N] [--out benchmarks/results]

Protocol. Each system is a known velocity field ``xdot = f(x)``, globally
asymptotically stable (GAS) at the origin, in 2-D, 3-D, 4-D and 7-D (its
docstring in :func:`make_systems` gives the Lyapunov function that proves
it). Fields are written in unit coordinates ``z = x / L`` and scaled to
``L = 50`` ("mm"): ``f(x) = L g(x / L)``. Per system, with fixed seeds:

- 5 training and 3 held-out trajectories, from starts drawn uniformly on the
  box ``[-L, L]^d`` (starts with ``max_i |z_i| < 0.5`` are redrawn, so that
  every trajectory crosses a good part of the box), integrated by
  :func:`scipy.integrate.solve_ivp` (RK45, ``rtol=1e-10``, ``atol=1e-12`` in
  unit coordinates) for a common duration ``T``, the time the slowest of the
  eight needs to end within 0.1% of ``L`` from the origin (times 1.05), and
  sampled at one fixed ``dt = T / (n - 1)`` (``n = 400`` samples each);
- ``X`` the positions, ``y`` the exact velocities ``f(X)``, ``groups`` the
  trajectory labels.

Methods (:func:`make_methods`): ``PLYDS`` (``PolynomialDSRegressor()``, its
defaults), ``PLYDS-no-prior`` (the same without the curvature, tube and
lead-in priors and the start trim), ``PLYDS-smoothing`` (that with the
curvature prior), ``PLYDS-CV`` (``PolynomialDSRegressorCV()`` with the
trajectory labels as ``groups``: its grid has no tube and no lead-in too,
compared with the default priors by held-out rollouts), ``LPV-DS`` and ``SEDS``
(``random_state=0``). No attractor is passed: each estimator's default is
used, and its distance to the true equilibrium is recorded.

Metrics per (system, method):

- ``field_error``: relative RMS error of the field on the data's box,
  ``sqrt(mean |fhat(x) - f(x)|^2 / mean |f(x)|^2)`` over 20 000 points
  uniform in the bounding box of the training positions;
- ``test_mse``: the paper's velocity MSE ``1/(2N) sum |e|^2`` on the held-out
  trajectories, (mm/s)^2;
- ``test_rdtw``, ``test_final_error``: rollouts from each held-out
  trajectory's start (:func:`plyds_sklearn.metrics.reproduction_errors`, at
  ``dt`` for twice ``T``): mean relative DTW, mean final distance to the
  model's attractor (mm), and ``test_final_origin`` the largest final
  distance to the true equilibrium (mm);
- ``certified`` (``certificate_.verified``), ``fit_time`` (s),
  ``attractor_error`` (mm, ``|attractor_|``).

Writes ``<out>/known_systems.csv`` (one row per system and method) and
``<out>/known_systems.md`` (the table and a summary: per method the
geometric-mean ratio of ``field_error`` to PLYDS-no-prior's and of
``test_rdtw`` to LPV-DS's over systems, and how many fits were certified).
``--quick`` is a smoke run: one 2-D system, PLYDS and PLYDS-no-prior, small data.
"""

import argparse
import csv
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from time import perf_counter

import numpy as np
from joblib import Parallel, delayed
from scipy.integrate import solve_ivp
from sklearn.base import clone

from plyds_sklearn import (
    LPVDSRegressor,
    PolynomialDSRegressor,
    PolynomialDSRegressorCV,
    SEDSRegressor,
)
from plyds_sklearn._core._demonstrations import recover_demonstrations
from plyds_sklearn.metrics import paper_mse, reproduction_errors

from ._provenance import provenance, strip_header, table_header

SCALE = 50.0  # L, the box half-width in "mm"
METHODS = ["PLYDS", "PLYDS-no-prior", "PLYDS-smoothing", "PLYDS-CV",
           "LPV-DS", "SEDS"]
# PLYDS-no-prior plus one of the default's priors: which one moves the field error
# (not run unless asked with --methods)
ONE_PRIOR_METHODS = ["PLYDS-tube", "PLYDS-lead-in", "PLYDS-trim"]
# the fits without the tube, the lead-in and the trim, with or without the
# curvature prior: the best of them on each system is the field reference
PRIOR_FREE = ("PLYDS-no-prior", "PLYDS-smoothing")
BEST_PRIOR_FREE = "best prior-free"
QUICK_METHODS = ["PLYDS", "PLYDS-no-prior"]
# the summary's two references: field error against the plain certified fit,
# rollouts against the baseline the LASA tables compare with
FIELD_REFERENCE = BEST_PRIOR_FREE
ROLLOUT_REFERENCE = "LPV-DS"
METRICS = ["field_error", "test_mse", "test_rdtw", "test_final_error",
           "test_final_origin", "attractor_error", "fit_time"]


@dataclass(frozen=True)
class System:
    """A known GAS field in unit coordinates, ``zdot = g(z)``, equilibrium at 0.

    Attributes
    ----------
    name : str
    n_dims : int
    field : callable
        ``g(Z)`` for ``Z`` of shape (n_points, n_dims), vectorised.
    lyapunov : str
        The Lyapunov function that proves global asymptotic stability.
    lyapunov_gradient : callable
        Its gradient, ``grad V(Z)``, vectorised (``<grad V, g> < 0`` away from 0).
    """

    name: str
    n_dims: int
    field: object
    lyapunov: str
    lyapunov_gradient: object

    def velocity(self, X):
        """``f(X) = L g(X / L)`` in mm/s, ``X`` of shape (n_points, n_dims) in mm."""
        return SCALE * self.field(np.asarray(X, dtype=float) / SCALE)


def _rotation(n_dims, omega, seed):
    """A skew-symmetric matrix of spectral norm ``omega`` (a rotation rate):
    the standard one in 2-D, a random one (fixed seed) in more dimensions."""
    if n_dims == 2:
        skew = np.array([[0.0, -1.0], [1.0, 0.0]])
    else:
        M = np.random.default_rng(seed).normal(size=(n_dims, n_dims))
        skew = M - M.T
    return omega * skew / np.abs(np.linalg.eigvals(skew)).max()


def _identity(Z):
    # grad of |z|^2 / 2
    return Z


def _half_tanh(Z):
    # grad of sum_i log cosh(2 z_i) / 4
    return np.tanh(2.0 * Z) / 2.0


def make_systems(quick=False):
    """The known systems, by name (``poly-2d``, ``tanh-2d``, ``twist-2d``, ...).

    With ``D = diag(linspace(0.6, 1.2, d))`` (positive definite) and ``S`` skew
    symmetric (``z^T S z = 0``; rotation rate, its spectral norm, 1.5; a random
    one in 3-D and more), so that ``A = S - D`` is Hurwitz and its trajectories
    spiral:

    - ``poly`` (polynomial, cubic): ``g(z) = (S - D) z - |z|^2 z``. With
      ``V = |z|^2 / 2``, ``Vdot = -z^T D z - |z|^4 < 0`` for ``z != 0``, and V
      is radially unbounded: GAS.
    - ``tanh`` (saturated spiral, not polynomial): ``g(z) = (S - D) tanh(2 z) / 2``
      (``tanh`` per coordinate). With ``V = sum_i log cosh(2 z_i) / 4``
      (radially unbounded, ``grad V = tanh(2 z) / 2``),
      ``Vdot = -tanh(2 z)^T D tanh(2 z) / 4 < 0`` for ``z != 0``: GAS.
    - ``twist`` (not polynomial; 2-D only, to keep the run short):
      ``g(z) = -D z + 2 cos(pi |z|) J z`` (``J`` the unit rotation), a rotation
      that reverses its sense at ``|z| = 1/2`` and ``3/2``. With
      ``V = |z|^2 / 2``, ``Vdot = -z^T D z`` (the rotation is orthogonal to z): GAS.

    Parameters
    ----------
    quick : bool, default=False
        Only ``poly-2d``.

    Returns
    -------
    systems : dict of str to System
    """
    systems = {}
    dims = (2,) if quick else (2, 3, 4, 7)
    for d in dims:
        D = np.diag(np.linspace(0.6, 1.2, d))
        S = _rotation(d, 1.5, seed=d)
        A = S - D

        def poly(Z, A=A):
            return Z @ A.T - np.sum(Z**2, axis=1, keepdims=True) * Z

        def saturated(Z, A=A):
            return np.tanh(2.0 * Z) @ A.T / 2.0

        systems[f"poly-{d}d"] = System(f"poly-{d}d", d, poly,
                                       "V = |z|^2/2, Vdot = -z'Dz - |z|^4", _identity)
        if quick:
            break
        systems[f"tanh-{d}d"] = System(f"tanh-{d}d", d, saturated,
                                       "V = sum log cosh(2 z_i)/4, Vdot = -t'Dt/4",
                                       _half_tanh)
        if d == 2:
            S2 = _rotation(d, 2.0, seed=d)

            def twist(Z, D=D, S=S2):
                radius = np.linalg.norm(Z, axis=1, keepdims=True)
                return -Z @ D.T + np.cos(np.pi * radius) * (Z @ S.T)

            systems[f"twist-{d}d"] = System(f"twist-{d}d", d, twist,
                                            "V = |z|^2/2, Vdot = -z'Dz", _identity)
    return systems


def _random_starts(n, n_dims, rng, min_extent=0.5):
    # uniform on the unit box; starts close to the origin (a short, uninformative
    # trajectory) are redrawn
    starts = []
    while len(starts) < n:
        z = rng.uniform(-1.0, 1.0, n_dims)
        if np.abs(z).max() >= min_extent:
            starts.append(z)
    return np.array(starts)


def _settling_time(system, z0, target_radius=1e-3, t_max=200.0):
    """The time the trajectory from ``z0`` takes to reach ``|z| = target_radius``."""
    def reached(t, z):
        return np.linalg.norm(z) - target_radius
    reached.terminal = True
    sol = solve_ivp(lambda t, z: system.field(z[None])[0], (0.0, t_max), z0,
                    method="RK45", rtol=1e-8, atol=1e-10, events=reached)
    if not sol.t_events[0].size:
        raise RuntimeError(f"{system.name}: no convergence from {z0} within {t_max}")
    return float(sol.t_events[0][0])


def simulate(system, *, n_train=5, n_test=3, n_samples=800, seed=0):
    """Training and held-out trajectories of ``system``, at one fixed time step.

    Parameters
    ----------
    system : System
    n_train, n_test : int
        Numbers of training and held-out trajectories.
    n_samples : int
        Samples per trajectory.
    seed : int
        Seed of the starts.

    Returns
    -------
    data : dict
        ``X``, ``y``, ``groups`` (training positions in mm, exact velocities
        in mm/s, trajectory labels), ``test`` (a list of (positions,
        velocities) per held-out trajectory), ``dt`` and ``duration`` (s).
    """
    rng = np.random.default_rng(seed)
    starts = _random_starts(n_train + n_test, system.n_dims, rng)
    # one duration for all: the slowest trajectory ends within 0.1% of L
    duration = 1.05 * max(_settling_time(system, z0) for z0 in starts)
    times = np.linspace(0.0, duration, n_samples)
    trajectories = []
    for z0 in starts:
        sol = solve_ivp(lambda t, z: system.field(z[None])[0], (0.0, duration), z0,
                        method="RK45", t_eval=times, rtol=1e-10, atol=1e-12)
        pos = SCALE * sol.y.T
        # the exact field at the samples (not finite differences)
        trajectories.append((pos, system.velocity(pos)))
    train, test = trajectories[:n_train], trajectories[n_train:]
    return {
        "X": np.vstack([p for p, _ in train]),
        "y": np.vstack([v for _, v in train]),
        "groups": np.repeat(np.arange(n_train), n_samples),
        "test": test,
        "dt": float(times[1] - times[0]),
        "duration": float(duration),
    }


def make_methods():
    """The estimators to compare, by name (each estimator's own attractor).

    ``PLYDS-smoothing``, ``-tube``, ``-lead-in`` and ``-trim`` are
    ``PLYDS-no-prior`` with one of the default's priors (or the start trim)
    back at its default value.
    """
    no_prior = dict(smoothing=0.0, tube_width=0.0, lead_in=0.0, trim_start=0.0)
    defaults = PolynomialDSRegressor().get_params()

    def one_prior(*names):
        return PolynomialDSRegressor(**{**no_prior, **{n: defaults[n] for n in names}})

    return {
        "PLYDS": PolynomialDSRegressor(),
        # the certified fit alone: no curvature, tube, lead-in prior nor start trim
        "PLYDS-no-prior": PolynomialDSRegressor(**no_prior),
        "PLYDS-CV": PolynomialDSRegressorCV(),
        "LPV-DS": LPVDSRegressor(random_state=0),
        "SEDS": SEDSRegressor(random_state=0),
        "PLYDS-smoothing": one_prior("smoothing"),
        "PLYDS-tube": one_prior("tube_width"),
        "PLYDS-lead-in": one_prior("lead_in"),
        "PLYDS-trim": one_prior("trim_start"),
    }


def field_error(model, system, X_train, n_points=20_000, seed=0):
    """Relative RMS field error over points uniform in the box of ``X_train``.

    ``sqrt(mean |fhat(x) - f(x)|^2 / mean |f(x)|^2)``.
    """
    rng = np.random.default_rng(seed)
    points = rng.uniform(X_train.min(axis=0), X_train.max(axis=0),
                         size=(n_points, X_train.shape[1]))
    true = system.velocity(points)
    error = model.predict(points) - true
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1))
                         / np.mean(np.sum(true**2, axis=1))))


def _params(model):
    # the hyperparameters a fit chose (degrees, the search's smoothing, components)
    keys = ("alpha_", "beta_", "smoothing_", "tube_width_", "n_components_", "flow_data_")
    return " ".join(f"{k.rstrip('_')}={getattr(model, k):.3g}"
                    if isinstance(getattr(model, k), float)
                    else f"{k.rstrip('_')}={getattr(model, k)}"
                    for k in keys if hasattr(model, k))


def evaluate(system, method, estimator, data, *, n_field_points=20_000):
    """Fit one method on one system's training trajectories and score it.

    Parameters
    ----------
    system : System
    method : str
    estimator : estimator
        Unfitted; cloned here.
    data : dict
        :func:`simulate`'s output.
    n_field_points : int
        Points of the field error.

    Returns
    -------
    row : dict
        One CSV row: the metrics of the module docstring, ``status`` (``"ok"``
        or the exception) and ``params`` (what the fit chose). A fit that
        raises leaves its metrics empty.
    """
    row = {"system": system.name, "n_dims": system.n_dims, "method": method,
           "n_train": len(data["X"]), "dt": data["dt"], "duration": data["duration"],
           # how many demonstrations the estimators find in (X, y) (the priors act
           # per demonstration; there are len(set(groups)))
           "n_demos_found": len(recover_demonstrations(data["X"], data["y"])[0])}
    model = clone(estimator)
    # only the search is given the trajectory labels (the protocol: the others are
    # fitted on (X, y) as a user would, and find the demonstrations themselves)
    fit_params = ({"groups": data["groups"]}
                  if isinstance(model, PolynomialDSRegressorCV) else {})
    start = perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # convergence warnings of the mixtures
            model.fit(data["X"], data["y"], **fit_params)
    except Exception as error:  # a failed fit is a result, not a crash
        row.update(status=f"failed to fit: {type(error).__name__}: {error}"[:300],
                   certified="False", fit_time=perf_counter() - start)
    else:
        row["fit_time"] = perf_counter() - start
        certificate = getattr(model, "certificate_", None)
        row["certified"] = str(bool(certificate is not None and certificate.verified))
        row["params"] = _params(model)
        try:
            _score(row, model, system, data, n_field_points)
        except Exception as error:  # a fitted model that cannot predict everywhere
            row["status"] = f"failed to predict: {type(error).__name__}: {error}"[:300]
        else:
            finite = all(np.isfinite(row[m]) for m in METRICS)
            row["status"] = "ok" if finite else "non-finite metric"
    print(f"{system.name} {method}: {row['fit_time']:.1f} s fit, "
          f"{perf_counter() - start:.1f} s in all, {row['status']}",
          file=sys.stderr, flush=True)
    return row


def _score(row, model, system, data, n_field_points):
    # the metrics of a fitted model, into ``row``
    row["attractor_error"] = float(np.linalg.norm(model.attractor_))
    row["field_error"] = field_error(model, system, data["X"], n_points=n_field_points)
    test_X = np.vstack([p for p, _ in data["test"]])
    test_y = np.vstack([v for _, v in data["test"]])
    row["test_mse"] = float(paper_mse(test_y, model.predict(test_X)))
    errors = reproduction_errors(model, [p for p, _ in data["test"]],
                                 dt=[data["dt"]] * len(data["test"]))
    row["test_rdtw"] = float(np.mean(errors["relative_dtw"]))
    row["test_final_error"] = float(np.mean(errors["final_error"]))
    row["test_final_origin"] = float(max(np.linalg.norm(path[-1])
                                         for path in errors["paths"]))


def _value(row, metric):
    try:
        value = float(row.get(metric, ""))
    except (TypeError, ValueError):
        return np.nan
    return value


def _geo_ratio(rows, method, reference, metric):
    """Geometric mean over systems of ``method``'s metric over ``reference``'s,
    with the largest ratio and its system."""
    by = {(r["system"], r["method"]): _value(r, metric) for r in rows}
    ratios = {}
    for system in sorted({r["system"] for r in rows}):
        ours = by.get((system, method), np.nan)
        theirs = by.get((system, reference), np.nan)
        if np.isfinite(ours) and np.isfinite(theirs) and theirs > 0 and ours > 0:
            ratios[system] = ours / theirs
    if not ratios:
        return "-"
    worst = max(ratios, key=ratios.get)
    geo = np.exp(np.mean(np.log(list(ratios.values()))))
    return f"{geo:.3g} (max {ratios[worst]:.3g}, {worst})"


def _with_best_prior_free(rows):
    """The rows and, per system, a row of the smallest field error of the
    prior-free fits (:data:`PRIOR_FREE`)."""
    best = []
    for system in dict.fromkeys(r["system"] for r in rows):
        errors = [_value(r, "field_error") for r in rows
                  if r["system"] == system and r["method"] in PRIOR_FREE]
        errors = [e for e in errors if np.isfinite(e)]
        if errors:
            best.append({"system": system, "method": BEST_PRIOR_FREE,
                         "field_error": min(errors)})
    return rows + best


def summarise(rows):
    """Markdown: one line per (system, method), then one per method with its
    geometric-mean ratios to the references (the field error's to the best
    prior-free fit of the system) and its certified fits."""
    def cell(row, metric):
        value = _value(row, metric)
        return f"{value:.3g}" if np.isfinite(value) else "-"

    methods = [m for m in METHODS + ONE_PRIOR_METHODS
               if any(r["method"] == m for r in rows)]
    systems = list(dict.fromkeys(r["system"] for r in rows))
    lines = ["| system | method | " + " | ".join(METRICS) + " | certified | status |",
             "|" + "---|" * (len(METRICS) + 4)]
    for system in systems:
        for method in methods:
            for row in rows:
                if row["system"] != system or row["method"] != method:
                    continue
                cells = [cell(row, m) for m in METRICS]
                cells += [row.get("certified", "-"), row["status"][:60]]
                lines.append(f"| {system} | {method} | " + " | ".join(cells) + " |")
    lines += ["", "| method | fits ok | certified "
              f"| geo-mean field_error / {FIELD_REFERENCE} "
              f"| geo-mean test_rdtw / {ROLLOUT_REFERENCE} | mean fit_time |",
              "|---|---|---|---|---|---|"]
    for method in methods:
        group = [r for r in rows if r["method"] == method]
        ok = sum(r["status"] == "ok" for r in group)
        certified = sum(r.get("certified") == "True" for r in group)
        times = [_value(r, "fit_time") for r in group]
        lines.append(f"| {method} | {ok}/{len(group)} | {certified}/{len(group)} | "
                     f"{_geo_ratio(_with_best_prior_free(rows), method, FIELD_REFERENCE, 'field_error')} | "
                     f"{_geo_ratio(rows, method, ROLLOUT_REFERENCE, 'test_rdtw')} | "
                     f"{np.nanmean(times):.3g} |")
    return "\n".join(lines) + "\n"


def write_csv(rows, path):
    """The rows as a CSV, in system then method order."""
    fields = list(dict.fromkeys(key for row in rows for key in row))
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)


def main(argv=None):
    """Run the protocol (``python -m benchmarks.known_systems --help``)."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.known_systems",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=None,
                        choices=METHODS + ONE_PRIOR_METHODS,
                        help=f"default: {' '.join(METHODS)} ({' '.join(QUICK_METHODS)} "
                             "with --quick)")
    parser.add_argument("--systems", nargs="+", default=None,
                        help="names from make_systems (default: all)")
    parser.add_argument("--quick", action="store_true",
                        help="one 2-D system, two methods, small data: a smoke test")
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--from-csv", action="store_true",
                        help="only rebuild the tables from <out>/known_systems.csv")
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)

    if args.from_csv:
        rows = list(csv.DictReader(open(args.out / "known_systems.csv", newline="")))
        table = summarise(rows)
        text = strip_header((args.out / "known_systems.md").read_text())
        header = text[:text.index("| system |")] if "| system |" in text else ""
        head = table_header(args.out / "known_systems.csv", record, rebuilt=True)
        (args.out / "known_systems.md").write_text(head + header + table)
        print(table)
        return 0
    start = perf_counter()
    systems = make_systems(args.quick)
    if args.systems:
        unknown = set(args.systems) - set(systems)
        if unknown:
            parser.error(f"unknown systems {sorted(unknown)}; "
                         f"choose from {sorted(systems)}")
        systems = {name: systems[name] for name in args.systems}
    names = args.methods or (QUICK_METHODS if args.quick else METHODS)
    methods = {name: make_methods()[name] for name in names}
    sizes = (dict(n_train=3, n_test=2, n_samples=200) if args.quick
             else dict(n_train=5, n_test=3, n_samples=400))
    # the data of each system once, shared by its methods' jobs
    datasets = {name: simulate(system, seed=system.n_dims, **sizes)
                for name, system in systems.items()}
    jobs = [delayed(evaluate)(system, method, estimator, datasets[name],
                              n_field_points=2_000 if args.quick else 20_000)
            for name, system in systems.items()
            for method, estimator in methods.items()]
    rows = Parallel(n_jobs=args.n_jobs)(jobs)
    elapsed = perf_counter() - start

    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, args.out / "known_systems.csv")
    table = summarise(rows)
    (args.out / "known_systems.md").write_text(
        table_header(args.out / "known_systems.csv", record)
        + "# Known systems\n\n"
        f"{len(rows)} fits, {elapsed:.0f} s. Fields in mm/s on a box of half-width "
        f"{SCALE:g} mm; see the module docstring for the protocol.\n\n" + table)
    print(table)
    print(f"{len(rows)} fits in {elapsed:.1f} s; wrote "
          f"{args.out / 'known_systems.csv'}, {args.out / 'known_systems.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
