"""How PolynomialDSRegressor's defaults were chosen, on motions no benchmark tests on.

The tuning set is the 18 single-pattern LASA motions outside the paper
protocol's eight, with demonstrations 1-4 only (5-7 are the ds-opt
protocol's test set and are never read here). Two conditions: train on one
demonstration and validate on the other three, and train on three and
validate on the fourth, each in turn (72 folds each). For each
configuration it prints, against LPV-DS fitted on the same demonstrations,
the geometric mean over folds of the held-out velocity MSE ratio and of the
rollout relative-DTW ratio (rollouts from the validation demonstrations'
starts for twice their duration, :func:`plyds_sklearn.metrics.reproduction_errors`),
the worst motion's DTW ratio, and the number of validation rollouts that
end further than 1% of the data's extent from the target (and on the
scattered-starts set the geometric mean of the fitted field's relative error
on the training data's box, as in ``benchmarks.known_systems``)::

    python -m benchmarks.tune_defaults [--configs smoothing|rollout|NAME ...]
        [--set lasa|routes] [--n-jobs 2] [--out benchmarks/results/tuning]

``--set routes`` evaluates the same configurations on the six composed
multi-route motions of ``benchmarks.multi_route`` (its tuning set; train on
demonstrations 0, 2, 4, 6, validate on 1, 3, 5, one fold per motion).
``--set scattered`` on trajectories from scattered starts: the 2-D and 3-D
fields of ``benchmarks.known_systems``, five training and three validation
trajectories from other starts than that benchmark's (seed ``100 + n_dims``
against its ``n_dims``).

With ``--out`` it writes ``tune_CONFIGS.md`` there (the tuning records of
``benchmarks/results/tuning/``), headed by the command, commit and date.
"""

import argparse
import json
import sys
import warnings
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from sklearn.utils import Bunch

from plyds_sklearn import LPVDSRegressor, PolynomialDSRegressor
from plyds_sklearn._core import _smoothness, _tube
from plyds_sklearn._core._scales import rate_per_duration
from plyds_sklearn._core._tube import default_lead_in, prior_samples
from plyds_sklearn.datasets import lasa_motion_names, load_lasa

from ._provenance import header, provenance
from plyds_sklearn.metrics import paper_mse, reproduction_errors

from .lasa import PAPER_MOTIONS
from .known_systems import field_error, make_systems, simulate
from .multi_route import COMPOSED, TEST, TRAIN, _bunch, load_motion

TUNING_DEMOS = np.arange(4)
# the comparisons that set the defaults (keyword arguments of the estimator)
CONFIGS = {
    "smoothing": [{"beta": 1, "tube_width": 0, "smoothing": s}
                  for s in (0.0, 1e-6, 3e-6, 1e-5, 3e-5, 1e-4, 1e-3, "auto")],
    "rollout": [{"beta": 1, "tube_width": 0}, {"beta": 1, "tube_width": 0.03},
                {"beta": 1, "tube_width": 0.05}, {"beta": 1, "tube_width": 0.08},
                {"beta": 1, "tube_width": 0.03, "eps": 0.05},
                {"beta": 2, "tube_width": 0}, {"beta": 2, "tube_width": 0.02},
                {"beta": 2, "tube_width": 0.03}, {"beta": 2, "tube_width": 0.04},
                {"beta": 2, "tube_width": 0.03, "tube_gain": 5},
                {"beta": 2, "tube_width": 0.03, "tube_gain": 20},
                {"alpha": 3, "beta": 2, "tube_width": 0.03}],
    "tube": [{"tube_width": 0.03, "tube_gain": 10}, {"tube_width": 0.05, "tube_gain": 6},
             {"tube_width": 0.06, "tube_gain": 5}, {"tube_width": 0.08, "tube_gain": 4}],
    # the prior's constant per demonstration (smoothing="auto" is 3e-5 / n_demos)
    "smoothing_per_demo": [{"smoothing_per_demo": c} for c in (1e-5, 3e-5, 1e-4, 3e-4)],
    "degree": [{"alpha": 3}, {"alpha": 5}],
    "degree_smoothing": [{"alpha": 5, "smoothing_per_demo": 1e-5}, {"alpha": 6},
                         {"alpha": 6, "smoothing_per_demo": 1e-5}],
    # the start regions: the first stretch of each demonstration reflected behind
    # it (results/tuning/tune_lead_in.md: this family at the full weight, and the
    # weights)
    "lead_in": [{"lead_in": 0.05}, {"lead_in": 0.1}, {"lead_in": 0.2}],
    # the acceleration from rest left out (results/tuning/tune_trim_start.md)
    "trim_start": [{"trim_start": t} for t in (0.0, 0.02, 0.05, 0.1)],
    # the trim's speed threshold per axis extent (the default since a72a558) or
    # on the speeds in the user's geometry (20 December's morning)
    "trim_threshold": [{"trim_start": 0.05}, {"trim_start": 0.05, "trim_threshold": "isotropic"}],
    # the certificate's margin, which bounds the rate of the final approach
    # from below (one-demo rollouts that end slowly, results/tuning/tune_eps.md)
    "eps": [{"eps": 0.02}, {"eps": 0.05}],
    # the proved decay Vdot <= -gamma V, gamma = c / the demonstrations' typical
    # duration (decay_rate="auto" is DECAY_PER_DURATION / that duration)
    "decay": [{"decay_per_duration": c} for c in (0.0, 0.3, 1.0, 2.0, 4.0)],
    # the rate asked of the field's linearisation at the target, c / that duration
    "terminal": [{"terminal_per_duration": c} for c in (0.0, 5.0, 10.0, 20.0)],
    # smoothing="auto"'s constant per covered demonstration (3e-5 since
    # 15 December), down to no curvature prior
    "smoothing_constant": [{"smoothing_constant": c} for c in (3e-5, 3e-6, 3e-7, 0.0)],
    # ... and its decline with the covered ground, constant / covered**power
    "smoothing_power": [{"smoothing_power": p} for p in (1.0, 2.0, 3.0, 4.0)],
    # ... with the final approach's rate asked as well
    "smoothing_power_terminal": [{"smoothing_power": p, "terminal_per_duration": 5.0}
                                 for p in (1.0, 2.0, 3.0, 4.0)],
    # each of the data-bending priors off in turn (the scattered-starts set)
    "smoothing_power_reference": [{"smoothing_power": 1.0, "terminal_per_duration": 0.0},
                                  {"smoothing_power": 2.0, "terminal_per_duration": 0.0}],
    "priors_off": [{}, {"tube_width": 0.0}, {"lead_in": 0.0}, {"trim_start": 0.0},
                   {"tube_width": 0.0, "lead_in": 0.0}],
    # the priors only for demonstrations that start from rest (first speed below
    # this fraction of the peak; 0: every demonstration)
    "in_motion": [{"in_motion": f} for f in (0.0, 0.5)],
    "default": [{}],
}


class IsotropicTrimRegressor(PolynomialDSRegressor):
    """:class:`PolynomialDSRegressor` whose start trim measures its speed
    threshold on the velocities in the user's geometry, not per axis extent
    (the comparison ``trim_threshold``)."""

    def _training_data(self, Z, Zdot, weights, demos, *, tube_width, lead_in, trim_start):
        ratio = self._axis_ratio()
        if isinstance(lead_in, str):
            lead_in = default_lead_in(Z.shape[1])
        X, V, w = prior_samples(Z * ratio, Zdot * ratio, weights, demos,
                                trim_start=trim_start, lead_in=lead_in,
                                tube_width=tube_width, tube_gain=self.tube_gain)
        return X / ratio, V / ratio, w


def with_decay_rate(config, X, y, groups):
    """``config`` with ``decay_per_duration: c`` (``terminal_per_duration:
    c``) replaced by ``decay_rate`` (``terminal_rate``) = ``c`` over the
    training demonstrations' typical duration (what ``"auto"`` computes for
    ``c = DECAY_PER_DURATION``, ``TERMINAL_PER_DURATION``)."""
    config = dict(config)
    demos = [np.flatnonzero(groups == g) for g in np.unique(groups)]
    for name in ("decay", "terminal"):
        per_duration = config.pop(f"{name}_per_duration", None)
        if per_duration is not None:
            config[f"{name}_rate"] = rate_per_duration(X, y, demos, per_duration)
    return config


def _estimator(config, n_train):
    """The estimator of one configuration and fold."""
    params = _estimator_params(config, n_train)
    isotropic = params.pop("trim_threshold", None) == "isotropic"
    return (IsotropicTrimRegressor if isotropic else PolynomialDSRegressor)(**params)


def _estimator_params(config, n_train):
    """Keyword arguments of the estimator for one configuration and fold."""
    params = dict(config)
    per_demo = params.pop("smoothing_per_demo", None)
    if per_demo is not None:
        params["smoothing"] = per_demo / n_train
    return params


@contextmanager
def module_constants(module, **values):
    """Set ``module``'s constants to ``values`` (those given as ``None`` stay)
    for the duration of the block."""
    values = {name: value for name, value in values.items() if value is not None}
    original = {name: getattr(module, name) for name in values}
    for name, value in values.items():
        setattr(module, name, value)
    try:
        yield
    finally:
        for name, value in original.items():
            setattr(module, name, value)


def smoothing_rule(constant=None, power=None):
    """``smoothing="auto"`` as ``constant / covered**power`` instead of the
    default constant and power (``None``: unchanged)."""
    return module_constants(_smoothness, _SMOOTHING_PER_DEMO=constant, _SMOOTHING_POWER=power)


def motion_rule(in_motion=None):
    """Demonstrations start in motion from ``in_motion`` of their peak speed
    (0: never, so no data are read as a flow; ``None``: unchanged)."""
    return module_constants(_tube, _IN_MOTION_FRACTION=in_motion)


SCATTERED = ("poly-2d", "tanh-2d", "twist-2d", "poly-3d", "tanh-3d")


def scattered_motion(name):
    """Five training and three validation trajectories of a known system from
    scattered starts, laid out as :func:`plyds_sklearn.datasets.load_lasa`."""
    system = make_systems()[name]
    data = simulate(system, n_train=5, n_test=3, n_samples=400, seed=100 + system.n_dims)
    train = [(data["X"][data["groups"] == g], data["y"][data["groups"] == g])
             for g in range(5)]
    demos = [Bunch(pos=pos, vel=vel, dt=data["dt"]) for pos, vel in train + data["test"]]
    return _bunch(name, demos, np.zeros(system.n_dims), data["dt"])


def scattered_folds():
    """(motion, train demos, validation demos) of the scattered-starts set."""
    return [(name, list(range(5)), [5, 6, 7]) for name in SCATTERED]


def route_folds():
    """(motion, train demos, validation demos) of the multi-route tuning set."""
    return [(name, list(TRAIN), list(TEST)) for name in COMPOSED]


def tuning_folds():
    """(motion, train demos, validation demos) of the tuning set."""
    motions = [m for m in lasa_motion_names(multi_models=False) if m not in PAPER_MOTIONS]
    folds = []
    for motion in motions:
        for k in TUNING_DEMOS:
            rest = np.delete(TUNING_DEMOS, k)
            folds += [(motion, [k], rest), (motion, rest, [k])]
    return folds


def _errors(model, motion, validation, X, y, va):
    demos = [motion.demos[k] for k in validation]
    rollouts = reproduction_errors(model, [d.pos for d in demos],
                                   dt=[d.dt for d in demos])
    extent = np.ptp(motion.data, axis=0).max()
    return {"mse": paper_mse(y[va], model.predict(X[va])),
            "dtw": float(np.mean(rollouts["relative_dtw"])),
            "far": int(np.sum(rollouts["final_error"] > 0.01 * extent))}


def _fold(motion_name, train, validation, configs):
    if motion_name in COMPOSED:
        motion = load_motion(motion_name)
    elif motion_name in SCATTERED:
        motion = scattered_motion(motion_name)
    else:
        motion = load_lasa(motion_name)
    X, y, groups = motion.data, motion.target, motion.groups
    tr, va = np.isin(groups, train), np.isin(groups, validation)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reference = _errors(LPVDSRegressor(random_state=0).fit(X[tr], y[tr]), motion,
                            validation, X, y, va)
        rows = []
        for config in configs:
            params = with_decay_rate(config, X[tr], y[tr], groups[tr])
            with smoothing_rule(params.pop("smoothing_constant", None),
                                params.pop("smoothing_power", None)), \
                    motion_rule(params.pop("in_motion", None)):
                model = _estimator(params, len(train)).fit(X[tr], y[tr])
            errors = _errors(model, motion, validation, X, y, va)
            rows.append({"config": json.dumps(config), "motion": motion_name,
                         "n_train": len(train), "far": errors["far"],
                         "far_lpvds": reference["far"],
                         "mse_ratio": errors["mse"] / reference["mse"],
                         "dtw_ratio": errors["dtw"] / reference["dtw"]})
            if motion_name in SCATTERED:  # the known field, on the training box
                rows[-1]["field"] = field_error(model, make_systems()[motion_name], X[tr])
    return rows


def _geo(values):
    return float(np.exp(np.mean(np.log(values))))


def summarise(rows):
    fields = all("field" in r for r in rows)
    lines = ["| configuration | demos | MSE ratio | DTW ratio | worst motion (DTW) "
             "| motions > 2x (DTW) | rollouts > 1% away (LPV-DS) |"
             + (" field error on the box |" if fields else ""),
             "|---|---|---|---|---|---|---|" + ("---|" if fields else "")]
    for config in dict.fromkeys(r["config"] for r in rows):
        for n_train in sorted({r["n_train"] for r in rows}):
            group = [r for r in rows if r["config"] == config and r["n_train"] == n_train]
            per_motion = defaultdict(list)
            for r in group:
                per_motion[r["motion"]].append(r["dtw_ratio"])
            motion_dtw = {m: _geo(v) for m, v in per_motion.items()}
            worst = max(motion_dtw, key=motion_dtw.get)
            lines.append(
                f"| `{config}` | {n_train} | {_geo([r['mse_ratio'] for r in group]):.3f} "
                f"| {_geo([r['dtw_ratio'] for r in group]):.3f} "
                f"| {worst} {motion_dtw[worst]:.2f} "
                f"| {sum(v > 2 for v in motion_dtw.values())} "
                f"| {sum(r['far'] for r in group)} ({sum(r['far_lpvds'] for r in group)}) |"
                + (f" {_geo([r['field'] for r in group]):.3f} |" if fields else ""))
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.tune_defaults",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--configs", nargs="+", default=["default"], choices=list(CONFIGS))
    parser.add_argument("--set", choices=["lasa", "routes", "scattered"], default="lasa")
    parser.add_argument("--n-jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="two folds of one motion")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)
    configs = [c for name in args.configs for c in CONFIGS[name]]
    folds = {"routes": route_folds, "scattered": scattered_folds,
             "lasa": tuning_folds}[args.set]()
    folds = folds[:2] if args.quick else folds
    results = Parallel(n_jobs=args.n_jobs)(
        delayed(_fold)(*fold, configs) for fold in folds
    )
    report(summarise([row for rows in results for row in rows]), args.out,
           f"tune_{'_'.join(args.configs)}{'' if args.set == 'lasa' else '_' + args.set}.md",
           record)
    return 0


def report(table, out, name, record=None):
    """Print a tuning script's table; write it to ``out / name`` when ``out`` is
    given, under the provenance header of ``record``
    (:func:`benchmarks._provenance.provenance`)."""
    print(table)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        head = header(record) if record is not None else ""
        (out / name).write_text(head + table)


if __name__ == "__main__":
    sys.exit(main())
