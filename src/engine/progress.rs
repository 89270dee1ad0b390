//! Progress of a stage's computation on stderr: a bar on a terminal; off a terminal (Slurm,
//! CI, `nohup`), plain lines — at every tenth of the stage and at least once a minute — with
//! jobs done, elapsed time and an ETA from the rate so far; nothing with `--quiet`.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// The longest silence of the plain lines.
const LINE_EVERY: Duration = Duration::from_secs(60);

/// One stage's progress display.
pub(super) enum Progress {
    Hidden,
    Bar(ProgressBar),
    Lines(Lines),
}

/// The state of the plain lines.
pub(super) struct Lines {
    stage: &'static str,
    total: usize,
    done: AtomicUsize,
    start: Instant,
    /// When the last line was printed, and the tenth it reported.
    last: Mutex<(Instant, usize)>,
}

/// `42 s`, `3.4 min`, `1.2 h`.
fn human(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

impl Progress {
    /// The display for `len` jobs of `stage`: hidden when quiet or empty, a bar on a terminal,
    /// plain lines otherwise.
    pub(super) fn new(stage: &'static str, len: usize, quiet: bool, terminal: bool) -> Progress {
        if quiet || len == 0 {
            return Progress::Hidden;
        }
        if !terminal {
            eprintln!("progress: {stage}: computing {len} jobs");
            return Progress::Lines(Lines {
                stage,
                total: len,
                done: AtomicUsize::new(0),
                start: Instant::now(),
                last: Mutex::new((Instant::now(), 0)),
            });
        }
        let pb = ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{prefix:>9} [{bar:40}] {pos}/{len} jobs, {elapsed} elapsed, eta {eta}",
        ) {
            pb.set_style(style.progress_chars("=> "));
        }
        pb.set_prefix(stage);
        Progress::Bar(pb)
    }

    /// One more job done.
    pub(super) fn inc(&self) {
        match self {
            Progress::Hidden => {}
            Progress::Bar(pb) => pb.inc(1),
            Progress::Lines(l) => l.inc(),
        }
    }

    /// The stage's jobs are all done.
    pub(super) fn finish(&self) {
        match self {
            Progress::Hidden => {}
            Progress::Bar(pb) => pb.finish_and_clear(),
            Progress::Lines(l) => eprintln!(
                "progress: {}: {} jobs done in {}",
                l.stage,
                l.done.load(Ordering::Relaxed),
                human(l.start.elapsed())
            ),
        }
    }
}

impl Lines {
    fn inc(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let tenth = done * 10 / self.total;
        let Ok(mut last) = self.last.lock() else {
            return;
        };
        if done == self.total || (tenth <= last.1 && last.0.elapsed() < LINE_EVERY) {
            return;
        }
        *last = (Instant::now(), tenth.max(last.1));
        let elapsed = self.start.elapsed();
        let eta = elapsed.mul_f64((self.total - done) as f64 / done as f64);
        eprintln!(
            "progress: {}: {done}/{} jobs ({}%), {} elapsed, eta {}",
            self.stage,
            self.total,
            done * 100 / self.total,
            human(elapsed),
            human(eta)
        );
    }
}
