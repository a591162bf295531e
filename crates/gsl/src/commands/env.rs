//! `gsl env`: the TurnFaucet suite — list, inspect, export, roll out a policy.

use anyhow::{bail, Context, Result};
use gsl_env::faucet::expert::Expert;
use gsl_env::faucet::generator::{self, DEFAULT_SUITE_SEED, DEFAULT_SUITE_SIZE};
use gsl_env::faucet::task::AgentKind;
use gsl_env::faucet::{urdf, FaucetSuite, SuiteVersion, TaskConfig, TurnFaucet};
use gsl_env::Env;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Arc;

/// Which suite a command runs on: the built-in generator or a folder of objects.
#[derive(Debug, Clone, clap::Args)]
pub struct SuiteArgs {
    /// Object folders in the URDF layout (`DIR/<id>/mobility.urdf`) instead of the built-in suite.
    #[arg(long, value_name = "DIR", global = true)]
    pub objects: Option<PathBuf>,
    /// ManiSkill2-style metadata for --objects (e.g. its `info_faucet_train.json`): which
    /// objects, their scale, offset and switches.
    #[arg(long, value_name = "FILE", global = true, requires = "objects")]
    pub objects_meta: Option<PathBuf>,
    /// Number of generated faucets.
    #[arg(long, default_value_t = DEFAULT_SUITE_SIZE, global = true)]
    pub suite_size: usize,
    /// Seed of the generated suite.
    #[arg(long, default_value_t = DEFAULT_SUITE_SEED, global = true)]
    pub suite_seed: u64,
    /// Version of the generated suite (docs/suite-v2.md): 2 with the Panda, 1 with the
    /// fingertip unless given.
    #[arg(long, value_name = "1|2", global = true, value_parser = parse_suite_version)]
    pub suite_version: Option<SuiteVersion>,
}

fn parse_suite_version(s: &str) -> Result<SuiteVersion> {
    let n: u32 = s.parse().map_err(|_| anyhow::anyhow!("'{s}' is not a suite version (valid: 1, 2)"))?;
    Ok(SuiteVersion::try_from(n)?)
}

impl SuiteArgs {
    /// The suite these flags name, for `agent` (whose default version applies when none is given).
    pub fn load(&self, agent: AgentKind) -> Result<FaucetSuite> {
        self.load_or(agent.default_suite())
    }

    /// The suite these flags name; `version` unless `--suite-version` is given.
    pub fn load_or(&self, version: SuiteVersion) -> Result<FaucetSuite> {
        let version = self.suite_version.unwrap_or(version);
        match &self.objects {
            Some(dir) => {
                FaucetSuite::from_dir_with(dir, self.objects_meta.as_deref()).map_err(anyhow::Error::msg)
            }
            None => {
                if self.suite_size == 0 {
                    bail!("--suite-size must be at least 1");
                }
                FaucetSuite::procedural(version, self.suite_size, self.suite_seed).map_err(anyhow::Error::msg)
            }
        }
    }
}

/// The task's choices as flags (the same keys as a config's `[task]` table, which they override).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct TaskArgs {
    /// What turns the faucet: panda (ManiSkill2's TurnFaucet-v0, the default) or fingertip.
    #[arg(long, value_name = "AGENT", global = true)]
    pub agent: Option<String>,
    /// Observation: maniskill (ManiSkill2's state) or privileged (adds the expert's grasp point).
    #[arg(long, value_name = "OBS", global = true)]
    pub obs: Option<String>,
    /// Controller: pd_ee_delta_pose or pd_joint_delta_pos (Panda), pd_ee_delta_pos (fingertip).
    #[arg(long, value_name = "CONTROLLER", global = true)]
    pub controller: Option<String>,
    /// Any other `[task]` key, as KEY=VALUE with a TOML value (repeatable), e.g.
    /// `--task solver_iterations=1 --task reward='"sparse"'`; a bare word is a string.
    #[arg(long = "task", value_name = "KEY=VALUE", global = true)]
    pub set: Vec<String>,
}

impl TaskArgs {
    pub fn any(&self) -> bool {
        self.agent.is_some() || self.obs.is_some() || self.controller.is_some() || !self.set.is_empty()
    }

    /// The flags as a config table (`{task = {agent = .., ..}}`), only those given.
    pub fn overlay(&self) -> Result<toml::Table> {
        let mut task = toml::Table::new();
        for (k, v) in [("agent", &self.agent), ("obs", &self.obs), ("controller", &self.controller)] {
            if let Some(v) = v {
                task.insert(k.into(), toml::Value::String(v.clone()));
            }
        }
        for kv in &self.set {
            let (key, value) = kv
                .split_once('=')
                .map(|(k, v)| (k.trim(), v.trim()))
                .filter(|(k, _)| !k.is_empty())
                .ok_or_else(|| {
                    anyhow::anyhow!("--task {kv}: expected KEY=VALUE, e.g. solver_iterations=1")
                })?;
            // A TOML value (number, bool, quoted string, array), else the word as a string.
            let value = toml::from_str::<toml::Table>(&format!("v = {value}"))
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(value.to_string()));
            // Checked alone (every other key at its default) so that an error names this flag.
            let alone = toml::Table::from_iter([(key.to_string(), value.clone())]);
            toml::Value::Table(alone)
                .try_into::<TaskConfig>()
                .map_err(|e| anyhow::anyhow!("--task {kv}: {}", e.message()))?;
            task.insert(key.to_string(), value);
        }
        let mut t = toml::Table::new();
        if !task.is_empty() {
            t.insert("task".into(), toml::Value::Table(task));
        }
        Ok(t)
    }

    /// The task config the flags ask for, over `base`, validated.
    pub fn over(&self, base: &TaskConfig) -> Result<TaskConfig> {
        /// Just the `[task]` table of a config.
        #[derive(Serialize, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct TaskOnly {
            task: TaskConfig,
        }
        let layered = crate::pipeline::config::layered(&TaskOnly { task: base.clone() }, self.overlay()?);
        let task = layered.context("--agent/--obs/--controller/--task")?.task;
        task.validate().map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok(task)
    }
}

#[derive(Debug, clap::Args)]
pub struct EnvArgs {
    #[command(subcommand)]
    pub command: EnvCommand,
    #[command(flatten)]
    pub suite: SuiteArgs,
    #[command(flatten)]
    pub task: TaskArgs,
}

#[derive(Debug, clap::Subcommand)]
pub enum EnvCommand {
    /// One line per variation: id, family, number of handles, size.
    List {
        #[arg(long)]
        json: bool,
    },
    /// Everything recorded about one variation.
    Info {
        id: String,
        #[arg(long)]
        json: bool,
    },
    /// The task's spaces: observation names and size, action size and bounds, rates.
    Spec {
        #[arg(long)]
        json: bool,
    },
    /// Write every variation as URDF + OBJ (PartNet-Mobility layout) under DIR.
    Export {
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Write into --out even if it is not empty (files of the same name are replaced).
        #[arg(long)]
        force: bool,
    },
    /// A picture of one variation at the start of an episode (the robot at its rest pose).
    Render {
        id: String,
        /// PNG file to write.
        #[arg(long, value_name = "FILE.png")]
        out: PathBuf,
        #[arg(long, default_value_t = 512)]
        size: usize,
        #[arg(long, value_enum, default_value = "closeup")]
        camera: crate::video::CameraChoice,
        /// Episode seed (the object's pose noise, the arm's joint noise).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Replace --out if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Run a policy on one variation (or `all`) and report success rate, return and length.
    Rollout {
        /// A variation id, or `all` for every variation and a per-family summary.
        id: String,
        #[arg(long, default_value = "expert")]
        policy: RolloutPolicy,
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
        episodes: u64,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum RolloutPolicy {
    /// The privileged scripted controller.
    Expert,
    /// Uniform random actions.
    Random,
}

#[derive(Debug, Serialize)]
struct ListRow {
    id: String,
    family: Option<String>,
    num_handles: usize,
    size: Option<f32>,
    /// The switch joints' names.
    switches: Vec<String>,
}

#[derive(Debug, Serialize)]
pub struct RolloutReport {
    pub id: String,
    pub policy: String,
    pub episodes: u64,
    pub success_rate: f64,
    pub mean_return: f64,
    pub mean_length: f64,
}

pub fn find(suite: &FaucetSuite, id: &str) -> Result<usize> {
    suite.index_of(id).with_context(|| {
        let ids: Vec<&str> = suite.variations.iter().map(|v| v.id.as_str()).collect();
        let shown = if ids.len() > 6 {
            format!("{} … {}", ids[..3].join(", "), ids[ids.len() - 1])
        } else {
            ids.join(", ")
        };
        format!("unknown variation '{id}' (this suite has {}: {shown})", ids.len())
    })
}

/// Runs `episodes` seeded episodes of one variation.
pub fn rollout(
    suite: Arc<FaucetSuite>,
    task: &TaskConfig,
    variation: usize,
    policy: RolloutPolicy,
    episodes: u64,
    seed: u64,
) -> Result<RolloutReport> {
    let mut env = TurnFaucet::new(suite.clone(), task.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (mut successes, mut total_return, mut total_len) = (0u64, 0.0f64, 0u64);
    for e in 0..episodes {
        env.reset(gsl_seed::rollout_episode(seed, e), variation)?;
        let mut expert = Expert::default();
        loop {
            let action = match policy {
                RolloutPolicy::Expert => expert.act(&env),
                RolloutPolicy::Random => {
                    (0..env.action_dim()).map(|_| rng.random_range(-1.0f32..1.0)).collect()
                }
            };
            let s = env.step(&action)?;
            total_return += f64::from(s.reward);
            total_len += 1;
            // An evaluation (or demo) episode ends at its first success.
            if s.info.success || s.terminated || s.truncated {
                successes += u64::from(s.info.success);
                break;
            }
        }
    }
    let n = episodes.max(1) as f64;
    Ok(RolloutReport {
        id: suite.variations[variation].id.clone(),
        policy: format!("{policy:?}").to_lowercase(),
        episodes,
        success_rate: successes as f64 / n,
        mean_return: total_return / n,
        mean_length: total_len as f64 / n,
    })
}

pub fn run(args: &EnvArgs) -> Result<()> {
    let task = args.task.over(&TaskConfig::default())?;
    if let EnvCommand::Spec { json } = &args.command {
        return print_spec(&task, *json);
    }
    let suite = args.suite.load(task.agent)?;
    match &args.command {
        EnvCommand::Spec { .. } => unreachable!("answered before the suite is loaded"),
        EnvCommand::List { json } => {
            let rows: Vec<ListRow> = suite
                .variations
                .iter()
                .map(|v| ListRow {
                    id: v.id.clone(),
                    family: v.info.as_ref().map(|i| i.family.name().to_string()),
                    num_handles: v.handles.len(),
                    // Loaded objects: the largest side of the bounding box, as they are simulated.
                    size: Some(v.info.as_ref().map_or_else(|| generator::rest_extent(&v.object), |i| i.size)),
                    switches: v.object.switches.clone(),
                })
                .collect();
            if *json {
                outln!("{}", serde_json::to_string_pretty(&rows)?)?;
            } else {
                outln!("{:<14} {:<15} {:>7} {:>7}", "id", "family", "handles", "size_m")?;
                for r in rows {
                    let size = r.size.map_or("-".to_string(), |s| format!("{s:.3}"));
                    outln!(
                        "{:<14} {:<15} {:>7} {:>7}",
                        r.id,
                        r.family.as_deref().unwrap_or("-"),
                        r.num_handles,
                        size
                    )?;
                }
            }
        }
        EnvCommand::Render { id, out, size, camera, seed, force } => {
            crate::fsio::check_output_file(out, *force)?;
            let variation = find(&suite, id)?;
            let mut env = TurnFaucet::new(Arc::new(suite), task.clone());
            env.reset(*seed, variation)?;
            let cam = camera.camera(&env);
            let frame = crate::video::still(&env, &cam, *size, &crate::video::caption(&env, 0, None, false))?;
            crate::video::write(out, &[frame], 0)?;
            outln!("wrote {}", out.display())?;
        }
        EnvCommand::Info { id, json } => {
            let v = &suite.variations[find(&suite, id)?];
            let joints: Vec<serde_json::Value> = v
                .object
                .joints
                .iter()
                .map(|j| {
                    serde_json::json!({
                        "name": j.name, "kind": j.kind, "parent": j.parent, "child": j.child,
                        "axis": j.axis, "origin": j.origin, "damping": j.damping, "friction": j.friction,
                        "switch": v.object.switches.contains(&j.name),
                    })
                })
                .collect();
            let value = serde_json::json!({
                "id": v.id,
                "family": v.info.as_ref().map(|i| i.family),
                "num_handles": v.handles.len(),
                "size": v.info.as_ref().map(|i| i.size),
                "params": v.info.as_ref().map(|i| &i.params),
                "links": v.object.links.iter().map(|l| &l.name).collect::<Vec<_>>(),
                "joints": joints,
                "source": v.source,
            });
            if *json {
                outln!("{}", serde_json::to_string_pretty(&value)?)?;
            } else {
                outln!(
                    "{}  family {}  handles {}",
                    v.id,
                    value["family"].as_str().unwrap_or("-"),
                    v.handles.len()
                )?;
                if let Some(src) = &v.source {
                    let r = &src.report;
                    outln!("folder {}  ({})", src.folder.display(), r.urdf)?;
                    outln!(
                        "scale {:.4} ({}), raised {:.3} m; size {:.3} m",
                        src.scale,
                        src.scale_from,
                        src.lift,
                        generator::rest_extent(&v.object)
                    )?;
                    outln!("switches from {}: {}", r.switches_from, v.object.switches.join(", "))?;
                    if !r.prismatic_switches.is_empty() {
                        outln!(
                            "sliding switches left out (not turnable): {}",
                            r.prismatic_switches.join(", ")
                        )?;
                    }
                    outln!("meshes: {} files, {} vertices", r.mesh_files, r.mesh_vertices)?;
                }
                if let Some(info) = &v.info {
                    outln!("size {:.3} m", info.size)?;
                    for (k, val) in &info.params {
                        outln!("  {k:<28} {val:.4}")?;
                    }
                }
                for j in &v.object.joints {
                    let sw = if v.object.switches.contains(&j.name) { " (switch)" } else { "" };
                    let range = match j.kind {
                        gsl_env::faucet::JointKind::Revolute { lower, upper }
                        | gsl_env::faucet::JointKind::Prismatic { lower, upper } => {
                            format!(" [{lower:.3}, {upper:.3}]")
                        }
                        _ => String::new(),
                    };
                    outln!(
                        "joint {}{sw}: {}{range} {} -> {} axis {:?} damping {:.4} friction {:.4}",
                        j.name,
                        j.kind.name(),
                        j.parent,
                        j.child,
                        j.axis,
                        j.damping,
                        j.friction
                    )?;
                }
            }
        }
        EnvCommand::Export { out, force } => {
            crate::fsio::check_output_dir(out, *force, args.suite.objects.as_deref())?;
            std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
            for v in &suite.variations {
                let folder = urdf::export(&v.object, out)
                    .with_context(|| format!("cannot write under {}", out.display()))?;
                if let Some(info) = &v.info {
                    crate::fsio::write_atomic(
                        &folder.join(urdf::INFO_FILE),
                        serde_json::to_string_pretty(info)?.as_bytes(),
                    )?;
                }
            }
            outln!("wrote {} objects to {}", suite.len(), out.display())?;
        }
        EnvCommand::Rollout { id, policy, episodes, seed, json } if id == "all" => {
            let suite = Arc::new(suite);
            // One variation per core (each report is a function of its own seeds).
            let reports: Vec<RolloutReport> = (0..suite.len())
                .into_par_iter()
                .map(|v| rollout(suite.clone(), &task, v, *policy, *episodes, *seed))
                .collect::<Result<_>>()?;
            let mut families: std::collections::BTreeMap<String, (f64, usize)> = Default::default();
            for (v, r) in suite.variations.iter().zip(&reports) {
                let fam = v.info.as_ref().map_or("-".to_string(), |i| i.family.name().to_string());
                let e = families.entry(fam).or_default();
                e.0 += r.success_rate;
                e.1 += 1;
            }
            let summary: std::collections::BTreeMap<&String, f64> =
                families.iter().map(|(f, (s, n))| (f, s / *n as f64)).collect();
            if *json {
                outln!(
                    "{}",
                    serde_json::to_string_pretty(
                        &serde_json::json!({"variations": reports, "family_success_rate": summary})
                    )?
                )?;
            } else {
                for r in &reports {
                    outln!(
                        "{:<14} success {:>5.1}%  return {:>7.3}  length {:>5.1}",
                        r.id,
                        100.0 * r.success_rate,
                        r.mean_return,
                        r.mean_length
                    )?;
                }
                for (f, s) in summary {
                    outln!("family {f:<15} success {:>5.1}%", 100.0 * s)?;
                }
                let worst = reports.iter().map(|r| r.success_rate).fold(1.0, f64::min);
                outln!("lowest per-variation success: {:.1}%", 100.0 * worst)?;
            }
        }
        EnvCommand::Rollout { id, policy, episodes, seed, json } => {
            let v = find(&suite, id)?;
            let report = rollout(Arc::new(suite), &task, v, *policy, *episodes, *seed)?;
            if *json {
                outln!("{}", serde_json::to_string_pretty(&report)?)?;
            } else {
                outln!(
                    "{} {}: success {:.1}% over {} episodes, mean return {:.3}, mean length {:.1}",
                    report.id,
                    report.policy,
                    100.0 * report.success_rate,
                    report.episodes,
                    report.mean_return,
                    report.mean_length
                )?;
            }
        }
    }
    Ok(())
}

/// `gsl env spec`: what a policy for this task sees and does.
fn print_spec(task: &TaskConfig, json: bool) -> Result<()> {
    let obs = task.obs_names();
    let actions = task.controller.action_names();
    let value = task.spec();
    if json {
        outln!("{}", serde_json::to_string_pretty(&value)?)?;
    } else {
        outln!(
            "agent {}  obs {}  controller {}",
            task.agent.name(),
            task.obs.name(),
            task.controller.name()
        )?;
        outln!("observation: {} floats: {}", obs.len(), obs.join(" "))?;
        outln!("action: {} in [-1, 1]: {}", actions.len(), actions.join(" "))?;
        outln!(
            "control {} Hz, physics {} Hz ({} substeps), {} steps per episode",
            task.control_hz,
            task.physics_hz(),
            task.substeps,
            task.max_steps
        )?;
    }
    Ok(())
}
