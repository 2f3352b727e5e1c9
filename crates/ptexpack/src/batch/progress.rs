//! The batch's live display on stderr: one line for the whole batch (assets done of total, a
//! bar over the assets' input bytes, MB/s of input read so far and a labelled ETA) and one
//! spinner per asset being converted. Shown only when asked (not `-q`) and stderr is a
//! terminal; otherwise every call is a no-op, so output files, stdout and the report are the
//! same either way. Lines the batch prints while the display is up go through
//! [`BatchProgress::suspend`], which takes the bars down around them.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};

use super::Asset;

/// Bytes of an asset's inputs (the .ptx and its mesh file), the unit of the batch's rate: a
/// conversion's cost grows with what it reads. A file that cannot be read counts 0 (it fails
/// its asset, which then takes no time).
pub fn input_bytes(asset: &Asset) -> u64 {
    let size = |p: &Path| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
    size(&asset.ptex) + asset.mesh.as_deref().map_or(0, size)
}

/// `"12.3 MB/s input, ETA 1m 05s"`: the input read per second so far, and the time the
/// remaining bytes take at that rate. `ETA --` until the rate is known (nothing done yet).
pub fn rate_and_eta(done: u64, total: u64, elapsed: Duration) -> String {
    let secs = elapsed.as_secs_f64();
    if done == 0 || secs <= 0.0 {
        return "0.0 MB/s input, ETA --".to_string();
    }
    let rate = done as f64 / secs;
    let left = total.saturating_sub(done) as f64 / rate;
    format!("{:.1} MB/s input, ETA {}", rate / 1e6, clock(left))
}

/// Seconds as `42s`, `3m 07s` or `2h 05m`.
fn clock(secs: f64) -> String {
    let s = secs.ceil().min(u64::MAX as f64) as u64;
    match s {
        0..=59 => format!("{s}s"),
        60..=3599 => format!("{}m {:02}s", s / 60, s % 60),
        _ => format!("{}h {:02}m", s / 3600, (s / 60) % 60),
    }
}

/// The display of one batch run.
pub struct BatchProgress {
    multi: MultiProgress,
    total: ProgressBar,
    assets: usize,
    done: AtomicUsize,
}

impl BatchProgress {
    /// The display for `assets`, drawn on stderr when `show` and stderr is a terminal.
    pub fn new(assets: &[Asset], show: bool) -> Self {
        let visible = show && std::io::stderr().is_terminal();
        let target = if visible {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let multi = MultiProgress::with_draw_target(target);
        let bytes = if visible {
            assets.iter().map(input_bytes).sum()
        } else {
            0
        };
        let total = multi.add(ProgressBar::new(bytes));
        let style = ProgressStyle::with_template("{prefix} [{bar:20}] {stats}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .with_key("stats", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = w.write_str(&rate_and_eta(s.pos(), s.len().unwrap_or(0), s.elapsed()));
            })
            .progress_chars("=> ");
        total.set_style(style);
        let p = Self {
            multi,
            total,
            assets: assets.len(),
            done: AtomicUsize::new(0),
        };
        p.set_prefix();
        // The rate and ETA move between completions too.
        p.total.enable_steady_tick(Duration::from_millis(200));
        p.total.tick();
        p
    }

    fn set_prefix(&self) {
        let mut s = String::new();
        let _ = write!(
            s,
            "batch {}/{} assets",
            self.done.load(Ordering::Relaxed),
            self.assets
        );
        self.total.set_prefix(s);
    }

    /// A spinner for `asset` while it converts; hand it back to [`finish`](Self::finish).
    pub fn start(&self, asset: &Asset) -> ProgressBar {
        if self.multi.is_hidden() {
            return ProgressBar::hidden();
        }
        let pb = self.multi.add(ProgressBar::new_spinner());
        pb.set_style(
            ProgressStyle::with_template("  {spinner} {msg} ({elapsed})")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        pb.set_message(asset.ptex.display().to_string());
        pb.enable_steady_tick(Duration::from_millis(120));
        pb
    }

    /// `asset` is done (converted, up to date or failed): its input counts as read.
    pub fn finish(&self, asset: &Asset, spinner: ProgressBar) {
        spinner.finish_and_clear();
        self.multi.remove(&spinner);
        if self.multi.is_hidden() {
            return;
        }
        self.done.fetch_add(1, Ordering::Relaxed);
        self.total.inc(input_bytes(asset));
        // Draws the line (the increment alone may fall to the draw rate limit).
        self.set_prefix();
    }

    /// Runs `f` (which prints) with the display taken down, then redraws it.
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        self.multi.suspend(f)
    }

    /// Takes the display down for good.
    pub fn clear(&self) {
        self.total.finish_and_clear();
        let _ = self.multi.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_and_eta_from_bytes_and_time() {
        // 30 MB of 90 in 10 s: 3 MB/s, 60 MB left take 20 s.
        assert_eq!(
            rate_and_eta(30_000_000, 90_000_000, Duration::from_secs(10)),
            "3.0 MB/s input, ETA 20s"
        );
        // 1 MB of 401 in 1 s: 400 s left.
        assert_eq!(
            rate_and_eta(1_000_000, 401_000_000, Duration::from_secs(1)),
            "1.0 MB/s input, ETA 6m 40s"
        );
        // 1 kB/s with 7.2 MB left: two hours.
        assert_eq!(
            rate_and_eta(1000, 7_201_000, Duration::from_secs(1)),
            "0.0 MB/s input, ETA 2h 00m"
        );
        assert_eq!(
            rate_and_eta(0, 5, Duration::from_secs(3)),
            "0.0 MB/s input, ETA --"
        );
        assert_eq!(
            rate_and_eta(5, 5, Duration::from_secs(3)),
            "0.0 MB/s input, ETA 0s"
        );
    }
}
