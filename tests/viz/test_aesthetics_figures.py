"""Notebook 01's measurements and pictures: score stability under small shifts with and without
blur pooling (the same weights), Table I as bars, model against rater."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from autophoto.aesthetics.evaluate import shift_sensitivity
from autophoto.aesthetics.model import BlurPool2d, ModelPreset, make_model, without_blur


def _tiny():
    torch.manual_seed(0)
    m = make_model(ModelPreset("tiny", 8, 32))
    return m.eval()


def test_without_blur_keeps_the_weights_and_leaves_the_model_alone():
    m = _tiny()
    bare = without_blur(m)
    pools = [p for p in m.modules() if isinstance(p, BlurPool2d)]
    assert pools and all(p.filt_size > 1 for p in pools)  # the original is untouched
    assert all(p.filt_size == 1 for p in bare.modules() if isinstance(p, BlurPool2d))
    for (k, a), (_, b) in zip(m.state_dict().items(), bare.state_dict().items()):
        assert torch.equal(a, b), k
    x = torch.rand(2, 3, 32, 32)
    with torch.inference_mode():
        assert not torch.allclose(m(x), bare(x))  # the blur changes what the network computes


def test_shift_sensitivity_is_zero_at_no_shift_and_checks_its_input():
    m = _tiny()
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (32, 40, 3), dtype=np.uint8) for _ in range(3)]
    a = shift_sensitivity(m, frames, max_shift=8)
    assert a.shape == (9,) and a[0] == 0 and (a[1:] > 0).all()
    with pytest.raises(ValueError, match="cannot hold a 32 px window shifted by 8 px"):
        shift_sensitivity(m, [f[:, :36] for f in frames], max_shift=8)
    with pytest.raises(ValueError, match="no images"):
        shift_sensitivity(m, [])


@pytest.mark.slow
def test_the_shipped_models_blur_pooling_steadies_its_score_under_small_shifts():
    from autophoto.paths import SHIPPED_AESTHETIC
    from autophoto.world.navigation import Navigator
    from autophoto.world.render import Renderer
    from autophoto.world.scenes import make_scene

    scene = make_scene("apartments", 505)  # a validation home
    nav, rng = Navigator(scene), np.random.default_rng(0)
    with Renderer(scene, 136, 128) as r:
        frames = [r.render_rgb(nav.sample_pose(rng)) for _ in range(6)]
    a = shift_sensitivity(SHIPPED_AESTHETIC, frames, max_shift=4)
    b = shift_sensitivity(SHIPPED_AESTHETIC, frames, max_shift=4, blur=False)
    # the aliasing network jumps at the first pixel of shift; the blurred one moves far less
    assert b[1] > 2 * a[1] and b[1:].mean() > 1.5 * a[1:].mean(), (a, b)


def test_figures_draw_every_model_and_refuse_bad_input():
    from autophoto.viz.aesthetics import score_scatter, shift_stability, table1_bars

    table = {"pixel": {"cpc_crop_ranking": 0.6, "ava_cross_view": 0.7, "exposure": 0.9,
                       "furnished_small_margin_acc": 0.6, "spearman": 0.5, "furnished_spearman": 0.4,
                       "min_crop_mse_z": 0.2},
             "ours": {"cpc_crop_ranking": 0.8, "ava_cross_view": 0.95, "exposure": 0.99,
                      "furnished_small_margin_acc": 0.87, "spearman": 0.9, "furnished_spearman": 0.85,
                      "min_crop_mse_z": 0.03}}
    fig = table1_bars(table)
    bars = [p for ax in fig.axes for p in ax.patches]
    assert len(bars) == 2 * (4 + 2 + 1)
    assert max(b.get_height() for b in fig.axes[0].patches) == pytest.approx(99.0)
    with pytest.raises(ValueError, match="empty Table I"):
        table1_bars({})
    fig = shift_stability({"blur": [0, 0.1, 0.2], "no blur": [0, 0.3, 0.4]})
    assert len(fig.axes[0].lines) == 2
    fig = score_scatter([1, 2, 3, 4], [0.1, 0.3, 0.2, 0.5])
    assert "Spearman 0.80 over 4 views" in fig.axes[0].get_title()
    with pytest.raises(ValueError, match="equal-length"):
        score_scatter([1, 2, 3], [1, 2])
