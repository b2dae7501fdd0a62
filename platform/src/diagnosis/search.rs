//! The search: which changes of the reference model explain the gap, in what order, and how far
//! each closes it.
//!
//! Round by round (forward selection over [`Change`]s: an effect added, a present one re-fitted,
//! or a present one removed): every change not yet made is screened with one damped Gauss–Newton
//! step on the training recordings; the best `screen_top` are fitted fully, jointly with the
//! changes already accepted (so a pair withheld together is not fitted into one effect's
//! parameters), then scored on the held-out recordings. The best-scoring candidate is accepted
//! only if it
//! 1. lowers the held-out cost by at least `accept.min_holdout_improvement` (a threshold calibrated
//!    on null runs, where nothing is missing),
//! 2. lowers the cost of *every* held-out recording by at least `min_each_holdout_improvement`,
//! 3. is physically plausible: no parameter pinned at a bound of its plausible range (unless that
//!    bound is the effect's "absent" value, e.g. zero friction on one wheel),
//! 4. is significant: a parameter whose 95 % interval holds its null value (zero for an added
//!    effect, the reference's value for a re-fitted one) is held there and the rest re-fitted; a
//!    change none of whose parameters is distinguishable from its null is refused.
//!
//! When another passing candidate explains nearly as much (`accept.near_tie_fraction` of the
//! winner's held-out improvement), it is reported beside the winner with its own evidence.
//! The search stops when no candidate passes, or after `accept.max_effects` changes.

use super::Progress;
use super::change::{Change, Kind, Spec};
use super::config::DiagnosisConfig;
use super::evaluate::{Dataset, Prepared, Stats};
use super::fit::{FitResult, Problem};
use super::library::ModelSpec;
use anyhow::{Result, anyhow};
use serde::Serialize;
use std::collections::BTreeMap;

/// A change with its parameters (full length) and which of them are held at their null value.
#[derive(Debug, Clone, PartialEq)]
pub struct Applied {
    pub change: Change,
    pub params: Vec<f64>,
    pub held: Vec<bool>,
}

/// A candidate that explained nearly as much as the accepted one.
#[derive(Debug, Clone, Serialize)]
pub struct Alternative {
    pub change: String,
    pub holdout_improvement: f64,
    pub parameters: BTreeMap<String, f64>,
}

/// One change accepted into the model.
#[derive(Debug, Clone, Serialize)]
pub struct AcceptedEffect {
    /// Library name of the effect.
    pub effect: String,
    /// `missing`, `mis_set` or `over_modelled`.
    pub change: Kind,
    /// `effect`, `effect:mis_set`, `effect:over_modelled`.
    pub label: String,
    pub description: String,
    /// What to change in the model, in words.
    pub advice: String,
    pub parameters: BTreeMap<String, f64>,
    /// The reference model's values of a re-fitted effect.
    pub reference_parameters: BTreeMap<String, f64>,
    pub interval: BTreeMap<String, [f64; 2]>,
    /// Parameters held at their null value: their interval held it.
    pub held: Vec<String>,
    /// Share of the reference's held-out gap above the achievable floor this change closed
    /// (`None` when the reference has no gap above that floor).
    pub holdout_gap_closed: Option<f64>,
    /// Relative fall of the held-out cost when it was accepted.
    pub holdout_improvement: f64,
    pub training_improvement: f64,
    pub round: usize,
    /// Candidates that explained nearly as much (held-out improvement within
    /// `accept.near_tie_fraction` of this one's).
    pub alternatives: Vec<Alternative>,
}

/// Every candidate tried, with its scores.
#[derive(Debug, Clone, Serialize)]
pub struct CandidateScore {
    pub round: usize,
    pub effect: String,
    pub change: Kind,
    pub label: String,
    /// Relative fall of the training cost after the screening step.
    pub screened_training_improvement: f64,
    /// Whether it was among the best and fitted fully.
    pub fitted: bool,
    pub training_improvement: Option<f64>,
    pub holdout_improvement: Option<f64>,
    /// Per held-out recording.
    pub holdout_each: Vec<f64>,
    pub parameters: BTreeMap<String, f64>,
    pub held: Vec<String>,
    pub plausible: bool,
    pub accepted: bool,
    /// Why it was refused (empty if accepted or not fitted).
    pub verdict: String,
}

/// The search's outcome: the accepted changes with their fitted parameters, in order.
#[derive(Debug, Clone)]
pub struct SearchResult {
    pub accepted: Vec<Applied>,
    pub report: Vec<AcceptedEffect>,
    pub candidates: Vec<CandidateScore>,
    /// Held-out stats of the reference, then after each accepted change.
    pub holdout_stats: Vec<Stats>,
    pub simulations: usize,
    /// Why the search stopped before a round it would otherwise have run, if it did.
    pub stopped: Option<String>,
}

/// `reference` with `changes` applied in order.
pub fn build_model(reference: &ModelSpec, changes: &[Applied]) -> ModelSpec {
    let mut m = reference.clone();
    for a in changes {
        a.change.apply(&a.params, &mut m);
    }
    m
}

fn named(c: Change, p: &[f64]) -> BTreeMap<String, f64> {
    c.param_names().into_iter().zip(p.iter().copied()).collect()
}

fn improvement(before: f64, after: f64) -> f64 {
    (before - after) / before.max(1e-300)
}

/// Is `p` pinned at a bound that is neither the starting value nor zero?
fn pinned(a: &Applied, specs: &[Spec], cfg: &DiagnosisConfig) -> Option<String> {
    for (i, (name, (lo, hi, _, init))) in a.change.param_names().iter().zip(specs).enumerate() {
        if a.held[i] {
            continue;
        }
        let v = a.params[i];
        let m = cfg.accept.bound_margin * (hi - lo);
        let at_lo = v <= lo + m && lo != init && *lo != 0.0;
        let at_hi = v >= hi - m && hi != init;
        if at_lo || at_hi {
            return Some(format!("{name} = {v:.4e} is pinned at its plausible bound [{lo:.3e}, {hi:.3e}]"));
        }
    }
    None
}

/// A joint fit's outcome: the fitted blocks, their intervals per block, the fit.
type JointFit = (Vec<Applied>, Vec<Vec<[f64; 2]>>, FitResult);

/// The parameters of one joint fit: the blocks of changes, their free parameters' positions.
struct Joint<'r> {
    reference: &'r ModelSpec,
    blocks: Vec<Applied>,
    specs: Vec<Vec<Spec>>,
}

impl<'r> Joint<'r> {
    fn new(reference: &'r ModelSpec, blocks: Vec<Applied>, cfg: &DiagnosisConfig) -> Joint<'r> {
        let specs = blocks.iter().map(|b| b.change.specs(&cfg.library, reference)).collect();
        Joint { reference, blocks, specs }
    }

    fn free(&self) -> Vec<(usize, usize)> {
        let mut v = Vec::new();
        for (bi, b) in self.blocks.iter().enumerate() {
            v.extend((0..b.params.len()).filter(|&i| !b.held[i]).map(|i| (bi, i)));
        }
        v
    }

    fn expand(blocks: &[Applied], free: &[(usize, usize)], theta: &[f64]) -> Vec<Applied> {
        let mut out = blocks.to_vec();
        for (&(b, i), v) in free.iter().zip(theta) {
            out[b].params[i] = *v;
        }
        out
    }

    /// Fits the free parameters from the blocks' current values. Returns the fitted blocks, the
    /// intervals per block (a held parameter's interval is its value), the training stats.
    fn fit(&self, data: &Dataset, cfg: &DiagnosisConfig, iterations: usize) -> Result<JointFit> {
        let free = self.free();
        let blocks = self.blocks.clone();
        let reference = self.reference;
        let f2 = free.clone();
        let build = move |theta: &[f64]| build_model(reference, &Joint::expand(&blocks, &f2, theta));
        let theta0: Vec<f64> = free.iter().map(|&(b, i)| self.blocks[b].params[i]).collect();
        let fr = if free.is_empty() {
            // Nothing to fit (a removal alone): just the cost.
            let p = Prepared::new(&build(&[])).map_err(|e| anyhow!("model: {e}"))?;
            FitResult { params: vec![], interval: vec![], stats: data.stats(&p), iterations: 0, simulations: 1 }
        } else {
            let problem = Problem {
                data,
                build: &build,
                lower: free.iter().map(|&(b, i)| self.specs[b][i].0).collect(),
                upper: free.iter().map(|&(b, i)| self.specs[b][i].1).collect(),
                scale: free.iter().map(|&(b, i)| self.specs[b][i].2).collect(),
                known: None,
            };
            problem.fit(&theta0, &cfg.fit, iterations).map_err(|e| anyhow!("fit: {e}"))?
        };
        let fitted = Joint::expand(&self.blocks, &free, &fr.params);
        let mut intervals: Vec<Vec<[f64; 2]>> =
            fitted.iter().map(|b| b.params.iter().map(|v| [*v, *v]).collect()).collect();
        for (k, &(b, i)) in free.iter().enumerate() {
            intervals[b][i] = fr.interval[k];
        }
        Ok((fitted, intervals, fr))
    }
}

/// The indices of `a`'s free parameters whose interval holds their null value.
fn insignificant(a: &Applied, interval: &[[f64; 2]], reference: &ModelSpec) -> (Vec<usize>, usize) {
    let nulls = a.change.null_values(reference);
    let mut tested = 0;
    let mut out = Vec::new();
    for (i, n) in nulls.iter().enumerate() {
        let Some(n) = n else { continue };
        if a.held[i] {
            continue;
        }
        tested += 1;
        let [lo, hi] = interval[i];
        if lo <= *n && *n <= hi {
            out.push(i);
        }
    }
    (out, tested)
}

/// Whether every parameter of `a` that has an absent value (zero friction; no lag: τ = 0, K = 1)
/// has an interval holding it: the effect as fitted cannot be told from its absence.
fn indistinguishable_from_zero(a: &Applied, interval: &[[f64; 2]]) -> bool {
    let absent = a.change.effect.absent_values();
    let tested: Vec<(usize, f64)> = absent.iter().enumerate().filter_map(|(i, v)| v.map(|v| (i, v))).collect();
    !tested.is_empty() && tested.iter().all(|&(i, v)| interval[i][0] <= v && v <= interval[i][1])
}

/// A fully fitted candidate.
struct Fitted {
    blocks: Vec<Applied>,
    intervals: Vec<Vec<[f64; 2]>>,
    train: Stats,
    hold: Vec<Stats>,
}

/// Runs the search. `progress(message)` is called as it goes; an error from it (a cancel) ends
/// the search with that error.
pub fn search(
    train: &Dataset,
    holdout: &Dataset,
    reference: &ModelSpec,
    cfg: &DiagnosisConfig,
    progress: Progress,
) -> Result<SearchResult> {
    let prep = |m: &ModelSpec| Prepared::new(m).map_err(|e| anyhow!("model: {e}"));
    let mut accepted: Vec<Applied> = Vec::new();
    let mut report: Vec<AcceptedEffect> = Vec::new();
    let mut candidates = Vec::new();
    let mut sims = 0;
    let ref_prep = prep(reference)?;
    let mut train_now = train.stats(&ref_prep);
    let mut hold_now = holdout.stats_per_log(&ref_prep);
    let hold_total = |v: &[Stats]| v.iter().cloned().fold(Stats::default(), Stats::merge);
    let mut holdout_stats = vec![hold_total(&hold_now)];
    sims += 2;
    let all = Change::candidates(reference);
    let mut stopped = None;
    for round in 1..=cfg.accept.max_effects {
        // With less held-out data than the acceptance thresholds were calibrated on, chance
        // improvements are larger than they allow for: the search then goes on only while the
        // model's held-out cost is above its achievable floor (estimated on the same windows,
        // so it scales with the data). On a 50-s span of the idle rig a first change took the
        // cost to the floor and a second "corrected" a Coulomb friction the wheels never showed.
        if !accepted.is_empty() && holdout.windows.len() < cfg.evidence.min_holdout_windows {
            progress(&format!("round {round}: is anything left above the achievable floor?"))?;
            let model = prep(&build_model(reference, &accepted))?;
            let (floor, se) = holdout.bootstrap_floor(&model, cfg.floor.draws);
            sims += cfg.floor.draws;
            let cost = hold_total(&hold_now).normalised();
            let (gap, se) = super::gap_above_floor(cost, floor.normalised(), se, cfg);
            if !gap {
                stopped = Some(format!(
                    "the search stopped after round {}: with {} held-out windows (fewer than the {} wanted: the acceptance \
                     thresholds were calibrated on three times as many) it goes on only while the held-out cost is above the achievable floor, and {cost:.4} is within \
                     {:.4} of the floor {:.4}: what is left cannot be told from noise on this much data",
                    round - 1,
                    holdout.windows.len(),
                    cfg.evidence.min_holdout_windows,
                    2.0 * se,
                    floor.normalised()
                ));
                break;
            }
        }
        let pool: Vec<Change> =
            all.iter().copied().filter(|c| !accepted.iter().any(|a| a.change.effect == c.effect)).collect();
        if pool.is_empty() {
            break;
        }
        // Screening: one damped Gauss–Newton step for each candidate, the accepted ones held.
        // Most candidates start from the current model itself (an effect at its absent value, a
        // mis-set one at the reference's): its residuals are simulated once for all of them.
        let current = build_model(reference, &accepted);
        let current_residuals = train.residuals(&prep(&current)?);
        sims += 1;
        let mut screened: Vec<(Change, Vec<f64>, Stats)> = Vec::new();
        for (i, &c) in pool.iter().enumerate() {
            progress(&format!("round {round}: screening {} ({}/{})", c.label(), i + 1, pool.len()))?;
            let specs = c.specs(&cfg.library, reference);
            let acc = accepted.clone();
            let build = move |p: &[f64]| {
                let mut m = build_model(reference, &acc);
                c.apply(p, &mut m);
                m
            };
            let mut theta0: Vec<f64> = specs.iter().map(|s| s.3).collect();
            let problem = Problem {
                data: train,
                build: &build,
                lower: specs.iter().map(|s| s.0).collect(),
                upper: specs.iter().map(|s| s.1).collect(),
                scale: specs.iter().map(|s| s.2).collect(),
                known: Some((&current, &current_residuals)),
            };
            if specs.is_empty() {
                let s = problem.stats(&[]).map_err(|e| anyhow!("fit: {e}"))?;
                sims += 1;
                screened.push((c, vec![], s));
                continue;
            }
            let mut best = f64::INFINITY;
            for g in c.grid_starts(&cfg.library) {
                let cost = problem.stats(&g).map_err(|e| anyhow!("fit: {e}"))?.cost();
                sims += 1;
                if cost < best {
                    best = cost;
                    theta0 = g;
                }
            }
            let (params, stats, n) = problem.screen(&theta0, &cfg.fit).map_err(|e| anyhow!("fit: {e}"))?;
            sims += n;
            screened.push((c, params, stats));
        }
        screened.sort_by(|a, b| a.2.cost().total_cmp(&b.2.cost()));
        // (index into round_scores, held-out improvement, fitted)
        let mut passing: Vec<(usize, f64, Fitted)> = Vec::new();
        let mut round_scores = Vec::new();
        for (rank, (c, p, s)) in screened.iter().enumerate() {
            let mut score = CandidateScore {
                round,
                effect: c.effect.name().to_string(),
                change: c.kind,
                label: c.label(),
                screened_training_improvement: improvement(train_now.cost(), s.cost()),
                fitted: false,
                training_improvement: None,
                holdout_improvement: None,
                holdout_each: Vec::new(),
                parameters: named(*c, p),
                held: Vec::new(),
                plausible: true,
                accepted: false,
                verdict: String::new(),
            };
            if rank >= cfg.fit.screen_top {
                score.verdict = "not among the best after screening".into();
                round_scores.push(score);
                continue;
            }
            progress(&format!("round {round}: fitting {}", c.label()))?;
            let mine = Applied { change: *c, params: p.clone(), held: vec![false; p.len()] };
            let mut blocks = accepted.clone();
            blocks.push(mine);
            let mut why = Vec::new();
            let mut fitted: Option<Fitted> = None;
            // At most twice: a fit, then (if some parameters are not significant) a fit with them
            // held at their null value.
            for attempt in 0..2 {
                let joint = Joint::new(reference, blocks.clone(), cfg);
                let (fb, iv, fr) = joint.fit(train, cfg, cfg.fit.max_iterations)?;
                sims += fr.simulations;
                let own = fb.len() - 1;
                // A mis-set effect re-fitted to values that cannot be told from zero is the rig
                // lacking it: the same change, said plainly, as its removal.
                if c.kind == Kind::MisSet && attempt == 0 && indistinguishable_from_zero(&fb[own], &iv[own]) {
                    let last = blocks.len() - 1;
                    blocks[last] =
                        Applied { change: Change::new(c.effect, Kind::OverModelled), params: vec![], held: vec![] };
                    let joint = Joint::new(reference, blocks.clone(), cfg);
                    let (fb, iv, fr) = joint.fit(train, cfg, cfg.fit.max_iterations)?;
                    sims += fr.simulations + 1;
                    let hold = holdout.stats_per_log(&prep(&build_model(reference, &fb))?);
                    fitted = Some(Fitted { blocks: fb, intervals: iv, train: fr.stats, hold });
                    break;
                }
                let (weak, tested) = insignificant(&fb[own], &iv[own], reference);
                let model = prep(&build_model(reference, &fb))?;
                let hold = holdout.stats_per_log(&model);
                sims += 1;
                let f = Fitted { blocks: fb, intervals: iv, train: fr.stats, hold };
                if tested > 0 && weak.len() == tested {
                    let what = if c.kind == Kind::MisSet { "the model's value" } else { "zero" };
                    why.push(format!("every parameter's 95 % interval holds {what}: indistinguishable from it"));
                    fitted = Some(f);
                    break;
                }
                if weak.is_empty() || attempt == 1 {
                    if !weak.is_empty() {
                        why.push("parameters still not significant after holding the weak ones".into());
                    }
                    fitted = Some(f);
                    break;
                }
                let nulls = c.null_values(reference);
                let last = blocks.len() - 1;
                blocks[last] = f.blocks[own].clone();
                for i in weak {
                    blocks[last].held[i] = true;
                    blocks[last].params[i] = nulls[i].unwrap_or(blocks[last].params[i]);
                }
            }
            let Some(f) = fitted else { continue };
            let own = &f.blocks[f.blocks.len() - 1];
            if own.change != *c {
                score.change = own.change.kind;
                score.label = own.change.label();
                score.verdict = format!("re-fitted to zero within its interval: scored as {}", own.change.label());
            }
            let each: Vec<f64> =
                f.hold.iter().zip(&hold_now).map(|(a, b)| improvement(b.normalised(), a.normalised())).collect();
            let total = improvement(hold_total(&hold_now).normalised(), hold_total(&f.hold).normalised());
            score.fitted = true;
            score.training_improvement = Some(improvement(train_now.cost(), f.train.cost()));
            score.holdout_improvement = Some(total);
            score.holdout_each = each.clone();
            score.parameters = named(own.change, &own.params);
            score.held = held_names(own);
            if total < cfg.accept.min_holdout_improvement {
                why.push(format!(
                    "held-out improvement {total:.5} below the null-run threshold {}",
                    cfg.accept.min_holdout_improvement
                ));
            }
            // A recording the change does not touch at all (no thruster firing for thrust_error)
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
            let specs = Joint::new(reference, f.blocks.clone(), cfg).specs;
            for (a, specs) in f.blocks.iter().zip(&specs) {
                if let Some(p) = pinned(a, specs, cfg) {
                    score.plausible = false;
                    why.push(format!("implausible: {} {p}", a.change.label()));
                }
            }
            if !why.is_empty() || score.verdict.is_empty() {
                score.verdict = why.join("; ");
            }
            if why.is_empty() {
                passing.push((round_scores.len(), total, f));
            }
            round_scores.push(score);
        }
        passing.sort_by(|a, b| b.1.total_cmp(&a.1));
        let Some((idx, total, f)) = passing.first().map(|(i, t, f)| (*i, *t, f)) else {
            candidates.extend(round_scores);
            break;
        };
        let alternatives: Vec<Alternative> = passing[1..]
            .iter()
            .filter(|(_, t, _)| *t >= cfg.accept.near_tie_fraction * total)
            .map(|(i, t, _)| Alternative {
                change: round_scores[*i].label.clone(),
                holdout_improvement: *t,
                parameters: round_scores[*i].parameters.clone(),
            })
            .collect();
        round_scores[idx].accepted = true;
        round_scores[idx].verdict = "accepted".into();
        let winner = round_scores[idx].label.clone();
        for (i, t, _) in &passing[1..] {
            round_scores[*i].verdict = format!("passed, but {winner} explained more ({t:.5} against {total:.5})");
        }
        let hold_sum = hold_total(&f.hold);
        report.push(AcceptedEffect {
            effect: String::new(),
            change: Kind::Missing,
            label: String::new(),
            description: String::new(),
            advice: String::new(),
            parameters: BTreeMap::new(),
            reference_parameters: BTreeMap::new(),
            interval: BTreeMap::new(),
            held: Vec::new(),
            holdout_gap_closed: None,
            holdout_improvement: total,
            training_improvement: improvement(train_now.cost(), f.train.cost()),
            round,
            alternatives,
        });
        // Earlier changes were refitted jointly: every entry's parameters and intervals anew.
        for (r, (a, iv)) in report.iter_mut().zip(f.blocks.iter().zip(&f.intervals)) {
            describe(r, a, iv, reference);
        }
        accepted = f.blocks.clone();
        train_now = f.train.clone();
        hold_now = f.hold.clone();
        holdout_stats.push(hold_sum);
        candidates.extend(round_scores);
    }
    Ok(SearchResult { accepted, report, candidates, holdout_stats, simulations: sims, stopped })
}

fn held_names(a: &Applied) -> Vec<String> {
    a.change.param_names().into_iter().zip(&a.held).filter(|(_, h)| **h).map(|(n, _)| n).collect()
}

/// Fills an accepted entry's names, parameters, intervals and advice from its fitted change.
fn describe(r: &mut AcceptedEffect, a: &Applied, interval: &[[f64; 2]], reference: &ModelSpec) {
    let c = a.change;
    r.effect = c.effect.name().to_string();
    r.change = c.kind;
    r.label = c.label();
    r.description = c.effect.describe().to_string();
    r.advice = c.advice(&a.params, interval, &a.held, reference);
    r.parameters = named(c, &a.params);
    r.reference_parameters =
        if c.kind == Kind::MisSet { named(c, &c.effect.current(reference)) } else { BTreeMap::new() };
    r.interval = c.param_names().into_iter().zip(interval.iter().copied()).collect();
    r.held = held_names(a);
}
