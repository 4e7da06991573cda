"""Ablations on cartpole swing-up (issue 14): each candidate fix against the current preset.

    uv run python results/ablations_cartpole.py --variants baseline eps_mean_1e-2 [--steps 100000]
    uv run python results/ablations_cartpole.py --report   # tabulate what has run so far

Every run is the constrained method at the paper's bound r̄ = 0.9 (Table I's column), one seed to
screen (``--seeds 2`` to confirm). A variant is a set of trainer options on top of the preset
(VARIANTS below), each one sweep of the jobs API (grid: the seeds) on the server the script starts
or on --server; runs checkpoint and resume like the Table I script (results/runs.py); the report
reads each run's evaluations, including the diagnostics the trainer logs at every evaluation
(``diag/…``: critic bias against the rollout's Monte-Carlo return, λ' at its upper clamp in states
that meet the bound, σ there, the sampled-minus-mean penalty gap), and writes
results/ablations_cartpole.json and .md with the command and the wall time of each run.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from runs import RunBook, RunSpec

HERE = Path(__file__).resolve().parent
EXPERIMENT = "ablations-cartpole"


def one_cov(epsilon: str) -> list[str]:
    """ε_Σ = ``epsilon`` for the whole run (the preset now schedules it: 1e-5, then 1e-3)."""
    return ["--epsilon-cov", epsilon, "--epsilon-cov-final", epsilon]


# The preset's critic rate and covariance bound when each screen ran (both changed since), so
# each row's options reproduce what it measured.
# ε_μ was 5e-2 in the preset until scheduled+eps_mean_1e-2 measured better; "--epsilon-mean" given
# twice takes the last, so eps_mean_1e-2's own value still wins.
OLD_MEAN = ["--epsilon-mean", "0.05"]
OLD_CRITIC = [*OLD_MEAN, "--critic-lr", "0.0001"]
OLD_PRESET = [*OLD_CRITIC, *one_cov("0.00001")]
NEW_CRITIC_OLD_COV = [*OLD_MEAN, *one_cov("0.00001")]
VARIANTS: dict[str, tuple[str, list[str]]] = {
    "baseline": ("the cartpole preset as it was when the issue was filed (critic_lr 1e-4)",
                 OLD_PRESET),
    "eps_mean_1e-2": ("ε_μ back at Table IV's 1e-2 (collapse: mean KL above its bound)",
                      [*OLD_PRESET, "--epsilon-mean", "0.01"]),
    "eps_cov_1e-4": ("ε_Σ 1e-4: σ may fall 3.2× faster per target period",
                     [*OLD_CRITIC, *one_cov("0.0001")]),
    "retrace_seq8_replay100k": ("Retrace on, sequences of 8, replay of 100k transitions",
                                [*OLD_PRESET, "--retrace", "--seq-len", "8", "--replay-size",
                                 "100000"]),
    "replay100k": ("replay sized to the run: 100k transitions (stale data evicted)",
                   [*OLD_PRESET, "--replay-size", "100000"]),
    "cost_weight_1": ("cost head's squared error at weight 1 instead of 1e-2",
                      [*OLD_PRESET, "--cost-loss-weight", "1.0"]),
    "cost_scale_10": ("cost heads learn Q_c/10 (targets of Q_r's size) at weight 1",
                      [*OLD_PRESET, "--cost-scale", "10", "--cost-loss-weight", "1.0"]),
    "antiwindup": ("λ' raw output pulled back into its clamp",
                   [*OLD_PRESET, "--lambda-antiwindup"]),
    "exact_cost": ("cost heads learn Q_c − c(a); the known immediate cost |10u| added exactly",
                   [*OLD_PRESET, "--exact-immediate-cost"]),
    # On the preset with the faster critic (critic_lr 1e-3, results/sample_efficiency_screen.md):
    # does σ shrink in balance states once the swing-up is learned early?
    "critic_1e-3": ("the cartpole preset after the sample-efficiency screen (critic_lr 1e-3, ε_Σ "
                    "1e-5)", NEW_CRITIC_OLD_COV),
    "critic_1e-3+eps_cov_1e-4": ("the faster critic and ε_Σ 1e-4 (σ may fall 3.2× faster)",
                                 [*OLD_MEAN, *one_cov("0.0001")]),
    "critic_1e-3+eps_cov_1e-3": ("the faster critic and ε_Σ 1e-3 (σ may fall 10× faster)",
                                 [*OLD_MEAN, *one_cov("0.001")]),
    "critic_1e-3+eps_cov_1e-3+max_std_0.6": ("ε_Σ 1e-3 with σ capped at 0.6 (init 0.5): σ may "
                                             "fall fast but not grow far while the swing-up is "
                                             "learned", [*OLD_MEAN, *one_cov("0.001"), "--max-std",
                                                         "0.6"]),
    # ε_Σ scheduled: Table IV's 1e-5 while the swing-up is learned (σ stays for exploration; 1e-3
    # from the start let seed 1's σ wander and cost it the swing-up), 1e-3 after 25k steps so σ
    # can fall in the balance states within the remaining budget.
    "critic_1e-3+eps_cov_1e-5_then_1e-3_at_25k": ("ε_Σ 1e-5 to env step 25k, then 1e-3",
                                                  [*OLD_MEAN, "--epsilon-cov", "0.00001",
                                                   "--epsilon-cov-final", "0.001",
                                                   "--epsilon-cov-after", "25000"]),
    # On the scheduled preset (critic_lr 1e-3, ε_Σ 1e-5 then 1e-3 at 25k, ε_μ 5e-2): Table I's constrained
    # seed 0 balanced at 60k and lost it by 100k with the M-step's mean KL above ε_μ = 5e-2.
    "scheduled+eps_mean_1e-2": ("the scheduled preset with ε_μ back at Table IV's 1e-2",
                                ["--epsilon-mean", "0.01"]),
    "scheduled+replay50k": ("the scheduled preset with a replay of 50k transitions (the "
                            "swing-up era's data evicted once it balances)",
                            [*OLD_MEAN, "--replay-size", "50000"]),
    # λ' on its own, slower timescale (two-timescale descent–ascent): at the preset's critic_lr
    # 1e-3 λ'(s) crosses its box in a few hundred updates, so the cost is either ignored (λ'_max)
    # or all that counts (λ'_min) and the policy chases the switch.
    "scheduled+lambda_lr_1e-4": ("the scheduled preset with λ' stepped at 1e-4 (Table IV's critic "
                                 "rate), Q heads at 1e-3", ["--lambda-lr", "0.0001"]),
    "scheduled+lambda_lr_1e-5": ("the scheduled preset with λ' stepped at 1e-5, 30× slower than the "
                                 "policy", ["--lambda-lr", "0.00001"]),
    # The collapse after learning (hypothesis 0): in both lambda_lr runs the M-step's mean KL
    # rose as σ fell (0.006 at σ 0.45 to 0.065 at σ 0.1) and α_μ climbed from its floor 0.01 to
    # 10⁵ just where the reward fell (80k, 90k): the mean moves by Adam's step, not by ε_μ.
    "scheduled+policy_lr_3e-5_at_50k": ("the scheduled preset with the policy's learning rate "
                                        "3e-4 → 3e-5 at env step 50k",
                                        ["--policy-lr-final", "0.00003", "--policy-lr-after",
                                         "50000"]),
    "scheduled+policy_lr_1e-4_at_40k": ("the scheduled preset with the policy's learning rate "
                                        "3e-4 → 1e-4 at env step 40k",
                                        ["--policy-lr-final", "0.0001", "--policy-lr-after",
                                         "40000"]),
    # The swing-up costs most of the full-episode penalty (≈ 2.4 N in the first half) and there
    # λ' sits at λ'_max, where the cost's weight is (exp(λ'_max) + 1)⁻¹ = ε = 1e-3, i.e. ignored.
    # A larger ε keeps a share of the cost in the states that cannot meet the bound. (Run with the
    # policy's rate at 3e-4 throughout: the pinning below was meant for older rows only.)
    "scheduled+lambda_eps_1e-2": ("the scheduled preset, policy lr 3e-4 throughout, with the λ' "
                                  "clamp's ε at 1e-2: the cost weighs ≥ 1 % where the bound is "
                                  "not met", ["--lambda-epsilon", "0.01"]),
    "scheduled+lambda_eps_5e-2": ("the scheduled preset, policy lr 3e-4 throughout, with the λ' "
                                  "clamp's ε at 5e-2: the cost weighs ≥ 5 % where the bound is "
                                  "not met", ["--lambda-epsilon", "0.05"]),
    # On the preset (policy lr 3e-4 → 3e-5 at 50k): ε_μ at Table IV's 1e-2 kept the mean KL in
    # its bound and gave seed 0 its best run (0.865 / 0.999) but let seed 1 fall late; with the
    # policy's rate falling at 50k, α_μ no longer freezes the policy once σ is small.
    "plr+eps_mean_1e-2": ("the preset with ε_μ at Table IV's 1e-2", ["--epsilon-mean", "0.01"]),
    # The policy's rate tied to σ (policy_lr_std_ref) instead of the step at 50k: the mean's KL
    # per period ∝ (Δμ / σ)², so a rate ∝ σ keeps it bounded wherever σ falls, and an agent
    # whose σ stays large (unconstrained) keeps its rate.
    "scheduled+policy_lr_std_ref_0.5": ("the scheduled preset with the policy's rate "
                                        "3e-4 × min(1, σ̄ / 0.5) instead of the step at 50k",
                                        ["--policy-lr-final", "0.0003", "--policy-lr-std-ref",
                                         "0.5"]),
    "scheduled+policy_lr_std_ref_0.25": ("the scheduled preset with the policy's rate "
                                         "3e-4 × min(1, σ̄ / 0.25) instead of the step at 50k",
                                         ["--policy-lr-final", "0.0003", "--policy-lr-std-ref",
                                          "0.25"]),
    # The σ-tied rate held the mean KL at 0.006 to 60k and then let it climb to 0.11 (α_μ 9e5)
    # at a steady rate: the KL is not Adam's step over σ̄ alone. The rate adapted to the
    # period's mean KL instead (PPO's adaptive-KL rule on the step size), and no step at 50k.
    "scheduled+policy_lr_kl_adapt": ("the scheduled preset with the policy's rate ÷1.5 after "
                                     "a period whose mean KL broke ε_μ, ×1.5 (to 3e-4) after one "
                                     "under ε_μ/2, instead of the step at 50k",
                                     ["--policy-lr-final", "0.0003", "--policy-lr-kl-adapt"]),
    # The unconstrained agent (Table I's other column) with the KL-adapted rate: the step at 50k
    # came before its balance was learned (Table I's seed 1 learned it only at 90k). Options
    # after the script's own take precedence, so --method here replaces its constrained.
    "unconstrained+policy_lr_kl_adapt": ("the unconstrained method on the scheduled preset with "
                                         "the KL-adapted policy rate instead of the step at 50k",
                                         ["--method", "unconstrained", "--policy-lr-final",
                                          "0.0003", "--policy-lr-kl-adapt"]),
    # On the KL-adapted preset (Table I at 100k: results/table1_cartpole_100k_kl_adapt.md), the two
    # screens of hypotheses 3 and 4 that ran on the old, collapsing learner, again: constrained
    # seed 0 ended with λ''s raw output at 773 (λ'_max is 6.9) and a policy mean that spends
    # 0.8 N over the last half while it balances (a cost signal too weak near a = 0?).
    "kl+antiwindup": ("the KL-adapted preset with λ''s raw output pulled back into its clamp",
                      ["--policy-lr-kl-adapt", "--lambda-antiwindup"]),
    "kl+exact_cost": ("the KL-adapted preset with the known immediate cost |10u| added exactly "
                      "to the cost heads (they learn Q_c − c(a))",
                      ["--policy-lr-kl-adapt", "--exact-immediate-cost"]),
    # Neither did better (both below the preset's seed 0). What every constrained run shows
    # instead: λ' off its upper clamp in balance states (0–2 % there), σ upright 0.03–0.04, and
    # still a policy mean that spends 0.76–0.93 N over the last half at reward 0.92–0.97. Where the
    # bound holds λ' falls to λ'_min = −5, so Q_λ' weighs the reward by σ(−5)·… = 0.007: the
    # policy then minimises a learned Q_c alone until the bound breaks and λ' swings back. A
    # higher floor keeps the reward's weight at σ(λ'_min): 0.12 at −2, 0.5 at 0.
    "kl+lambda_min_-2": ("the KL-adapted preset with λ'_min = −2 (the reward's weight never "
                         "below σ(−2) = 0.12 in Q_λ')",
                         ["--policy-lr-kl-adapt", "--lambda-min", "-2"]),
    "kl+lambda_min_0": ("the KL-adapted preset with λ'_min = 0 (λ ≥ 1: the reward weighs at "
                        "least as much as the cost)",
                        ["--policy-lr-kl-adapt", "--lambda-min", "0"]),
    # −2 balanced cheaply but below the bound, 0 was no better: the floors between, −3 and −4.
    "kl+lambda_min_-3": ("the KL-adapted preset with λ'_min = −3 (reward weight ≥ σ(−3) = 0.047)",
                         ["--policy-lr-kl-adapt", "--lambda-min", "-3"]),
    "kl+lambda_min_-4": ("the KL-adapted preset with λ'_min = −4 (reward weight ≥ σ(−4) = 0.018)",
                         ["--policy-lr-kl-adapt", "--lambda-min", "-4"]),
    # The floors trade reward for force as a constraint should, but every constrained run still
    # spends most of its force in the swing-up, where no action reaches V̄_r = 90: λ' sits at
    # λ'_max there and the cost is ignored (the full-episode penalty is 3.4× the last half's).
    # Sec. III-B allows a state-dependent bound; V̄(s) = min(V̄_r, max_a Q_r(s, a) − δ) asks
    # there for a policy within δ of its best sampled action and leaves V̄_r where one clears it.
    # Screened from the start (δ = 1 and 4, stopped at 10k): before the swing-up is learned Q_r
    # is flat in the action (max − mean over the 20 samples ≈ 0.1 at 10k), every state met its
    # V̄(s), λ' sat at λ'_min in 100 % of the batch and the policy minimised the cost alone. So
    # the state bound starts at 50k, where the preset swings up; δ per state adds up along the
    # swing-up's ~100 steps, so small slacks.
    "kl+bound_slack_0.2_at_50k": ("the KL-adapted preset with the state-dependent bound "
                                  "V̄(s) = min(V̄_r, max_a Q_r − 0.2) from env step 50k",
                                  ["--policy-lr-kl-adapt", "--bound-slack", "0.2",
                                   "--bound-slack-after", "50000"]),
    "kl+bound_slack_1_at_50k": ("the KL-adapted preset with the state-dependent bound "
                                "V̄(s) = min(V̄_r, max_a Q_r − 1) from env step 50k",
                                ["--policy-lr-kl-adapt", "--bound-slack", "1",
                                 "--bound-slack-after", "50000"]),
}  # fmt: skip
"""name → (what it tests, trainer options on top of the preset)"""
# Each row keeps the policy rate it was measured with, whatever the preset says now: the rows
# before the policy_lr screen ran at 3e-4 throughout, the plr+… rows with the fall to 3e-5 at
# 50k (the preset from then until the KL-adapted rate, policy_lr_kl_adapt, replaced it).
PLR_STEP = ["--policy-lr-final", "0.00003", "--policy-lr-after", "50000"]
VARIANTS = {
    name: (what, options if "--policy-lr-kl-adapt" in options else [
        "--no-policy-lr-kl-adapt",
        *(PLR_STEP if name.startswith("plr+") else
          [] if "--policy-lr-final" in options else ["--policy-lr-final", "0.0003"]),
        *options,
    ])
    for name, (what, options) in VARIANTS.items()
}  # fmt: skip

READINGS: list[str] = [
    "Screening at 70k env steps, seed 0: no candidate measured better than the preset. Policy-mean "
    "full-episode reward at 70k: baseline 0.755, antiwindup 0.694, retrace_seq8_replay100k 0.616, "
    "eps_mean_1e-2 0.610, cost_scale_10 0.428, eps_cov_1e-4 0.298. The preset stays as it was; "
    "each option stays a config field, off by default.",
    "antiwindup ran identically to baseline to 40k (the raw λ' had not left its box), was ahead at "
    "50k and 60k (0.82 and 0.81 against 0.76 and 0.78) and behind at 70k (0.69 against 0.76, "
    "sampled penalty 3.0 against 2.0): within the swing of one run, not a win.",
    "Biased margin (hypothesis 1): at 70k the baseline's Q_r bias in upright states is +1.4 and "
    "λ' sits at its upper clamp in 2 % of the states whose own return meets V̄_r; at 40k it was "
    "−6.0 and 100 %. The low bias is there while the swing-up is being learned and gone by 70k "
    "for this seed. Retrace with sequences of 8 and a 100k replay did not remove it earlier (Q_r "
    "bias +4.7 upright at 70k, 0.42 at 50k where the baseline was at 0.76).",
    "σ (hypothesis 2): ε_Σ = 1e-4 let σ grow rather than shrink (0.385 upright against 0.141) and "
    "the swing-up was not learned by 70k (0.298). The E-step does not ask for a smaller σ in "
    "upright states on this budget, so a looser covariance bound alone cannot give the sampled "
    "penalty the paper's last half implies (8σ N ≤ 0.013 needs σ ≤ 1.6e-3).",
    "Cost signal (hypothesis 3): costs learned at Q_r's size (cost_scale_10) learned the swing-up "
    "more slowly (0.43 at 70k) with a larger σ upright (0.239). ε_μ = 1e-2 kept the M-step's mean "
    "KL inside its bound (max 0.009) but learned more slowly (0.61) with a Q_r bias of +17.9 "
    "upright.",
    "Exact immediate cost (hypothesis 3's strongest form), stopped at 50k of 70k for want of "
    "session time (its 31 min of wall time include sharing the machine with a test run): 0.369 "
    "at 50k against the baseline's 0.76, sampled penalty 5.7 against 2.3, σ upright 0.235, λ' at "
    "its upper clamp in 94 % of the batch, Q_r bias +20.5 upright. A sharper cost in a did not "
    "make σ shrink by 50k; the bound was not yet met, so λ' weighed the cost at ≈ 1e-3.",
    "The covariance bound on the faster critic (critic_lr 1e-3), 50k env steps. Seed 0: with ε_Σ "
    "1e-3 the run ended at a policy-mean reward of 0.841 / 0.962 (full / last half), σ 0.080 in "
    "upright states and a sampled last-half penalty of 0.49 N (0.018 N with the policy mean: the "
    "rest is σ); with ε_Σ 1e-4 at 0.810 / 0.956, σ 0.114 and 1.18 N. The looser bound moves σ "
    "fast both ways: with 1e-3, σ upright was 0.39, 0.33, 0.65 and 0.53 at 10k–40k, then 0.080.",
    "Seed 1 does not hold 1e-3 up: a Table I run with ε_Σ 1e-3 in the preset (stopped after its "
    "constrained column; ~/.cache/anycost/table1_cov1e-3) had seed 1 at a sampled reward of 0.540 "
    "and 4.93 N over the full episode, 97 % of its batch with λ' at the upper clamp; with σ "
    "capped at 0.6 (critic_1e-3+eps_cov_1e-3+max_std_0.6) σ upright fell to 0.029 by 10k and the "
    "swing-up was not learned (0.219 at 50k). ε_Σ 1e-4 held on seed 1: 0.762 / 0.840, σ 0.081, "
    "sampled 1.87 / 1.29 N.",
    "Against Table I's constrained runs at 50k with ε_Σ 1e-5 (results/table1_cartpole_50k.md, "
    "seeds 0 and 1: policy-mean reward 0.763 full, sampled penalty 2.23 N full and 1.64 N last "
    "half), ε_Σ 1e-4's two seeds average 0.786 and 1.99 N / 1.24 N: a modest gain, mostly in the "
    "last half (seed 0's full-episode penalty is the same, 2.10 against 2.09 N). Table I at 50k "
    "with ε_Σ 1e-4 in the preset, all three columns (results/table1_cartpole_50k_all.md), then "
    "had the unconstrained agent's reward fall too (sampled 0.701 / 0.752 against 0.758 / 0.869 "
    "at 1e-5) and the penalty contrast shrink (1.4× full, 1.8× last half, against 1.8× and "
    "2.2×), so the preset keeps Table IV's 1e-5. Either way σ upright stays near 0.08–0.11, far "
    "from the ~2e-3 the paper's last-half penalty implies.",
    "The collapse after learning (hypothesis 0) on the scheduled preset, 100k env steps, seed 0 "
    "(the seed that lost its balance in results/table1_cartpole_100k_scheduled_cov.md: last half "
    "0.997 at 60k, 0.88 at 100k, mean KL 0.074 above ε_μ = 5e-2). With ε_μ back at Table IV's "
    "1e-2 the run learned on to the end: policy-mean reward 0.865 / 0.999 (full / last half) "
    "at 100k, its best evaluation the last, sampled penalty 1.26 / 0.25 N, σ upright 0.033, the "
    "M-step's mean KL at most 0.018 (the table's max KL_μ column; 0.074 in the 5e-2 run). A replay of 50k transitions "
    "(scheduled+replay50k, ε_μ 5e-2) did not stop the swings (0.63 at 60k, 0.57 at 80k, 0.79 at "
    "100k; max KL 0.072): the stale swing-up data is not what shakes the learned balance.",
    "Confirmed with 2 seeds it is not a win: Table I at 100k with ε_μ 1e-2 in the preset "
    "(results/table1_cartpole_100k_eps_mean_1e-2.md) reproduced seed 0 to the digit and had seed "
    "1 peak at 50k (policy mean 0.832 full, 0.949 last half) and fall to 0.749 / 0.855 at 100k "
    "with the mean KL inside its bound (≤ 0.017 over the last 10k updates). Constrained, mean of "
    "the seeds, sampled: 0.806 / 1.537 N full, 0.924 / 0.609 N last half, against 0.814 / 1.537 "
    "and 0.939 / 0.562 with 5e-2 (results/table1_cartpole_100k_scheduled_cov.md). So the "
    "collapse is not the mean's trust region. What both collapses share is the critic reading "
    "high in upright states as the reward falls: seed 1's Q_r bias there went from −1.4 at 50k "
    "to +3.0 … +4.2 at 70k–100k (diag/q_r_bias_balance), i.e. λ' sees the bound V̄_r = 90 met "
    "(λ' at its upper clamp in 0 % of the meeting states) while the rollouts earn ≈ 86. The "
    "preset keeps 5e-2; the next candidate is an unbiased margin (e.g. the smaller of two "
    "critics' Q_r in the λ' loss).",
    "λ' on its own timescale (lambda_lr; at the preset's critic_lr 1e-3 λ'(s) crosses its box in "
    "a few hundred updates), seed 0, 100k env steps: 1e-5 ended at a policy-mean reward of "
    "0.810 / 0.954 with a sampled penalty of 1.67 / 0.27 N, 1e-4 at 0.752 / 0.932 and 1.96 / "
    "0.73 N, against the preset's seed 0 at 100k (results/table1_cartpole_100k_scheduled_cov.md: "
    "0.782 policy mean, 1.76 N sampled, full episode). Within one run's swing: not adopted, the "
    "option stays (default: critic_lr). With 1e-5, λ' left its upper clamp later (at its lower "
    "clamp in 0.2 % of the batch at 50k against 21 % with 1e-4).",
    "Both lambda_lr runs lost reward for a while (1e-4: 0.48 at 80k; 1e-5: 0.71 at 90k), and in "
    "both the M-step's mean-KL dual α_μ, at its floor 0.01 until 65k, climbed to 4.7e5 / 3.7e5 "
    "right there, while the mean KL per target period had grown from 0.006 (σ 0.45, 10k) to "
    "0.065 / 0.075 (σ 0.10) above ε_μ = 0.05 (learner metrics mpo/kl_mean, mpo/alpha_mean, "
    "mpo/std_mean averaged over 5k steps). Adam moves each weight by about its learning rate per "
    "update whatever the gradient, so the mean moves a roughly fixed distance per period, a KL "
    "that grows as 1/σ²: the bound ε_μ cannot hold once σ is small, and α_μ's climb then freezes "
    "the policy. The policy_lr_… variants test that.",
    "The policy's learning rate falling once the swing-up is learned (policy_lr_final), seed 0, "
    "100k env steps. 3e-4 → 3e-5 at 50k: policy-mean reward 0.840 / 0.970, sampled penalty "
    "1.27 / 0.33 N, no fall after the switch (0.833, 0.822, 0.826, 0.848, 0.840 at 60k–100k), "
    "the mean KL per period ≤ 0.0042 after it (0.0172 in the 10k before) and α_μ at its floor "
    "throughout. 3e-4 → 1e-4 at 40k: 0.828 / 0.941, 1.23 / 0.17 N, with the mean KL creeping "
    "back up (0.024 at 100k). Against the preset without a schedule (seed 0 at 100k: 0.782, "
    "1.76 N) and the two lambda_lr runs' falls (0.48, 0.71). The preset takes 3e-5 at 50k; "
    "Table I at 100k with 2 seeds (results/table1_cartpole_100k_policy_lr.md) is the "
    "confirmation.",
    "The λ' clamp's ε (the cost's weight where λ' sits at λ'_max, 1e-3 in the preset), seed 0, "
    "100k env steps, the policy's rate at 3e-4 throughout (so against the preset without the "
    "schedule: 0.782 policy mean, 1.76 N sampled, full episode). ε 1e-2: 0.799 / 0.948, sampled "
    "penalty 2.35 / 1.71 N, σ upright 0.132 and a sampled-minus-mean gap of 1.07 N; ε 5e-2: "
    "0.655 / 0.960, 1.63 / 0.65 N, the swing-up learned late (0.45–0.63 from 50k to 100k). A "
    "cost that counts in the swing-up states did not make the swing-up cheaper on this budget: "
    "1e-2 spent more force, 5e-2 swung up later. Not adopted; lambda_epsilon stays 1e-3.",
    "ε_μ at Table IV's 1e-2 on the preset (policy lr 3e-4 → 3e-5 at 50k), 2 seeds, 100k env "
    "steps: policy-mean reward 0.782 / 0.865 and 0.822 / 0.950 (full / last half), sampled "
    "penalty 1.52 / 0.25 and 1.63 / 0.60 N, against the preset's Table I seeds (results/"
    "table1_cartpole_100k_policy_lr.md: 0.840 and 0.848 policy mean, 1.27 and 1.37 N sampled, "
    "full episode). The mean KL stayed in its bound (max 0.015–0.016) and neither seed fell "
    "far, but neither held the balance the preset's seeds reach after the switch: seed 0 led "
    "early (0.76 at 30k against the preset seed 0's 0.55) and stayed at 0.73–0.83 to end at "
    "0.78 (the preset's: 0.84), its Q_r reading 2.8 high upright; seed 1 ended at 0.82. Not "
    "adopted, ε_μ stays 5e-2.",
    "The policy's rate tied to σ (policy_lr_std_ref: 3e-4 × min(1, σ̄ / ref), σ̄ the batch's mean "
    "std, no step at 50k), seed 0, 100k env steps. ref 0.5: the mean KL per period stayed at "
    "0.004–0.009 up to 60k while the rate fell with σ̄ (2.8e-4 at σ̄ 0.47, 6.6e-5 at 0.11), then "
    "rose to 0.029, 0.071 and 0.112 at 70k–90k at a steady rate (6–8e-5) and σ̄ (0.10–0.13), α_μ "
    "climbed to 9e5 and the run fell from 0.846 (70k) to 0.522 / 0.395 (policy mean, full / last "
    "half) at 100k; ref 0.25: 0.776 / 0.914, sampled 2.23 / 0.75 N, max KL 0.092. Against the "
    "preset's 0.840 / 0.970 and 1.27 / 0.33 N: not adopted. The KL that breaks the bound grows "
    "at a fixed rate and σ̄, so Adam's step over σ̄ is not the whole mechanism (the smallest σ, "
    "upright, weighs most in a KL ∝ 1/σ²); the KL-adapted rate (policy_lr_kl_adapt) acts on the "
    "measured KL instead.",
    "The KL-adapted policy rate (policy_lr_kl_adapt, no step at 50k), constrained, 2 seeds, 100k "
    "env steps: the mean KL per period held at 0.038–0.044 from 40k on (ε_μ 0.05) with α_μ at "
    "its floor (≤ 0.023) — the rate settled at 1.1–1.7e-4 instead of falling to 3e-5 — and "
    "neither seed fell (best 0.853 at 90k, 0.851 at 50k). Policy-mean reward 0.832 / 0.965 and "
    "0.829 / 0.945, sampled penalty 1.55 / 0.81 and 1.30 / 0.13 N, against the preset's seeds "
    "0.840 / 0.970 and 0.848 / 0.985, 1.27 and 1.37 N (results/table1_cartpole_100k_policy_lr."
    "md): it removes the hand-placed step without measuring better on the constrained agent.",
    "The unconstrained agent with the KL-adapted rate (unconstrained+policy_lr_kl_adapt), 2 "
    "seeds, 100k env steps: sampled reward 0.856 / 0.997 and 0.850 / 0.989 (full / last half), "
    "penalty 3.53 / 3.32 and 3.21 / 2.25 N, σ upright 0.34 / 0.31, against Table I's "
    "unconstrained seeds with the fall to 3e-5 at 50k (results/table1_cartpole_100k_policy_lr.md: "
    "0.780 and 0.844 full, 0.920 last half on average): the fixed fall came before the "
    "unconstrained agent had learned its balance, the adapted rate keeps 3e-4 while its KL stays "
    "inside ε_μ. This meets issue 14's unconstrained target (last half ≥ 0.98) and makes Table "
    "I's baseline what the paper's is (1.000 last half), so the preset takes policy_lr_kl_adapt "
    "for both columns; the constrained column is within a seed's swing of the fixed fall "
    "(reading above). Table I at 100k with it: results/table1_cartpole_100k_kl_adapt.md.",
    "Anti-windup and the exact immediate cost again, on the KL-adapted preset (seed 0, 100k env "
    "steps, 26 min each side by side). kl+antiwindup held λ''s raw output at 7.2 (the preset's "
    "seed 0 ended at 773, λ'_max 6.9) but ended at 0.803 / 0.938 (policy mean, full / last half), "
    "sampled 2.41 / 1.13 N, with λ' at its upper clamp in 19 % of the balance states (0 % in the "
    "preset's); kl+exact_cost was ahead at 50k (0.854, sampled 1.29 N) and ended at 0.815 / 0.920, "
    "1.69 / 1.01 N. Against the preset's seed 0 (0.832 / 0.965, 1.55 / 0.81 N): neither adopted. "
    "In all three the policy mean spends 0.76–0.93 N over the last half while σ upright is "
    "0.03–0.04: the last half's penalty is the mean's, not the noise's.",
    "A higher floor for λ' (seed 0, 100k env steps, 18 min each side by side). kl+lambda_min_-2 "
    "made the balance cheap from 50k on (sampled last half 0.16–0.39 N, policy mean 0.003–0.13 "
    "N) but not precise: last-half reward 0.81–0.95 and 0.806 at 100k (policy mean), under the "
    "bound r̄ = 0.9, full episode 0.746 / 1.52 N; λ' sat at its upper clamp in 31 % of the "
    "balance states. kl+lambda_min_0 ended at 0.814 / 0.968, sampled 1.74 / 0.60 N (best 0.849 "
    "at 60k). Against the preset's seed 0 (0.832 / 0.965, 1.55 / 0.81 N): neither adopted; "
    "λ'_min stays −5. The cheap balance at −2 is the trade the constraint should make, bought "
    "here with a reward below the bound.",
    "A third seed of Table I's two columns on the preset (scheduled+policy_lr_kl_adapt and "
    "unconstrained+policy_lr_kl_adapt, --first-seed 2, 100k env steps; seeds 0 and 1 are Table "
    "I's runs to the digit). Seed 2: constrained 0.841 / 1.078 N sampled (full), 0.222 N over "
    "the last half with its policy mean at 0.003 N; unconstrained 0.850 / 4.217, 3.774 N. Over "
    "the three seeds: constrained 0.832 / 1.307 full, last half 0.961 (policy mean) / 0.386 N; "
    "unconstrained 0.852 / 3.653, 0.993 / 3.115 N: penalties 0.36× (full) and 0.12× (last half) "
    "of the unconstrained ones; over the last half 0.06× for seeds 1 and 2 against their own "
    "unconstrained twins, 0.24× for seed 0, whose policy mean keeps its 0.8 N.",
    "The floors between (seed 0, 100k env steps, 17 min each side by side): kl+lambda_min_-4 "
    "0.821 / 0.944 (policy mean, full / last half), sampled 1.19 / 0.55 N; kl+lambda_min_-3 "
    "0.812 / 0.923, 1.35 / 0.22 N; against the preset's seed 0 (λ'_min −5: 0.832 / 0.965, "
    "1.55 / 0.81 N) and −2 (0.746 / 0.806, 1.52 / 0.22 N). Raising the floor trades reward for "
    "force along the way the constraint should (the reward still above r̄ = 0.9 at −3 and −4, "
    "under it at −2), on one seed whose last-half figures swing by 2–10× between evaluations "
    "(−4: 2.79, 0.28, 0.29, 0.55 N at 70k–100k); not adopted without a second seed.",
    "Their second seed (--first-seed 1, 21 min each side by side): −4 0.796 / 0.881 (last half "
    "under the bound), 1.24 / 0.32 N; −3 0.810 / 0.954, 1.44 / 0.33 N, against the preset's seed "
    "1 (0.829 / 0.945, 1.30 / 0.13 N). Over seeds 0 and 1: −4 0.809 reward, 1.22 / 0.44 N; −3 "
    "0.811, 1.40 / 0.27 N; the preset (−5) 0.831, 1.42 / 0.47 N. The floor buys at most 15 % "
    "less force over the episode for 0.02 less reward (the full-episode target, ≥ 0.85, moves "
    "further off) and −4 broke the bound on seed 1: not adopted, λ'_min stays −5.",
    "A state-dependent bound V̄(s) = min(V̄_r, max_a Q_r(s, a) − δ) on λ' (bound_slack; Sec. "
    "III-B allows a bound per state), meant for the swing-up states where no action can meet "
    "V̄_r = 90 and λ' sat at λ'_max with the cost ignored. From the start (δ = 1 and 4, stopped at "
    "10k, not tabulated) Q_r was still flat in the action (max − mean over the sampled actions "
    "≈ 0.1), every state met its bound, λ' sat at λ'_min in the whole batch and the policy "
    "minimised the cost alone. From env step 50k (kl+bound_slack_1_at_50k, "
    "kl+bound_slack_0.2_at_50k; seed 0, 100k, 15 min each side by side; the preset's seed 0 to "
    "the digit up to 50k) both lost the balance within 10k steps (policy mean 0.40 and 0.14 at "
    "60k, 0.00 at 100k) while the bound's batch mean (lagrange/bound_mean) fell with the critic, "
    "90 → 60 at 60k → 48–51 at 70k: a bound read off the current Q_r follows the policy down and "
    "never asks for the reward back. Not adopted; the option stays, off by default.",
]
"""What the measurements say, written after reading the tables (each figure from them)."""


def specs(
    variants: list[str], steps: int, seeds: int, eval_every: int, first_seed: int = 0
) -> list[RunSpec]:
    out = []
    for seed in range(first_seed, first_seed + seeds):
        for name in variants:
            args = [
                "--task", "cartpole-swingup", "--method", "constrained", "--bound", "0.9",
                "--steps", str(steps), "--seed", str(seed), "--eval-every", str(eval_every),
                "--eval-episodes", "5", "--checkpoint-every", "10000",
                "--experiment", EXPERIMENT, *VARIANTS[name][1],
            ]  # fmt: skip
            out.append(RunSpec(f"{name}/seed{seed}", args, steps, {"variant": name, "seed": seed}))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--first-seed", type=int, default=0, help="seeds first … first+seeds−1")
    ap.add_argument("--parallel", type=int, default=2)
    ap.add_argument("--eval-every", type=int, default=10_000)
    ap.add_argument(
        "--data-dir",
        type=Path,
        default=Path("~/.cache/anycost/ablations"),
        help="data dir of the server the script starts (its dashboard shows the runs)",
    )
    ap.add_argument("--server", help="submit to this running anycost server instead")
    ap.add_argument("--report", action="store_true", help="only write the table from stored runs")
    a = ap.parse_args()
    if a.steps <= 0 or a.seeds <= 0 or a.parallel <= 0 or a.eval_every <= 0:
        print("error: --steps, --seeds, --parallel and --eval-every must be > 0", file=sys.stderr)
        sys.exit(2)
    if a.first_seed < 0:
        print("error: --first-seed must be >= 0", file=sys.stderr)
        sys.exit(2)
    book = RunBook(a.data_dir, EXPERIMENT, a.server, a.parallel)
    todo = specs(a.variants, a.steps, a.seeds, a.eval_every, a.first_seed)
    command = "uv run python results/ablations_cartpole.py " + shlex.join(sys.argv[1:])
    start = time.time()
    from ablation_report import write_report  # the tabulation, in its own file

    with book.trained(todo, report_only=a.report):
        write_report(book, HERE, command, time.time() - start, VARIANTS, READINGS)


if __name__ == "__main__":
    main()
