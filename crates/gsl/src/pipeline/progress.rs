//! Progress of a run: one indicatif bar per running phase or specialist on a terminal, one
//! plain line per update otherwise (logs, CI, Slurm output files), nothing with `quiet`.

use gsl_rl::UpdateStats;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

#[derive(Clone)]
pub struct Progress {
    multi: Option<MultiProgress>,
    quiet: bool,
}

impl Progress {
    pub fn new(quiet: bool) -> Progress {
        let multi = (!quiet && std::io::stderr().is_terminal())
            .then(|| MultiProgress::with_draw_target(ProgressDrawTarget::stderr()));
        Progress { multi, quiet }
    }

    /// A bar for `name` over `total` environment steps, starting at `done`.
    pub fn bar(&self, name: &str, total: u64, done: u64) -> PhaseBar {
        let bar = self.multi.as_ref().map(|m| {
            let b = m.add(ProgressBar::new(total));
            b.set_style(
                ProgressStyle::with_template("{prefix:>14} [{bar:30}] {pos:>9}/{len:9} {msg} ({eta})")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            b.set_prefix(name.to_string());
            b.set_position(done);
            b
        });
        PhaseBar { name: name.to_string(), bar, quiet: self.quiet }
    }

    /// A line between phases.
    pub fn say(&self, line: &str) {
        if !self.quiet {
            self.warn(line);
        }
    }

    /// A line that `--quiet` does not silence (something was wrong and was worked around).
    pub fn warn(&self, line: &str) {
        match &self.multi {
            Some(m) => {
                let _ = m.println(line);
            }
            None => eprintln!("{line}"),
        }
    }
}

pub struct PhaseBar {
    name: String,
    bar: Option<ProgressBar>,
    quiet: bool,
}

impl PhaseBar {
    pub fn update(&self, s: &UpdateStats) {
        let sr = s.success_rate.map_or("-".into(), |r| format!("{:.0}%", 100.0 * r));
        let ret = s.mean_return.map_or("-".into(), |r| format!("{r:.1}"));
        match &self.bar {
            Some(b) => {
                b.set_position(s.steps);
                b.set_message(format!("success {sr} return {ret}"));
            }
            None if !self.quiet => {
                // Rows read back from a task's metrics.csv carry no timing.
                let speed = if s.samples_per_second > 0.0 {
                    format!("  {:.0} samples/s", s.samples_per_second)
                } else {
                    String::new()
                };
                eprintln!(
                    "{:<14} update {:>4}  steps {:>8}  success {sr:>4}  return {ret:>7}{speed}",
                    self.name, s.update, s.steps
                )
            }
            None => {}
        }
    }

    pub fn finish(&self, msg: &str) {
        match &self.bar {
            Some(b) => b.finish_with_message(msg.to_string()),
            None if !self.quiet => eprintln!("{:<14} {msg}", self.name),
            None => {}
        }
    }
}
