"""The aesthetic model: architecture, preprocessing, checkpoints and the scorer."""

from __future__ import annotations

import os
import warnings
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
import torch

from autophoto.aesthetics import (
    PRESETS,
    AestheticNet,
    BlurPool2d,
    ModelPreset,
    Scorer,
    bench_model,
    load_weights,
    make_model,
    preprocess,
    save_weights,
)
from autophoto.aesthetics.model import BasicBlock, weights_hash
from autophoto.constants import IMAGENET_MEAN, IMAGENET_STD

REGEN = "autophoto aesthetics train --preset cpu --out DIR"
TINY = ModelPreset("tiny", 8, 32)


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """The test models are tiny: one thread is as fast, and does not stall when other
    processes share the two cores (OpenMP workers spin-wait for each other)."""
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


def _randomize(model: AestheticNet, seed: int = 0) -> AestheticNet:
    """Non-trivial BN parameters and statistics (the init zeroes the last gamma of each block)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                n = m.num_features
                m.weight.copy_(0.5 + torch.rand(n, generator=g))
                m.bias.copy_(0.1 * torch.randn(n, generator=g))
                m.running_mean.copy_(0.1 * torch.randn(n, generator=g))
                m.running_var.copy_(0.5 + torch.rand(n, generator=g))
    return model.eval()


def _tiny(seed=0) -> AestheticNet:
    torch.manual_seed(seed)
    return _randomize(make_model(TINY), seed)


def _images(n, h=40, w=40, seed=0):
    return list(np.random.default_rng(seed).integers(0, 256, (n, h, w, 3), dtype=np.uint8))


# --- architecture -------------------------------------------------------------------------
def test_cpu_preset_shapes():
    p = PRESETS["cpu"]
    model = make_model("cpu").eval()
    assert model.width == p.width == 32 and p.input_size == 128 and p.channels_last and model.preset is p
    x = torch.randn(2, 3, p.input_size, p.input_size)
    with torch.inference_mode():
        assert model(x).shape == (2,)
        assert model.features(x).shape == (2, 480)
        assert model.features(x, layers="last").shape == (2, 256)


def test_paper_preset_one_image():
    p = PRESETS["paper"]
    assert (p.width, p.input_size, p.mean, p.std) == (64, 224, IMAGENET_MEAN, IMAGENET_STD)
    model = make_model("paper").eval()
    assert model.feature_dim("multi") == 960 and model.feature_dim("last") == 512
    with torch.inference_mode():
        s, f = model.score_and_features(torch.randn(1, 3, 224, 224))
    assert s.shape == (1,) and f.shape == (1, 960)


@pytest.mark.parametrize("width,multi,last", [(64, 960, 512), (32, 480, 256), (8, 120, 64)])
def test_feature_dims(width, multi, last):
    m = AestheticNet(width=width)
    assert (m.feature_dim("multi"), m.feature_dim("last")) == (multi, last)
    assert m.fc.in_features == last and m.fc.out_features == 1


def test_width_must_be_multiple_of_8():
    for bad in (0, 12, -8, 8.0):
        with pytest.raises(ValueError, match="multiple of 8"):
            AestheticNet(width=bad)


def test_unknown_layers_names_valid_values():
    m = _tiny()
    with pytest.raises(ValueError, match="'multi'.*'last'"):
        m.features(torch.randn(1, 3, 32, 32), layers="all")
    with pytest.raises(ValueError, match="'multi'.*'last'"):
        m.feature_dim("stage4")


def test_multi_features_are_pooled_stages():
    m = _tiny()
    seen = {}
    hooks = [getattr(m, f"layer{i}").register_forward_hook(lambda mod, i_, o, i=i: seen.__setitem__(i, o))
             for i in range(1, 5)]
    x = torch.randn(3, 3, 48, 48)
    with torch.no_grad():
        f = m.features(x)
    for h in hooks:
        h.remove()
    w = m.width
    torch.testing.assert_close(f[:, :w], seen[1].mean(dim=(2, 3)))
    torch.testing.assert_close(f[:, -8 * w:], seen[4].mean(dim=(2, 3)))
    with torch.no_grad():
        torch.testing.assert_close(m.features(x, layers="last"), seen[4].mean(dim=(2, 3)))


def test_score_and_features_equal_separate_calls():
    m = _tiny()
    x = torch.randn(4, 3, 40, 40)
    with torch.no_grad():
        for layers in ("multi", "last"):
            s, f = m.score_and_features(x, layers)
            torch.testing.assert_close(s, m(x))
            torch.testing.assert_close(f, m.features(x, layers))


def test_forward_is_deterministic_in_eval():
    m = _tiny()
    x = torch.randn(3, 3, 32, 32)
    with torch.no_grad():
        assert torch.equal(m(x), m(x))


def test_blurpool_filter_and_constant_image():
    bp = BlurPool2d(3)
    k = torch.tensor([1.0, 2.0, 1.0])
    expected = torch.outer(k, k) / 16
    assert bp.filt.shape == (3, 1, 3, 3)
    for c in range(3):
        torch.testing.assert_close(bp.filt[c, 0], expected)
    assert "filt" in dict(bp.named_buffers()) and not list(bp.parameters())
    x = torch.full((2, 3, 9, 8), 0.7)
    y = bp(x)
    assert y.shape == (2, 3, 5, 4)
    torch.testing.assert_close(y, torch.full_like(y, 0.7))
    # a single bright pixel spreads as the binomial kernel (reflect padding away from the border)
    x = torch.zeros(1, 3, 9, 9)
    x[..., 4, 4] = 16.0
    y = BlurPool2d(3, stride=1)(x)
    torch.testing.assert_close(y[0, 0, 3:6, 3:6], expected * 16)


def test_architecture_is_antialiased():
    m = AestheticNet(width=8)
    blurs = [mod for mod in m.modules() if isinstance(mod, BlurPool2d)]
    assert len(blurs) == 7  # stem + 3 stride-2 blocks x (main path + shortcut)
    assert all(b.stride == 2 and b.filt_size == 3 for b in blurs)
    pool, blur = m.stem[3], m.stem[4]
    assert isinstance(pool, torch.nn.MaxPool2d) and pool.kernel_size == 2 and pool.stride == 1
    assert isinstance(blur, BlurPool2d) and m.stem[0].stride == (2, 2) and m.stem[0].kernel_size == (7, 7)
    for stage in (m.layer2, m.layer3, m.layer4):
        first = stage[0]
        assert isinstance(first, BasicBlock)
        assert first.conv1.stride == (1, 1) and first.conv2.stride == (1, 1)
        assert isinstance(first.blur, BlurPool2d)
        ds = list(first.downsample)
        assert isinstance(ds[0], BlurPool2d) and ds[1].kernel_size == (1, 1) and ds[1].stride == (1, 1)
        assert isinstance(ds[2], torch.nn.BatchNorm2d)
    assert all(not isinstance(mod, BlurPool2d) for mod in m.layer1.modules())
    assert all(c.stride == (1, 1) for n, c in m.named_modules() if isinstance(c, torch.nn.Conv2d) and n != "stem.0")
    # spatial sizes: 112 -> 56 (stem conv) -> 28 (blur) -> 28, 14, 7, 4
    sizes = []
    hooks = [s.register_forward_hook(lambda mod, i_, o: sizes.append(o.shape[-1])) for s in m.stages]
    with torch.no_grad():
        m.eval()(torch.randn(1, 3, 112, 112))
    for h in hooks:
        h.remove()
    assert sizes == [28, 14, 7, 4]


def test_make_model_presets():
    with pytest.raises(ValueError, match="paper.*cpu"):
        make_model("huge")
    m = make_model(TINY)
    assert m.width == 8 and m.preset is TINY and m.preset_name == "tiny"
    with pytest.raises(ValueError, match="input_size"):
        ModelPreset("bad", 8, 16)
    with pytest.raises(ValueError, match="multiple of 8"):
        ModelPreset("bad", 10, 32)


# --- preprocessing --------------------------------------------------------------------------
def test_preprocess_sizes_and_inputs():
    rng = np.random.default_rng(0)
    a = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)  # 64 wide, 48 high
    b = rng.integers(0, 256, (200, 300, 3), dtype=np.uint8)
    for img in (a, b):
        x = preprocess(img, TINY)
        assert x.shape == (1, 3, 32, 32) and x.dtype == torch.float32 and x.is_contiguous()
    x = preprocess([a, b], TINY)
    assert x.shape == (2, 3, 32, 32)
    torch.testing.assert_close(x[1:], preprocess(b, TINY))
    views = [SimpleNamespace(rgb=a), SimpleNamespace(rgb=b)]
    assert torch.equal(preprocess(views, TINY), x)
    assert torch.equal(preprocess(views[0], TINY), x[:1])
    batch = rng.integers(0, 256, (3, 50, 40, 3), dtype=np.uint8)
    xb = preprocess(batch, "cpu")
    size = PRESETS["cpu"].input_size
    assert xb.shape == (3, 3, size, size)
    torch.testing.assert_close(xb[2:], preprocess(batch[2], "cpu"))
    ro = rng.integers(0, 256, (2, 32, 32, 3), dtype=np.uint8)
    ro.flags.writeable = False  # e.g. a cached view: no copy warning, no write
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        x = preprocess(ro, TINY)
    assert x.shape == (2, 3, 32, 32)


def test_preprocess_normalisation_and_resize():
    grey = np.full((37, 53, 3), 128, np.uint8)
    x = preprocess(grey, "cpu")
    want = (128 / 255 - np.array(IMAGENET_MEAN)) / np.array(IMAGENET_STD)
    for c in range(3):
        np.testing.assert_allclose(x[0, c].numpy(), want[c], rtol=0, atol=1e-5)
    # channel order is RGB: a pure red image is high in channel 0 only
    red = np.zeros((32, 32, 3), np.uint8)
    red[..., 0] = 255
    x = preprocess(red, TINY)[0]
    assert x[0].min() > 2 and x[1].max() < -1.5 and x[2].max() < -1.5
    # shrinking uses INTER_AREA, enlarging INTER_LINEAR
    img = np.random.default_rng(1).integers(0, 256, (100, 90, 3), dtype=np.uint8)
    u8 = cv2.resize(img, (32, 32), interpolation=cv2.INTER_AREA)
    back = preprocess(img, TINY)[0].permute(1, 2, 0).numpy() * np.array(IMAGENET_STD) + np.array(IMAGENET_MEAN)
    np.testing.assert_allclose(back * 255, u8, atol=1e-3)
    small = img[:20, :24]
    u8 = cv2.resize(np.ascontiguousarray(small), (32, 32), interpolation=cv2.INTER_LINEAR)
    back = preprocess(small, TINY)[0].permute(1, 2, 0).numpy() * np.array(IMAGENET_STD) + np.array(IMAGENET_MEAN)
    np.testing.assert_allclose(back * 255, u8, atol=1e-3)


def test_preprocess_rejects_bad_inputs():
    with pytest.raises(ValueError, match=r"expected \(H, W, 3\) RGB.*grayscale"):
        preprocess(np.zeros((32, 32), np.uint8), TINY)
    with pytest.raises(ValueError, match=r"expected \(H, W, 3\) RGB.*RGBA"):
        preprocess(np.zeros((32, 32, 4), np.uint8), TINY)
    with pytest.raises(ValueError, match=r"expected uint8 0-255; convert with \(img\*255\)\.astype\(np\.uint8\)"):
        preprocess(np.zeros((32, 32, 3), np.float32), TINY)
    with pytest.raises(ValueError, match="expected uint8 0-255"):
        preprocess([np.zeros((32, 32, 3), np.uint8), np.zeros((32, 32, 3), np.int64)], TINY)
    with pytest.raises(ValueError, match="expected uint8 0-255"):
        preprocess(np.zeros((2, 32, 32, 3), np.float64), TINY)
    with pytest.raises(ValueError, match="empty list"):
        preprocess([], TINY)
    with pytest.raises(ValueError, match="zero-size"):
        preprocess(np.zeros((0, 32, 3), np.uint8), TINY)
    with pytest.raises(ValueError, match="zero-size"):
        preprocess(np.zeros((2, 32, 0, 3), np.uint8), TINY)
    with pytest.raises(ValueError, match=r"\(B, H, W, 3\)"):
        preprocess(np.zeros((2, 32, 32, 1), np.uint8), TINY)
    with pytest.raises(TypeError, match="torch.Tensor"):
        preprocess(torch.zeros(32, 32, 3, dtype=torch.uint8), TINY)
    with pytest.raises(TypeError):
        preprocess("image.png", TINY)
    with pytest.raises(ValueError, match="valid presets"):
        preprocess(np.zeros((32, 32, 3), np.uint8), "nope")


# --- checkpoints ----------------------------------------------------------------------------
def test_save_load_round_trip(tmp_path):
    m = _tiny()
    x = preprocess(_images(3), TINY)
    with torch.no_grad():
        s0, f0 = m.score_and_features(x)
    card = {"steps": 10, "data": "simulated", "metrics": {"spearman": 0.9}, "tags": [1, "a"]}
    p16 = save_weights(m, tmp_path / "w16.pt", card=card)
    p32 = save_weights(m, tmp_path / "sub" / "w32.pt", fp16=False)
    raw = torch.load(p16, weights_only=True)
    assert raw["format"] == "autophoto-aesthetic-v1" and raw["preset"] == "tiny" and raw["width"] == 8
    assert raw["card"] == card
    sd = raw["state_dict"]
    assert sd["fc.weight"].dtype == torch.float16 and sd["stem.1.running_var"].dtype == torch.float16
    assert sd["stem.1.num_batches_tracked"].dtype == torch.int64
    for path, exact in ((p16, False), (p32, True)):
        m2 = load_weights(path)
        assert not m2.training and m2.width == 8 and m2.preset == TINY
        assert all(t.dtype == torch.float32 for t in m2.state_dict().values() if t.is_floating_point())
        with torch.no_grad():
            s, f = m2.score_and_features(x)
        if exact:
            assert torch.equal(s, s0) and torch.equal(f, f0)
        else:
            torch.testing.assert_close(s, s0, rtol=1e-2, atol=1e-2 * float(s0.abs().max()))
            torch.testing.assert_close(f, f0, rtol=1e-2, atol=1e-2 * float(f0.abs().max()))
    assert load_weights(p16).card == card
    assert sorted(os.listdir(tmp_path)) == ["sub", "w16.pt"] and os.listdir(tmp_path / "sub") == ["w32.pt"]


def test_save_is_atomic(tmp_path, monkeypatch):
    m = _tiny()
    path = save_weights(m, tmp_path / "w.pt")
    before = path.read_bytes()

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", boom)
    with pytest.raises(OSError, match="disk full"):
        save_weights(_tiny(1), path)
    monkeypatch.undo()
    assert os.listdir(tmp_path) == ["w.pt"] and path.read_bytes() == before
    with pytest.raises(TypeError, match="card"):
        save_weights(m, tmp_path / "x.pt", card={"f": object()})
    assert os.listdir(tmp_path) == ["w.pt"]


def test_load_rejects_bad_files(tmp_path):
    good = save_weights(_tiny(), tmp_path / "good.pt")
    data = good.read_bytes()
    (tmp_path / "trunc.pt").write_bytes(data[: len(data) // 2])
    (tmp_path / "random.pt").write_bytes(np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    (tmp_path / "empty.pt").write_bytes(b"")
    torch.save({"format": "something-else", "state_dict": {}}, tmp_path / "wrong.pt")
    torch.save(torch.zeros(3), tmp_path / "tensor.pt")
    torch.save(AestheticNet(8).state_dict(), tmp_path / "bare_sd.pt")
    bad_width = torch.load(good, weights_only=True)
    bad_width["width"] = 16
    torch.save(bad_width, tmp_path / "mismatch.pt")
    for name in ("trunc", "random", "empty", "wrong", "tensor", "bare_sd", "mismatch"):
        with pytest.raises(ValueError, match="not an autophoto aesthetic checkpoint") as e:
            load_weights(tmp_path / f"{name}.pt")
        assert REGEN in str(e.value)
    with pytest.raises(FileNotFoundError, match="nothere.pt"):
        load_weights(tmp_path / "nothere.pt")


# --- scorer ---------------------------------------------------------------------------------
def test_scorer_batching_and_outputs():
    m = _tiny()
    imgs = _images(7, 40, 50) + [np.zeros((30, 20, 3), np.uint8)]
    big = Scorer(m, TINY, batch_size=64)
    small = Scorer(m, batch_size=3)  # preset taken from the model
    assert big.device.type == ("cuda" if torch.cuda.is_available() else "cpu")
    s1 = big.score(imgs)
    s3 = small.score(imgs)
    assert s1.shape == (8,) and s1.dtype == np.float32
    np.testing.assert_allclose(s3, s1, rtol=1e-5, atol=1e-5)
    s, f = small.score_and_features(imgs)
    assert f.shape == (8, 120) and f.dtype == np.float32 and s.dtype == np.float32
    np.testing.assert_allclose(s, s1, rtol=1e-5, atol=1e-5)
    s_last, f_last = big.score_and_features(np.stack(_images(7, 40, 50)), layers="last")
    assert f_last.shape == (7, 64)
    np.testing.assert_allclose(f_last, f[:7, -64:], rtol=1e-5, atol=1e-5)
    assert big.score(imgs[0]).shape == (1,) and big.score(SimpleNamespace(rgb=imgs[1])).shape == (1,)
    with torch.no_grad():
        ref = m.eval()(preprocess(imgs, TINY).to(big.device)).cpu().numpy()
    np.testing.assert_allclose(s1, ref, rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="empty"):
        big.score([])
    with pytest.raises(ValueError, match="width"):
        Scorer(m, "cpu")


def test_scorer_hash(tmp_path):
    m = _tiny()
    sc = Scorer(m, TINY)
    h = sc.hash
    assert len(h) == 16 and int(h, 16) >= 0
    assert Scorer(_tiny(), TINY).hash == h  # same weights, same hash
    assert weights_hash(m, "other") != h
    assert Scorer(load_weights(save_weights(m, tmp_path / "w.pt", fp16=False)), TINY).hash == h
    with torch.no_grad():
        m.layer3[1].conv2.weight[0, 0, 0, 0] += 1e-3
    assert sc.hash != h
    assert Scorer(_tiny(1), TINY).hash != h


def test_bench_model_runs():
    r = bench_model(TINY, batch=2, seconds=0.01, threads=1)
    assert r["width"] == 8 and r["input_size"] == 32 and r["batch"] == 2
    assert r["eager_ms_per_image"] > 0 and r["channels_last_ms_per_image"] > 0
