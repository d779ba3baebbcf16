"""rlref reference implementations: small, readable, typed, one concept per module.

The public API is the names below; everything else is an implementation detail.
"""

from . import (
    bandits,
    batched,
    continuous,
    continuous_control,
    dqn,
    exploration,
    features,
    games,
    learning,
    mcts,
    policy_gradient,
    replay,
    td,
)

# Each module's __all__ is part of the public API.
from .bandits import *  # noqa: F403
from .batched import *  # noqa: F403
from .bellman import (
    bellman_expectation_backup,
    bellman_optimality_backup,
    greedy_policy,
    max_over_actions,
    policy_matrix,
    q_from_v,
)
from .builders import grid_world_mdp, random_sparse_mdp
from .continuous import *  # noqa: F403
from .continuous_control import *  # noqa: F403
from .dqn import *  # noqa: F403
from .exploration import *  # noqa: F403
from .features import *  # noqa: F403
from .games import *  # noqa: F403
from .learning import *  # noqa: F403
from .mcts import *  # noqa: F403
from .mdp import TabularMDP
from .planning import (
    PlanningResult,
    gauss_seidel_value_iteration,
    iterative_policy_evaluation,
    linear_programming,
    markov_chain,
    modified_policy_iteration,
    policy_evaluation,
    policy_iteration,
    proper_policy,
    value_iteration,
)
from .policy_gradient import *  # noqa: F403
from .replay import *  # noqa: F403
from .td import *  # noqa: F403

__all__ = [
    "TabularMDP",
    "PlanningResult",
    "q_from_v",
    "max_over_actions",
    "bellman_optimality_backup",
    "bellman_expectation_backup",
    "greedy_policy",
    "policy_matrix",
    "markov_chain",
    "policy_evaluation",
    "iterative_policy_evaluation",
    "value_iteration",
    "gauss_seidel_value_iteration",
    "modified_policy_iteration",
    "policy_iteration",
    "linear_programming",
    "proper_policy",
    "random_sparse_mdp",
    "grid_world_mdp",
]

for _module in (
    exploration,
    td,
    learning,
    batched,
    bandits,
    continuous,
    features,
    dqn,
    replay,
    games,
    mcts,
    policy_gradient,
    continuous_control,
):
    __all__ += _module.__all__
