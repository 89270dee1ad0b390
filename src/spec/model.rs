//! `[env] model = "envs/X.toml"`: the model file read (at most [`MAX_TEXT`] bytes, UTF-8)
//! and compiled while the spec loads, so that validation checks the task distributions
//! against the model's parameters; the model's errors are located in the model file and
//! rendered as the spec's own are.

use std::io::Read;
use std::path::Path;
use std::sync::Arc;

use super::error::{Loc, SourceId, Sources, SpecError};
use super::tree::Node;
use super::types::{LoadedModel, Spec};
use crate::env::model::{Model, ModelError, MAX_TEXT};

/// Reads and compiles the model `spec.env.model` names (relative to the spec's directory)
/// into `spec.env.loaded`; nothing without a `model`.
pub(super) fn load(spec: &mut Spec, root: &Node, sources: &Sources) -> Result<(), SpecError> {
    let Some(rel) = spec.env.model.clone() else {
        return Ok(());
    };
    let path = Path::new(sources.file_name)
        .parent()
        .unwrap_or(Path::new(""))
        .join(&rel);
    let shown = path.display().to_string();
    let at = root
        .find(&["env".to_string(), "model".to_string()])
        .and_then(|n| n.loc.clone());
    let refuse = |message: String| SpecError {
        diagnostics: vec![sources.diagnostic(at.as_ref(), message, vec![])],
    };
    let bytes = read_bounded(&path).map_err(|e| {
        refuse(format!(
            "in `env.model`: cannot read model file {shown}: {e}"
        ))
    })?;
    if bytes.len() > MAX_TEXT {
        return Err(refuse(format!(
            "in `env.model`: model file {shown} is larger than {MAX_TEXT} bytes"
        )));
    }
    let text = super::utf8_text(bytes, &shown, "a model file")?;
    let model = Model::compile(&text).map_err(|e| located(&shown, &text, e))?;
    spec.env.loaded = Some(LoadedModel {
        path: shown,
        model: Arc::new(model),
    });
    Ok(())
}

/// At most one byte more than [`MAX_TEXT`] of the file: a huge file is refused without
/// reading it whole.
fn read_bounded(path: &Path) -> std::io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(MAX_TEXT as u64 + 1)
        .read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// A model error at its line and column in the model file.
fn located(file_name: &str, text: &str, e: ModelError) -> SpecError {
    let sources = Sources {
        file_name,
        file_text: text,
        sets: &[],
    };
    let loc = Loc::new(SourceId::File, e.span);
    SpecError {
        diagnostics: vec![sources.diagnostic(Some(&loc), e.message, e.notes)],
    }
}
