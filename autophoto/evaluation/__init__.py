"""Evaluation: the paper's Table II protocol (Sec. 6.2, 7) and the simulated user study (Sec. 7).

* :mod:`.names`: the methods' names, display order and labels, and the paper's rows (a leaf);
* :mod:`.protocol`: seeded start states shared by every method, :func:`evaluate` with
  checkpoint/resume, :func:`summarize` (success rate with its binomial standard error),
  :func:`table2_markdown` and :func:`merge_results`;
* :mod:`.paired`: :func:`compare`, runs evaluated from the same starts paired episode by
  episode (the paired difference of success rates and its standard error);
* :mod:`.study`: :func:`preference_study`, the "initial view vs captured photo" study with
  simulated participants drawn from the aesthetics :class:`~autophoto.aesthetics.rater.Panel`.
"""

from __future__ import annotations

from .names import FAMILY_LABELS, METHOD_LABELS, METHOD_ORDER, PAPER_TABLE_II
from .paired import compare, compare_markdown
from .protocol import (
    evaluate,
    load_results,
    merge_results,
    save_results,
    start_states,
    summarize,
    table2_markdown,
)
from .study import PAPER_STUDY, pairs_from_records, preference_study

__all__ = ["evaluate", "start_states", "summarize", "table2_markdown", "merge_results", "save_results",
           "load_results", "PAPER_TABLE_II", "METHOD_ORDER", "METHOD_LABELS", "FAMILY_LABELS",
           "preference_study", "pairs_from_records", "PAPER_STUDY", "compare", "compare_markdown"]
