"""The multi-route benchmark's quick mode runs end to end; its composed motions."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from plyds_sklearn.datasets import load_lasa

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def multi_route(monkeypatch):
    if not (ROOT / "benchmarks" / "multi_route.py").exists():
        pytest.skip("benchmarks/ is not next to the tests")
    monkeypatch.syspath_prepend(str(ROOT))
    import benchmarks.multi_route

    return benchmarks.multi_route


def _rows(path):
    return list(csv.DictReader(open(path)))


def test_quick_evaluation_set(multi_route, tmp_path):
    assert multi_route.main(["--quick", "--out", str(tmp_path), "--no-progress"]) == 0
    rows = _rows(tmp_path / "multi_route_evaluation_quick.csv")
    assert [(r["motion"], r["method"]) for r in rows] == [
        ("Multi_Models_1", "PLYDS"), ("Multi_Models_1", "LPV-DS")]
    for r in rows:
        assert r["status"] == "ok"
        assert r["certified"] == r["rechecked"] == "True"
        for key in multi_route.METRICS:
            assert math.isfinite(float(r[key])) and float(r[key]) >= 0, key
        # every 8th sample of the four training demonstrations
        assert int(r["n_train"]) == 4 * 125 and int(r["n_test"]) == 3 * 125
    table = (tmp_path / "multi_route_evaluation_quick.md").read_text()
    assert "| Multi_Models_1 | PLYDS |" in table and "geo-mean ratio" in table


def test_quick_tuning_set_one_method(multi_route, tmp_path):
    assert multi_route.main(["--quick", "--set", "tuning", "--methods", "PLYDS",
                             "--out", str(tmp_path), "--no-progress"]) == 0
    (row,) = _rows(tmp_path / "multi_route_tuning_quick.csv")
    assert row["motion"] == "Khamesh-mirror0" and row["certified"] == "True"
    assert math.isfinite(float(row["test_rdtw"]))


def test_composed_motions_mirror_demonstrations_2_3_6(multi_route):
    assert not {source for source, _ in multi_route.COMPOSED.values()} & \
        multi_route.PAPER_MOTIONS
    for name, (source, angle) in multi_route.COMPOSED.items():
        base, motion = load_lasa(source), multi_route.load_motion(name)
        R = multi_route.reflection(angle)
        np.testing.assert_allclose(R @ R, np.eye(2), atol=1e-12)
        for k, (demo, original) in enumerate(zip(motion.demos, base.demos)):
            M = R if k in multi_route.MIRRORED else np.eye(2)
            np.testing.assert_allclose(demo.pos, original.pos @ M.T)
            np.testing.assert_allclose(demo.vel, original.vel @ M.T)
            assert demo.dt == original.dt
        # same target; both routes in the training and in the test demonstrations
        np.testing.assert_allclose(motion.attractor, base.attractor)
        routes = [k in multi_route.MIRRORED for k in range(7)]
        assert {routes[k] for k in multi_route.TRAIN} == {True, False}
        assert {routes[k] for k in multi_route.TEST} == {True, False}
        stacked = np.vstack([d.pos for d in motion.demos])
        np.testing.assert_array_equal(motion.data, stacked)


def test_unknown_motion_is_rejected(multi_route):
    with pytest.raises(SystemExit):
        multi_route.main(["--set", "tuning", "--motions", "Multi_Models_1"])
