import re

import pytest

from plyds_sklearn._cli import main


def test_demo_prints_figures_and_writes_png(tmp_path, capsys):
    out = tmp_path / "demo.png"
    assert main(["demo", "--quick", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for expected in ("fit time", "train velocity MSE", "test velocity MSE", "test rollouts",
                     "certificate        VERIFIED"):
        assert expected in text
    assert out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fit_any_motion_without_plot(capsys):
    assert main(["fit", "--motion", "GShape", "--alpha", "2", "--no-plot"]) == 0
    assert "motion GShape" in capsys.readouterr().out


def test_unknown_motion_is_a_usage_error(capsys):
    assert main(["fit", "--motion", "Circle", "--no-plot"]) == 2
    assert "valid names are" in capsys.readouterr().err


def test_bad_n_train(capsys):
    assert main(["fit", "--n-train", "7", "--no-plot"]) == 2
    assert "--n-train" in capsys.readouterr().err


def test_no_command_shows_usage():
    with pytest.raises(SystemExit):
        main([])


def test_simulate_runs_the_policy_on_the_arm(tmp_path, capsys):
    pytest.importorskip("pybullet")
    out, model, frames = tmp_path / "sim.png", tmp_path / "model.pkl", tmp_path / "frames"
    assert main(["simulate", "--motion", "Sine", "--n-train", "5", "--n-steps", "1920",
                 "--push", "--out", str(out), "--save-model", str(model),
                 "--frames", str(frames)]) == 0
    text = capsys.readouterr().out
    assert text.count("recovered") == 2 and "reached the target (1 cm) in 2 of 2" in text
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(list(frames.glob("frame_*.png"))) == 12
    # the saved policy is loaded instead of refitted
    assert main(["simulate", "--motion", "Sine", "--n-train", "5", "--n-steps", "1920",
                 "--model", str(model), "--no-plot"]) == 0
    assert "loaded PolynomialDSRegressor" in capsys.readouterr().out


def test_simulate_avoids_an_obstacle(capsys):
    pytest.importorskip("pybullet")
    assert main(["simulate", "--motion", "Sine", "--n-train", "5", "--n-steps", "1920",
                 "--obstacle", "-35.6", "-6.2", "4", "--no-plot"]) == 0
    text = capsys.readouterr().out
    assert "avoided by a SafetyFilter" in text and text.count("closest to the obstacle") == 2
    clearances = [float(line.split("surface ")[1].split(" mm")[0])
                  for line in text.splitlines() if "surface" in line]
    assert min(clearances) >= 0


@pytest.mark.parametrize("numbers, message", [
    (["1", "2"], "takes 2 centre coordinates and a radius"),
    (["1", "2", "-3"], "radius must be a positive"),
    (["0", "0", "4"], "target .*lies inside"),
])
def test_simulate_rejects_bad_obstacles(capsys, numbers, message):
    assert main(["simulate", "--motion", "Sine", "--n-train", "5", "--no-plot",
                 "--obstacle", *numbers]) == 2
    assert re.search(message, capsys.readouterr().err)


def test_simulate_unknown_motion(capsys):
    assert main(["simulate", "--motion", "Juggling", "--no-plot"]) == 2
    assert "pick_and_place" in capsys.readouterr().err


def test_simulate_rejects_a_rollout_without_steps(capsys):
    assert main(["simulate", "--motion", "Sine", "--n-steps", "-1", "--no-plot"]) == 2
    assert "--n-steps must be at least 1" in capsys.readouterr().err


class ProportionalPose:
    """A stand-in pose policy (picklable): ``v = -(p - p*)``, ``W = log(q* conj(q))``."""

    n_features_in_ = 7
    max_demo_speed_ = 150.0
    max_demo_angular_speed_ = 0.6

    def __init__(self, attractor):
        self.attractor_ = attractor

    def predict(self, X):
        import numpy as np

        from plyds_sklearn.orientation._quaternion import (
            quaternion_conjugate,
            quaternion_log,
            quaternion_multiply,
        )

        X = np.atleast_2d(X)
        W = quaternion_log(quaternion_multiply(self.attractor_[3:],
                                               quaternion_conjugate(X[:, 3:])))
        return np.hstack([self.attractor_[:3] - X[:, :3], W])


def _pose_lines(text):
    # (mm, degrees) of each "demo i: final error ... mm, ... degrees" line
    found = re.findall(r"final error ([\d.]+) mm, ([\d.]+) degrees", text)
    return [(float(mm), float(degrees)) for mm, degrees in found]


def test_simulate_runs_a_pose_policy_on_the_arm(tmp_path, capsys):
    pytest.importorskip("pybullet")
    import pickle

    from plyds_sklearn.datasets import make_pose_demos

    # the data the command generates (seed 0), for the stand-in's target
    attractor = make_pose_demos("pouring", n_demos=2, random_state=0).attractor
    model, out = tmp_path / "pose.pkl", tmp_path / "pose.png"
    model.write_bytes(pickle.dumps(ProportionalPose(attractor)))
    assert main(["simulate", "--task", "pouring", "--n-demos", "2", "--n-steps", "2400",
                 "--model", str(model), "--push", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "loaded ProportionalPose" in text
    assert "(rad/s)^2 angular" in text and "recovered" in text
    assert "reached the target (1 cm and 2 degrees) in 1 of 1" in text
    (mm, degrees), = _pose_lines(text)
    assert mm < 10.0 and degrees < 2.0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_simulate_fits_a_pose_policy(capsys):
    pytest.importorskip("pybullet")
    orientation = pytest.importorskip("plyds_sklearn.orientation")
    if not hasattr(orientation, "PoseDSRegressor"):
        pytest.skip("plyds_sklearn.orientation.PoseDSRegressor is not available yet")
    assert main(["simulate", "--task", "pouring", "--n-demos", "3", "--n-train", "2",
                 "--no-plot"]) == 0
    text = capsys.readouterr().out
    assert "fitted PoseDSRegressor on 2 of 3 demonstrations of pouring" in text
    (mm, degrees), = _pose_lines(text)
    assert mm < 10.0 and degrees < 2.0


def test_simulate_pose_task_rejects_obstacles(capsys):
    pytest.importorskip("pybullet")
    assert main(["simulate", "--task", "regrasp", "--n-demos", "2", "--no-plot",
                 "--obstacle", "500", "0", "200", "10"]) == 2
    assert "not supported for the full-pose task regrasp" in capsys.readouterr().err


def test_simulate_unknown_motion_lists_the_pose_tasks(capsys):
    assert main(["simulate", "--task", "Juggling", "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert "pick_and_place" in err and "pouring, regrasp" in err


def test_simulate_pose_estimator_takes_the_method():
    pytest.importorskip("plyds_sklearn.orientation")
    from plyds_sklearn._cli import _build_parser, _make_pose_estimator

    def estimator(*options):
        args = _build_parser().parse_args(["simulate", "--task", "pouring", *options])
        return _make_pose_estimator(args)

    assert type(estimator()).__name__ == "PoseDSRegressor"
    assert estimator().position is None  # PoseDSRegressor's own default
    assert type(estimator("--method", "seds").position).__name__ == "SEDSRegressor"
    assert estimator("--alpha", "2").position.alpha == 2
