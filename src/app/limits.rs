//! Memory limits, checked before anything is allocated: a spec whose estimated peak memory
//! (`plan/memory.rs`, at one worker thread) is over [`MEMORY_BOUND`] is refused by `validate`
//! and by every command that runs it (exit 2; `plan` prints the estimate and says so, after
//! the CPU budget has had its say); a run whose estimate on its threads
//! is over what this process may have (`ulimit -v`, `ulimit -d`, the machine's memory) is
//! refused before it starts (exit 1), naming the limit, instead of aborting on a failed
//! allocation.

use super::AppError;
use crate::experiment::Experiment;
use crate::plan::estimate::counts;
use crate::plan::memory::{human_bytes, peak, Memory, MEMORY_BOUND};
use crate::spec::SpecError;

/// Refuses `x` (`origin`: its spec file, or the sweep point it is) when its estimated peak
/// memory at one worker thread is over [`MEMORY_BOUND`]: a spec error, as `validate` reports.
pub fn within_bound(x: &Experiment, origin: &str) -> Result<(), AppError> {
    let m = peak(x, &counts(x), 1);
    if m.total() > MEMORY_BOUND {
        return Err(AppError::Spec(SpecError::plain(
            origin,
            format!(
                "the plan's estimated peak memory, {}, is over the bound of {} for a spec",
                human_bytes(m.total()),
                human_bytes(MEMORY_BOUND)
            ),
            notes(&m),
        )));
    }
    Ok(())
}

/// The largest terms of an estimate, for a refusal's notes.
fn notes(m: &Memory) -> Vec<String> {
    let (what, bytes) = m.largest();
    vec![
        format!("the largest part: {what}, {}", human_bytes(bytes)),
        "`trmeta plan` lists the estimate; lower the counts that make that part".to_string(),
    ]
}

/// Refuses a run of `x` (see [`within_bound`]) on `threads` worker threads, or one whose
/// estimated peak memory is over the smallest memory limit of this process.
pub fn check_memory(x: &Experiment, origin: &str, threads: usize) -> Result<(), AppError> {
    within_bound(x, origin)?;
    let m = peak(x, &counts(x), threads);
    let Some((limit, what)) = memory_limit() else {
        return Ok(());
    };
    if m.total() <= limit {
        return Ok(());
    }
    let (part, bytes) = m.largest();
    Err(AppError::Other(format!(
        "the run's estimated peak memory on {threads} thread(s), {}, is over {what} of {} \
         (the largest part: {part}, {}); run with fewer --threads or lower the counts of that \
         part (`trmeta plan` lists the estimate)",
        human_bytes(m.total()),
        human_bytes(limit),
        human_bytes(bytes),
    )))
}

/// The smallest of this process's address-space limit, data-segment limit and the machine's
/// physical memory, with its name; `None` when none is known.
pub fn memory_limit() -> Option<(f64, &'static str)> {
    let mut limits: Vec<(f64, &'static str)> = Vec::new();
    #[cfg(target_os = "linux")]
    {
        for (resource, what) in [
            (libc::RLIMIT_AS, "the address-space limit (ulimit -v)"),
            (libc::RLIMIT_DATA, "the data-segment limit (ulimit -d)"),
        ] {
            let mut r = libc::rlimit {
                rlim_cur: 0,
                rlim_max: 0,
            };
            // SAFETY: getrlimit writes one rlimit into the struct it is given.
            if unsafe { libc::getrlimit(resource, &mut r) } == 0
                && r.rlim_cur != libc::RLIM_INFINITY
            {
                limits.push((r.rlim_cur as f64, what));
            }
        }
        // SAFETY: sysconf reads a system constant.
        let (pages, size) = unsafe {
            (
                libc::sysconf(libc::_SC_PHYS_PAGES),
                libc::sysconf(libc::_SC_PAGESIZE),
            )
        };
        if pages > 0 && size > 0 {
            limits.push((pages as f64 * size as f64, "this machine's memory"));
        }
    }
    limits.into_iter().min_by(|a, b| a.0.total_cmp(&b.0))
}
