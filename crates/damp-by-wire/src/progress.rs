//! Progress bars on a terminal (indicatif), and nothing otherwise: a command's stdout stays
//! its result, and a run that is piped, logged or asked for `--json` shows no bar.

use std::io::IsTerminal;
use std::time::Duration;

use dbw_physics::progress::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar on stderr, drawn only when stderr is a terminal and `quiet` is false.
pub struct Bar {
    bar: ProgressBar,
}

impl Bar {
    fn target(quiet: bool) -> ProgressDrawTarget {
        if quiet || !std::io::stderr().is_terminal() {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr_with_hz(4)
        }
    }

    /// A bar of `total` steps called `what` (its unit in `unit`), with rate and time left.
    pub fn new(what: &str, total: u64, unit: &str, quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(total), Self::target(quiet));
        let template = format!(
            "{{msg}} [{{bar:30}}] {{human_pos}}/{{human_len}} {unit} ({{elapsed}} so far, about {{eta}} left)"
        );
        if let Ok(style) = ProgressStyle::with_template(&template) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(what.to_string());
        Bar { bar }
    }

    /// A spinner for a computation in stages whose lengths come as they start.
    pub fn stages(what: &str, quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(None, Self::target(quiet));
        Self::style_for(&bar, 0);
        bar.set_message(what.to_string());
        bar.enable_steady_tick(Duration::from_millis(250));
        Bar { bar }
    }

    /// A stage of unknown length shows its name and the time so far; one of known length
    /// also how far it is and the time left.
    fn style_for(bar: &ProgressBar, total: u64) {
        let template = if total == 0 {
            "{spinner} {msg} ({elapsed})"
        } else {
            "{spinner} {msg} {pos}/{len} ({elapsed} so far, about {eta} left)"
        };
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style);
        }
    }

    /// `n` more steps.
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Progress for Bar {
    fn stage(&self, what: &str, total: u64) {
        Self::style_for(&self.bar, total);
        self.bar.set_message(what.to_string());
        self.bar.set_position(0);
        self.bar.set_length(total);
    }

    fn advance(&self, steps: u64) {
        self.bar.inc(steps);
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}
