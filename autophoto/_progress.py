"""Progress bars (a leaf: tqdm and the standard library only).

:func:`tqdm` is ``tqdm.auto.tqdm``: the notebook bar in a Jupyter kernel that has ipywidgets, the
text bar everywhere else, without the warning tqdm prints when a kernel lacks ipywidgets (the
tutorial runs without them, and the warning would sit in every notebook's first cell). tqdm reads
``TQDM_*`` environment variables as defaults; ``TQDM_DISABLE=1`` turns every bar off here even
where a caller passes ``disable=False`` (tqdm's own default would lose to that), as the
documentation build needs for its executed pages.
"""

from __future__ import annotations

import functools
import os
import warnings


@functools.cache
def _bar_class():
    from tqdm import TqdmWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TqdmWarning)
        from tqdm.auto import tqdm as cls  # noqa: TID251 - the one import of tqdm.auto, quietly
    return cls


def tqdm(*args, **kwargs):
    """A progress bar, as ``tqdm.auto.tqdm(*args, **kwargs)`` makes it (off under ``TQDM_DISABLE``)."""
    if os.environ.get("TQDM_DISABLE", "").strip().lower() in ("1", "true", "yes", "on"):
        kwargs["disable"] = True
    return _bar_class()(*args, **kwargs)


__all__ = ["tqdm"]
