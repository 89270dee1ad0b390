//! Inner tasks: Elikoeidis, Minigolf, Cartpole. Owner: inner-RL issue. (Interface stub.)

/// Which inner environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EnvKind {
    Elikoeidis,
    Minigolf,
    Cartpole,
}

/// One task instance of one environment (its parameters fixed).
#[derive(Clone, Debug, PartialEq)]
pub struct Env {}

impl Env {
    /// The task with the given named scalar parameters; unnamed ones take their defaults.
    pub fn new(_kind: EnvKind, _params: &[(&str, f64)]) -> Result<Env, String> {
        todo!()
    }
}
