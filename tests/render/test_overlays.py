"""Sprites (2-D colour-keyed images) and guides (always-drawn world lines) in a Snapshot."""

import numpy as np

from kinema.scene import Camera, Snapshot, Sprite


def test_sprite_pixels_and_colour_key(make_renderer):
    r = make_renderer((64, 48))
    img = np.zeros((10, 12, 3), np.uint8)
    img[:, :6] = (255, 0, 0)  # left half red, right half black = colour key
    snap = Snapshot([], Camera(), background=(0.0, 0.0, 1.0), sprites=[Sprite.from_color_key(img, (0, 0, 0), x=4, y=3)])
    out = r.render_image(snap)
    np.testing.assert_array_equal(out[5, 6], [255, 0, 0])      # inside the red half
    np.testing.assert_array_equal(out[5, 13], [0, 0, 255])     # keyed-out half shows the background
    np.testing.assert_array_equal(out[20, 30], [0, 0, 255])    # outside the sprite


def test_guides_drawn_without_the_skeleton_overlay(make_renderer):
    r = make_renderer((64, 48))
    cam = Camera(eye=np.array([0.0, 0.0, -5.0]), target=np.zeros(3), near=0.1, far=100)
    line = np.array([[[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    out = r.render_image(Snapshot([], cam, background=(0, 0, 0), guides=line, guide_color=(0.0, 1.0, 0.0)))
    row = out[23:25, 20:44, 1].max(axis=0)
    assert (row > 200).all()  # a horizontal green line through the centre
    hidden = r.render_image(Snapshot([], cam, background=(0, 0, 0), lines=line))
    assert hidden.max() == 0  # skeleton lines stay off unless the overlay is on
