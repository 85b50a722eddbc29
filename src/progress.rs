//! Progress bars for long work, on standard error when it is a terminal; hidden when piped.
//! With `DATAGRACE_STAGE_TIMES` set, each stage's wall time is also printed to standard
//! error as it ends (docs/cli.md), to see where a long release goes.

use datasets::release::progress::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::Mutex;

pub struct Bars {
    current: Mutex<Option<ProgressBar>>,
    stage_times: bool,
}

impl Bars {
    pub fn new() -> Bars {
        Bars {
            current: Mutex::new(None),
            stage_times: std::env::var_os("DATAGRACE_STAGE_TIMES").is_some(),
        }
    }

    fn ended(&self, bar: &ProgressBar) {
        bar.finish_and_clear();
        if self.stage_times {
            eprintln!(
                "stage {}: {:.3} s",
                bar.message(),
                bar.elapsed().as_secs_f64()
            );
        }
    }

    fn with(&self, f: impl FnOnce(&mut Option<ProgressBar>)) {
        if let Ok(mut guard) = self.current.lock() {
            f(&mut guard);
        }
    }
}

impl Progress for Bars {
    fn start(&self, stage: &str, total: u64) {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        let style = ProgressStyle::with_template("{msg:>22} [{bar:32}] {pos}/{len} {elapsed}")
            .map(|s| s.progress_chars("=> "));
        if let Ok(style) = style {
            bar.set_style(style);
        }
        bar.set_message(stage.to_string());
        self.with(|current| {
            if let Some(old) = current.replace(bar) {
                self.ended(&old);
            }
        });
    }

    fn advance(&self, n: u64) {
        self.with(|current| {
            if let Some(bar) = current {
                bar.inc(n);
            }
        });
    }

    fn finish(&self) {
        self.with(|current| {
            if let Some(bar) = current.take() {
                self.ended(&bar);
            }
        });
    }
}
