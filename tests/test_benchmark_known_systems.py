"""The known-systems benchmark's quick mode runs end to end (the full run is not CI)."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def known_systems(monkeypatch):
    if not (ROOT / "benchmarks" / "known_systems.py").exists():
        pytest.skip("benchmarks/ is not next to the tests")
    monkeypatch.syspath_prepend(str(ROOT))
    import benchmarks.known_systems

    return benchmarks.known_systems


def test_quick_run_writes_finite_certified_rows(known_systems, tmp_path, capsys):
    assert known_systems.main(["--quick", "--out", str(tmp_path)]) == 0
    rows = list(csv.DictReader(open(tmp_path / "known_systems.csv")))
    assert [(r["system"], r["method"]) for r in rows] == [
        ("poly-2d", "PLYDS"), ("poly-2d", "PLYDS-no-prior")]
    for row in rows:
        assert row["status"] == "ok" and row["certified"] == "True"
        for metric in known_systems.METRICS:
            assert math.isfinite(float(row[metric])) and float(row[metric]) >= 0
        assert 0 < float(row["test_rdtw"]) < 1
    table = (tmp_path / "known_systems.md").read_text()
    assert "| poly-2d | PLYDS |" in table
    assert "geo-mean field_error / best prior-free" in table
    assert "| PLYDS-no-prior | 1/1 | 1/1 | 1 (max 1, poly-2d)" in table
    assert "| poly-2d | PLYDS |" in capsys.readouterr().out


def test_systems_are_stable_and_the_data_reach_the_origin(known_systems):
    for system in known_systems.make_systems().values():
        # the field vanishes at the equilibrium and the docstring's V decreases along it
        assert np.allclose(system.field(np.zeros((1, system.n_dims))), 0.0)
        Z = np.random.default_rng(0).uniform(-3, 3, (2000, system.n_dims))
        assert np.all(np.sum(system.lyapunov_gradient(Z) * system.field(Z), axis=1) < 0)
    system = known_systems.make_systems(quick=True)["poly-2d"]
    data = known_systems.simulate(system, n_train=2, n_test=1, n_samples=400)
    assert data["X"].shape == (800, 2)
    assert data["groups"].tolist() == [0] * 400 + [1] * 400
    ends = np.array([data["X"][399], data["X"][799], data["test"][0][0][-1]])
    assert np.all(np.linalg.norm(ends, axis=1) < 1e-3 * known_systems.SCALE)
    # y is the exact field at X, and the positions follow it at the step dt
    np.testing.assert_array_equal(data["y"], system.velocity(data["X"]))
    steps = np.diff(data["X"][:400], axis=0) / data["dt"]
    mean_velocity = 0.5 * (data["y"][1:400] + data["y"][:399])
    assert np.linalg.norm(steps - mean_velocity) < 1e-3 * np.linalg.norm(mean_velocity)
