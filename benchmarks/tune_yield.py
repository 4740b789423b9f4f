"""Tuning data for the corrective samples' yield to other routes.

Run from the repository root::

    python -m benchmarks.tune_yield [--set routes|lasa] [--out FILE]

(the record: ``benchmarks/results/tuning/tune_yield.md``)

``PolynomialDSRegressor()`` is fitted with its corrective samples yielding
where another demonstration passes in another direction (the default,
:func:`plyds_sklearn._core._tube.prior_samples` with ``yield_to_data=True``)
and without (every copy kept, as before December 2026), next to LPV-DS, on
data no benchmark tests on:

- ``routes``: the six composed multi-route motions of
  ``benchmarks.multi_route`` (``--set tuning``), train 0, 2, 4, 6, validate
  on 1, 3, 5;
- ``lasa``: the 18 single-route LASA motions outside the paper protocol's
  eight, train on demonstrations 1-3, validate on 4 (as
  ``benchmarks.tune_defaults``).

It prints, per motion and overall (geometric-mean ratios to LPV-DS), the
validation velocity MSE (paper MSE, (mm/s)^2) and the relative DTW of
rollouts from the validation starts at their own time steps.
"""

import argparse
import functools
import warnings
from pathlib import Path

import numpy as np

import plyds_sklearn._polynomial_ds as polynomial_ds
from plyds_sklearn import LPVDSRegressor, PolynomialDSRegressor
from plyds_sklearn._core import _tube
from plyds_sklearn.datasets import lasa_motion_names, load_lasa
from plyds_sklearn.metrics import paper_mse, reproduction_errors

from ._provenance import header, provenance
from .lasa import PAPER_MOTIONS
from .multi_route import COMPOSED, compose_multi_route


def _evaluate(model, train, validation):
    X = np.vstack([d.pos for d in train])
    y = np.vstack([d.vel for d in train])
    groups = np.concatenate([np.full(len(d.pos), k) for k, d in enumerate(train)])
    model.fit(X, y, groups=groups)
    mse = paper_mse(np.vstack([d.vel for d in validation]),
                    model.predict(np.vstack([d.pos for d in validation])))
    errors = reproduction_errors(model, [d.pos for d in validation],
                                 dt=[d.dt for d in validation])
    return mse, float(np.mean(errors["relative_dtw"]))


def _motions(which):
    if which == "routes":
        return [(name, compose_multi_route(name), (0, 2, 4, 6), (1, 3, 5))
                for name in COMPOSED]
    names = [n for n in lasa_motion_names()
             if n not in PAPER_MOTIONS and not n.startswith("Multi_Models")]
    return [(name, load_lasa(name), (1, 2, 3), (4,)) for name in names]


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.tune_yield",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=["routes", "lasa"], default="routes")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    record = provenance(parser.prog, argv)
    warnings.simplefilter("ignore")
    lines = [f"Corrective samples yielding to other routes, set {args.set!r} "
             "(`python -m benchmarks.tune_yield`).", "",
             "| motion | MSE, every copy | rel. DTW | MSE, yielding | rel. DTW | "
             "LPV-DS MSE | rel. DTW |", "|---|---|---|---|---|---|---|"]
    rows = []
    original = polynomial_ds.prior_samples
    try:
        for name, motion, train, validation in _motions(args.set):
            train = [motion.demos[i] for i in train]
            validation = [motion.demos[i] for i in validation]
            figures = []
            for yielding in (False, True):
                polynomial_ds.prior_samples = functools.partial(
                    _tube.prior_samples, yield_to_data=yielding)
                figures.append(_evaluate(PolynomialDSRegressor(), train, validation))
            polynomial_ds.prior_samples = original
            figures.append(_evaluate(LPVDSRegressor(random_state=0), train, validation))
            rows.append(figures)
            lines.append(f"| {name} | " + " | ".join(
                f"{mse:.4g} | {dtw:.4f}" for mse, dtw in figures) + " |")
            print(lines[-1], flush=True)
    finally:
        polynomial_ds.prior_samples = original
    table = np.array(rows)  # (motion, variant, metric)
    lines.append("")
    for k, label in enumerate(["every copy", "yielding"]):
        ratio = np.exp(np.mean(np.log(table[:, k] / table[:, 2]), axis=0))
        lines.append(f"- {label}: geometric-mean ratio to LPV-DS, velocity MSE "
                     f"{ratio[0]:.3f}, rollout relative DTW {ratio[1]:.3f}")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out is not None:
        args.out.write_text(header(record) + text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
