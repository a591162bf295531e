//! An experiment's arms, as named in `[experiment] arms`.

use gsl_partition::Method;

/// Which variations the continued generalist trains on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    Selected,
    All,
}

/// One arm of an experiment, named as in `[experiment] arms`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arm {
    /// `<method>-<k>` (random, kmeans, balanced-greedy, balanced-optimal): k specialists on a
    /// partition of the selected variations' `[partition] encoder` features.
    Partition { method: Method, k: usize },
    /// `shape-hist-<k>`: balanced-greedy on the non-learned shape descriptor.
    ShapeHist { k: usize },
    /// `oracle-<k>`: groups from the generator's true families, merged or split to k.
    Oracle { k: usize },
    /// `continued-selected-<k>` / `continued-all-<k>`: no specialists; the generalist trains on
    /// for k × `[specialist] steps` on the selected (or all) variations.
    Continued { scope: Scope, k: usize },
}

impl Arm {
    /// Specialists (or the continued generalist's budget in specialists).
    pub fn k(&self) -> usize {
        match *self {
            Arm::Partition { k, .. }
            | Arm::ShapeHist { k }
            | Arm::Oracle { k }
            | Arm::Continued { k, .. } => k,
        }
    }
}

impl std::str::FromStr for Arm {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> anyhow::Result<Arm> {
        let bad = || {
            format!(
                "arm '{s}': expected <method>-<k> (random, kmeans, balanced-greedy, balanced-optimal), shape-hist-<k>, oracle-<k>, continued-selected-<k> or continued-all-<k>"
            )
        };
        let (m, k) = s.rsplit_once('-').ok_or_else(|| anyhow::anyhow!(bad()))?;
        let k: usize = k.parse().map_err(|_| anyhow::anyhow!(bad()))?;
        if k == 0 {
            anyhow::bail!("arm '{s}': k must be at least 1");
        }
        Ok(match m {
            "shape-hist" => Arm::ShapeHist { k },
            "oracle" => Arm::Oracle { k },
            "continued-selected" => Arm::Continued { scope: Scope::Selected, k },
            "continued-all" => Arm::Continued { scope: Scope::All, k },
            _ => Arm::Partition {
                method: m
                    .parse()
                    .map_err(|e: gsl_partition::PartitionError| anyhow::anyhow!("{}: {e}", bad()))?,
                k,
            },
        })
    }
}

impl std::fmt::Display for Arm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Arm::Partition { method, k } => write!(f, "{method}-{k}"),
            Arm::ShapeHist { k } => write!(f, "shape-hist-{k}"),
            Arm::Oracle { k } => write!(f, "oracle-{k}"),
            Arm::Continued { scope: Scope::Selected, k } => write!(f, "continued-selected-{k}"),
            Arm::Continued { scope: Scope::All, k } => write!(f, "continued-all-{k}"),
        }
    }
}
