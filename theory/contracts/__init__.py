"""Input contracts as theorems: invalid input is refused, naming what is wrong and where.

DESIGN.md fixes the data model's contract: "Anything invalid (rows not summing to 1,
negative or NaN entries, wrong shapes, gamma outside [0, 1], a policy of the wrong shape)
raises ``ValueError`` naming what is wrong and where", and graders and other tools rely on
it. Each theorem here draws valid inputs, corrupts them in the ways its statement lists,
and asks through :func:`theory._judging.refuses` for a ``ValueError`` whose message names
the offending argument and, where an array holds bad entries, the first of them (two are
planted, so that naming the last or the second is told apart from naming the first).

``rlref check`` and the book run them like every theorem; ``rlref grade --contracts``
grades a student's functions by them too (an assignment asks for the algorithm, so by
default they are left out). In the grader's sandbox a student's ``ValueError`` comes back
as :class:`theory.registry.ImplementationRaised` and counts as a refusal. What a check asks
of a message is the name of the argument and the index of the first bad entry, never the
reference's wording.
"""

from __future__ import annotations

# isort: off
from . import bellman as _bellman  # noqa: F401
from . import planning as _planning  # noqa: F401
from . import td as _td  # noqa: F401
from . import learning as _learning  # noqa: F401
from . import bandits as _bandits  # noqa: F401
from . import exploration as _exploration  # noqa: F401
from . import continuous as _continuous  # noqa: F401
from . import continuous_control as _continuous_control  # noqa: F401
from . import features as _features  # noqa: F401
from . import dqn as _dqn  # noqa: F401
from . import replay as _replay  # noqa: F401
from . import policy_gradient as _policy_gradient  # noqa: F401
from . import games as _games  # noqa: F401
from . import mcts as _mcts  # noqa: F401
# isort: on
