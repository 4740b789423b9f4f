import sys

import numpy as np
import pytest

from plyds_sklearn import PolynomialDSRegressor
from plyds_sklearn.plotting import plot_field

pytest.importorskip("matplotlib")


def test_plot_field_draws_everything(spiral_demos):
    import matplotlib

    matplotlib.use("Agg")
    X, y, groups = spiral_demos
    model = PolynomialDSRegressor(alpha=1).fit(X, y)
    demos = [X[groups == g] for g in np.unique(groups)]
    ax = plot_field(model, demos, n_steps=200, grid_size=30, title="spiral")
    labels = {line.get_label() for line in ax.get_lines()}
    assert {"demonstrations", "rollouts", "attractor"} <= labels
    assert len(ax.collections) > 0  # streamlines and level sets
    assert ax.get_title() == "spiral"


def test_plot_field_rolls_out_until_the_rollouts_arrive(lasa):
    import matplotlib

    matplotlib.use("Agg")
    motion = lasa("GShape")  # slow near the target: a fixed short rollout stops short
    model = PolynomialDSRegressor(alpha=2, beta=1).fit(motion.data[::5], motion.target[::5])
    demos = [d.pos for d in motion.demos]
    ax = plot_field(model, demos, grid_size=20, lyapunov_levels=0)
    rollouts = [line.get_xydata() for line in ax.get_lines() if line.get_color() == "tab:red"
                and len(line.get_xydata()) > len(demos)]
    extent = np.ptp(np.vstack(demos + [model.attractor_[None]]), axis=0).max() * 1.5
    ends = np.array([path[-1] for path in rollouts])
    assert len(rollouts) == len(demos)
    assert np.linalg.norm(ends - model.attractor_, axis=1).max() <= 0.01 * extent


def test_plot_field_rejects_3d():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(60, 3))
    model = PolynomialDSRegressor(alpha=1).fit(X, -X)
    with pytest.raises(ValueError, match="2-D fields"):
        plot_field(model)


def test_missing_matplotlib_names_the_extra(spiral_demos, monkeypatch):
    X, y, _ = spiral_demos
    model = PolynomialDSRegressor(alpha=1).fit(X, y)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(ImportError, match=r"plyds-sklearn\[plot\]"):
        plot_field(model)
