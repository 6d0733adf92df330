"""Table I's reading (aesthetics/evaluate.py table1_reading): the words follow the numbers."""

from __future__ import annotations

import pytest

from autophoto.aesthetics.evaluate import table1_reading


def _row(cross, mse, mse_z, sp=0.8, acc=0.8):
    return {"ava_cross_view": cross, "min_crop_mse": mse, "min_crop_mse_z": mse_z, "furnished_spearman": sp,
            "furnished_small_margin_acc": acc}


def _table(**control):
    base = {"ours": _row(0.957, 0.050, 0.0125, sp=0.853, acc=0.893), "VEN-like": _row(0.904, 0.115, 0.016),
            "pixel statistics": _row(0.905, 0.025, 0.04, sp=0.704, acc=0.777)}
    base["pixel statistics"].update(control)
    return base


def test_the_reading_of_the_shipped_numbers():
    text = table1_reading(_table())
    assert "The control ties the VEN-like model (90.5 % against 90.4 %)" in text
    assert "ours beats the control (95.7 %)" in text
    assert "raw error is lower than ours (0.025 against 0.050); z-scored, it is higher (0.040 against 0.013)" in text
    # standard deviations from the two errors: sqrt(0.025 / 0.04) = 0.79 and sqrt(0.05 / 0.0125) = 2
    assert "spread less than ours over these views (standard deviation 0.79 against 2.00)" in text
    assert "Ours leads the control by 0.15 in Spearman" in text and "leads it by 11.6 points" in text
    assert text.count("\n* ") == 2 and text.startswith("* **Cross-view.**")


@pytest.mark.parametrize("cross, word", [(0.92, "beats"), (0.89, "trails"), (0.9049, "ties")])
def test_a_tie_is_within_one_point(cross, word):
    assert f"The control {word} the VEN-like model" in table1_reading(_table(ava_cross_view=cross))


def test_when_the_control_is_steadier_in_both_units_or_better_on_furnished_views_the_text_says_so():
    text = table1_reading(_table(min_crop_mse=0.06, min_crop_mse_z=0.01, furnished_spearman=0.9,
                                 furnished_small_margin_acc=0.95))
    assert "raw error is not lower than ours" in text and "z-scored, it is lower" in text
    assert "Ours trails the control by 0.05 in Spearman" in text and "trails it by 5.7 points" in text
    assert "spread" in table1_reading(_table()) and "spread" not in table1_reading(_table(min_crop_mse_z=0.0))
