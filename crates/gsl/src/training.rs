//! What every trainer and evaluator in gsl shares: the PPO loop with checkpoints, metrics.csv,
//! optional DAPG demonstrations and an optional stopping rule; per-variation evaluation.

use crate::fsio::write_atomic;
use anyhow::{bail, Context, Result};
use gsl_env::faucet::{FaucetSuite, TaskConfig, TurnFaucet};
use gsl_env::{Env, VecEnv};
use gsl_rl::dapg::{DapgConfig, DemoSet};
use gsl_rl::{DemoBatch, Ppo, UpdateStats};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

use crate::pipeline::layout::METRICS_FILE;

/// The rows of a metrics.csv's text, read by column name, each with its line as written
/// (`None` for a row that is not a whole, well-typed row).
pub fn metrics_rows(text: &str) -> Vec<(&str, Option<UpdateStats>)> {
    let mut reader = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let Ok(header) = reader.headers().cloned() else { return Vec::new() };
    // One row per line (no field of ours holds a comma or a newline): keep the text too, so a
    // resumed run rewrites the rows it keeps byte for byte.
    text.lines()
        .skip(1)
        .map(|line| {
            let mut one = csv::ReaderBuilder::new().has_headers(false).from_reader(line.as_bytes());
            let row =
                one.records().next().and_then(|r| r.ok()).and_then(|r| r.deserialize(Some(&header)).ok());
            (line, row)
        })
        .collect()
}

/// Keeps the header and the rows of updates ≤ `upto` (a resumed run rewrites what came after
/// its checkpoint), as one string, and those rows read. They must be whole: updates 1..=`upto`
/// in order, each with every column, or the file was damaged and the run could not resume
/// exactly (the plateau rule reads them).
fn metrics_upto(path: &Path, upto: u64) -> Result<(String, Vec<UpdateStats>)> {
    let mut out = crate::fsio::csv_header::<UpdateStats>();
    let mut kept = Vec::new();
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(_) if upto == 0 => return Ok((out, kept)),
        Err(e) => bail!("{}: cannot read ({e}), but the checkpoint is at update {upto}", path.display()),
    };
    let mut next = 1u64;
    for (line, row) in metrics_rows(&text) {
        let Some(row) = row else {
            bail!("{}: damaged row '{line}'; restore the file or redo the phase", path.display());
        };
        if row.update > upto {
            break;
        }
        if row.update != next {
            bail!(
                "{}: damaged at update {next} (row '{line}'); restore the file or redo the phase",
                path.display()
            );
        }
        out.push_str(line);
        out.push('\n');
        kept.push(row);
        next += 1;
    }
    if next != upto + 1 {
        bail!(
            "{}: rows stop at update {} but the checkpoint is at update {upto}; restore the file or redo the phase",
            path.display(),
            next - 1
        );
    }
    Ok((out, kept))
}

/// What a training loop may add to plain PPO.
#[derive(Default)]
pub struct LoopExtras<'a> {
    /// DAPG's demonstration term.
    pub demos: Option<Demos<'a>>,
    /// Stop early at a plateau.
    pub plateau: Option<Plateau>,
}

/// DAPG's demonstrations for a fine-tune.
pub struct Demos<'a> {
    pub set: &'a DemoSet,
    pub dapg: &'a DapgConfig,
}

/// When a training run has stopped improving, read from its per-update mean returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlateauTest {
    /// The mean of the last `window` updates has not risen by more than `margin` (relative)
    /// over the mean of the `window` before. Noisy returns make a curve that still rises look
    /// flat for a window (it stopped the Panda generalist at 1.04M steps on a rising curve);
    /// kept so the runs made with it reproduce.
    Halves,
    /// A least-squares line through the last `window` updates: stop once even the upper end of
    /// its slope's 95% interval, carried over one more window, would add at most `margin`
    /// (relative) to the window's mean. A rising curve keeps training however noisy it is; a
    /// flat or falling one stops.
    Slope,
}

/// Stop once the smoothed training return has stopped rising (`test` says how that is read)
/// over the last `window` updates.
#[derive(Debug, Clone, Copy)]
pub struct Plateau {
    pub window: usize,
    pub margin: f64,
    pub test: PlateauTest,
}

impl Plateau {
    /// Decided from the per-update mean returns so far (updates without a finished episode
    /// repeat the previous value), so a resumed run stops where an uninterrupted one would.
    pub fn reached(&self, returns: &[f64]) -> bool {
        let w = self.window;
        let n = returns.len();
        let mean = |r: &[f64]| r.iter().sum::<f64>() / r.len() as f64;
        match self.test {
            PlateauTest::Halves => {
                if w == 0 || n < 2 * w {
                    return false;
                }
                let (before, last) = (mean(&returns[n - 2 * w..n - w]), mean(&returns[n - w..]));
                last - before <= self.margin * before.abs().max(1e-9)
            }
            PlateauTest::Slope => {
                // Three points are the fewest with a residual to estimate the noise from.
                if w < 3 || n < w {
                    return false;
                }
                let y = &returns[n - w..];
                let (slope, se) = slope_with_error(y);
                (slope + 1.96 * se) * w as f64 <= self.margin * mean(y).abs().max(1e-9)
            }
        }
    }
}

/// Ordinary least squares of `y` on 0, 1, 2, …: the slope and its standard error.
fn slope_with_error(y: &[f64]) -> (f64, f64) {
    let n = y.len() as f64;
    let x_mean = (n - 1.0) / 2.0;
    let y_mean = y.iter().sum::<f64>() / n;
    let sxx: f64 = (0..y.len()).map(|i| (i as f64 - x_mean).powi(2)).sum();
    let sxy: f64 = y.iter().enumerate().map(|(i, v)| (i as f64 - x_mean) * (v - y_mean)).sum();
    let slope = sxy / sxx;
    let sse: f64 =
        y.iter().enumerate().map(|(i, v)| (v - y_mean - slope * (i as f64 - x_mean)).powi(2)).sum();
    (slope, (sse / (n - 2.0) / sxx).sqrt())
}

/// Appends an update's mean return to what `Plateau` reads: an update without a finished
/// episode repeats the previous value (0 before any). One rule for the rows a resume keeps and
/// the updates that follow, so a resumed run stops where an uninterrupted one would.
fn push_return(returns: &mut Vec<f64>, row: &UpdateStats) {
    let last = returns.last().copied().unwrap_or(0.0);
    returns.push(row.mean_return.unwrap_or(last));
}

/// The loop every trainer in gsl runs: collect, update (with DAPG's demo term when given),
/// log, checkpoint, until `total_steps` or the plateau. A checkpoint is written after every
/// update, so a kill loses at most the update in flight, and the run resumes exactly.
pub fn train_loop<E: Env + Send>(
    ppo: &mut Ppo,
    venv: &mut VecEnv<E>,
    total_steps: u64,
    dir: &Path,
    task: &serde_json::Value,
    extras: LoopExtras,
    mut on_update: impl FnMut(&UpdateStats),
) -> Result<Vec<UpdateStats>> {
    let metrics_path = dir.join(METRICS_FILE);
    let (mut metrics, kept) = metrics_upto(&metrics_path, ppo.update)?;
    write_atomic(&metrics_path, metrics.as_bytes())?;
    // TensorBoard's copy, rebuilt from the rows kept, then appended to update by update.
    let mut tb = crate::tensorboard::EventWriter::start(dir, &kept)?;
    let LoopExtras { demos, plateau } = extras;
    let mut returns = Vec::new();
    for row in &kept {
        push_return(&mut returns, row);
    }
    let mut all = Vec::new();
    while ppo.global_step < total_steps && !plateau.is_some_and(|p| p.reached(&returns)) {
        let ro = ppo.collect(venv)?;
        let batch = demos.as_ref().map(|d| DemoBatch {
            obs: &d.set.obs,
            actions: &d.set.actions,
            weight: d.dapg.weight(ppo.update, &ro.advantages),
        });
        let stats = ppo.update(&ro, total_steps, batch.as_ref()).with_context(|| {
            format!(
                "training stopped; the last good checkpoint (update {}) is kept in {}",
                ppo.update,
                dir.display()
            )
        })?;
        // Metrics first: a kill before the checkpoint lands leaves a row that the resumed run
        // drops (metrics_upto) and writes again, identically.
        metrics.push_str(&crate::fsio::csv_row(&stats));
        write_atomic(&metrics_path, metrics.as_bytes())?;
        tb.append(&stats)?;
        ppo.save(dir, task.clone())?;
        push_return(&mut returns, &stats);
        on_update(&stats);
        all.push(stats);
    }
    Ok(all)
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct VariationEval {
    pub variation: usize,
    pub id: String,
    pub episodes: u64,
    /// Success and return in the mode the pipeline acts on (`[eval] mode`).
    pub success_rate: f64,
    pub mean_return: f64,
    /// Both modes on the same episode seeds (absent in tables written before both were kept).
    #[serde(default)]
    pub deterministic: Option<ModeEval>,
    #[serde(default)]
    pub stochastic: Option<ModeEval>,
}

/// One evaluation mode's numbers for one variation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModeEval {
    pub success_rate: f64,
    pub mean_return: f64,
}

/// How a policy acts when evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum EvalMode {
    /// The Gaussian's mean (ManiSkill2-Learn's evaluation, and so the paper's Table 1).
    #[default]
    Deterministic,
    /// Actions sampled from the policy, as in training.
    Stochastic,
}

/// How a policy acts in evaluation episode `episode_seed`: its mean action, or actions sampled
/// from stream 1 of a generator seeded with the episode's seed (so `gsl render` and the report
/// show the very episodes `gsl eval` counts).
pub fn eval_policy(
    agent: &gsl_rl::Agent,
    mode: EvalMode,
    episode_seed: u64,
) -> impl FnMut(&[f32]) -> Vec<f32> + '_ {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(episode_seed);
    rng.set_stream(1);
    move |obs| match mode {
        EvalMode::Deterministic => agent.act_deterministic(obs),
        EvalMode::Stochastic => agent.act_stochastic(obs, &mut rng),
    }
}

/// Success rate of the policy on each variation over `episodes` seeded episodes in both modes
/// (episode e of variation v uses env seed `gsl_seed::eval_episode(seed, v, e)` in both;
/// sampled actions draw from a stream of the same seed), variations in parallel. `mode` picks
/// the headline `success_rate`.
pub fn evaluate(
    agent: &gsl_rl::Agent,
    suite: Arc<FaucetSuite>,
    task: &TaskConfig,
    variations: &[usize],
    episodes: u64,
    seed: u64,
    mode: EvalMode,
) -> Result<Vec<VariationEval>> {
    variations
        .par_iter()
        .map(|&v| {
            let mut env = TurnFaucet::new(suite.clone(), task.clone());
            let mut run_mode = |m: EvalMode| -> Result<ModeEval> {
                let (mut ok, mut ret) = (0u64, 0.0f64);
                for e in 0..episodes {
                    let episode_seed = gsl_seed::eval_episode(seed, v, e);
                    let mut act = eval_policy(agent, m, episode_seed);
                    let mut obs = env.reset(episode_seed, v)?;
                    loop {
                        let s = env.step(&act(&obs))?;
                        ret += f64::from(s.reward);
                        obs = s.obs;
                        // An evaluation (or demo) episode ends at its first success.
                        if s.info.success || s.terminated || s.truncated {
                            ok += u64::from(s.info.success);
                            break;
                        }
                    }
                }
                let n = episodes.max(1) as f64;
                Ok(ModeEval { success_rate: ok as f64 / n, mean_return: ret / n })
            };
            let det = run_mode(EvalMode::Deterministic)?;
            let sto = run_mode(EvalMode::Stochastic)?;
            let head = if mode == EvalMode::Deterministic { det } else { sto };
            Ok(VariationEval {
                variation: v,
                id: suite.variations[v].id.clone(),
                episodes,
                success_rate: head.success_rate,
                mean_return: head.mean_return,
                deterministic: Some(det),
                stochastic: Some(sto),
            })
        })
        .collect()
}

/// One metrics row as a learning curve's point: (steps, success rate, mean return).
pub type CurvePoint = (u64, Option<f64>, Option<f64>);

/// The learning curve of a metrics.csv (empty if it cannot be read).
pub fn curve(path: &std::path::Path) -> Vec<CurvePoint> {
    let Ok(text) = std::fs::read_to_string(path) else { return Vec::new() };
    metrics_rows(&text)
        .into_iter()
        .filter_map(|(_, row)| row.map(|r| (r.steps, r.success_rate, r.mean_return)))
        .collect()
}

#[cfg(test)]
mod tests {
    /// Returns with a trend and noise of the Panda generalist's size (per-update SD ≈ 12 on a
    /// mean near 45, `docs/results/paper-panda/continued-metrics.csv`), from a fixed LCG.
    fn noisy_curve(n: usize, slope: f64) -> Vec<f64> {
        let mut state = 12345u64;
        let mut uniform = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|i| {
                // The sum of 12 uniforms minus 6: near-normal with unit variance.
                let z: f64 = (0..12).map(|_| uniform()).sum::<f64>() - 6.0;
                40.0 + slope * i as f64 + 12.0 * z
            })
            .collect()
    }

    fn first_stop(p: Plateau, returns: &[f64]) -> Option<usize> {
        (1..=returns.len()).find(|&n| p.reached(&returns[..n]))
    }

    #[test]
    fn the_slope_test_keeps_a_rising_curve_that_the_halves_test_stops() {
        // +0.03 return per update: +7.5 per 1M steps, the Panda generalist's rise past 1M.
        let rising = noisy_curve(1000, 0.03);
        let halves = Plateau { window: 50, margin: 0.01, test: PlateauTest::Halves };
        let slope = Plateau { window: 250, margin: 0.05, test: PlateauTest::Slope };
        assert!(first_stop(halves, &rising).is_some(), "the old rule stops it somewhere");
        assert_eq!(first_stop(slope, &rising), None);
    }

    #[test]
    fn the_slope_test_stops_a_flat_or_falling_curve_within_a_window_of_filling() {
        let slope = Plateau { window: 250, margin: 0.05, test: PlateauTest::Slope };
        for trend in [0.0, -0.02] {
            let curve = noisy_curve(1000, trend);
            let at = first_stop(slope, &curve).expect("stops");
            assert!((250..=500).contains(&at), "trend {trend}: stopped at {at}");
        }
        // Never before its window is full, and off at 0.
        assert!(!slope.reached(&[40.0; 249]));
        assert!(!Plateau { window: 0, ..slope }.reached(&[40.0; 1000]));
    }

    #[test]
    fn slope_with_error_is_exact_on_a_line() {
        let (b, se) = slope_with_error(&[1.0, 3.0, 5.0, 7.0]);
        assert!((b - 2.0).abs() < 1e-12 && se.abs() < 1e-12);
    }

    use super::*;

    #[test]
    fn a_written_row_reads_back_as_the_same_stats() {
        // Every field distinct, so a value written under another column's name fails:
        // the header and the row must name the same columns in the same order.
        let stats = UpdateStats {
            update: 3,
            steps: 12_000,
            episodes: 7,
            mean_return: Some(-1.25),
            success_rate: Some(0.75),
            pg_loss: 0.5,
            v_loss: 2.5,
            entropy: 1.5,
            approx_kl: 0.01,
            clip_frac: 0.2,
            explained_variance: 0.9,
            epochs_run: 20,
            learning_rate: 0.0003,
            samples_per_second: 950.5,
        };
        let text = String::from_utf8(crate::fsio::csv_bytes(&[&stats])).unwrap();
        assert_eq!(metrics_rows(&text)[0].1.as_ref(), Some(&stats));
    }

    #[test]
    fn metrics_rows_read_by_column_name() {
        let stats = UpdateStats {
            update: 1,
            steps: 4000,
            mean_return: None,
            success_rate: Some(0.5),
            ..Default::default()
        };
        let text = String::from_utf8(crate::fsio::csv_bytes(&[&stats])).unwrap() + "1,2,3\n";
        let rows = metrics_rows(&text);
        assert_eq!(rows.len(), 2);
        let row = rows[0].1.as_ref().expect("a whole row");
        assert_eq!((row.update, row.steps, row.mean_return, row.success_rate), (1, 4000, None, Some(0.5)));
        assert_eq!(format!("{}\n", rows[0].0), crate::fsio::csv_row(&stats));
        assert!(rows[1].1.is_none(), "a short row is not a row");
        // Columns in another order are still found by name.
        let swapped = "steps,update,episodes,mean_return,success_rate,pg_loss,v_loss,entropy,approx_kl,clip_frac,explained_variance,epochs_run,learning_rate,samples_per_second\n8000,2,1,-3.5,,0,0,0,0,0,0,10,0.0003,100\n";
        let row = metrics_rows(swapped)[0].1.clone().expect("a whole row");
        assert_eq!((row.update, row.steps, row.mean_return, row.success_rate), (2, 8000, Some(-3.5), None));
    }
}
