//! Config files as TOML tables laid over defaults: reading (capped), parsing with the line
//! shown, merging, the legacy keys of old run directories, and the one writer of config text.
//! `gsl run`'s `RunConfig` and `gsl train`'s `TrainConfig` are both [`Settings`], loaded by
//! the one loader here ([`load_settings`], [`settings_over`], [`parse_saved`]).

use anyhow::{Context, Result};
use gsl_env::faucet::TaskConfig;
use serde::Serialize;
use std::path::Path;

/// Largest config file read: a resolved config is about 4 KiB; 16 MiB leaves room for any
/// hand-written list of arms, and keeps `--config /dev/zero` from filling memory.
pub const MAX_CONFIG_BYTES: u64 = 16 << 20;

/// A TOML file as a table; an error names the file (and the line, see [`parse_toml`]).
pub fn read_toml(path: &Path) -> Result<toml::Table> {
    let text = gsl_io::read_text_capped(path, MAX_CONFIG_BYTES)
        .with_context(|| format!("cannot read config {}", path.display()))?;
    parse_toml(&text).with_context(|| path.display().to_string())
}

/// A config root: what a TOML file, the command line's flags and a run directory's saved
/// `config.toml` become (`gsl run`'s `RunConfig`, `gsl train`'s `TrainConfig`).
pub trait Settings: Serialize + serde::de::DeserializeOwned {
    /// Every check of the values, once the layers are merged: the one place they are checked.
    fn validate(&self) -> Result<()>;
    /// Fills in, as they were meant, the keys an older gsl's saved config lacks.
    fn legacy(saved: &mut toml::Table);
}

/// `user`'s keys over `base`, validated.
pub fn settings_over<T: Settings>(base: &T, user: toml::Table) -> Result<T> {
    let cfg = layered(base, user)?;
    cfg.validate()?;
    Ok(cfg)
}

/// A TOML file's keys (if a file is given), then the flags' (`flags`, a table like the file's)
/// over them, then both over `base`, validated; an error names the file (or "flags").
pub fn load_settings<T: Settings>(base: &T, path: Option<&Path>, flags: toml::Table) -> Result<T> {
    let mut user = match path {
        Some(path) => read_toml(path)?,
        None => toml::Table::new(),
    };
    merge_toml(&mut user, flags);
    let what = path.map_or("flags".to_string(), |p| p.display().to_string());
    settings_over(base, user).with_context(|| what)
}

/// A run or training directory's saved `config.toml` over `base`, with the keys older versions
/// left out filled in ([`Settings::legacy`]).
pub fn parse_saved<T: Settings>(base: &T, text: &str) -> Result<T> {
    let mut user = parse_toml(text)?;
    T::legacy(&mut user);
    settings_over(base, user)
}

/// `user`'s keys over `base` (see [`merge_user`]), read back as a `T`: the one way a config
/// file, a run directory's `config.toml` and the command line's flags become settings. An
/// unknown key or a wrong type is an error naming it (the types deny unknown fields).
pub fn layered<T: Serialize + serde::de::DeserializeOwned>(base: &T, user: toml::Table) -> Result<T> {
    let mut table = toml::Table::try_from(base).expect("settings serialise to TOML");
    merge_user(&mut table, user);
    toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| anyhow::anyhow!("{}", e.message()))
}

/// A TOML document as a table; an error says the line and shows it (the parser's own message
/// does not name the key: "number too large to fit in target type").
pub fn parse_toml(text: &str) -> Result<toml::Table> {
    toml::from_str(text).map_err(|e: toml::de::Error| {
        let at = e.span().map(|s| s.start.min(text.len()));
        match at {
            Some(at) => {
                let line = text[..at].matches('\n').count() + 1;
                let whole = text.lines().nth(line - 1).unwrap_or("").trim();
                // A line is shown, not echoed: at most 80 characters of it.
                let shown: String = match whole.char_indices().nth(80) {
                    Some((cut, _)) => format!("{}…", &whole[..cut]),
                    None => whole.to_string(),
                };
                anyhow::anyhow!("not valid TOML: line {line} (`{shown}`): {}", e.message())
            }
            None => anyhow::anyhow!("not valid TOML: {}", e.message()),
        }
    })
}

/// Puts a user's config over `base`: a `[task] agent` in `user` first resets `base`'s task to
/// that agent's defaults (the fingertip and the Panda differ in controller, observation,
/// substeps), then `user`'s keys go over, table by table.
pub fn merge_user(base: &mut toml::Table, user: toml::Table) {
    let agent = user.get("task").and_then(|t| t.get("agent")).and_then(|a| a.as_str());
    let kind = agent.and_then(|a| gsl_env::faucet::task::AgentKind::ALL.into_iter().find(|k| k.name() == a));
    if let Some(kind) = kind {
        let defaults = toml::Table::try_from(TaskConfig::for_agent(kind)).expect("serialisable");
        base.insert("task".into(), toml::Value::Table(defaults));
        // The agent's suite too, unless the config names one.
        if let Some(toml::Value::Table(suite)) = base.get_mut("suite") {
            suite.insert("version".into(), toml::Value::Integer(kind.default_suite().number().into()));
        }
    }
    merge_toml(base, user);
}

/// A run directory's saved config: one whose `[task]` has no `agent` was written before the Panda
/// task existed and means the fingertip task it was made with.
pub fn legacy_task_agent(saved: &mut toml::Table) {
    let task = saved.entry("task").or_insert_with(|| toml::Value::Table(Default::default()));
    if let toml::Value::Table(t) = task {
        if !t.contains_key("agent") {
            t.insert("agent".into(), toml::Value::String("fingertip".into()));
        }
    }
}

/// A run directory's saved config whose `[generalist]` has no `plateau_test` was made before the
/// slope test existed and stops by the halves test it was made with.
pub fn legacy_plateau_test(saved: &mut toml::Table) {
    if let Some(toml::Value::Table(g)) = saved.get_mut("generalist") {
        if !g.contains_key("plateau_test") {
            g.insert("plateau_test".into(), toml::Value::String("halves".into()));
        }
    }
}

/// A run directory's saved config whose `[suite]` has no `version` was made before version 2 and
/// ran on version 1.
pub fn legacy_suite_version(saved: &mut toml::Table) {
    if let Some(toml::Value::Table(suite)) = saved.get_mut("suite") {
        suite.entry("version").or_insert(toml::Value::Integer(1));
    }
}

/// A run or training directory's saved config whose `[task]` has no `mass_matrix_per_step` was
/// made before the key existed and ran with rapier's mass matrix at every solver iteration.
pub fn legacy_mass_matrix_per_step(saved: &mut toml::Table) {
    if let Some(toml::Value::Table(task)) = saved.get_mut("task") {
        task.entry("mass_matrix_per_step").or_insert(toml::Value::Boolean(false));
    }
}

/// Puts `user`'s keys over `base`, table by table (what every gsl config file does to its defaults).
pub fn merge_toml(base: &mut toml::Table, user: toml::Table) {
    for (k, v) in user {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) => merge_toml(b, u),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// A config as TOML text, every f32 value written as its shortest decimal (`gamma = 0.99`, not
/// the `0.9900000095367432` of the same f32 widened to f64). The one writer of config files
/// (`gsl run`, `gsl train`, `--print-config`); reading the text back gives the same config.
pub fn toml_text(config: &impl Serialize) -> String {
    fn shorten(v: &mut toml::Value) {
        match v {
            toml::Value::Float(f) => {
                let narrow = *f as f32;
                if f.is_finite() && f64::from(narrow) == *f {
                    if let Ok(short) = narrow.to_string().parse::<f64>() {
                        *f = short;
                    }
                }
            }
            toml::Value::Array(items) => items.iter_mut().for_each(shorten),
            toml::Value::Table(table) => table.iter_mut().for_each(|(_, v)| shorten(v)),
            _ => {}
        }
    }
    let mut value = toml::Value::try_from(config).expect("serialisable");
    shorten(&mut value);
    toml::to_string_pretty(&value).expect("serialisable")
}
