//! The column dictionary of every CSV a run writes: name, type and meaning, printed by
//! `trmeta columns` and rendered into the book's "Result tables" page. A test checks every
//! written header against it and every cell against its type.
//!
//! **Types, as pandas reads them.** `int` and `bool` (`true`/`false`) and `text` cells are
//! never empty, so their dtype does not depend on the data (a stated value stands for "not
//! applicable": `horizon = 0` for a fixed λ, `stopped = no`, `update = false` with
//! `halvings = 0`). `float` cells are shortest round-trip decimals and **empty where no value
//! exists** (λ at the last step, a CI of one value, meta's difference with itself): pandas reads
//! them as NaN, the column stays float64.

use std::fmt::Write as _;

/// A column's type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Int,
    Float,
    Bool,
    Text,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Int => "int",
            Kind::Float => "float",
            Kind::Bool => "bool",
            Kind::Text => "text",
        }
    }
}

/// One column, or a family of them (`task_<name>`, the metafeatures).
#[derive(Clone, Copy, Debug)]
pub struct Column {
    /// The name; a family is written with `<…>`.
    pub name: &'static str,
    pub kind: Kind,
    pub doc: &'static str,
}

/// One table.
#[derive(Clone, Copy, Debug)]
pub struct TableDoc {
    pub file: &'static str,
    pub doc: &'static str,
    pub columns: &'static [Column],
}

const fn c(name: &'static str, kind: Kind, doc: &'static str) -> Column {
    Column { name, kind, doc }
}

use Kind::{Bool, Float, Int, Text};

/// The task parameter columns of the session and dataset tables.
const TASK: Column = c(
    "task_<name>",
    Float,
    "the session's task parameter `<name>` (one column per parameter of the environment, sorted by name)",
);

/// The per-step columns of `runs.csv` and `validation_runs.csv`.
const STEPS: [Column; 11] = [
    c("step", Int, "t: 0 is the initial batch B_0, t > 0 the batch after the t-th update; the last row (t = steps) is B_T"),
    c("return_mean", Float, "mean discounted return Ĵ(B_t) of the batch's trajectories"),
    c("return_var", Float, "its sample variance over the batch's trajectories"),
    c("update", Bool, "whether an update follows this batch (false on the last row, whose update cells below are empty or 0/false)"),
    c("lambda", Float, "the trust-region size λ_t chosen for the update"),
    c("kl", Float, "KL(π_t ‖ π_{t+1}) of the accepted step, on B_t's states"),
    c("surrogate_change", Float, "change of the surrogate objective by the accepted step"),
    c("halvings", Int, "line-search halvings of the full step (0 on the last row)"),
    c("accepted", Bool, "whether the line search accepted a step (false: the policy stays)"),
    c("non_finite", Bool, "whether the update met a non-finite value (the session stops)"),
    c("stopped", Text, "on the last row, why the session stopped early (`step t: reason`); `no` otherwise"),
];

/// Every CSV of a results directory.
pub const TABLES: &[TableDoc] = &[
    TableDoc {
        file: "curves.csv",
        doc: "The paper's curves: one row per (test architecture, method, step), steps 0..=test.steps. \
              Means and t-intervals over the test runs with a finite value (replicate 0's meta-model; \
              replicates.csv has the others).",
        columns: &[
            c("environment", Text, "the environment (`elikoeidis`, `minigolf`, `cartpole`)"),
            c("architecture", Text, "the test architecture's label (`linear`, `mlp(2,32)`)"),
            c("seen_in_training", Bool, "whether the architecture is in the training distribution q"),
            c("method", Text, "`meta`, `fixed:<λ>`, `random` or `schedule:<λ0>x<κ>`"),
            c("step", Int, "t, as in runs.csv"),
            c("runs", Int, "runs with a finite return at this step"),
            c("diverged", Int, "runs without one (stopped earlier or non-finite); runs + diverged = test.runs"),
            c("return_mean", Float, "mean of Ĵ(B_t) over those runs"),
            c("return_ci", Float, "half-width of its two-sided Student-t interval at test.ci_level (0 for one run)"),
            c("lambda_mean", Float, "arithmetic mean of λ_t over the runs that chose one (empty at the last step)"),
            c("lambda_ci", Float, "half-width of its t-interval (empty at the last step)"),
        ],
    },
    TableDoc {
        file: "validation.csv",
        doc: "Meta-validation: one row per candidate (each FQI model of the grid, each fixed λ), scored \
              over the validation sessions of replicate 0.",
        columns: &[
            c("candidate", Text, "`fqi(<H>,<ψ>)` or `fixed:<λ>`"),
            c("kind", Text, "`model` or `fixed`"),
            c("horizon", Int, "the model's FQI horizon H ≥ 1; 0 for a fixed λ"),
            c("min_split", Float, "the model's Extra Trees minimum split ψ (empty for a fixed λ)"),
            c("lambda", Float, "the fixed λ (empty for a model)"),
            c("criterion", Text, "the validation score: `mean_return` or `final_return`"),
            c("sessions", Int, "validation sessions scored"),
            c("diverged", Int, "of those, sessions that stopped on a non-finite value (score −∞)"),
            c("score_mean", Float, "mean score (−inf when any diverged)"),
            c("score_ci", Float, "t-interval half-width over the finite scores"),
            c("chosen", Bool, "whether this is the chosen model (the best-scoring model candidate)"),
        ],
    },
    TableDoc {
        file: "claims.csv",
        doc: "The rows each claim's verdict rests on: replicate 0's test per selected architecture with one \
              replicate, the pooled test per architecture with several (claims.md has every replicate).",
        columns: &[
            c("claim", Int, "the claim's 1-based position in `[[claims]]`"),
            c("kind", Text, "the claim's kind (`meta_ge_best_fixed`, …)"),
            c("required", Bool, "whether a failing verdict fails the run"),
            c("claim_holds", Bool, "the claim's verdict under its `holds_if`"),
            c("basis", Text, "`replicate 0` or `pooled over <R> replicates`"),
            c("architecture", Text, "the test architecture"),
            c("baseline", Text, "the compared method (`fixed:0.3`, `random`); `per replicate` when pooled; `none` if there is none"),
            c("replicates", Int, "replicates in the test's design (1 for replicate 0's paired test); 0 if no test"),
            c("pairs", Int, "test runs in the design (pairs finite in every replicate); 0 if none"),
            c("meta_minus_baseline", Float, "mean difference meta − baseline of the claim's metric over the design"),
            c("ci", Float, "half-width of its interval at test.ci_level (paired t; pooled: crossed design replicate × run, Satterthwaite df)"),
            c("lower", Float, "the interval's lower end"),
            c("upper", Float, "the interval's upper end"),
            c("bound", Float, "what the lower end must exceed: −δ (non-inferiority) or 0 (superiority)"),
            c("holds", Bool, "whether the test holds on this architecture"),
            c("decision", Text, "`holds` (lower > bound), `refuted` (upper < bound) or `undecided` (the interval straddles the bound)"),
            c("runs_to_decide", Int, "undecided only: the test runs of the smallest design found whose projected half-width is under |estimate − bound| (more runs at the same replicates; else more replicates at the same runs; else both scaled alike); 0 when decided or out of reach (10⁶ runs)"),
            c("replicates_to_decide", Int, "undecided only: that design's replicates; 0 otherwise"),
        ],
    },
    TableDoc {
        file: "replicates.csv",
        doc: "One row per (replicate, test architecture, method): the method's score over the test runs \
              and meta's paired difference with it, the units the claims test.",
        columns: &[
            c("replicate", Int, "the replicate (0 is the unreplicated run's streams)"),
            c("architecture", Text, "the test architecture"),
            c("seen_in_training", Bool, "whether it is in q"),
            c("chosen_model", Text, "the replicate's validated model `fqi(<H>,<ψ>)`"),
            c("method", Text, "the method"),
            c("baseline_of", Text, "the roles the method plays in this replicate's claims, `;`-separated: `meta`, `best_fixed_validation`, `best_fixed_test`, `random`, `best_schedule_test`; `none` if none"),
            c("runs", Int, "test runs with a finite score"),
            c("diverged", Int, "test runs without one"),
            c("score_mean", Float, "mean score over the runs"),
            c("score_ci", Float, "its t-interval half-width"),
            c("meta_minus_method", Float, "mean paired difference meta − method over the runs where both are finite (empty for meta)"),
            c("meta_minus_method_ci", Float, "its t-interval half-width (empty for meta)"),
            c("pairs", Int, "the pairs behind it (0 for meta)"),
            c("p_value", Float, "two-sided paired t-test p-value (empty for meta)"),
        ],
    },
    TableDoc {
        file: "pooled.csv",
        doc: "One row per (test architecture, method), then each replicate's best fixed λ on validation \
              (`best_fixed_validation`): the method's score and meta − method pooled over the crossed \
              design replicate × test run (two-way random-effects variance components, Satterthwaite df; \
              runs not finite in every replicate left out). With one replicate, the paired t-test over runs.",
        columns: &[
            c("architecture", Text, "the test architecture"),
            c("seen_in_training", Bool, "whether it is in q"),
            c("method", Text, "the method, or `best_fixed_validation` (each replicate's own best fixed λ)"),
            c("baseline_of", Text, "the claim roles it plays in every replicate, `;`-separated: `meta`, `best_fixed_validation`, `best_fixed_test`, `random`, `best_schedule_test`; `none` if none"),
            c("replicates", Int, "replicates in the design"),
            c("runs", Int, "test runs in the design (finite in every replicate)"),
            c("dropped_runs", Int, "test runs left out (not finite in some replicate)"),
            c("score_mean", Float, "the method's mean score over the design"),
            c("score_ci", Float, "its interval's half-width"),
            c("meta_minus_method", Float, "mean of meta − method over the design (empty for meta)"),
            c("meta_minus_method_ci", Float, "its interval's half-width (empty for meta)"),
            c("df", Float, "Satterthwaite degrees of freedom of the difference's interval (meta's row: of the score's)"),
            c("p_value", Float, "two-sided p-value of meta − method against 0 (empty for meta)"),
            c("var_replicate", Float, "the variance component of replicates (truncated at 0), of the difference (meta's row: of its score)"),
            c("var_run", Float, "the variance component of test runs (truncated at 0)"),
            c("var_residual", Float, "the interaction/residual variance component"),
        ],
    },
    TableDoc {
        file: "aggregates.csv",
        doc: "One row per method, then the composites `best_fixed` and `best_schedule` (each test \
              architecture's best on its test runs): aggregate statistics of the runs' scores over the \
              test architectures (the strata), with stratified bootstrap percentile intervals at \
              `aggregates.level` (`[aggregates]`; the book's \"Aggregates\" chapter).",
        columns: &[
            c("method", Text, "the method, or `best_fixed` / `best_schedule`"),
            c("strata", Int, "the test architectures aggregated over"),
            c("scores", Int, "the runs' scores behind the row (meta: every replicate's runs)"),
            c("diverged", Int, "of them, runs that diverged (scored −∞)"),
            c("mean", Float, "the mean normalised score (−inf when a run diverged)"),
            c("mean_lo", Float, "its interval's lower end"),
            c("mean_hi", Float, "its interval's upper end"),
            c("median", Float, "the median over the test architectures of their mean normalised score (rliable's)"),
            c("median_lo", Float, "its interval's lower end"),
            c("median_hi", Float, "its interval's upper end"),
            c("iqm", Float, "the interquartile mean: the mean of the middle half of the sorted scores (⌊n/4⌋ trimmed each end)"),
            c("iqm_lo", Float, "its interval's lower end"),
            c("iqm_hi", Float, "its interval's upper end"),
            c("optimality_gap", Float, "γ − mean(min(x, γ)); empty without a γ"),
            c("optimality_gap_lo", Float, "its interval's lower end"),
            c("optimality_gap_hi", Float, "its interval's upper end"),
            c("p_meta_better", Float, "P(meta > method): per architecture the Mann–Whitney U/(n·m) of meta's runs against the method's (ties ½), averaged; empty for meta"),
            c("p_meta_better_lo", Float, "its interval's lower end"),
            c("p_meta_better_hi", Float, "its interval's upper end"),
            c("normalisation", Text, "`fixed_range` ((x − worst)/(best − worst) of the fixed λ's mean scores, per architecture) or `raw`"),
        ],
    },
    TableDoc {
        file: "scores.csv",
        doc: "Every score the aggregates read: one row per (method or composite, test architecture, \
              replicate, run), in the order the bootstrap reads them. `trmeta aggregate` pools these \
              files across experiments (one stratum per environment × architecture).",
        columns: &[
            c("environment", Text, "the environment"),
            c("architecture", Text, "the test architecture (a stratum)"),
            c("seen_in_training", Bool, "whether the meta-dataset was collected with this architecture"),
            c("method", Text, "the method, or `best_fixed` / `best_schedule`"),
            c("source", Text, "the method whose runs these are (a composite's pick on this architecture; else the method)"),
            c("replicate", Text, "meta's replicate whose model drove the run (`0`, `1`, …); `all` for a baseline, whose runs every replicate shares"),
            c("run", Int, "the test run (task, initial policy and rollout noise shared by every method)"),
            c("score", Float, "the run's score under `aggregates.metric` (−inf when it diverged)"),
            c("normalised", Float, "the score as aggregated: (score − worst)/(best − worst) under `fixed_range`, the score under `raw`"),
            c("normalisation", Text, "`fixed_range` or `raw`"),
        ],
    },
    TableDoc {
        file: "importance.csv",
        doc: "One row per input of replicate 0's chosen FQI model (the metafeatures it sees, then \
              `log10_lambda`): what the meta-model relies on (the book's \"Aggregates\" chapter).",
        columns: &[
            c("environment", Text, "the environment"),
            c("input", Text, "the Table 1 metafeature, or `log10_lambda`"),
            c("impurity", Float, "the forest's impurity importance (mean over trees of the normalised decrease of squared error at the input's splits, on the meta-dataset's last-iteration targets; sums to 1)"),
            c("impurity_rank", Int, "its rank, 1 = largest"),
            c("permutation", Float, "the increase of the model's mean squared error on the validation sessions' transitions when the input is shuffled (mean of 5 shuffles)"),
            c("permutation_rank", Int, "its rank, 1 = largest"),
            c("model", Text, "the model `fqi(<H>,<ψ>)`"),
        ],
    },
    TableDoc {
        file: "runs.csv",
        doc: "Every test session, step by step: one row per (architecture, method, run, step).",
        columns: &[
            c("architecture", Text, "the test architecture"),
            c("seen_in_training", Bool, "whether it is in q"),
            c("method", Text, "the method (meta: replicate 0's model; the other replicates' sessions are summarised in replicates.csv)"),
            c("run", Int, "the test run: the same task, initial policy and rollout noise for every method"),
            STEPS[0], STEPS[1], STEPS[2], STEPS[3], STEPS[4], STEPS[5], STEPS[6], STEPS[7], STEPS[8],
            STEPS[9], STEPS[10],
            TASK,
        ],
    },
    TableDoc {
        file: "validation_runs.csv",
        doc: "Every validation session, step by step: one row per (candidate, task, architecture, run, step).",
        columns: &[
            c("candidate", Text, "`fqi(<H>,<ψ>)` or `fixed:<λ>` (replicate 0's validation)"),
            c("task", Int, "the validation task"),
            c("architecture", Text, "the validation architecture"),
            c("run", Int, "the run: the same initial policy and rollout noise for every candidate"),
            STEPS[0], STEPS[1], STEPS[2], STEPS[3], STEPS[4], STEPS[5], STEPS[6], STEPS[7], STEPS[8],
            STEPS[9], STEPS[10],
            TASK,
        ],
    },
    TableDoc {
        file: "figures.csv",
        doc: "Every point the figures draw, one row per (figure, series, point): `trmeta figures DIR` \
              renders the SVGs from this table alone.",
        columns: &[
            c("figure", Text, "the SVG's path in the results directory (`figures/<arch>-return.svg`, `…-lambda.svg`)"),
            c("title", Text, "the figure's title"),
            c("x_label", Text, "the x axis label"),
            c("y_label", Text, "the y axis label (with the CI level and the runs behind each curve)"),
            c("log_y", Bool, "whether the y axis is logarithmic (λ)"),
            c("series", Text, "the legend entry (method, and for meta with replicates how it is pooled)"),
            c("colour", Int, "the palette index (one per method, the same in every figure)"),
            c("x", Float, "the step"),
            c("y", Float, "the curve: mean return, or the geometric mean of λ (empty: no value)"),
            c("lo", Float, "the band's lower edge (CI of the mean return, exp of the CI of ln λ)"),
            c("hi", Float, "the band's upper edge"),
        ],
    },
    TableDoc {
        file: "dataset.csv",
        doc: "The meta-dataset of replicate 0: one row per tuple ⟨φ_t, λ_t, l_t, φ_{t+1}, last⟩ in (session, step) order.",
        columns: &[
            c("session", Int, "the collect session"),
            c("step", Int, "t within the session"),
            c("architecture", Text, "the session's architecture, drawn from q"),
            TASK,
            c("<feature>", Float, "φ_t: the metafeatures of Table 1 at step t (`h_s_t`, …, `kl_next_given_sa_prev_t`), then `return_mean` and `return_var` of B_t"),
            c("lambda", Float, "λ_t, drawn from the λ range"),
            c("reward", Float, "the meta-reward l_t = Ĵ(B_{t+1}) − Ĵ(B_t)"),
            c("next_<feature>", Float, "φ_{t+1}, the same features at step t + 1"),
            c("last", Bool, "whether t is the session's last step (no bootstrap beyond it)"),
        ],
    },
];

/// The dictionary entry of `column` of `file` (families matched by their prefix).
pub fn lookup(file: &str, column: &str, features: &[&str]) -> Option<Column> {
    let table = TABLES.iter().find(|t| t.file == file)?;
    let is_feature = |n: &str| features.contains(&n);
    table.columns.iter().copied().find(|col| match col.name {
        "task_<name>" => column.starts_with("task_"),
        "<feature>" => is_feature(column),
        "next_<feature>" => column.strip_prefix("next_").is_some_and(is_feature),
        name => name == column,
    })
}

/// The dictionary as plain text (`trmeta columns`), or of one table.
pub fn render_text(file: Option<&str>) -> Option<String> {
    let mut out = String::new();
    for t in TABLES.iter().filter(|t| file.is_none_or(|f| f == t.file)) {
        let _ = writeln!(out, "{}: {}", t.file, t.doc);
        let width = t
            .columns
            .iter()
            .map(|c| c.name.chars().count())
            .max()
            .unwrap_or(0);
        for col in t.columns {
            let pad = width - col.name.chars().count();
            let _ = writeln!(
                out,
                "  {}{}  {:<5}  {}",
                col.name,
                " ".repeat(pad),
                col.kind.name(),
                col.doc
            );
        }
        out.push('\n');
    }
    (!out.is_empty()).then_some(out)
}

/// The dictionary as the book's Markdown page.
pub fn render_markdown() -> String {
    let mut out = String::from(
        "# Result tables\n\n\
         <!-- Generated by `trmeta columns --markdown`; a test checks it is current. -->\n\n\
         Every run writes these CSV files into `results/<spec>/<profile>/` (also `summary.md`, \
         `claims.md`, `manifest.json` and `figures/`). Types are as pandas reads them: `int`, \
         `bool` (`true`/`false`) and `text` cells are never empty (a stated value stands for \
         \"not applicable\"), so a column's dtype never depends on the data; `float` cells are \
         shortest round-trip decimals, **empty where no value exists** (read as NaN; the column \
         stays float64). Rows are in a fixed order and bytes are identical across threads, \
         shards and CPUs.\n\n",
    );
    for t in TABLES {
        let _ = writeln!(out, "## `{}`\n\n{}\n", t.file, t.doc);
        out.push_str("| column | type | meaning |\n| --- | --- | --- |\n");
        for col in t.columns {
            let _ = writeln!(
                out,
                "| `{}` | {} | {} |",
                col.name,
                col.kind.name(),
                col.doc.replace('|', "\\|")
            );
        }
        out.push('\n');
    }
    out
}
