"""``firmopt hands`` (list / show) and rendering with its matplotlib fallback."""

import argparse

import matplotlib.image
import pytest

import firmopt.robots as robots
from firmopt.robots import cli, render


def _run(*argv):
    parser = argparse.ArgumentParser(prog="firmopt hands")
    cli.add_arguments(parser)
    return cli.run(parser.parse_args(list(argv)))


def test_list(capsys):
    assert _run() == 0 and _run("list") == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:2] == ["hand", "actuated/joints"]
    rows = {line.split()[0]: line.split() for line in out[1:5]}
    assert set(rows) == set(robots.available_hands())
    assert rows["realhand_l6"][1] == "6/11" and rows["shadow"][1] == "20/24"
    assert rows["shadow"][2] == "index,middle,ring,little,thumb"


@pytest.mark.parametrize("q", ["open", "closed"])
def test_show_writes_a_png(tmp_path, capsys, q):
    out = tmp_path / f"leap_{q}.png"
    assert _run("show", "leap", "--q", q, "--out", str(out), "--width", "320", "--height", "240") == 0
    image = matplotlib.image.imread(out)
    assert image.shape[:2] == (240, 320) and image[..., :3].std() > 0.01  # not a blank picture
    assert str(out) in capsys.readouterr().out


def test_matplotlib_drawing(tmp_path):
    hand = robots.load("realhand_l6")
    result = render.render(hand, hand.q_closed, tmp_path / "rh.png", width=300, height=200, backend="matplotlib")
    assert result.backend == "matplotlib" and result.note == ""
    assert matplotlib.image.imread(result.path).shape[:2] == (200, 300)


def test_degrades_without_gl(tmp_path, monkeypatch, capsys):
    """No GL backend: 'auto' falls back to matplotlib and says why; 'mujoco' is a clear error."""
    monkeypatch.setenv("MUJOCO_GL", "no_such_backend")  # the renderer process cannot get a GL context
    hand = robots.load("allegro")
    result = render.render(hand, None, tmp_path / "a.png", width=200, height=150)
    assert result.backend == "matplotlib" and "no_such_backend" in result.note and result.path.exists()
    with pytest.raises(RuntimeError, match="unavailable: .*no_such_backend"):
        render.render(hand, None, tmp_path / "b.png", backend="mujoco")
    assert _run("show", "allegro", "--out", str(tmp_path / "c.png"), "--backend", "mujoco") == 2
    assert capsys.readouterr().err.strip().count("\n") == 0


@pytest.mark.parametrize(
    "argv,message",
    [
        (("show", "allegro_left"), "available hands: allegro, leap, realhand_l6, shadow"),
        (("show", "allegro", "--q", "1,2"), "must have length 16"),
        (("show", "allegro", "--q", "half"), "--q must be 'open', 'closed'"),
        (("show", "realhand_l6", "--q", "0,0,0,0,0,9"), "outside its limits"),
        (("show", "allegro", "--out", "hand.jpg"), "must be a .png"),
    ],
)
def test_bad_input_is_one_clear_line(capsys, argv, message):
    assert _run(*argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
