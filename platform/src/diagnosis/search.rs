//! The search: which missing effects explain the gap, in what order, and how far each closes it.
//!
//! Round by round (forward selection): every library effect the current model lacks is screened
//! with one damped Gauss–Newton step on the training recordings; the best `screen_top` are fitted
//! fully, jointly with the effects already accepted (so a pair withheld together is not fitted
//! into one effect's parameters), then scored on the held-out recordings. The best-scoring
//! candidate is accepted only if it
//! 1. lowers the held-out cost by at least `accept.min_holdout_improvement` (a threshold calibrated
//!    on null runs, where nothing is missing),
//! 2. lowers the cost of *every* held-out recording by at least `min_each_holdout_improvement`,
//! 3. is physically plausible: no parameter pinned at a bound of its plausible range (unless that
//!    bound is the effect's "absent" value, e.g. zero friction on one wheel).
//!
//! The search stops when no candidate passes, or after `accept.max_effects` effects.

use super::config::DiagnosisConfig;
use super::evaluate::{Dataset, Prepared, Stats};
use super::fit::{FitResult, Problem};
use super::library::{Effect, ModelSpec};
use anyhow::{Result, anyhow};
use serde::Serialize;
use std::collections::BTreeMap;

/// One effect accepted into the model.
#[derive(Debug, Clone, Serialize)]
pub struct AcceptedEffect {
    pub effect: String,
    pub description: String,
    pub parameters: BTreeMap<String, f64>,
    pub interval: BTreeMap<String, [f64; 2]>,
    /// Fraction of the reference model's held-out gap (normalised cost above the noise floor of 1)
    /// this effect closed.
    pub holdout_gap_closed: f64,
    /// Relative fall of the held-out cost when it was accepted.
    pub holdout_improvement: f64,
    pub training_improvement: f64,
    pub round: usize,
}

/// Every candidate tried, with its scores.
#[derive(Debug, Clone, Serialize)]
pub struct CandidateScore {
    pub round: usize,
    pub effect: String,
    /// Relative fall of the training cost after the screening step.
    pub screened_training_improvement: f64,
    /// Whether it was among the best and fitted fully.
    pub fitted: bool,
    pub training_improvement: Option<f64>,
    pub holdout_improvement: Option<f64>,
    /// Per held-out recording.
    pub holdout_each: Vec<f64>,
    pub parameters: BTreeMap<String, f64>,
    pub plausible: bool,
    pub accepted: bool,
    /// Why it was refused (empty if accepted or not fitted).
    pub verdict: String,
}

/// The search's outcome: the accepted effects with their fitted parameters, in order.
#[derive(Debug, Clone)]
pub struct SearchResult {
    pub accepted: Vec<(Effect, Vec<f64>)>,
    pub report: Vec<AcceptedEffect>,
    pub candidates: Vec<CandidateScore>,
    /// Held-out stats of the reference, then after each accepted effect.
    pub holdout_stats: Vec<Stats>,
    pub simulations: usize,
}

/// The best passing candidate of a round so far.
struct Best {
    total: f64,
    effects: Vec<(Effect, Vec<f64>)>,
    train_stats: Stats,
    hold: Vec<Stats>,
    fit: FitResult,
    index: usize,
}

/// `reference` with `effects` applied in order.
pub fn build_model(reference: &ModelSpec, effects: &[(Effect, Vec<f64>)]) -> ModelSpec {
    let mut m = reference.clone();
    for (e, p) in effects {
        e.apply(p, &mut m);
    }
    m
}

fn named(e: Effect, p: &[f64]) -> BTreeMap<String, f64> {
    e.param_names().into_iter().zip(p.iter().copied()).collect()
}

fn improvement(before: f64, after: f64) -> f64 {
    (before - after) / before.max(1e-300)
}

/// Is `p` pinned at a bound that is neither the effect's starting value nor zero?
fn pinned(e: Effect, p: &[f64], cfg: &DiagnosisConfig) -> Option<String> {
    for ((name, &v), (lo, hi, _, init)) in e.param_names().iter().zip(p).zip(e.specs(&cfg.library)) {
        let m = cfg.accept.bound_margin * (hi - lo);
        let at_lo = v <= lo + m && lo != init && lo != 0.0;
        let at_hi = v >= hi - m && hi != init;
        if at_lo || at_hi {
            return Some(format!("{name} = {v:.4e} is pinned at its plausible bound [{lo:.3e}, {hi:.3e}]"));
        }
    }
    None
}

/// Runs the search. `progress(message)` is called as it goes.
pub fn search(
    train: &Dataset,
    holdout: &Dataset,
    reference: &ModelSpec,
    cfg: &DiagnosisConfig,
    progress: &dyn Fn(&str),
) -> Result<SearchResult> {
    let prep = |m: &ModelSpec| Prepared::new(m).map_err(|e| anyhow!("model: {e}"));
    let mut accepted: Vec<(Effect, Vec<f64>)> = Vec::new();
    let mut report = Vec::new();
    let mut candidates = Vec::new();
    let mut sims = 0;
    let ref_prep = prep(reference)?;
    let mut train_now = train.stats(&ref_prep);
    let mut hold_now = holdout.stats_per_log(&ref_prep);
    let hold_total = |v: &[Stats]| v.iter().cloned().fold(Stats::default(), Stats::merge);
    let mut holdout_stats = vec![hold_total(&hold_now)];
    let gap0 = (holdout_stats[0].normalised() - 1.0).max(1e-12);
    sims += 2;
    for round in 1..=cfg.accept.max_effects {
        let pool: Vec<Effect> = Effect::ALL
            .into_iter()
            .filter(|e| e.is_missing(reference) && !accepted.iter().any(|(a, _)| a == e))
            .collect();
        if pool.is_empty() {
            break;
        }
        // Screening: one damped Gauss–Newton step for each candidate, the accepted ones held.
        let mut screened: Vec<(Effect, FitResult)> = Vec::new();
        for (i, &e) in pool.iter().enumerate() {
            progress(&format!("round {round}: screening {} ({}/{})", e.name(), i + 1, pool.len()));
            let specs = e.specs(&cfg.library);
            let acc = accepted.clone();
            let build = move |p: &[f64]| {
                let mut m = build_model(reference, &acc);
                e.apply(p, &mut m);
                m
            };
            let problem = Problem {
                data: train,
                build: &build,
                lower: specs.iter().map(|s| s.0).collect(),
                upper: specs.iter().map(|s| s.1).collect(),
                scale: specs.iter().map(|s| s.2).collect(),
            };
            let mut theta0: Vec<f64> = specs.iter().map(|s| s.3).collect();
            let grid = e.grid_starts(&cfg.library);
            if !grid.is_empty() {
                let mut best = f64::INFINITY;
                for g in grid {
                    let c = problem.stats(&g).map_err(|e| anyhow!("fit: {e}"))?.cost();
                    sims += 1;
                    if c < best {
                        best = c;
                        theta0 = g;
                    }
                }
            }
            let r = problem.fit(&theta0, &cfg.fit, 1).map_err(|e| anyhow!("fit: {e}"))?;
            sims += r.simulations;
            screened.push((e, r));
        }
        screened.sort_by(|a, b| a.1.stats.cost().total_cmp(&b.1.stats.cost()));
        let mut best: Option<Best> = None;
        let mut round_scores = Vec::new();
        for (rank, (e, sr)) in screened.iter().enumerate() {
            let screened_imp = improvement(train_now.cost(), sr.stats.cost());
            let mut score = CandidateScore {
                round,
                effect: e.name().to_string(),
                screened_training_improvement: screened_imp,
                fitted: false,
                training_improvement: None,
                holdout_improvement: None,
                holdout_each: Vec::new(),
                parameters: named(*e, &sr.params),
                plausible: true,
                accepted: false,
                verdict: String::new(),
            };
            if rank >= cfg.fit.screen_top {
                score.verdict = "not among the best after screening".into();
                round_scores.push(score);
                continue;
            }
            progress(&format!("round {round}: fitting {}", e.name()));
            // Joint fit: the accepted effects' parameters and this one's.
            let mut lower = Vec::new();
            let mut upper = Vec::new();
            let mut scale = Vec::new();
            let mut theta0 = Vec::new();
            let mut layout = Vec::new();
            for (a, p) in accepted.iter().chain(std::iter::once(&(*e, sr.params.clone()))) {
                for s in a.specs(&cfg.library) {
                    lower.push(s.0);
                    upper.push(s.1);
                    scale.push(s.2);
                }
                theta0.extend_from_slice(p);
                layout.push((*a, p.len()));
            }
            let lay = layout.clone();
            let split = move |theta: &[f64]| -> Vec<(Effect, Vec<f64>)> {
                let mut at = 0;
                lay.iter()
                    .map(|(a, n)| {
                        let v = theta[at..at + n].to_vec();
                        at += n;
                        (*a, v)
                    })
                    .collect()
            };
            let split2 = split.clone();
            let build = move |theta: &[f64]| build_model(reference, &split2(theta));
            let problem = Problem { data: train, build: &build, lower, upper, scale };
            let fr = problem.fit(&theta0, &cfg.fit, cfg.fit.max_iterations).map_err(|e| anyhow!("fit: {e}"))?;
            sims += fr.simulations;
            let effects = split(&fr.params);
            let model = prep(&build_model(reference, &effects))?;
            let hold = holdout.stats_per_log(&model);
            sims += 1;
            let each: Vec<f64> =
                hold.iter().zip(&hold_now).map(|(a, b)| improvement(b.normalised(), a.normalised())).collect();
            let total = improvement(hold_total(&hold_now).normalised(), hold_total(&hold).normalised());
            let own = &effects[effects.len() - 1].1;
            score.fitted = true;
            score.training_improvement = Some(improvement(train_now.cost(), fr.stats.cost()));
            score.holdout_improvement = Some(total);
            score.holdout_each = each.clone();
            score.parameters = named(*e, own);
            let mut why = Vec::new();
            if total < cfg.accept.min_holdout_improvement {
                why.push(format!(
                    "held-out improvement {total:.5} below the null-run threshold {}",
                    cfg.accept.min_holdout_improvement
                ));
            }
            // A recording the effect does not touch at all (no thruster firing for thrust_error)
            // neither counts for nor against it; every other one it must help.
            let inactive = |v: f64| v.abs() < 1e-12;
            if let Some((i, v)) =
                each.iter().enumerate().find(|(_, v)| !inactive(**v) && **v < cfg.accept.min_each_holdout_improvement)
            {
                why.push(format!("does not help held-out recording {} ({v:.5})", i + 1));
            }
            if each.iter().all(|v| inactive(*v)) {
                why.push("changes nothing on the held-out recordings".into());
            }
            for (a, p) in &effects {
                if let Some(p) = pinned(*a, p, cfg) {
                    score.plausible = false;
                    why.push(format!("implausible: {} {p}", a.name()));
                }
            }
            score.verdict = why.join("; ");
            if why.is_empty() && best.as_ref().is_none_or(|b| total > b.total) {
                best = Some(Best {
                    total,
                    effects,
                    train_stats: fr.stats.clone(),
                    hold,
                    fit: fr,
                    index: round_scores.len(),
                });
            }
            round_scores.push(score);
        }
        let Some(Best { total, effects, train_stats, hold, fit: fr, index: idx }) = best else {
            candidates.extend(round_scores);
            break;
        };
        round_scores[idx].accepted = true;
        round_scores[idx].verdict = "accepted".into();
        let (e, p) = effects[effects.len() - 1].clone();
        let hold_sum = hold_total(&hold);
        let closed = (holdout_stats.last().map(|s| s.normalised()).unwrap_or(0.0) - hold_sum.normalised()) / gap0;
        // Intervals of the accepted effect's own parameters (last in the joint vector).
        let off = fr.params.len() - p.len();
        report.push(AcceptedEffect {
            effect: e.name().to_string(),
            description: e.describe().to_string(),
            parameters: named(e, &p),
            interval: e.param_names().into_iter().zip(fr.interval[off..].iter().copied()).collect(),
            holdout_gap_closed: closed.clamp(0.0, 1.0),
            holdout_improvement: total,
            training_improvement: improvement(train_now.cost(), train_stats.cost()),
            round,
        });
        // Earlier effects were refitted jointly: update their reported parameters and intervals.
        let mut at = 0;
        for (r, (a, pa)) in report.iter_mut().zip(&effects) {
            r.parameters = named(*a, pa);
            r.interval = a.param_names().into_iter().zip(fr.interval[at..at + pa.len()].iter().copied()).collect();
            at += pa.len();
        }
        accepted = effects;
        train_now = train_stats;
        hold_now = hold;
        holdout_stats.push(hold_sum);
        candidates.extend(round_scores);
    }
    Ok(SearchResult { accepted, report, candidates, holdout_stats, simulations: sims })
}
