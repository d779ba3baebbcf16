"""Input checks and contracts of the deep chapters' array math (reference/replay.py,
reference/dqn.py, reference/policy_gradient.py, reference/continuous_control.py) that the
theorems leave to the tests.

``make mutate`` plants one-line changes in these checks (``|`` for ``&``, ``<`` for ``<=``,
the first offending index for the second, a bound moved by one); the theorems only feed
valid inputs, so each check is pinned here: the bad input just outside the valid range is
refused with a ValueError whose message is matched exactly (with the bad entry not the
first, so that ``[0]``, ``[1]`` and ``[-1]`` are told apart), and the input at the edge of
the range is accepted (a discount of 1, a temperature of 0, a capacity of 1, ...).
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

import reference as ref
from reference import TabularMDP


def _raises(fn, *args, match: str, **kwargs) -> None:  # type: ignore[no-untyped-def]
    """fn(*args, **kwargs) raises ValueError with a message that matches ``match`` (a regex)."""
    with pytest.raises(ValueError, match=match):
        fn(*args, **kwargs)


def _mdp(S: int = 3, A: int = 2, gamma: float = 0.9) -> TabularMDP:
    rng = np.random.default_rng(0)
    return TabularMDP(
        rng.dirichlet(np.ones(S), size=(S, A)), rng.normal(size=(S, A)), gamma
    )


# ================================================================ reference/replay.py
def _stream(T: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.arange(1.0, T + 1), np.zeros(T, dtype=bool), np.zeros(T, dtype=bool)


def test_replay_flags_must_be_booleans_of_one_per_transition() -> None:
    r, term, trunc = _stream()
    _raises(
        ref.n_step_transitions,
        r,
        np.zeros(3, dtype=int),
        trunc,
        0.9,
        1,
        match=r"^terminated_t must be booleans, got dtype int64$",
    )
    for dtype in ("U1", "S1", "datetime64[s]"):
        _raises(
            ref.n_step_transitions,
            r,
            term,
            np.zeros(3, dtype=dtype),
            0.9,
            1,
            match=rf"^truncated_t must be booleans, got dtype {re.escape(str(np.dtype(dtype)))}$",
        )
    for T in (2, 4):
        _raises(
            ref.n_step_transitions,
            r,
            term,
            np.zeros(T, dtype=bool),
            0.9,
            1,
            match=rf"^truncated_t must have shape \(3,\) \(one flag per transition\), got \({T},\)$",
        )


@pytest.mark.parametrize("gamma", [0, 0.0, 1, 1.0, 0.5, np.float64(1.0)])
def test_replay_accepts_every_discount_in_the_unit_interval(gamma: float) -> None:
    r, term, trunc = _stream()
    R, discount, last = ref.n_step_transitions(r, term, trunc, gamma, 2)
    g = float(gamma)
    assert np.allclose(R, [1 + 2 * g, 2 + 3 * g, 3])
    assert np.allclose(discount, [g**2, g**2, g])
    assert last.tolist() == [1, 2, 2]


@pytest.mark.parametrize(
    "gamma", [-0.5, -1e-9, 1.0 + 1e-9, 1.5, 2.0, True, "0.5", None]
)
def test_replay_refuses_a_discount_outside_the_unit_interval(gamma: object) -> None:
    r, term, trunc = _stream()
    _raises(
        ref.n_step_transitions,
        r,
        term,
        trunc,
        gamma,
        2,
        match=rf"^gamma must be a number in \[0, 1\], got {re.escape(repr(gamma))}$",
    )


def test_replay_needs_a_transition_and_a_positive_integer_n() -> None:
    _raises(
        ref.n_step_transitions, [], [], [], 0.9, 1, match="^r_t must hold at least one"
    )
    # T = 1 is a stream
    R, discount, last = ref.n_step_transitions([2.0], [False], [False], 0.5, 1)
    assert R.tolist() == [2.0] and discount.tolist() == [0.5] and last.tolist() == [0]
    r, term, trunc = _stream()
    for n in (0, -1, True, 2.0, "2"):
        _raises(
            ref.n_step_transitions,
            r,
            term,
            trunc,
            0.9,
            n,
            match=rf"^n must be a positive integer, got {re.escape(repr(n))}$",
        )
    R, _, _ = ref.n_step_transitions(r, term, trunc, 0.5, np.int64(1))
    assert R.tolist() == [1.0, 2.0, 3.0]


def test_n_step_targets_need_one_row_of_action_values_per_transition() -> None:
    r, term, trunc = _stream()
    for shape in ((2, 2), (4, 2), (3, 0)):
        _raises(
            ref.n_step_targets,
            r,
            term,
            trunc,
            np.zeros(shape),
            0.5,
            1,
            match=rf"^q_next_t must have shape \(3, A\) with A >= 1, got \({shape[0]}, {shape[1]}\)$",
        )
    # one action is enough
    y = ref.n_step_targets(r, term, trunc, np.array([[1.0], [2.0], [4.0]]), 0.5, 1)
    assert np.allclose(y, [1.5, 3.0, 5.0])


def test_per_probabilities_need_positive_priorities() -> None:
    msg = "^priorities must be a non-empty 1-D array of positive numbers$"
    _raises(ref.per_probabilities, np.zeros(0), 0.5, match=msg)
    _raises(ref.per_probabilities, np.array([1.0, 0.0, 2.0]), 0.5, match=msg)
    _raises(ref.per_probabilities, np.array([1.0, -1.0, 2.0]), 0.5, match=msg)
    # priorities below 1 (and one priority alone) are valid
    assert np.allclose(ref.per_probabilities(np.array([0.25, 0.75]), 1.0), [0.25, 0.75])
    assert np.allclose(ref.per_probabilities(np.array([0.5]), 0.5), [1.0])
    for alpha in (-0.1, 1.1, True):
        _raises(
            ref.per_probabilities,
            np.array([1.0, 2.0]),
            alpha,
            match=rf"^alpha must be a number in \[0, 1\], got {re.escape(repr(alpha))}$",
        )
    assert np.allclose(ref.per_probabilities(np.array([1.0, 3.0]), 0), [0.5, 0.5])


def test_per_weights_need_a_distribution_with_positive_entries() -> None:
    msg = "^probs must be a non-empty 1-D array of positive probabilities summing to 1$"
    _raises(ref.per_weights, np.zeros(0), 0.5, match=msg)
    _raises(ref.per_weights, np.array([0.5, 0.0, 0.5]), 0.5, match=msg)
    _raises(ref.per_weights, np.array([0.75, -0.25, 0.5]), 0.5, match=msg)
    _raises(ref.per_weights, np.array([0.5, 0.5 + 1e-6]), 0.5, match=msg)
    _raises(ref.per_weights, np.array([0.5, 0.5 - 1e-6]), 0.5, match=msg)
    # within 1e-9 of a sum of 1, and one item alone, are distributions
    w = ref.per_weights(np.array([0.2, 0.8 + 5e-10]), 1.0)
    assert np.allclose(w, [1.0, 0.25])
    assert ref.per_weights(np.array([1.0]), 0.5).tolist() == [1.0]
    for beta in (-0.1, 1.5, True):
        _raises(
            ref.per_weights,
            np.array([0.5, 0.5]),
            beta,
            match=rf"^beta must be a number in \[0, 1\], got {re.escape(repr(beta))}$",
        )


# ---------------------------------------------------------------- the sum tree
@pytest.mark.parametrize("capacity", [0, -1, True, 2.0, "2"])
def test_sum_tree_capacity_must_be_a_positive_integer(capacity: object) -> None:
    _raises(
        ref.SumTree,
        capacity,
        match=rf"^capacity must be a positive integer, got {re.escape(repr(capacity))}$",
    )


@pytest.mark.parametrize(
    ("capacity", "first_leaf"),
    [(1, 1), (2, 2), (3, 4), (4, 4), (5, 8), (8, 8), (9, 16)],
)
def test_sum_tree_leaves_start_at_the_smallest_power_of_two(
    capacity: int, first_leaf: int
) -> None:
    """SumTree's docstring: the leaves are nodes L .. L + capacity - 1, with L the smallest
    power of two >= capacity, and the heap has 2 L nodes (node 0 unused)."""
    tree = ref.SumTree(capacity)
    assert tree.first_leaf == first_leaf
    assert tree.nodes.shape == (2 * first_leaf,) and not tree.nodes.any()


def test_a_sum_tree_of_capacity_one() -> None:
    tree = ref.SumTree(1)
    assert tree.first_leaf == 1 and tree.nodes.shape == (2,)
    tree.update(0, 2.5)
    assert tree.total == 2.5
    assert tree.find(np.array([0.0, 1.0, 2.5])).tolist() == [0, 0, 0]
    tree = ref.SumTree(np.int64(3))
    assert tree.capacity == 3 and tree.first_leaf == 4


@pytest.mark.parametrize("index", [-1, 5, 6, 8, True, 1.0, "1"])
def test_sum_tree_update_names_the_valid_indices(index: object) -> None:
    tree = ref.SumTree(5)
    _raises(
        tree.update,
        index,
        1.0,
        match=rf"^index must be an integer in 0\.\.4, got {re.escape(repr(index))}$",
    )


@pytest.mark.parametrize("priority", [-1.0, -1e-300, np.inf, np.nan, True, "1"])
def test_sum_tree_priorities_must_be_finite_and_nonnegative(priority: object) -> None:
    tree = ref.SumTree(3)
    _raises(
        tree.update,
        1,
        priority,
        match=rf"^priority must be a finite number >= 0, got {re.escape(repr(priority))}$",
    )


def test_sum_tree_accepts_the_first_and_last_index_and_priority_zero() -> None:
    tree = ref.SumTree(5)
    tree.update(0, 1)
    tree.update(4, np.float64(3.0))
    tree.update(2, 0.0)
    assert tree.priorities().tolist() == [1.0, 0.0, 0.0, 0.0, 3.0]
    assert tree.total == 4.0


def test_sum_tree_find_refuses_an_empty_tree_and_masses_outside_the_total() -> None:
    tree = ref.SumTree(3)
    _raises(tree.find, np.array([0.0]), match="^the tree is empty")
    tree.update(1, 0.5)  # a total below 1 is not empty
    assert tree.find(np.array([0.0, 0.25, 0.5])).tolist() == [1, 1, 1]
    for bad in ([0.1, -0.1], [0.1, 0.6]):
        _raises(
            tree.find, np.array(bad), match=r"^mass must lie in \[0, total = 0\.5\]$"
        )


@pytest.mark.parametrize("batch_size", [0, -2, True, 2.0])
def test_sum_tree_sample_needs_a_positive_batch(batch_size: object) -> None:
    tree = ref.SumTree(2)
    tree.update(0, 1.0)
    _raises(
        tree.sample,
        batch_size,
        np.random.default_rng(0),
        match=rf"^batch_size must be a positive integer, got {re.escape(repr(batch_size))}$",
    )
    assert tree.sample(1, np.random.default_rng(0)).tolist() == [0]


# ================================================================ reference/dqn.py
def test_dqn_targets_need_one_discount_and_one_row_of_values_per_reward() -> None:
    r = np.zeros(2)
    for n in (1, 3):
        _raises(
            ref.dqn_targets,
            r,
            np.ones(n),
            np.zeros((2, 2)),
            match=rf"^discount_t must have the shape of r_t \(2,\), got \({n},\)$",
        )
    for shape in ((1, 2), (3, 2), (2, 0)):
        _raises(
            ref.dqn_targets,
            r,
            np.ones(2),
            np.zeros(shape),
            match=rf"^q_t must have shape \(2, A\) with A >= 1, got \({shape[0]}, {shape[1]}\)$",
        )
        _raises(
            ref.double_dqn_targets,
            r,
            np.ones(2),
            np.zeros(shape),
            np.zeros(shape),
            match=rf"^q_t_target must have shape \(2, A\) with A >= 1, got \({shape[0]}, {shape[1]}\)$",
        )
    # one action, and a batch of one
    assert ref.dqn_targets([1.0, 2.0], [0.5, 1.0], [[2.0], [4.0]]).tolist() == [
        2.0,
        6.0,
    ]
    assert ref.dqn_targets([1.0], [1.0], [[2.0, 3.0]]).tolist() == [4.0]


@pytest.mark.parametrize(
    ("discount", "where", "value"),
    [
        ([1.0, 0.0, 1.5, -0.5], 2, "1.5"),
        ([0.0, 1.0, -0.5, 1.5], 2, "-0.5"),
        ([0.5, 2.5, 3.0], 1, "2.5"),
        ([0.5, -0.5, 0.5], 1, "-0.5"),
        ([0.5, 1.5, 0.5], 1, "1.5"),
    ],
)
def test_dqn_targets_name_the_first_discount_outside_the_unit_interval(
    discount: list[float], where: int, value: str
) -> None:
    n = len(discount)
    for fn, extra in (
        (ref.dqn_targets, ()),
        (ref.double_dqn_targets, (np.zeros((n, 2)),)),
    ):
        _raises(
            fn,
            np.zeros(n),
            np.array(discount),
            np.zeros((n, 2)),
            *extra,
            match=rf"^discount_t\[{where}\] = {value} is not in \[0, 1\]$",
        )


def test_dqn_targets_accept_discounts_zero_and_one() -> None:
    y = ref.dqn_targets([1.0, 1.0], [0.0, 1.0], [[5.0, 2.0], [3.0, 4.0]])
    assert y.tolist() == [1.0, 5.0]
    y = ref.double_dqn_targets(
        [1.0, 1.0], [0.0, 1.0], [[5.0, 2.0], [3.0, 4.0]], [[0.0, 1.0], [1.0, 0.0]]
    )
    assert y.tolist() == [1.0, 4.0]


def test_double_dqn_targets_need_online_values_of_the_target_shape() -> None:
    for shape in ((2, 1), (2, 3), (1, 2), (3, 2)):
        _raises(
            ref.double_dqn_targets,
            np.zeros(2),
            np.ones(2),
            np.zeros((2, 2)),
            np.zeros(shape),
            match=rf"^q_t_online must have the shape of q_t_target \(2, 2\), got \({shape[0]}, {shape[1]}\)$",
        )


@pytest.mark.parametrize("fn", [ref.huber_loss, ref.huber_grad])
def test_huber_kappa_must_be_positive_and_finite(fn) -> None:  # type: ignore[no-untyped-def]
    for kappa in (True, "1", None):
        _raises(
            fn,
            np.zeros(2),
            kappa,
            match=rf"^kappa must be a positive number, got {re.escape(repr(kappa))}$",
        )
    for kappa in (0.0, -1.0, -0.5, np.inf, -np.inf, np.nan):
        _raises(
            fn,
            np.zeros(2),
            kappa,
            match=rf"^kappa must be a positive finite number, got {re.escape(repr(kappa))}$",
        )


def test_huber_accepts_small_kappa_and_integer_kappa() -> None:
    delta = np.array([-1.0, 0.1, 2.0])
    assert np.allclose(ref.huber_grad(delta, 0.5), [-0.5, 0.1, 0.5])
    assert np.allclose(ref.huber_loss(delta, 0.5), [0.375, 0.005, 0.875])
    assert np.allclose(ref.huber_grad(delta, 2), [-1.0, 0.1, 2.0])
    assert np.allclose(ref.huber_grad(delta, np.float32(1e-3)), [-1e-3, 1e-3, 1e-3])
    # the documented default kappa = 1 (Mnih et al.'s error clipping, dqn.huber_loss)
    assert np.allclose(ref.huber_grad(delta), [-1.0, 0.1, 1.0])
    assert np.allclose(ref.huber_loss(delta), [0.5, 0.005, 1.5])


def _dqn_step_args(B: int = 3, d: int = 2, A: int = 2) -> dict[str, object]:
    return {
        "theta": np.zeros((d, A)),
        "theta_target": np.ones((d, A)),
        "phi_tm1": np.ones((B, d)),
        "a_tm1": np.zeros(B, dtype=int),
        "r_t": np.ones(B),
        "discount_t": np.full(B, 0.5),
        "phi_t": np.ones((B, d)),
        "alpha": 0.1,
    }


def _dqn_step(**changes: object) -> np.ndarray:
    args = _dqn_step_args()
    args.update(changes)
    return np.asarray(ref.linear_dqn_step(**args))  # type: ignore[arg-type]


def test_linear_dqn_step_checks_the_shapes_of_theta_and_the_features() -> None:
    for shape in ((2, 1), (2, 3), (1, 2), (3, 2)):
        _raises(
            _dqn_step,
            theta_target=np.zeros(shape),
            match=rf"^theta_target must have the shape of theta \(2, 2\), got \({shape[0]}, {shape[1]}\)$",
        )
    for name in ("phi_tm1", "phi_t"):
        for d in (1, 3):
            _raises(
                _dqn_step,
                **{name: np.ones((3, d))},
                match=rf"^{name} must have shape \(B, 2\) for theta of shape \(2, 2\), got \(3, {d}\)$",
            )
    for B in (2, 4):
        _raises(
            _dqn_step,
            phi_t=np.ones((B, 2)),
            match=rf"^phi_tm1 and phi_t must hold the same B >= 1 rows, got \(3, 2\) and \({B}, 2\)$",
        )
    empty = np.ones((0, 2))
    _raises(
        _dqn_step,
        phi_tm1=empty,
        phi_t=empty,
        a_tm1=np.zeros(0, dtype=int),
        r_t=np.zeros(0),
        discount_t=np.zeros(0),
        match=r"^phi_tm1 and phi_t must hold the same B >= 1 rows, got \(0, 2\) and \(0, 2\)$",
    )


def test_linear_dqn_step_checks_the_actions() -> None:
    for a in (np.zeros(2, dtype=int), np.zeros(4, dtype=int), np.zeros(3)):
        _raises(
            _dqn_step,
            a_tm1=a,
            match=rf"^a_tm1 must be 3 integer actions, got {re.escape(repr(a))}$",
        )
    for a in ([0, 2, 1], [1, -1, 0], [0, 1, 5]):
        arr = np.array(a)
        _raises(
            _dqn_step,
            a_tm1=arr,
            match=rf"^a_tm1 has an action outside 0\.\.1: {re.escape(repr(arr))}$",
        )
    # the first and the last action are actions: y = 1 + 0.5 * 2 = 2, delta = 2
    out = _dqn_step(a_tm1=np.array([0, 1, 1]))
    assert np.allclose(out, [[0.2 / 3, 0.4 / 3], [0.2 / 3, 0.4 / 3]])


def test_linear_dqn_step_checks_the_step_size_and_the_weights() -> None:
    for alpha in (0.0, -0.1, np.inf, np.nan, True, "0.1"):
        _raises(
            _dqn_step,
            alpha=alpha,
            match=rf"^alpha must be a positive finite number, got {re.escape(repr(alpha))}$",
        )
    # a large step size is a step size, and so is an integer one
    assert np.allclose(_dqn_step(alpha=2), np.full((2, 2), [4.0, 0.0]))
    for w in (np.ones(2), np.ones(4), np.array([1.0, -0.5, 1.0])):
        _raises(
            _dqn_step,
            weights=w,
            match=rf"^weights must be 3 nonnegative numbers, got {re.escape(repr(w))}$",
        )
    # zero weights are weights: the step moves only by the rows of positive weight
    out = _dqn_step(weights=np.array([0.0, 3.0, 0.0]), alpha=1.0)
    assert np.allclose(out, np.full((2, 2), [2.0, 0.0]))
    # weights below 1 scale the step down
    out = _dqn_step(weights=np.full(3, 0.5), alpha=1.0)
    assert np.allclose(out, np.full((2, 2), [1.0, 0.0]))


@pytest.mark.parametrize(
    ("v_shape", "adv_shape"),
    [
        ((), ()),
        ((2,), (2, 0)),
        ((3,), (2, 2)),
        ((2,), (3, 2)),
        ((2, 3), (2, 2)),
        ((), (2, 2)),
    ],
)
def test_dueling_q_needs_one_advantage_row_per_value(
    v_shape: tuple[int, ...], adv_shape: tuple[int, ...]
) -> None:
    _raises(
        ref.dueling_q,
        np.zeros(v_shape),
        np.zeros(adv_shape),
        match=re.escape(
            f"adv must have shape v.shape + (A,) = {v_shape} + (A,), got {adv_shape}"
        ),
    )


def test_dueling_q_accepts_a_scalar_value_one_action_and_batches_of_batches() -> None:
    assert ref.dueling_q(1.0, [2.0, 4.0]).tolist() == [0.0, 2.0]
    assert ref.dueling_q(1.0, [2.0, 4.0], "max").tolist() == [-1.0, 1.0]
    assert ref.dueling_q([1.0, 2.0], [[5.0], [7.0]]).tolist() == [[1.0], [2.0]]
    q = ref.dueling_q(np.zeros((2, 3)), np.arange(12.0).reshape(2, 3, 2))
    assert np.allclose(q, np.tile([-0.5, 0.5], (2, 3, 1)))
    q = ref.dueling_q(np.zeros((2, 3)), np.arange(12.0).reshape(2, 3, 2), "max")
    assert np.allclose(q, np.tile([-1.0, 0.0], (2, 3, 1)))
    for agg in ("sum", "avg", "", "Mean", "maximum"):
        _raises(
            ref.dueling_q,
            [1.0],
            [[1.0, 2.0]],
            agg,
            match=rf"^aggregator must be 'mean' or 'max', got {re.escape(repr(agg))}$",
        )


def test_target_updates_need_one_shape() -> None:
    for fn, extra in ((ref.polyak_update, (0.5,)), (ref.hard_update, (0, 1))):
        for shape in ((2,), (4,), (3, 1)):
            _raises(
                fn,
                np.zeros(3),
                np.zeros(shape),
                *extra,
                match=re.escape(
                    f"target and online must have one shape, got (3,) and {shape}"
                ),
            )


@pytest.mark.parametrize("tau", [-0.5, -1e-9, 1.0 + 1e-9, 1.5, 2.0, True, "0.5", None])
def test_polyak_tau_must_be_in_the_unit_interval(tau: object) -> None:
    _raises(
        ref.polyak_update,
        np.zeros(2),
        np.ones(2),
        tau,
        match=rf"^tau must be a number in \[0, 1\], got {re.escape(repr(tau))}$",
    )


def test_polyak_accepts_tau_zero_and_one() -> None:
    t, o = np.array([1.0, 2.0]), np.array([3.0, 6.0])
    assert ref.polyak_update(t, o, 0).tolist() == [1.0, 2.0]
    assert ref.polyak_update(t, o, 1).tolist() == [3.0, 6.0]
    assert ref.polyak_update(t, o, np.float64(0.25)).tolist() == [1.5, 3.0]


def test_hard_update_step_and_period() -> None:
    t, o = np.zeros(2), np.ones(2)
    for step in (-1, True, 1.0, "1"):
        _raises(
            ref.hard_update,
            t,
            o,
            step,
            2,
            match=rf"^step must be an integer >= 0, got {re.escape(repr(step))}$",
        )
    for period in (0, -1, True, 2.0):
        _raises(
            ref.hard_update,
            t,
            o,
            2,
            period,
            match=rf"^period must be an integer >= 1, got {re.escape(repr(period))}$",
        )
    # step 0 copies (0 is a multiple of every period); a period of 1 copies at every step
    assert ref.hard_update(t, o, 0, 3).tolist() == [1.0, 1.0]
    assert ref.hard_update(t, o, 5, 1).tolist() == [1.0, 1.0]
    assert ref.hard_update(t, o, np.int64(5), np.int64(2)).tolist() == [0.0, 0.0]


def test_hard_update_returns_a_copy_and_leaves_its_inputs() -> None:
    t, o = np.zeros(2), np.ones(2)
    for step in (0, 1):
        out = ref.hard_update(t, o, step, 2)
        out[0] = 7.0
        assert t.tolist() == [0.0, 0.0] and o.tolist() == [1.0, 1.0]


def _projection(**changes: object) -> np.ndarray:
    args: dict[str, object] = {
        "z": np.array([-1.0, 0.0, 1.0]),
        "p_t": np.array([[0.25, 0.5, 0.25], [1.0, 0.0, 0.0]]),
        "r_t": np.array([0.0, 0.5]),
        "discount_t": np.array([1.0, 1.0]),
    }
    args.update(changes)
    return np.asarray(ref.categorical_projection(**args))  # type: ignore[arg-type]


def test_categorical_projection_checks_its_support() -> None:
    for z in ([0.0], []):
        _raises(
            _projection,
            z=np.array(z),
            match=rf"^the support z needs at least 2 atoms, got {len(z)}$",
        )
    for z in ([1.0, 0.0, -1.0], [0.0, 0.0, 0.0], [-1.0, 0.5, 1.0], [-1.0, -0.5, 1.0]):
        _raises(
            _projection,
            z=np.array(z),
            match="^the support z must be evenly spaced and increasing$",
        )
    # two atoms are a support; spacing within 1e-9 relative is even
    two = _projection(z=np.array([0.0, 1.0]), p_t=np.array([[0.5, 0.5]] * 2))
    assert np.allclose(two, [[0.5, 0.5], [0.25, 0.75]])
    z = np.array([-1.0, 1e-10, 1.0])
    assert np.allclose(_projection(z=z, r_t=np.zeros(2))[0], [0.25, 0.5, 0.25])


def test_categorical_projection_checks_its_shapes() -> None:
    p = np.array([[0.25, 0.5, 0.25], [1.0, 0.0, 0.0]])
    for changes in (
        {"p_t": p[:, :2] / p[:, :2].sum(axis=1, keepdims=True)},
        {"p_t": np.hstack([p, np.zeros((2, 1))])},
        {"p_t": p[:1]},
        {"p_t": np.vstack([p, p[:1]])},
        {"discount_t": np.ones(1)},
        {"discount_t": np.ones(3)},
    ):
        _raises(
            _projection,
            **changes,
            match=r"^p_t must be \(B, 3\) and r_t, discount_t \(B,\), got ",
        )


def test_categorical_projection_checks_its_probabilities_and_discounts() -> None:
    msg = r"^each row of p_t must be a probability distribution \(non-negative, summing to 1\)$"
    for p in (
        [[0.25, 0.5, 0.25], [1.25, -0.25, 0.0]],
        [[0.25, 0.5, 0.25], [0.5, 0.0, 0.0]],
        [[0.25, 0.5, 0.25], [1.0, 1e-6, 0.0]],
    ):
        _raises(_projection, p_t=np.array(p), match=msg)
    # within 1e-9 of a total of 1 is a distribution
    ok = _projection(p_t=np.array([[0.25, 0.5, 0.25 + 5e-10], [1.0, 0.0, 0.0]]))
    assert np.allclose(ok[0], [0.25, 0.5, 0.25])
    for d in ([1.0, 1.5], [-0.5, 1.0], [0.5, -1e-9]):
        _raises(
            _projection,
            discount_t=np.array(d),
            match=r"^discount_t must be in \[0, 1\]$",
        )
    # discounts 0 and 1: all mass at r, and the shifted distribution
    out = _projection(discount_t=np.array([0.0, 1.0]), r_t=np.array([0.0, 0.5]))
    assert np.allclose(out, [[0.0, 1.0, 0.0], [0.5, 0.5, 0.0]])


def _laws(S: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    return [np.array([0.0, 1.0])] * S, [np.array([0.5, 0.5])] * S


def test_distributional_backup_checks_its_arguments() -> None:
    mdp = _mdp()
    atoms, probs = _laws(3)
    _raises(
        ref.distributional_backup,
        "mdp",
        np.zeros(3, dtype=int),
        atoms,
        probs,
        match="^mdp must be a TabularMDP, got str$",
    )
    msg = r"^atoms and probs must hold one distribution per state \(3\)$"
    for a, p in (
        (atoms[:2], probs),
        (atoms, probs[:2]),
        (atoms * 2, probs),
        (atoms, probs * 2),
    ):
        _raises(ref.distributional_backup, mdp, np.zeros(3, dtype=int), a, p, match=msg)
    _raises(
        ref.distributional_backup,
        mdp,
        np.zeros(3, dtype=int),
        [atoms[0], np.array([0.0]), atoms[2]],
        probs,
        match=r"^atoms\[1\] and probs\[1\] must be non-empty and of one length, got \(1,\) and \(2,\)$",
    )
    bad_atoms = [atoms[0], np.array([0.0, 1.0, 2.0]), atoms[2]]
    _raises(
        ref.distributional_backup,
        mdp,
        np.zeros(3, dtype=int),
        bad_atoms,
        probs,
        match=r"^atoms\[1\] and probs\[1\] must be non-empty and of one length, got \(3,\) and \(2,\)$",
    )
    _raises(
        ref.distributional_backup,
        mdp,
        np.zeros(3, dtype=int),
        [atoms[0], atoms[1], np.zeros(0)],
        [probs[0], probs[1], np.zeros(0)],
        match=r"^atoms\[2\] and probs\[2\] must be non-empty and of one length, got \(0,\) and \(0,\)$",
    )
    for bad in ([1.5, -0.5], [0.5, 0.25], [0.5, 0.5 + 1e-6]):
        p = [probs[0], np.array(bad), probs[2]]
        _raises(
            ref.distributional_backup,
            mdp,
            np.zeros(3, dtype=int),
            atoms,
            p,
            match=r"^probs\[1\] must be a probability distribution, got ",
        )


def test_distributional_backup_drops_the_atoms_of_probability_zero() -> None:
    """distributional_backup's docstring: terms of probability 0 are dropped and equal atoms
    merged, in increasing order."""
    P = np.zeros((2, 1, 2))
    P[0, 0] = [0.5, 0.5]
    P[1, 0, 1] = 1.0
    mdp = TabularMDP(P, np.array([[1.0], [0.0]]), 0.5)
    atoms = [np.array([0.0, 2.0, 4.0]), np.array([2.0, 6.0])]
    probs = [np.array([0.5, 0.0, 0.5]), np.array([1.0, 0.0])]
    new_atoms, new_probs = ref.distributional_backup(
        mdp, np.zeros(2, dtype=int), atoms, probs
    )
    # state 0: 1 + 0.5 z, z = 0 and 4 from state 0 (1/4 each), z = 2 from state 1 (1/2)
    assert new_atoms[0].tolist() == [1.0, 2.0, 3.0]
    assert new_probs[0].tolist() == [0.25, 0.5, 0.25]
    assert new_atoms[1].tolist() == [1.0] and new_probs[1].tolist() == [1.0]


def test_distributional_backup_accepts_one_atom_and_near_one_totals() -> None:
    mdp = TabularMDP(np.ones((1, 1, 1)), np.array([[1.0]]), 0.5)
    atoms, probs = ref.distributional_backup(
        mdp, np.zeros(1, dtype=int), [np.array([2.0])], [np.array([1.0 - 5e-10])]
    )
    assert np.allclose(atoms[0], [2.0]) and np.allclose(probs[0], [1.0])


def _noisy(**changes: object) -> np.ndarray:
    args: dict[str, object] = {
        "x": np.ones((2, 3)),
        "mu_w": np.ones((3, 2)),
        "sigma_w": np.zeros((3, 2)),
        "mu_b": np.zeros(2),
        "sigma_b": np.zeros(2),
        "eps_in": np.ones(3),
        "eps_out": np.ones(2),
    }
    args.update(changes)
    return np.asarray(ref.noisy_linear(**args))  # type: ignore[arg-type]


def test_noisy_linear_checks_its_shapes() -> None:
    for changes, got in (
        ({"x": np.float64(1.0)}, "() and (3, 2)"),
        ({"x": np.ones((2, 2))}, "(2, 2) and (3, 2)"),
        ({"x": np.ones((2, 4))}, "(2, 4) and (3, 2)"),
        ({"sigma_w": np.zeros((3, 1))}, "(2, 3) and (3, 1)"),
        ({"sigma_w": np.zeros((2, 2))}, "(2, 3) and (2, 2)"),
        ({"sigma_w": np.zeros((3, 3))}, "(2, 3) and (3, 3)"),
        ({"sigma_w": np.zeros((4, 2))}, "(2, 3) and (4, 2)"),
    ):
        _raises(
            _noisy,
            **changes,
            match=re.escape(f"x must be (..., 3) and sigma_w (3, 2), got {got}"),
        )
    for changes, got in (
        ({"mu_b": np.zeros(1)}, "(1,), (2,)"),
        ({"mu_b": np.zeros(3)}, "(3,), (2,)"),
        ({"sigma_b": np.zeros(1)}, "(2,), (1,)"),
        ({"sigma_b": np.zeros(3)}, "(2,), (3,)"),
    ):
        _raises(
            _noisy,
            **changes,
            match=re.escape(f"mu_b and sigma_b must be (2,), got {got}"),
        )
    for changes, got in (
        ({"eps_in": np.ones(2)}, "(2,), (2,)"),
        ({"eps_in": np.ones(4)}, "(4,), (2,)"),
        ({"eps_out": np.ones(1)}, "(3,), (1,)"),
        ({"eps_out": np.ones(3)}, "(3,), (3,)"),
    ):
        _raises(
            _noisy,
            **changes,
            match=re.escape(f"eps_in must be (3,) and eps_out (2,), got {got}"),
        )
    # one input (x of shape (n_in,)) is a layer's input too
    assert np.allclose(_noisy(x=np.ones(3)), [3.0, 3.0])


# ================================================================ reference/policy_gradient.py
@pytest.mark.parametrize("shape", [(0, 2), (2, 0), (0, 0)])
def test_softmax_logits_need_a_state_and_an_action(shape: tuple[int, int]) -> None:
    msg = (
        rf"^theta must have shape \(S, A\), S, A >= 1, got \({shape[0]}, {shape[1]}\)$"
    )
    _raises(ref.softmax_policy, np.zeros(shape), match=msg)
    _raises(ref.softmax_score, np.zeros(shape), 0, 0, match=msg)


def test_softmax_of_one_state_and_one_action() -> None:
    assert ref.softmax_policy(np.array([[3.0]])).tolist() == [[1.0]]
    assert ref.softmax_score(np.array([[3.0]]), 0, 0).tolist() == [[0.0]]
    assert np.allclose(ref.softmax_policy(np.zeros((1, 4))), 0.25)


def test_softmax_score_checks_its_state_and_action() -> None:
    theta = np.zeros((3, 2))
    for name, s, a in (("s", True, 0), ("s", 1.0, 0), ("a", 0, False), ("a", 0, "1")):
        bad = s if name == "s" else a
        _raises(
            ref.softmax_score,
            theta,
            s,
            a,
            match=rf"^{name} must be an integer index, got {re.escape(repr(bad))}$",
        )
    for name, s, a, n in (
        ("s", -1, 0, 3),
        ("s", 3, 0, 3),
        ("s", 4, 0, 3),
        ("a", 0, -1, 2),
        ("a", 0, 2, 2),
        ("a", 0, 3, 2),
    ):
        bad = s if name == "s" else a
        _raises(
            ref.softmax_score,
            theta,
            s,
            a,
            match=rf"^{name} = {bad} is out of range \[0, {n}\)$",
        )
    # the first and last state and action, and numpy integers
    g = ref.softmax_score(theta, np.int64(2), np.int64(1))
    assert g.tolist() == [[0.0, 0.0], [0.0, 0.0], [-0.5, 0.5]]
    assert ref.softmax_score(theta, 0, 0).tolist() == [[0.5, -0.5], [0, 0], [0, 0]]


def test_softmax_of_huge_logits() -> None:
    """softmax_policy's docstring: it neither overflows for huge logits nor loses the rows
    whose logits are all very negative (the log-softmax is shifted by the row maximum)."""
    theta = np.array([[1e308, 1e308], [-1e308, -1e308], [1e308, 0.0], [-1e308, 0.0]])
    assert np.allclose(
        ref.softmax_policy(theta), [[0.5, 0.5], [0.5, 0.5], [1.0, 0.0], [0.0, 1.0]]
    )
    kl = ref.categorical_kl(theta[:2], np.zeros((2, 2)))
    assert np.allclose(kl, [0.0, 0.0])
    g = ref.softmax_score(theta, 1, 0)
    assert np.allclose(g[1], [0.5, -0.5]) and not np.any(g[[0, 2, 3]])


def test_softmax_score_leaves_theta_unchanged() -> None:
    theta = np.array([[1.0, 2.0], [0.5, -0.5]])
    before = theta.copy()
    ref.softmax_score(theta, 1, 0)
    ref.softmax_policy(theta)
    assert np.array_equal(theta, before)


def test_reward_to_go_flags() -> None:
    r = np.array([1.0, 2.0, 3.0])
    # 0/1 integers are flags
    assert ref.reward_to_go(r, 1.0, np.array([0, 1, 0])).tolist() == [3.0, 2.0, 3.0]
    assert ref.reward_to_go(r, 1.0, np.array([1, 1, 1])).tolist() == [1.0, 2.0, 3.0]
    assert ref.reward_to_go(r, 1.0, np.zeros(3, dtype=int)).tolist() == [6.0, 5.0, 3.0]
    for end in (np.array([0, 2, 0]), np.array([0, -1, 0])):
        _raises(
            ref.reward_to_go,
            r,
            1.0,
            end,
            match=r"^episode_end must hold booleans \(or 0/1\), not int64$",
        )
    _raises(
        ref.reward_to_go,
        r,
        1.0,
        np.zeros(3),
        match=r"^episode_end must hold booleans \(or 0/1\), not float64$",
    )
    for dtype in ("U1", "S1", "datetime64[s]"):
        _raises(
            ref.reward_to_go,
            r,
            1.0,
            np.zeros(3, dtype=dtype),
            match=rf"^episode_end must hold booleans \(or 0/1\), not {re.escape(str(np.dtype(dtype)))}$",
        )
    for T in (2, 4):
        _raises(
            ref.reward_to_go,
            r,
            1.0,
            np.zeros(T, dtype=bool),
            match=rf"^episode_end must have shape \(3,\), got \({T},\)$",
        )


@pytest.mark.parametrize("gamma", [0, 0.0, 1, 1.0, np.float64(0.5)])
def test_reward_to_go_accepts_every_discount_in_the_unit_interval(gamma: float) -> None:
    G = ref.reward_to_go([1.0, 2.0], gamma, [False, True])
    assert G.tolist() == [1.0 + 2.0 * float(gamma), 2.0]


def test_reward_to_go_refuses_a_discount_outside_the_unit_interval() -> None:
    for gamma in (True, "1", None):
        _raises(
            ref.reward_to_go,
            [1.0],
            gamma,
            [True],
            match=rf"^gamma must be a number in \[0, 1\], got {re.escape(repr(gamma))}$",
        )
    for gamma in (-0.5, -1e-9, 1.0 + 1e-9, 1.5, 2.0, np.nan):
        _raises(
            ref.reward_to_go,
            [1.0],
            gamma,
            [True],
            match=rf"^gamma must be in \[0, 1\], got {re.escape(repr(float(gamma)))}$",
        )


def test_reinforce_loss_checks_its_shapes() -> None:
    for lp, G in (([0.0, 0.0], [1.0]), ([0.0], [1.0, 2.0]), ([], [])):
        _raises(
            ref.reinforce_loss,
            np.array(lp),
            np.array(G),
            match=rf"^log_probs and returns need one shape \(T,\), T > 0: \({len(lp)},\) and \({len(G)},\)$",
        )
    for n in (1, 3):
        _raises(
            ref.reinforce_loss,
            np.zeros(2),
            np.ones(2),
            np.zeros(n),
            match=rf"^baseline must have the shape \(2,\), not \({n},\)$",
        )
    # one step; the default baseline is b = 0 (reinforce_loss's docstring)
    assert ref.reinforce_loss([-2.0], [3.0]) == 6.0
    assert ref.reinforce_loss([-1.0, -2.0], [3.0, 1.0]) == 2.5
    assert ref.reinforce_loss([-1.0, -2.0], [3.0, 1.0], [1.0, 1.0]) == 1.0


def test_optimal_constant_baseline_checks_its_arguments() -> None:
    _raises(
        ref.optimal_constant_baseline,
        np.float64(1.0),
        np.zeros(1),
        match=r"^scores must have shape \(N, d\), N >= 1: \(\)$",
    )
    for scores in (np.zeros((2, 2, 2)), np.zeros((0, 3)), np.zeros(0)):
        _raises(
            ref.optimal_constant_baseline,
            scores,
            np.zeros(len(scores)),
            match=re.escape(f"scores must have shape (N, d), N >= 1: {scores.shape}"),
        )
    for n in (1, 3):
        _raises(
            ref.optimal_constant_baseline,
            np.ones((2, 3)),
            np.zeros(n),
            match=rf"^returns must have shape \(2,\), got \({n},\)$",
        )
    msg = r"^weights must be \(3,\) non-negative numbers, sum > 0$"
    for w in ([0.5, 0.5], [0.5, 0.5, 0.5, 0.5], [0.5, -0.25, 0.75], [0.0, 0.0, 0.0]):
        _raises(
            ref.optimal_constant_baseline,
            np.ones((3, 2)),
            np.zeros(3),
            np.array(w),
            match=msg,
        )
    # 1-D scores are N scores of one parameter; a zero weight, and weights of any total
    g = np.array([1.0, 2.0, 0.0])
    R = np.array([3.0, 6.0, 100.0])
    assert ref.optimal_constant_baseline(g, R) == pytest.approx(27.0 / 5.0)
    w = np.array([0.0, 0.5, 0.25])
    assert ref.optimal_constant_baseline(g, R, w) == pytest.approx(6.0)
    assert ref.optimal_constant_baseline(g, R, 4 * w) == pytest.approx(6.0)
    # the docstring: 0 when every score is zero (every baseline has variance zero)
    assert ref.optimal_constant_baseline(np.zeros((2, 2)), [1.0, 2.0]) == 0.0
    # one trajectory: b* is its return (equal weights 1/N, N = 1), with or without weights
    assert ref.optimal_constant_baseline(np.array([[2.0, 1.0]]), [5.0]) == 5.0
    assert ref.optimal_constant_baseline(np.array([2.0]), [5.0], [0.5]) == 5.0
    # equal weights by default: the sample estimate
    g2 = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0], [3.0, 0.0]])
    R2 = np.array([1.0, -2.0, 4.0, 0.5])
    want = float((g2**2).sum(axis=1) @ R2) / float((g2**2).sum())
    assert ref.optimal_constant_baseline(g2, R2) == pytest.approx(want, rel=1e-14)


def _gae(**changes: object) -> np.ndarray:
    args: dict[str, object] = {
        "rewards": np.array([1.0, 1.0, 1.0]),
        "values": np.zeros(3),
        "next_values": np.ones(3),
        "terminated": np.zeros(3, dtype=bool),
        "episode_end": np.zeros(3, dtype=bool),
        "gamma": 0.5,
        "lam": 1.0,
    }
    args.update(changes)
    return np.asarray(ref.gae(**args))  # type: ignore[arg-type]


def test_gae_checks_its_shapes_and_flags() -> None:
    for name in ("values", "next_values"):
        for T in (2, 4):
            _raises(
                _gae,
                **{name: np.zeros(T)},
                match=rf"^{name} must have shape \(3,\), got \({T},\)$",
            )
    for name in ("terminated", "episode_end"):
        _raises(
            _gae,
            **{name: np.zeros(4, dtype=bool)},
            match=rf"^{name} must have shape \(3,\), got \(4,\)$",
        )
    term = np.array([False, True, True])
    _raises(
        _gae,
        terminated=term,
        episode_end=np.array([False, False, False]),
        match=r"^step 1 is terminated, so episode_end\[1\] must be True$",
    )
    _raises(
        _gae,
        terminated=np.array([True, False, True]),
        episode_end=np.array([True, False, False]),
        match=r"^step 2 is terminated, so episode_end\[2\] must be True$",
    )
    # terminated with its episode end is valid; lambda and gamma at 0 and 1
    A = _gae(terminated=term, episode_end=term)
    assert A.tolist() == [2.0, 1.0, 1.0]
    assert _gae(lam=0, gamma=1).tolist() == [2.0, 2.0, 2.0]
    assert _gae(lam=1, gamma=0).tolist() == [1.0, 1.0, 1.0]
    for lam in (-0.5, 1.5):
        _raises(_gae, lam=lam, match=rf"^lam must be in \[0, 1\], got {lam}$")


def test_ppo_clip_objective_checks_its_arguments() -> None:
    for n, m in ((2, 3), (3, 2)):
        _raises(
            ref.ppo_clip_objective,
            np.ones(n),
            np.ones(m),
            match=rf"^ratio and advantages differ in shape: \({n},\), \({m},\)$",
        )
    _raises(
        ref.ppo_clip_objective,
        np.array([1.0, -0.5]),
        np.ones(2),
        match="^ratio is a ratio of probabilities and must be >= 0$",
    )
    for eps in (True, "0.2", None):
        _raises(
            ref.ppo_clip_objective,
            np.ones(2),
            np.ones(2),
            eps,
            match=rf"^epsilon must be a number in \[0, 1\), got {re.escape(repr(eps))}$",
        )
    for eps in (-0.1, 1.0, 1.5):
        _raises(
            ref.ppo_clip_objective,
            np.ones(2),
            np.ones(2),
            eps,
            match=rf"^epsilon must be in \[0, 1\), got {re.escape(repr(eps))}$",
        )
    r, A = np.array([0.0, 0.5, 2.0]), np.array([1.0, -1.0, 1.0])
    # a ratio of 0 is a ratio; epsilon = 0 clips to 1; the default epsilon is 0.2
    # (ppo_clip_objective's signature, Schulman et al. 2017's value)
    assert ref.ppo_clip_objective(r, A, 0).tolist() == [0.0, -1.0, 1.0]
    assert np.allclose(ref.ppo_clip_objective(r, A), [0.0, -0.8, 1.2])
    assert np.allclose(ref.ppo_clip_objective(r, A, 0.9), [0.0, -0.5, 1.9])


def test_categorical_kl_checks_its_logits() -> None:
    for p, q in (
        ((2, 3), (2, 2)),
        ((2, 2), (2, 3)),
        ((), ()),
        ((2, 0), (2, 0)),
        ((3,), (2, 3)),
        ((2, 3), (3,)),
    ):
        _raises(
            ref.categorical_kl,
            np.zeros(p),
            np.zeros(q),
            match=re.escape(
                f"p_logits, q_logits need one shape (..., A), A > 0: {p} and {q}"
            ),
        )
    # one action, and one distribution of shape (A,)
    assert ref.categorical_kl(np.zeros((2, 1)), np.ones((2, 1))).tolist() == [0.0, 0.0]
    kl = ref.categorical_kl(np.array([0.0, 0.0]), np.array([0.0, np.log(3.0)]))
    assert kl == pytest.approx(0.5 * np.log(0.5 / 0.25) + 0.5 * np.log(0.5 / 0.75))


def test_categorical_kl_is_never_negative_nor_nan() -> None:
    """Gibbs' inequality: KL >= 0 exactly, even where the sum of p (log p - log q) rounds to
    -9e-18 (here q = p, its logits shifted); and 0 log 0 = 0 where a logit gap overflows."""
    x = np.array(
        [
            [
                0.3771906632801799,
                -0.39631458987390566,
                1.9212679513298463,
                0.3147003514591191,
            ]
        ]
    )
    assert ref.categorical_kl(x, x - 5.356693731611109).tolist() == [0.0]
    with np.errstate(over="ignore", invalid="ignore"):  # the gap 2e308 overflows
        kl = ref.categorical_kl(np.array([[1e308, -1e308]]), np.zeros((1, 2)))
    assert kl.tolist() == [pytest.approx(np.log(2.0))]
    # over the last axis, for batches of batches
    p = np.arange(12.0).reshape(2, 3, 2)
    kl = ref.categorical_kl(p, p[..., ::-1])
    assert kl.shape == (2, 3)
    assert np.allclose(
        kl, ref.categorical_kl(np.array([0.0, 1.0]), np.array([1.0, 0.0]))
    )


def test_tabular_policy_gradients_need_a_discounted_mdp_and_a_start_distribution() -> (
    None
):
    mdp = _mdp()
    pi = np.full((3, 2), 0.5)
    rho = np.array([0.5, 0.25, 0.25])
    _raises(
        ref.discounted_visitation,
        "mdp",
        pi,
        rho,
        match="^mdp must be a TabularMDP, got str$",
    )
    _raises(
        ref.surrogate_advantage,
        None,
        pi,
        pi,
        rho,
        match="^mdp must be a TabularMDP, got NoneType$",
    )
    undiscounted = TabularMDP(mdp.P, mdp.R, 1.0)
    for fn, args in (
        (ref.discounted_visitation, (pi, rho)),
        (ref.exact_policy_gradient, (np.zeros((3, 2)), rho)),
        (ref.surrogate_advantage, (pi, pi, rho)),
    ):
        _raises(
            fn,
            undiscounted,
            *args,
            match=r"^the discounted visitation needs gamma < 1, got 1\.0$",
        )
    for bad in (np.ones(2) / 2, np.ones(4) / 4):
        _raises(
            ref.discounted_visitation,
            mdp,
            pi,
            bad,
            match=rf"^rho0 must have shape \(3,\), got \({bad.size},\)$",
        )
    for bad in (
        [0.5, -0.25, 0.75],
        [0.5, 0.25, 0.25 + 1e-6],
        [0.5, 0.25, 0.25 - 1e-6],
        [1.0, 0.5, 0.5],  # a total of 2
        [0.0, 0.0, 0.0],
    ):
        _raises(
            ref.discounted_visitation,
            mdp,
            pi,
            np.array(bad),
            match=r"^rho0 must be a distribution \(>= 0, sum 1\), got ",
        )
    # a start state with probability 0, a total within 1e-8 of 1, and gamma = 0
    d = ref.discounted_visitation(mdp, pi, np.array([1.0, 0.0, 5e-9]))
    assert d.sum() == pytest.approx(1.0)
    myopic = TabularMDP(mdp.P, mdp.R, 0.0)
    assert np.allclose(ref.discounted_visitation(myopic, pi, rho), rho)


def test_exact_policy_gradient_needs_theta_of_the_mdp_shape() -> None:
    mdp = _mdp()
    for shape in ((3, 1), (3, 3), (2, 2), (4, 2)):
        _raises(
            ref.exact_policy_gradient,
            mdp,
            np.zeros(shape),
            np.ones(3) / 3,
            match=rf"^theta must have shape \(S, A\) = \(3, 2\), got \({shape[0]}, {shape[1]}\)$",
        )


def test_conjugate_gradient_step_checks_its_arguments() -> None:
    identity = lambda v: np.asarray(v)  # noqa: E731
    _raises(
        ref.conjugate_gradient_step,
        identity,
        np.zeros(0),
        0.1,
        match="^g must be a non-empty vector$",
    )
    for max_kl in (True, "0.1", None):
        _raises(
            ref.conjugate_gradient_step,
            identity,
            np.ones(2),
            max_kl,
            match=rf"^max_kl must be a positive number, got {re.escape(repr(max_kl))}$",
        )
    for max_kl in (0.0, -0.1, np.inf, np.nan):
        _raises(
            ref.conjugate_gradient_step,
            identity,
            np.ones(2),
            max_kl,
            match=rf"^max_kl must be a positive finite number, got {re.escape(repr(max_kl))}$",
        )
    # a large max_kl, an integer one, and one entry: s = sqrt(2 delta / g^T g) g
    assert np.allclose(ref.conjugate_gradient_step(identity, np.array([2.0]), 2), [2.0])
    step = ref.conjugate_gradient_step(identity, np.array([3.0, 4.0]), 12.5)
    assert np.allclose(step, [3.0, 4.0])


def test_conjugate_gradient_step_for_g_zero_and_indefinite_f() -> None:
    identity = lambda v: np.asarray(v)  # noqa: E731
    assert ref.conjugate_gradient_step(identity, np.zeros(3), 0.1).tolist() == [0.0] * 3
    negative = lambda v: -np.asarray(v)  # noqa: E731
    for g in ([0.0, 1.0], [0.0, -1.0], [-1.0, 0.0]):
        _raises(
            ref.conjugate_gradient_step,
            negative,
            np.array(g),
            0.1,
            match=r"^g\^T F\^-1 g = -1\.0 <= 0: F is not positive definite$",
        )


def test_conjugate_gradient_step_says_when_it_does_not_converge() -> None:
    F = np.diag([1.0, 10.0, 100.0])
    _raises(
        ref.conjugate_gradient_step,
        lambda v: F @ v,
        np.ones(3),
        0.1,
        maxiter=1,
        match=r"^conjugate gradient did not converge \(info = 1\)$",
    )
    step = ref.conjugate_gradient_step(lambda v: F @ v, np.ones(3), 0.1)
    x = np.linalg.solve(F, np.ones(3))
    assert np.allclose(step, np.sqrt(0.2 / x.sum()) * x, rtol=1e-8)


#: Ill-conditioned 3 x 3 Fisher matrices (condition numbers 7e14 to 2e15) on which
#: scipy's cg at rtol = 1e-10 needs 16, 30, 32 and 44 iterations (found by a search).
_SLOW_CG = [
    (
        [
            [366657934580061.6, 47713974095421.53, 354947256196290.4],
            [47713974095421.53, 6209127849337.945, 46190056161230.47],
            [354947256196290.4, 46190056161230.47, 343610646764862.75],
        ],
        [0.4455735537761861, 0.4684043358472779, 0.8762421961143501],
    ),
    (
        [
            [8616247453494.279, -51414952717604.14, 58210749623465.86],
            [-51414952717604.14, 306804642275532.2, -347356751416377.2],
            [58210749623465.86, -347356751416377.2, 393268866067329.0],
        ],
        [0.03724262388093613, 0.166195485167498, -1.293020305872751],
    ),
    (
        [
            [29788346006125.383, 204675785218496.3, -105167420119938.25],
            [204675785218496.3, 1406328402732814.5, -722605737270563.2],
            [-105167420119938.25, -722605737270563.2, 371292441993128.8],
        ],
        [0.05736359128253929, 0.12433619670113893, 0.9690893873276808],
    ),
    (
        [
            [159363955020489.38, -92665632558452.2, 595801304720061.6],
            [-92665632558452.2, 53882485268205.58, -346441767921673.2],
            [595801304720061.6, -346441767921673.2, 2227475435009108.0],
        ],
        [1.8122301162723733, -0.602658614543728, -1.539659308496411],
    ),
]


@pytest.mark.parametrize(("F", "g"), _SLOW_CG)
def test_conjugate_gradient_step_gives_cg_ten_n_iterations_by_default(
    F: list[list[float]], g: list[float]
) -> None:
    """maxiter = None means 10 n iterations of scipy's cg (conjugate_gradient_step's code;
    its docstring does not say): the step converges when cg needs at most 10 n and raises
    when it needs more. The count is scipy's own on this platform: the least maxiter with
    which cg converges."""
    import scipy.sparse.linalg as spla

    Fm, gv = np.array(F), np.array(g)
    needed = next(
        k
        for k in range(1, 1000)
        if spla.cg(Fm, gv, rtol=1e-10, atol=0.0, maxiter=k)[1] == 0
    )
    if needed <= 30:
        step = ref.conjugate_gradient_step(lambda v: Fm @ v, gv, 0.1)
        assert np.all(np.isfinite(step))
    else:
        _raises(
            ref.conjugate_gradient_step,
            lambda v: Fm @ v,
            gv,
            0.1,
            match=r"^conjugate gradient did not converge \(info = 30\)$",
        )
    # an explicit budget is that budget
    _raises(
        ref.conjugate_gradient_step,
        lambda v: Fm @ v,
        gv,
        0.1,
        maxiter=needed - 1,
        match=rf"^conjugate gradient did not converge \(info = {needed - 1}\)$",
    )
    ref.conjugate_gradient_step(lambda v: Fm @ v, gv, 0.1, maxiter=needed)


# ================================================================ reference/continuous_control.py
def test_gaussians_need_an_action_axis() -> None:
    for fn, name in (
        (ref.gaussian_log_prob, "x"),
        (ref.gaussian_score, "x"),
        (ref.tanh_gaussian_log_prob, "u"),
    ):
        _raises(
            fn,
            0.0,
            0.0,
            0.0,
            match=rf"^{name}, mean and log_std need an action axis \(the last one\); all are scalars$",
        )
        _raises(
            fn,
            np.zeros(2),
            np.zeros(3),
            0.0,
            match=re.escape(
                f"{name}, mean and log_std must broadcast together, got shapes (2,), (3,), ()"
            ),
        )
        # one axis among three arguments is enough
        fn(np.zeros(2), 0.0, 0.0)
        fn(0.0, np.zeros(2), 0.0)
        fn(0.0, 0.0, np.zeros(2))
    _raises(
        ref.gaussian_entropy,
        0.0,
        match=r"^log_std needs an action axis \(the last one\); got a scalar$",
    )
    _raises(
        ref.tanh_log_det_jacobian,
        0.0,
        match=r"^u needs an action axis \(the last one\); got a scalar$",
    )
    _raises(
        ref.gaussian_kl,
        0.0,
        0.0,
        0.0,
        0.0,
        match=r"^the Gaussians need an action axis \(the last one\)$",
    )
    _raises(
        ref.gaussian_kl,
        np.zeros(2),
        0.0,
        np.zeros(3),
        0.0,
        match=re.escape(
            "mean_p, log_std_p, mean_q, log_std_q must broadcast together, got (2,), (), (3,), ()"
        ),
    )


def test_gaussian_log_probs_sum_over_the_last_axis() -> None:
    """gaussian_log_prob's docstring: the result has the broadcast shape without the last
    (action) axis, for one action (d,) and for batches of batches (n, k, d) alike."""
    x = np.arange(12.0).reshape(2, 3, 2) / 10
    mean, log_std = np.array([0.1, -0.2]), np.array([0.0, 0.5])
    want = np.sum(
        -0.5 * ((x - mean) / np.exp(log_std)) ** 2 - log_std - 0.5 * np.log(2 * np.pi),
        axis=-1,
    )
    for fn, extra in (
        (ref.gaussian_log_prob, 0.0),
        (ref.tanh_gaussian_log_prob, np.sum(np.log(1 - np.tanh(x) ** 2), axis=-1)),
    ):
        got = fn(x, mean, log_std)
        assert got.shape == (2, 3) and np.allclose(got, want - extra, rtol=1e-13)
        one = fn(x[1, 2], mean, log_std)
        assert one.shape == () and np.isclose(one, (want - extra)[1, 2], rtol=1e-13)
    assert ref.gaussian_entropy(np.zeros((2, 3, 2))).shape == (2, 3)
    assert np.allclose(
        ref.tanh_log_det_jacobian(x), np.sum(np.log(1 - np.tanh(x) ** 2), axis=-1)
    )
    assert ref.gaussian_kl(x, log_std, mean, log_std).shape == (2, 3)


def test_gaussians_of_one_coordinate() -> None:
    assert float(ref.gaussian_entropy([0.0])) == pytest.approx(
        0.5 * (1 + np.log(2 * np.pi))
    )
    assert float(ref.tanh_log_det_jacobian([0.0])) == 0.0
    assert float(ref.gaussian_kl([0.0], 0.0, 0.0, [0.0])) == 0.0
    assert float(ref.gaussian_kl([1.0], [0.0], [0.0], [0.0])) == 0.5


def _lqr() -> dict[str, object]:
    return {
        "A": np.array([[0.5, 0.1], [0.0, 0.4]]),
        "B": np.array([[1.0], [0.5]]),
        "Q": np.eye(2),
        "R": np.eye(1),
        "gamma": 0.9,
        "K": np.zeros((1, 2)),
    }


def test_lqr_functions_check_the_shapes_with_two_actions() -> None:
    """R smaller than (m, m) (a shape that compares below it) is refused too."""
    args = _lqr()
    args["B"] = np.eye(2)
    args["K"] = np.zeros((2, 2))
    for shape in ((1, 1), (2, 1), (1, 2), (3, 3)):
        args["R"] = np.eye(*shape)
        _raises(
            ref.linear_policy_value,
            **args,
            match=re.escape(f"got A (2, 2), B (2, 2), Q (2, 2), R {shape}, K (2, 2)"),
        )
    args["R"] = np.eye(2)
    assert ref.linear_policy_value(**args).shape == (2, 2)  # type: ignore[arg-type]


def test_lqr_functions_check_the_shapes() -> None:
    d_by_d = "need the shapes A (d, d), B (d, m), Q (d, d), R (m, m), K (m, d); got "
    for name, shape in (
        ("A", (3, 3)),
        ("A", (2, 3)),
        ("A", (1, 1)),
        ("Q", (3, 3)),
        ("Q", (1, 2)),
        ("R", (2, 2)),
        ("R", (1, 2)),
        ("K", (2, 2)),
        ("K", (1, 3)),
        ("K", (1, 1)),
    ):
        args = _lqr()
        args[name] = np.zeros(shape)
        _raises(ref.linear_policy_value, **args, match="^" + re.escape(d_by_d))
        _raises(ref.linear_policy_q, **args, match="^" + re.escape(d_by_d))


@pytest.mark.parametrize("gamma", [True, "0.9", None])
def test_lqr_gamma_must_be_a_number(gamma: object) -> None:
    args = _lqr()
    args["gamma"] = gamma
    _raises(
        ref.linear_policy_value,
        **args,
        match=rf"^gamma must be a number in \(0, 1\], got {re.escape(repr(gamma))}$",
    )


@pytest.mark.parametrize("gamma", [0, 0.0, -0.5, 1.0 + 1e-9, 1.5, np.nan])
def test_lqr_gamma_must_be_in_zero_one(gamma: float) -> None:
    args = _lqr()
    args["gamma"] = gamma
    _raises(
        ref.linear_policy_value,
        **args,
        match=rf"^gamma must be in \(0, 1\], got {re.escape(repr(gamma))}$",
    )


def test_lqr_accepts_gamma_one_and_integer_gamma() -> None:
    for gamma in (1, 1.0, np.float64(0.5)):
        args = _lqr()
        args["gamma"] = gamma
        P = ref.linear_policy_value(**args)  # type: ignore[arg-type]
        A = np.asarray(args["A"])
        assert np.allclose(P, np.eye(2) + float(gamma) * A.T @ P @ A)


def test_lqr_refuses_a_policy_that_does_not_stabilize() -> None:
    args = _lqr()
    args["K"] = np.array([[1.0, 0.0]])  # A + B K has eigenvalues 1.5 and 0.4
    _raises(
        ref.linear_policy_value,
        **args,
        match=r"^the policy a = K s does not stabilize the system: sqrt\(gamma\) \(A \+ B K\) has spectral "
        r"radius 1\.4645 >= 1, so its discounted cost is infinite$",
    )
    # spectral radius exactly 1 is refused, just below 1 is accepted
    args = _lqr()
    args["A"] = np.diag([1.0, 0.5])
    args["gamma"] = 1.0
    _raises(ref.linear_policy_value, **args, match="does not stabilize the system")
    args["A"] = np.diag([0.999, 0.5])
    P = ref.linear_policy_value(**args)  # type: ignore[arg-type]
    assert P[0, 0] == pytest.approx(1.0 / (1.0 - 0.999**2))


def _sigma0(**changes: object) -> float:
    args = _lqr()
    args["Sigma0"] = np.eye(2)
    args.update(changes)
    return ref.linear_policy_objective(**args)  # type: ignore[arg-type]


def test_the_start_covariance_must_be_symmetric_positive_semidefinite() -> None:
    for shape in ((1, 1), (3, 3), (2, 3)):
        _raises(
            _sigma0,
            Sigma0=np.eye(*shape),
            match=rf"^Sigma0 must have shape \(2, 2\), got \({shape[0]}, {shape[1]}\)$",
        )
        _raises(
            ref.discounted_state_covariance,
            _lqr()["A"],
            _lqr()["B"],
            0.9,
            _lqr()["K"],
            np.eye(*shape),
            match=rf"^Sigma0 must have shape \(2, 2\), got \({shape[0]}, {shape[1]}\)$",
        )
    msg = (
        r"^Sigma0 must be a symmetric positive semidefinite matrix \(E\[s_0 s_0\^T\]\)$"
    )
    for S0 in (
        [[1.0, 0.5], [0.0, 1.0]],  # not symmetric
        [[1.0, 1e-6], [0.0, 1.0]],
        [[1.0, 0.0], [0.0, -1.0]],  # an eigenvalue -1
        [[1.0, 0.0], [0.0, -1e-9]],
        [[-1.0, 0.0], [0.0, -1.0]],
        [[0.5, 1.0], [1.0, 0.5]],  # symmetric, eigenvalues 1.5 and -0.5
        [[2.0, 1.0], [0.6, 2.0]],  # not symmetric, its entries within a factor 2
        [[1.0, 0.0], [0.0, -2.5e-12]],  # below -1e-12 (1 + max |S0|) = -2e-12
    ):
        _raises(_sigma0, Sigma0=np.array(S0), match=msg)
    # rank one, zero, and a rounding-level asymmetry or negative eigenvalue are accepted
    P = ref.linear_policy_value(**_lqr())  # type: ignore[arg-type]
    assert _sigma0(Sigma0=np.array([[1.0, 1.0], [1.0, 1.0]])) == pytest.approx(-P.sum())
    assert _sigma0(Sigma0=np.zeros((2, 2))) == 0.0
    assert _sigma0(Sigma0=np.array([[2.0, 1e-13], [0.0, 3.0]])) == pytest.approx(
        -(2 * P[0, 0] + 3 * P[1, 1])
    )
    assert _sigma0(Sigma0=np.array([[1.0, 0.0], [0.0, -1e-13]])) == pytest.approx(
        -P[0, 0]
    )
    assert _sigma0(Sigma0=np.array([[4.0, 0.0], [0.0, -4.5e-12]])) == pytest.approx(
        -4 * P[0, 0]
    )
    # exactly at the bound -1e-12 (1 + max |S0|), and a rounding-level asymmetry of
    # entries of size 1 (within rtol = 1e-10)
    assert _sigma0(Sigma0=np.array([[1.0, 0.0], [0.0, -2e-12]])) == pytest.approx(
        -P[0, 0]
    )
    S0 = np.array([[2.0, 1.0 + 1e-12], [1.0, 2.0]])
    assert _sigma0(Sigma0=S0) == pytest.approx(-np.sum(P * S0))


def test_discounted_state_covariance_checks_b_first() -> None:
    _raises(
        ref.discounted_state_covariance,
        np.eye(2),
        np.zeros(2),
        0.9,
        np.zeros((1, 2)),
        np.eye(2),
        match=r"^B must have 2 dimensions, got shape \(2,\)$",
    )


@pytest.mark.parametrize("alpha", [True, "1", None])
def test_the_temperature_must_be_a_number(alpha: object) -> None:
    for fn, args in (
        (ref.soft_value, (np.zeros(2),)),
        (ref.soft_greedy_policy, (np.zeros(2),)),
        (ref.soft_bellman_backup, (_mdp(), np.zeros((3, 2)))),
    ):
        _raises(
            fn,
            *args,
            alpha,
            match=rf"^alpha \(the temperature\) must be a number >= 0, got {re.escape(repr(alpha))}$",
        )


@pytest.mark.parametrize("alpha", [-1.0, -1e-300, np.inf, np.nan])
def test_the_temperature_must_be_finite_and_nonnegative(alpha: float) -> None:
    for fn, args in (
        (ref.soft_value, (np.zeros(2),)),
        (ref.soft_greedy_policy, (np.zeros(2),)),
        (ref.soft_value_iteration, (_mdp(),)),
        (ref.soft_policy_evaluation, (_mdp(), np.zeros(3, dtype=int))),
    ):
        _raises(
            fn,
            *args,
            alpha,
            match=rf"^alpha \(the temperature\) must be finite and >= 0, got {re.escape(repr(alpha))}$",
        )


def test_the_temperature_zero_and_integer_temperatures() -> None:
    q = np.array([[1.0, 3.0, 3.0], [0.0, 0.0, -1.0]])
    assert ref.soft_value(q, 0).tolist() == [3.0, 0.0]
    assert np.allclose(ref.soft_greedy_policy(q, 0), [[0, 0.5, 0.5], [0.5, 0.5, 0]])
    assert np.allclose(
        ref.soft_value(q[:, :2], 1), [3 + np.log1p(np.exp(-2)), np.log(2)]
    )
    # over the last axis, for one state (A,) and for batches (n, S, A) alike
    q3 = np.stack([q, q[::-1], 2 * q])
    assert np.allclose(ref.soft_value(q3, 0), q3.max(axis=-1))
    assert np.allclose(
        ref.soft_value(q3, 0.5), 0.5 * np.log(np.exp(2 * q3).sum(axis=-1))
    )
    assert np.allclose(ref.soft_value(q[0], 0.5), 0.5 * np.log(np.exp(2 * q[0]).sum()))
    assert ref.soft_value(q[0], 0) == 3.0
    soft = np.exp(q3 / 0.5) / np.exp(q3 / 0.5).sum(axis=-1, keepdims=True)
    assert np.allclose(ref.soft_greedy_policy(q3, 0.5), soft)
    assert np.allclose(ref.soft_greedy_policy(q[0], 0.5), soft[0, 0])
    # one action: the soft maximum is the value itself
    assert np.allclose(ref.soft_value(np.array([[2.0], [5.0]]), 0.5), [2.0, 5.0])


def test_soft_values_need_an_action_axis() -> None:
    for fn in (ref.soft_value, ref.soft_greedy_policy):
        for q, shape in (
            (np.float64(1.0), "()"),
            (np.zeros((2, 0)), "(2, 0)"),
            (np.zeros(0), "(0,)"),
        ):
            _raises(
                fn,
                q,
                1.0,
                match=re.escape(
                    f"q must have an action axis (the last one) with at least one action, got {shape}"
                ),
            )


def test_soft_tabular_functions_need_a_discounted_mdp_and_a_q_table() -> None:
    mdp = _mdp()
    _raises(
        ref.soft_value_iteration,
        "mdp",
        1.0,
        match="^mdp must be a TabularMDP, got str$",
    )
    undiscounted = TabularMDP(mdp.P, mdp.R, 1.0)
    for fn, args in (
        (ref.soft_value_iteration, ()),
        (ref.soft_bellman_backup, (np.zeros((3, 2)),)),
        (ref.soft_policy_evaluation, (np.zeros(3, dtype=int),)),
    ):
        _raises(
            fn,
            undiscounted,
            *args,
            1.0,
            match=r"^maximum-entropy values need gamma < 1: under gamma = 1",
        )
    for shape in ((3, 1), (3, 3), (2, 2), (4, 2)):
        _raises(
            ref.soft_bellman_backup,
            mdp,
            np.zeros(shape),
            1.0,
            match=rf"^Q must have shape \(S, A\) = \(3, 2\), got \({shape[0]}, {shape[1]}\)$",
        )
        _raises(
            ref.soft_value_iteration,
            mdp,
            1.0,
            Q0=np.zeros(shape),
            match=rf"^Q0 must have shape \(S, A\) = \(3, 2\), got \({shape[0]}, {shape[1]}\)$",
        )
    # gamma = 0: one sweep gives Q = R
    myopic = TabularMDP(mdp.P, mdp.R, 0.0)
    res = ref.soft_value_iteration(myopic, 1.0)
    assert np.allclose(res.Q, mdp.R) and res.iterations == 1


def test_soft_value_iteration_stops_at_the_first_residual_below_the_threshold() -> None:
    """One state, one action, gamma = 1/2, R = 1: Q_k = 2 - 2^(1 - k) and the residuals
    2^(1 - k) are exact in float64. With tol = 2^-9 the threshold tol (1 - gamma) / (2 gamma)
    is 2^-10, which the residual of sweep 11 equals: not below it, so the run goes on to sweep
    12. (The residual of sweep 1 is 1: no reason to stop there.)"""
    mdp = TabularMDP(np.ones((1, 1, 1)), np.array([[1.0]]), 0.5)
    for alpha in (0.0, 0.5):
        res = ref.soft_value_iteration(mdp, alpha, tol=2.0**-9)
        assert res.iterations == 12
        assert res.residuals.tolist() == [2.0 ** (-k) for k in range(12)]
        assert res.Q.tolist() == [[2.0 - 2.0**-11]]


def test_soft_value_iteration_stops_when_a_sweep_changes_nothing() -> None:
    """A tolerance so small that its threshold rounds to 0 (5e-324 (1 - gamma) / (2 gamma)):
    the run stops at the first sweep that leaves Q exactly as it was."""
    mdp = TabularMDP(np.ones((1, 1, 1)), np.array([[1.0]]), 0.9)
    res = ref.soft_value_iteration(mdp, 0.0, tol=5e-324, max_iterations=5000)
    assert res.residuals[-1] == 0.0 and np.all(res.residuals[:-1] > 0)
    assert res.Q[0, 0] == pytest.approx(10.0)


@pytest.mark.parametrize("tol", [0, 0.0, -1e-3, "1e-8", None])
def test_soft_value_iteration_needs_a_positive_tolerance(tol: object) -> None:
    _raises(
        ref.soft_value_iteration,
        _mdp(),
        1.0,
        tol,
        match=rf"^tol must be a positive number, got {re.escape(repr(tol))}$",
    )


def test_soft_value_iteration_result_and_defaults() -> None:
    mdp = _mdp()
    res = ref.soft_value_iteration(mdp, 0.5)
    # the documented default tol = 1e-8 and the stopping rule tol (1 - gamma) / (2 gamma)
    r = res.residuals
    assert r[-1] < 1e-8 * 0.1 / 1.8 <= r[-2]
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.iterations = 0  # type: ignore[misc]
    # a tolerance of 1 is a tolerance, an integer one too
    assert ref.soft_value_iteration(mdp, 0.5, tol=1).iterations < res.iterations
    # Q0 is a starting point: the same fixed point, and Q0 itself is not modified
    Q0 = np.full((3, 2), 5.0)
    again = ref.soft_value_iteration(mdp, 0.5, Q0=Q0)
    assert np.allclose(again.Q, res.Q, atol=1e-8) and np.all(Q0 == 5.0)
    _raises(
        ref.soft_value_iteration,
        mdp,
        0.5,
        max_iterations=3,
        match=r"^soft value iteration did not reach tol = 1e-08 in 3 sweeps$",
    )
    # max_iterations sweeps are allowed, and no more: the run that needs k sweeps converges
    # with max_iterations = k and reports k, and refuses with k - 1
    k = res.iterations
    assert ref.soft_value_iteration(mdp, 0.5, max_iterations=k).iterations == k
    _raises(
        ref.soft_value_iteration,
        mdp,
        0.5,
        max_iterations=k - 1,
        match=rf"^soft value iteration did not reach tol = 1e-08 in {k - 1} sweeps$",
    )
    assert len(res.residuals) == k
