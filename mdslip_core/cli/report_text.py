"""The fixed prose of the reproduction report (``mdslip report``, docs/reproduction.md).

How the runs are set up (:data:`SETUP`), the deviations from the paper and why
(:func:`deviations`), and the quick-mode note: text that changes only when the method
does, kept out of :mod:`mdslip_core.cli.report`, which fills in the numbers.
"""
from __future__ import annotations

SETUP = [
    "", "Wall times are measured on the development machine (2 cores, shared with "
    "other jobs while it ran), including the fixed-point stage.", "",
    "## How the runs are set up", "",
    "* Models: SLIP with c = 0 (the paper needs energy conservation for its fixed "
    "points), TD-SLIP and MD-SLIP with k = 36, c = 0.96.",
    "* IC grid: z_a linearly spaced in [1.01, 2], ydot_a in [0.032, 3.2]. Each IC is "
    "made a flat-ground fixed point of each model: SLIP theta_td; TD-SLIP "
    "(theta_td, alpha); MD-SLIP the eq 43 gait, i.e. the member of the fixed-point "
    "family theta_td = theta_sym + delta, (C0, C1) solved, with the smallest max|lambda| "
    "(delta on a 24-point grid over [0, 0.35] rad, then a bounded scalar search to "
    "1e-7 rad; the symmetric gait itself where no member beats it). The gaits are "
    "the analysis layer's (`analysis.stability.stability_at`, "
    "`analysis.optimize.optimise_gait`), solved IC by IC. ICs for which no fixed "
    "point is found count as failures (code NO_FIXED_POINT) in Tables 4-6.",
    "* Schedule (Sect. 5.1): the strides on terrain n start at y = 0; survivors then "
    "hop on flat ground at height 0 (terrain 1); Table 6 accepts an IC when "
    "||w_f - w_i|| < 1e-4 with w = (z_a, ydot_a) at the end.",
    "* Table 7 (Sect. 5.2): every IC is both the start and the desired apex (w_d = "
    "w_0: the controller should hold the gait the IC defines against the terrain). "
    "Each run has its own `DeadbeatPlanner` (`mdslip_core.analysis.deadbeat`, the "
    "planner the ROS planner node runs), warm-started from its previous plan: a "
    "numeric inverse of the apex map (compiled damped Gauss-Newton, forward-"
    "difference Jacobian, step halving) on the relative errors of eqs 44-45. "
    "Unknowns: SLIP theta_td (least squares, 1 unknown for 2 targets), TD-SLIP "
    "(theta_td, alpha), MD-SLIP (C0, C1) with theta_td the symmetric-gait angle "
    "over the ground where the toe lands (eqs 34-36; the spare degree of freedom, "
    "rule 'symmetric'; all three unknowns where that rule has no exact plan). The "
    "blind planner predicts from (z_a, ydot_a) on flat ground at height 0 as the "
    "paper; the terrain-aware one predicts on the true terrain at the true "
    "position. P_z, P_ydot, P_a are eqs 44-46 over apexes 1..n of a run; mean ± std "
    "are over the runs that complete all n strides with every plan converged "
    "(|e| <= 1e-6); failed runs and runs with an unconverged plan are counted "
    "separately.", ""
]

QUICK_NOTE = [
    "* **Quick mode.** Fewer ICs and strides than the paper: percentages move by "
    "several points between grid sizes (the paper reports the same for 100 vs "
    "1000 strides).", ""]


def deviations(stride_note: str) -> list[str]:
    """The "Deviations from the paper and why" section; ``stride_note`` says how the
    run's stride count compares with the paper's."""
    return [line.replace("{stride_note}", stride_note) for line in _DEVIATIONS]


_DEVIATIONS = [
    "## Deviations from the paper and why", "",
    "* **What does not explain the Tables 4-5 offset** (start position, toe vs body "
    "ground, apex convention, inexact fixed points, TD-SLIP with theta_td held), what "
    "narrows it (an unstated IC-box rule, never our default), Table 7 on zero-mean "
    "terrains and SLIP's rounding drift: REDUCED ablations in docs/ablations.md.",
    "* **Terrain shapes.** Table 3 fixes only the mean, variance and average power of "
    "terrains 2-7; the profiles are ours (see docs/terrains.md). Failure rates depend "
    "on slopes and step heights that Table 3 does not fix, so the numbers per terrain "
    "can differ a lot while the ordering of the models is the robust result.",
    "* **Which fixed point.** SLIP and TD-SLIP can have several fixed points per apex; "
    "we take the one our solve reaches (SLIP: bracketed root from the symmetric "
    "MD-SLIP angle; TD-SLIP: Gauss-Newton from that angle, restarted from an angle "
    "scan where it misses; the paper does not say which it used). For MD-SLIP we "
    "minimise max|lambda| along the family (eq 43); the paper's optimiser, bounds "
    "and tolerances are not given.",
    "* **ICs without a fixed point** count as failures in every table; if the paper "
    "dropped them instead, its percentages have a different denominator.",
    "* **Apex height on terrain.** Apex heights are absolute (world frame); the "
    "phase-2 flat ground is at height 0. The paper does not state its convention for "
    "terrains with a non-zero mean (4-7).",
    "* **Table 7 target.** The paper does not state the desired apex of its 10,000 "
    "runs; we use each IC itself (see above). The stride count per run is ours too. "
    "Our IC box includes very slow targets (ydot_d down to 0.032), where eq 45 divides "
    "by a small speed. Runs in which a plan did not reach its own prediction's "
    "target (most are TD-SLIP runs toward slow targets, where a damped leg with a "
    "hip torque ramp cannot return the energy a rough stride took) are flagged and "
    "counted apart, not averaged in. If the paper used one moderate target for all "
    "runs, its errors would be smaller and more uniform.",
    "* **Planner.** Our inverse solves its own prediction to |e| < 1e-12 where the "
    "target is reachable (TD-SLIP, MD-SLIP; SLIP's single unknown gives a least-squares "
    "plan), so the blind planner's error comes from the unseen terrain, and the "
    "terrain-aware MD-SLIP planner (closed-form stance) tracks to about 1e-11 % where "
    "its plans converge. The paper's solver and its tolerances are not given.",
    "* **Roundoff and stride count.** On terrain 1 each IC starts exactly on its "
    "fixed point, so only rounding perturbs it: an unstable gait with |lambda| = 1.05 "
    "needs about 700 strides to grow a 1e-16 error to 1e-4, and neutral SLIP gaits "
    "drift along their energy level. {stride_note} The exact "
    "numbers also depend on the integrator's rounding.",
    "* **TD-SLIP in Table 6.** The paper's TD-SLIP returns to its IC in 15-18 % of "
    "the ICs on every terrain, flat ground included, although on flat ground 64.7 % "
    "of its runs survive all 2000 strides (Table 4: 35.29 % fail). On flat ground "
    "an IC that is an exact fixed point either stays there or diverges, so "
    "survivors that do not return mean the paper's TD-SLIP ICs were not exact fixed "
    "points of the map it simulated. The paper's own SLIP (22.3 % survive, 22.08 % "
    "return) and MD-SLIP (97.3 %, 95.2 %) show no such gap. Measured here "
    "(`benchmarks/td_slip_gap.py perturb 20 2000`, 20 x 20 ICs, 2000 flat strides): "
    "our exact TD-SLIP gaits survive in 78.5 % and return in 60.2 %. With theta_td "
    "perturbed by a relative 1e-6, 1e-5 or 1e-4 they still survive in 80 %, but "
    "return in 53.8 %, 14.5 % and 1.0 % (alpha: 56.0 %, 45.5 %, 6.0 %). A TD-SLIP "
    "gait solved only to about 1e-5 in theta_td, as an approximate stance map or a "
    "loose solver tolerance would give, therefore reproduces the paper's uniform "
    "15-18 %. The same perturbation leaves MD-SLIP at 98.5 % (it drops only at "
    "1e-4: 17 %), and SLIP goes from 22.8 % to 11.5 %. The ramp end t_f does not "
    "explain the gap: the stable share of TD-SLIP gaits on an 8 x 8 grid is 35 of "
    "64 with the self-consistent t_f = T_lo, 37 with t_f the passive stance's "
    "liftoff time and 26 with t_f = pi/omega (`benchmarks/td_slip_gap.py variants "
    "8`). Nor does the choice of root (issue 8).",
    "",
]
