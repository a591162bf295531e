//! `report.md` and its plots for a run directory, finished or still running: whatever phases
//! have written is reported, the rest is listed as pending.

use crate::fsio::write_atomic;
use crate::percent::percent as pct;
use crate::pipeline::layout::{self, Phase};
use crate::pipeline::SuccessStats;
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

pub mod plots;
mod view;

/// One point of a learning curve: (steps, training success rate, mean return).
pub use crate::training::{curve, CurvePoint};
pub use view::{PhaseState, RunView};

fn stats_row(name: &str, s: &SuccessStats) -> String {
    format!(
        "| {name} | {} | {} | {} | {} | {} | {} | {} |\n",
        s.count,
        pct(s.mean),
        pct(s.median),
        pct(s.max),
        pct(s.min),
        pct(s.upper_quartile),
        pct(s.lower_quartile)
    )
}

/// Writes `report.md` and the PNG plots into `dir`; returns the report's text.
pub fn write(dir: &Path) -> Result<String> {
    let view = RunView::read(dir)?;
    let plots = plots::draw_all(dir, &view)?;
    let episodes = episode_gifs(dir, &view)?;
    let mut md = markdown(&view, &plots);
    if !episodes.is_empty() {
        md.push_str(&episodes_markdown(&episodes, view.cfg.eval.mode));
    }
    write_atomic(&dir.join(layout::REPORT_FILE), md.as_bytes())?;
    Ok(md)
}

/// One group's episode pictures: the faucet, then the GIF files of the generalist's and the
/// specialist's episode on it (None where that policy is not trained yet).
pub struct GroupEpisodes {
    pub group: usize,
    pub faucet: String,
    pub generalist: Option<String>,
    pub specialist: Option<String>,
}

/// Small GIFs (160 px, every 4th step) of the generalist and each finished specialist on the
/// first faucet of its group, in the run's evaluation mode and its first evaluation episode.
fn episode_gifs(dir: &Path, view: &RunView) -> Result<Vec<GroupEpisodes>> {
    let Some(p) = &view.partition else { return Ok(Vec::new()) };
    let suite = std::sync::Arc::new(view.cfg.suite.load()?);
    let mut env = gsl_env::faucet::TurnFaucet::new(suite.clone(), view.cfg.task.clone());
    let done = |phase: Phase| layout::is_done(dir, phase);
    let mut out = Vec::new();
    for (g, members) in p.groups.iter().enumerate() {
        let Some(&v) = members.first() else { continue };
        let Some(var) = suite.variations.get(v) else { continue };
        let mut gif = |phase: Phase, file: String| -> Result<Option<String>> {
            if !done(phase) {
                return Ok(None);
            }
            let (agent, _) = gsl_rl::checkpoint::load_agent(&layout::phase_dir(dir, phase))?;
            let seed = gsl_seed::eval_episode(view.cfg.seed, v, 0);
            let mut act = crate::training::eval_policy(&agent, view.cfg.eval.mode, seed);
            let camera = crate::video::CameraChoice::Closeup;
            let (frames, _) =
                crate::video::record_episode(&mut env, seed, v, camera, 160, 4, |_, obs| act(obs))?;
            let delay = (4000.0 / view.cfg.task.control_hz) as u32;
            crate::video::write(&dir.join(&file), &frames, delay)?;
            Ok(Some(file))
        };
        let generalist = gif(Phase::Generalist, layout::episode_gif(g, Phase::Generalist))?;
        let specialist = gif(Phase::Specialist(g), layout::episode_gif(g, Phase::Specialist(g)))?;
        out.push(GroupEpisodes { group: g, faucet: var.id.clone(), generalist, specialist });
    }
    Ok(out)
}

fn episodes_markdown(groups: &[GroupEpisodes], mode: crate::training::EvalMode) -> String {
    let mut s = format!(
        "## Episodes

The first evaluation episode on each group's first faucet ({} actions, every 4th step).

| group | faucet | generalist | specialist |
|---|---|---|---|
",
        match mode {
            crate::training::EvalMode::Deterministic => "mean",
            crate::training::EvalMode::Stochastic => "sampled",
        }
    );
    let img =
        |f: &Option<String>| f.as_ref().map_or("(not trained yet)".to_string(), |f| format!("![]({f})"));
    for g in groups {
        let _ =
            writeln!(s, "| {} | {} | {} | {} |", g.group, g.faucet, img(&g.generalist), img(&g.specialist));
    }
    s.push('\n');
    s
}

pub fn markdown(v: &RunView, plots: &[(String, String)]) -> String {
    let c = &v.cfg;
    let mut s = String::from("# GSL-PCD run report\n\n");
    let suite = if c.suite.objects.as_os_str().is_empty() {
        format!("{} generated faucets (suite seed {})", c.suite.size, c.suite.seed)
    } else {
        format!("objects from {}", c.suite.objects.display())
    };
    let _ = writeln!(
        s,
        "Suite: {suite}. Root seed {}. Generalist {} steps, {} specialists ({} partition of {} features, PCA {}) of {} steps, fine-tune {} steps with DAPG (λ0 {}, λ1 {}).\n",
        c.seed,
        c.generalist.steps,
        c.partition.k,
        c.partition.method,
        c.partition.encoder.display_name(),
        if c.partition.pca_dims == 0 { "off".to_string() } else { c.partition.pca_dims.to_string() },
        c.specialist.steps,
        c.finetune.steps,
        c.finetune.dapg.lambda0,
        c.finetune.dapg.lambda1
    );
    s.push_str("## Phases\n\n| phase | state |\n|---|---|\n");
    for (n, st) in &v.phases {
        let st = match st {
            PhaseState::Done => "done".to_string(),
            PhaseState::Running(Some(steps)) => format!("running ({steps} steps)"),
            PhaseState::Running(None) => "running".to_string(),
            PhaseState::Pending => "pending".to_string(),
        };
        let _ = writeln!(s, "| {n} | {st} |");
    }
    s.push('\n');
    if v.eval.is_some() || v.final_eval.is_some() {
        s.push_str("## Success rates (the paper's Table 1)\n\n| policy | variations | mean | median | max | min | upper quartile | lower quartile |\n|---|---|---|---|---|---|---|---|\n");
        for (label, table) in [("generalist", &v.eval), ("fine-tuned (PPO+DAPG)", &v.final_eval)] {
            let Some(e) = table else { continue };
            let modes = [("deterministic", &e.stats_deterministic), ("stochastic", &e.stats_stochastic)];
            if modes.iter().all(|(_, m)| m.is_some()) {
                for (m, st) in modes {
                    s.push_str(&stats_row(&format!("{label}, {m}"), st.as_ref().expect("checked")));
                }
            } else {
                s.push_str(&stats_row(label, &e.stats));
            }
        }
        if let Some(m) = v.eval.as_ref().and_then(|e| e.mode) {
            let _ = write!(
                s,
                "\nDeterministic: the policy's mean action; stochastic: actions sampled from it, same episode seeds. The pipeline selects and reports on the {} mode (`[eval] mode`).\n",
                match m {
                    crate::training::EvalMode::Deterministic => "deterministic",
                    crate::training::EvalMode::Stochastic => "stochastic",
                }
            );
        }
        s.push('\n');
    }
    if let (Some(p), Some(e)) = (&v.partition, &v.eval) {
        let _ = writeln!(
            s,
            "## Selection and partition\n\n{} of {} variations are below the generalist's median success ({}); {} split them into {} groups (cost {:.4}).\n",
            p.selected.len(),
            e.rows.len(),
            pct(p.median),
            p.method,
            p.k,
            p.cost
        );
        s.push_str("| group | size | variations | generalist | specialist |\n|---|---|---|---|---|\n");
        for (g, members) in p.groups.iter().enumerate() {
            let ids: Vec<&str> = members.iter().map(|&m| e.rows[m].id.as_str()).collect();
            let spec = v
                .specialists
                .get(g)
                .and_then(|r| r.as_ref())
                .map_or("pending".to_string(), |r| pct(r.mean_success));
            let _ = writeln!(
                s,
                "| {g} | {} | {} | {} | {spec} |",
                members.len(),
                ids.join(", "),
                pct(e.mean_over(members))
            );
        }
        s.push('\n');
        s.push_str("## Mean success on the selected variations (the paper's Table 2)\n\n| generalist | specialists | fine-tuned |\n|---|---|---|\n");
        let spec = if !v.specialists.is_empty() && v.specialists.iter().all(Option::is_some) {
            pct(crate::pipeline::specialists_mean(v.specialists.iter().flatten()))
        } else {
            "pending".into()
        };
        let fin = v.final_eval.as_ref().map_or("pending".into(), |f| pct(f.mean_over(&p.selected)));
        let _ = writeln!(s, "| {} | {spec} | {fin} |\n", pct(e.mean_over(&p.selected)));
    }
    if let Some(d) = &v.demos {
        let eps: usize = d.iter().map(|r| r.episodes).sum();
        let none: Vec<&str> = d.iter().filter(|r| r.episodes == 0).map(|r| r.id.as_str()).collect();
        let _ = writeln!(
            s,
            "## Demonstrations\n\n{eps} successful episodes ({} samples) over {} variations; {}.\n",
            d.iter().map(|r| r.samples).sum::<usize>(),
            d.len(),
            if none.is_empty() {
                "none missing".to_string()
            } else {
                format!("none for {}", none.join(", "))
            }
        );
    }
    if let Some(e) = &v.eval {
        s.push_str("## Per variation\n\n| id | selected | group | generalist | specialist | fine-tuned |\n|---|---|---|---|---|---|\n");
        for r in &e.rows {
            let group =
                v.partition.as_ref().and_then(|p| p.groups.iter().position(|g| g.contains(&r.variation)));
            let spec = group.and_then(|g| v.specialists.get(g).cloned().flatten()).and_then(|sp| {
                sp.eval.iter().find(|x| x.variation == r.variation).map(|x| pct(x.success_rate))
            });
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} |",
                r.id,
                if group.is_some() { "yes" } else { "" },
                group.map_or(String::new(), |g| g.to_string()),
                pct(r.success_rate),
                spec.unwrap_or_default(),
                v.final_eval.as_ref().and_then(|f| f.rate(r.variation)).map(pct).unwrap_or_default()
            );
        }
        s.push('\n');
    }
    if !plots.is_empty() {
        s.push_str("## Plots\n\n");
        for (title, file) in plots {
            let _ = writeln!(s, "### {title}\n\n![{title}]({file})\n");
        }
    }
    s
}
