"""The chapter-2 demos, GL-free: what they pose at each moment (built-in content and book data)."""

import importlib
import importlib.util

import numpy as np
import pytest

from kinema import demos
from kinema.math import mat4
from kinema.paths import TIMEDANIM_KEYS

from conftest import shared_path

NAMES = ["timedanim", "timedmovement", "route", "cinematic"]


def _have_x_reader() -> bool:
    if importlib.util.find_spec("kinema.io.x") is None:
        return False
    return hasattr(importlib.import_module("kinema.io.x"), "read")


@pytest.fixture
def builtin(monkeypatch):
    monkeypatch.delenv("KINEMA_BOOK_DATA", raising=False)


def _forward(world):
    """World direction of the robot's model forward axis (+X)."""
    return np.asarray(world)[..., 0, :3]


@pytest.mark.parametrize("name", NAMES)
def test_registered_and_headless(builtin, name):
    cls = demos.get(name)
    assert cls.chapter == 2 and cls.name == name
    d = cls(None)
    assert d.source.startswith("built-in")
    frames = demos.run_headless(d, 1.0, 15)
    assert len(frames.times) == 15 and frames.data
    snap = d.snapshot(0.5)
    assert snap.drawables and np.all(np.isfinite(snap.camera.view()))
    for v in frames.data.values():
        assert np.all(np.isfinite(v.astype(float)))
    # The book's cameras look at their target: it projects to the middle of the screen, in front.
    for t in (0.0, 0.5, 0.9):
        cam = d.snapshot(t).camera
        clip = np.r_[cam.target, 1.0] @ cam.view() @ cam.projection(4 / 3)
        assert clip[3] > 0
        np.testing.assert_allclose(clip[:2] / clip[3], 0, atol=1e-9)


def test_timedanim_poses_are_the_keys(builtin):
    d = demos.get("timedanim")(None)
    np.testing.assert_allclose(d.poses(0.2)["robot"], TIMEDANIM_KEYS.at(200), atol=1e-12)
    np.testing.assert_allclose(d.poses(1.2 + 0.6)["robot"], TIMEDANIM_KEYS.at(600), atol=1e-12)  # loops
    frames = demos.run_headless(d, 1.2, 10, keys_at={0.55: "r"})
    det = frames.data["det"]
    assert det[:6].min() < 0.9  # element-wise lerp shrinks the robot between keys ...
    np.testing.assert_allclose(det[6:], 1.0, atol=3e-5)  # ... the rigid option does not


def test_route_demo_constant_speed_and_facing(builtin):
    d = demos.get("route")(None)
    route = d.robot_route
    t = np.arange(0, d.LAP, 1 / 30)
    frames = demos.run_headless(d, d.LAP, 30)
    pos = frames.data["position"]
    np.testing.assert_allclose(pos, route.position(t * d.speed), atol=1e-9)
    step = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert step.max() / step.min() - 1 < 0.01  # equal time, equal distance (arc-length travel)
    # The robot looks where it goes: its +X axis follows the route's direction of travel.
    fw = _forward(frames.data["robot"])
    np.testing.assert_allclose(fw, route.direction(t * d.speed), atol=0.02)
    # Rigid: a rotation about +Y and a translation only.
    r = frames.data["robot"][:, :3, :3]
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)
    np.testing.assert_allclose(r[:, 1], np.tile([0, 1, 0], (len(r), 1)), atol=1e-12)


def test_route_demo_book_mapping_varies_speed(builtin):
    d = demos.get("route")(None)
    d.on_key("m")
    assert d.robot_route.mapping == "book"
    pos = np.stack([d.poses(t)["position"] for t in np.arange(0, d.LAP, 1 / 30)])
    step = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert step.max() / step.min() - 1 > 0.01


def test_timedmovement_robots_on_paths_facing_travel(builtin):
    d = demos.get("timedmovement")(None)
    t = np.arange(0.0, 6.0, 1 / 30)
    w = np.stack([d.poses(x)["robots"] for x in t])  # (T, 3, 4, 4)
    for i, p in enumerate(d.paths):
        pos = w[:, i, 3, :3]
        s = np.linspace(0, 1, 4001)
        dist = np.linalg.norm(pos[:, None, :] - p.point(s)[None], axis=-1).min(axis=1)
        assert dist.max() < 0.1  # on the path (to the sampling of s)
        move = np.diff(pos, axis=0)
        moving = np.linalg.norm(move, axis=1) > 1.0  # skip the turn-around frames
        fw = _forward(w[1:, i])
        unit = move / np.linalg.norm(move, axis=1, keepdims=True)
        assert np.all(np.einsum("ij,ij->i", fw[moving], unit[moving]) > 0.99)


def test_timedmovement_book_loop(builtin):
    d = demos.get("timedmovement")(None)
    d.on_key("l")
    d.on_key("m")
    assert not d.bounce and d.mapping == "book"
    p = d.paths[1]
    period = round(p.book_length / d.SPEED * 1000.0)
    for ms in (0, period // 2, period, period + 1):
        s = (ms % (period + 1)) / period  # the book's (now mod (P+1)) / P
        np.testing.assert_allclose(d.poses(ms / 1000.0)["robots"][1, 3, :3], p.point(s), atol=1e-9)


def test_cinematic_camera_looks_at_the_robot(builtin):
    d = demos.get("cinematic")(None)
    eye_route = d.cinematic.eye_route
    for t in np.linspace(0, d.LAP, 13):
        p = d.poses(t)
        np.testing.assert_allclose(p["eye"], eye_route.position_at_time(t, d.cinematic.eye_speed), atol=1e-9)
        robot = p["robot"][3, :3]
        np.testing.assert_allclose(p["target"], robot, atol=1e-6)  # Target route == Robot route, same lap
        snap = d.snapshot(t)
        clip = np.append(robot, 1.0) @ snap.camera.view() @ snap.camera.projection(4 / 3)
        ndc = clip[:3] / clip[3]
        assert clip[3] > 0 and np.all(np.abs(ndc[:2]) < 1e-6)  # in the middle of the picture


def test_demos_on_book_data():
    """With Chap02/Data: robot.x, ground.x and route.x (skips without the book data or the .X reader)."""
    data = shared_path("book", "cd")
    shared_path("book", "cd", "Chap02", "Data", "route.x")
    if not _have_x_reader():
        pytest.skip("needs the .X reader (kinema.io.x)")
    d = demos.get("cinematic")(data)
    assert d.source.startswith("book data"), d.source
    assert "route.x" in d.source
    assert [r.name for r in d.routes] == ["Robot", "Camera", "Target"]
    assert d.routes.book_head.name == "Target"  # the book's parser prepends
    p = d.poses(0.0)
    np.testing.assert_allclose(p["robot"][3, :3], (0, 10, 0), atol=1e-9)
    np.testing.assert_allclose(p["eye"], (0, 80, 300), atol=1e-6)
    np.testing.assert_allclose(_forward(d.poses(0.5)["robot"]), (0, 0, 1), atol=1e-9)  # first path heads +Z
    assert len(d.snapshot(1.0).drawables) == len(d.stage.robot.meshes) + len(d.stage.ground.meshes) >= 11
    r = demos.get("route")(data)
    frames = demos.run_headless(r, 2.0, 15)
    assert np.all(np.isfinite(frames.data["robot"]))


def test_cinematic_camera_looks_at_its_target(builtin):
    """D3DXMatrixLookAtLH, checked by what it must do: the eye goes to the origin, the target onto
    +Z at its distance, and world up stays in the view's upper y-z half-plane."""
    d = demos.get("cinematic")(None)
    for t in (0.0, 3.0, 7.5):
        cam = d.cinematic.camera(t)
        v = cam.view()
        np.testing.assert_allclose(np.r_[cam.eye, 1.0] @ v, (0, 0, 0, 1), atol=1e-9)
        dist = float(np.linalg.norm(np.asarray(cam.target) - cam.eye))
        np.testing.assert_allclose(np.r_[cam.target, 1.0] @ v, (0, 0, dist, 1), atol=1e-6 * max(1.0, dist))
        up = np.r_[0.0, 1.0, 0.0, 0.0] @ v
        assert abs(up[0]) < 1e-9 and up[1] > 0
        np.testing.assert_allclose(v[:3, :3] @ v[:3, :3].T, np.eye(3), atol=1e-12)
