//! Progress on stderr, weighted by work: every job counts its estimated CPU seconds
//! ([`JobCost`](crate::plan::estimate::JobCost)), so a stage of cheap and dear jobs (fixed-λ
//! and meta sessions, small and wide policies) gets an ETA from the work done, not from the
//! jobs done. A run's [`Tracker`] holds the whole run's work (this process's share of the
//! stages it will run); each stage's [`StageProgress`] reports the stage and the run.
//!
//! On a terminal: a bar per stage and an overall bar below it. Off a terminal (Slurm, CI,
//! `nohup`): plain lines — at every tenth of the stage's work and at least once a minute —
//! with jobs done, the stage's share of work, elapsed time, the stage's ETA and the run's.
//! Nothing with `--quiet`. Cached jobs count as done work at once, and do not speed up the
//! rate the ETAs extrapolate.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// The longest silence of the plain lines.
const LINE_EVERY: Duration = Duration::from_secs(60);

/// Work units per estimated CPU second (units are integers, for atomics and the bars).
const UNITS_PER_S: f64 = 1e6;

/// The work units of `cost_s` estimated CPU seconds (at least 1: every job is work).
pub(super) fn units(cost_s: f64) -> u64 {
    if cost_s.is_finite() && cost_s > 0.0 {
        ((cost_s * UNITS_PER_S) as u64).max(1)
    } else {
        1
    }
}

/// `42 s`, `3.4 min`, `1.2 h`.
fn human(d: Duration) -> String {
    crate::plan::estimate::human_duration(d.as_secs_f64())
}

/// How progress is shown.
enum Display {
    Hidden,
    Bars {
        multi: MultiProgress,
        overall: ProgressBar,
    },
    Lines,
}

/// The whole run's work: what it will compute, what is done, and since when.
pub(super) struct Tracker {
    display: Display,
    /// Work units of every job this process may run (its share of the stages it runs).
    total: u64,
    /// Units found cached (done without work).
    cached: AtomicU64,
    /// Units computed.
    computed: AtomicU64,
    start: Instant,
}

impl Tracker {
    /// A tracker of `total` work units: hidden when quiet, bars on a terminal, lines
    /// otherwise.
    pub(super) fn new(total: u64, quiet: bool, terminal: bool) -> Tracker {
        let display = if quiet {
            Display::Hidden
        } else if terminal {
            let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
            let overall = multi.add(ProgressBar::new(total.max(1)));
            if let Ok(style) = ProgressStyle::with_template(
                "{prefix:>9} [{bar:40}] {percent:>3}% of the run's work, {elapsed} elapsed, eta {eta}",
            ) {
                overall.set_style(style.progress_chars("=> "));
            }
            overall.set_prefix("overall");
            Display::Bars { multi, overall }
        } else {
            Display::Lines
        };
        Tracker {
            display,
            total: total.max(1),
            cached: AtomicU64::new(0),
            computed: AtomicU64::new(0),
            start: Instant::now(),
        }
    }

    /// `units` of the run's work were found cached.
    pub(super) fn cached(&self, units: u64) {
        self.cached.fetch_add(units, Ordering::Relaxed);
        if let Display::Bars { overall, .. } = &self.display {
            overall.inc(units);
        }
    }

    /// The run's done fraction and its ETA from the rate of computed work so far.
    fn overall(&self) -> (f64, Option<Duration>) {
        let computed = self.computed.load(Ordering::Relaxed);
        let done = (computed + self.cached.load(Ordering::Relaxed)).min(self.total);
        let left = self.total - done;
        let eta =
            (computed > 0).then(|| self.start.elapsed().mul_f64(left as f64 / computed as f64));
        (done as f64 / self.total as f64, eta)
    }

    /// The progress of one stage computing `jobs` jobs worth `units` work units.
    pub(super) fn stage(&self, stage: &'static str, jobs: usize, units: u64) -> StageProgress<'_> {
        let bar = match &self.display {
            _ if jobs == 0 => None,
            Display::Hidden => None,
            Display::Lines => {
                eprintln!(
                    "progress: {stage}: computing {jobs} jobs ({:.0}% of the run's estimated work)",
                    100.0 * units as f64 / self.total as f64
                );
                None
            }
            Display::Bars { multi, .. } => {
                let pb = multi.insert(0, ProgressBar::new(units.max(1)));
                if let Ok(style) = ProgressStyle::with_template(
                    "{prefix:>9} [{bar:40}] {msg} jobs, {percent:>3}% of the work, {elapsed} elapsed, eta {eta}",
                ) {
                    pb.set_style(style.progress_chars("=> "));
                }
                pb.set_prefix(stage);
                pb.set_message(format!("0/{jobs}"));
                Some(pb)
            }
        };
        StageProgress {
            tracker: self,
            stage,
            jobs,
            units: units.max(1),
            done_jobs: AtomicUsize::new(0),
            done_units: AtomicU64::new(0),
            start: Instant::now(),
            last: Mutex::new((Instant::now(), 0)),
            bar,
        }
    }
}

/// One stage's progress, reported to its run's tracker too.
pub(super) struct StageProgress<'t> {
    tracker: &'t Tracker,
    stage: &'static str,
    jobs: usize,
    units: u64,
    done_jobs: AtomicUsize,
    done_units: AtomicU64,
    start: Instant,
    /// When the last plain line was printed, and the tenth of the work it reported.
    last: Mutex<(Instant, u64)>,
    bar: Option<ProgressBar>,
}

impl StageProgress<'_> {
    /// One more job done, worth `units`.
    pub(super) fn inc(&self, units: u64) {
        let t = self.tracker;
        t.computed.fetch_add(units, Ordering::Relaxed);
        let jobs = self.done_jobs.fetch_add(1, Ordering::Relaxed) + 1;
        let done = self.done_units.fetch_add(units, Ordering::Relaxed) + units;
        match &t.display {
            Display::Hidden => {}
            Display::Bars { overall, .. } => {
                if let Some(pb) = &self.bar {
                    pb.inc(units);
                    pb.set_message(format!("{jobs}/{}", self.jobs));
                }
                overall.inc(units);
            }
            Display::Lines => self.line(jobs, done),
        }
    }

    fn line(&self, jobs: usize, done: u64) {
        let tenth = (done.min(self.units) * 10 / self.units).min(10);
        let Ok(mut last) = self.last.lock() else {
            return;
        };
        if jobs == self.jobs || (tenth <= last.1 && last.0.elapsed() < LINE_EVERY) {
            return;
        }
        *last = (Instant::now(), tenth.max(last.1));
        let elapsed = self.start.elapsed();
        let frac = done.min(self.units) as f64 / self.units as f64;
        let eta = elapsed.mul_f64((1.0 - frac) / frac.max(1e-9));
        let (overall, overall_eta) = self.tracker.overall();
        eprintln!(
            "progress: {}: {jobs}/{} jobs, {:.0}% of the stage's work, {} elapsed, eta {}; run {:.0}% done, eta {}",
            self.stage,
            self.jobs,
            100.0 * frac,
            human(elapsed),
            human(eta),
            100.0 * overall,
            overall_eta.map(human).unwrap_or_else(|| "?".into()),
        );
    }

    /// The stage's jobs are all done.
    pub(super) fn finish(&self) {
        match &self.tracker.display {
            Display::Hidden => {}
            Display::Bars { multi, .. } => {
                if let Some(pb) = &self.bar {
                    pb.finish_and_clear();
                    multi.remove(pb);
                }
            }
            Display::Lines if self.jobs > 0 => {
                let (overall, _) = self.tracker.overall();
                eprintln!(
                    "progress: {}: {} jobs done in {}; run {:.0}% done, {} elapsed",
                    self.stage,
                    self.done_jobs.load(Ordering::Relaxed),
                    human(self.start.elapsed()),
                    100.0 * overall,
                    human(self.tracker.start.elapsed()),
                )
            }
            Display::Lines => {}
        }
    }
}

impl Drop for Tracker {
    fn drop(&mut self) {
        if let Display::Bars { overall, .. } = &self.display {
            overall.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_job_is_work() {
        assert_eq!(units(0.0), 1);
        assert_eq!(units(f64::NAN), 1);
        assert_eq!(units(-3.0), 1);
        assert_eq!(units(2.5), 2_500_000);
    }

    #[test]
    fn the_run_eta_extrapolates_computed_work_only() {
        let t = Tracker::new(1000, true, false);
        assert_eq!(t.overall(), (0.0, None));
        t.cached(500);
        // Half done, all from the cache: no rate yet.
        assert_eq!(t.overall(), (0.5, None));
        let s = t.stage("test", 2, 500);
        s.inc(250);
        let (frac, eta) = t.overall();
        assert_eq!(frac, 0.75);
        // 250 units left at the rate of 250 computed: about the time elapsed so far.
        let eta = eta.expect("a rate");
        assert!(eta <= t.start.elapsed() + Duration::from_millis(1));
    }
}
