"""Every tree-search theorem's check can fail: each one catches a plausible bug.

The mutants live in ``mcts_mutants.py``; each test runs the theorem on the reference with
one of them planted (fixed seed, so deterministic), checks that it fails, that its
counterexample replays, and that the reference passes on it.
"""

from __future__ import annotations

from typing import Any

import mcts_mutants as mm
import pytest
from mutant_harness import assert_caught, theorems_of

MUTANTS: list[tuple[str, str, dict[str, Any]]] = [
    (
        "negamax-is-exact",
        "strict tolerance",
        {"optimal_actions": mm.optimal_actions_strict},
    ),
    (
        "best-action-breaks-ties-at-random",
        "always the first tie",
        {"best_action": mm.best_action_first_tie},
    ),
    (
        "best-action-breaks-ties-at-random",
        "value rule counts unvisited children",
        {"best_action": mm.best_action_value_ignores_unvisited},
    ),
    (
        "mcts-backup-is-mean",
        "advance resets the subtree",
        {"advance": mm.advance_fresh},
    ),
    (
        "mcts-backup-is-mean",
        "advance to another move",
        {"advance": mm.advance_wrong_child},
    ),
    (
        "mcts-backup-is-mean",
        "a reused root is dropped",
        {"uct_search": mm.uct_reuse_resets},
    ),
    (
        "mcts-backup-is-mean",
        "same sign for both players",
        {"mcts_backup": mm.backup_same_sign},
    ),
    (
        "mcts-backup-is-mean",
        "UCT backs up the same sign",
        {"uct_search": mm.uct_same_sign},
    ),
    (
        "uct-at-the-root-is-ucb1",
        "ln N(s, a) for ln N(s)",
        {"uct_search": mm.uct_log_child},
    ),
    (
        "uct-finds-minimax",
        "same sign for both players",
        {"uct_search": mm.uct_same_sign},
    ),
    (
        "uct-finds-minimax",
        "least visited root move",
        {"best_action": mm.best_action_least_visited},
    ),
    ("puct-with-exact-values", "no 1 + N(s, a)", {"puct_search": mm.puct_no_one}),
    (
        "puct-with-exact-values",
        "same sign for both players",
        {"puct_search": mm.puct_same_sign},
    ),
    (
        "ucb1-from-hoeffding",
        "ln N(s, a) for ln N(s)",
        {"ucb1_score": mm.ucb1_log_child},
    ),
    (
        "ucb1-from-hoeffding",
        "division by zero when unvisited",
        {"ucb1_score": mm.ucb1_divides_by_zero},
    ),
    (
        "negamax-is-exact",
        "bounds stored as exact values",
        {"negamax": mm.negamax_bounds_as_exact},
    ),
    ("negamax-is-exact", "no negation", {"negamax": mm.negamax_no_negation}),
    (
        "negamax-is-exact",
        "ties lost",
        {"optimal_actions": mm.optimal_actions_first_only},
    ),
    (
        "negamax-is-exact",
        "diagonals do not win",
        {"TicTacToe": mm.TicTacToeNoDiagonals},
    ),
    (
        "negamax-is-exact",
        "the anti-diagonal does not win",
        {"TicTacToe": mm.TicTacToeNoAntiDiagonal},
    ),
    (
        "sprague-grundy-nim",
        "nim_sum with | for xor",
        {"nim_sum": mm.nim_sum_or},
    ),
    (
        "sprague-grundy-nim",
        "the mex searched from 1",
        {"grundy": mm.grundy_mex_from_one},
    ),
    (
        "sprague-grundy-nim",
        "max + 1 for the mex",
        {"grundy": mm.grundy_max_plus_one},
    ),
    (
        "sprague-grundy-nim",
        "a move takes one object less",
        {"Nim": mm.NimTakesOneLess},
    ),
    (
        "connect-four-ends-at-four-in-a-row",
        "the anti-diagonal direction left out",
        {"ConnectFour": mm.ConnectFourNoAntiDiagonal},
    ),
    (
        "connect-four-ends-at-four-in-a-row",
        "the stone lands on top",
        {"ConnectFour": mm.ConnectFourStoneOnTop},
    ),
    (
        "visit-policy-is-tempered-counts",
        "N^tau for N^(1/tau)",
        {"visit_policy": mm.visit_policy_power_tau},
    ),
    (
        "visit-policy-is-tempered-counts",
        "ties lost at tau = 0",
        {"visit_policy": mm.visit_policy_first_argmax},
    ),
    (
        "visit-policy-is-tempered-counts",
        "overflow at small tau",
        {"visit_policy": mm.visit_policy_overflows},
    ),
    (
        "dirichlet-noise-mixes-the-prior",
        "epsilon and 1 - epsilon swapped",
        {"dirichlet_noise": mm.dirichlet_noise_swapped},
    ),
    (
        "dirichlet-noise-mixes-the-prior",
        "alpha ignored",
        {"dirichlet_noise": mm.dirichlet_noise_alpha_ignored},
    ),
    (
        "dirichlet-noise-mixes-the-prior",
        "the noise not normalized",
        {"dirichlet_noise": mm.dirichlet_noise_unnormalized},
    ),
    (
        "mdp-game-is-backward-induction",
        "the discount never multiplied by gamma",
        {"MDPGame": mm.MDPGameUndiscounted},
    ),
    (
        "worst-case-is-every-game",
        "the best reply for the worst",
        {"worst_case": mm.worst_case_best_reply},
    ),
    (
        "worst-case-is-every-game",
        "one perfect opponent for every one",
        {"worst_cases": mm.worst_cases_one_perfect},
    ),
    (
        "worst-case-is-every-game",
        "a position listed twice",
        {"reachable_states": mm.reachable_states_twice},
    ),
    (
        "negamax-is-exact",
        "a stored upper bound used only at alpha",
        {"negamax": mm.negamax_upper_bound_only_at_alpha},
    ),
    (
        "connect-four-ends-at-four-in-a-row",
        "render reads the wrong cell",
        {"ConnectFour": mm.ConnectFourRenderPower},
    ),
    (
        "connect-four-ends-at-four-in-a-row",
        "three players",
        {"ConnectFour": mm.ConnectFourThreePlayers},
    ),
    (
        "puct-with-exact-values",
        "the leaf value not turned to player 0's",
        {"puct_search": mm.puct_leaf_value_unsigned},
    ),
    (
        "random-rollout-is-uniform",
        "always the same move",
        {"random_rollout": mm.random_rollout_fixed_move},
    ),
]


@pytest.mark.parametrize(
    ("theorem_id", "bug", "overrides"),
    MUTANTS,
    ids=[f"{t}: {b}" for t, b, _ in MUTANTS],
)
def test_check_catches_the_bug(
    theorem_id: str, bug: str, overrides: dict[str, Any]
) -> None:
    assert_caught(theorem_id, bug, overrides, max_examples=60)


def test_every_mcts_theorem_has_a_mutant() -> None:
    assert {t for t, _, _ in MUTANTS} == theorems_of("theory.mcts")
