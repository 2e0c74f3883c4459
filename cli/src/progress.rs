//! Progress bars on stderr (drawn only when it is a terminal; indicatif hides them otherwise),
//! fed by the libraries' progress callbacks.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar for a dataset generator ([`nspg_behaviour::Progress`]): made hidden, shown at `Start`.
#[derive(Debug)]
pub struct Bar {
    bar: ProgressBar,
}

impl Default for Bar {
    fn default() -> Self {
        Self::new()
    }
}

impl Bar {
    /// A bar that appears when the work starts.
    pub fn new() -> Self {
        Self { bar: ProgressBar::hidden() }
    }

    /// Shows what the generator reports.
    pub fn update(&self, p: nspg_behaviour::Progress) {
        use nspg_behaviour::Progress;
        match p {
            Progress::Start { total, unit } => {
                self.bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                self.bar.set_length(total);
                let msg = if unit == "episodes" { " {msg}" } else { "" };
                self.bar.set_style(style(&format!("{{bar:30}} {{pos}}/{{len}} {unit} {{per_sec}} eta {{eta}}{msg}")));
            }
            Progress::Position(n) => self.bar.set_position(n),
            Progress::Note(m) => self.bar.set_message(m),
            Progress::Done => self.bar.finish_and_clear(),
        }
    }
}

/// A bar template, or the default bar if the template does not parse.
pub fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar())
}

/// The training loop's bar ([`nspg_agents::train::Progress`]): steps, rate, ETA, the last
/// losses and evaluation score. Hidden with `quiet`.
#[derive(Debug)]
pub struct TrainBar {
    bar: ProgressBar,
    quiet: bool,
}

impl TrainBar {
    /// A bar (none drawn when `quiet`).
    pub fn new(quiet: bool) -> Self {
        Self { bar: ProgressBar::hidden(), quiet }
    }

    /// Shows what the loop reports; at `Finished`, draws the run's learning curves.
    pub fn update(&self, p: nspg_agents::train::Progress) {
        use nspg_agents::train::Progress;
        match p {
            Progress::Warning(w) => self.bar.suspend(|| eprintln!("warning: {w}")),
            Progress::Info(line) => self.bar.suspend(|| eprintln!("{line}")),
            Progress::Start { step, steps } => {
                if !self.quiet {
                    self.bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                }
                self.bar.set_length(steps as u64);
                self.bar.set_style(style("{bar:30} {pos}/{len} {per_sec} eta {eta} {msg}"));
                self.bar.set_position(step as u64);
            }
            Progress::Log { metrics, last_eval, .. } => self.bar.set_message(format!(
                "critic {:.3} actor {:.3} eval {}",
                metrics.get("losses/critic").copied().unwrap_or(f64::NAN),
                metrics.get("losses/actor").copied().unwrap_or(f64::NAN),
                last_eval.map_or_else(|| "-".to_string(), |e| format!("{e:.1}"))
            )),
            Progress::Step(step) => self.bar.set_position(step as u64),
            Progress::Done => self.bar.finish_and_clear(),
            Progress::Finished { run_dir } => {
                // A figure that cannot be drawn (no fonts) leaves the run's data complete.
                let _ = crate::plot::learning_curves(&run_dir.join("metrics.jsonl"), &run_dir.join("curves.png"));
            }
        }
    }
}
