import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plyds_sklearn.datasets import lasa_motion_names, load_lasa


def test_bunch_contents(lasa):
    sine = lasa("Sine")
    assert sine.data.shape == sine.target.shape == (7000, 2)
    assert_allclose(np.bincount(sine.groups), np.full(7, 1000))
    assert len(sine.demos) == 7
    assert sine.demos[0].pos.shape == sine.demos[0].vel.shape == (1000, 2)
    assert_allclose(sine.data[:1000], sine.demos[0].pos)
    assert_allclose(sine.demos[3].pos[-1], sine.attractor, atol=1e-9)
    assert 0 < sine.dt < 0.1
    # each demonstration's own time step, from its sample times
    for demo in sine.demos:
        assert_allclose(np.diff(demo.t), demo.dt, rtol=1e-9)
    assert len({demo.dt for demo in sine.demos}) > 1
    assert sine.name == "Sine" and "Sine" in sine.DESCR


def test_velocities_are_derivatives_of_positions(lasa):
    demo = lasa("Angle").demos[0]
    numeric = np.gradient(demo.pos, demo.t, axis=0)
    # LASA velocities are smoothed finite differences: close, not equal
    err = np.linalg.norm(numeric - demo.vel, axis=1).mean()
    assert err < 0.1 * np.linalg.norm(demo.vel, axis=1).mean()


def test_n_demos_and_return_X_y():
    X, y = load_lasa("CShape", n_demos=2, return_X_y=True)
    assert X.shape == y.shape == (2000, 2)
    assert len(load_lasa("CShape", n_demos=3).demos) == 3


@pytest.mark.parametrize("n_demos", [0, 8, 2.5])
def test_bad_n_demos(n_demos):
    with pytest.raises(ValueError, match="n_demos"):
        load_lasa("Sine", n_demos=n_demos)


def test_unknown_name_lists_valid_ones():
    with pytest.raises(ValueError, match="valid names are: .*Angle.*Worm"):
        load_lasa("Sinus")


def test_every_motion_loads():
    names = lasa_motion_names()
    assert len(names) == 30 and len(lasa_motion_names(multi_models=False)) == 26
    for name in names:
        X, y = load_lasa(name, return_X_y=True)
        assert X.shape == (7000, 2) and np.all(np.isfinite(y))


def test_import_and_load_print_nothing():
    code = (
        "import plyds_sklearn, plyds_sklearn.datasets as d; "
        "d.load_lasa('Sine')"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout == ""
