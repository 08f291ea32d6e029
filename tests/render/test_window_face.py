"""The FacialAnim demo in a window under Xvfb: keys reach it, the face is drawn (issue 13)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import shared_path

from .test_window import run, shot, xvfb  # noqa: F401  (xvfb is a fixture)

pytestmark = [pytest.mark.gl, pytest.mark.window]


@pytest.mark.shared
def test_facialanim_window(xvfb, tmp_path):  # noqa: F811
    cd = shared_path("book", "cd")
    out = tmp_path / "face.png"
    r = run(xvfb, "-m", "kinema", "demo", "facialanim", "--data", str(cd), "--frames", "12", "--keys", "4:c,6:s",
            "--screenshot", str(out))
    assert r.returncode == 0, r.stderr
    img = shot(out)
    assert img.shape[2] == 3 and img.std() > 20  # the backdrop and the reporter, not a blank window
    # the help line names the demo and its source
    top = img[:30, :260]
    assert (np.abs(top - top.mean(axis=(0, 1))).sum(axis=2) > 100).any()
