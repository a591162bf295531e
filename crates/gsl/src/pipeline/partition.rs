//! Stage 3, the partition: the variations to specialise on (Table 1's lower part), their
//! features (point clouds through the encoder, or a features file) and the k groups.

use super::config::{GroupsFrom, Selection};
use super::layout::{self, Phase, PARTITION_FILE};
use super::records::{read_checked, EvalTable, PartitionRecord};
use super::run::Run;
use crate::feature_file::{ids_csv_bytes, ids_sidecar, npy_bytes};
use crate::features::{compute as compute_features, object_surface, Geometry};
use crate::fsio::{write_atomic, write_json};
use crate::training::VariationEval;
use anyhow::{bail, Context, Result};
use gsl_partition::{PartitionConfig, Points};

impl Run {
    /// The variations a specialist is trained for.
    pub fn select(&self, table: &EvalTable) -> Vec<usize> {
        match self.cfg.partition.selection {
            Selection::All => table.rows.iter().map(|r| r.variation).collect(),
            Selection::BelowMedian => table
                .rows
                .iter()
                .filter(|r| r.success_rate < table.stats.median)
                .map(|r| r.variation)
                .collect(),
            Selection::LowerHalf => lower_half(&table.rows, self.cfg.eval.mode),
        }
    }

    /// The finished partition phase's record, checked against this run's suite and k: the one
    /// reader of `partition.json` for every stage after it.
    pub fn saved_partition(&self) -> Result<PartitionRecord> {
        let (n, k) = (self.suite.len(), self.cfg.partition.k);
        read_checked(&self.phase_dir(Phase::Partition).join(PARTITION_FILE), |p: &PartitionRecord| {
            p.check(Some(n), k)
        })
    }

    pub fn partition(&self, table: &EvalTable) -> Result<PartitionRecord> {
        let name = Phase::Partition;
        let dir = self.phase_dir(name);
        if self.is_done(name) {
            return self.saved_partition();
        }
        let p = &self.cfg.partition;
        let selected = self.select(table);
        if selected.len() < p.k {
            bail!(
                "{} variations are below the generalist's median success ({:.1}%), fewer than k = {} specialists; lower [partition] k or use selection = \"all\"",
                selected.len(),
                100.0 * table.stats.median,
                p.k
            );
        }
        self.progress.say(&format!(
            "partition: {} variations {}, {} features, {} into {}",
            selected.len(),
            match p.selection {
                Selection::BelowMedian => "below the median",
                Selection::LowerHalf => "in the lower half",
                Selection::All => "(all)",
            },
            p.encoder.display_name(),
            p.method,
            p.k
        ));
        let ids: Vec<String> = selected.iter().map(|&v| self.suite.variations[v].id.clone()).collect();
        if p.groups == GroupsFrom::Families {
            return self.family_partition(table, selected, ids);
        }
        let (feats, source) = if p.features.as_os_str().is_empty() {
            (self.encode(&selected)?, format!("{:?}", p.encoder).to_lowercase())
        } else {
            (
                crate::feature_file::rows_for(&p.features, &ids).context("[partition] features")?,
                p.features.display().to_string(),
            )
        };
        let (n, d) = (feats.len(), feats[0].len());
        let flat: Vec<f64> = feats.concat();
        std::fs::create_dir_all(&dir)?;
        let npy = dir.join(layout::FEATURES_NPY);
        write_atomic(&npy, &npy_bytes(n, d, &flat)?)?;
        write_atomic(&ids_sidecar(&npy), &ids_csv_bytes(&ids))?;
        let points = Points::new(n, d, flat).context("features")?;
        if p.pca_dims > d.min(n) {
            // PCA cannot keep more components than there are features or rows.
            self.progress.say(&format!(
                "partition: pca_dims = {} is more than the {n} x {d} features allow; keeping {}",
                p.pca_dims,
                d.min(n)
            ));
        }
        let pcfg = PartitionConfig {
            method: p.method,
            k: p.k,
            seed: gsl_seed::stream(self.cfg.seed, "partition"),
            normalize: p.normalize,
            pca_dims: (p.pca_dims > 0).then_some(p.pca_dims.min(d).min(n)),
            n_init: p.n_init,
        };
        let out = gsl_partition::partition(&points, &pcfg).context("partition")?;
        let labels = out.partition.labels.clone();
        let groups = (0..p.k)
            .map(|g| selected.iter().zip(&labels).filter(|(_, &l)| l == g).map(|(&v, _)| v).collect())
            .collect();
        let record = PartitionRecord {
            features: source,
            median: table.stats.median,
            selected_ids: ids,
            selected,
            method: p.method.to_string(),
            k: p.k,
            labels,
            groups,
            cost: out.partition.cost,
            reduced: (0..out.reduced.n()).map(|i| out.reduced.row(i).to_vec()).collect(),
            explained_variance_ratio: out.explained_variance_ratio,
        };
        write_json(&dir.join(PARTITION_FILE), &record)?;
        self.mark_done(name)?;
        Ok(record)
    }

    /// The oracle: the selected variations' generator families, merged or split to k groups.
    fn family_partition(
        &self,
        table: &EvalTable,
        selected: Vec<usize>,
        ids: Vec<String>,
    ) -> Result<PartitionRecord> {
        let k = self.cfg.partition.k;
        let classes: Vec<usize> = selected
            .iter()
            .map(|&v| {
                let var = &self.suite.variations[v];
                var.info.as_ref().map(|i| i.family as usize).with_context(|| {
                    format!(
                        "[partition] groups = \"families\" needs the generator's family labels: {} has none (objects loaded from a folder carry no family)",
                        var.id
                    )
                })
            })
            .collect::<Result<_>>()?;
        let labels = gsl_partition::classes::regroup(&classes, k).context("partition")?;
        let groups = (0..k)
            .map(|g| selected.iter().zip(&labels).filter(|(_, &l)| l == g).map(|(&v, _)| v).collect())
            .collect();
        let record = PartitionRecord {
            features: format!("families ({})", gsl_partition::classes::REGROUP_RULE),
            median: table.stats.median,
            selected_ids: ids,
            selected,
            method: "oracle".into(),
            k,
            labels,
            groups,
            cost: 0.0,
            reduced: Vec::new(),
            explained_variance_ratio: None,
        };
        std::fs::create_dir_all(self.phase_dir(Phase::Partition))?;
        write_json(&self.phase_dir(Phase::Partition).join(PARTITION_FILE), &record)?;
        self.mark_done(Phase::Partition)?;
        Ok(record)
    }

    /// Encoder features of some variations' surface point clouds.
    fn encode(&self, variations: &[usize]) -> Result<Vec<Vec<f64>>> {
        let p = &self.cfg.partition;
        let objects: Vec<(String, Geometry)> = variations
            .iter()
            .map(|&v| {
                let var = &self.suite.variations[v];
                (var.id.clone(), Geometry::Surface(object_surface(&var.object)))
            })
            .collect();
        let feats = compute_features(
            &objects,
            p.encoder,
            None,
            p.points,
            gsl_seed::stream(self.cfg.seed, "features"),
        )?;
        Ok(feats.into_iter().map(|f| f.into_iter().map(f64::from).collect()).collect())
    }
}

/// The ⌊n/2⌋ variations of lowest success in `mode`, ties broken by the other mode's success,
/// then by suite order; ascending.
fn lower_half(rows: &[VariationEval], mode: crate::training::EvalMode) -> Vec<usize> {
    let other = |r: &VariationEval| {
        let m = if mode == crate::training::EvalMode::Deterministic { r.stochastic } else { r.deterministic };
        m.map_or(r.success_rate, |m| m.success_rate)
    };
    let mut sorted: Vec<&VariationEval> = rows.iter().collect();
    sorted.sort_by(|a, b| {
        a.success_rate
            .total_cmp(&b.success_rate)
            .then(other(a).total_cmp(&other(b)))
            .then(a.variation.cmp(&b.variation))
    });
    let mut picked: Vec<usize> = sorted[..rows.len() / 2].iter().map(|r| r.variation).collect();
    picked.sort_unstable();
    picked
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::training::{EvalMode, ModeEval};

    #[test]
    fn the_lower_half_breaks_ties_at_zero_by_the_other_mode() {
        // Six variations, four at 0% with the mean action: a strict below-median rule (median 0)
        // selects none; the lower half takes the three worst by sampled success.
        let rows = |mode: EvalMode| -> Vec<VariationEval> {
            let table = [(0.0, 0.5), (0.0, 0.1), (0.3, 0.0), (0.0, 0.1), (0.0, 0.9), (0.6, 0.6)];
            let eval = |v: usize, d: f64, s: f64| VariationEval {
                variation: v,
                id: format!("f{v}"),
                episodes: 10,
                success_rate: if mode == EvalMode::Deterministic { d } else { s },
                mean_return: 0.0,
                deterministic: Some(ModeEval { success_rate: d, mean_return: 0.0 }),
                stochastic: Some(ModeEval { success_rate: s, mean_return: 0.0 }),
            };
            table.iter().enumerate().map(|(v, &(d, s))| eval(v, d, s)).collect()
        };
        assert_eq!(lower_half(&rows(EvalMode::Deterministic), EvalMode::Deterministic), vec![0, 1, 3]);
        assert_eq!(lower_half(&rows(EvalMode::Stochastic), EvalMode::Stochastic), vec![1, 2, 3]);
    }
}
