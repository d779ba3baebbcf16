"""The grader: ``rlref grade`` judges a student's functions by the registry's theorems.

- :mod:`theory.grader.grading`: the graded table ``GRADED``, the checks, the report;
- :mod:`theory.grader.sandbox`: the grading side of the sandbox (isolation, limits, killing);
- :mod:`theory.grader.worker`: the worker process that runs the submission, loaded by path;
- :mod:`theory.grader.starter`: student templates (``.py`` or notebook).
"""

from .grading import (
    DEADLINE,
    GRADED,
    CheckOutcome,
    GradedFunction,
    GradeReport,
    Submission,
    failed_report,
    grade,
    grade_file,
    read_submission,
    render_gradescope,
    render_text,
)
from .sandbox import Isolation, Sandbox, isolation

__all__ = [
    "DEADLINE",
    "GRADED",
    "CheckOutcome",
    "GradedFunction",
    "GradeReport",
    "Submission",
    "failed_report",
    "grade",
    "grade_file",
    "read_submission",
    "render_gradescope",
    "render_text",
    "Isolation",
    "Sandbox",
    "isolation",
]
