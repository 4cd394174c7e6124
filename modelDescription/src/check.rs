//! The FMI 2.0 rules of `shared/FMI.md`.

use crate::types::*;

/// Outputs with initial approx/calculated and calculated parameters: the InitialUnknowns of an FMU
/// without continuous states (FMI 2.0 section 2.2.8).
pub(crate) fn is_initial_unknown_without_states(v: &ScalarVariable) -> bool {
    match v.causality {
        Causality::Output => matches!(
            v.effective_initial(),
            Some(Initial::Approx | Initial::Calculated)
        ),
        Causality::CalculatedParameter => true,
        _ => false,
    }
}

pub(crate) fn check(md: &ModelDescription) -> Vec<Problem> {
    let mut p = Vec::new();
    if md.fmi_version != "2.0" {
        p.push(Problem::new(format!(
            "fmiVersion is '{}', expected '2.0'",
            md.fmi_version
        )));
    }
    p
}
