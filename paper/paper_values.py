"""The paper's Tables II and III as printed (Zhang et al., IEEE TIE 2018, p. 4173-4174), and the units we infer.

paper/paper_tables.txt is the text of both tables as extracted from the PDF (the
"ell" glyph came out as U+FFFD); tests/test_paper.py parses it independently and
checks these numbers against it.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperRow:
    overshoot: float  # the "Overshoot" column, % of the step (inferred)
    offset: float  # the "Offset" column, mrad (inferred)
    ise: float  # the "ISE" column, mrad^2 s (inferred)


# (block, parameter) -> row; the parameter is the paper's own label.
TABLE_II: dict[tuple[str, str], PaperRow] = {
    ("PD", "kp = 0.3"): PaperRow(0.00, -20.21, 751.14),
    ("PD", "kp = 0.5"): PaperRow(8.68, 19.87, 425.32),
    ("PD", "kp = 0.7"): PaperRow(4.90, -7.56, 176.71),
    ("PD", "kp = 0.9"): PaperRow(68.08, 4.40, 114.31),
    ("tau", "τ = 0"): PaperRow(25.72, -4.04, 133.68),
    ("tau", "τ = −0.05"): PaperRow(26.39, -3.34, 141.67),
    ("tau", "τ = −0.1"): PaperRow(33.74, -2.63, 46.29),
    ("tau", "τ = −0.15"): PaperRow(44.97, -0.52, 10.45),
    ("ell", "ℓ = 1"): PaperRow(33.74, -2.63, 46.29),
    ("ell", "ℓ = 1.05"): PaperRow(73.30, -2.28, 23.66),
    ("ell", "ℓ = 1.1"): PaperRow(57.70, -1.23, 10.77),
    ("ell", "ℓ = 1.15"): PaperRow(88.33, -1.58, 17.45),
    ("k1", "k1 = 0.3"): PaperRow(42.05, 2.29, 56.88),
    ("k1", "k1 = 0.4"): PaperRow(52.45, 0.18, 23.54),
    ("k1", "k1 = 0.5"): PaperRow(57.70, -1.23, 10.77),
    ("k1", "k1 = 0.6"): PaperRow(66.28, 0.53, 9.26),
}

TABLE_III: dict[tuple[str, str], PaperRow] = {
    ("OC", "OC1"): PaperRow(9.86, -3.69, 27.18),
    ("OC", "OC2"): PaperRow(7.90, -1.93, 18.53),
    ("FTC", "FTC1"): PaperRow(52.45, 0.18, 23.54),
    ("FTC", "FTC2"): PaperRow(44.97, -0.52, 10.45),
}

# The paper prints no units. One inference covers all three columns: the error is
# expressed in mrad. Overshoot is in % of the 0.5 rad step (PD kp = 0.9 at 68 % is
# an ordinary PD overshoot; 68 mrad would be 14 %, also possible, so this is the
# weaker of the three). Offset in mrad: -0.52 to -20 mrad is 0.3 to 13 link encoder
# counts (1.534 mrad each), a range a real quantised loop shows; in rad they would
# exceed the 0.5 rad step. ISE in mrad^2 s (10^-6 rad^2 s), the unit an error in mrad
# gives: 751 mrad^2 s over one 1.257 s period is an RMS error of 24 mrad (5 % of the
# 0.5 rad amplitude) for the weakest PD; 10^-5 would make it 77 mrad, also possible.
UNITS = {
    "overshoot": ("%", 1.0),  # (unit, factor from our SI value: % stays %)
    "offset": ("mrad", 1e3),
    "ise": ("mrad² s", 1e6),
}
UNITS_NOTE = (
    "The paper prints no units; we infer that its error is in mrad throughout: overshoot in % of the step, "
    "offset in mrad (−0.52 … −20.2 mrad is 0.3 … 13 link encoder counts of 1.534 mrad; in rad it would exceed "
    "the 0.5 rad step), ISE in mrad² s = 10⁻⁶ rad² s (751 mrad² s over one 1.257 s period is an RMS error of "
    "24 mrad, 5 % of the amplitude, for the weakest PD). These are inferences: the trend columns do not depend "
    "on them, the side-by-side magnitudes do."
)

# Internal consistency of the printed tables: rows that are the same setting print the same numbers.
SAME_SETTING = (
    (("tau", "τ = −0.1"), ("ell", "ℓ = 1")),  # tau = -0.1, ell = 1, K = [0.5, ...]
    (("ell", "ℓ = 1.1"), ("k1", "k1 = 0.5")),  # the k1 sweep runs at ell = 1.1
    (("k1", "k1 = 0.4"), ("FTC", "FTC1")),  # FTC1: K = [0.4, ...], ell = 1.1, tau = -0.1
    (("tau", "τ = −0.15"), ("FTC", "FTC2")),  # FTC2: K = [0.5, ...], ell = 1, tau = -0.15
)


def paper_row(block: str, parameter: str) -> PaperRow:
    return TABLE_II.get((block, parameter)) or TABLE_III[(block, parameter)]
