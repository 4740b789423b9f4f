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
