//! What a report shows, read from a run directory: the config, each phase's state and the
//! result files that are there and intact.

use crate::pipeline::config::RunConfig;
use crate::pipeline::layout::{
    self, Phase, CONFIG_FILE, DEMOS_JSON, DONE_FILE, PARTITION_FILE, RESULT_FILE, TABLE_FILE,
};
use crate::pipeline::{phases, DemoRecord, EvalTable, PartitionRecord, SpecialistRecord};
use crate::training::curve;
use anyhow::{bail, Context, Result};
use std::path::Path;

/// A result file if it is there and intact (checksum verified); a report shows what it can.
fn read<T: for<'de> serde::Deserialize<'de>>(path: &Path) -> Option<T> {
    crate::fsio::read_json(path).ok()
}

/// Everything a report shows, read from the run directory.
pub struct RunView {
    pub cfg: RunConfig,
    pub phases: Vec<(Phase, PhaseState)>,
    pub eval: Option<EvalTable>,
    pub partition: Option<PartitionRecord>,
    pub specialists: Vec<Option<SpecialistRecord>>,
    pub demos: Option<Vec<DemoRecord>>,
    pub final_eval: Option<EvalTable>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum PhaseState {
    Done,
    /// Started: environment steps so far (training phases).
    Running(Option<u64>),
    Pending,
}

impl RunView {
    pub fn read(dir: &Path) -> Result<RunView> {
        let cfg_path = dir.join(CONFIG_FILE);
        if !cfg_path.exists() {
            bail!("{}: not a run directory (no {CONFIG_FILE})", dir.display());
        }
        let text = std::fs::read_to_string(&cfg_path)
            .with_context(|| format!("cannot read {}", cfg_path.display()))?;
        let cfg = RunConfig::parse_saved(&text).with_context(|| cfg_path.display().to_string())?;
        // The generated suite's size is in the config; a folder's is known once loaded.
        let n = cfg.suite.objects.as_os_str().is_empty().then_some(cfg.suite.size);
        let phase = |n: Phase| layout::phase_dir(dir, n);
        let phases = phases(cfg.partition.k)
            .into_iter()
            .map(|n| {
                let p = phase(n);
                let state = if p.join(DONE_FILE).exists() {
                    PhaseState::Done
                } else if p.exists() {
                    PhaseState::Running(curve(&p.join(layout::METRICS_FILE)).last().map(|c| c.0))
                } else {
                    PhaseState::Pending
                };
                (n, state)
            })
            .collect();
        Ok(RunView {
            phases,
            // Damaged result files are left out of the report (the run itself refuses them).
            eval: read::<EvalTable>(&phase(Phase::Eval).join(TABLE_FILE)).filter(|t| t.check(n).is_ok()),
            partition: read::<PartitionRecord>(&phase(Phase::Partition).join(PARTITION_FILE))
                .filter(|p| p.check(n, cfg.partition.k).is_ok()),
            specialists: (0..cfg.partition.k)
                .map(|i| read(&phase(Phase::Specialist(i)).join(RESULT_FILE)))
                .collect(),
            demos: read::<crate::pipeline::DemoProvenance>(&phase(Phase::Demos).join(DEMOS_JSON))
                .map(|d| d.variations),
            final_eval: read::<EvalTable>(&phase(Phase::FinalEval).join(TABLE_FILE))
                .filter(|t| t.check(n).is_ok()),
            cfg,
        })
    }
}
