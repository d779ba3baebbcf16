"""rlref theory: every theorem of the notes as an executable check, in one registry.

>>> from theory import run_theorem
>>> run_theorem("bellman-contraction").passed
True
"""

# Importing a theorem module registers its theorems, in the order of the book's chapters.
# isort: off
from . import planning as _planning  # noqa: F401
from . import learning as _learning  # noqa: F401
from . import bandits as _bandits  # noqa: F401
from . import continuous as _continuous  # noqa: F401
from . import deep_q as _deep_q  # noqa: F401
from . import policy_gradient as _policy_gradient  # noqa: F401
from . import continuous_control as _continuous_control  # noqa: F401
from . import mcts as _mcts  # noqa: F401
from . import contracts as _contracts  # noqa: F401

# isort: on
from . import strategies, symbolic
from .registry import Theorem, TheoremViolation, all_theorems, get, ids
from .runner import (
    CheckResult,
    example_source,
    hypothesis_test,
    register_profiles,
    run_all,
    run_theorem,
)

register_profiles()

__all__ = [
    "Theorem",
    "TheoremViolation",
    "CheckResult",
    "all_theorems",
    "get",
    "ids",
    "run_theorem",
    "run_all",
    "hypothesis_test",
    "example_source",
    "register_profiles",
    "strategies",
    "symbolic",
]
