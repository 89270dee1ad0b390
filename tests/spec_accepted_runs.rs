//! A spec that validation accepts does not fail for a reason the spec alone determines: 100
//! random smoke-sized specs (every environment, depth, activation, λ range and grid form,
//! inner settings, baselines, claims, replicates), drawn from a fixed seed, are each either
//! refused by validation or run through every stage and the report without an error.

use trmeta::engine::{self, Options};
use trmeta::experiment;
use trmeta::report::{render_results, RunFacts};
use trmeta::rng::Rng;
use trmeta::spec::parse_str;

/// Picks one of `xs`.
fn pick<'a, T>(rng: &mut Rng, xs: &'a [T]) -> &'a T {
    let i = ((rng.uniform01() * xs.len() as f64) as usize).min(xs.len() - 1);
    &xs[i]
}

fn arch(rng: &mut Rng) -> String {
    let depth = *pick(rng, &[0usize, 1, 2, 3]);
    let widths: Vec<String> = (0..depth)
        .map(|_| pick(rng, &[1usize, 2, 3, 5, 8]).to_string())
        .collect();
    let act = pick(
        rng,
        &["", ", activation = \"relu\"", ", activation = \"tanh\""],
    );
    format!("{{ hidden = [{}]{act} }}", widths.join(", "))
}

/// One random small spec.
fn random_spec(rng: &mut Rng, i: usize) -> String {
    let env = *pick(rng, &["elikoeidis", "minigolf", "cartpole"]);
    let horizon = match env {
        "elikoeidis" => 1,
        _ => *pick(rng, &[1usize, 3, 8]),
    };
    let gamma = pick(rng, &["1.0", "0.9", "0.99"]);
    let (lo, hi) = *pick(rng, &[(1e-3, 1.0), (0.01, 10.0), (0.5, 0.6)]);
    let lambda = if rng.uniform01() < 0.5 {
        format!("{{ log_uniform = [{lo}, {hi}] }}")
    } else {
        format!("{{ uniform = [{lo}, {hi}] }}")
    };
    let grid = if rng.uniform01() < 0.5 {
        format!("{{ count = {} }}", pick(rng, &[2usize, 3, 5]))
    } else {
        format!("[{lo}, {hi}]")
    };
    let train: Vec<String> = (0..*pick(rng, &[1usize, 2])).map(|_| arch(rng)).collect();
    let test: Vec<String> = (0..*pick(rng, &[1usize, 2])).map(|_| arch(rng)).collect();
    let fixed = pick(rng, &["[0.01]", "[0.1, 1.0]", "[1e-3, 0.5, 5.0]"]);
    let random = pick(rng, &["true", "false"]);
    let schedule = pick(rng, &["[]", "[{ lambda0 = 1.0, kappa = 0.5 }]"]);
    let claim = pick(
        rng,
        &[
            "",
            "[[claims]]\nkind = \"meta_ge_best_fixed\"\ndelta = 0.1\nrequired = false\n",
            "[[claims]]\nkind = \"meta_beats_best_fixed\"\nbest_by = \"test\"\nrequired = false\n",
            "[[claims]]\nkind = \"meta_ge_random\"\ndelta = { relative = 0.1 }\nrequired = false\n",
            "[[claims]]\nkind = \"meta_beats_best_schedule\"\nbest_by = \"test\"\nholds_if = \"both\"\nreplicate_fraction = 0.5\nrequired = false\n",
        ],
    );
    format!(
        r#"name = "random-{i}"
seed = {seed}
replicates = {replicates}
[env]
kind = "{env}"
horizon = {horizon}
gamma = {gamma}
[policy]
init_mean = {init_mean}
init_std = {init_std}
train = [{train}]
test = [{test}]
[inner]
algorithm = "{algorithm}"
trajectories = {trajectories}
cg_iterations = {cg}
cg_damping = {damping}
line_search_steps = {ls}
gae_lambda = {gae}
baseline = "{baseline}"
[meta]
lambda = {lambda}
grid = {grid}
knn_k = {knn}
sample_cap = {cap}
[dataset]
sessions = {sessions}
steps = {dsteps}
[fqi]
horizon = {fh}
min_split = {ms}
trees = {trees}
[validation]
tasks = 1
runs = 1
steps = {vsteps}
criterion = "{criterion}"
[test]
runs = {truns}
steps = {tsteps}
fixed = {fixed}
random = {random}
schedule = {schedule}
{claim}"#,
        seed = i * 7919 + 3,
        replicates = pick(rng, &[1usize, 1, 2]),
        init_mean = pick(rng, &["0.0", "1.0", "2.5"]),
        init_std = pick(rng, &["0.1", "1.0", "3.0"]),
        train = train.join(", "),
        test = test.join(", "),
        algorithm = pick(rng, &["trpo", "xtrpo"]),
        trajectories = pick(rng, &[1usize, 2, 4]),
        cg = pick(rng, &[1usize, 3]),
        damping = pick(rng, &["0.0", "0.1"]),
        ls = pick(rng, &[0usize, 2, 5]),
        gae = pick(rng, &["0.0", "0.97", "1.0"]),
        baseline = pick(rng, &["none", "linear"]),
        knn = pick(rng, &[1usize, 2, 4]),
        cap = pick(rng, &[2usize, 20, 100]),
        sessions = pick(rng, &[1usize, 2, 3]),
        dsteps = pick(rng, &[1usize, 2]),
        fh = pick(rng, &["[1]", "[1, 2]"]),
        ms = pick(rng, &["[0.5]", "[1e-3, 1.0]"]),
        trees = pick(rng, &[1usize, 2]),
        vsteps = pick(rng, &[1usize, 2]),
        criterion = pick(rng, &["mean_return", "final_return"]),
        truns = pick(rng, &[2usize, 3]),
        tsteps = pick(rng, &[1usize, 2]),
    )
}

#[test]
fn every_accepted_random_spec_runs_every_stage_and_its_report() {
    let mut rng = Rng::new(20261216);
    let (mut accepted, mut refused) = (0, 0);
    for i in 0..100 {
        let text = random_spec(&mut rng, i);
        let spec = match parse_str(&text, &format!("random-{i}.toml"), None, &[]) {
            Ok(s) => s,
            Err(e) => {
                refused += 1;
                if std::env::var_os("SHOW_REFUSED").is_some() {
                    eprintln!("{}", e.message());
                }
                continue;
            }
        };
        accepted += 1;
        let x = experiment::lower(&spec);
        let store = tempfile::tempdir().expect("tempdir");
        let opts = Options {
            threads: Some(1),
            quiet: true,
            ..Options::new(store.path())
        };
        let run = engine::run_experiment(&x, &opts)
            .unwrap_or_else(|e| panic!("accepted spec failed to run: {e}\n{text}"));
        let outcome = run.outcome.expect("an unsharded run has an outcome");
        render_results(&outcome, &RunFacts::new())
            .unwrap_or_else(|e| panic!("accepted spec failed to report: {e}\n{text}"));
    }
    eprintln!("{accepted} accepted and run, {refused} refused by validation");
    assert!(
        accepted >= 40,
        "the generator should mostly make valid specs"
    );
}
