"""Animated textures in the renderer: texture matrices, per-frame images and video files on a quad."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinema.math import texmat
from kinema.scene import Drawable, Material, Snapshot

from .videos import camera, index_of, make_video, quad, quadrants

pytestmark = pytest.mark.gl
RED, GREEN, BLUE, WHITE = (255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 255)
# picture pixels (row, column) at the quad's uv (0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75) of 96x96
TL, TR, BL, BR = (24, 24), (24, 72), (72, 24), (72, 72)


def shot(r, mat, matrices=None, images=None, t=0.0):
    r.animated.at(t)
    d = Drawable(quad(mat), texture_matrices=matrices, texture_images=images)
    return r.render_image(Snapshot([d], camera(), background=(0, 0, 0)))


def colours(img):
    return [tuple(int(c) for c in img[p]) for p in (TL, TR, BL, BR)]


def close(got, want, tol=3):
    return all(abs(a - b) <= tol for g, w in zip(got, want) for a, b in zip(g, w))


def test_identity_matrix_and_no_matrix_agree(renderer):
    mat = Material(image=quadrants())
    a = shot(renderer, mat)
    assert close(colours(a), [RED, GREEN, BLUE, WHITE])
    assert np.array_equal(a, shot(renderer, mat, {0: np.eye(3)}))


@pytest.mark.parametrize("shading", ["vertex", "pixel"])
def test_known_scroll_shows_the_expected_texels(renderer, shading):
    """Scroll u by 0.5 (book: Translation(0.5, 0, 0) → 3x3): the pixel of uv (0.25, ·) samples u = 0.75."""
    renderer.shading = shading
    mat = Material(image=quadrants())
    m = texmat.matrix4x4_to_3x3(np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0.5, 0, 0, 1]], float))
    assert close(colours(shot(renderer, mat, {0: m})), [GREEN, RED, WHITE, BLUE])
    # v by 0.5 wraps rows (repeat addressing); 1.5 is the same picture
    assert close(colours(shot(renderer, mat, {0: texmat.translation(0, 0.5)})), [BLUE, WHITE, RED, GREEN])
    assert np.array_equal(shot(renderer, mat, {0: texmat.translation(0, 1.5)}), shot(renderer, mat, {0: texmat.translation(0, 0.5)}))


def test_centre_rotation_and_scale(renderer):
    mat = Material(image=quadrants())
    rot = texmat.about(texmat.rotation(math.pi / 2))  # uv (0.25,0.25) -> (0.75,0.25): green top-left
    assert close(colours(shot(renderer, mat, {0: rot})), [GREEN, WHITE, RED, BLUE])
    big = texmat.about(texmat.scaling(0.5))  # zoom in about the centre: each quadrant covers one quarter of its own
    got = shot(renderer, mat, {0: big})
    assert close([tuple(int(c) for c in got[p]) for p in ((36, 36), (36, 60), (60, 36), (60, 60))], [RED, GREEN, BLUE, WHITE])
    assert close(colours(got), [RED, GREEN, BLUE, WHITE])


def test_matrix_applies_to_its_material_only(renderer):
    """Two subsets: the matrix keyed by material 1 moves only the right half."""
    from kinema.scene import Mesh

    p = np.array([[-0.5, 0.5, 0], [0, 0.5, 0], [0, -0.5, 0], [-0.5, -0.5, 0],
                  [0, 0.5, 0], [0.5, 0.5, 0], [0.5, -0.5, 0], [0, -0.5, 0]], float)
    uv = np.array([[0, 0], [0.5, 0], [0.5, 1], [0, 1], [0.5, 0], [1, 0], [1, 1], [0.5, 1]], float)
    tex = quadrants()
    mesh = Mesh("two", p, [4, 4], [0, 1, 2, 3, 4, 5, 6, 7], np.array([0, 1]), [Material(image=tex), Material(image=tex)],
                normals=np.tile([0.0, 0, -1], (8, 1)), uvs=uv)
    renderer.animated.at(0.0)
    img = renderer.render_image(Snapshot([Drawable(mesh, texture_matrices={1: texmat.translation(0, 0.5)})], camera(),
                                         background=(0, 0, 0)))
    assert close(colours(img), [RED, WHITE, BLUE, GREEN])  # right half: v + 0.5


def test_texture_images_replace_the_material_texture(renderer):
    mat = Material(image=quadrants())
    frame = np.zeros((8, 8, 3), np.uint8)
    frame[:] = (10, 200, 30)
    assert close(colours(shot(renderer, mat, images={0: frame})), [(10, 200, 30)] * 4)
    frame2 = frame.copy()
    frame2[:] = (200, 10, 90)
    assert close(colours(shot(renderer, mat, images={0: frame2})), [(200, 10, 90)] * 4)  # a new array: uploaded
    assert close(colours(shot(renderer, mat)), [RED, GREEN, BLUE, WHITE])  # no image: the material's own again


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    return make_video(tmp_path_factory.mktemp("v") / "count.mp4", frames=300, fps=30)


def test_video_texture_shows_the_frame_for_the_time(renderer, video):
    mat = Material(texture_path=video, texture="count.mp4")
    for t in [0.0, 0.5, 1.0 + 1 / 30, 4.99, 9.98, 10.0, 12.34, 3.0]:  # looping, and a jump back
        img = shot(renderer, mat, t=t)
        assert abs(index_of(img[30:66, 30:66]) - math.floor(t * 30 + 1e-6) % 300) <= 1, t
    vt = renderer.animated.videos[video.resolve()]
    assert vt.uploads >= 7 and vt._tex[0].glo != vt._tex[1].glo  # double-buffered


def test_one_decoder_per_file_released_when_unused(renderer, video):
    a, b = Material(texture_path=video), Material(texture=video.name)
    renderer.textures.search_dirs = [video.parent]
    renderer.animated.at(1.0)
    mesh_a, mesh_b = quad(a), quad(b)
    renderer.render_image(Snapshot([Drawable(mesh_a), Drawable(mesh_b)], camera()))
    assert list(renderer.animated.videos) == [video.resolve()]
    vt = renderer.animated.videos[video.resolve()]
    assert vt.uploads == 1  # one upload per frame however many materials show it
    empty = Snapshot([], camera())
    for _ in range(renderer.animated.idle_frames):
        renderer.render(empty)
    assert renderer.animated.videos  # still in use
    renderer.render(empty)  # not drawn for idle_frames frames: released
    assert not renderer.animated.videos and not vt.decoder._thread.is_alive()
    renderer.render_image(Snapshot([Drawable(mesh_a)], camera()))  # drawn again: made again
    assert list(renderer.animated.videos) == [video.resolve()]


def test_video_controls_stop_play_goto(renderer, video):
    mat = Material(texture_path=video)
    shot(renderer, mat, t=1.0)
    vt = renderer.animated.videos[video.resolve()]
    base = vt.index
    vt.stop()
    assert vt.index == index_of(shot(renderer, mat, t=3.0)[48:50, 48:50]) == base  # stopped: same frame
    vt.play()  # resumes at the same frame index (±1)
    assert abs(index_of(shot(renderer, mat, t=3.0)[48:50, 48:50]) - base) <= 1
    vt.goto(2.0)  # the next frame shown has pts ≥ 2.0 s
    assert index_of(shot(renderer, mat, t=3.0)[48:50, 48:50]) == 60
    vt.restart()
    assert index_of(shot(renderer, mat, t=3.0)[48:50, 48:50]) == 0


def test_broken_video_is_a_warning_and_drawn_untextured(renderer, tmp_path):
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"\0" * 500)
    mat = Material(diffuse=(0, 1, 0, 1), texture_path=junk)
    img = shot(renderer, mat)
    assert tuple(img[48, 48]) == (0, 255, 0)
    assert any("junk.mp4" in w for w in renderer.textures.warnings)


def test_truncated_video_warns_once_and_keeps_the_last_good_frame(renderer, video, tmp_path):
    cut = tmp_path / "cut.mp4"
    data = video.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    mat = Material(texture_path=cut)
    early = index_of(shot(renderer, mat, t=1.0)[30:66, 30:66])
    assert early == 30
    late = shot(renderer, mat, t=9.0)  # past the cut: the frame on screen stays, intact
    assert index_of(late[30:66, 30:66]) == 30
    assert np.array_equal(shot(renderer, mat, t=9.5), late)
    msgs = [w for w in renderer.textures.warnings if "cut.mp4" in w]
    assert len(msgs) == 1 and "truncated" in msgs[0] and "last good frame" in msgs[0]


@pytest.mark.parametrize("case, args", [
    ("bt601", ["-pix_fmt", "yuv420p"]),
    ("bt709", ["-vf", "scale=out_color_matrix=bt709:out_range=tv", "-colorspace", "bt709", "-color_primaries", "bt709",
               "-color_trc", "bt709", "-pix_fmt", "yuv420p"]),
    ("full", ["-vf", "scale=out_range=pc", "-color_range", "pc", "-pix_fmt", "yuvj420p"]),
])
def test_gpu_yuv_conversion_matches_ffmpeg(gl_context, tmp_path, case, args):
    """yuv420p planes converted by the shader pass equal the ffmpeg CLI's own RGBA conversion
    (BT.601, BT.709 and full range; chroma upsampling differs by a level or two at edges); and the
    default path (FFmpeg's RGBA on a software rasteriser) too."""
    import shutil
    import subprocess

    from kinema.render.animtex import VideoTexture

    ffmpeg = shutil.which("ffmpeg") or pytest.skip("needs ffmpeg")
    p = tmp_path / f"{case}.mp4"
    subprocess.run([ffmpeg, "-v", "error", "-f", "lavfi", "-i", "testsrc2=size=320x240:rate=30", "-frames:v", "2", *args,
                    "-c:v", "libx264", str(p)], check=True)
    ref = subprocess.run([ffmpeg, "-v", "error", "-i", str(p), "-frames:v", "1", "-f", "rawvideo", "-pix_fmt", "rgba", "-"],
                         capture_output=True, check=True).stdout
    ref = np.frombuffer(ref, np.uint8).reshape(240, 320, 4).astype(int)
    vt = VideoTexture(gl_context, p, gpu_yuv=True)  # (on llvmpipe the default is FFmpeg's RGBA: faster there)
    try:
        tex = vt.update(0.0, wait=True)
        ours = np.frombuffer(tex.read(), np.uint8).reshape(240, 320, 4).astype(int)
        assert vt.decoder.get(0).format == "yuv420p"
    finally:
        vt.release()
    diff = np.abs(ours - ref)
    assert diff[..., 3].max() == 0 and diff.max() <= 4 and diff[..., :3].mean() < 1.0
    vt = VideoTexture(gl_context, p)
    try:
        default = np.frombuffer(vt.update(0.0, wait=True).read(), np.uint8).reshape(240, 320, 4).astype(int)
    finally:
        vt.release()
    assert np.abs(default - ref).max() <= 4


def test_gpu_conversion_pass_mid_frame_leaves_the_frame_intact(gl_context, video):
    """The conversion pass runs while a frame is being drawn: the picture equals the CPU path's."""
    from kinema.render.animtex import YuvConverter
    from kinema.render.renderer import Renderer

    pics = []
    for gpu in (False, True):
        r = Renderer((96, 96), ctx=gl_context, samples=0, lighting=False)
        if gpu:
            r.animated._converter = YuvConverter(gl_context)
        left, right = quad(Material(image=quadrants()), 0.5), quad(Material(texture_path=video), 0.5)
        left.positions[:, 0] -= 0.25
        right.positions[:, 0] += 0.25
        r.animated.at(2.0)
        pics.append(r.render_image(Snapshot([Drawable(right), Drawable(left)], camera(), background=(0, 0, 0))).astype(int))
        assert (r.animated.videos[video.resolve()].converter is not None) == gpu
        r.release()
    assert np.abs(pics[0] - pics[1]).max() <= 4
    assert index_of(pics[1][40:56, 62:78]) == 60
