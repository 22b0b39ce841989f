"""The paper's figures, transcribed, to set beside ours.

Source: *Discretizing Continuous Action Spaces for Optimal Decision Trees*
(``../shared/seed/000_5b30e46ac2c5f4b4.txt``). Tables 1 to 3 are copied from
its text. Figure 4 is a plot without numbers in the text; its points come from
the result files of the paper's code repository
(``mmjvanderkuil/discretising-continuous-action-spaces``,
``Experiment Analysis/data/exp1/{prune,no-prune}/mcc_uniform_n_action=N.txt``),
the Rust Broccoli's own output for each point. Figure 5 has no numbers at all;
only what section 5.4 says about it is kept. Times are the paper's machine's.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "FIGURE_4",
    "FIGURE_5_NOTES",
    "PAPER_SCORE_OFFSET",
    "TABLE_1",
    "TABLE_2",
    "TABLE_3",
    "Figure4Point",
    "Table1Row",
    "Table2Row",
    "Table3Row",
]

# The paper prints Pendulum returns without the 10000 the variant starts from
# (DESIGN 3.2): 9941.2 is printed as -58.8.
PAPER_SCORE_OFFSET: dict[str, float] = {"broccoli/penc": -10000.0}


@dataclass(frozen=True, slots=True)
class Figure4Point:
    """One point of Figure 4 (broccoli/mcc, depth 2): a uniform set, pruned or naive."""

    n_actions: int
    prune: bool
    score: float
    trees_considered: int
    seconds: float


# exp1/prune and exp1/no-prune, mcc_uniform_n_action=4..9 (runtimes printed in whole seconds).
FIGURE_4: tuple[Figure4Point, ...] = (
    Figure4Point(4, True, 94.90, 100_804, 3),
    Figure4Point(5, True, 95.85, 273_765, 9),
    Figure4Point(6, True, 96.58, 631_783, 21),
    Figure4Point(7, True, 97.27, 1_227_557, 41),
    Figure4Point(8, True, 97.34, 2_187_431, 74),
    Figure4Point(9, True, 97.51, 3_595_993, 122),
    Figure4Point(4, False, 94.90, 1_239_460, 48),
    Figure4Point(5, False, 95.85, 3_418_885, 134),
    Figure4Point(6, False, 96.58, 7_662_846, 305),
    Figure4Point(7, False, 97.27, 14_983_087, 601),
    Figure4Point(8, False, 97.34, 26_593_288, 1066),
    Figure4Point(9, False, 97.51, 43_909_065, 1749),
)


@dataclass(frozen=True, slots=True)
class Table1Row:
    """Table 1: score (as printed), trees considered, runtime (s), episode length."""

    env: str
    discretisation: str
    score: float
    trees_considered: float
    seconds: float
    episode_length: int


# Table 1: "Performance of the Broccoli algorithm regarding uniform and geometric action
# discretisations" (9 actions each).
TABLE_1: tuple[Table1Row, ...] = (
    Table1Row("broccoli/mcc", "uniform", 97.5, 3.60e6, 122.0, 559),
    Table1Row("broccoli/mcc", "geo-progression", 98.6, 3.40e6, 122.6, 657),
    Table1Row("broccoli/mcc", "geo-recession", 95.9, 3.54e6, 119.1, 404),
    Table1Row("broccoli/penc", "uniform", -58.8, 1.11e9, 4920.0, 30),
    Table1Row("broccoli/penc", "geo-progression", -58.8, 1.21e9, 5506.0, 30),
    Table1Row("broccoli/penc", "geo-recession", -58.9, 1.02e9, 4624.0, 30),
    Table1Row("broccoli/cpc", "uniform", 1e4, 3.07e6, 3.93, 10_000),
    Table1Row("broccoli/cpc", "geo-progression", 1e4, 10.08e6, 15.26, 10_000),
    Table1Row("broccoli/cpc", "geo-recession", 1e4, 3.79e6, 5.44, 10_000),
)


@dataclass(frozen=True, slots=True)
class Table2Row:
    """Table 2: the 8 sample searches (mean and max score, mean and min runtime) and the final."""

    env: str
    sample_mean_score: float
    sample_max_score: float
    final_score: float
    sample_mean_seconds: float
    sample_min_seconds: float
    final_seconds: float


# Table 2: "Performance of the Broccoli algorithm for action sampling from cheaper decision
# trees" (scores as printed; Pendulum without its 10000).
TABLE_2: tuple[Table2Row, ...] = (
    Table2Row("broccoli/mcc", 96.96, 98.66, 98.79, 27.17, 23.29, 230.86),
    Table2Row("broccoli/penc", -61.52, -59.57, -59.57, 946.35, 880.42, 5488.92),
    Table2Row("broccoli/cpc", 1e4, 1e4, 1e4, 2.563, 0.026, 0.73),
)


@dataclass(frozen=True, slots=True)
class Table3Row:
    """Table 3: unique sampled actions, actions in the final search, space reduction."""

    env: str
    unique_actions: int
    final_actions: int
    reduction: float


# Table 3: "Amount of actions considered in the 8 sample searches vs. the final search".
TABLE_3: tuple[Table3Row, ...] = (
    Table3Row("broccoli/mcc", 42, 11, 0.738),
    Table3Row("broccoli/cpc", 45, 9, 0.800),
    Table3Row("broccoli/penc", 44, 9, 0.795),
)

# Figure 5 ("Policy results of TD3-informed action sets with Broccoli") prints no numbers;
# section 5.4 says this about it.
FIGURE_5_NOTES: dict[str, str] = {
    "MountainCarContinuous-v0": (
        "worse than the static and cheap-tree sets although the gymnasium force (0.0015) "
        "should help; a pre-trained teacher was used"
    ),
    "Pendulum-v1": (
        "the most promising: the best tree close to the best of the paper; TD3 training "
        "1015 s plus all set searches about 339 s; one set (only negative actions) reached "
        "no goal"
    ),
    "CartPoleContinuous-v1": (
        "most sets found no tree reaching the maximum iterations: the teacher's actions "
        "collapse to about 1e-6"
    ),
}
