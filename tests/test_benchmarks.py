"""The benchmark command's quick mode runs end to end (the full runs are not CI)."""

import csv
import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def lasa_benchmark(monkeypatch):
    if not (ROOT / "benchmarks" / "lasa.py").exists():
        pytest.skip("benchmarks/ is not next to the tests")
    monkeypatch.syspath_prepend(str(ROOT))
    import benchmarks.lasa

    return benchmarks.lasa


def test_quick_paper_protocol(lasa_benchmark, tmp_path, capsys):
    assert lasa_benchmark.main(["paper", "--quick", "--methods", "PLYDS", "LPV-DS",
                                "--out", str(tmp_path), "--no-progress"]) == 0
    rows = list(csv.DictReader(open(tmp_path / "paper.csv")))
    assert len(rows) == 2 * 2 * 2  # motions x splits x methods
    assert all(r["status"] == "ok" and r["certified"] == "True" for r in rows)
    table = (tmp_path / "paper.md").read_text()
    assert "| GShape | PLYDS |" in table and "test_mse" in table
    assert (tmp_path / "paper_test_mse.png").stat().st_size > 5000
    # splits are by whole demonstrations: train and test never share one
    assert all(int(r["n_train"]) % 1000 == 0 for r in rows)


def test_quick_ds_opt_protocol_with_rollout_metrics(lasa_benchmark, tmp_path):
    assert lasa_benchmark.main(["ds-opt", "--quick", "--methods", "PLYDS",
                                "--motions", "Sine", "--out", str(tmp_path),
                                "--no-progress"]) == 0
    (row,) = csv.DictReader(open(tmp_path / "ds-opt.csv"))
    for key in ("test_rmse", "test_e_dot", "test_dtw", "test_rdtw", "test_rollout_mse",
                "test_sea", "test_stability_rate"):
        assert float(row[key]) >= 0
    assert float(row["test_stability_rate"]) == 1.0


def test_quick_ablation_shows_the_unconstrained_fit_is_not_stable(lasa_benchmark, tmp_path):
    assert lasa_benchmark.main(["ablation", "--quick", "--motions", "Angle",
                                "--out", str(tmp_path), "--no-progress"]) == 0
    rows = {r["method"]: r for r in csv.DictReader(open(tmp_path / "ablation.csv"))}
    assert float(rows["PLYDS (alpha=5)"]["test_stability_rate"]) == 1.0
    assert float(rows["least squares (alpha=5)"]["test_stability_rate"]) < 1.0
    assert (tmp_path / "ablation_Angle_streamlines.png").exists()


def test_unknown_experiment_is_rejected(lasa_benchmark):
    with pytest.raises(SystemExit):
        lasa_benchmark.main(["everything"])


def test_first_split_resumes_with_the_protocol_split_numbers(lasa_benchmark):
    import argparse

    def jobs(first):
        args = argparse.Namespace(experiment="paper", quick=True, select="fixed",
                                  grid_methods=[], methods=["LPV-DS"], motions=["Angle"],
                                  n_splits=3, first_split=first)
        return lasa_benchmark.plan(args)

    full, resumed = jobs(0)[0], jobs(1)[0]
    assert list(resumed["splits"]) == [1, 2] and list(full["splits"]) == [0, 1, 2]
    for k, (train, test) in resumed["splits"].items():
        np.testing.assert_array_equal(train, full["splits"][k][0])
        np.testing.assert_array_equal(test, full["splits"][k][1])
    with pytest.raises(ValueError, match="has 3 splits"):
        jobs(3)


def test_a_stopped_run_resumes_from_its_checkpoint(lasa_benchmark, tmp_path, monkeypatch):
    # jobs stand in for fits; the first run stops in its second job
    ran = []

    def evaluate(experiment, method, estimator, motion_name, splits, **kwargs):
        if motion_name == "Sine" and not ran.count("stop"):
            ran.append("stop")
            raise KeyboardInterrupt
        ran.append(motion_name)
        return [{"experiment": experiment, "method": method, "motion": motion_name,
                 "split": k, "status": "ok", "certified": "True", "test_mse": 1.0 + k,
                 "test_rdtw": 0.1, "test_rollout_mse": 2.0, "test_final_error": 0.0,
                 "fit_time": 0.5} for k in splits]

    monkeypatch.setattr(lasa_benchmark, "evaluate", evaluate)
    args = ["paper", "--quick", "--methods", "LPV-DS", "--motions", "Angle", "Sine",
            "--out", str(tmp_path), "--no-progress"]
    with pytest.raises(KeyboardInterrupt):
        lasa_benchmark.main(args)
    checkpoint = tmp_path / "paper.checkpoint.jsonl"
    assert ran == ["Angle", "stop"] and checkpoint.exists()
    assert lasa_benchmark.main(args + ["--resume"]) == 0
    assert ran == ["Angle", "stop", "Sine"]  # Angle was not run again
    rows = list(csv.DictReader(open(tmp_path / "paper.csv")))
    assert sorted((r["motion"], r["split"]) for r in rows) == [
        ("Angle", "0"), ("Angle", "1"), ("Sine", "0"), ("Sine", "1")]
    assert not checkpoint.exists()


def test_dask_backend_runs_the_same_jobs(lasa_benchmark, tmp_path):
    pytest.importorskip("dask.distributed")
    assert lasa_benchmark.main(["paper", "--quick", "--methods", "PLYDS",
                                "--motions", "Sine", "--backend", "dask", "--n-jobs", "1",
                                "--out", str(tmp_path), "--no-progress"]) == 0
    rows = list(csv.DictReader(open(tmp_path / "paper.csv")))
    assert len(rows) == 2 and all(r["certified"] == "True" for r in rows)


def test_nested_grid_search_selects_inside_the_training_demos(lasa_benchmark, tmp_path):
    assert lasa_benchmark.main(["paper", "--quick", "--methods", "PLYDS-CV", "LPV-DS",
                                "--select", "grid", "--motions", "Sine", "--n-splits", "1",
                                "--out", str(tmp_path), "--no-progress"]) == 0
    rows = list(csv.DictReader(open(tmp_path / "paper.csv")))
    assert {r["method"] for r in rows} == {"PLYDS-CV", "LPV-DS"}
    assert all(r["status"] == "ok" and r["certified"] == "True" for r in rows)
    # rollouts from the held-out starts are scored in every experiment
    assert all(0 < float(r["test_rdtw"]) < 1 for r in rows)
    assert "geo-mean ratio to LPV-DS on test_mse" in (tmp_path / "paper.md").read_text()


def test_quick_manipulation_protocol_runs_policies_on_the_arm(lasa_benchmark, tmp_path):
    pytest.importorskip("pybullet")
    import benchmarks.manipulation

    assert benchmarks.manipulation.main(
        ["--quick", "--tasks", "pick_and_place", "--methods", "PLYDS", "LPV-DS",
         "--out", str(tmp_path), "--no-plot"]) == 0
    rows = list(csv.DictReader(open(tmp_path / "manipulation.csv")))
    assert {r["method"] for r in rows} == {"PLYDS", "LPV-DS"}
    assert all(r["status"] == "ok" and r["certified"] == "True" for r in rows)
    from plyds_sklearn.datasets import make_manipulation_demos

    extent = float(np.ptp(make_manipulation_demos(
        "pick_and_place", n_demos=6, n_samples=100, random_state=0).data, axis=0).max())
    for row in rows:  # the arm ran each policy, plain and pushed
        assert 0.0 <= float(row["arm_reached"]) <= 1.0
        assert float(row["arm_final_error_mm"]) >= 0.0
        assert float(row["pushed_max_final_error_mm"]) >= 0.0
        # the paper's Table 1 metric, in the plain rollout and on the arm
        assert float(row["test_rollout_mse"]) > 0 and float(row["arm_rollout_mse"]) > 0
        # the worst held-out rollout's final distance, at least the mean's
        assert (float(row["test_worst_final_pct"]) * extent / 100
                >= float(row["test_rollout_final"]) * (1 - 1e-9))
    table = (tmp_path / "manipulation.md").read_text()
    assert "| pick_and_place | PLYDS |" in table and "Table 1 on the arm" in table


def test_quick_safety_benchmark_keeps_every_rollout_safe(lasa_benchmark, tmp_path, capsys):
    import benchmarks.safety

    assert benchmarks.safety.main(["--quick", "--methods", "PLYDS", "LPV-DS",
                                   "--out", str(tmp_path)]) == 0
    rows = list(csv.DictReader(open(tmp_path / "safety.csv")))
    assert {r["method"] for r in rows} == {"PLYDS", "LPV-DS"}
    for row in rows:
        assert float(row["safe"]) == 1.0 and float(row["min_clearance"]) >= 0
        assert 0.0 <= float(row["reached"]) <= 1.0
        assert float(row["step_extra_near_us"]) > 0
    assert "| **all** | PLYDS |" in capsys.readouterr().out


def test_quick_speed_benchmark_prints_every_figure(lasa_benchmark, capsys):
    import benchmarks.bench_speed

    rows = benchmarks.bench_speed.main(["--quick"])
    assert rows and all(r["verified"] and r["ratio"] > 0 for r in rows)
    assert all(r["solve"] > 0 and r["factor"] > 0 for r in rows)  # the profile saw the stages
    out = capsys.readouterr().out
    # the search (default grid, one prior setting, certified folds) against LPV-DS,
    # and what comparing the prior settings costs
    for search in ("PolynomialDSRegressorCV() on", "one prior setting on",
                   "PolynomialDSRegressorCV(fold_fits='certified') on"):
        assert search in out
    assert re.search(r"by rollouts costs -?\d+\.\d+ LPV-DS fits", out)
    assert "rollout 1000 starts x 100 steps" in out
    # the control loop's one-state path against predict, per policy
    assert len(re.findall(r"velocity_function +\d+\.\d+ us  predict +\d+\.\d+ us", out)) == 3
    # the compiled C export, or why not
    assert (len(re.findall(r" C +\d+\.\d+ ns  velocity_function", out)) == 3
            or "no C compiler (cc): skipped" in out)
    assert re.search(r"Sine +warm +\d+\.\d+ s \(\d+ solves?\)  cold", out)
