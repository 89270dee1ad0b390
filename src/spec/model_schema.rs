//! The JSON Schema (draft-07) of a model file (`specs/envs/*.toml`, `trmeta schema --model`),
//! written out by hand: the model's tables are read with their spans (`toml::Spanned`), which
//! schemars cannot describe. `tests/spec_env_model_schema.rs` checks it against the loader:
//! every key the paper's models use is in it, and every property it lists is accepted.

use serde_json::{json, Value};

/// The model schema's `$id`.
pub const MODEL_SCHEMA_ID: &str = "urn:trmeta:model-schema";

/// The JSON Schema of a model file, pretty-printed with a trailing newline.
pub fn model_json_schema() -> String {
    let expr = |d: &str| json!({ "type": "string", "description": d });
    let number_or_expr = |d: &str| json!({ "type": ["number", "string"], "description": d });
    let schema: Value = json!({
        "$schema": "http://json-schema.org/draft-07/schema#",
        "$id": MODEL_SCHEMA_ID,
        "title": "trmeta environment model",
        "description": "An environment declared in a file: task parameters, state, observations, action bounds and the step, in trmeta's expression language (arithmetic, ^, comparisons, and/or/not, if … then … else …, min max clamp abs sqrt exp ln sin cos tan atan2 tanh floor, pi, e; draws normal(), uniform(a, b), truncnormal(sd, limit)).",
        "type": "object",
        "additionalProperties": false,
        "required": ["name", "horizon", "gamma", "state", "action", "step"],
        "properties": {
            "name": { "type": "string", "description": "The environment's name (the tables' `env` column)." },
            "description": { "type": "string", "description": "Free text." },
            "horizon": { "type": "integer", "minimum": 1, "maximum": 1000000, "description": "Default episode horizon." },
            "gamma": { "type": "number", "exclusiveMinimum": 0, "maximum": 1, "description": "Default discount γ, in (0, 1]." },
            "constants": {
                "type": "array",
                "items": expr("`name = expression` of numbers known before any task; may use pi, e and the constants above it."),
                "description": "Named constants, in order."
            },
            "param": {
                "type": "array",
                "description": "Task parameters, in their fixed order.",
                "items": {
                    "type": "object",
                    "additionalProperties": false,
                    "required": ["name", "default"],
                    "properties": {
                        "name": { "type": "string" },
                        "default": { "type": "number", "description": "The value of a task that does not name the parameter; must be allowed." },
                        "allowed": {
                            "type": "array",
                            "items": expr("`> a`, `>= a`, `< b`, `<= b`, `[a, b]`, `(a, b)`, `[a, b)`, `(a, b]` or `finite`; the ends are constant expressions."),
                            "description": "A union of disjoint intervals in increasing order (default: any finite value)."
                        },
                        "why": { "type": "string", "description": "Why the values are restricted (shown in errors)." }
                    }
                }
            },
            "state": {
                "type": "array",
                "minItems": 1,
                "description": "State variables, in their fixed order (the order of the initial draws).",
                "items": {
                    "type": "object",
                    "additionalProperties": false,
                    "required": ["name", "init"],
                    "properties": {
                        "name": { "type": "string" },
                        "init": expr("The initial value: an expression of the task parameters that may draw."),
                        "scale": { "type": "number", "exclusiveMinimum": 0, "description": "The fixed scale the policy divides the observation by, when the observations are the state." }
                    }
                }
            },
            "observation": {
                "type": "array",
                "description": "Observations (default: the state itself, each variable with its `scale`).",
                "items": {
                    "type": "object",
                    "additionalProperties": false,
                    "required": ["name", "value", "scale"],
                    "properties": {
                        "name": { "type": "string" },
                        "value": expr("An expression of the state and the task parameters."),
                        "scale": { "type": "number", "exclusiveMinimum": 0 }
                    }
                }
            },
            "action": {
                "type": "object",
                "additionalProperties": false,
                "required": ["dim", "low", "high"],
                "description": "The action: a raw action is clipped to [low, high] per component, NaN to low.",
                "properties": {
                    "dim": { "type": "integer", "minimum": 1, "maximum": 32, "description": "Action dimension d_a." },
                    "names": { "type": "array", "items": { "type": "string" }, "description": "Component names (default `a`, or `a1`, `a2`, …)." },
                    "low": { "type": "array", "items": number_or_expr("A number or an expression of the task parameters.") },
                    "high": { "type": "array", "items": number_or_expr("A number or an expression of the task parameters.") }
                }
            },
            "step": {
                "type": "object",
                "additionalProperties": false,
                "required": ["reward", "done"],
                "description": "One transition.",
                "properties": {
                    "assign": {
                        "type": "array",
                        "items": expr("`name = expression`: `x' = …` is state x's next value (unassigned: unchanged), other names are intermediates."),
                        "description": "Ordered assignments."
                    },
                    "reward": expr("The reward (after every assignment)."),
                    "done": expr("Whether the step ends the episode: a truth value.")
                }
            }
        }
    });
    let mut s =
        serde_json::to_string_pretty(&schema).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    s.push('\n');
    s
}
