//! The progress bar: drawn on stderr when stderr is a terminal and `--quiet` is off, hidden otherwise,
//! so that scripts and logs never receive control characters.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A step counter with a one-line status (time, Newton iterations, contacts).
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar over `steps` steps, visible only when `visible` and stderr is a terminal.
    pub fn new(steps: u64, visible: bool) -> Progress {
        let target = if visible && std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(steps), target);
        if let Ok(style) = ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] step {pos}/{len} (eta {eta}) {msg}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Progress { bar }
    }

    /// Records that step `step` (1-based) finished at simulated time `t`; `detail` is the step's Newton
    /// iterations and, with obstacles, its contacts (`(12 Newton iterations, contacts 812, dmin 3.1e-8
    /// m)`).
    pub fn step(&self, step: u64, t: f64, detail: &str) {
        self.bar.set_position(step);
        self.bar.set_message(format!("t = {t:.4} s {detail}"));
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// A study's progress ([`drape_study::Progress`]) as a bar of points or cells, drawn like [`Progress`];
/// the study's warnings go to stderr unless `--quiet`.
pub struct StudyBar {
    bar: ProgressBar,
    quiet: bool,
}

impl StudyBar {
    /// A bar counting `unit`s (`point`, `cell`), visible only when not `quiet` and stderr is a terminal.
    pub fn new(unit: &str, quiet: bool) -> StudyBar {
        let target = if !quiet && std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(0), target);
        if let Ok(style) = ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {unit} {{pos}}/{{len}} {{msg}}"
        )) {
            bar.set_style(style.progress_chars("=> "));
        }
        StudyBar { bar, quiet }
    }
}

impl drape_study::Progress for StudyBar {
    fn start(&self, total: u64) {
        self.bar.set_length(total);
    }
    fn message(&self, message: &str) {
        self.bar.set_message(message.to_string());
    }
    fn advance(&self) {
        self.bar.inc(1);
    }
    fn warn(&self, message: &str) {
        if !self.quiet {
            self.bar.suspend(|| eprintln!("drape: warning: {message}"));
        }
    }
    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
