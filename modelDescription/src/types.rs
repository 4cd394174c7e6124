//! The public model of an FMI 2.0 `modelDescription.xml` (schema `fmi2ModelDescription.xsd`).
//!
//! Attributes that are optional in the XSD and have no schema default are `Option`s; attributes with
//! a schema default (the CoSimulation flags, `relativeQuantity`, BaseUnit exponents, ...) hold the
//! default value when absent.

/// Root element `fmiModelDescription`.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    pub fmi_version: String,
    pub model_name: String,
    pub guid: String,
    pub description: Option<String>,
    pub author: Option<String>,
    pub version: Option<String>,
    pub copyright: Option<String>,
    pub license: Option<String>,
    pub generation_tool: Option<String>,
    pub generation_date_and_time: Option<String>,
    /// `flat` or `structured` (XSD default `flat` when absent).
    pub variable_naming_convention: Option<String>,
    pub number_of_event_indicators: Option<u32>,
    pub co_simulation: Option<CoSimulation>,
    pub model_exchange: Option<ModelExchange>,
    pub unit_definitions: Vec<Unit>,
    pub type_definitions: Vec<SimpleType>,
    pub log_categories: Vec<LogCategory>,
    pub default_experiment: Option<DefaultExperiment>,
    pub model_variables: Vec<ScalarVariable>,
    pub model_structure: ModelStructure,
}

impl Default for ModelDescription {
    /// An empty description with `fmiVersion="2.0"`.
    fn default() -> Self {
        ModelDescription {
            fmi_version: "2.0".to_string(),
            model_name: String::new(),
            guid: String::new(),
            description: None,
            author: None,
            version: None,
            copyright: None,
            license: None,
            generation_tool: None,
            generation_date_and_time: None,
            variable_naming_convention: None,
            number_of_event_indicators: None,
            co_simulation: None,
            model_exchange: None,
            unit_definitions: Vec::new(),
            type_definitions: Vec::new(),
            log_categories: Vec::new(),
            default_experiment: None,
            model_variables: Vec::new(),
            model_structure: ModelStructure::default(),
        }
    }
}

/// Element `CoSimulation`. Every flag is `false` (and the derivative order 0) when absent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CoSimulation {
    pub model_identifier: String,
    pub needs_execution_tool: bool,
    pub can_handle_variable_communication_step_size: bool,
    pub can_interpolate_inputs: bool,
    pub max_output_derivative_order: u32,
    /// Spelled `canRunAsynchronuously` in the XSD.
    pub can_run_asynchronuously: bool,
    pub can_be_instantiated_only_once_per_process: bool,
    pub can_not_use_memory_management_functions: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub provides_directional_derivative: bool,
}

impl CoSimulation {
    /// All flags false.
    pub fn new(model_identifier: impl Into<String>) -> Self {
        CoSimulation {
            model_identifier: model_identifier.into(),
            ..Default::default()
        }
    }
}

/// Element `ModelExchange` (kept minimal: the identifier and the flags).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelExchange {
    pub model_identifier: String,
    pub needs_execution_tool: bool,
    pub completed_integrator_step_not_needed: bool,
    pub can_be_instantiated_only_once_per_process: bool,
    pub can_not_use_memory_management_functions: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub provides_directional_derivative: bool,
}

/// `UnitDefinitions/Unit`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Unit {
    pub name: String,
    pub base_unit: Option<BaseUnit>,
    pub display_units: Vec<DisplayUnit>,
}

/// `Unit/BaseUnit`: exponents of the SI base units, and `value_SI = factor * value + offset`.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseUnit {
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub k: i32,
    pub mol: i32,
    pub cd: i32,
    pub rad: i32,
    pub factor: f64,
    pub offset: f64,
}

impl Default for BaseUnit {
    /// All exponents 0, factor 1, offset 0 (the XSD defaults).
    fn default() -> Self {
        BaseUnit {
            kg: 0,
            m: 0,
            s: 0,
            a: 0,
            k: 0,
            mol: 0,
            cd: 0,
            rad: 0,
            factor: 1.0,
            offset: 0.0,
        }
    }
}

/// `Unit/DisplayUnit`: `value_display = factor * value_unit + offset` (FMI 2.0 section 2.2.2).
#[derive(Debug, Clone, PartialEq)]
pub struct DisplayUnit {
    pub name: String,
    pub factor: f64,
    pub offset: f64,
}

impl DisplayUnit {
    pub fn new(name: impl Into<String>, factor: f64, offset: f64) -> Self {
        DisplayUnit {
            name: name.into(),
            factor,
            offset,
        }
    }
}

/// `TypeDefinitions/SimpleType`.
#[derive(Debug, Clone, PartialEq)]
pub struct SimpleType {
    pub name: String,
    pub description: Option<String>,
    pub kind: SimpleTypeKind,
}

/// The type element of a `SimpleType`.
#[derive(Debug, Clone, PartialEq)]
pub enum SimpleTypeKind {
    Real {
        quantity: Option<String>,
        unit: Option<String>,
        display_unit: Option<String>,
        relative_quantity: bool,
        min: Option<f64>,
        max: Option<f64>,
        nominal: Option<f64>,
        unbounded: bool,
    },
    Integer {
        quantity: Option<String>,
        min: Option<i32>,
        max: Option<i32>,
    },
    Boolean,
    String,
    Enumeration {
        quantity: Option<String>,
        items: Vec<EnumerationItem>,
    },
}

/// `SimpleType/Enumeration/Item`.
#[derive(Debug, Clone, PartialEq)]
pub struct EnumerationItem {
    pub name: String,
    pub value: i32,
    pub description: Option<String>,
}

/// `LogCategories/Category`.
#[derive(Debug, Clone, PartialEq)]
pub struct LogCategory {
    pub name: String,
    pub description: Option<String>,
}

impl LogCategory {
    pub fn new(name: impl Into<String>, description: Option<&str>) -> Self {
        LogCategory {
            name: name.into(),
            description: description.map(str::to_string),
        }
    }
}

/// `DefaultExperiment`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DefaultExperiment {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
    pub step_size: Option<f64>,
}

/// `ModelVariables/ScalarVariable`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    pub name: String,
    pub value_reference: u32,
    pub description: Option<String>,
    /// XSD default `local`.
    pub causality: Causality,
    /// `None`: attribute absent, which means `continuous` (see [`ScalarVariable::effective_variability`]).
    pub variability: Option<Variability>,
    /// `None`: attribute absent; the default depends on causality and variability
    /// (see [`ScalarVariable::effective_initial`]).
    pub initial: Option<Initial>,
    pub can_handle_multiple_set_per_time_instant: Option<bool>,
    pub kind: VariableKind,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    #[default]
    Local,
    Independent,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

impl Causality {
    /// The XML attribute value.
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        }
    }

    /// Parses the XML attribute value.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "parameter" => Causality::Parameter,
            "calculatedParameter" => Causality::CalculatedParameter,
            "input" => Causality::Input,
            "output" => Causality::Output,
            "local" => Causality::Local,
            "independent" => Causality::Independent,
            _ => return None,
        })
    }
}

impl Variability {
    /// The XML attribute value.
    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }

    /// Parses the XML attribute value.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "constant" => Variability::Constant,
            "fixed" => Variability::Fixed,
            "tunable" => Variability::Tunable,
            "discrete" => Variability::Discrete,
            "continuous" => Variability::Continuous,
            _ => return None,
        })
    }
}

impl Initial {
    /// The XML attribute value.
    pub fn as_str(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }

    /// Parses the XML attribute value.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "exact" => Initial::Exact,
            "approx" => Initial::Approx,
            "calculated" => Initial::Calculated,
            _ => return None,
        })
    }
}

impl std::fmt::Display for Causality {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::fmt::Display for Variability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::fmt::Display for Initial {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The type element of a `ScalarVariable`.
#[derive(Debug, Clone, PartialEq)]
pub enum VariableKind {
    Real(RealAttrs),
    Integer(IntegerAttrs),
    Boolean { start: Option<bool> },
    String { start: Option<String> },
    Enumeration(EnumAttrs),
}

impl VariableKind {
    /// The value-reference space the variable lives in (Enumeration shares Integer's).
    pub fn var_type(&self) -> VarType {
        match self {
            VariableKind::Real(_) => VarType::Real,
            VariableKind::Integer(_) | VariableKind::Enumeration(_) => VarType::Integer,
            VariableKind::Boolean { .. } => VarType::Boolean,
            VariableKind::String { .. } => VarType::String,
        }
    }

    /// The element name: `Real`, `Integer`, `Boolean`, `String` or `Enumeration`.
    pub fn type_name(&self) -> &'static str {
        match self {
            VariableKind::Real(_) => "Real",
            VariableKind::Integer(_) => "Integer",
            VariableKind::Boolean { .. } => "Boolean",
            VariableKind::String { .. } => "String",
            VariableKind::Enumeration(_) => "Enumeration",
        }
    }

    /// Whether a `start` attribute is present.
    pub fn has_start(&self) -> bool {
        match self {
            VariableKind::Real(a) => a.start.is_some(),
            VariableKind::Integer(a) => a.start.is_some(),
            VariableKind::Boolean { start } => start.is_some(),
            VariableKind::String { start } => start.is_some(),
            VariableKind::Enumeration(a) => a.start.is_some(),
        }
    }
}

/// The four value-reference spaces of the FMI 2.0 C API (`fmi2GetReal`, `fmi2GetInteger`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VarType {
    Real,
    /// Integer and Enumeration variables.
    Integer,
    Boolean,
    String,
}

/// Attributes of `ScalarVariable/Real`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RealAttrs {
    pub declared_type: Option<String>,
    pub quantity: Option<String>,
    pub unit: Option<String>,
    pub display_unit: Option<String>,
    pub relative_quantity: bool,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub nominal: Option<f64>,
    pub unbounded: bool,
    pub start: Option<f64>,
    /// 1-based index of the variable this one is the derivative of.
    pub derivative: Option<u32>,
    pub reinit: bool,
}

/// Attributes of `ScalarVariable/Integer`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IntegerAttrs {
    pub declared_type: Option<String>,
    pub quantity: Option<String>,
    pub min: Option<i32>,
    pub max: Option<i32>,
    pub start: Option<i32>,
}

/// Attributes of `ScalarVariable/Enumeration`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EnumAttrs {
    /// Required by the XSD: the name of an Enumeration `SimpleType`.
    pub declared_type: String,
    pub quantity: Option<String>,
    pub min: Option<i32>,
    pub max: Option<i32>,
    pub start: Option<i32>,
}

impl ScalarVariable {
    /// A variable with no `variability`, `initial` or description; set them with the `with_*` methods.
    pub fn new(
        name: impl Into<String>,
        value_reference: u32,
        causality: Causality,
        kind: VariableKind,
    ) -> Self {
        ScalarVariable {
            name: name.into(),
            value_reference,
            description: None,
            causality,
            variability: None,
            initial: None,
            can_handle_multiple_set_per_time_instant: None,
            kind,
        }
    }

    /// A Real variable with an explicit variability, an optional unit and an optional start value.
    pub fn real(
        name: impl Into<String>,
        value_reference: u32,
        causality: Causality,
        variability: Variability,
        unit: Option<&str>,
        start: Option<f64>,
    ) -> Self {
        let kind = VariableKind::Real(RealAttrs {
            unit: unit.map(str::to_string),
            start,
            ..Default::default()
        });
        ScalarVariable::new(name, value_reference, causality, kind).with_variability(variability)
    }

    /// An Integer variable with an explicit variability.
    pub fn integer(
        name: impl Into<String>,
        value_reference: u32,
        causality: Causality,
        variability: Variability,
        start: Option<i32>,
    ) -> Self {
        let kind = VariableKind::Integer(IntegerAttrs {
            start,
            ..Default::default()
        });
        ScalarVariable::new(name, value_reference, causality, kind).with_variability(variability)
    }

    /// A Boolean variable with an explicit variability.
    pub fn boolean(
        name: impl Into<String>,
        value_reference: u32,
        causality: Causality,
        variability: Variability,
        start: Option<bool>,
    ) -> Self {
        ScalarVariable::new(
            name,
            value_reference,
            causality,
            VariableKind::Boolean { start },
        )
        .with_variability(variability)
    }

    /// A String variable with an explicit variability.
    pub fn string(
        name: impl Into<String>,
        value_reference: u32,
        causality: Causality,
        variability: Variability,
        start: Option<&str>,
    ) -> Self {
        ScalarVariable::new(
            name,
            value_reference,
            causality,
            VariableKind::String {
                start: start.map(str::to_string),
            },
        )
        .with_variability(variability)
    }

    /// An Enumeration variable of the given declared type, with an explicit variability.
    pub fn enumeration(
        name: impl Into<String>,
        value_reference: u32,
        causality: Causality,
        variability: Variability,
        declared_type: impl Into<String>,
        start: Option<i32>,
    ) -> Self {
        let kind = VariableKind::Enumeration(EnumAttrs {
            declared_type: declared_type.into(),
            start,
            ..Default::default()
        });
        ScalarVariable::new(name, value_reference, causality, kind).with_variability(variability)
    }

    pub fn with_description(mut self, description: impl Into<String>) -> Self {
        self.description = Some(description.into());
        self
    }

    pub fn with_variability(mut self, variability: Variability) -> Self {
        self.variability = Some(variability);
        self
    }

    pub fn with_initial(mut self, initial: Initial) -> Self {
        self.initial = Some(initial);
        self
    }

    /// The variability, `continuous` when the attribute is absent (XSD default).
    pub fn effective_variability(&self) -> Variability {
        self.variability.unwrap_or(Variability::Continuous)
    }

    /// The `initial` attribute, or its default from the FMI 2.0 table (section 2.2.7) when absent.
    /// `None` where no `initial` is allowed (inputs, independent) or the combination is illegal.
    pub fn effective_initial(&self) -> Option<Initial> {
        self.initial
            .or_else(|| default_initial(self.causality, self.effective_variability()))
    }

    /// The value-reference space of the variable.
    pub fn var_type(&self) -> VarType {
        self.kind.var_type()
    }

    /// The Real attributes, if the variable is Real.
    pub fn real_attrs(&self) -> Option<&RealAttrs> {
        match &self.kind {
            VariableKind::Real(a) => Some(a),
            _ => None,
        }
    }

    /// The `unit` of a Real variable (not resolved through its declared type).
    pub fn unit(&self) -> Option<&str> {
        self.real_attrs().and_then(|a| a.unit.as_deref())
    }
}

/// Default `initial` per the FMI 2.0 table (section 2.2.7): `None` where `initial` is not allowed
/// or the (causality, variability) pair is illegal.
pub fn default_initial(causality: Causality, variability: Variability) -> Option<Initial> {
    use Causality as C;
    use Variability as V;
    match (variability, causality) {
        (V::Constant, C::Output | C::Local) => Some(Initial::Exact),
        (V::Fixed | V::Tunable, C::Parameter) => Some(Initial::Exact),
        (V::Fixed | V::Tunable, C::CalculatedParameter | C::Local) => Some(Initial::Calculated),
        (V::Discrete | V::Continuous, C::Output | C::Local) => Some(Initial::Calculated),
        _ => None,
    }
}

/// `ModelStructure`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelStructure {
    pub outputs: Vec<Unknown>,
    pub derivatives: Vec<Unknown>,
    pub initial_unknowns: Vec<Unknown>,
}

/// `ModelStructure/*/Unknown`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Unknown {
    /// 1-based index into `ModelVariables`.
    pub index: u32,
    /// `None`: attribute absent (depends on everything); `Some(vec![])`: depends on nothing.
    pub dependencies: Option<Vec<u32>>,
    /// Each one of `dependent`, `constant`, `fixed`, `tunable`, `discrete`.
    pub dependencies_kind: Option<Vec<String>>,
}

impl Unknown {
    /// An unknown with no dependency information.
    pub fn new(index: u32) -> Self {
        Unknown {
            index,
            dependencies: None,
            dependencies_kind: None,
        }
    }
}

/// How bad a [`Problem`] is for an importer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Severity {
    /// The description breaks FMI 2.0 in a way that makes it ambiguous or unusable (a name or
    /// an alias set that is not unique, a number that is not finite, an index out of range, an
    /// illegal causality/variability/initial, a missing start value): an importer refuses it.
    Error,
    /// FMI 2.0 is broken (or a construct is legal but suspect) in a way an importer can work
    /// around: incomplete `ModelStructure` lists, undeclared units, a malformed date.
    Warning,
}

/// One violated FMI rule, found by [`ModelDescription::check`](crate::ModelDescription::check).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    pub severity: Severity,
    pub message: String,
}

impl Problem {
    /// An [`Severity::Error`].
    pub fn new(message: impl Into<String>) -> Self {
        Problem {
            severity: Severity::Error,
            message: message.into(),
        }
    }

    pub fn warning(message: impl Into<String>) -> Self {
        Problem {
            severity: Severity::Warning,
            message: message.into(),
        }
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// Why [`ModelDescription::from_xml`](crate::ModelDescription::from_xml) failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// Not well-formed XML, or not the expected structure.
    #[error("modelDescription XML: {0}")]
    Xml(String),
    /// `element` names the element, e.g. `ScalarVariable 'x'`.
    #[error("{element}: missing required attribute '{attribute}'")]
    Missing { element: String, attribute: String },
    #[error("{element}: attribute '{attribute}' has invalid value '{value}': {why}")]
    Invalid {
        element: String,
        attribute: String,
        value: String,
        why: String,
    },
    /// A required child element is absent, e.g. the type element of a ScalarVariable.
    #[error("{element}: missing required element <{child}>")]
    MissingElement { element: String, child: String },
}
