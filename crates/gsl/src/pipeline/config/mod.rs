//! The configuration of a GSL run: one TOML file, every field with a default, unknown keys
//! rejected with their name. `RunConfig::preset` gives the two built-in starting points.

mod arm;
mod sections;
mod toml_layers;

pub use arm::{Arm, ArmRun, Scope};
pub use sections::*;
pub use toml_layers::*;

use crate::training::PlateauTest;
use anyhow::{bail, Result};
use gsl_env::faucet::{FaucetSuite, SuiteVersion, TaskConfig};
use gsl_rl::PpoConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A whole GSL-PCD run. Defaults are the paper's (`Preset::Paper`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Root seed: each phase and each specialist draws from its own named stream of it.
    pub seed: u64,
    pub suite: SuiteConfig,
    pub task: TaskConfig,
    /// PPO for the generalist, the specialists and the fine-tune.
    pub ppo: PpoConfig,
    pub generalist: GeneralistConfig,
    pub eval: EvalConfig,
    pub partition: PartitionSection,
    pub specialist: SpecialistConfig,
    pub demos: DemosConfig,
    pub finetune: FinetuneConfig,
    pub final_eval: EvalConfig,
    pub executor: ExecutorConfig,
    pub experiment: ExperimentConfig,
}

impl RunConfig {
    pub fn preset(p: Preset) -> RunConfig {
        match p {
            Preset::Paper => RunConfig::default(),
            Preset::Quick => {
                // The fingertip: the Panda at 500 Hz is ~5x slower per sample, and this preset
                // is the few-minutes demonstration (the Panda quick run would take ~30 min).
                let mut c = RunConfig {
                    task: TaskConfig::for_agent(gsl_env::faucet::task::AgentKind::Fingertip),
                    ..RunConfig::default()
                };
                c.suite.version = SuiteVersion::V1;
                c.suite.size = 20;
                c.generalist =
                    GeneralistConfig { steps: 400_000, plateau_window: 0, ..GeneralistConfig::default() };
                c.eval.episodes = 20;
                c.partition.k = 3;
                c.partition.points = 4_000;
                c.specialist.steps = 120_000;
                c.demos = DemosConfig { per_variation: 5, max_episodes: 20 };
                c.finetune.steps = 200_000;
                c.final_eval.episodes = 20;
                let names = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
                c.experiment = ExperimentConfig {
                    arms: names(&["random-3", "balanced-greedy-3", "continued-selected-3"]),
                    one_seed_arms: names(&[
                        "random-5",
                        "kmeans-3",
                        "balanced-optimal-3",
                        "oracle-3",
                        "shape-hist-3",
                    ]),
                    seeds: 2,
                    finetune: true,
                    finetune_arms: names(&["random-3", "balanced-greedy-3", "continued-selected-3"]),
                    finetune_seeds: 2,
                    finetune_control: names(&["balanced-greedy-3"]),
                };
                c
            }
        }
    }

    /// `base` with the keys of a TOML file over it; an unknown key is an error naming it.
    pub fn load_over(base: RunConfig, path: &Path) -> Result<RunConfig> {
        load_settings(&base, Some(path), toml::Table::new())
    }

    pub fn parse_over(base: RunConfig, text: &str) -> Result<RunConfig> {
        settings_over(&base, parse_toml(text)?)
    }

    /// A run directory's `config.toml` (see [`Settings::legacy`]).
    pub fn parse_saved(text: &str) -> Result<RunConfig> {
        parse_saved(&RunConfig::default(), text)
    }

    /// Every arm of the experiment with the seeds it runs for (`arms` for all, then
    /// `one_seed_arms` for the first; an arm in both runs for all), each name checked.
    /// `finetune_arms` and `finetune_control` apply to the arms that run; a name there need not
    /// be one of them (a config may narrow `arms` and keep the defaults).
    pub fn arms(&self) -> Result<Vec<(Arm, usize)>> {
        let e = &self.experiment;
        if e.arms.is_empty() {
            bail!("[experiment] arms is empty");
        }
        let parse =
            |key: &str, a: &String| a.parse::<Arm>().map_err(|e| anyhow::anyhow!("[experiment] {key}: {e}"));
        let mut out: Vec<(Arm, usize)> = Vec::new();
        for (key, names, seeds) in [("arms", &e.arms, e.seeds), ("one_seed_arms", &e.one_seed_arms, 1)] {
            let mut here = Vec::new();
            for a in names {
                let arm = parse(key, a)?;
                if here.contains(&arm) {
                    bail!("[experiment] {key}: arm '{a}' is listed twice");
                }
                here.push(arm);
                if !out.iter().any(|(b, _)| *b == arm) {
                    out.push((arm, seeds));
                }
            }
        }
        for (key, names) in [("finetune_arms", &e.finetune_arms), ("finetune_control", &e.finetune_control)] {
            for a in names {
                parse(key, a)?;
            }
        }
        Ok(out)
    }

    /// The resolved config as written to a run directory.
    pub fn to_toml(&self) -> String {
        toml_text(self)
    }

    /// Two configs describe the same run: everything but the executor (where jobs run) and the
    /// experiment's arm list (arms may be added to an experiment later).
    pub fn same_run(&self, other: &RunConfig) -> bool {
        let strip = |c: &RunConfig| RunConfig {
            executor: ExecutorConfig::default(),
            experiment: ExperimentConfig::default(),
            ..c.clone()
        };
        strip(self) == strip(other)
    }

    /// Whether the two configs train the same generalist and evaluate it the same way: the
    /// shared phases of an experiment's seed (`gsl experiment --generalist-from`). What comes
    /// after the evaluation (partition, specialists, phase 2) may differ.
    pub fn same_generalist(&self, other: &RunConfig) -> bool {
        (self.seed, &self.suite, &self.task, &self.ppo, &self.generalist, &self.eval)
            == (other.seed, &other.suite, &other.task, &other.ppo, &other.generalist, &other.eval)
    }

    /// The suite can yield k variations for the specialists under the selection rule.
    pub fn check_suite(&self, suite: &FaucetSuite) -> Result<()> {
        let n = suite.len();
        let (most, rule) = self.partition.selection.most(n);
        if most < self.partition.k {
            let from = if self.suite.objects.as_os_str().is_empty() {
                "the generated suite".to_string()
            } else {
                self.suite.objects.display().to_string()
            };
            bail!(
                "{from} has {n} objects and {rule}: fewer than [partition] k = {} specialists; add objects, lower k or change [partition] selection",
                self.partition.k
            );
        }
        Ok(())
    }

    /// Every check of a run's settings (also [`Settings::validate`]).
    pub fn validate(&self) -> Result<()> {
        self.ppo.validate().map_err(|e| anyhow::anyhow!("[ppo] {e}"))?;
        self.task.validate().map_err(|e| anyhow::anyhow!("[task] {e}"))?;
        let checks = [
            (
                self.suite.size > 0 || !self.suite.objects.as_os_str().is_empty(),
                "[suite] size must be at least 1",
            ),
            (self.generalist.steps > 0, "[generalist] steps must be at least 1"),
            (self.eval.episodes > 0, "[eval] episodes must be at least 1"),
            (self.final_eval.episodes > 0, "[final_eval] episodes must be at least 1"),
            (self.partition.k > 0, "[partition] k must be at least 1"),
            (
                self.suite.size <= gsl_env::faucet::generator::MAX_SUITE_SIZE,
                "[suite] size must be at most 10,000",
            ),
            (
                self.suite.version != SuiteVersion::V2
                    || !self.suite.objects.as_os_str().is_empty()
                    || (self.suite.seed == gsl_env::faucet::generator::V2_SEED
                        && self.suite.size <= gsl_env::faucet::generator::V2_COUNT),
                "[suite] version 2 is curated for seed 0 and at most 60 faucets (set version = 1 for other suites)",
            ),
            (
                (16..=1_000_000).contains(&self.partition.points),
                "[partition] points must be between 16 and 1,000,000",
            ),
            (
                (1..=10_000).contains(&self.partition.n_init),
                "[partition] n_init must be between 1 and 10,000",
            ),
            (self.partition.pca_dims <= 1024, "[partition] pca_dims must be at most 1024 (0 = no PCA)"),
            (self.eval.episodes <= 1_000_000, "[eval] episodes must be at most 1,000,000"),
            (self.final_eval.episodes <= 1_000_000, "[final_eval] episodes must be at most 1,000,000"),
            (self.specialist.steps > 0, "[specialist] steps must be at least 1"),
            (self.demos.per_variation > 0, "[demos] per_variation must be at least 1"),
            (
                self.demos.max_episodes >= self.demos.per_variation,
                "[demos] max_episodes must be at least per_variation",
            ),
            (self.finetune.steps > 0, "[finetune] steps must be at least 1"),
            (
                self.generalist.plateau_margin.is_finite() && self.generalist.plateau_margin >= 0.0,
                "[generalist] plateau_margin must be a non-negative number",
            ),
            (
                self.executor.slurm.poll_seconds.is_finite()
                    && (0.05..=86_400.0).contains(&self.executor.slurm.poll_seconds),
                "[executor.slurm] poll_seconds must be a number of seconds from 0.05 to 86400 (a day)",
            ),
            (
                self.suite.objects_meta.as_os_str().is_empty() || !self.suite.objects.as_os_str().is_empty(),
                "[suite] objects_meta names the metadata of an objects folder: set objects too",
            ),
            (
                self.generalist.plateau_test != PlateauTest::Slope
                    || self.generalist.plateau_window == 0
                    || self.generalist.plateau_window >= 3,
                "[generalist] plateau_window must be 0 (off) or at least 3 with plateau_test = \"slope\"",
            ),
        ];
        if let Some((_, msg)) = checks.iter().find(|(ok, _)| !ok) {
            bail!("{msg}");
        }
        self.finetune.dapg.validate().map_err(|e| anyhow::anyhow!("[finetune.dapg] {e}"))?;
        if self.suite.objects.as_os_str().is_empty() {
            // The generated suite's size is known now: check k against what the selection yields.
            let n = self.suite.size;
            let (most, _) = self.partition.selection.most(n);
            if most < self.partition.k {
                bail!(
                    "[partition] k = {} is more than the {most} variations selection = {} can give from [suite] size = {n}",
                    self.partition.k,
                    match self.partition.selection {
                        Selection::All => "\"all\"",
                        Selection::BelowMedian => "\"below-median\"",
                        Selection::LowerHalf => "\"lower-half\"",
                    }
                );
            }
        }
        self.arms()?;
        if self.experiment.seeds == 0 {
            bail!("[experiment] seeds must be at least 1");
        }
        Ok(())
    }
}

impl Settings for RunConfig {
    fn validate(&self) -> Result<()> {
        RunConfig::validate(self)
    }

    /// Before the Panda: the fingertip; before the slope test: the halves test; before suite
    /// version 2: version 1; without the key: rapier's mass matrix at every solver iteration.
    fn legacy(saved: &mut toml::Table) {
        legacy_task_agent(saved);
        legacy_plateau_test(saved);
        legacy_suite_version(saved);
        legacy_mass_matrix_per_step(saved);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gsl_partition::Method;

    /// A config's text without `key`'s line: what a gsl from before the key wrote.
    fn without_key(text: &str, key: &str) -> String {
        text.lines().filter(|l| !l.starts_with(&format!("{key} ="))).collect::<Vec<_>>().join("\n")
    }

    #[test]
    fn presets_round_trip_through_toml() {
        for p in [Preset::Quick, Preset::Paper] {
            let c = RunConfig::preset(p);
            let back = RunConfig::parse_over(RunConfig::default(), &c.to_toml()).unwrap();
            assert_eq!(back, c);
        }
    }

    #[test]
    fn agent_key_brings_that_agents_defaults_and_old_run_configs_mean_the_fingertip() {
        use gsl_env::faucet::task::{AgentKind, ObsMode};
        use gsl_env::panda::Controller;
        // A user's config without an agent: the base's (the paper preset: the Panda).
        let c = RunConfig::parse_over(RunConfig::default(), "[task]\nmax_steps = 100\n").unwrap();
        assert_eq!((c.task.agent, c.task.substeps, c.task.max_steps), (AgentKind::Panda, 25, 100));
        // Naming the fingertip switches every agent-dependent default, keys given still win.
        let c = RunConfig::parse_over(RunConfig::default(), "[task]\nagent = \"fingertip\"\nsubsteps = 7\n")
            .unwrap();
        assert_eq!(c.task.controller, Controller::PdEeDeltaPos);
        assert_eq!((c.task.obs, c.task.substeps), (ObsMode::Privileged, 7));
        // A run directory's config.toml written before the Panda task (no agent key): fingertip.
        let mut old = RunConfig::preset(Preset::Quick).to_toml();
        for key in ["agent", "obs", "controller", "object_yaw", "qpos_noise", "arm_colliders"] {
            old = without_key(&old, key);
        }
        let saved = RunConfig::parse_saved(&old).unwrap();
        assert_eq!(saved, RunConfig::preset(Preset::Quick));
        // An invalid combination or an unknown agent is an error naming the valid ones.
        let e = RunConfig::parse_over(RunConfig::default(), "[task]\ncontroller = \"pd_ee_delta_pos\"\n")
            .unwrap_err();
        assert!(format!("{e:#}").contains("valid: pd_ee_delta_pose, pd_joint_delta_pos"), "{e:#}");
        let e = RunConfig::parse_over(RunConfig::default(), "[task]\nagent = \"ur5\"\n").unwrap_err();
        assert!(format!("{e:#}").contains("panda") && format!("{e:#}").contains("fingertip"), "{e:#}");
    }

    #[test]
    fn the_paper_preset_stops_by_slope_and_old_run_configs_by_halves() {
        let paper = RunConfig::preset(Preset::Paper);
        assert_eq!(paper.generalist.plateau_test, PlateauTest::Slope);
        // A run directory's config.toml from before the slope test: the halves test it ran with.
        let old = without_key(&paper.to_toml(), "plateau_test");
        assert_eq!(RunConfig::parse_saved(&old).unwrap().generalist.plateau_test, PlateauTest::Halves);
        // A user's config without the key takes the preset's.
        let c = RunConfig::parse_over(paper.clone(), "[generalist]\nplateau_window = 10\n").unwrap();
        assert_eq!(c.generalist.plateau_test, PlateauTest::Slope);
        let e = RunConfig::parse_over(paper, "[generalist]\nplateau_window = 2\n").unwrap_err();
        assert!(format!("{e:#}").contains("plateau_window"), "{e:#}");
    }

    #[test]
    fn the_panda_builds_its_mass_matrix_once_per_step_and_old_run_configs_at_every_iteration() {
        let paper = RunConfig::preset(Preset::Paper);
        assert!(paper.task.mass_matrix_per_step);
        // Written, so a run made with it resumes with it.
        assert!(paper.to_toml().contains("mass_matrix_per_step = true"));
        assert_eq!(RunConfig::parse_saved(&paper.to_toml()).unwrap(), paper);
        // A run directory's config.toml from before (no key): rapier's schedule it ran with.
        let old = without_key(&paper.to_toml(), "mass_matrix_per_step");
        let saved = RunConfig::parse_saved(&old).unwrap();
        assert!(!saved.task.mass_matrix_per_step);
        assert_eq!(RunConfig { task: paper.task.clone(), ..saved.clone() }, paper);
        // Written again, it says so.
        assert_eq!(RunConfig::parse_saved(&saved.to_toml()).unwrap(), saved);
        // A user's config without the key takes the agent's default; the fingertip keeps rapier's.
        let c = RunConfig::parse_over(paper.clone(), "[task]\nmax_steps = 100\n").unwrap();
        assert!(c.task.mass_matrix_per_step);
        let quick = RunConfig::preset(Preset::Quick);
        assert!(!quick.task.mass_matrix_per_step && quick.to_toml().contains("mass_matrix_per_step = false"));
        assert_eq!(RunConfig::parse_saved(&quick.to_toml()).unwrap(), quick);
        let c = RunConfig::parse_over(paper, "[task]\nagent = \"fingertip\"\n").unwrap();
        assert!(!c.task.mass_matrix_per_step);
    }

    #[test]
    fn out_of_range_values_from_the_hostile_round_are_named() {
        for (toml, key) in [
            ("[executor.slurm]\npoll_seconds = inf\n", "poll_seconds"),
            ("[executor.slurm]\npoll_seconds = 0.0\n", "poll_seconds"),
            ("[suite]\nobjects_meta = \"meta.json\"\n", "objects_meta"),
            ("[ppo]\ninit_log_std = 100.0\n", "init_log_std"),
            ("[task]\neffector_start = [1e30, 0.0, 0.0]\n", "effector_start"),
            ("[task]\nxy_noise = 1e30\n", "xy_noise"),
            ("[task]\nyaw_noise = 7.0\n", "yaw_noise"),
        ] {
            let e = RunConfig::parse_over(RunConfig::default(), toml).unwrap_err();
            assert!(format!("{e:#}").contains(key), "{toml}: {e:#}");
        }
    }

    #[test]
    fn a_bad_line_is_shown_cut_not_echoed_whole() {
        let long = format!("seed = {}\n", "9".repeat(5_000_000));
        let e = format!("{:#}", parse_toml(&long).unwrap_err());
        assert!(e.contains("line 1") && e.len() < 1_000, "{} bytes", e.len());
    }

    #[test]
    fn unknown_keys_are_named() {
        let e = RunConfig::parse_over(RunConfig::default(), "[specialist]\nstep = 5\n").unwrap_err();
        assert!(format!("{e:#}").contains("unknown field `step`"), "{e:#}");
        let e = RunConfig::parse_over(RunConfig::default(), "sed = 1\n").unwrap_err();
        assert!(format!("{e:#}").contains("unknown field `sed`"), "{e:#}");
        let e =
            RunConfig::parse_over(RunConfig::default(), "[partition]\nmethod = \"spectral\"\n").unwrap_err();
        assert!(format!("{e:#}").contains("spectral"), "{e:#}");
    }

    #[test]
    fn keys_override_the_base_and_the_rest_stays() {
        let c = RunConfig::parse_over(RunConfig::preset(Preset::Quick), "[partition]\nk = 2\n").unwrap();
        assert_eq!(c.partition.k, 2);
        assert_eq!(c.suite.size, 20);
    }

    #[test]
    fn arms_parse_and_bad_ones_are_named() {
        let a: Arm = "balanced-greedy-4".parse().unwrap();
        assert_eq!(a, Arm::Partition { method: Method::BalancedGreedy, k: 4 });
        for name in [
            "balanced-greedy-4",
            "random-8",
            "shape-hist-4",
            "oracle-4",
            "continued-selected-4",
            "continued-all-8",
        ] {
            assert_eq!(name.parse::<Arm>().unwrap().to_string(), name);
        }
        assert_eq!("continued-all-8".parse::<Arm>().unwrap(), Arm::Continued { scope: Scope::All, k: 8 });
        for bad in ["random", "spectral-4", "kmeans-0", "kmeans-x", "oracle-", "continued-4"] {
            let e =
                RunConfig::parse_over(RunConfig::default(), &format!("[experiment]\narms = [\"{bad}\"]\n"))
                    .unwrap_err();
            assert!(format!("{e:#}").contains(bad), "{e:#}");
        }
        for (text, needle) in [
            ("arms = [\"random-4\", \"random-4\"]", "arms: arm 'random-4' is listed twice"),
            ("finetune_arms = [\"oracle\"]", "finetune_arms: arm 'oracle'"),
            ("finetune_control = [\"random-x\"]", "finetune_control: arm 'random-x'"),
        ] {
            let e =
                RunConfig::parse_over(RunConfig::default(), &format!("[experiment]\n{text}\n")).unwrap_err();
            assert!(format!("{e:#}").contains(needle), "{e:#}");
        }
        // A config written before one_seed_arms: its arms run for every seed, the default
        // one-seed arms it also lists do too.
        let c = RunConfig::parse_over(
            RunConfig::default(),
            "[experiment]\narms = [\"random-4\", \"random-6\"]\nseeds = 2\n",
        )
        .unwrap();
        let arms = c.arms().unwrap();
        assert_eq!(arms[1], (Arm::Partition { method: Method::Random, k: 6 }, 2));
        assert!(arms.contains(&(Arm::Oracle { k: 4 }, 1)));
    }
}
