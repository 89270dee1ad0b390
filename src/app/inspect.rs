//! The commands that describe without running: `trmeta plan` (the resolved spec's stages, job
//! counts and work estimates; with `--jobs` every job, with `--explain` why jobs are not
//! cached) and `trmeta columns` (the column dictionary of the result tables).

use std::path::Path;

use crate::engine;
use crate::experiment::Experiment;
use crate::plan::{self, Plan};
use crate::report::columns;
use crate::store::Store;

use super::{check_memory, AppError};

/// `trmeta plan`'s text, and the plan when `--jobs` or `--explain` needed one built (the
/// estimate itself needs no job; a plan is built only after the memory check).
pub fn plan_text(
    x: &Experiment,
    origin: &str,
    jobs: bool,
    json: bool,
    explain: bool,
    threads: usize,
) -> Result<(String, Option<Plan>), AppError> {
    if jobs || explain {
        check_memory(x, origin, threads)?;
    }
    let built = (jobs || explain).then(|| plan::build(x));
    let listed = if jobs { built.as_ref() } else { None };
    let text = plan::render(x, listed, json, threads);
    Ok((text, built.filter(|_| explain)))
}

/// `trmeta plan --explain`: per stage, how many jobs of `plan` the store at `store_dir` has
/// cached, and why the others are not.
pub fn explain_text(plan: &Plan, store_dir: &Path) -> Result<String, AppError> {
    let store = Store::open(store_dir)?;
    let ex = engine::explain(plan, &store)?;
    Ok(engine::render_explain(&ex))
}

/// `trmeta columns`: the dictionary of every table, of one (`table`), or the book's Markdown
/// page; an unknown table is a usage error listing the known ones.
pub fn columns_text(table: Option<&str>, markdown: bool) -> Result<String, AppError> {
    if markdown {
        return Ok(columns::render_markdown());
    }
    columns::render_text(table).ok_or_else(|| {
        AppError::Usage(format!(
            "no table `{}`; the tables are {}",
            table.unwrap_or_default(),
            columns::TABLES
                .iter()
                .map(|t| t.file)
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })
}
