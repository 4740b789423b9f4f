"""The pose benchmark's pieces: its methods, its summary (the full run is not CI)."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def pose(monkeypatch):
    if not (ROOT / "benchmarks" / "pose.py").exists():
        pytest.skip("benchmarks/ is not next to the tests")
    monkeypatch.syspath_prepend(str(ROOT))
    import benchmarks.pose

    return benchmarks.pose


def test_the_references_are_uncoupled_and_plyds_is_the_default(pose):
    methods = pose.make_methods()
    assert set(methods) == set(pose.METHODS)
    assert methods["PLYDS"].get_params(deep=False)["coupling"] == "pace"
    for name in ("LPV-DS", "SEDS", "PLYDS-uncoupled"):
        assert methods[name].coupling == "none"
    assert methods["LPV-DS"].orientation.chart == "log"


def test_summary_ratios_are_geometric_means_over_tasks(pose):
    def row(task, method, angle, converged):
        return {"task": task, "method": method, "angle": str(angle),
                "random_converged": str(converged), "certified": "True", "status": "ok"}

    rows = [row("a", "PLYDS", 1.0, 1.0), row("a", "LPV-DS", 4.0, 0.5),
            row("b", "PLYDS", 9.0, 1.0), row("b", "LPV-DS", 1.0, 1.0)]
    # (1/4 * 9/1) ** 0.5 = 1.5, better on task a only
    assert pose._geo_ratio(rows, "PLYDS", "angle") == "1.5 (1/2)"
    # higher is better for the random starts: 2 and 1, better on a
    assert pose._geo_ratio(rows, "PLYDS", "random_converged") == "1.41 (1/2)"
    table = pose.summarise(rows)
    assert "| a | PLYDS |" in table and "| PLYDS | 2/2 |" in table
