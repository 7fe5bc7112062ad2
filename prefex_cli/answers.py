"""An answer to a pairwise comparison: A, B or about equal; and, with graded answers, its grade.

A graded answer (``learning.answers: graded``) is one of five grades: +2 "A clearly", +1 "A
slightly", 0 "about equal", -1 "B slightly", -2 "B clearly" (A walked first). Its answer is the
grade's sign; the files record the grade beside it (docs/session-format.md).
"""

from __future__ import annotations

import enum


class Answer(enum.StrEnum):
    A = "A"
    B = "B"
    EQUAL = "equal"


#: How a grade is written for people (the screen, ``prefex inspect``, the report).
GRADE_WORDS = {
    2: "A (clearly)",
    1: "A (slightly)",
    0: "about equal",
    -1: "B (slightly)",
    -2: "B (clearly)",
}


def answer_of_grade(grade: int) -> Answer:
    """The answer a grade makes: its sign (A for +1 and +2, B for -1 and -2, equal for 0)."""
    return Answer.A if grade > 0 else Answer.B if grade < 0 else Answer.EQUAL


def answer_words(answer: Answer | str, grade: int | None = None) -> str:
    """An answer as people read it: ``A``, ``B``, ``equal``, or with a grade ``A (clearly)``."""
    if grade is None:
        return str(answer)
    return GRADE_WORDS.get(grade, str(answer))
