//! `trmeta slurm`: a bash script that submits one `sbatch --array` job per stage, each
//! depending on the one before it (`afterok`, `--kill-on-invalid-dep=yes`: a failed shard
//! cancels what depends on it instead of leaving it pending forever), then a last plain
//! `trmeta run` that finds everything cached and writes the tables, and a check job that runs
//! only if some job failed (`afternotok`), lists the tasks that did not complete (`sacct`, or
//! `scontrol` where accounting is off) and exits 1.
//! Array task i of a stage with n tasks runs `--shard i/n --stage S`. The binary is called by
//! its absolute path (a `cargo build` binary is not on the nodes' PATH); every job logs to
//! `<logs>/%x-%A_%a.out`; the script prints every job id.

use std::path::{Path, PathBuf};

use crate::experiment::Experiment;
use crate::plan::estimate::{counts, human_duration as duration, stage_times, Counts};
use crate::plan::{Stage, VERSION};
use crate::spec::Sweep;
use crate::store::write_atomic;

use super::sweep::experiments as sweep_experiments;
use super::{output_dir, output_file, AppError, Layout};

/// What `trmeta slurm` was asked besides the spec.
#[derive(Clone, Debug, Default)]
pub struct SlurmRequest {
    /// The spec file, `--profile`, `--set`s and `--sweep`s as given.
    pub spec_path: String,
    pub profile: Option<String>,
    pub sets: Vec<String>,
    pub sweep: Vec<String>,
    /// Array tasks per stage and CPUs per task (both ≥ 1).
    pub shards: usize,
    pub cpus: usize,
    /// The binary the jobs run (`None`: this binary's absolute path).
    pub binary: Option<PathBuf>,
    /// The jobs' log directory (`None`: `slurm-logs/<spec name>`).
    pub logs: Option<PathBuf>,
    /// `--time`, `--mem`, `--partition`, `--account`, `--qos` (in this order, by flag name):
    /// one sbatch value each, when given.
    pub values: Vec<(&'static str, Option<String>)>,
    /// Further `#SBATCH` options, each one `--name=value`.
    pub sbatch_args: Vec<String>,
    /// Where the script goes (`None`: stdout).
    pub out: Option<PathBuf>,
}

/// `trmeta slurm`: checks the request (bad values are usage errors, exit 2; the paths before
/// anything is written), resolves the sweep (`sweep`, when `--sweep` was given) and renders
/// the script.
pub fn slurm_script(
    x: &Experiment,
    req: &SlurmRequest,
    sweep: impl FnOnce() -> Result<Option<Sweep>, AppError>,
) -> Result<String, AppError> {
    if req.shards == 0 || req.cpus == 0 {
        return Err(AppError::Usage(
            "--shards and --cpus must be at least 1".into(),
        ));
    }
    let xs = match sweep()? {
        Some(sweep) => sweep_experiments(&sweep),
        None => vec![x.clone()],
    };
    let binary = match &req.binary {
        Some(b) => b.clone(),
        None => std::env::current_exe()
            .and_then(|p| p.canonicalize())
            .map_err(|e| AppError::Other(format!("cannot find this binary's path: {e}")))?,
    };
    let mut sbatch = Vec::new();
    for (flag, v) in &req.values {
        if let Some(v) = v {
            if v.is_empty()
                || v.chars()
                    .any(|c| c.is_whitespace() || c == '\'' || c == '"')
            {
                return Err(AppError::Usage(format!(
                    "--{flag}: `{v}` is not a single sbatch value"
                )));
            }
            sbatch.push(format!("--{flag}={v}"));
        }
    }
    for arg in &req.sbatch_args {
        if !arg.starts_with("--") || arg.len() < 3 || arg.chars().any(|c| c.is_control()) {
            return Err(AppError::Usage(format!(
                "--sbatch-arg: `{arg}` is not one long sbatch option (`--name=value`)"
            )));
        }
        sbatch.push(arg.clone());
    }
    let logs = req
        .logs
        .clone()
        .unwrap_or_else(|| Path::new("slurm-logs").join(&x.name));
    output_dir(&logs, "--logs", Layout::Root)?;
    if let Some(out) = &req.out {
        output_file(out, "--out")?;
    }
    Ok(render_slurm(
        &xs,
        &SlurmOptions {
            binary: binary.display().to_string(),
            spec_path: req.spec_path.clone(),
            profile: req.profile.clone(),
            sets: req.sets.clone(),
            sweep: req.sweep.clone(),
            tasks: req.shards,
            cpus: req.cpus,
            logs: logs.display().to_string(),
            sbatch,
        },
    ))
}

/// What `trmeta slurm` needs besides the plan: how the command line reproduces the spec.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SlurmOptions {
    /// The trmeta binary to call (`trmeta`, or a path).
    pub binary: String,
    /// The spec file as given on the command line.
    pub spec_path: String,
    /// `--profile`, if any.
    pub profile: Option<String>,
    /// The `--set` overrides, in order.
    pub sets: Vec<String>,
    /// The `--sweep` arguments, in order (empty: one experiment). Every task then runs every
    /// point's share of its stage.
    pub sweep: Vec<String>,
    /// Array tasks per stage (capped at the stage's job count).
    pub tasks: usize,
    /// CPUs per array task (`--cpus-per-task`, also `--threads`).
    pub cpus: usize,
    /// The directory every job logs into (created by the script).
    pub logs: String,
    /// Further `#SBATCH` options of every job, already spelled (`--time=1:00:00`,
    /// `--mem=4G`, `--partition=p`, `--account=a`, `--qos=q`).
    pub sbatch: Vec<String>,
}

/// Writes the script to `path` (checked by [`slurm_script`]) atomically.
pub fn write_script(path: &Path, script: &str) -> Result<(), AppError> {
    write_atomic(path, script.as_bytes())
        .map_err(|e| AppError::Other(format!("cannot write {}: {e}", path.display())))
}

/// Single-quotes `s` for a POSIX shell.
fn sh_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// The submission script of `xs`: one experiment, or every point of a sweep (the stages' job
/// counts are the largest point's, their estimates the sum over points; from the plans'
/// [`counts`], no job is built).
pub fn render_slurm(xs: &[Experiment], o: &SlurmOptions) -> String {
    let Some(first) = xs.first() else {
        return "#!/usr/bin/env bash
# nothing to run
"
        .to_string();
    };
    let mut base = format!("{} run {}", sh_quote(&o.binary), sh_quote(&o.spec_path));
    if let Some(p) = &o.profile {
        base.push_str(&format!(" --profile {}", sh_quote(p)));
    }
    for s in &o.sets {
        base.push_str(&format!(" --set {}", sh_quote(s)));
    }
    for s in &o.sweep {
        base.push_str(&format!(" --sweep {}", sh_quote(s)));
    }
    let cpus = o.cpus.max(1);
    // Writing the script is the decision to run the plan: its tasks do not ask again.
    base.push_str(&format!(" --threads {cpus} --yes"));
    let name = &first.name;
    let logs = sh_quote(&o.logs);
    let mut header = format!("#SBATCH --cpus-per-task={cpus}\n");
    for opt in &o.sbatch {
        header.push_str(&format!("#SBATCH {opt}\n"));
    }
    let mut out = format!(
        "#!/usr/bin/env bash\n\
         # Generated by `trmeta slurm` for `{name}` (trmeta {VERSION}): one job array per stage,\n\
         # chained with afterok, then a plain run that writes the result tables, and a check\n\
         # that reports failed tasks.\n\
         # Submit from the directory that holds the spec and runs/: bash <this file>\n\
         set -euo pipefail\n\
         mkdir -p {logs}\n"
    );
    let mut prev: Option<&str> = None;
    let mut stages = Vec::new();
    let all: Vec<Counts> = xs.iter().map(counts).collect();
    for st in Stage::ALL {
        let stage = st.name();
        let i = st as usize;
        let jobs = all.iter().map(|c| c.jobs[i]).max().unwrap_or(0);
        let n = (o.tasks as u64).min(jobs).max(1);
        let total: u64 = all.iter().map(|c| c.jobs[i]).sum();
        // The plan's estimate, so that `--time` can be chosen (and `--cpus` divides it).
        let cpu_s: f64 = all.iter().map(|c| stage_times(c, 1)[i].cpu_s).sum();
        let per_task_s = cpu_s / n as f64;
        let dep = prev
            .map(|p| format!(" --dependency=afterok:\"${p}\" --kill-on-invalid-dep=yes"))
            .unwrap_or_default();
        out.push_str(&format!(
            "\n# {stage}: {} jobs in {n} array tasks, each ≈ {} of CPU, {} wall on {cpus} CPU(s) (the plan's estimate)\n\
             {stage}=$(sbatch --parsable --job-name={} --array=0-{}{dep} --output={logs}/%x-%A_%a.out <<'SBATCH'\n\
             #!/usr/bin/env bash\n\
             {header}\
             exec {base} --shard \"$SLURM_ARRAY_TASK_ID/{n}\" --stage {stage}\n\
             SBATCH\n\
             )\n",
            total,
            duration(per_task_s),
            duration(per_task_s / cpus as f64),
            sh_quote(&format!("trmeta-{name}-{stage}")),
            n - 1,
        ));
        prev = Some(stage);
        stages.push(stage);
    }
    let dep = prev
        .map(|p| format!(" --dependency=afterok:\"${p}\" --kill-on-invalid-dep=yes"))
        .unwrap_or_default();
    out.push_str(&format!(
        "\n# report: every artifact is cached by now; this run writes the tables\n\
         report=$(sbatch --parsable --job-name={}{dep} --output={logs}/%x-%j.out <<'SBATCH'\n\
         #!/usr/bin/env bash\n\
         {header}\
         exec {base}\n\
         SBATCH\n\
         )\n",
        sh_quote(&format!("trmeta-{name}-report")),
    ));
    // The check runs as soon as any job fails (afternotok, OR-ed with `?`); when all succeed
    // its dependency can never be met and Slurm cancels it. It names the tasks that did not
    // complete: from `sacct` where accounting is on, else from `scontrol` (which remembers
    // jobs for `MinJobAge`).
    let all: Vec<&str> = stages.iter().copied().chain(["report"]).collect();
    let notok: Vec<String> = all
        .iter()
        .map(|st| format!("afternotok:\"${st}\""))
        .collect();
    let ids: Vec<String> = all.iter().map(|st| format!("${st}")).collect();
    out.push_str(&format!(
        "\n# check: runs only if a job failed; names the tasks that did not complete, and fails\n\
         check=$(TRMETA_JOBS=\"{}\" sbatch --parsable --export=ALL --job-name={} --dependency={} --kill-on-invalid-dep=yes --output={logs}/%x-%j.out <<'SBATCH'\n\
         #!/usr/bin/env bash\n\
         echo \"trmeta {name}: a job failed; the tasks that did not complete (rerun the script to resume):\"\n\
         for id in $TRMETA_JOBS; do\n\
         \x20 if out=$(sacct -X -n -j \"$id\" --format=JobID,JobName%40,State,ExitCode 2>/dev/null); then\n\
         \x20   printf '%s\\n' \"$out\" | grep -v COMPLETED || true\n\
         \x20 else\n\
         \x20   scontrol -o show job \"$id\" | grep -v 'JobState=COMPLETED' | sed -E -e 's/^JobId=[^ ]+ ArrayJobId=([^ ]+) ArrayTaskId=([^ ]+) /JobId=\\1_\\2 /' -e 's/^JobId=([^ ]+).* JobName=([^ ]+).* JobState=([^ ]+).* ExitCode=([^ ]+).*/\\1 \\2 \\3 exit=\\4/' || true\n\
         \x20 fi\n\
         done\n\
         exit 1\n\
         SBATCH\n\
         )\n\
         echo \"submitted {name}:{}\"\n\
         echo \"logs: {}/\"\n",
        ids.join(" "),
        sh_quote(&format!("trmeta-{name}-check")),
        notok.join("?"),
        all.iter()
            .map(|st| format!(" {st}=${st}"))
            .chain([" check=$check".to_string()])
            .collect::<String>(),
        o.logs.replace('"', "\\\""),
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_quoting_survives_single_quotes() {
        assert_eq!(sh_quote("a b"), "'a b'");
        assert_eq!(sh_quote("it's"), "'it'\\''s'");
    }
}
