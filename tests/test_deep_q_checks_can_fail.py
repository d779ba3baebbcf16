"""Every deep Q-learning theorem's check can fail: each one catches a plausible bug.

Each mutant is the reference with one realistic mistake of DQN code (many of them are the
classic bugs of published implementations). ``assert_caught`` runs the check on it with a
fixed seed, asserts that it fails, that the counterexample it prints rebuilds an input on
which the mutant fails again, and that the reference passes on that input.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from mutant_harness import assert_caught, edited, theorems_of

import reference as ref


# ---------------------------------------------------------------- targets
def double_dqn_selects_with_target(
    r_t: Any, discount_t: Any, q_t_target: Any, q_t_online: Any
) -> np.ndarray:
    """BUG: the target network both selects and evaluates (plain DQN under Double DQN's name)."""
    return ref.dqn_targets(r_t, discount_t, q_t_target)


def double_dqn_evaluates_with_online(
    r_t: Any, discount_t: Any, q_t_target: Any, q_t_online: Any
) -> np.ndarray:
    """BUG: the roles swapped: the target network selects and the online network evaluates."""
    return ref.double_dqn_targets(r_t, discount_t, q_t_online, q_t_target)


def dqn_bootstraps_terminal(r_t: Any, discount_t: Any, q_t: Any) -> np.ndarray:
    """BUG: gamma applied without the (1 - terminated) mask: terminal states bootstrap."""
    d = np.asarray(discount_t, dtype=float)
    return np.asarray(r_t, dtype=float) + np.where(d > 0, d, 0.99) * np.asarray(
        q_t, dtype=float
    ).max(axis=1)


# ---------------------------------------------------------------- Huber
def huber_grad_unclipped(delta: Any, kappa: float = 1.0) -> np.ndarray:
    """BUG: the raw TD error, the clipping forgotten (the squared loss's gradient)."""
    return np.asarray(delta, dtype=float).copy()


def huber_loss_discontinuous(delta: Any, kappa: float = 1.0) -> np.ndarray:
    """BUG: kappa |delta| in the tails, without the - kappa / 2 that joins the two pieces."""
    x = np.asarray(delta, dtype=float)
    return np.where(np.abs(x) <= kappa, 0.5 * x**2, kappa * np.abs(x))


def huber_loss_clipped_value(delta: Any, kappa: float = 1.0) -> np.ndarray:
    """BUG: the squared loss of the clipped error, (1/2) clip(delta)^2: flat, zero gradient in the tails."""
    return 0.5 * np.clip(np.asarray(delta, dtype=float), -kappa, kappa) ** 2


# ---------------------------------------------------------------- dueling
def dueling_without_baseline(v: Any, adv: Any, aggregator: str = "mean") -> np.ndarray:
    """BUG: Q = V + A, the naive sum that leaves V and A unidentifiable."""
    return np.asarray(v, dtype=float)[..., None] + np.asarray(adv, dtype=float)


def dueling_max_subtracts_mean(
    v: Any, adv: Any, aggregator: str = "mean"
) -> np.ndarray:
    """BUG: the max aggregator subtracts the mean."""
    return ref.dueling_q(v, adv, "mean")


# ---------------------------------------------------------------- target updates
def polyak_tau_swapped(target: Any, online: Any, tau: float) -> np.ndarray:
    """BUG: tau on the old target, theta^- <- tau theta^- + (1 - tau) theta."""
    return tau * np.asarray(target, dtype=float) + (1 - tau) * np.asarray(
        online, dtype=float
    )


def hard_update_off_by_one(
    target: Any, online: Any, step: int, period: int
) -> np.ndarray:
    """BUG: copies at steps 1, C + 1, 2C + 1, ... (step counted from 1 in the test)."""
    return np.array(online if (step - 1) % period == 0 else target, dtype=float)


# ---------------------------------------------------------------- n-step targets
def n_step_across_episodes(
    r_t: Any, terminated_t: Any, truncated_t: Any, q_next_t: Any, gamma: float, n: int
) -> np.ndarray:
    """BUG: the n-step window runs on across episode ends (only the stream's end stops it)."""
    none = np.zeros(len(r_t), dtype=bool)
    term = np.asarray(terminated_t)
    R, discount, last = ref.n_step_transitions(r_t, none, none, gamma, n)
    discount = discount * (1.0 - term[last])
    return R + discount * np.asarray(q_next_t, dtype=float).max(axis=1)[last]


def n_step_truncation_as_termination(
    r_t: Any, terminated_t: Any, truncated_t: Any, q_next_t: Any, gamma: float, n: int
) -> np.ndarray:
    """BUG: a time-limit truncation treated as a termination: no bootstrap from the last observation."""
    term = np.asarray(terminated_t) | np.asarray(truncated_t)
    return ref.n_step_targets(r_t, term, truncated_t, q_next_t, gamma, n)


# ---------------------------------------------------------------- prioritized replay
def per_probabilities_alpha_ignored(priorities: Any, alpha: float) -> np.ndarray:
    """BUG: P(i) = p_i / sum_k p_k whatever alpha."""
    p = np.asarray(priorities, dtype=float)
    return p / p.sum()


def per_probabilities_alpha_outside(priorities: Any, alpha: float) -> np.ndarray:
    """BUG: (p_i / sum_k p_k)^alpha, the exponent applied after normalizing."""
    p = np.asarray(priorities, dtype=float)
    P = (p / p.sum()) ** alpha
    return P


def per_weights_unnormalized(probs: Any, beta: float) -> np.ndarray:
    """BUG: (N P(i))^-beta, not divided by the maximum weight."""
    P = np.asarray(probs, dtype=float)
    return (P.size * P) ** -beta


def per_weights_wrong_sign(probs: Any, beta: float) -> np.ndarray:
    """BUG: (N P(i))^beta / max: frequent items up-weighted instead of down-weighted."""
    P = np.asarray(probs, dtype=float)
    w = (P.size * P) ** beta
    return w / w.max()


# ---------------------------------------------------------------- C51
def projection_leaks_at_edges(
    z: Any, p_t: Any, r_t: Any, discount_t: Any
) -> np.ndarray:
    """BUG: shifted atoms outside [V_min, V_max] are dropped instead of clipped onto the edges."""
    atoms = np.asarray(z, dtype=float)
    dz = atoms[1] - atoms[0]
    Tz = (
        np.asarray(r_t, dtype=float)[:, None]
        + np.asarray(discount_t, dtype=float)[:, None] * atoms
    )
    hat = np.clip(1.0 - np.abs(Tz[:, None, :] - atoms[None, :, None]) / dz, 0.0, 1.0)
    return np.einsum("bij,bj->bi", hat, np.asarray(p_t, dtype=float))


def projection_floor_ceil_as_printed(
    z: Any, p_t: Any, r_t: Any, discount_t: Any
) -> np.ndarray:
    """BUG: Algorithm 1 as printed, m_l += p (u - b), m_u += p (b - l): an atom landing exactly
    on the support (b integer, l = u) loses its mass."""
    atoms = np.asarray(z, dtype=float)
    p = np.asarray(p_t, dtype=float)
    K, dz = atoms.size, atoms[1] - atoms[0]
    Tz = np.clip(
        np.asarray(r_t)[:, None] + np.asarray(discount_t)[:, None] * atoms,
        atoms[0],
        atoms[-1],
    )
    b = (Tz - atoms[0]) / dz
    lo, up = np.floor(b).astype(int), np.ceil(b).astype(int)
    m = np.zeros_like(p)
    for row in range(p.shape[0]):
        np.add.at(m[row], np.clip(lo[row], 0, K - 1), p[row] * (up[row] - b[row]))
        np.add.at(m[row], np.clip(up[row], 0, K - 1), p[row] * (b[row] - lo[row]))
    return m


def projection_unshifted_discount(
    z: Any, p_t: Any, r_t: Any, discount_t: Any
) -> np.ndarray:
    """BUG: the reward added but the discount forgotten: the projection of r + Z."""
    return ref.categorical_projection(
        z, p_t, r_t, np.ones_like(np.asarray(discount_t, dtype=float))
    )


# ---------------------------------------------------------------- the sum tree
class SumTreeAddsOnOverwrite(ref.SumTree):
    """BUG: the ancestors get the new priority added, not the change: an overwrite leaves the
    old priority counted in every sum above the leaf."""

    def update(self, index: int, priority: float) -> None:
        k = self.first_leaf + int(index)
        self.nodes[k] = float(priority)
        k //= 2
        while k >= 1:
            self.nodes[k] += float(priority)
            k //= 2


class SumTreeMassNotReduced(ref.SumTree):
    """BUG: going right, the left child's sum is not subtracted from the mass."""

    def find(self, mass: Any) -> np.ndarray:
        u = np.array(mass, dtype=float)
        k = np.ones(u.shape, dtype=np.int64)
        for _ in range(self.first_leaf.bit_length() - 1):
            go_right = (u >= self.nodes[2 * k]) & (self.nodes[2 * k + 1] > 0)
            k = 2 * k + go_right
        return k - self.first_leaf


class SumTreeProportionalToSquares(ref.SumTree):
    """BUG: the leaves store p^2 (alpha = 2 applied twice by a caller's convention mixed up)."""

    def update(self, index: int, priority: float) -> None:
        super().update(index, float(priority) ** 2)


class SumTreeUnstratified(ref.SumTree):
    """BUG: the B masses drawn uniformly over [0, T), not one from each stratum."""

    def sample(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        return self.find(rng.random(batch_size) * self.total)


class SumTreeStrataOffByOne(ref.SumTree):
    """BUG: the k-th mass from stratum k + 1 (clipped to the total), so the first stratum is
    never drawn and the last twice."""

    def sample(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        u = (np.arange(batch_size) + 1 + rng.random(batch_size)) * (
            self.total / batch_size
        )
        return self.find(np.minimum(u, self.total))


class SumTreeStrataDivided(ref.SumTree):
    """BUG (a survivor of make mutate): (k / U_k) for k + U_k, so every draw after the first
    lands far beyond its stratum, clamped to the total: the last leaves are drawn B - 1 times."""

    sample = edited(
        ref.SumTree.sample,
        "u = (np.arange(batch_size) + rng.random(batch_size)) * (self.total / batch_size)",
        "u = (np.arange(batch_size) / rng.random(batch_size)) * (self.total / batch_size)",
    )


class SumTreeEntersEmptyRight(ref.SumTree):
    """BUG (a survivor of make mutate): the walk goes right whenever u >= the left sum, into
    a right subtree of sum 0 too, so a mass on a boundary (the total, as a clamped stratified
    draw can be) lands on a leaf of priority 0 or a padding leaf past the capacity."""

    find = edited(
        ref.SumTree.find,
        "right_ok = self.nodes[2 * k + 1] > 0",
        "right_ok = self.nodes[2 * k + 1] > -1",
    )


class SumTreeClosedOnTheLeft(ref.SumTree):
    """BUG (a survivor of make mutate): u > left for u >= left, so a mass on the boundary
    c_i of two leaves goes to leaf i - 1, whose interval [c_{i-1}, c_i) does not hold it."""

    find = edited(
        ref.SumTree.find,
        "go_right = (u >= left) & right_ok",
        "go_right = (u > left) & right_ok",
    )


# ---------------------------------------------------------------- distributional Bellman operator
def backup_without_gamma(mdp: Any, policy: Any, atoms: Any, probs: Any) -> Any:
    """BUG: the successor's return is not discounted: R + Z(S') instead of R + gamma Z(S')."""
    undiscounted = ref.TabularMDP(mdp.P, mdp.R, 1.0)
    return ref.distributional_backup(undiscounted, policy, atoms, probs)


def backup_ignores_policy(mdp: Any, policy: Any, atoms: Any, probs: Any) -> Any:
    """BUG: the actions mixed uniformly, whatever the policy."""
    S, A = mdp.n_states, mdp.n_actions
    return ref.distributional_backup(mdp, np.full((S, A), 1.0 / A), atoms, probs)


def backup_shifts_by_gamma_r(mdp: Any, policy: Any, atoms: Any, probs: Any) -> Any:
    """BUG: the reward discounted with the return: gamma (R + Z(S'))."""
    scaled = ref.TabularMDP(mdp.P, mdp.gamma * mdp.R, mdp.gamma)
    return ref.distributional_backup(scaled, policy, atoms, probs)


# ---------------------------------------------------------------- noisy networks
def _f(e: Any) -> np.ndarray:
    return np.sign(e) * np.sqrt(np.abs(e))


def noisy_linear_without_sqrt(*args: Any) -> np.ndarray:
    """BUG: the factorized noise without f: eps_w = eps_in eps_out^T, eps_b = eps_out."""
    x, mu_w, sigma_w, mu_b, sigma_b, eps_in, eps_out = args
    w = np.asarray(mu_w) + np.asarray(sigma_w) * np.outer(eps_in, eps_out)
    return (
        np.asarray(x) @ w + np.asarray(mu_b) + np.asarray(sigma_b) * np.asarray(eps_out)
    )


def noisy_linear_even_bias_noise(*args: Any) -> np.ndarray:
    """BUG: the bias noise |f(eps_out)|, which does not average out."""
    x, mu_w, sigma_w, mu_b, sigma_b, eps_in, eps_out = args
    w = np.asarray(mu_w) + np.asarray(sigma_w) * np.outer(_f(eps_in), _f(eps_out))
    return (
        np.asarray(x) @ w + np.asarray(mu_b) + np.asarray(sigma_b) * np.abs(_f(eps_out))
    )


def noisy_linear_sigma_ignored(*args: Any) -> np.ndarray:
    """BUG: the noise added unscaled: mu_w + eps_w (sigma never used)."""
    x, mu_w, sigma_w, mu_b, sigma_b, eps_in, eps_out = args
    w = np.asarray(mu_w) + np.outer(_f(eps_in), _f(eps_out))
    return np.asarray(x) @ w + np.asarray(mu_b) + _f(eps_out)


# ---------------------------------------------------------------- the DQN step
def dqn_step_bootstraps_online(
    theta: Any, theta_target: Any, *args: Any, **kw: Any
) -> np.ndarray:
    """BUG: the targets come from the online parameters: the target network is never used."""
    return ref.linear_dqn_step(theta, theta, *args, **kw)


def dqn_step_sums_the_batch(
    theta: Any, theta_target: Any, phi_tm1: Any, *args: Any, **kw: Any
) -> np.ndarray:
    """BUG: the gradient summed over the batch instead of averaged (a step B times too long)."""
    B = np.asarray(phi_tm1).shape[0]
    out = ref.linear_dqn_step(theta, theta_target, phi_tm1, *args, **kw)
    return np.asarray(theta) + B * (out - np.asarray(theta))


def dqn_step_ignores_weights(*args: Any, weights: Any = None, **kw: Any) -> np.ndarray:
    """BUG: prioritized replay's importance weights dropped from the loss."""
    return ref.linear_dqn_step(*args, **kw)


def dqn_step_ignores_kappa(*args: Any, kappa: Any = None, **kw: Any) -> np.ndarray:
    """BUG: the squared loss's gradient under the Huber loss: the TD error is never clipped."""
    return ref.linear_dqn_step(*args, **kw)


def dqn_step_terminal_bootstraps(
    theta: Any,
    theta_target: Any,
    phi_tm1: Any,
    a_tm1: Any,
    r_t: Any,
    discount_t: Any,
    *args: Any,
    **kw: Any,
) -> np.ndarray:
    """BUG: every transition bootstraps with gamma, terminated ones included."""
    d = np.asarray(discount_t, dtype=float)
    gamma = float(d.max(initial=0.0)) or 0.99
    return ref.linear_dqn_step(
        theta, theta_target, phi_tm1, a_tm1, r_t, np.full_like(d, gamma), *args, **kw
    )


def dqn_step_double_selects_with_target(
    theta: Any, theta_target: Any, *args: Any, double: bool = False, **kw: Any
) -> np.ndarray:
    """BUG: Double DQN's action chosen by the target network (plain DQN under its name)."""
    return ref.linear_dqn_step(theta, theta_target, *args, **kw)


def dqn_step_residual_gradient(
    theta: Any,
    theta_target: Any,
    phi_tm1: Any,
    a_tm1: Any,
    r_t: Any,
    discount_t: Any,
    phi_t: Any,
    alpha: float,
    **kw: Any,
) -> np.ndarray:
    """BUG: the gradient also flows through the target (the residual gradient), though y is a
    constant of the step: - gamma_t phi(s') e_{a*} is added to each sample's gradient."""
    out = ref.linear_dqn_step(
        theta, theta_target, phi_tm1, a_tm1, r_t, discount_t, phi_t, alpha, **kw
    )
    f1, d = np.asarray(phi_t, dtype=float), np.asarray(discount_t, dtype=float)
    B = f1.shape[0]
    q_next = f1 @ np.asarray(theta_target, dtype=float)
    a_star = q_next.argmax(axis=1)
    f0 = np.asarray(phi_tm1, dtype=float)
    delta = (
        np.asarray(r_t, dtype=float)
        + d * q_next.max(axis=1)
        - (f0 @ np.asarray(theta, dtype=float))[np.arange(B), np.asarray(a_tm1)]
    )
    coef = np.zeros_like(q_next)
    coef[np.arange(B), a_star] = -alpha * d * delta / B
    return out + f1.T @ coef


# ---------------------------------------------------------------- the tabular DQN loop
def tabular_dqn_target_never_copied(
    *args: Any, target_every: int = 100, **kw: Any
) -> Any:
    """BUG: the target table is never refreshed (the copy every C steps forgotten)."""
    return ref.tabular_dqn(*args, target_every=10**9, **kw)


def tabular_dqn_no_target(*args: Any, target_every: int = 100, **kw: Any) -> Any:
    """BUG: the targets come from the online table: the target network is left out."""
    return ref.tabular_dqn(*args, target_every=1, **kw)


def tabular_dqn_history_before_updates(*args: Any, **kw: Any) -> Any:
    """BUG: Q_history[k] is the table at the start of episode k, not after it."""
    res = ref.tabular_dqn(*args, **kw)
    Q0 = kw.get("Q0")
    start = np.zeros_like(res.Q) if Q0 is None else np.asarray(Q0, dtype=float)
    shifted = np.concatenate([start[None], res.Q_history[:-1]])
    return ref.TabularDQNResult(
        res.Q, res.episode_returns, res.episode_lengths, res.initial_actions, shifted
    )


def tabular_dqn_unit_step(*args: Any, alpha: float = 0.1, **kw: Any) -> Any:
    """BUG: the step size ignored (alpha = 1: each step overwrites Q(s, a) with its target)."""
    return ref.tabular_dqn(*args, alpha=1.0, **kw)


#: BUG (a survivor of make mutate): the largest log-priority added instead of subtracted, so
#: p^alpha is no longer rescaled before exp and overflows (or underflows) for huge (or tiny)
#: priorities; exact on moderate ones.
per_probabilities_unshifted = edited(
    ref.per_probabilities,
    "w = np.exp(a * (np.log(p) - np.log(p).max()))",
    "w = np.exp(a * (np.log(p) + np.log(p).max()))",
)

#: BUG (a survivor of make mutate): the bias noise subtracted, y = ... + mu_b - sigma_b eps_b;
#: antithetic pairs and sigma = 0 cannot tell, the sign of dy / d sigma_b can.
noisy_linear_bias_noise_negated = edited(
    ref.noisy_linear,
    "return xx @ (w + sw * np.outer(f_in, f_out)) + b + sb * f_out",
    "return xx @ (w + sw * np.outer(f_in, f_out)) + b - sb * f_out",
)


MUTANTS = [
    (
        "double-dqn-reduces",
        "selects with the target network",
        {"double_dqn_targets": double_dqn_selects_with_target},
    ),
    (
        "double-dqn-reduces",
        "roles swapped",
        {"double_dqn_targets": double_dqn_evaluates_with_online},
    ),
    (
        "double-dqn-reduces",
        "terminal states bootstrap",
        {"dqn_targets": dqn_bootstraps_terminal},
    ),
    (
        "huber-is-clipped-error",
        "gradient not clipped",
        {"huber_grad": huber_grad_unclipped},
    ),
    (
        "huber-is-clipped-error",
        "tails not joined",
        {"huber_loss": huber_loss_discontinuous},
    ),
    (
        "huber-is-clipped-error",
        "loss of the clipped error",
        {"huber_loss": huber_loss_clipped_value},
    ),
    (
        "dueling-identifiability",
        "no baseline subtracted",
        {"dueling_q": dueling_without_baseline},
    ),
    (
        "dueling-identifiability",
        "max aggregator subtracts the mean",
        {"dueling_q": dueling_max_subtracts_mean},
    ),
    ("target-updates", "tau on the old target", {"polyak_update": polyak_tau_swapped}),
    (
        "target-updates",
        "hard update off by one step",
        {"hard_update": hard_update_off_by_one},
    ),
    (
        "n-step-targets",
        "window crosses episode ends",
        {"n_step_targets": n_step_across_episodes},
    ),
    (
        "n-step-targets",
        "truncation as termination",
        {"n_step_targets": n_step_truncation_as_termination},
    ),
    (
        "per-probabilities",
        "alpha ignored",
        {"per_probabilities": per_probabilities_alpha_ignored},
    ),
    (
        "per-probabilities",
        "log-priorities not shifted by their maximum",
        {"per_probabilities": per_probabilities_unshifted},
    ),
    (
        "per-probabilities",
        "alpha after normalizing",
        {"per_probabilities": per_probabilities_alpha_outside},
    ),
    (
        "per-weights-unbiased",
        "weights not normalized",
        {"per_weights": per_weights_unnormalized},
    ),
    (
        "per-weights-unbiased",
        "exponent of the wrong sign",
        {"per_weights": per_weights_wrong_sign},
    ),
    (
        "categorical-projection",
        "mass leaks at the edges",
        {"categorical_projection": projection_leaks_at_edges},
    ),
    (
        "categorical-projection",
        "Algorithm 1 as printed (l = u)",
        {"categorical_projection": projection_floor_ceil_as_printed},
    ),
    (
        "categorical-projection",
        "discount forgotten",
        {"categorical_projection": projection_unshifted_discount},
    ),
    (
        "sum-tree-invariant",
        "overwrite adds to the ancestors",
        {"SumTree": SumTreeAddsOnOverwrite},
    ),
    (
        "sum-tree-invariant",
        "leaves store p squared",
        {"SumTree": SumTreeProportionalToSquares},
    ),
    ("sum-tree-invariant", "unstratified sample", {"SumTree": SumTreeUnstratified}),
    ("sum-tree-invariant", "strata off by one", {"SumTree": SumTreeStrataOffByOne}),
    ("sum-tree-invariant", "k / U_k for k + U_k", {"SumTree": SumTreeStrataDivided}),
    (
        "per-sampling-distribution",
        "mass not reduced going right",
        {"SumTree": SumTreeMassNotReduced},
    ),
    (
        "per-sampling-distribution",
        "leaves store p squared",
        {"SumTree": SumTreeProportionalToSquares},
    ),
    (
        "per-sampling-distribution",
        "walks into an empty right subtree",
        {"SumTree": SumTreeEntersEmptyRight},
    ),
    (
        "per-sampling-distribution",
        "boundary masses go left",
        {"SumTree": SumTreeClosedOnTheLeft},
    ),
    (
        "distributional-contraction",
        "gamma forgotten",
        {"distributional_backup": backup_without_gamma},
    ),
    (
        "distributional-contraction",
        "policy ignored",
        {"distributional_backup": backup_ignores_policy},
    ),
    (
        "distributional-contraction",
        "reward discounted",
        {"distributional_backup": backup_shifts_by_gamma_r},
    ),
    (
        "noisy-linear-mean",
        "bias noise negated",
        {"noisy_linear": noisy_linear_bias_noise_negated},
    ),
    (
        "noisy-linear-mean",
        "noise without f",
        {"noisy_linear": noisy_linear_without_sqrt},
    ),
    (
        "noisy-linear-mean",
        "even bias noise",
        {"noisy_linear": noisy_linear_even_bias_noise},
    ),
    (
        "noisy-linear-mean",
        "sigma ignored",
        {"noisy_linear": noisy_linear_sigma_ignored},
    ),
    (
        "dqn-is-q-learning",
        "sums the batch",
        {"linear_dqn_step": dqn_step_sums_the_batch},
    ),
    (
        "dqn-is-q-learning",
        "Huber not clipped",
        {"linear_dqn_step": dqn_step_ignores_kappa},
    ),
    (
        "dqn-is-q-learning",
        "terminal states bootstrap",
        {"linear_dqn_step": dqn_step_terminal_bootstraps},
    ),
    (
        "dqn-is-q-learning",
        "gradient through the target",
        {"linear_dqn_step": dqn_step_residual_gradient},
    ),
    (
        "dqn-converges-on-tabular",
        "no target network",
        {"linear_dqn_step": dqn_step_bootstraps_online},
    ),
    (
        "dqn-converges-on-tabular",
        "importance weights dropped",
        {"linear_dqn_step": dqn_step_ignores_weights},
    ),
    (
        "gradients-match-finite-differences",
        "sums the batch",
        {"linear_dqn_step": dqn_step_sums_the_batch},
    ),
    (
        "gradients-match-finite-differences",
        "importance weights dropped",
        {"linear_dqn_step": dqn_step_ignores_weights},
    ),
    (
        "gradients-match-finite-differences",
        "Double DQN selects with the target",
        {"linear_dqn_step": dqn_step_double_selects_with_target},
    ),
    (
        "gradients-match-finite-differences",
        "gradient through the target",
        {"linear_dqn_step": dqn_step_residual_gradient},
    ),
    (
        "tabular-dqn-is-lagged-q-learning",
        "target never copied",
        {"tabular_dqn": tabular_dqn_target_never_copied},
    ),
    (
        "tabular-dqn-is-lagged-q-learning",
        "no target table",
        {"tabular_dqn": tabular_dqn_no_target},
    ),
    (
        "tabular-dqn-is-lagged-q-learning",
        "history recorded before the updates",
        {"tabular_dqn": tabular_dqn_history_before_updates},
    ),
    (
        "tabular-dqn-is-lagged-q-learning",
        "step size ignored",
        {"tabular_dqn": tabular_dqn_unit_step},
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
    assert_caught(theorem_id, bug, overrides, max_examples=200)


def test_every_deep_q_theorem_has_a_mutant() -> None:
    assert {t for t, _, _ in MUTANTS} == theorems_of("theory.deep_q")
