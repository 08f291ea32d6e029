"""Pixels against numbers computed independently: projection, winding, textures, lighting, blending."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinema.math import mat4
from kinema.scene import Camera, Drawable, Material, Mesh, Snapshot

BG = (0.0, 0.0, 0.0)
W, H = 160, 120


def quad(x0, y0, x1, y1, z=0.0, *, material=None, uvs=True, colors=None) -> Mesh:
    """A quad in the plane z, facing -Z (clockwise TL, TR, BR, BL as seen from a camera at -Z)."""
    p = np.array([[x0, y1, z], [x1, y1, z], [x1, y0, z], [x0, y0, z]], float)
    n = np.tile([0.0, 0.0, -1.0], (4, 1))
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) if uvs else None
    return Mesh("quad", p, [4], [0, 1, 2, 3], None, [material or Material()], normals=n, uvs=uv, colors=colors)


def front_camera(dist=4.0, fov=math.pi / 4) -> Camera:
    return Camera(eye=np.array([0.0, 0.0, -dist]), target=np.zeros(3), fov_y=fov, near=0.5, far=50.0)


def project(points, cam: Camera, size=(W, H)) -> np.ndarray:
    """D3D projection of world points to continuous pixel coordinates (x right, y down)."""
    w, h = size
    m = cam.view() @ cam.projection(w / h)
    c = np.concatenate([points, np.ones((len(points), 1))], axis=1) @ m
    ndc = c[:, :2] / c[:, 3:4]
    return np.stack([(ndc[:, 0] + 1) / 2 * w, (1 - ndc[:, 1]) / 2 * h], axis=1)


def _cross2(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points (monotone chain)."""
    pts = sorted(map(tuple, points))

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and _cross2(np.subtract(out[-1], out[-2]), np.subtract(p, out[-2])) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def signed_distance(poly: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Distance of points ``q`` to the convex polygon's boundary, negative inside."""
    d_edge = []
    inside = np.ones(len(q), bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        e = b - a
        t = np.clip(((q - a) @ e) / (e @ e), 0, 1)
        d_edge.append(np.linalg.norm(q - (a + t[:, None] * e), axis=1))
        inside &= (e[0] * (q[:, 1] - a[1]) - e[1] * (q[:, 0] - a[0])) >= 0
    d = np.min(d_edge, axis=0)
    return np.where(inside, -d, d)


def nonbg(img, bg=BG) -> np.ndarray:
    return np.any(np.abs(img.astype(int) - np.round(np.array(bg) * 255).astype(int)) > 8, axis=2)


def cube(size=1.0) -> Mesh:
    h = size / 2
    v = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)], float)
    faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    # orient every face clockwise seen from outside (front) in left-handed space
    fixed = []
    for f in faces:
        p = v[f]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        fixed.append(f if np.dot(n, p.mean(0)) > 0 else f[::-1])
    return Mesh("cube", v, [4] * 6, np.concatenate(fixed), None, [Material(diffuse=(1, 1, 1, 1))])


@pytest.mark.parametrize("eye", [(2.2, 1.6, -3.0), (-1.3, -2.0, -2.4), (0.0, 0.0, -3.0)])
def test_unit_cube_covers_the_projected_region(make_renderer, eye):
    r = make_renderer((W, H), lighting=False)
    cam = Camera(eye=np.array(eye), target=np.zeros(3), fov_y=math.radians(50), near=0.5, far=20)
    img = r.render_image(Snapshot([Drawable(cube())], cam, background=BG))
    mask = nonbg(img)
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    poly = hull(project(corners, cam))
    yy, xx = np.mgrid[0:H, 0:W]
    centres = np.stack([xx.ravel() + 0.5, yy.ravel() + 0.5], axis=1)
    sd = signed_distance(poly, centres).reshape(H, W)
    wrong = mask != (sd < 0)
    assert mask.sum() > 500
    # Every disagreement is a pixel whose centre lies within 1 pixel of the analytic silhouette edge.
    assert np.all(np.abs(sd[wrong]) <= 1.0), np.abs(sd[wrong]).max()


def test_clockwise_triangle_faces_the_camera_and_axes_are_left_handed(make_renderer):
    r = make_renderer((W, H), lighting=False)
    red = Material(diffuse=(1, 0, 0, 1))
    # Upper right of the world (+X, +Y), wound clockwise as seen from the camera at -Z: front face.
    cw = Mesh("cw", [[0.2, 1.2, 0], [1.2, 1.2, 0], [1.2, 0.2, 0]], [3], [0, 1, 2], None, [red])
    # The same triangle mirrored to the left and wound counter-clockwise: a back face, culled.
    ccw = Mesh("ccw", [[-0.2, 1.2, 0], [-1.2, 1.2, 0], [-1.2, 0.2, 0]], [3], [0, 1, 2], None, [red])
    img = r.render_image(Snapshot([Drawable(cw), Drawable(ccw)], front_camera(), background=BG))
    mask = nonbg(img)
    ys, xs = np.nonzero(mask)
    assert len(xs) > 100
    assert xs.min() >= W // 2 and ys.max() < H // 2  # +X is right and +Y is up on screen
    assert not mask[:, : W // 2].any()               # the counter-clockwise copy is culled
    expected = project(np.array([[0.2, 1.2, 0], [1.2, 1.2, 0], [1.2, 0.2, 0]]), front_camera())
    assert abs(xs.min() - expected[:, 0].min()) <= 1 and abs(ys.max() + 1 - expected[:, 1].max()) <= 1


def quadrant_texture(n=64):
    img = np.zeros((n, n, 4), np.uint8)
    img[..., 3] = 255
    h = n // 2
    img[:h, :h, :3] = (255, 0, 0)       # top left: red
    img[:h, h:, :3] = (0, 255, 0)       # top right: green
    img[h:, :h, :3] = (0, 0, 255)       # bottom left: blue
    img[h:, h:, :3] = (255, 255, 255)   # bottom right: white
    return img


def check_quadrants(img, cam):
    pts = project(np.array([[-0.5, 0.5, 0], [0.5, -0.5, 0]]), cam)
    (x0, y0), (x1, y1) = pts
    at = lambda fx, fy: img[int(y0 + fy * (y1 - y0)), int(x0 + fx * (x1 - x0))]  # noqa: E731
    np.testing.assert_allclose(at(0.25, 0.25), (255, 0, 0), atol=2)
    np.testing.assert_allclose(at(0.75, 0.25), (0, 255, 0), atol=2)
    np.testing.assert_allclose(at(0.25, 0.75), (0, 0, 255), atol=2)
    np.testing.assert_allclose(at(0.75, 0.75), (255, 255, 255), atol=2)


def test_textured_quad_shows_known_colours(make_renderer):
    r = make_renderer((W, H), lighting=False)
    mat = Material(diffuse=(1, 1, 1, 1), texture="q.png", image=quadrant_texture())
    cam = front_camera(2.0)
    img = r.render_image(Snapshot([Drawable(quad(-0.5, -0.5, 0.5, 0.5, material=mat))], cam, background=BG))
    check_quadrants(img, cam)


@pytest.mark.parametrize("suffix", [".bmp", ".png", ".tga", ".jpg"])
def test_texture_files_named_by_materials(make_renderer, tmp_path, suffix):
    from PIL import Image

    img = quadrant_texture()
    Image.fromarray(img[..., :3]).save(tmp_path / f"Quad_Tex{suffix}", quality=100)
    r = make_renderer((W, H), lighting=False)
    r.textures.search_dirs = [tmp_path]
    # Name as a Windows exporter writes it: a relative folder and other letter case.
    mat = Material(diffuse=(1, 1, 1, 1), texture=f"..\\textures\\quad_tex{suffix.upper()}")
    cam = front_camera(2.0)
    out = r.render_image(Snapshot([Drawable(quad(-0.5, -0.5, 0.5, 0.5, material=mat))], cam, background=BG))
    check_quadrants(out, cam)


@pytest.mark.parametrize("shading", ["vertex", "pixel"])
@pytest.mark.parametrize("angle_deg", [0.0, 35.0, 60.0, 89.0, 120.0])
def test_lighting_of_a_face_at_a_known_angle(make_renderer, angle_deg, shading):
    r = make_renderer((W, H), shading=shading)
    d = np.array([0.8, 0.6, 0.4])
    amb = np.array([0.1, 0.2, 0.3])
    mat = Material(diffuse=(*d, 1.0))
    a = math.radians(angle_deg)
    # The light travels at angle a to the face's inward direction (+Z); N = -Z faces the camera.
    light = np.array([math.sin(a), 0.0, math.cos(a)])
    snap = Snapshot([Drawable(quad(-2, -2, 2, 2, material=mat, uvs=False))], front_camera(), background=BG,
                    light_direction=light, ambient=tuple(amb))
    img = r.render_image(snap)
    expected = np.clip(amb * d + d * max(math.cos(a), 0.0), 0, 1) * 255
    np.testing.assert_allclose(img[H // 2, W // 2], expected, atol=2)


def test_lighting_follows_the_world_rotation_of_normals(make_renderer):
    r = make_renderer((W, H))
    d = np.array([1.0, 1.0, 1.0])
    mat = Material(diffuse=(*d, 1.0))
    rot = math.radians(40)
    world = mat4.rotation_y(rot)  # the face turns; the light stays along +Z
    snap = Snapshot([Drawable(quad(-1, -1, 1, 1, material=mat, uvs=False), world=world)], front_camera(), background=BG,
                    light_direction=np.array([0.0, 0.0, 1.0]), ambient=(0.0, 0.0, 0.0))
    img = r.render_image(snap)
    np.testing.assert_allclose(img[H // 2, W // 2], d * math.cos(rot) * 255, atol=2)


@pytest.mark.parametrize("shading", ["vertex", "pixel"])
def test_emissive_and_specular(make_renderer, shading):
    r = make_renderer((W, H), shading=shading)
    r.specular = True
    # Light from behind the face: only emissive + ambient remain.
    mat = Material(diffuse=(0.5, 0.5, 0.5, 1), emissive=(0.2, 0.1, 0.0))
    snap = Snapshot([Drawable(quad(-2, -2, 2, 2, material=mat, uvs=False))], front_camera(), background=BG,
                    light_direction=np.array([0.0, 0.0, -1.0]), ambient=(0.2, 0.2, 0.2))
    np.testing.assert_allclose(r.render_image(snap)[H // 2, W // 2], np.array([0.2 + 0.1, 0.1 + 0.1, 0.1]) * 255, atol=2)
    # Light along the view axis (N.L = 1) plus a highlight: specular * (N.H)^power with H the half
    # vector toward the eye at (0, 0, -4). Per pixel N.H = 1 at the image centre; per vertex the
    # centre lies on the diagonal TL-BR of the quad's two triangles, so it gets those corners' mean.
    spec, power = np.array([0.5, 0.25, 0.0]), 10.0
    mat = Material(diffuse=(0.25, 0.25, 0.25, 1), power=power, specular=tuple(spec))
    snap = Snapshot([Drawable(quad(-2, -2, 2, 2, material=mat, uvs=False))], front_camera(), background=BG,
                    light_direction=np.array([0.0, 0.0, 1.0]), ambient=(0.0, 0.0, 0.0))
    if shading == "pixel":
        ndh = 1.0
    else:
        v = np.array([0.0, 0.0, -4.0]) - np.array([-2.0, 2.0, 0.0])
        h = np.array([0.0, 0.0, -1.0]) + v / np.linalg.norm(v)
        ndh = -h[2] / np.linalg.norm(h)  # the same at both corners
    expected = 0.25 + spec * ndh**power
    np.testing.assert_allclose(r.render_image(snap)[H // 2, W // 2], expected * 255, atol=2)
    # D3D's default (and the book's): no specular at all.
    r.specular = False
    np.testing.assert_allclose(r.render_image(snap)[H // 2, W // 2], (0.25 * 255,) * 3, atol=2)


def test_vertex_colours_replace_the_diffuse_colour(make_renderer):
    r = make_renderer((W, H), lighting=False)
    colors = np.tile([0.2, 0.7, 0.3, 1.0], (4, 1))
    m = quad(-1, -1, 1, 1, material=Material(diffuse=(1, 0, 1, 1)), uvs=False, colors=colors)
    img = r.render_image(Snapshot([Drawable(m)], front_camera(), background=BG))
    np.testing.assert_allclose(img[H // 2, W // 2], np.array([0.2, 0.7, 0.3]) * 255, atol=2)


def test_alpha_blended_subsets_are_drawn_after_opaque_ones(make_renderer):
    r = make_renderer((W, H), lighting=False)
    glass = quad(-1, -1, 1, 1, -0.5, material=Material(diffuse=(1, 0, 0, 0.5)), uvs=False)
    wall = quad(-2, -2, 2, 2, 0.5, material=Material(diffuse=(0, 0, 1, 1)), uvs=False)
    # The transparent (nearer) quad is listed first; it must still blend over the opaque wall.
    img = r.render_image(Snapshot([Drawable(glass), Drawable(wall)], front_camera(), background=(0, 1, 0)))
    np.testing.assert_allclose(img[H // 2, W // 2], (127.5, 0, 127.5), atol=2)


def test_alpha_zero_means_opaque(make_renderer):
    r = make_renderer((W, H), lighting=False)
    m = quad(-2, -2, 2, 2, material=Material(diffuse=(0, 0, 1, 0)), uvs=False)  # what SDK exporters write
    img = r.render_image(Snapshot([Drawable(m)], front_camera(), background=(0, 1, 0)))
    np.testing.assert_allclose(img[H // 2, W // 2], (0, 0, 255), atol=1)


def test_depth_test_and_material_subsets(make_renderer):
    r = make_renderer((W, H), lighting=False)
    mats = [Material(diffuse=(1, 0, 0, 1)), Material(diffuse=(0, 1, 0, 1))]
    # One mesh, two faces, two materials (subsets); the far face is listed first.
    p = np.array([[-2, 2, 1], [2, 2, 1], [2, -2, 1], [-2, -2, 1], [-1, 1, -1], [1, 1, -1], [1, -1, -1], [-1, -1, -1]], float)
    m = Mesh("two", p, [4, 4], [0, 1, 2, 3, 4, 5, 6, 7], [0, 1], mats)
    img = r.render_image(Snapshot([Drawable(m)], front_camera(), background=BG))
    np.testing.assert_allclose(img[H // 2, W // 2], (0, 255, 0), atol=1)   # near face (material 1)
    np.testing.assert_allclose(img[4, W // 2], (255, 0, 0), atol=1)        # far face around it (material 0)


def test_background_colour_and_image(make_renderer):
    r = make_renderer((W, H), lighting=False)
    img = r.render_image(Snapshot([], front_camera(), background=(0.0, 0.0, 0.25)))
    assert np.all(img == (0, 0, 64))
    r.set_background_image(quadrant_texture(8))
    img = r.render_image(Snapshot([], front_camera()))
    np.testing.assert_allclose(img[H // 4, W // 4], (255, 0, 0), atol=1)
    np.testing.assert_allclose(img[3 * H // 4, 3 * W // 4], (255, 255, 255), atol=1)
    r.set_background_image(None)


def test_overlays_draw_lines_boxes_wireframe_and_normals(make_renderer):
    from kinema.render.renderer import Overlays

    r = make_renderer((W, H), lighting=False)
    snap = Snapshot([Drawable(cube(1.0))], Camera(eye=np.array([2.0, 1.5, -3.0]), target=np.zeros(3), near=0.5, far=20),
                    background=BG, lines=np.array([[[0, 0, 0], [0, 2, 0]]], float), line_color=(1, 1, 0))
    plain = r.render_image(snap, Overlays())
    for flag in ("skeleton", "bounds", "wireframe", "normals"):
        ov = Overlays(**{flag: True})
        img = r.render_image(snap, ov)
        changed = (np.abs(img.astype(int) - plain).sum(axis=2) > 30).sum()
        assert changed > (8 if flag == "normals" else 20), flag  # 8 short normals on 8 vertices
    # The skeleton line is drawn through the cube, in its colour.
    img = r.render_image(snap, Overlays(skeleton=True))
    top = project(np.array([[0, 1.0, 0]]), snap.camera)[0]
    x, y = int(top[0]), int(top[1])
    assert np.any(np.all(np.abs(img[y - 3 : y + 4, x - 2 : x + 3].astype(int) - (255, 255, 0)) <= 2, axis=-1))


def test_msaa_and_alpha_readback(make_renderer):
    r = make_renderer((W, H), samples=4, lighting=False)
    img = r.render_image(Snapshot([Drawable(cube())], Camera(eye=np.array([2.2, 1.6, -3.0]), target=np.zeros(3), near=0.5, far=20), background=BG), alpha=True)
    assert img.shape == (H, W, 4)
    edge = np.unique(img[..., 0])
    assert len(edge) > 2  # antialiased edges have in-between values
