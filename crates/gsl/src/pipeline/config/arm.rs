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
    /// The arms an `[experiment]` list names, in its order. The names were checked when the
    /// config loaded (`RunConfig::arms`), so none is dropped here; this is the one place a
    /// list is read back as arms.
    pub fn listed(names: &[String]) -> impl Iterator<Item = Arm> + '_ {
        names.iter().filter_map(|n| n.parse().ok())
    }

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

/// Suffix of an arm's phase-2 control in its name (the same fine-tune with the demo term off).
pub const CONTROL_SUFFIX: &str = ".ppo-finetune";

/// An arm as an experiment runs it: the arm itself, or its phase-2 control. Records, summaries
/// and tables carry this value; its name (the arm's, plus [`CONTROL_SUFFIX`] for the control)
/// appears only in files, folder names and markdown, and is what the JSON records hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct ArmRun {
    pub arm: Arm,
    pub control: bool,
}

impl ArmRun {
    /// The arm itself (not its control).
    pub fn of(arm: Arm) -> ArmRun {
        ArmRun { arm, control: false }
    }

    /// The arm's phase-2 control.
    pub fn control_of(arm: Arm) -> ArmRun {
        ArmRun { arm, control: true }
    }
}

impl std::str::FromStr for ArmRun {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> anyhow::Result<ArmRun> {
        match s.strip_suffix(CONTROL_SUFFIX) {
            Some(arm) => Ok(ArmRun::control_of(arm.parse()?)),
            None => Ok(ArmRun::of(s.parse()?)),
        }
    }
}

impl TryFrom<String> for ArmRun {
    type Error = anyhow::Error;
    fn try_from(s: String) -> anyhow::Result<ArmRun> {
        s.parse()
    }
}

impl From<ArmRun> for String {
    fn from(a: ArmRun) -> String {
        a.to_string()
    }
}

impl std::fmt::Display for ArmRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}{}", self.arm, if self.control { CONTROL_SUFFIX } else { "" })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arm_runs_round_trip_through_their_names() {
        for name in ["random-4", "balanced-greedy-8", "oracle-3", "continued-all-2", "kmeans-4.ppo-finetune"]
        {
            let a: ArmRun = name.parse().unwrap();
            assert_eq!(a.to_string(), name);
            assert_eq!(serde_json::to_string(&a).unwrap(), format!("\"{name}\""));
            assert_eq!(serde_json::from_str::<ArmRun>(&format!("\"{name}\"")).unwrap(), a);
        }
        assert!("kmeans-4.ppo-finetune".parse::<ArmRun>().unwrap().control);
        assert!(serde_json::from_str::<ArmRun>("\"random\"").is_err());
        assert!(".ppo-finetune".parse::<ArmRun>().is_err());
    }
}
