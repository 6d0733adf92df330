"""Aesthetics: a transparent simulated rater (the stand-in for human judgements), dataset
loaders for the real AVA and CPC layouts, and synthetic sets written in those layouts."""
