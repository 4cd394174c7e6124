//! FMI 2.0 `modelDescription.xml`: read ([`ModelDescription::from_xml`]), write
//! ([`ModelDescription::to_xml`]) and check the FMI rules ([`ModelDescription::check`]).
//!
//! Reading goes through private raw serde structs, so unknown attributes and elements (vendor
//! annotations) are ignored and a missing required attribute is reported by element and name.

mod check;
mod read;
mod types;
mod write;

pub use types::*;

impl ModelDescription {
    /// Parses an FMI 2.0 `modelDescription.xml`. Does not apply the FMI rules: see [`Self::check`].
    pub fn from_xml(xml: &str) -> Result<Self, Error> {
        read::from_xml(xml)
    }

    /// Writes FMI 2.0 XML (UTF-8), elements in XSD order; [`Self::from_xml`] reads it back equal.
    pub fn to_xml(&self) -> String {
        write::to_xml(self)
    }

    /// The violated FMI 2.0 rules; empty when the description is valid.
    pub fn check(&self) -> Vec<Problem> {
        check::check(self)
    }

    /// The variable with this name.
    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.model_variables.iter().find(|v| v.name == name)
    }

    /// The first variable with this value reference in the given value-reference space
    /// (Enumeration variables live in the Integer space).
    pub fn variable_by_vr(&self, kind: VarType, vr: u32) -> Option<&ScalarVariable> {
        self.model_variables
            .iter()
            .find(|v| v.value_reference == vr && v.var_type() == kind)
    }

    /// The variables with causality `output`, in `ModelVariables` order.
    pub fn outputs(&self) -> impl Iterator<Item = &ScalarVariable> {
        self.model_variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
    }

    /// The 1-based `ModelVariables` index of the named variable, as used in `ModelStructure`.
    pub fn index_of(&self, name: &str) -> Option<u32> {
        self.model_variables
            .iter()
            .position(|v| v.name == name)
            .map(|i| i as u32 + 1)
    }

    /// The variable at a 1-based `ModelStructure` index.
    pub fn variable_at(&self, index: u32) -> Option<&ScalarVariable> {
        (index as usize)
            .checked_sub(1)
            .and_then(|i| self.model_variables.get(i))
    }

    /// The `ModelStructure` FMI 2.0 requires for a co-simulation FMU without continuous states,
    /// derived from `ModelVariables`: every output in `Outputs`, and in `InitialUnknowns` the
    /// outputs with initial approx/calculated plus the calculated parameters. No dependency
    /// information (absent `dependencies` means "depends on everything", always correct).
    pub fn derived_model_structure(&self) -> ModelStructure {
        let mut s = ModelStructure::default();
        for (i, v) in self.model_variables.iter().enumerate() {
            let index = i as u32 + 1;
            if v.causality == Causality::Output {
                s.outputs.push(Unknown::new(index));
            }
            if check::is_initial_unknown_without_states(v) {
                s.initial_unknowns.push(Unknown::new(index));
            }
        }
        s
    }
}

impl ModelDescription {
    /// The `SimpleType` with this name.
    pub fn simple_type(&self, name: &str) -> Option<&SimpleType> {
        self.type_definitions.iter().find(|t| t.name == name)
    }

    /// The `Unit` with this name.
    pub fn unit(&self, name: &str) -> Option<&Unit> {
        self.unit_definitions.iter().find(|u| u.name == name)
    }

    /// The unit of a Real variable: its own `unit`, else its declared type's.
    pub fn unit_of<'a>(&'a self, v: &'a ScalarVariable) -> Option<&'a str> {
        let r = v.real_attrs()?;
        r.unit.as_deref().or_else(
            || match &self.simple_type(r.declared_type.as_deref()?)?.kind {
                SimpleTypeKind::Real { unit, .. } => unit.as_deref(),
                _ => None,
            },
        )
    }
}
