"""The capture's meshcat replay, opened in a real browser (Debian's headless chromium with
SwiftShader WebGL, ../shared/MEASURED.md): it opens on the episode seen from above, with the path
in view, not on a wall filling the screen. `make test` installs chromium where apt is available;
elsewhere this test says why it skips."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CAPTURE_KEY, CHROMIUM, ScriptedAgent, screenshot

PATH_RGB = (0xFF, 0x33, 0x66)  # meshcat_viz.show_trajectory's default path colour


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH: `apt-get install chromium` (make test installs "
                                             "it where apt is available) to render replay.html in a real browser")
def test_replay_opens_above_the_path_with_the_path_in_view(scorer, tmp_path):

    from autophoto.viz.capture import capture

    capture(*CAPTURE_KEY, out=tmp_path / "cap", agent=ScriptedAgent(), scorer=scorer, bank_cache=tmp_path / "banks",
            bank_size=60, size=64, photo_size=64, html=True, video=False)
    img = screenshot(tmp_path / "cap" / "replay.html", tmp_path / "shot.png").astype(int)
    assert img.shape == (700, 1000, 3)
    assert img.std(axis=(0, 1)).min() > 20, "the replay shows (nearly) one flat colour"
    near_path = np.abs(img - np.array(PATH_RGB)).max(axis=-1) < 40
    assert near_path.sum() >= 15, f"the path colour is not in view ({near_path.sum()} pixels)"
    ys, xs = np.nonzero(near_path)
    # the path lies in the middle of the view, where the camera looks
    assert 200 < np.median(xs) < 800 and 100 < np.median(ys) < 600, (np.median(xs), np.median(ys))
    # the home is seen from above: walls, floors and furniture cover much of the frame, not one wall
    bright = (img.min(axis=-1) > 200).mean()
    assert 0.05 < bright < 0.9, f"{bright:.0%} of the frame is white"
