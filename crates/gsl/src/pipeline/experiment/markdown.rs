//! The experiment's tables as markdown.

use super::records::*;
use crate::percent::points as pct;
use crate::pipeline::config::{Arm, ArmRun, RunConfig, Selection};
use crate::pipeline::stats::Interval;
use crate::pipeline::SuccessStats;
use std::fmt::Write as _;

/// One markdown table row, newline included.
fn md_row<const N: usize>(cells: [String; N]) -> String {
    format!("| {} |\n", cells.join(" | "))
}

/// "41.2 [35.0, 47.9]" in %.
fn ci(i: &Option<Interval>) -> String {
    match i {
        Some(i) if i.low.is_finite() => format!("{} [{}, {}]", pct(i.estimate), pct(i.low), pct(i.high)),
        Some(i) => pct(i.estimate),
        None => "-".into(),
    }
}

/// Signed, in percentage points.
fn ci_pp(i: &Option<Interval>) -> String {
    match i {
        Some(i) => format!("{:+.1} [{:+.1}, {:+.1}]", 100.0 * i.estimate, 100.0 * i.low, 100.0 * i.high),
        None => "-".into(),
    }
}

pub fn markdown(cfg: &RunConfig, res: &ExperimentResults) -> String {
    let mut s = String::from("# GSL-PCD experiment: task partitions compared, with controls\n\n");
    let e = &cfg.experiment;
    let _ = writeln!(
        s,
        "Task: {} agent, {} observation, {} faucets (suite seed {}). Per seed: one generalist ([generalist] steps {}, plateau window {}), evaluated on {} episodes per faucet in both modes; the faucets {} are selected and every arm of that seed works on the same selection. Specialists get {} steps each; the continued generalist gets k × that. Phase 2: {} demos per faucet, then {} steps of PPO+DAPG (λ0 = {}) for {} on the first {} seed(s); its control ({}) repeats it with λ0 = 0. Seeds: {} for {}; 1 for {}.\n",
        cfg.task.agent.name(),
        cfg.task.obs.name(),
        cfg.suite.size,
        cfg.suite.seed,
        cfg.generalist.steps,
        cfg.generalist.plateau_window,
        cfg.eval.episodes,
        {
            let mode = match cfg.eval.mode {
                crate::training::EvalMode::Deterministic => "mean-action",
                crate::training::EvalMode::Stochastic => "sampled",
            };
            match cfg.partition.selection {
                Selection::BelowMedian => format!("strictly below its median {mode} success"),
                Selection::LowerHalf => format!(
                    "in its lower half by {mode} success (ties broken by the other mode, then suite order)"
                ),
                Selection::All => "— all of them —".to_string(),
            }
        },
        cfg.specialist.steps,
        cfg.demos.per_variation,
        cfg.finetune.steps,
        cfg.finetune.dapg.lambda0,
        if e.finetune { e.finetune_arms.join(", ") } else { "no arm".into() },
        e.finetune_seeds.min(e.seeds),
        if e.finetune_control.is_empty() { "none".to_string() } else { e.finetune_control.join(", ") },
        e.seeds,
        e.arms.join(", "),
        if e.one_seed_arms.is_empty() { "none".to_string() } else { e.one_seed_arms.join(", ") },
    );
    let _ = writeln!(
        s,
        "Intervals: 95% percentile bootstrap, {} resamples, stratified by faucet — faucets drawn with replacement, then that faucet's seeds (runs) with replacement; a cell is one seed's success rate on one faucet, never an episode. IQM: the mean of the middle 50% of the cells. All success rates in %.\n",
        res.resamples
    );
    let _ = writeln!(
        s,
        "Oracle groups: the selected faucets' generator families, {}.\n",
        gsl_partition::classes::REGROUP_RULE
    );
    s.push_str("## The generalists (Table 1, both modes)\n\n| seed | steps | mean action: mean / median / min / max | sampled: mean / median / min / max | faucets under 50% (sampled) | selected | wall time |\n|---|---|---|---|---|---|---|\n");
    for g in &res.generalists {
        let t = |x: &SuccessStats| {
            format!("{} / {} / {} / {}", pct(x.mean), pct(x.median), pct(x.min), pct(x.max))
        };
        s.push_str(&md_row([
            g.seed.to_string(),
            g.steps.to_string(),
            t(&g.deterministic),
            t(&g.stochastic),
            format!("{} of {}", g.under_half_stochastic, g.deterministic.count),
            g.selected.len().to_string(),
            format!("{:.0} s", g.wall_s),
        ]));
    }
    s.push_str("\n## Success on the selected faucets (the paper's Table 2, with intervals)\n\n| arm | seeds | steps (arm total) | generalist | specialists, mean action | IQM | specialists, sampled | IQM | fine-tuned, mean action | fine-tuned, sampled | wall time |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for a in &res.arms {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} s |",
            a.arm,
            a.seeds,
            a.steps_total,
            ci(&a.generalist),
            ci(&a.specialists_deterministic),
            ci(&a.specialists_deterministic_iqm),
            ci(&a.specialists_stochastic),
            ci(&a.specialists_stochastic_iqm),
            ci(&a.finetuned_deterministic),
            ci(&a.finetuned_stochastic),
            a.wall_s
        );
    }
    // Arms of different seed counts are compared within a seed only: each seed's own means.
    let seeds: Vec<u64> = res.generalists.iter().map(|g| g.seed).collect();
    if seeds.len() > 1 {
        let _ = write!(
            s,
            "\nEach seed alone (its generalist and selection differ, so compare arms down a column; mean action / sampled):\n\n| arm |"
        );
        for g in &seeds {
            let _ = write!(s, " seed {g} |");
        }
        s.push_str("\n|---|");
        s.push_str(&"---|".repeat(seeds.len()));
        s.push('\n');
        for a in &res.arms {
            let _ = write!(s, "| {} |", a.arm);
            for g in &seeds {
                let cell = res
                    .records
                    .iter()
                    .find(|r| r.arm == a.arm && r.seed == *g)
                    .and_then(|r| r.mean(|f| Some(f.specialist)))
                    .map_or("-".into(), |m| format!("{} / {}", pct(m.deterministic), pct(m.stochastic)));
                let _ = write!(s, " {cell} |");
            }
            s.push('\n');
        }
    }
    s.push_str("\n## Paired differences (same seed, same faucet), percentage points\n\n| comparison | cells | mean action | sampled | the paper (1 seed, mean action) |\n|---|---|---|---|---|\n");
    for d in &res.differences {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            d.name,
            d.deterministic.or(d.stochastic).map_or(0, |i| i.cells),
            ci_pp(&d.deterministic),
            ci_pp(&d.stochastic),
            d.paper.map_or("-".into(), |p| format!("{:+.1}", 100.0 * p))
        );
    }
    s.push_str("\n\"Best GSL arm\" is picked after the fact — of the arms with as many specialists as the continued arm's k and run on every seed it was, the one with the largest mean-action mean on those seeds —, so its difference is optimistic.\n");
    if !res.finetune.is_empty() {
        s.push_str("\n## Phase 2: specialists and the fine-tuned generalist\n\n| arm | seed | specialists on the selected faucets, mean action / sampled | fine-tuned there | fine-tuned on every faucet |\n|---|---|---|---|---|\n");
        let both = |m: &Modes| format!("{} / {}", pct(m.deterministic), pct(m.stochastic));
        for r in &res.finetune {
            s.push_str(&md_row([
                r.arm.to_string(),
                r.seed.to_string(),
                both(&r.specialists),
                both(&r.finetuned),
                r.finetuned_all.as_ref().map_or("-".into(), both),
            ]));
        }
        if let Some(p) = &res.finetune_prediction {
            let _ = writeln!(
                s,
                "\nDoes specialist success predict fine-tune success (DAPG fine-tunes, mean action)? Pearson r over {} (arm, seed, faucet) cells: {:.2} (much of it how easy each faucet is); {:.2} within faucets (each cell less its faucet's mean over the arms); Spearman ρ over the {} arms' means: {:.2}. Descriptive, no interval: the arms share their seed's generalist and selection.",
                p.cells, p.pearson_cells, p.pearson_within_faucet, p.rows, p.spearman_rows
            );
        }
    }
    s.push_str("\n## Groups and their specialists (the paper's Table 3)\n\n| arm | seed | grouping | group sizes | success per specialist, mean action | sampled |\n|---|---|---|---|---|---|\n");
    for r in &res.records {
        let join = |f: &dyn Fn(&Modes) -> f64| {
            r.specialist_success.iter().map(|m| pct(f(m))).collect::<Vec<_>>().join(", ")
        };
        let sizes: Vec<String> = r.group_sizes.iter().map(|x| x.to_string()).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            r.arm,
            r.seed,
            r.grouping,
            sizes.join(", "),
            join(&|m| m.deterministic),
            join(&|m| m.stochastic)
        );
    }
    // Per faucet: the mean over the seeds that selected it, for the arms of every seed.
    let headline: Vec<ArmRun> =
        Arm::listed(&e.arms).map(ArmRun::of).filter(|a| res.records.iter().any(|r| r.arm == *a)).collect();
    let mut ids: Vec<(String, Option<String>)> =
        res.records.iter().flat_map(|r| r.faucets.iter().map(|f| (f.id.clone(), f.family.clone()))).collect();
    ids.sort();
    ids.dedup();
    let _ = write!(s, "\n## Per faucet (mean action; mean over the seeds that selected it)\n\n| faucet | family | selected in seeds | generalist |");
    for a in &headline {
        let _ = write!(s, " {a} |");
    }
    s.push_str("\n|---|---|---|---|");
    s.push_str(&"---|".repeat(headline.len()));
    s.push('\n');
    for (id, family) in &ids {
        let mean_of = |arm: ArmRun, f: &dyn Fn(&FaucetScore) -> f64| -> Option<f64> {
            let v: Vec<f64> = res
                .records
                .iter()
                .filter(|r| r.arm == arm)
                .flat_map(|r| r.faucets.iter().filter(|x| &x.id == id).map(f))
                .collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        };
        let seeds = res.generalists.iter().filter(|g| g.selected.contains(id)).count();
        let gen = headline.first().and_then(|&a| mean_of(a, &|x| x.generalist.deterministic));
        let _ = write!(
            s,
            "| {id} | {} | {seeds} | {} |",
            family.as_deref().unwrap_or("-"),
            gen.map_or("-".into(), pct)
        );
        for &a in &headline {
            let _ = write!(s, " {} |", mean_of(a, &|x| x.specialist.deterministic).map_or("-".into(), pct));
        }
        s.push('\n');
    }
    s
}
