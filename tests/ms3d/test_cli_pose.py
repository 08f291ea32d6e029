"""``kinema pose``: JSON frame matrices, --vertices, tick/time, errors (exit 2, one line)."""

import json

import numpy as np
import pytest

import kinema
from kinema.anim import SceneAnimator
from kinema.cli import main

from conftest import shared_path

from .test_ms3d import TRI, build


@pytest.fixture
def ms3d_file(tmp_path):
    verts = [((1, 0, 0), 0), ((0, 1, 0), 0), ((0, 0, 1), -1)]
    joints = [("root", "", (0, 0, 0), (0, 1, 0), [(1 / 24, (0, 0, 0)), (11 / 24, (0, 0, np.pi / 2))], [])]
    p = tmp_path / "tri.ms3d"
    p.write_bytes(build(verts, [TRI], joints=joints))
    return p


def test_json_and_vertices(ms3d_file, tmp_path, capsys):
    out = tmp_path / "v.npy"
    assert main(["pose", str(ms3d_file), "--tick", "5", "--json", "--vertices", str(out)]) == 0
    frames = json.loads(capsys.readouterr().out)["frames"]
    an = SceneAnimator(kinema.load(ms3d_file), dtype=np.float64)
    pose = an.evaluate_ticks(5)
    np.testing.assert_allclose(np.reshape(frames["root"], (4, 4)), pose.model[0], atol=1e-12)
    # half way through a 90° turn about MilkShape's z: the LH rotation is RotationZ(45°)
    m = np.reshape(frames["root"], (4, 4))
    np.testing.assert_allclose(m[0, :2], [np.cos(np.pi / 4), np.sin(np.pi / 4)], atol=1e-6)
    v = np.load(out)
    assert v.shape == (3, 3) and v.dtype == np.float64
    np.testing.assert_allclose(v, an.posed_vertices(pose), atol=1e-12)
    np.testing.assert_allclose(v[2], [0, 0, -1], atol=1e-12)  # the unboned vertex stays put


def test_time_seconds_and_table(ms3d_file, capsys):
    assert main(["pose", str(ms3d_file), "--time", str(5 / 24)]) == 0
    text = capsys.readouterr().out
    assert "at tick 5" in text and "root" in text


def test_errors_are_one_line_exit_2(ms3d_file, tmp_path, capsys):
    assert main(["pose", str(ms3d_file), "--tick", "1", "--set", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no animation set" in err
    bad = tmp_path / "bad.ms3d"
    bad.write_bytes(ms3d_file.read_bytes()[:40])
    assert main(["pose", str(bad), "--tick", "1"]) == 2
    assert "truncated" in capsys.readouterr().err
    assert main(["pose", str(ms3d_file), "--tick", "1", "--vertices", str(tmp_path / "x.txt")]) == 2
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(["pose", str(ms3d_file)])
    assert e.value.code == 2


@pytest.mark.shared
def test_tiny_looping_bound_through_the_cli(capsys):
    tiny = shared_path("book", "cd", "Chap05", "Data", "tiny.x")
    assert main(["pose", str(tiny), "--time", "6", "--json"]) == 0  # 6000 ticks at the default 1000/s
    frames = json.loads(capsys.readouterr().out)["frames"]
    an = SceneAnimator(kinema.load(tiny), dtype=np.float64)
    ref = an.evaluate_ticks(1039).model
    for name in ("Bip01", "Bip01_R_Hand", "body"):
        np.testing.assert_allclose(np.reshape(frames[name], (4, 4)), ref[an.skeleton.find(name)], atol=1e-9)
