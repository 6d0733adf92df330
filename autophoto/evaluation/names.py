"""Names of Table II: the methods, their display order and labels, the families, and the
paper's rows (AlZayer, Lin and Bala, IROS 2021, Table II).

A leaf: it imports nothing of the package, so the figures (:mod:`autophoto.viz`) and the
protocol read the same names without importing each other.
"""

from __future__ import annotations

# Display order of Table II and the labels of the paper's rows.
METHOD_ORDER = ("random", "rule-of-thirds", "greedy", "keyframe", "imitation", "autophoto")
METHOD_LABELS = {"random": "Random", "rule-of-thirds": "Rule of Thirds", "greedy": "Greedy",
                 "keyframe": "Key Frame", "imitation": "Imitation", "autophoto": "AutoPhoto"}
ALIASES = {"rule-thirds": "rule-of-thirds", "thirds": "rule-of-thirds", "rot": "rule-of-thirds",
           "key-frame": "keyframe", "key-frame-selection": "keyframe", "keyframes": "keyframe",
           "imitation-learning": "imitation", "il": "imitation", "bc": "imitation",
           "ours": "autophoto", "ppo": "autophoto", "auto-photo": "autophoto"}
FAMILY_ORDER = ("apartments", "lofts")
FAMILY_LABELS = {"apartments": "apartments (Gibson stand-in)", "lofts": "lofts (Replica stand-in)"}

PAPER_TABLE_II = {
    "citation": "AlZayer, Lin, Bala. AutoPhoto: Aesthetic Photo Capture using Reinforcement Learning. "
                "IROS 2021, Table II (success phi(s_T) > tau, %, +- binomial standard error; "
                "N = 2000 Gibson and 1800 Replica episodes)",
    "datasets": {"apartments": "Gibson", "lofts": "Replica"},  # our family -> the paper's dataset
    # method -> family -> (success %, standard error %)
    "success_pct": {
        "random": {"apartments": (13.3, 0.8), "lofts": (14.3, 0.8)},
        "rule-of-thirds": {"apartments": (19.1, 0.9), "lofts": (17.3, 0.9)},
        "greedy": {"apartments": (56.6, 1.1), "lofts": (56.2, 1.2)},
        "keyframe": {"apartments": (56.8, 1.1), "lofts": (56.6, 1.2)},
        "imitation": {"apartments": (57.8, 1.2), "lofts": (51.9, 1.1)},
        "autophoto": {"apartments": (81.7, 0.9), "lofts": (77.8, 1.0)},
    },
}


RULE_SEP = "@"  # 'greedy@actions': a baseline run under another budget rule (one Table II row each)


def split_rule(name: str) -> tuple[str, str | None]:
    """'greedy@actions' -> ('greedy', 'actions'); 'greedy' -> ('greedy', None)."""
    base, sep, rule = str(name).partition(RULE_SEP)
    return base, (rule if sep else None)


def canonical_method(name: str) -> str:
    """'Rule_of_Thirds' -> 'rule-of-thirds', 'key frame' -> 'keyframe' (unknown names lowered;
    a budget-rule suffix is dropped)."""
    c = split_rule(name)[0].strip().lower().replace("_", "-").replace(" ", "-")
    return ALIASES.get(c, c)


def method_label(name: str, limit: int | None = None) -> str:
    """The Table II label: 'Greedy', or 'Greedy (16 actions)' for a suffixed name."""
    c = canonical_method(name)
    label = METHOD_LABELS.get(c, split_rule(name)[0])
    rule = split_rule(name)[1]
    return label if rule is None else f"{label} ({limit if limit is not None else '?'} {rule})"


def method_sort_key(name: str):
    c = canonical_method(name)
    rule = split_rule(name)[1] or ""
    return (METHOD_ORDER.index(c), rule) if c in METHOD_ORDER else (len(METHOD_ORDER), str(name))


def family_sort_key(family: str):
    return (FAMILY_ORDER.index(family), "") if family in FAMILY_ORDER else (len(FAMILY_ORDER), family)


#: The paper's Table III (Sec. 7.5): success phi(s_T) > tau (%, +- binomial standard error) of
#: each ablation, Gibson / Replica (our apartments / lofts), in the paper's row order.
PAPER_TABLE_III = {
    "citation": "AlZayer, Lin, Bala. AutoPhoto (IROS 2021), Table III, Sec. 7.5 Ablation Studies",
    "success_pct": {  # variant -> family -> (success %, standard error %)
        "no-score-diff-exploration": {"apartments": (69.3, 1.0), "lofts": (58.4, 1.2)},
        "no-score-diff": {"apartments": (74.4, 1.0), "lofts": (66.7, 1.1)},
        "no-exploration": {"apartments": (72.1, 1.0), "lofts": (67.7, 1.1)},
        "no-lstm": {"apartments": (62.7, 1.1), "lofts": (55.4, 1.2)},
        "last-layer": {"apartments": (62.3, 1.1), "lofts": (62.1, 1.1)},
        "five-actions": {"apartments": (73.7, 1.0), "lofts": (72.8, 1.0)},
        "full": {"apartments": (81.7, 0.9), "lofts": (77.8, 1.0)},
    },
}

__all__ = ["PAPER_TABLE_III", "METHOD_ORDER", "METHOD_LABELS", "ALIASES", "FAMILY_ORDER", "FAMILY_LABELS", "PAPER_TABLE_II",
           "RULE_SEP", "split_rule", "canonical_method", "method_label", "method_sort_key", "family_sort_key"]
