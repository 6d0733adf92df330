"""The aesthetic model's losses (Sec. 5, eq. 1-3) and augmentations (Sec. 6.1)."""

from __future__ import annotations

from types import SimpleNamespace

import cv2
import numpy as np
import pytest
import torch
import torch.nn.functional as F

from autophoto.aesthetics import ModelPreset, make_model
from autophoto.aesthetics.losses import (
    AES_LAMBDA,
    AES_LAMBDA_EXPO,
    AES_LAMBDA_SIM,
    EXPOSURE_OVER,
    EXPOSURE_UNDER,
    AestheticLoss,
    aesthetic_loss_step,
    choose_s,
    expo_loss,
    exposure,
    make_robustness_batch,
    minimal_crop,
    minimal_crop_tensor,
    poorly_exposed,
    rank_loss,
    sim_loss,
)

T = torch.tensor
TINY = ModelPreset("tiny", 8, 32)


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """The test models are tiny: one thread is as fast, and does not stall when other
    processes share the two cores (OpenMP workers spin-wait for each other)."""
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


def test_paper_constants():
    assert (AES_LAMBDA, AES_LAMBDA_SIM, AES_LAMBDA_EXPO) == (0.6, 0.875, 0.125)
    assert (EXPOSURE_OVER, EXPOSURE_UNDER) == (4.0, 0.5)


def test_rank_loss_by_hand():
    assert float(rank_loss(T([2.0]), T([1.5]))) == pytest.approx(0.5)
    assert float(rank_loss(T([3.0]), T([1.0]))) == 0.0
    assert float(rank_loss(T([1.0]), T([2.0]))) == pytest.approx(2.0)  # wrong order: 1 + 1
    assert float(rank_loss(T([2.0, 3.0, 1.0]), T([1.5, 1.0, 2.0]))) == pytest.approx((0.5 + 0 + 2) / 3)
    assert float(rank_loss(T([2.0]), T([1.5]), margin=0.25)) == 0.0


def test_sim_and_expo_loss_by_hand():
    assert float(sim_loss(T([1.0]), T([3.0]))) == pytest.approx(2.0)
    assert float(sim_loss(T([1.0, 2.0]), T([1.0, 1.0]))) == pytest.approx(0.25)
    assert float(expo_loss(T([2.0]), T([1.5]))) == pytest.approx(0.5)
    assert float(expo_loss(T([5.0]), T([1.0]))) == 0.0


def test_combined_weights():
    phi1, phi2 = T([0.0]), T([0.5])  # rank = 1.5
    phi_s, phi_c, phi_p = T([1.0]), T([3.0]), T([0.25])  # sim = 2, expo = 0.25
    total, parts = AestheticLoss()(phi1, phi2, phi_s, phi_c, phi_p)
    want = 0.6 * 1.5 + 0.4 * (0.875 * 2.0 + 0.125 * 0.25)
    assert float(total) == pytest.approx(want)
    assert parts == pytest.approx({"rank": 1.5, "sim": 2.0, "expo": 0.25, "robust": 0.875 * 2 + 0.125 * 0.25,
                                   "total": want})
    assert all(isinstance(v, float) for v in parts.values())
    total, _ = AestheticLoss(lam=1.0)(phi1, phi2, phi_s, phi_c, phi_p)
    assert float(total) == pytest.approx(1.5)


def test_gradient_flows_through_combined_loss():
    phis = [torch.randn(4, requires_grad=True) for _ in range(5)]
    total, _ = AestheticLoss()(*phis)
    total.backward()
    assert all(p.grad is not None for p in phis) and phis[3].grad.abs().sum() > 0


def test_s_selection_is_uniform():
    which = choose_s(20000, np.random.default_rng(0))
    assert set(np.unique(which)) == {0, 1}
    assert abs(which.mean() - 0.5) < 0.015  # 4 sigma
    imgs1 = [np.full((16, 16, 3), 10, np.uint8) for _ in range(400)]
    imgs2 = [np.full((16, 16, 3), 200, np.uint8) for _ in range(400)]
    rb = make_robustness_batch(imgs1, imgs2, np.random.default_rng(1))
    assert abs(rb.which.mean() - 0.5) < 0.1
    for k, s in zip(rb.which, rb.s):
        assert s[0, 0, 0] == (10 if k == 0 else 200)
    # the choice is independent per pair: runs of equal choices are not suspiciously long
    assert 0.4 < np.mean(which[1:] != which[:-1]) < 0.6


def test_minimal_crop_box_and_pixels():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 200, (40, 50, 3), dtype=np.uint8)
    cuts = []
    for seed in range(200):
        out, (x0, y0, x1, y1) = minimal_crop(img, np.random.default_rng(seed), return_box=True)
        assert out.shape == img.shape and out.dtype == np.uint8
        c = (x0, y0, 50 - x1, 40 - y1)
        assert all(1 <= v <= 5 for v in c)
        cuts.append(c)
        if seed < 5:
            want = cv2.resize(np.ascontiguousarray(img[y0:y1, x0:x1]), (50, 40), interpolation=cv2.INTER_LINEAR)
            assert np.array_equal(out, want) and not np.array_equal(out, img)
    cuts = np.array(cuts)
    assert set(cuts.ravel()) == {1, 2, 3, 4, 5}  # the whole range is drawn ...
    assert np.mean(cuts[:, 0] != cuts[:, 2]) > 0.5  # ... independently for each side
    # same rng state -> same crop
    assert np.array_equal(minimal_crop(img, np.random.default_rng(3)), minimal_crop(img, np.random.default_rng(3)))


def test_minimal_crop_removes_a_one_pixel_border():
    img = np.full((30, 30, 3), 100, np.uint8)
    img[0, :] = img[-1, :] = img[:, 0] = img[:, -1] = (255, 0, 0)
    for seed in range(20):
        out = minimal_crop(img, np.random.default_rng(seed))
        assert np.all(out == 100)  # the unique red border of every side is gone


def test_minimal_crop_rejects_bad_input():
    with pytest.raises(ValueError, match="uint8"):
        minimal_crop(np.zeros((30, 30, 3), np.float32), 0)
    with pytest.raises(ValueError, match="too small"):
        minimal_crop(np.zeros((10, 30, 3), np.uint8), 0)


@pytest.mark.slow
def test_minimal_crop_tensor():
    x = torch.randn(6, 3, 32, 32, requires_grad=True)
    g = torch.Generator().manual_seed(0)
    out, boxes = minimal_crop_tensor(x, g, return_boxes=True)
    assert out.shape == x.shape and boxes.shape == (6, 4)
    cuts = torch.stack([boxes[:, 0], boxes[:, 1], 32 - boxes[:, 2], 32 - boxes[:, 3]], 1)
    assert int(cuts.min()) >= 1 and int(cuts.max()) <= 5
    for i, (x0, y0, x1, y1) in enumerate(boxes.tolist()):
        want = F.interpolate(x[i:i + 1, :, y0:y1, x0:x1].detach(), size=(32, 32), mode="bilinear", align_corners=False)
        torch.testing.assert_close(out[i:i + 1].detach(), want)
    assert len({tuple(b) for b in boxes.tolist()}) > 1  # per-sample boxes
    out.sum().backward()
    assert x.grad is not None
    # deterministic with a seeded generator, and reachable through minimal_crop
    a = minimal_crop(x.detach(), torch.Generator().manual_seed(5))
    b = minimal_crop_tensor(x.detach(), torch.Generator().manual_seed(5))
    assert torch.equal(a, b)
    # a constant image stays constant
    c = minimal_crop_tensor(torch.full((2, 3, 20, 20), 0.3))
    torch.testing.assert_close(c, torch.full_like(c, 0.3))


def test_exposure():
    img = np.array([[[0, 50, 100], [63, 64, 255]], [[1, 3, 101], [5, 200, 254]]], np.uint8)
    over = exposure(img, EXPOSURE_OVER)
    assert over.dtype == np.uint8 and over.shape == img.shape
    assert over.tolist() == [[[0, 200, 255], [252, 255, 255]], [[4, 12, 255], [20, 255, 255]]]
    under = exposure(img, EXPOSURE_UNDER)
    assert under.tolist() == [[[0, 25, 50], [32, 32, 128]], [[1, 2, 51], [3, 100, 127]]]  # halves, .5 rounds up
    assert np.all(over >= img) and np.all(under <= img)
    with pytest.raises(ValueError, match="uint8"):
        exposure(img.astype(np.float32), 2.0)
    with pytest.raises(ValueError, match="gain"):
        exposure(img, 0.0)


def test_poorly_exposed_mixes_both_gains():
    img = np.random.default_rng(0).integers(0, 256, (12, 12, 3), dtype=np.uint8)
    rng = np.random.default_rng(0)
    gains = []
    for _ in range(2000):
        out, g = poorly_exposed(img, rng, return_gain=True)
        gains.append(g)
    gains = np.array(gains)
    assert set(gains) == {4.0, 0.5} and abs(np.mean(gains == 4.0) - 0.5) < 0.05
    out, g = poorly_exposed(img, np.random.default_rng(1), return_gain=True)
    assert np.array_equal(out, exposure(img, g))


def test_robustness_batch_contents():
    rng = np.random.default_rng(0)
    a = list(rng.integers(0, 256, (5, 24, 24, 3), dtype=np.uint8))
    b = [SimpleNamespace(rgb=im) for im in rng.integers(0, 256, (5, 24, 24, 3), dtype=np.uint8)]
    rb = make_robustness_batch(a, b, np.random.default_rng(2))
    assert len(rb.s) == len(rb.s_crop) == len(rb.s_poor) == len(rb.boxes) == 5 and rb.gains.shape == (5,)
    for i, k in enumerate(rb.which):
        src = a[i] if k == 0 else b[i].rgb
        assert rb.s[i] is src
        assert np.array_equal(rb.s_poor[i], exposure(src, float(rb.gains[i])))
        x0, y0, x1, y1 = rb.boxes[i]
        want = cv2.resize(np.ascontiguousarray(src[y0:y1, x0:x1]), (24, 24), interpolation=cv2.INTER_LINEAR)
        assert np.array_equal(rb.s_crop[i], want)
    with pytest.raises(ValueError, match="pair up"):
        make_robustness_batch(a, b[:3])
    with pytest.raises(ValueError, match="empty"):
        make_robustness_batch([], [])


def test_loss_step_one_forward_and_gradients():
    torch.manual_seed(0)
    model = make_model(TINY).train()
    calls = []
    model.register_forward_hook(lambda m, i, o: calls.append(i[0].shape))
    rng = np.random.default_rng(0)
    imgs1 = list(rng.integers(0, 256, (3, 32, 32, 3), dtype=np.uint8))
    imgs2 = list(rng.integers(0, 256, (3, 40, 36, 3), dtype=np.uint8))
    total, parts, rb = aesthetic_loss_step(model, imgs1, imgs2, np.random.default_rng(1))
    assert calls == [torch.Size([12, 3, 32, 32])]  # one pass over s1, s2, s_crop, s_poor
    assert set(parts) == {"rank", "sim", "expo", "robust", "total"} and parts["total"] == pytest.approx(float(total.detach()))
    total.backward()
    grads = [p.grad for p in model.parameters()]
    assert all(g is not None for g in grads)
    assert model.fc.weight.grad.abs().sum() > 0 and model.stem[0].weight.grad.abs().sum() > 0
