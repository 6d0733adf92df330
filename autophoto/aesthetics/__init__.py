"""Aesthetics: a transparent simulated rater (the stand-in for human judgements), dataset
loaders for the real AVA and CPC layouts, synthetic sets written in those layouts, the aesthetic
model (ResNet18 with blur pooling, Sec. 5), its ranking and robustness losses, training and
Table I.

The public names load on first use (the rater and the dataset loaders need no torch):
``from autophoto.aesthetics import Scorer, load_weights``.
"""

from .._lazy import exports

_MODEL = ("PRESETS", "AestheticNet", "BlurPool2d", "ModelPreset", "Scorer", "bench_model", "get_preset",
          "load_weights", "make_model", "preprocess", "save_weights", "weights_hash")
_LOSSES = ("AestheticLoss", "aesthetic_loss_step", "expo_loss", "exposure", "make_robustness_batch",
           "minimal_crop", "minimal_crop_tensor", "poorly_exposed", "rank_loss", "sim_loss")

__getattr__, __dir__, __all__ = exports(__name__, globals(), {
    **dict.fromkeys(_MODEL, ".model"),
    **dict.fromkeys(_LOSSES, ".losses"),
    "Rater": ".rater", "Panel": ".rater",
    "AVADataset": ".data", "CPCDataset": ".data",
    "make_ava_like": ".datagen", "make_cpc_like": ".datagen",
    "TrainConfig": ".train", "TrainResult": ".train",
})
