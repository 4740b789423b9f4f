"""How SDSEFRegressor's defaults were chosen, on LASA motions the paper protocol does not test.

For each motion and setting (``--configs``, each a comma-separated list of
``parameter=value`` applied over the defaults; ``default`` is the defaults):
train on demonstrations 1-4, print the CPU time of the fit, its epochs, the
velocity MSE on demonstrations 5-7 (``--lpv``: LPV-DS's on the same split
beside it), the rollouts from the three held-out starts at each one's own
time step for twice its duration (the largest final distance to the target
in % of the data's range, the mean relative DTW, and the number of steps
where ``lyapunov_value`` rises), and the rollouts from 50 starts in a box 3x
the data for 10x the training demonstrations' mean duration (the fraction
that ends within 1% of the range, and how many of them see
``lyapunov_value`` rise)::

    python -m benchmarks.tune_sdsef --motions Leaf_2 Trapezoid Snake Spoon \\
        --configs default potential=quadratic,axis_scaling=isotropic delta=0.01

The range is the largest extent of the data along an axis. ``--box-dt-factor``
integrates the box rollouts with a step that many times the demonstrations'
(screening; 1 is their own). The choices made with it are recorded in the
docstring of :class:`~plyds_sklearn.neural.SDSEFRegressor`.
"""

import argparse
import json
import sys
import time
import warnings

import numpy as np

from plyds_sklearn import LPVDSRegressor
from plyds_sklearn.datasets import load_lasa
from plyds_sklearn.metrics import reproduction_errors

TRAIN, TEST = (0, 1, 2, 3), (4, 5, 6)


def parse_config(text):
    """``"a=1,b=x"`` as ``{"a": 1, "b": "x"}`` (numbers, ``None``, tuples parsed)."""
    if text in ("", "default"):
        return {}
    config = {}
    for item in text.split(","):
        key, value = item.split("=", 1)
        try:
            config[key] = json.loads(value.replace("(", "[").replace(")", "]"))
        except json.JSONDecodeError:
            config[key] = None if value == "None" else value
        if isinstance(config[key], list):
            config[key] = tuple(config[key])
    return config


def box_rollouts(model, X, demos, *, n_starts=50, factor=3.0, horizon=10.0,
                 dt_factor=1.0, random_state=0):
    """Final distances (units of X) of rollouts from a box ``factor`` times the
    data, and how many of them see the Lyapunov value rise."""
    rng = np.random.default_rng(random_state)
    low, high = X.min(axis=0), X.max(axis=0)
    center, half = (low + high) / 2, factor * (high - low) / 2
    starts = rng.uniform(center - half, center + half, size=(n_starts, X.shape[1]))
    dt = dt_factor * float(np.mean([demo.dt for demo in demos]))
    duration = float(np.mean([demo.dt * (len(demo.pos) - 1) for demo in demos]))
    with np.errstate(all="ignore"):
        paths = model.rollout(starts, dt=dt, n_steps=int(np.ceil(horizon * duration / dt)))
    final = np.linalg.norm(paths[:, -1] - model.attractor_, axis=1)
    rises = sum(int(np.any(np.diff(model.lyapunov_value(path)) > 1e-12 * model.lyapunov_value(
        path[:1])[0])) for path in paths)
    return final, rises


def evaluate(motion_name, config, *, lpv=False, box_dt_factor=1.0):
    """One row of the table."""
    import torch

    from plyds_sklearn.neural import SDSEFRegressor

    torch.set_num_threads(1)
    motion = load_lasa(motion_name)
    train, test = np.isin(motion.groups, TRAIN), np.isin(motion.groups, TEST)
    X, y = motion.data, motion.target
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        start = time.process_time()
        model = SDSEFRegressor(random_state=0, **config).fit(
            X[train], y[train], groups=motion.groups[train])
        cpu = time.process_time() - start

    def mse(m):
        return float(np.mean(np.sum((m.predict(X[test]) - y[test]) ** 2, axis=1)) / 2)

    extent = float(np.max(np.ptp(X[train], axis=0)))
    held_out = [motion.demos[i] for i in TEST]
    errors = reproduction_errors(model, [d.pos for d in held_out], dt=[d.dt for d in held_out])
    rises = sum(int(np.sum(np.diff(model.lyapunov_value(path)) > 1e-12 * model.lyapunov_value(
        path[:1])[0])) for path in errors["paths"])
    final, box_rises = box_rollouts(model, X[train], [motion.demos[i] for i in TRAIN],
                                    dt_factor=box_dt_factor)
    row = {"motion": motion_name, "config": config, "cpu_s": round(cpu, 1),
           "epochs": model.n_iter_, "mse": round(mse(model), 2),
           "final_2x_pct": round(100 * float(np.max(errors["final_error"])) / extent, 3),
           "rdtw": round(float(np.mean(errors["relative_dtw"])), 4), "v_rises": rises,
           "box_rate": float(np.mean(final < 0.01 * extent)), "box_v_rises": box_rises}
    if lpv:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            row["lpv_mse"] = round(mse(LPVDSRegressor(random_state=0).fit(X[train], y[train])), 2)
    return row


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.tune_sdsef",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--motions", nargs="+", default=["Leaf_2", "Trapezoid", "Snake", "Spoon"])
    parser.add_argument("--configs", nargs="+", default=["default"])
    parser.add_argument("--lpv", action="store_true", help="LPV-DS's MSE on the same split")
    parser.add_argument("--box-dt-factor", type=float, default=1.0)
    args = parser.parse_args(argv)
    for motion in args.motions:
        for text in args.configs:
            print(json.dumps(evaluate(motion, parse_config(text), lpv=args.lpv,
                                      box_dt_factor=args.box_dt_factor)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
