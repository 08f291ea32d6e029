"""T10: the .X rotation-key convention, through kinema.load on a small text fixture."""

import numpy as np
import pytest

import kinema
from kinema.anim import SceneAnimator


T10 = """xof 0303txt 0032
Frame Bone {
  FrameTransformMatrix {
    0.1, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.1, 0.0,
    0.0, -0.1, 0.0, 0.0,
    0.0, 0.0, 0.0, 1.0;;
  }
}
AnimationSet Pose {
  Animation {
    { Bone }
    AnimationKey { 0; 1; 0; 4; -0.707107, 0.707107, 0.0, 0.0;;; }
    AnimationKey { 1; 1; 0; 3; 0.1, 0.1, 0.1;;; }
    AnimationKey { 2; 1; 0; 3; 0.0, 0.0, 0.0;;; }
  }
}
"""


def test_t10_conjugated_keys_reproduce_the_frame_matrix(tmp_path):
    p = tmp_path / "t10.x"
    p.write_text(T10)
    scene = kinema.load(p)
    anim = SceneAnimator(scene)
    ftm = scene.frames.local[scene.frames.find("Bone")]
    np.testing.assert_allclose(anim.evaluate_ticks(0, "Pose").local[scene.frames.find("Bone")], ftm, atol=1e-6)
    book = SceneAnimator(kinema.load(p, rotation_keys="book"))
    err = np.abs(book.evaluate_ticks(0).local[0] - ftm).max()
    assert 0.1 < err < 0.3  # the book's unconjugated reading is ~0.2 off
