//! The statistics of the records: per-arm means with bootstrap intervals, paired differences,
//! phase 2's correlations.

use super::markdown::markdown;
use super::records::*;
use crate::fsio::{read_json, write_atomic, write_json};
use crate::pipeline::config::{Arm, ArmRun, RunConfig, Scope};
use crate::pipeline::layout::{self, is_experiment_record, GENERALIST_RECORDS};
use crate::pipeline::stats::{bootstrap, paired, pearson, spearman, Cell, Interval, Statistic, RESAMPLES};
use anyhow::{Context, Result};
use gsl_partition::Method;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every record under a results folder: its config, the generalists and the arms.
pub fn read_results(results: &Path) -> Result<(RunConfig, Vec<GeneralistRecord>, Vec<ArmRecord>)> {
    let cfg_path = results.join(crate::pipeline::layout::CONFIG_FILE);
    let text = std::fs::read_to_string(&cfg_path).with_context(|| {
        format!(
            "{}: not an experiment's results folder (no {})",
            results.display(),
            crate::pipeline::layout::CONFIG_FILE
        )
    })?;
    let cfg = RunConfig::parse_saved(&text).with_context(|| cfg_path.display().to_string())?;
    let mut gens = Vec::new();
    let mut arms = Vec::new();
    let mut folders: Vec<PathBuf> = std::fs::read_dir(results)?
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().map(|t| t.is_dir()).unwrap_or(false))
        .map(|e| e.path())
        .collect();
    folders.sort();
    for f in folders {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&f)?
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| {
                let n = p.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
                is_experiment_record(&n)
            })
            .collect();
        files.sort();
        for p in files {
            if f.file_name().is_some_and(|n| n == GENERALIST_RECORDS) {
                gens.push(read_json::<GeneralistRecord>(&p)?);
            } else {
                arms.push(read_json::<ArmRecord>(&p)?);
            }
        }
    }
    gens.sort_by_key(|g| g.seed);
    Ok((cfg, gens, arms))
}

/// Builds `experiment.json` and `experiment.md` in `out` from the records under `results`
/// (the picture is the report's: `report::plots::experiment_plot`).
pub fn write_tables(results: &Path, out: &Path) -> Result<(ExperimentResults, String)> {
    let (cfg, gens, records) = read_results(results)?;
    let res = summarise(&cfg, gens, records);
    let md = markdown(&cfg, &res);
    write_json(&out.join(layout::EXPERIMENT_JSON), &res)?;
    write_atomic(&out.join(layout::EXPERIMENT_MD), md.as_bytes())?;
    Ok((res, md))
}

/// The cells of one arm: (seed, faucet) scores at one stage and mode.
fn cells(records: &[&ArmRecord], stage: Stage, deterministic: bool) -> Vec<Cell> {
    records
        .iter()
        .flat_map(|r| {
            r.faucets.iter().filter_map(move |f| {
                let m = match stage {
                    Stage::Generalist => Some(f.generalist),
                    Stage::Specialists => Some(f.specialist),
                    Stage::Finetuned => f.finetuned,
                }?;
                Some(Cell { faucet: f.id.clone(), seed: r.seed, value: m.get(deterministic) })
            })
        })
        .collect()
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    Generalist,
    Specialists,
    Finetuned,
}

/// The interval seed of a named estimate, so rebuilding the tables gives the same numbers. An
/// arm's intervals are seeded by stage, mode and statistic only (common random numbers across
/// arms: the same cells give the same interval); a difference by its name.
fn interval_seed(name: &str) -> u64 {
    gsl_seed::stream(0x5EED, name)
}

fn interval(c: &[Cell], stat: Statistic, name: &str) -> Option<Interval> {
    (!c.is_empty()).then(|| bootstrap(c, stat, RESAMPLES, interval_seed(name)))
}

/// The arms in the order the config lists them (each control after its arm), then any others
/// found.
fn arm_order(cfg: &RunConfig, records: &[ArmRecord]) -> Vec<ArmRun> {
    let mut order: Vec<ArmRun> = Vec::new();
    let e = &cfg.experiment;
    let controls: Vec<Arm> = Arm::listed(&e.finetune_control).collect();
    for a in Arm::listed(&e.arms).chain(Arm::listed(&e.one_seed_arms)) {
        order.push(ArmRun::of(a));
        if controls.contains(&a) {
            order.push(ArmRun::control_of(a));
        }
    }
    for r in records {
        if !order.contains(&r.arm) {
            order.push(r.arm);
        }
    }
    order.retain(|a| records.iter().any(|r| r.arm == *a));
    order
}

pub fn summarise(
    cfg: &RunConfig,
    generalists: Vec<GeneralistRecord>,
    mut records: Vec<ArmRecord>,
) -> ExperimentResults {
    let order = arm_order(cfg, &records);
    records.sort_by_key(|r| (order.iter().position(|a| *a == r.arm), r.seed));
    let of = |arm: ArmRun| records.iter().filter(|r| r.arm == arm).collect::<Vec<_>>();
    let mut arms = Vec::new();
    for arm in order {
        let rs = of(arm);
        let iv =
            |stage, det, stat| interval(&cells(&rs, stage, det), stat, &format!("{stage:?}/{det}/{stat:?}"));
        arms.push(ArmSummary {
            arm,
            seeds: rs.len(),
            steps_total: rs.first().map_or(0, |r| r.steps_total),
            generalist: iv(Stage::Generalist, true, Statistic::Mean),
            specialists_deterministic: iv(Stage::Specialists, true, Statistic::Mean),
            specialists_deterministic_iqm: iv(Stage::Specialists, true, Statistic::Iqm),
            specialists_stochastic: iv(Stage::Specialists, false, Statistic::Mean),
            specialists_stochastic_iqm: iv(Stage::Specialists, false, Statistic::Iqm),
            finetuned_deterministic: iv(Stage::Finetuned, true, Statistic::Mean),
            finetuned_stochastic: iv(Stage::Finetuned, false, Statistic::Mean),
            wall_s: rs.iter().map(|r| r.wall_s).sum(),
        });
    }
    // The comparisons the issue asks for, at the config's k; the paper's Table 2 beside them.
    let k = cfg.partition.k;
    let part = |method: Method, k: usize| ArmRun::of(Arm::Partition { method, k });
    let (pcd, rnd, rnd2) =
        (part(Method::BalancedGreedy, k), part(Method::Random, k), part(Method::Random, 2 * k));
    let continued = ArmRun::of(Arm::Continued { scope: Scope::Selected, k });
    let paper = |v: f64| (k == 4).then_some(v);
    // Against each continued generalist, the best GSL arm of its budget (kb specialists, the
    // same kb × specialist steps): the arm a user would pick, chosen among the arms run on every
    // seed the continued arm was (so an arm of easier seeds only cannot win), by its mean on
    // those cells.
    let best_against = |continued: ArmRun, kb: usize| -> Option<ArmRun> {
        let c = cells(&of(continued), Stage::Specialists, true);
        if c.is_empty() {
            return None;
        }
        let seeds: std::collections::BTreeSet<u64> = c.iter().map(|x| x.seed).collect();
        arms.iter()
            .filter(|a| !a.arm.control && !matches!(a.arm.arm, Arm::Continued { .. }) && a.arm.arm.k() == kb)
            .filter_map(|a| {
                let mine: Vec<Cell> = cells(&of(a.arm), Stage::Specialists, true)
                    .into_iter()
                    .filter(|x| seeds.contains(&x.seed))
                    .collect();
                let covered: std::collections::BTreeSet<u64> = mine.iter().map(|x| x.seed).collect();
                (covered == seeds)
                    .then(|| (a.arm, mine.iter().map(|x| x.value).sum::<f64>() / mine.len() as f64))
            })
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(n, _)| n)
    };
    let mut pairs: Vec<(String, ArmRun, ArmRun, Stage, Option<f64>)> = vec![
        (format!("PCD-{k} − {rnd}"), pcd, rnd, Stage::Specialists, paper(0.827 - 0.756)),
        (format!("PCD-{k} − {rnd2}"), pcd, rnd2, Stage::Specialists, paper(0.827 - 0.834)),
        (format!("{rnd2} − {rnd}"), rnd2, rnd, Stage::Specialists, paper(0.834 - 0.756)),
        (
            "balanced − vanilla k-means".into(),
            pcd,
            part(Method::KMeans, k),
            Stage::Specialists,
            paper(0.827 - 0.758),
        ),
        (
            "balanced-optimal − balanced-greedy".into(),
            part(Method::BalancedOptimal, k),
            pcd,
            Stage::Specialists,
            None,
        ),
        (format!("oracle-{k} − {rnd}"), ArmRun::of(Arm::Oracle { k }), rnd, Stage::Specialists, None),
        (
            format!("PCD-{k} − shape-hist-{k}"),
            pcd,
            ArmRun::of(Arm::ShapeHist { k }),
            Stage::Specialists,
            None,
        ),
    ];
    // The paper's method against the rival explanation (more samples, no specialists).
    pairs.push((format!("PCD-{k} − {continued}"), pcd, continued, Stage::Specialists, None));
    for c in &arms {
        if let ArmRun { arm: Arm::Continued { k: kb, .. }, control: false } = c.arm {
            if let Some(b) = best_against(c.arm, kb) {
                pairs.push((format!("best GSL arm ({b}) − {}", c.arm), b, c.arm, Stage::Specialists, None));
            }
        }
    }
    pairs.extend([
        (format!("fine-tuned: PCD-{k} − {rnd}"), pcd, rnd, Stage::Finetuned, None),
        (format!("fine-tuned: PCD-{k} − {rnd2}"), pcd, rnd2, Stage::Finetuned, None),
        (format!("fine-tuned: PCD-{k} − {continued}"), pcd, continued, Stage::Finetuned, None),
    ]);
    for a in Arm::listed(&cfg.experiment.finetune_control) {
        pairs.push((
            format!("fine-tuned {a}: DAPG − the same steps without demos (λ0 = 0)"),
            ArmRun::of(a),
            ArmRun::control_of(a),
            Stage::Finetuned,
            None,
        ));
    }
    let mut differences = Vec::new();
    for (name, a, b, stage, paper) in pairs {
        let (ra, rb) = (of(a), of(b));
        if ra.is_empty() || rb.is_empty() {
            continue;
        }
        let iv = |det: bool| {
            interval(
                &paired(&cells(&ra, stage, det), &cells(&rb, stage, det)),
                Statistic::Mean,
                &format!("{name}/{det}"),
            )
        };
        let (d, st) = (iv(true), iv(false));
        if d.is_none() && st.is_none() {
            continue;
        }
        let stage = if stage == Stage::Finetuned { "fine-tuned" } else { "specialists" }.to_string();
        differences.push(Difference { name, a, b, stage, deterministic: d, stochastic: st, paper });
    }
    let (finetune, finetune_prediction) = phase2(&records);
    ExperimentResults {
        resamples: RESAMPLES,
        generalists,
        arms,
        differences,
        finetune,
        finetune_prediction,
        records,
    }
}

/// Phase 2's rows and the correlation of specialist with fine-tuned success.
fn phase2(records: &[ArmRecord]) -> (Vec<FinetuneRow>, Option<Prediction>) {
    let mut rows = Vec::new();
    let (mut cells, mut means) = (Vec::new(), Vec::new());
    for r in records {
        let (Some(specialists), Some(finetuned)) = (r.mean(|f| Some(f.specialist)), r.mean(|f| f.finetuned))
        else {
            continue;
        };
        rows.push(FinetuneRow {
            arm: r.arm,
            seed: r.seed,
            specialists,
            finetuned,
            finetuned_all: r.finetuned_all,
        });
        if r.arm.control {
            continue;
        }
        means.push((specialists.deterministic, finetuned.deterministic));
        cells.extend(r.faucets.iter().filter_map(|f| {
            Some(((r.seed, f.id.clone()), (f.specialist.deterministic, f.finetuned?.deterministic)))
        }));
    }
    let mut by_faucet: BTreeMap<&(u64, String), Vec<(f64, f64)>> = BTreeMap::new();
    for (key, v) in &cells {
        by_faucet.entry(key).or_default().push(*v);
    }
    let centred: Vec<(f64, f64)> = by_faucet
        .values()
        .filter(|v| v.len() > 1)
        .flat_map(|v| {
            let n = v.len() as f64;
            let (mx, my) = (v.iter().map(|p| p.0).sum::<f64>() / n, v.iter().map(|p| p.1).sum::<f64>() / n);
            v.iter().map(move |&(x, y)| (x - mx, y - my))
        })
        .collect();
    let cells: Vec<(f64, f64)> = cells.into_iter().map(|(_, v)| v).collect();
    let prediction = (means.len() >= 2).then(|| Prediction {
        cells: cells.len(),
        pearson_cells: pearson(&cells),
        pearson_within_faucet: pearson(&centred),
        rows: means.len(),
        spearman_rows: spearman(&means),
    });
    (rows, prediction)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One seed's record of `arm` with the given mean-action success per faucet.
    fn record(arm: &str, k: usize, success: &[f64]) -> ArmRecord {
        let modes = |v: f64| Modes { deterministic: v, stochastic: v };
        ArmRecord {
            arm: arm.parse().unwrap(),
            seed: 0,
            root_seed: 0,
            grouping: "test".into(),
            group_sizes: vec![success.len()],
            specialist_success: vec![modes(0.0)],
            faucets: success
                .iter()
                .enumerate()
                .map(|(i, &v)| FaucetScore {
                    id: format!("faucet-{i:04}"),
                    family: None,
                    group: 0,
                    generalist: modes(0.0),
                    specialist: modes(v),
                    finetuned: None,
                })
                .collect(),
            steps_each: 100,
            steps_total: 100 * k as u64,
            finetune_steps: None,
            finetuned_all: None,
            wall_s: 0.0,
        }
    }

    #[test]
    fn each_continued_generalist_meets_the_best_arm_of_its_own_budget() {
        let mut cfg = RunConfig::default();
        cfg.partition.k = 4;
        let seed = |mut r: ArmRecord, s: u64| {
            r.seed = s;
            r
        };
        let records = vec![
            record("random-4", 4, &[0.2, 0.4]),
            seed(record("random-4", 4, &[0.2, 0.4]), 1),
            record("balanced-greedy-4", 4, &[0.1, 0.1]),
            seed(record("balanced-greedy-4", 4, &[0.1, 0.1]), 1),
            // Best of all on seed 0, but never run on seed 1: it cannot stand for GSL against
            // a continued generalist of both seeds.
            record("shape-hist-4", 4, &[0.9, 0.9]),
            record("random-8", 8, &[0.6, 0.8]),
            record("continued-selected-4", 4, &[0.3, 0.3]),
            seed(record("continued-selected-4", 4, &[0.3, 0.3]), 1),
            record("continued-selected-8", 8, &[0.5, 0.5]),
            record("continued-all-4", 4, &[0.5, 0.5]),
        ];
        let results = summarise(&cfg, Vec::new(), records);
        let diff = |name: &str| {
            results.differences.iter().find(|d| d.name == name).unwrap_or_else(|| {
                panic!("no '{name}' in {:?}", results.differences.iter().map(|d| &d.name).collect::<Vec<_>>())
            })
        };
        // random-8's 800 steps against the continued generalist's 800, not its 400.
        let at8 = diff("best GSL arm (random-8) − continued-selected-8");
        assert!((at8.deterministic.unwrap().estimate - 0.2).abs() < 1e-9);
        let at4 = diff("best GSL arm (random-4) − continued-selected-4");
        assert!((at4.deterministic.unwrap().estimate - 0.0).abs() < 1e-9);
        assert_eq!(at4.deterministic.unwrap().cells, 4);
        // A continued arm of seed 0 alone meets the best arm of seed 0.
        let all = diff("best GSL arm (shape-hist-4) − continued-all-4");
        assert!((all.deterministic.unwrap().estimate - 0.4).abs() < 1e-9);
        assert!(!results
            .differences
            .iter()
            .any(|d| d.name == "best GSL arm (random-8) − continued-selected-4"));
    }

    #[test]
    fn phase_two_correlates_the_dapg_fine_tunes_and_leaves_the_control_out() {
        let tuned = |arm: &str, spec: &[f64], fine: &[f64]| {
            let mut r = record(arm, 4, spec);
            for (f, &v) in r.faucets.iter_mut().zip(fine) {
                f.finetuned = Some(Modes { deterministic: v, stochastic: v });
            }
            r
        };
        // Within each faucet the better specialist fine-tunes better; the control (no demos)
        // would break that if it were counted.
        let records = vec![
            tuned("random-4", &[0.1, 0.5], &[0.0, 0.4]),
            tuned("balanced-greedy-4", &[0.3, 0.7], &[0.2, 0.6]),
            tuned("balanced-greedy-4.ppo-finetune", &[0.3, 0.7], &[0.9, 0.0]),
            record("random-8", 8, &[0.9, 0.9]),
        ];
        let (rows, p) = phase2(&records);
        assert_eq!(
            rows.iter().map(|r| r.arm.to_string()).collect::<Vec<_>>(),
            ["random-4", "balanced-greedy-4", "balanced-greedy-4.ppo-finetune"]
        );
        let p = p.unwrap();
        assert_eq!((p.cells, p.rows), (4, 2));
        assert!((p.pearson_within_faucet - 1.0).abs() < 1e-9, "{p:?}");
        assert!((p.spearman_rows - 1.0).abs() < 1e-9);
    }
}
