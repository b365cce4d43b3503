"""Algorithm 2 and ``vo-gym tune``: the paper's published optima."""

import json

import numpy as np
import pytest

from vo_gym import RobotConfig
from vo_gym.app.cli import main
from vo_gym.core.algorithm2 import algorithm2, lambda_grid


def test_lambda_grid():
    np.testing.assert_array_equal(lambda_grid(0.1), np.round(np.arange(11) * 0.1, 3))
    g = lambda_grid(0.005)
    assert len(g) == 201 and g[0] == 0.0 and g[-1] == 1.0 and 0.48 in g
    for bad, match in ((0, "resolution"), (-0.1, "resolution"), (2.0, "resolution"), (np.nan, "resolution")):
        with pytest.raises(ValueError, match=match):
            lambda_grid(bad)


@pytest.mark.parametrize(
    "diameter, margin, step, paper",
    [(0.3, 0.113, 0.1, 0.48), (0.4, 0.4, 0.2, 0.78)],
)
def test_the_papers_published_optima(diameter, margin, step, paper):
    g = algorithm2(RobotConfig(diameter=diameter, step=step, margin=margin), resolution=0.005)
    assert abs(g.lam - paper) <= 0.05
    s = g.summary()
    assert s["reached"] and s["fitness"] == pytest.approx(np.min(g.rollout.fitness))


def test_the_first_robot_runs_along_the_margin():
    # "the robot travels through the safety margin boundary" (Figure A6(e))
    g = algorithm2(RobotConfig(0.3, 0.1, 0.113), resolution=0.005)
    assert abs(g.summary()["min_safe"]) < 0.01


def test_tune_json(capsys):
    assert main(["tune", "--diameter", "0.3", "--margin", "0.113", "--step", "0.1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("lambda", "fitness", "alphapath", "d", "min_safe", "reached"):
        assert key in out
    g = algorithm2(RobotConfig(0.3, 0.1, 0.113), resolution=0.01)
    assert out["lambda"] == g.lam and out["fitness"] == pytest.approx(g.fitness, abs=0)
    assert out["reached"] is True


def test_tune_text_and_plot(tmp_path, capsys):
    png = tmp_path / "a6.png"
    rc = main(["tune", "--diameter", "0.4", "--margin", "0.4", "--step", "0.2", "--resolution", "0.02",
               "--plot", str(png)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "lambda*" in text and "F*" in text and "min safe" in text
    import matplotlib.image as mpimg

    img = mpimg.imread(png)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 600


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--diameter", "0", "--margin", "0.1", "--step", "0.1"], "diameter"),
        (["--diameter", "0.3", "--margin", "-1", "--step", "0.1"], "margin"),
        (["--diameter", "0.3", "--margin", "0.1", "--step", "nan"], "step"),
        (["--diameter", "0.3", "--margin", "0.1", "--step", "0.1", "--resolution", "0"], "resolution"),
        (["--diameter", "0.3", "--margin", "0.1", "--step", "0.1", "--scenario", "nowhere"], "scenario"),
    ],
)
def test_tune_bad_arguments(argv, match, capsys):
    assert main(["tune", *argv]) == 2
    assert match in capsys.readouterr().err
