"""The words of every claim a report makes, one function per kind of claim, each worded from one
named result that the sentence quotes beside it.

- a lead ("lowest", "best", "significant"): from a ``_compare.ranking`` row (the ranked quantity,
  its interval and its verdict) and, where the pairs point the other way, the ``compare_pair`` row
  of the same two variants (Wilcoxon's pseudo-median, its interval and p);
- a rank correlation ("strongest", "no dependence"): from a ``rank_correlations`` row (Spearman's
  ρ, its p-value, exact or t, and the Holm-adjusted p over the inputs tested).

Absence of evidence is never worded as evidence of absence: no significant correlation reads "no
monotone dependence is shown at this sample size", never "it is not monotone".
"""

from __future__ import annotations

import math

from ._labels import fmt

SIGNIFICANCE = 0.01
"""The level at which a rank correlation is called significant (Holm-adjusted p below it)."""


def p_text(p: float) -> str:
    """'p = 0.0031', 'p < 1e-300' (0 in float64), '–' (none)."""
    if p is None or not math.isfinite(p):
        return "–"
    return "p < 1e-300" if p == 0 else f"p = {p:.2g}"


def verdict_word(verdict: str) -> str:
    """A ranking row's verdict in the table's column 'significant at 5 %'."""
    return {"significant": "yes", "not significant": "no", "tied": "no (tied)",
            "too few pairs": "no verdict (too few pairs)"}[verdict]


def _verdict_phrase(verdict: str) -> str:
    return {"significant": "significant at 5 %", "not significant": "not significant at 5 %", "tied": "tied",
            "too few pairs": "too few pairs for a verdict"}[verdict]


def success_lead(n_pairs: int, rates: str, best: str, second: str, r) -> str:
    """The success finding: the rates, and McNemar's test of the best against the 2nd on the rate
    difference (estimate, exact interval, p and verdict: one quantity)."""
    return (f"**Paired comparison** ({n_pairs} pairs of trajectories on the same draws): success {rates}; "
            f"{second} − {best} rate difference {fmt(r['diff'])} [{fmt(r['ci_lo'])}, {fmt(r['ci_hi'])}] "
            f"(McNemar exact, {p_text(r['p'])}): {_verdict_phrase(r['verdict'])}.")


def metric_lead(head: str, best: str, second: str, unit: str, rk, row=None, reversed_: bool = False) -> str:
    """'Lowest median X: **best** (best's median vs 2nd's; median(2nd) − median(best) d [lo, hi] u,
    paired bootstrap: verdict)', and, when the signed-rank test of the same pairs says the 2nd is
    lower, that sentence too (its pseudo-median, interval and p)."""
    u = f" {unit}" if unit else ""
    if rk["verdict"] == "tied":
        return f"{head}: tied between **{best}** and **{second}** (median {fmt(rk['value_best'])}{u} each)."
    text = (f"{head}: **{best}** (median {fmt(rk['value_best'])} vs {second} {fmt(rk['value_second'])}{u}; "
            f"median({second}) − median({best}) {fmt(rk['diff'])} [{fmt(rk['ci_lo'])}, {fmt(rk['ci_hi'])}]{u}, "
            f"paired bootstrap 95 %: {_verdict_phrase(rk['verdict'])})")
    if row is not None and bool(row["significant"]):
        # row's B − A; orient it as 2nd − best
        d, lo, hi = (row["diff"], row["ci_lo"], row["ci_hi"]) if not reversed_ else (
            -row["diff"], -row["ci_hi"], -row["ci_lo"])
        if hi < 0:  # within the pairs the 2nd is lower
            text += (f". Within the pairs, however, {second} is lower: pseudo-median of {second} − {best} "
                     f"{fmt(d)} [{fmt(lo)}, {fmt(hi)}]{u} (Wilcoxon signed-rank, {p_text(row['p'])}); the medians "
                     "and the paired differences answer different questions")
    return text + "."


def _rho(r) -> str:
    exact = " exact" if r.get("method") == "exact" else ""
    holm = f", Holm-adjusted over {int(r['family'])} inputs {p_text(r['p_holm'])}" if r.get("family", 1) > 1 else ""
    return f"Spearman ρ = {r['rho']:.3f},{exact} {p_text(r['p'])}{holm}, n = {int(r['n'])}"


def correlation(word: str, who: str, input_label: str, r) -> str:
    """The strongest significant rank correlation of a metric (``who``: 'for **label**' or '')."""
    return f"Strongest rank correlation with {word}{who}: **{input_label}** ({_rho(r)})."


def no_correlation(words: list[str], who: str, n: int, family: int) -> str:
    """No input significantly rank-correlated with these metrics: absence of evidence only."""
    adj = f"Holm-adjusted over {family} inputs, " if family > 1 else ""
    return (f"No swept input is rank-correlated with {', '.join(words)}{who} at p < {SIGNIFICANCE:g} "
            f"({adj}n = {n}): no monotone dependence is shown at this sample size (a non-monotone one is not "
            "tested by a rank correlation).")


def pooled_note(n_variants: int) -> str:
    """Why a per-variant statement is made: pooling variants mixes their distributions."""
    return (f"Computed within each of the {n_variants} variants: pooled over variants whose outcomes differ in "
            "level, a correlation that holds in one variant can vanish or reverse.")
