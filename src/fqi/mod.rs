//! Extra Trees (scikit-learn semantics) and Fitted-Q Iteration over the λ grid. Owner:
//! metafeatures/FQI issue. (Interface stub.)

/// One meta-transition ⟨φ_t, λ_t, l_t, φ_{t+1}, last⟩.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    pub phi: Vec<f64>,
    pub lambda: f64,
    pub reward: f64,
    pub next_phi: Vec<f64>,
    pub last: bool,
}
