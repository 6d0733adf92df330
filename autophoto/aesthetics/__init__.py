"""Aesthetics: a transparent simulated rater (the stand-in for human judgements), dataset
loaders for the real AVA and CPC layouts, and synthetic sets written in those layouts."""

# --- The aesthetic model and its losses (autophoto.aesthetics.model / .losses) ------------
# Imported lazily: the rater and the dataset loaders need no torch.
_MODEL_EXPORTS = {
    **dict.fromkeys(
        ("PRESETS", "AestheticNet", "BlurPool2d", "ModelPreset", "Scorer", "bench_model", "get_preset",
         "load_weights", "make_model", "preprocess", "save_weights", "weights_hash"),
        "autophoto.aesthetics.model",
    ),
    **dict.fromkeys(
        ("AestheticLoss", "aesthetic_loss_step", "expo_loss", "exposure", "make_robustness_batch",
         "minimal_crop", "minimal_crop_tensor", "poorly_exposed", "rank_loss", "sim_loss"),
        "autophoto.aesthetics.losses",
    ),
}


def __getattr__(name: str):
    if name in _MODEL_EXPORTS:
        import importlib

        return getattr(importlib.import_module(_MODEL_EXPORTS[name]), name)
    raise AttributeError(f"module 'autophoto.aesthetics' has no attribute {name!r}")
