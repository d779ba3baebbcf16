"""The grader judges realistic student code by the theorems: every bug caught, no false rejections.

The corpus in tests/submissions/ holds buggy submissions (each with one mistake students
make), correct alternatives written differently from the reference (loops, Gauss-Seidel
sweeps, other tie-breaking, other valid stopping rules, a notebook), and hostile ones
(tests/test_grading_sandbox.py). Grading uses a fixed Hypothesis seed, so each outcome is
deterministic; few examples per check keep it fast.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import subprocess
import sys
from pathlib import Path
from types import ModuleType, SimpleNamespace
from typing import Any

import pytest

import reference as ref
import theory
from theory.cli import main
from theory.grader.grading import (
    GRADED,
    GradeReport,
    grade,
    grade_file,
    read_submission,
    render_gradescope,
    render_text,
)
from theory.grader.starter import starter_notebook, starter_source

SUBMISSIONS = Path(__file__).parent / "submissions"
EXAMPLES = 30  # the grader's default (`rlref grade --examples`)


def defined_functions(path: Path) -> list[str]:
    """The graded functions a corpus file defines, in the order of the graded table."""
    tree = ast.parse(read_submission(path).source)
    names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    return [n for n in GRADED if n in names]


#: Files whose bug is a hang: a short time limit keeps their tests fast. Every other file
#: gets a generous limit, so that a loaded machine never turns a slow call into a failure.
HANGS = {"bug_pi_tie_cycle.py", "bug_vi_gamma_one_hangs.py"}


def run(
    name: str,
    time_limit: float | None = None,
    examples: int | None = None,
    **kwargs: Any,
) -> GradeReport:
    # A hang shows on its first example (and every timeout costs the time limit), so hangs
    # get few examples; every other bug gets the grader's default number.
    if examples is None:
        examples = 6 if name in HANGS else EXAMPLES
    path = SUBMISSIONS / name
    only = kwargs.pop("only", None) or defined_functions(path)
    limit = time_limit if time_limit is not None else (0.5 if name in HANGS else 5.0)
    return grade_file(path, only=only, examples=examples, time_limit=limit, **kwargs)


def load(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"corpus_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# ---------------------------------------------------------------- buggy submissions
#: Checks that catch a bug on some seeds only: they may fail too, without being required to.
#: value-q-consistency catches these two in 10 and 11 of 12 seeds at the grader's 30 examples
#: (the bug shows only where the drawn MDP's last or terminal state has a value to lose), and
#: which seed a run sees depends on the constants of every loaded module.
MAY_ALSO_FAIL = {
    "bug_terminal_bootstrapped.py": {"value-q-consistency"},
    "bug_pins_last_state.py": {"value-q-consistency"},
}
#: file -> (function, the checks that must catch its bug, text the report must show)
BUGS: dict[str, tuple[str, set[str], str]] = {
    "bug_missing_discount.py": (
        "bellman_optimality_backup",
        {
            "bellman-contraction",
            "value-iteration-rate",
            "bellman-optimality-backup-matches-reference",
        },
        "> gamma ||V - U||",
    ),
    "bug_max_wrong_axis.py": (
        "bellman_optimality_backup",
        {"bellman-contraction", "bellman-optimality-backup-matches-reference"},
        "expected (S,)",
    ),
    "bug_terminal_bootstrapped.py": (
        "policy_evaluation",
        {"policy-evaluation-matches-reference"},
        "gamma=1.0",
    ),
    "bug_inplace_backup.py": (
        "bellman_optimality_backup",
        {"bellman-contraction", "bellman-optimality-backup-matches-reference"},
        "modified its input V",
    ),
    "bug_stale_policy.py": (
        "value_iteration",
        {"value-iteration-matches-reference"},
        "q_from_v(mdp, value_iteration(...).V)",
    ),
    "bug_off_by_one_sweeps.py": (
        "iterative_policy_evaluation",
        {
            "iterative-evaluation-accuracy",
            "iterative-policy-evaluation-matches-reference",
        },
        "> tol",
    ),
    "bug_iterations_from_zero.py": (
        "value_iteration",
        {"value-iteration-matches-reference"},
        "iterations = 0",
    ),
    "bug_naive_stopping_rule.py": (
        "value_iteration",
        {
            "value-iteration-epsilon-optimal",
            "bellman-fixed-point",
            "value-iteration-matches-reference",
        },
        "> epsilon",
    ),
    "bug_double_q_one_table.py": (
        "double_q_learning",
        {"double-q-two-estimators"},
        "no sequence of coins makes Double Q-learning's updates",
    ),
    "bug_q_learning_bootstraps_terminal.py": (
        "q_learning",
        {"q-learning-converges"},
        # the replay of its updates with step size 1/N(s, a) fails first
        "but its updates with step size 1/N(s, a), written out, give",
    ),
    "bug_mc_every_visit.py": (
        "mc_prediction",
        {"mc-sample-average"},
        "mc_prediction(..., first_visit=True)",
    ),
    "bug_learning_global_rng.py": (
        "td0_prediction",
        {"td0-prediction-matches-reference"},
        "gave two results for the same seed",
    ),
    "bug_pins_last_state.py": (
        "policy_evaluation",
        {"policy-evaluation-matches-reference"},
        "expected (the reference) [0., 1.], got [0., 0.]",
    ),
    "bug_pi_tie_cycle.py": (
        "policy_iteration",
        {"policy-iteration-optimal", "policy-iteration-matches-reference"},
        "timed out after 0.5 s on this input: policy_iteration(mdp)",
    ),
    "bug_stochastic_policy_ignored.py": (
        "bellman_expectation_backup",
        {
            "bellman-expectation-contraction",
            "bellman-expectation-backup-matches-reference",
        },
        "raised «IndexError",
    ),
    "bug_greedy_float_policy.py": (
        "greedy_policy",
        {"policy-improvement", "greedy-policy-matches-reference"},
        "dtype float64",
    ),
    "bug_greedy_reward_only.py": (
        "greedy_policy",
        {"policy-improvement"},
        "greedy_policy picked action",
    ),
    "bug_q_wrong_state_index.py": (
        "q_from_v",
        {"value-q-consistency", "q-from-v-matches-reference"},
        "but Q^pi",
    ),
    "bug_policy_eval_transposed.py": (
        "policy_evaluation",
        {
            "policy-improvement",
            "value-q-consistency",
            "policy-evaluation-matches-reference",
        },
        "is not V^pi",
    ),
    "bug_lp_maximizes.py": (
        "linear_programming",
        {"planners-agree", "linear-programming-matches-reference"},
        "linear_programming raised",
    ),
    "bug_vi_gamma_one_hangs.py": (
        "value_iteration",
        {"planners-agree", "value-iteration-matches-reference"},
        "timed out after 0.5 s",
    ),
    "bug_pi_mutates_policy0.py": (
        "policy_iteration",
        {"policy-iteration-matches-reference"},
        "modified its input policy0",
    ),
    "bug_iterative_naive_threshold.py": (
        "iterative_policy_evaluation",
        {"iterative-evaluation-accuracy"},
        "> tol",
    ),
    "bug_gae_across_truncation.py": (
        "gae",
        {"gae-limits", "gae-matches-reference"},
        "after changing the later episodes",
    ),
    "bug_gae_truncation_as_termination.py": (
        "gae",
        {"gae-limits", "gae-matches-reference"},
        "gae returned",
    ),
    "bug_ppo_clips_advantage.py": (
        "ppo_clip_objective",
        {"ppo-clip", "ppo-clip-objective-matches-reference"},
        "ppo_clip_objective returned",
    ),
    "bug_ppo_max.py": (
        "ppo_clip_objective",
        {"ppo-clip", "ppo-clip-objective-matches-reference"},
        # the derivative on the fixed grid of ratios (r = 0.05, A = -1) fails first
        "d/dr ppo_clip_objective at r = ",
    ),
    "bug_reinforce_baseline_added.py": (
        "reinforce_loss",
        {"unbiased-baseline", "reinforce-loss-matches-reference"},
        "reinforce_loss returned",
    ),
    "bug_reward_to_go_across_episodes.py": (
        "reward_to_go",
        {"unbiased-baseline", "gae-limits", "reward-to-go-matches-reference"},
        "within each episode",
    ),
    "bug_softmax_score_no_mean.py": (
        "softmax_score",
        {"unbiased-baseline", "softmax-score-matches-reference"},
        "softmax_score returned",
    ),
    "bug_kl_reversed.py": (
        "categorical_kl",
        {"ppo-clip", "categorical-kl-matches-reference"},
        "categorical_kl returned",
    ),
    "bug_tanh_without_jacobian.py": (
        "tanh_gaussian_log_prob",
        {
            "score-function-mean-zero",
            "tanh-gaussian-density",
            "tanh-gaussian-log-prob-matches-reference",
        },
        "tanh_gaussian_log_prob returned",
    ),
    "bug_soft_value_without_alpha.py": (
        "soft_value",
        {"soft-value-matches-reference"},
        "soft_value returned",
    ),
    "bug_td_bootstraps_terminal.py": (
        "td_error",
        {"td-error-matches-reference"},
        "td_error returned",
    ),
    "bug_n_step_one_short.py": (
        "n_step_return",
        {
            "n-step-return-limits",
            "lambda-return-weights",
            "n-step-return-matches-reference",
        },
        "is not the TD(0) target",
    ),
    "bug_epsilon_greedy_first_max.py": (
        "epsilon_greedy_probs",
        {"epsilon-greedy-probs-matches-reference"},
        "expected [0.5, 0.5]",
    ),
    "bug_sample_average_off_by_one.py": (
        "sample_average_update",
        {
            "incremental-mean",
            "mcts-backup-incremental-mean",
            "sample-average-update-matches-reference",
        },
        "sample mean",
    ),
    "bug_vi_returns_tuple.py": (
        "value_iteration",
        {"value-iteration-epsilon-optimal", "value-iteration-matches-reference"},
        "is a tuple; expected a PlanningResult",
    ),
    "bug_ucb1_log_child_count.py": (
        "ucb1_score",
        {"ucb1-from-hoeffding", "ucb1-score-matches-reference"},
        "the radius sqrt(2 ln N(s) / N(s, a))",
    ),
    "bug_ucb1_unvisited_divides_by_zero.py": (
        "ucb1_score",
        {"ucb1-from-hoeffding", "ucb1-score-matches-reference"},
        "raised «ZeroDivisionError",
    ),
    "bug_puct_without_one_plus.py": (
        "puct_score",
        {"puct-score-matches-reference"},
        "expected (the reference)",
    ),
    "bug_mcts_backup_same_sign.py": (
        "mcts_backup",
        {"mcts-backup-matches-reference"},
        "with the return -g (the mover is player 1)",
    ),
    "bug_dqn_bootstraps_terminal.py": (
        "dqn_targets",
        {"double-dqn-reduces", "dqn-targets-matches-reference"},
        "dqn_targets returned",
    ),
    "bug_double_dqn_selects_with_target.py": (
        "double_dqn_targets",
        {"double-dqn-reduces", "double-dqn-targets-matches-reference"},
        "double_dqn_targets returned",
    ),
    "bug_projection_leaks_mass.py": (
        "categorical_projection",
        {"categorical-projection", "categorical-projection-matches-reference"},
        "the projection's total mass",
    ),
    "bug_per_weights_unnormalized.py": (
        "per_weights",
        {"per-weights-unbiased", "per-weights-matches-reference"},
        "per_weights returned",
    ),
    "bug_per_probabilities_ignore_alpha.py": (
        "per_probabilities",
        {"per-probabilities", "per-probabilities-matches-reference"},
        "per_probabilities returned",
    ),
    "bug_n_step_across_episode_end.py": (
        "n_step_targets",
        {"n-step-targets", "n-step-targets-matches-reference"},
        "n_step_targets returned",
    ),
    "bug_dueling_without_baseline.py": (
        "dueling_q",
        {"dueling-identifiability", "dueling-q-matches-reference"},
        "dueling_q returned",
    ),
    "bug_huber_tail_without_half_kappa.py": (
        "huber_loss",
        {"huber-is-clipped-error", "huber-loss-matches-reference"},
        "central difference of huber_loss",
    ),
    "bug_dqn_step_residual_gradient.py": (
        "linear_dqn_step",
        {
            "dqn-is-q-learning",
            "dqn-converges-on-tabular",
            "gradients-match-finite-differences",
            "linear-dqn-step-matches-reference",
        },
        "linear_dqn_step",
    ),
    "bug_polyak_reversed.py": (
        "polyak_update",
        {"target-updates", "polyak-update-matches-reference"},
        "polyak_update returned",
    ),
    "bug_stationary_right_eigenvector.py": (
        "stationary_distribution",
        {"stationary-distribution", "stationary-distribution-matches-reference"},
        "stationary_distribution returned",
    ),
    "bug_best_action_value_for_visits.py": (
        "best_action",
        {"best-action-matches-reference"},
        "with rule='visits' the move is one of",
    ),
}


def test_the_corpus_is_large_enough() -> None:
    assert len(BUGS) >= 15
    on_disk = {p.name for p in SUBMISSIONS.glob("bug_*.py")}
    assert on_disk == set(BUGS), (
        "every buggy submission has an expectation, and every expectation a file"
    )


def overlay(module: ModuleType, function: str) -> SimpleNamespace:
    names = {n: getattr(ref, n) for n in ref.__all__}
    names[function] = getattr(module, function)
    return SimpleNamespace(**names)


#: The bugs also graded with shrinking, to show that the report's counterexample is small:
#: one bug of each graded function of an MDP (shrinking an MDP is where smallness is at
#: stake), and the bugs whose report text names a shrunk input. Shrinking costs about 2.5x
#: the grading itself, so the other bugs are graded without it: the first failing example
#: shows what fails as well, and replays as well.
SHRUNK = {
    "bug_max_wrong_axis.py",  # bellman_optimality_backup
    "bug_stochastic_policy_ignored.py",  # bellman_expectation_backup
    "bug_pins_last_state.py",  # policy_evaluation; its text names the shrunk MDP's values
    "bug_off_by_one_sweeps.py",  # iterative_policy_evaluation
    "bug_iterations_from_zero.py",  # value_iteration
    "bug_greedy_float_policy.py",  # greedy_policy
    "bug_q_wrong_state_index.py",  # q_from_v
    "bug_pi_mutates_policy0.py",  # policy_iteration
    "bug_lp_maximizes.py",  # linear_programming
    "bug_gae_across_truncation.py",  # the texts of these three name a shrunk input
    "bug_ppo_max.py",
    "bug_epsilon_greedy_first_max.py",
}


def graded_bug(name: str, shrink: bool) -> tuple[str, GradeReport, str]:
    """Grade the bug ``name``; assert what fails and how the report says it."""
    function, must_fail, shown = BUGS[name]
    may_fail = MAY_ALSO_FAIL.get(name, set())
    report = run(name, checks=must_fail | may_fail, shrink=shrink)
    failed = {o.check_id for o in report.of(function) if not o.passed}
    assert must_fail <= failed <= must_fail | may_fail, (
        f"{name}: expected {sorted(must_fail)} to fail (perhaps {sorted(may_fail)} too), "
        f"failed {sorted(failed)}"
    )
    text = render_text(report)
    passed = len(must_fail | may_fail) - len(failed)
    assert f"FAIL  {function}  {passed}/{len(must_fail | may_fail)}" in text
    if shrink or name not in SHRUNK:
        assert shown in text
    for o in [o for o in report.of(function) if not o.passed]:
        assert o.message and o.hint
        # The statement of the broken theorem is in the report, next to its id.
        assert f"FAIL {function}: {o.check_id} ({o.title})" in text
    return function, report, text


def counterexample(o: Any) -> dict[str, Any]:
    """The input a failed check's counterexample (Python source) rebuilds."""
    ns: dict[str, Any] = {}
    exec(o.counterexample, ns)
    return {
        k: v
        for k, v in ns.items()
        if not k.startswith("__") and k not in ("np", "scipy", "TabularMDP")
    }


@pytest.mark.parametrize("name", sorted(BUGS))
def test_each_bug_is_caught(name: str) -> None:
    function, report, _ = graded_bug(name, shrink=False)
    # the buggy (not hostile) files are safe to import here
    module = load(SUBMISSIONS / name)
    for o in [o for o in report.of(function) if not o.passed]:
        # The counterexample is Python that rebuilds the input; pasted back, it reproduces the
        # failure: the theorem's check, run here on the student's function, raises (a
        # violation, or the student's own error). Not for a function that hangs, nor for a
        # mutation, which only the sandbox's copies reveal.
        example = counterexample(o)
        if (
            o.check_id in theory.ids()
            and "timed out" not in o.message
            and "modified its input" not in o.message
        ):
            with pytest.raises(Exception):  # noqa: B017
                theory.get(o.check_id).check(example, overlay(module, function))


@pytest.mark.parametrize("name", sorted(SHRUNK))
def test_the_counterexample_of_a_bug_is_small(name: str) -> None:
    function, report, _ = graded_bug(name, shrink=True)
    for o in [o for o in report.of(function) if not o.passed]:
        mdps = [v for v in counterexample(o).values() if isinstance(v, ref.TabularMDP)]
        # Shrinking makes it smaller than the largest MDP the strategies draw (6 states), but
        # where it stops depends on the examples drawn, which change with the constants in the
        # project's source (Hypothesis mixes them into its draws): a bound of 3 states held
        # until an unrelated module changed, and policy-improvement then stopped at 5.
        assert all(m.n_states <= 5 and m.n_actions <= 3 for m in mdps), o.counterexample


def test_every_shrunk_bug_is_a_bug_and_each_function_of_an_mdp_has_one() -> None:
    assert SHRUNK <= set(BUGS)
    of_mdps = {
        "bellman_optimality_backup",
        "bellman_expectation_backup",
        "policy_evaluation",
        "iterative_policy_evaluation",
        "value_iteration",
        "greedy_policy",
        "q_from_v",
        "policy_iteration",
        "linear_programming",
    }
    assert of_mdps <= {BUGS[name][0] for name in SHRUNK}


# ---------------------------------------------------------------- correct alternatives
CORRECT = [
    "correct_vectorized.py",
    "correct_loops.py",
    "correct_gauss_seidel.py",
    "correct_ties_last.py",
    "correct_a_priori_stopping.py",
    "correct_notebook.ipynb",
    "correct_notebook_jupyter.ipynb",
    "correct_td_and_bandits.py",
    "correct_learning.py",
    "correct_policy_gradient.py",
    "correct_mcts.py",
    "correct_deep_q_jax.py",
    "correct_continuous.py",
]


@pytest.mark.parametrize("name", CORRECT)
def test_correct_alternatives_get_full_marks(name: str) -> None:
    report = run(name, examples=5)
    assert report.functions(), name
    failures = [render_text(report)] if report.score != report.max_score else []
    assert not failures, failures[0]
    assert report.score == report.max_score > 0


def test_the_correct_submissions_cover_every_graded_function() -> None:
    others = (
        "correct_td_and_bandits.py",
        "correct_learning.py",
        "correct_policy_gradient.py",
        "correct_mcts.py",
        "correct_deep_q_jax.py",
        "correct_continuous.py",
    )
    elsewhere = {n for name in others for n in defined_functions(SUBMISSIONS / name)}
    tabular = [n for n in GRADED if n not in elsewhere]
    for name in ("correct_vectorized.py", "correct_loops.py"):
        assert defined_functions(SUBMISSIONS / name) == tabular
    assert set(tabular) | elsewhere == set(GRADED)


def test_by_default_the_functions_the_submission_defines_are_graded() -> None:
    report = grade(
        (SUBMISSIONS / "bug_sample_average_off_by_one.py").read_text(), examples=3
    )
    assert report.functions() == ["sample_average_update"]


def test_the_reference_itself_gets_full_marks() -> None:
    source = "import reference\n\n" + "\n".join(
        f"def {n}(*args, **kwargs):\n    return reference.{n}(*args, **kwargs)\n"
        for n in GRADED
    )
    report = grade(source, examples=3, time_limit=5.0)
    assert report.score == report.max_score, render_text(report)


# ---------------------------------------------------------------- the table and the report
def test_each_row_is_judged_by_the_registry_theorems_that_use_it() -> None:
    for name, row in GRADED.items():
        assert callable(getattr(ref, name))
        expected = [
            t.id
            for t in theory.all_theorems()
            if name in t.uses and all(u in GRADED for u in t.uses)
        ]
        contracts = [t for t in expected if theory.registry.is_contract(theory.get(t))]
        assert [t.id for t in row.theorems(contracts=True)] == expected
        assert [t.id for t in row.theorems()] == [
            t for t in expected if t not in contracts
        ]
        assert row.checks()[-1] is row.agreement and row.agreement.id.endswith(
            "-matches-reference"
        )
        assert row.agreement.id not in theory.ids(), (
            "agreement checks are the grader's, not the registry's"
        )
    assert {t.id for t in GRADED["value_iteration"].theorems()} >= {
        "bellman-fixed-point",
        "value-iteration-epsilon-optimal",
        "planners-agree",
    }


def test_a_missing_function_fails_its_checks_without_stopping_the_others() -> None:
    source = (
        (SUBMISSIONS / "correct_vectorized.py")
        .read_text()
        .replace("def greedy_policy", "def _unused")
    )
    report = grade(source, only=["q_from_v", "greedy_policy"], examples=5)
    assert report.passed("q_from_v") and not report.passed("greedy_policy")
    assert all(
        "defines no function greedy_policy" in o.message
        for o in report.of("greedy_policy")
    )


def test_a_function_imported_from_the_reference_scores_nothing() -> None:
    report = grade("from reference import q_from_v\n", only=["q_from_v"], examples=5)
    assert report.score == 0
    assert "the reference's own function" in report.of("q_from_v")[0].message


def test_a_syntax_error_fails_every_check_with_the_line() -> None:
    report = grade(
        "def q_from_v(mdp, V):\n    return (\n",
        only=["q_from_v", "greedy_policy"],
        examples=5,
    )
    assert report.score == 0 and len(report.outcomes) == 4
    assert all("syntax error at line" in o.message for o in report.outcomes)


def test_the_same_submission_and_seed_give_the_same_report_byte_for_byte() -> None:
    checks = ["bellman-contraction", "bellman-optimality-backup-matches-reference"]
    first = run("bug_missing_discount.py", seed=3, checks=checks)
    second = run("bug_missing_discount.py", seed=3, checks=checks)
    assert render_text(first) == render_text(second)
    assert json.dumps(render_gradescope(first)) == json.dumps(render_gradescope(second))
    assert "seconds" not in render_text(first)


def test_gradescope_results_have_the_autograder_format() -> None:
    report = run("bug_greedy_float_policy.py")
    results = render_gradescope(report)
    assert results["score"] == report.score == sum(t["score"] for t in results["tests"])
    assert {"name", "score", "max_score", "output", "visibility"} <= set(
        results["tests"][0]
    )
    failed = [t for t in results["tests"] if t["score"] < t["max_score"]]
    assert failed and "smallest counterexample" in failed[0]["output"]


def test_a_notebook_submission_is_its_code_cells_in_order() -> None:
    source = read_submission(SUBMISSIONS / "correct_notebook.ipynb").source
    assert source.index("def q_from_v") < source.index("def bellman_optimality_backup")
    assert "# (IPython) %matplotlib inline" in source
    assert (
        "A correct solution written in a notebook" not in source
    )  # markdown cells are left out


# ---------------------------------------------------------------- starter and command line
def test_starter_has_the_reference_signatures_and_docstrings(tmp_path: Path) -> None:
    text = starter_source()
    ns: dict[str, Any] = {}
    exec(compile(text, "starter.py", "exec"), ns)
    for name in GRADED:
        import inspect

        ours, theirs = (
            inspect.signature(ns[name]),
            inspect.signature(getattr(ref, name)),
        )
        assert list(ours.parameters) == list(theirs.parameters)
        assert [p.default for p in ours.parameters.values()] == [
            p.default for p in theirs.parameters.values()
        ]
        assert (inspect.getdoc(getattr(ref, name)) or "") in (
            inspect.getdoc(ns[name]) or ""
        )
        with pytest.raises(NotImplementedError):
            ns[name](*([None] * len(ours.parameters)))


def test_starter_notebook_is_a_valid_notebook() -> None:
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.reads(starter_notebook(["q_from_v", "value_iteration"]), as_version=4)
    nbformat.validate(nb)
    code = [c.source for c in nb.cells if c.cell_type == "code"]
    assert len(code) == 3 and code[1].startswith("def q_from_v(")


def test_cli_starter_then_grade_an_untouched_template(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    template = tmp_path / "hw.ipynb"
    assert main(["starter", "q_from_v", "greedy_policy", "-o", str(template)]) == 0
    out = tmp_path / "results.json"
    code = main(
        [
            "grade",
            str(template),
            "--only",
            "q_from_v",
            "greedy_policy",
            "--examples",
            "5",
            "--json",
            str(out),
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0, "grading ran, so the exit status is 0 whatever the score"
    assert "score: 0/4" in printed and "not implemented yet" in printed
    results = json.loads(out.read_text())
    assert results["score"] == 0 and len(results["tests"]) == 4


def test_no_shrink_reports_the_first_failing_example(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """`rlref grade --no-shrink` fails the same checks, each with an input that fails (not
    the smallest): here the report of the shrunk run is shorter."""
    sub = str(SUBMISSIONS / "bug_missing_discount.py")
    args = ["grade", sub, "--only", "bellman_optimality_backup", "--examples", "10"]
    assert main([*args, "--no-shrink"]) == 0
    unshrunk = capsys.readouterr().out
    assert main(args) == 0
    shrunk = capsys.readouterr().out
    fails = [
        line
        for line in shrunk.splitlines()
        if line.startswith("FAIL bellman_optimality_backup: ")
    ]
    assert fails and fails == [
        line for line in unshrunk.splitlines() if line.startswith("FAIL bell")
    ]
    assert len(shrunk) < len(unshrunk)


def test_cli_usage_errors_exit_non_zero(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["grade", str(tmp_path / "missing.py")]) == 2
    sub = SUBMISSIONS / "correct_vectorized.py"
    assert main(["grade", str(sub), "--only", "no_such_function"]) == 2
    assert main(["grade", str(sub), "--time-limit", "0"]) == 2
    assert main(["starter", "-o", str(tmp_path / "hw.txt")]) == 2
    assert main(["starter", "nope", "-o", str(tmp_path / "hw.py")]) == 2
    bad = tmp_path / "broken.ipynb"
    bad.write_text("{not json")
    assert main(["grade", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "no such" in err.lower() or "cannot read" in err
    assert "not graded: no_such_function" in err


def test_console_script_grades() -> None:
    rlref = Path(sys.executable).with_name("rlref")
    done = subprocess.run(
        [
            str(rlref),
            "grade",
            str(SUBMISSIONS / "bug_greedy_float_policy.py"),
            "--only",
            "greedy_policy",
        ]
        + ["--examples", "5", "--seed", "1"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "FAIL  greedy_policy  0/2" in done.stdout and "integer array" in done.stdout


# ---------------------------------------------------------------- input contracts
#: q_from_v, once validating V as the contract asks (naming the first bad entry) and once not.
Q_FROM_V = """
import numpy as np

def q_from_v(mdp, V):
    V = np.asarray(V, dtype=float)
    {check}
    return mdp.R + mdp.gamma * (mdp.dense_P() @ V)
"""
VALIDATES = """if V.shape != (mdp.n_states,):
        raise ValueError(f"V has shape {V.shape}")
    bad = np.flatnonzero(~np.isfinite(V))
    if bad.size:
        raise ValueError(f"V[{bad[0]}] is {V[bad[0]]}")"""


def _contract_outcome(check: str, contracts: bool) -> list[Any]:
    report = grade(
        Q_FROM_V.replace("{check}", check),
        examples=5,
        contracts=contracts,
        checks=["bellman-inputs-refused", "value-q-consistency"],
    )
    return [(o.check_id, o.passed) for o in report.outcomes]


def test_the_input_contracts_are_graded_only_when_asked() -> None:
    """By default an assignment's functions are judged by the algorithm's theorems alone;
    with ``contracts=True`` the input contract joins, and a ValueError the submission raises
    in the sandbox (the only way a refusal comes back from there) passes it, while a
    function that computes with NaN and a one-too-short V fails it."""
    lax = "pass"
    assert _contract_outcome(lax, False) == [("value-q-consistency", True)]
    assert _contract_outcome(lax, True) == [
        ("value-q-consistency", True),
        ("bellman-inputs-refused", False),
    ]
    assert _contract_outcome(VALIDATES, True) == [
        ("value-q-consistency", True),
        ("bellman-inputs-refused", True),
    ]
    assert "bellman-inputs-refused" not in [t.id for t in GRADED["q_from_v"].theorems()]
    assert "bellman-inputs-refused" in [
        t.id for t in GRADED["q_from_v"].theorems(contracts=True)
    ]
