//! Stages 5–6: the demonstrations (successful episodes of each variation's specialist, or of
//! the generalist) and the PPO+DAPG fine-tune of the generalist on all variations.

use super::layout::{Phase, DEMOS_FILE, DEMOS_JSON};
use super::records::{DemoProvenance, DemoRecord, PartitionRecord};
use super::run::Run;
use crate::fsio::write_json;
use crate::training::Demos;
use anyhow::{bail, Result};
use gsl_env::faucet::TurnFaucet;
use gsl_rl::dapg::{collect_successes, DemoSet};
use rayon::prelude::*;

impl Run {
    /// Demos of every variation from its specialist, or from the generalist where none.
    pub fn demos(&self, part: &PartitionRecord) -> Result<DemoSet> {
        let mut sources = vec![Phase::Generalist; self.suite.len()];
        for (i, g) in part.groups.iter().enumerate() {
            for &v in g {
                sources[v] = Phase::Specialist(i);
            }
        }
        self.demos_from(sources)
    }

    /// Demos of variation v from the policy of phase `sources[v]`.
    pub(super) fn demos_from(&self, sources: Vec<Phase>) -> Result<DemoSet> {
        let name = Phase::Demos;
        let dir = self.phase_dir(name);
        if self.is_done(name) {
            return Ok(DemoSet::load(&dir.join(DEMOS_FILE))?);
        }
        let mut agents = std::collections::BTreeMap::new();
        for s in &sources {
            if !agents.contains_key(s) {
                agents.insert(*s, self.load_agent(*s)?);
            }
        }
        let d = &self.cfg.demos;
        let seed = gsl_seed::stream(self.cfg.seed, "demos");
        self.progress.say(&format!("demos: up to {} successful episodes per variation", d.per_variation));
        let sets: Vec<DemoSet> = (0..self.suite.len())
            .into_par_iter()
            .map(|v| {
                let agent = &agents[&sources[v]];
                let mut env = TurnFaucet::new(self.suite.clone(), self.cfg.task.clone());
                let vseed = gsl_seed::derive(seed, "demo-variation", v as u64);
                collect_successes(&mut env, v, d.per_variation, d.max_episodes, vseed, |_, obs, _| {
                    agent.act_deterministic(obs)
                })
            })
            .collect::<Result<_, _>>()?;
        let probe = TurnFaucet::new(self.suite.clone(), self.cfg.task.clone());
        let mut all = DemoSet {
            obs_dim: gsl_env::Env::obs_dim(&probe),
            act_dim: gsl_env::Env::action_dim(&probe),
            ..Default::default()
        };
        let mut records = Vec::new();
        for (v, s) in sets.iter().enumerate() {
            all.extend(s);
            records.push(DemoRecord {
                variation: v,
                id: self.suite.variations[v].id.clone(),
                source: sources[v].name(),
                episodes: s.num_episodes(),
                samples: s.len(),
                mode: Some(crate::training::EvalMode::Deterministic),
            });
        }
        if all.is_empty() {
            bail!(
                "demos: no policy succeeded on any variation in {} episodes each; nothing to fine-tune from (train longer or raise [demos] max_episodes)",
                d.max_episodes
            );
        }
        std::fs::create_dir_all(&dir)?;
        all.save(&dir.join(DEMOS_FILE))?;
        write_json(&dir.join(DEMOS_JSON), &DemoProvenance { variations: records })?;
        self.mark_done(name)?;
        Ok(all)
    }

    pub fn finetune(&self, demos: &DemoSet) -> Result<()> {
        let gen = self.load_agent(Phase::Generalist)?;
        let f = &self.cfg.finetune;
        let d = Demos { set: demos, dapg: &f.dapg };
        self.train_phase(Phase::Finetune, self.all_variations(), f.steps, Some(&gen), Some(d), None, true)
    }
}
