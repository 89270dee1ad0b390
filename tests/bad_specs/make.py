#!/usr/bin/env python3
"""Regenerates tests/bad_specs/*.toml: each is base.toml.in with exactly one defect.

Run from the repository root: python3 tests/bad_specs/make.py
A line `# trmeta-test: --profile NAME` or `# trmeta-test: --set PATH=VALUE` (after the
#:schema line) gives the loader's arguments; tests/spec_bad_specs.rs reads them.
"""
import pathlib

here = pathlib.Path(__file__).parent
base = (here / "base.toml.in").read_text()

cases = {
    # syntax
    "syntax_unclosed_table_header": [("[inner]", "[inner")],
    "syntax_missing_value": [("horizon = 20", "horizon =")],
    "syntax_duplicate_key": [("seed = 7\n", "seed = 7\nseed = 8\n")],
    "syntax_unterminated_string": [('kind = "minigolf"', 'kind = "minigolf')],
    # types
    "type_string_for_integer": [("trajectories = 8", 'trajectories = "eight"')],
    "type_float_for_integer": [("sessions = 4", "sessions = 4.5")],
    "type_negative_size": [("[dataset]\nsessions = 4\nsteps = 3", "[dataset]\nsessions = 4\nsteps = -3")],
    "type_number_for_list": [("fixed = [0.1, 1.0]", "fixed = 0.1")],
    "type_table_for_number": [("gamma = 1.0", "gamma = { value = 1.0 }")],
    "type_nan_damping": [("cg_damping = 0.1", "cg_damping = nan")],
    # unknown keys at every level
    "unknown_key_top_level": [("seed = 7", "sed = 7")],
    "unknown_key_inner": [("trajectories = 8", "trajectoris = 8")],
    "unknown_key_task_parameter": [("friction = 0.131", "frction = 0.131")],
    "unknown_key_architecture": [("{ hidden = [16] }]\ntest", "{ hiden = [16] }]\ntest")],
    "unknown_key_distribution": [("{ uniform = [0.7, 1.0] }", "{ unifrm = [0.7, 1.0] }")],
    "unknown_key_claim": [('architectures = "all"', 'architecturs = "all"')],
    "unknown_key_in_profile": [("test = { runs = 3 }", "test = { rns = 3 }"), ("HEADER", "# trmeta-test: --profile smoke")],
    "unknown_key_lambda_grid": [("grid = [0.01, 0.1, 1.0]", "grid = { cont = 3 }")],
    "unknown_value_env_kind": [('kind = "minigolf"', 'kind = "minigolff"')],
    "unknown_value_activation": [("{ hidden = [16] }]\ntest", '{ hidden = [16], activation = "sigmoid" }]\ntest')],
    "unknown_value_claim_architectures": [('architectures = "all"', 'architectures = "everything"')],
    "missing_key_trajectories": [("trajectories = 8\n", "")],
    # ranges and sizes
    "empty_lambda_grid": [("grid = [0.01, 0.1, 1.0]", "grid = []")],
    "empty_fqi_horizon_grid": [("horizon = [1, 3]", "horizon = []")],
    "lambda_min_not_below_max": [("log_uniform = [1e-2, 1.0]", "log_uniform = [2.0, 1.0]")],
    "lambda_grid_outside_range": [("grid = [0.01, 0.1, 1.0]", "grid = [0.01, 0.1, 3.0]")],
    "lambda_grid_count_below_two": [("grid = [0.01, 0.1, 1.0]", "grid = { count = 1 }")],
    "lambda_range_not_a_range": [("lambda = { log_uniform = [1e-2, 1.0] }", "lambda = { choice = [1e-2, 1.0] }")],
    "zero_trajectories": [("trajectories = 8", "trajectories = 0")],
    "zero_hidden_width": [("{ hidden = [16] }]\ntest", "{ hidden = [0] }]\ntest")],
    "uniform_min_not_below_max": [("{ uniform = [0.7, 1.0] }", "{ uniform = [1.0, 0.7] }")],
    "log_uniform_nonpositive_min": [("friction = 0.131", "friction = { log_uniform = [0.0, 0.2] }")],
    "gamma_above_one": [("gamma = 1.0", "gamma = 1.5")],
    "test_runs_below_two": [("[test]\nruns = 2", "[test]\nruns = 1")],
    "ci_level_as_percent": [("fixed = [0.1, 1.0]", "fixed = [0.1, 1.0]\nci_level = 90")],
    "duplicate_fixed_lambda": [("fixed = [0.1, 1.0]", "fixed = [0.1, 0.1]")],
    "claim_unknown_architecture_label": [('architectures = "all"', 'architectures = ["mlp(2,16)"]')],
    "claim_non_inferiority_without_delta": [('kind = "meta_beats_best_fixed"', 'kind = "meta_ge_best_fixed"')],
    "claim_superiority_with_delta": [('architectures = "all"', 'architectures = "all"\ndelta = 0.1')],
    "claim_negative_delta": [('kind = "meta_beats_best_fixed"', 'kind = "meta_ge_random"\ndelta = { relative = -0.1 }')],
    "claim_best_schedule_on_validation": [('kind = "meta_beats_best_fixed"', 'kind = "meta_beats_best_schedule"\nbest_by = "validation"')],
    "claim_replicate_fraction_above_one": [('architectures = "all"', 'architectures = "all"\nreplicate_fraction = 1.5')],
    "claim_delta_unknown_form": [('kind = "meta_beats_best_fixed"', 'kind = "meta_ge_best_fixed"\ndelta = { ratio = 0.1 }')],
    "uniform_three_bounds": [("putter_length = { uniform = [0.7, 1.0] }", "putter_length = { uniform = [0.7, 0.8, 1.0] }")],
    "grid_duplicate_not_adjacent": [("grid = [0.01, 0.1, 1.0]", "grid = [0.01, 0.1, 1.0, 0.01]")],
    "schedule_repeated": [("fixed = [0.1, 1.0]", "fixed = [0.1, 1.0]\nschedule = [{ lambda0 = 1.0, kappa = 0.8 }, { lambda0 = 1.0, kappa = 0.8 }]")],
    "train_architecture_twice": [("train = [{ hidden = [] }, { hidden = [16] }]", "train = [{ hidden = [] }, { hidden = [16] }, { hidden = [] }]")],
    "hidden_width_too_large": [("test = [{ hidden = [] }, { hidden = [32, 32] }]", "test = [{ hidden = [] }, { hidden = [32, 100000000] }]")],
    "hidden_layers_too_many": [("test = [{ hidden = [] }, { hidden = [32, 32] }]", "test = [{ hidden = [] }, { hidden = [4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4] }]")],
    "claim_repeated": [('kind = "meta_beats_best_fixed"\narchitectures = "all"\n', 'kind = "meta_beats_best_fixed"\narchitectures = "all"\n\n[[claims]]\nkind = "meta_beats_best_fixed"\n')],
    "table_given_as_array": [("test = [{ hidden = [] }, { hidden = [32, 32] }]", "test = [{ hidden = [] }, [[32, 32]]]")],
    "replicates_zero": [("seed = 7\n", "seed = 7\nreplicates = 0\n")],
    # task distributions against the environment's parameter rules (src/env/params.rs)
    "task_constant_outside_env_range": [("friction = 0.131\n", "friction = 0.131\nhole_size = 0.02\n")],
    "task_uniform_reaches_outside_env_range": [("{ uniform = [0.7, 1.0] }", "{ uniform = [-0.1, 1.0] }")],
    "validation_task_outside_env_range": [
        ("friction = 0.131\n", "friction = 0.131\n\n[env.validation_task]\nfriction = { uniform = [0.0, 0.2] }\n"),
    ],
    "test_task_choice_outside_env_range": [
        ("friction = 0.131\n", "friction = 0.131\n\n[env.test_task]\nnoise_scale = { choice = [0.3, 12.0] }\n"),
    ],
    "elikoeidis_c2_constant_in_the_gap": [
        ('kind = "minigolf"', 'kind = "elikoeidis"'),
        ("putter_length = { uniform = [0.7, 1.0] }\nfriction = 0.131", "c = [0.5, -0.5, 0.5, 1.0]"),
    ],
    "elikoeidis_c2_uniform_crosses_the_gap": [
        ('kind = "minigolf"', 'kind = "elikoeidis"'),
        ("putter_length = { uniform = [0.7, 1.0] }\nfriction = 0.131", "c = [0.5, { uniform = [-2.0, 3.0] }, 0.5, 1.0]"),
    ],
    "vector_parameter_wrong_length": [
        ('kind = "minigolf"', 'kind = "elikoeidis"'),
        ("putter_length = { uniform = [0.7, 1.0] }\nfriction = 0.131", "c = [0.5, 3.0, 0.5]"),
    ],
    "profiles_not_tables": [("[profiles.smoke]\ntest = { runs = 3 }", "[profiles]\nsmoke = 3")],
    "profile_value_out_of_range": [("test = { runs = 3 }", "test = { runs = 1 }"), ("HEADER", "# trmeta-test: --profile smoke")],
    # overrides
    "override_unknown_profile": [("HEADER", "# trmeta-test: --profile smok")],
    "override_path_through_value": [("HEADER", "# trmeta-test: --set test.runs.x=3")],
    "override_unknown_key": [("HEADER", "# trmeta-test: --set fqi.tres=10")],
    "override_value_syntax": [("HEADER", "# trmeta-test: --set fqi.horizon=[1,")],
    "override_unquoted_string": [("HEADER", "# trmeta-test: --set env.kind=cartpole")],
    "override_wrong_type": [("HEADER", '# trmeta-test: --set test.runs="many"')],
    "override_out_of_range": [("HEADER", "# trmeta-test: --set meta.lambda.log_uniform=[1e-2,1e-3]")],
    "override_without_equals": [("HEADER", "# trmeta-test: --set test.runs")],
    "override_index_into_array": [("HEADER", "# trmeta-test: --set claims.0.required=false")],
    "override_profiles_table": [("HEADER", "# trmeta-test: --set profiles.smoke.test.runs=1")],
    "override_second_set_is_bad": [("HEADER", "# trmeta-test: --set test.runs=4\n# trmeta-test: --set test.steps=0")],
}

for old in here.glob("*.toml"):
    old.unlink()
for name, edits in cases.items():
    text = base
    for old, new in edits:
        if old == "HEADER":
            first, rest = text.split("\n", 1)
            text = first + "\n" + new + "\n" + rest
            continue
        assert text.count(old) == 1, (name, old)
        text = text.replace(old, new)
    (here / f"{name}.toml").write_text(text)
print(len(cases), "bad specs")
