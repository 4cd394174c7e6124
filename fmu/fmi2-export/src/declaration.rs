//! The one declaration of a model's interface. The modelDescription.xml, the value references,
//! the GUID, the start values and the get/set dispatch are all derived from it, so the XML and
//! the binary cannot disagree.

use std::collections::HashSet;
use std::ffi::CString;

use model_description as md;
use model_description::{Causality, Initial, Variability};

use crate::hash;

/// Categories every FMU built with this crate declares, in this order, before the model's own.
/// Errors and warnings are logged whatever the settings; the others only when enabled.
pub const STANDARD_LOG_CATEGORIES: [(&str, &str); 7] = [
    (
        "logStatusWarning",
        "Messages with status fmi2Warning (always logged)",
    ),
    (
        "logStatusDiscard",
        "Messages with status fmi2Discard (always logged)",
    ),
    (
        "logStatusError",
        "Messages with status fmi2Error (always logged)",
    ),
    (
        "logStatusFatal",
        "Messages with status fmi2Fatal (always logged)",
    ),
    (
        "logInfo",
        "What the model runs (status fmi2OK), logged once at fmi2ExitInitializationMode",
    ),
    (
        "logFmiCalls",
        "Trace of the fmi2 calls that change the instance, with their arguments",
    ),
    ("logAll", "Enables every debug category"),
];

/// The optional FMI features; the others are fixed by this crate (no asynchronous steps, no
/// input interpolation, no output or directional derivatives, own memory management).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capabilities {
    /// `canHandleVariableCommunicationStepSize`.
    pub can_handle_variable_communication_step_size: bool,
    /// `canGetAndSetFMUstate`: when false, fmi2Get/Set/FreeFMUstate return fmi2Error.
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate`: when false, the three serialization functions return fmi2Error.
    pub can_serialize_fmu_state: bool,
}

impl Default for Capabilities {
    /// Everything this crate can do: variable steps, get/set and serialize the FMU state.
    fn default() -> Self {
        Capabilities {
            can_handle_variable_communication_step_size: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
        }
    }
}

/// Reads a value from the model.
pub type Getter<M, T> = Box<dyn Fn(&M) -> T + Send + Sync>;
/// Writes a value into the model; `Err` refuses it (the model must then be left unchanged).
pub type Setter<M, T> = Box<dyn Fn(&mut M, T) -> Result<(), String> + Send + Sync>;
/// Writes a String value into the model.
pub type StrSetter<M> = Box<dyn Fn(&mut M, &str) -> Result<(), String> + Send + Sync>;

/// Attributes every variable has.
#[derive(Clone, Debug)]
pub(crate) struct Common {
    pub name: String,
    pub description: Option<String>,
    pub causality: Causality,
    pub variability: Variability,
    /// As declared; `None` means the FMI default for (causality, variability).
    pub initial: Option<Initial>,
    pub value_reference: u32,
}

pub(crate) struct RealVar<M> {
    pub get: Getter<M, f64>,
    pub set: Option<Setter<M, f64>>,
    pub start: Option<f64>,
    pub unit: Option<String>,
    pub display_unit: Option<String>,
    pub quantity: Option<String>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub nominal: Option<f64>,
}

pub(crate) struct IntegerVar<M> {
    pub get: Getter<M, i32>,
    pub set: Option<Setter<M, i32>>,
    pub start: Option<i32>,
    pub quantity: Option<String>,
    pub min: Option<i32>,
    pub max: Option<i32>,
}

pub(crate) struct EnumVar<M> {
    pub declared_type: String,
    pub get: Getter<M, i32>,
    pub set: Option<Setter<M, i32>>,
    pub start: Option<i32>,
    pub min: Option<i32>,
    pub max: Option<i32>,
    /// The item values of `declared_type`, filled in by `build`.
    pub values: Vec<i32>,
}

pub(crate) struct BoolVar<M> {
    pub get: Getter<M, bool>,
    pub set: Option<Setter<M, bool>>,
    pub start: Option<bool>,
}

pub(crate) struct StringVar<M> {
    pub get: Getter<M, String>,
    pub set: Option<StrSetter<M>>,
    pub start: Option<String>,
}

pub(crate) enum Value<M> {
    Real(RealVar<M>),
    Integer(IntegerVar<M>),
    Enumeration(EnumVar<M>),
    Boolean(BoolVar<M>),
    String(StringVar<M>),
}

/// One declared variable: its attributes and its typed accessors.
pub struct Variable<M> {
    pub(crate) common: Common,
    pub(crate) value: Value<M>,
}

impl<M> Variable<M> {
    pub fn name(&self) -> &str {
        &self.common.name
    }
    pub fn description(&self) -> Option<&str> {
        self.common.description.as_deref()
    }
    pub fn causality(&self) -> Causality {
        self.common.causality
    }
    pub fn variability(&self) -> Variability {
        self.common.variability
    }
    /// The `initial` in force: as declared, else the FMI 2.0 default (`None` for inputs and the
    /// independent variable).
    pub fn initial(&self) -> Option<Initial> {
        self.common
            .initial
            .or_else(|| md::default_initial(self.common.causality, self.common.variability))
    }
    /// The value reference, in the space of [`Self::var_type`].
    pub fn value_reference(&self) -> u32 {
        self.common.value_reference
    }
    /// The value-reference space (Enumeration variables live in the Integer space).
    pub fn var_type(&self) -> md::VarType {
        match self.value {
            Value::Real(_) => md::VarType::Real,
            Value::Integer(_) | Value::Enumeration(_) => md::VarType::Integer,
            Value::Boolean(_) => md::VarType::Boolean,
            Value::String(_) => md::VarType::String,
        }
    }
    /// `Real`, `Integer`, `Boolean`, `String` or `Enumeration(<type>)`.
    pub fn type_label(&self) -> String {
        match &self.value {
            Value::Real(_) => "Real".into(),
            Value::Integer(_) => "Integer".into(),
            Value::Enumeration(e) => format!("Enumeration({})", e.declared_type),
            Value::Boolean(_) => "Boolean".into(),
            Value::String(_) => "String".into(),
        }
    }
    /// The start value as written in the XML, if any.
    pub fn start_text(&self) -> Option<String> {
        match &self.value {
            Value::Real(v) => v.start.map(|s| s.to_string()),
            Value::Integer(v) => v.start.map(|s| s.to_string()),
            Value::Enumeration(v) => v.start.map(|s| s.to_string()),
            Value::Boolean(v) => v.start.map(|s| s.to_string()),
            Value::String(v) => v.start.clone(),
        }
    }
    /// The unit of a Real variable.
    pub fn unit(&self) -> Option<&str> {
        match &self.value {
            Value::Real(v) => v.unit.as_deref(),
            _ => None,
        }
    }
    /// The display unit of a Real variable.
    pub fn display_unit(&self) -> Option<&str> {
        match &self.value {
            Value::Real(v) => v.display_unit.as_deref(),
            _ => None,
        }
    }
    /// `min` and `max` as text, for documentation.
    pub fn range_text(&self) -> (Option<String>, Option<String>) {
        fn t<T: ToString>(x: Option<T>) -> Option<String> {
            x.map(|v| v.to_string())
        }
        match &self.value {
            Value::Real(v) => (t(v.min), t(v.max)),
            Value::Integer(v) => (t(v.min), t(v.max)),
            Value::Enumeration(v) => (t(v.min), t(v.max)),
            _ => (None, None),
        }
    }
    pub(crate) fn has_setter(&self) -> bool {
        match &self.value {
            Value::Real(v) => v.set.is_some(),
            Value::Integer(v) => v.set.is_some(),
            Value::Enumeration(v) => v.set.is_some(),
            Value::Boolean(v) => v.set.is_some(),
            Value::String(v) => v.set.is_some(),
        }
    }
    fn has_start(&self) -> bool {
        self.start_text().is_some()
    }
    /// `'name' (causality c, variability v)`, for messages.
    pub(crate) fn describe(&self) -> String {
        format!(
            "'{}' (causality {}, variability {})",
            self.common.name, self.common.causality, self.common.variability
        )
    }

    fn to_scalar_variable(&self) -> md::ScalarVariable {
        let c = &self.common;
        let kind = match &self.value {
            Value::Real(v) => md::VariableKind::Real(md::RealAttrs {
                quantity: v.quantity.clone(),
                unit: v.unit.clone(),
                display_unit: v.display_unit.clone(),
                min: v.min,
                max: v.max,
                nominal: v.nominal,
                start: v.start,
                ..Default::default()
            }),
            Value::Integer(v) => md::VariableKind::Integer(md::IntegerAttrs {
                quantity: v.quantity.clone(),
                min: v.min,
                max: v.max,
                start: v.start,
                ..Default::default()
            }),
            Value::Enumeration(v) => md::VariableKind::Enumeration(md::EnumAttrs {
                declared_type: v.declared_type.clone(),
                min: v.min,
                max: v.max,
                start: v.start,
                ..Default::default()
            }),
            Value::Boolean(v) => md::VariableKind::Boolean { start: v.start },
            Value::String(v) => md::VariableKind::String {
                start: v.start.clone(),
            },
        };
        let mut sv = md::ScalarVariable::new(&c.name, c.value_reference, c.causality, kind)
            .with_variability(c.variability);
        sv.description = c.description.clone();
        sv.initial = c.initial;
        sv
    }
}

macro_rules! common_handle_methods {
    () => {
        /// The `description` attribute.
        pub fn description(self, description: impl Into<String>) -> Self {
            self.common.description = Some(description.into());
            self
        }
        pub fn causality(self, causality: Causality) -> Self {
            self.common.causality = causality;
            self
        }
        pub fn variability(self, variability: Variability) -> Self {
            self.common.variability = variability;
            self
        }
        /// An explicit `initial`; without it the FMI default for (causality, variability) holds.
        pub fn initial(self, initial: Initial) -> Self {
            self.common.initial = Some(initial);
            self
        }
        /// Causality `parameter`, variability `fixed`: settable before initialization ends.
        pub fn parameter(self) -> Self {
            self.causality(Causality::Parameter)
                .variability(Variability::Fixed)
        }
        /// Causality `parameter`, variability `tunable`: also settable between steps.
        pub fn tunable_parameter(self) -> Self {
            self.causality(Causality::Parameter)
                .variability(Variability::Tunable)
        }
        /// Causality `calculatedParameter`, variability `fixed`.
        pub fn calculated_parameter(self) -> Self {
            self.causality(Causality::CalculatedParameter)
                .variability(Variability::Fixed)
        }
        /// Causality `input` (variability unchanged: continuous for Real, else discrete).
        pub fn input(self) -> Self {
            self.causality(Causality::Input)
        }
        /// Causality `output` (variability unchanged: continuous for Real, else discrete).
        pub fn output(self) -> Self {
            self.causality(Causality::Output)
        }
        /// Causality `local`.
        pub fn local(self) -> Self {
            self.causality(Causality::Local)
        }
        pub fn constant(self) -> Self {
            self.variability(Variability::Constant)
        }
        pub fn fixed(self) -> Self {
            self.variability(Variability::Fixed)
        }
        pub fn tunable(self) -> Self {
            self.variability(Variability::Tunable)
        }
        pub fn discrete(self) -> Self {
            self.variability(Variability::Discrete)
        }
        pub fn continuous(self) -> Self {
            self.variability(Variability::Continuous)
        }
    };
}

/// Configures a Real variable being declared.
pub struct RealHandle<'a, M> {
    common: &'a mut Common,
    spec: &'a mut RealVar<M>,
}

impl<M> RealHandle<'_, M> {
    common_handle_methods!();
    /// The start value; applied through the setter at instantiation and at reset.
    pub fn start(self, start: f64) -> Self {
        self.spec.start = Some(start);
        self
    }
    pub fn setter(
        self,
        set: impl Fn(&mut M, f64) -> Result<(), String> + Send + Sync + 'static,
    ) -> Self {
        self.spec.set = Some(Box::new(set));
        self
    }
    /// A unit declared with [`DeclarationBuilder::unit`].
    pub fn unit(self, unit: impl Into<String>) -> Self {
        self.spec.unit = Some(unit.into());
        self
    }
    /// One of the unit's display units.
    pub fn display_unit(self, display_unit: impl Into<String>) -> Self {
        self.spec.display_unit = Some(display_unit.into());
        self
    }
    /// [`Self::unit`] unless `unit` is empty (dimensionless): for table-driven declarations.
    pub fn with_unit(self, unit: &str) -> Self {
        if unit.is_empty() {
            self
        } else {
            self.unit(unit)
        }
    }
    /// [`Self::display_unit`] unless `display_unit` is empty.
    pub fn with_display_unit(self, display_unit: &str) -> Self {
        if display_unit.is_empty() {
            self
        } else {
            self.display_unit(display_unit)
        }
    }
    pub fn quantity(self, quantity: impl Into<String>) -> Self {
        self.spec.quantity = Some(quantity.into());
        self
    }
    /// Lower bound; the layer refuses a set below it.
    pub fn min(self, min: f64) -> Self {
        self.spec.min = Some(min);
        self
    }
    /// Upper bound; the layer refuses a set above it.
    pub fn max(self, max: f64) -> Self {
        self.spec.max = Some(max);
        self
    }
    pub fn nominal(self, nominal: f64) -> Self {
        self.spec.nominal = Some(nominal);
        self
    }
}

/// Configures an Integer variable being declared.
pub struct IntegerHandle<'a, M> {
    common: &'a mut Common,
    spec: &'a mut IntegerVar<M>,
}

impl<M> IntegerHandle<'_, M> {
    common_handle_methods!();
    pub fn start(self, start: i32) -> Self {
        self.spec.start = Some(start);
        self
    }
    pub fn setter(
        self,
        set: impl Fn(&mut M, i32) -> Result<(), String> + Send + Sync + 'static,
    ) -> Self {
        self.spec.set = Some(Box::new(set));
        self
    }
    pub fn quantity(self, quantity: impl Into<String>) -> Self {
        self.spec.quantity = Some(quantity.into());
        self
    }
    pub fn min(self, min: i32) -> Self {
        self.spec.min = Some(min);
        self
    }
    pub fn max(self, max: i32) -> Self {
        self.spec.max = Some(max);
        self
    }
}

/// Configures an Enumeration variable being declared. Its values are the item values of its
/// type; the layer refuses any other value.
pub struct EnumHandle<'a, M> {
    common: &'a mut Common,
    spec: &'a mut EnumVar<M>,
}

impl<M> EnumHandle<'_, M> {
    common_handle_methods!();
    pub fn start(self, start: i32) -> Self {
        self.spec.start = Some(start);
        self
    }
    pub fn setter(
        self,
        set: impl Fn(&mut M, i32) -> Result<(), String> + Send + Sync + 'static,
    ) -> Self {
        self.spec.set = Some(Box::new(set));
        self
    }
    pub fn min(self, min: i32) -> Self {
        self.spec.min = Some(min);
        self
    }
    pub fn max(self, max: i32) -> Self {
        self.spec.max = Some(max);
        self
    }
}

/// Configures a Boolean variable being declared.
pub struct BooleanHandle<'a, M> {
    common: &'a mut Common,
    spec: &'a mut BoolVar<M>,
}

impl<M> BooleanHandle<'_, M> {
    common_handle_methods!();
    pub fn start(self, start: bool) -> Self {
        self.spec.start = Some(start);
        self
    }
    pub fn setter(
        self,
        set: impl Fn(&mut M, bool) -> Result<(), String> + Send + Sync + 'static,
    ) -> Self {
        self.spec.set = Some(Box::new(set));
        self
    }
}

/// Configures a String variable being declared.
pub struct StringHandle<'a, M> {
    common: &'a mut Common,
    spec: &'a mut StringVar<M>,
}

impl<M> StringHandle<'_, M> {
    common_handle_methods!();
    pub fn start(self, start: impl Into<String>) -> Self {
        self.spec.start = Some(start.into());
        self
    }
    pub fn setter(
        self,
        set: impl Fn(&mut M, &str) -> Result<(), String> + Send + Sync + 'static,
    ) -> Self {
        self.spec.set = Some(Box::new(set));
        self
    }
}

/// Collects a model's interface; [`DeclarationBuilder::build`] checks it and freezes it into a
/// [`Declaration`].
pub struct DeclarationBuilder<M> {
    model_name: String,
    model_identifier: String,
    description: Option<String>,
    generation_tool: Option<String>,
    author: Option<String>,
    version: Option<String>,
    units: Vec<md::Unit>,
    /// Names in `units` declared by [`Self::default_unit`]: an explicit unit replaces them.
    default_units: HashSet<String>,
    type_definitions: Vec<md::SimpleType>,
    log_categories: Vec<md::LogCategory>,
    default_experiment: Option<md::DefaultExperiment>,
    capabilities: Capabilities,
    variables: Vec<Variable<M>>,
}

impl<M: 'static> DeclarationBuilder<M> {
    /// `model_identifier` names the binary (`binaries/linux64/<model_identifier>.so`).
    pub fn new(model_name: impl Into<String>, model_identifier: impl Into<String>) -> Self {
        DeclarationBuilder {
            model_name: model_name.into(),
            model_identifier: model_identifier.into(),
            description: None,
            generation_tool: Some(format!("fmi2-export {}", env!("CARGO_PKG_VERSION"))),
            author: None,
            version: None,
            units: Vec::new(),
            default_units: HashSet::new(),
            type_definitions: Vec::new(),
            log_categories: STANDARD_LOG_CATEGORIES
                .iter()
                .map(|(n, d)| md::LogCategory::new(*n, Some(d)))
                .collect(),
            default_experiment: None,
            capabilities: Capabilities::default(),
            variables: Vec::new(),
        }
    }

    pub fn description(&mut self, description: impl Into<String>) -> &mut Self {
        self.description = Some(description.into());
        self
    }

    /// Replaces the default `fmi2-export <version>`.
    pub fn generation_tool(&mut self, tool: impl Into<String>) -> &mut Self {
        self.generation_tool = Some(tool.into());
        self
    }

    pub fn author(&mut self, author: impl Into<String>) -> &mut Self {
        self.author = Some(author.into());
        self
    }

    pub fn version(&mut self, version: impl Into<String>) -> &mut Self {
        self.version = Some(version.into());
        self
    }

    /// Declares a unit, with its base unit and display units (FMI 2.0:
    /// `value_display = factor * value_unit + offset`, e.g. `deg` of `rad` has factor 180/pi).
    /// It replaces a default unit of the same name (see [`crate::si`]); declaring a unit twice
    /// otherwise is an error. Units no variable uses are left out of the XML.
    pub fn unit(&mut self, unit: md::Unit) -> &mut Self {
        if self.default_units.remove(&unit.name) {
            self.units.retain(|u| u.name != unit.name);
        }
        self.units.push(unit);
        self
    }

    /// Declares a unit unless one of that name is declared already; an explicit
    /// [`Self::unit`] of the same name later replaces it.
    pub fn default_unit(&mut self, unit: md::Unit) -> &mut Self {
        if !self.units.iter().any(|u| u.name == unit.name) {
            self.default_units.insert(unit.name.clone());
            self.units.push(unit);
        }
        self
    }

    /// Shorthand for [`Self::unit`]: a unit with base-unit exponents and `(name, factor)` display
    /// units (offset 0).
    pub fn unit_with(
        &mut self,
        name: &str,
        base_unit: md::BaseUnit,
        display_units: &[(&str, f64)],
    ) -> &mut Self {
        self.unit(md::Unit {
            name: name.to_string(),
            base_unit: Some(base_unit),
            display_units: display_units
                .iter()
                .map(|(n, f)| md::DisplayUnit::new(*n, *f, 0.0))
                .collect(),
        })
    }

    /// Declares an Enumeration type whose items `(name, description)` get the values 1, 2, ...
    pub fn enumeration(
        &mut self,
        name: &str,
        description: Option<&str>,
        items: &[(&str, &str)],
    ) -> &mut Self {
        let items = items
            .iter()
            .zip(1..)
            .map(|((n, d), value)| md::EnumerationItem {
                name: n.to_string(),
                value,
                description: (!d.is_empty()).then(|| d.to_string()),
            })
            .collect();
        self.type_definition(md::SimpleType {
            name: name.to_string(),
            description: description.map(str::to_string),
            kind: md::SimpleTypeKind::Enumeration {
                quantity: None,
                items,
            },
        })
    }

    /// Declares any `SimpleType`.
    pub fn type_definition(&mut self, t: md::SimpleType) -> &mut Self {
        self.type_definitions.push(t);
        self
    }

    /// A model log category, after the [`STANDARD_LOG_CATEGORIES`].
    pub fn log_category(&mut self, name: &str, description: &str) -> &mut Self {
        self.log_categories
            .push(md::LogCategory::new(name, Some(description)));
        self
    }

    /// `DefaultExperiment` with `startTime`, `stopTime` and `stepSize`.
    pub fn default_experiment(&mut self, start: f64, stop: f64, step: f64) -> &mut Self {
        self.default_experiment = Some(md::DefaultExperiment {
            start_time: Some(start),
            stop_time: Some(stop),
            tolerance: None,
            step_size: Some(step),
        });
        self
    }

    pub fn capabilities(&mut self, capabilities: Capabilities) -> &mut Self {
        self.capabilities = capabilities;
        self
    }

    fn push(&mut self, name: &str, variability: Variability, value: Value<M>) -> &mut Variable<M> {
        self.variables.push(Variable {
            common: Common {
                name: name.to_string(),
                description: None,
                causality: Causality::Local,
                variability,
                initial: None,
                value_reference: 0,
            },
            value,
        });
        self.variables.last_mut().expect("just pushed")
    }

    /// Declares a Real variable (default: local, continuous).
    pub fn real(
        &mut self,
        name: &str,
        get: impl Fn(&M) -> f64 + Send + Sync + 'static,
    ) -> RealHandle<'_, M> {
        let get: Getter<M, f64> = Box::new(get);
        let v = self.push(
            name,
            Variability::Continuous,
            Value::Real(RealVar {
                get,
                set: None,
                start: None,
                unit: None,
                display_unit: None,
                quantity: None,
                min: None,
                max: None,
                nominal: None,
            }),
        );
        let Variable {
            common,
            value: Value::Real(spec),
        } = v
        else {
            unreachable!("pushed a Real")
        };
        RealHandle { common, spec }
    }

    /// Declares an Integer variable (default: local, discrete).
    pub fn integer(
        &mut self,
        name: &str,
        get: impl Fn(&M) -> i32 + Send + Sync + 'static,
    ) -> IntegerHandle<'_, M> {
        let get: Getter<M, i32> = Box::new(get);
        let v = self.push(
            name,
            Variability::Discrete,
            Value::Integer(IntegerVar {
                get,
                set: None,
                start: None,
                quantity: None,
                min: None,
                max: None,
            }),
        );
        let Variable {
            common,
            value: Value::Integer(spec),
        } = v
        else {
            unreachable!("pushed an Integer")
        };
        IntegerHandle { common, spec }
    }

    /// Declares an Enumeration variable of a type declared with [`Self::enumeration`]
    /// (default: local, discrete).
    pub fn enumeration_var(
        &mut self,
        name: &str,
        declared_type: &str,
        get: impl Fn(&M) -> i32 + Send + Sync + 'static,
    ) -> EnumHandle<'_, M> {
        let get: Getter<M, i32> = Box::new(get);
        let v = self.push(
            name,
            Variability::Discrete,
            Value::Enumeration(EnumVar {
                declared_type: declared_type.to_string(),
                get,
                set: None,
                start: None,
                min: None,
                max: None,
                values: Vec::new(),
            }),
        );
        let Variable {
            common,
            value: Value::Enumeration(spec),
        } = v
        else {
            unreachable!("pushed an Enumeration")
        };
        EnumHandle { common, spec }
    }

    /// Declares a Boolean variable (default: local, discrete).
    pub fn boolean(
        &mut self,
        name: &str,
        get: impl Fn(&M) -> bool + Send + Sync + 'static,
    ) -> BooleanHandle<'_, M> {
        let get: Getter<M, bool> = Box::new(get);
        let v = self.push(
            name,
            Variability::Discrete,
            Value::Boolean(BoolVar {
                get,
                set: None,
                start: None,
            }),
        );
        let Variable {
            common,
            value: Value::Boolean(spec),
        } = v
        else {
            unreachable!("pushed a Boolean")
        };
        BooleanHandle { common, spec }
    }

    /// Declares a String variable (default: local, discrete).
    pub fn string(
        &mut self,
        name: &str,
        get: impl Fn(&M) -> String + Send + Sync + 'static,
    ) -> StringHandle<'_, M> {
        let get: Getter<M, String> = Box::new(get);
        let v = self.push(
            name,
            Variability::Discrete,
            Value::String(StringVar {
                get,
                set: None,
                start: None,
            }),
        );
        let Variable {
            common,
            value: Value::String(spec),
        } = v
        else {
            unreachable!("pushed a String")
        };
        StringHandle { common, spec }
    }

    /// Declares a Real variable that reads and writes one value of a part `T` of the model,
    /// reached through `part` and `part_mut`, with the element accessors `get` and `set`: for
    /// variables declared from tables of fields (one declaration per variable, next to the
    /// field it reads). The setter refuses a value that is not finite.
    pub fn real_field<T: 'static>(
        &mut self,
        name: &str,
        part: fn(&M) -> &T,
        part_mut: fn(&mut M) -> &mut T,
        get: impl Fn(&T) -> f64 + Send + Sync + 'static,
        set: impl Fn(&mut T, f64) + Send + Sync + 'static,
    ) -> RealHandle<'_, M> {
        self.real(name, move |m| get(part(m))).setter(move |m, v| {
            if !v.is_finite() {
                return Err(format!("{v} is not a finite number"));
            }
            set(part_mut(m), v);
            Ok(())
        })
    }

    /// Declares an Enumeration variable of the type `declared_type` whose items are the Rust
    /// values `items`, in order (FMI values 1, 2, ...): the model reads and writes `E`, never the
    /// integer. The start value is `start`.
    pub fn enumeration_field<E: Copy + PartialEq + Send + Sync + 'static>(
        &mut self,
        name: &str,
        declared_type: &str,
        items: &'static [E],
        start: E,
        get: fn(&M) -> E,
        set: fn(&mut M, E),
    ) -> EnumHandle<'_, M> {
        let value_of = move |e: E| {
            items
                .iter()
                .position(|x| *x == e)
                .map_or(0, |i| i as i32 + 1)
        };
        let start = value_of(start);
        self.enumeration_var(name, declared_type, move |m| value_of(get(m)))
            .start(start)
            .setter(move |m, v| {
                let item = usize::try_from(v - 1).ok().and_then(|i| items.get(i));
                match item {
                    Some(e) => {
                        set(m, *e);
                        Ok(())
                    }
                    None => Err(format!("{v} is not one of 1..={}", items.len())),
                }
            })
    }

    /// Checks the declaration against the FMI 2.0 rules (and `ModelDescription::check`),
    /// assigns the value references, and generates the XML and its GUID. The error lists every
    /// problem found, each naming the variable, unit or type at fault.
    pub fn build(mut self) -> Result<Declaration<M>, String> {
        // Value references per space, in declaration order.
        let mut next = [0u32; 4];
        let mut tables: [Vec<usize>; 4] = Default::default();
        for (i, v) in self.variables.iter_mut().enumerate() {
            let space = space_index(v.var_type());
            v.common.value_reference = next[space];
            next[space] += 1;
            tables[space].push(i);
        }
        // Enumeration item values, for the runtime check of a set.
        for v in &mut self.variables {
            if let Value::Enumeration(e) = &mut v.value {
                e.values = enumeration_values(&self.type_definitions, &e.declared_type)
                    .unwrap_or_default();
            }
        }
        let mut problems = self.problems();
        // Only the units some variable or type uses go into the XML.
        let used: HashSet<String> = self
            .variables
            .iter()
            .filter_map(|v| v.unit().map(str::to_string))
            .chain(self.type_definitions.iter().filter_map(|t| match &t.kind {
                md::SimpleTypeKind::Real { unit, .. } => unit.clone(),
                _ => None,
            }))
            .collect();
        self.units.retain(|u| used.contains(&u.name));
        let [real, integer, boolean, string] = tables;
        let mut decl = Declaration {
            model_name: self.model_name,
            model_identifier: self.model_identifier,
            description: self.description,
            generation_tool: self.generation_tool,
            author: self.author,
            version: self.version,
            units: self.units,
            type_definitions: self.type_definitions,
            log_categories: self.log_categories,
            default_experiment: self.default_experiment,
            capabilities: self.capabilities,
            variables: self.variables,
            real,
            integer,
            boolean,
            string,
            guid: String::new(),
            md: md::ModelDescription::default(),
            xml: String::new(),
            xml_c: CString::default(),
        };
        // The GUID hashes the XML written with an empty guid: any change of the declaration
        // (a variable, a start value, a unit, a flag) changes it.
        let unsigned = decl.build_model_description(String::new());
        let guid = hash::guid_string(hash::fnv1a_128(unsigned.to_xml().as_bytes()));
        let description = decl.build_model_description(guid.clone());
        problems.extend(description.check().into_iter().map(|p| p.message));
        if !problems.is_empty() {
            return Err(format!(
                "declaration of model '{}' is invalid:\n  - {}",
                decl.model_name,
                problems.join("\n  - ")
            ));
        }
        decl.xml = description.to_xml();
        decl.xml_c = CString::new(decl.xml.clone())
            .map_err(|_| format!("model '{}': the XML contains a NUL byte", decl.model_name))?;
        decl.guid = guid;
        decl.md = description;
        Ok(decl)
    }

    fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if self.model_name.trim().is_empty() {
            p.push("modelName is empty".to_string());
        }
        if !is_c_identifier(&self.model_identifier) {
            p.push(format!(
                "modelIdentifier '{}' is not a C identifier (it names the binary and its symbols)",
                self.model_identifier
            ));
        }
        let mut unit_names = HashSet::new();
        for u in &self.units {
            if !unit_names.insert(u.name.as_str()) {
                p.push(format!("unit '{}' is declared twice", u.name));
            }
            let mut du = HashSet::new();
            for d in &u.display_units {
                if !du.insert(d.name.as_str()) {
                    p.push(format!(
                        "unit '{}': display unit '{}' is declared twice",
                        u.name, d.name
                    ));
                }
                if !(d.factor.is_finite() && d.factor != 0.0 && d.offset.is_finite()) {
                    p.push(format!(
                        "unit '{}': display unit '{}' needs a finite non-zero factor and a finite offset",
                        u.name, d.name
                    ));
                }
            }
        }
        let mut type_names = HashSet::new();
        for t in &self.type_definitions {
            if !type_names.insert(t.name.as_str()) {
                p.push(format!("type '{}' is declared twice", t.name));
            }
            if let md::SimpleTypeKind::Enumeration { items, .. } = &t.kind {
                if items.is_empty() {
                    p.push(format!("enumeration '{}' has no items", t.name));
                }
                let mut names = HashSet::new();
                let mut values = HashSet::new();
                for it in items {
                    if !names.insert(it.name.as_str()) {
                        p.push(format!(
                            "enumeration '{}': item '{}' twice",
                            t.name, it.name
                        ));
                    }
                    if !values.insert(it.value) {
                        p.push(format!(
                            "enumeration '{}': value {} twice",
                            t.name, it.value
                        ));
                    }
                }
            }
        }
        let mut cats = HashSet::new();
        for c in &self.log_categories {
            if !cats.insert(c.name.as_str()) {
                p.push(format!("log category '{}' is declared twice", c.name));
            }
        }
        if let Some(e) = &self.default_experiment {
            let (start, stop, step) = (
                e.start_time.unwrap_or(0.0),
                e.stop_time.unwrap_or(f64::INFINITY),
                e.step_size.unwrap_or(1.0),
            );
            if !(start.is_finite() && stop > start && step.is_finite() && step > 0.0) {
                p.push(format!(
                    "DefaultExperiment needs finite start < stop and a step > 0, got start {start}, stop {stop}, step {step}"
                ));
            }
        }
        let mut names = HashSet::new();
        for v in &self.variables {
            if v.common.name.is_empty() {
                p.push("a variable has an empty name".to_string());
            } else if !names.insert(v.common.name.as_str()) {
                p.push(format!("variable '{}' is declared twice", v.common.name));
            }
            for msg in self.variable_problems(v) {
                p.push(format!("variable '{}': {msg}", v.common.name));
            }
        }
        p
    }

    fn variable_problems(&self, v: &Variable<M>) -> Vec<String> {
        let mut p = Vec::new();
        let c = &v.common;
        let initial = match legal_initial(c.causality, c.variability, c.initial) {
            Ok(i) => i,
            Err(e) => {
                p.push(e);
                return p;
            }
        };
        if c.variability == Variability::Continuous && !matches!(v.value, Value::Real(_)) {
            p.push(format!(
                "{} variables cannot be continuous (only Real ones can)",
                v.type_label()
            ));
        }
        let needs_start = matches!(initial, Some(Initial::Exact | Initial::Approx))
            || c.causality == Causality::Input;
        let forbids_start =
            initial == Some(Initial::Calculated) || c.causality == Causality::Independent;
        if needs_start && !v.has_start() {
            p.push(format!(
                "needs a start value (causality {}, initial {})",
                c.causality,
                initial.map_or("none", Initial::as_str)
            ));
        }
        if forbids_start && v.has_start() {
            p.push(format!(
                "must not have a start value (causality {}, initial {})",
                c.causality,
                initial.map_or("none", Initial::as_str)
            ));
        }
        if c.variability == Variability::Constant {
            if v.has_setter() {
                p.push("is constant and must not have a setter".to_string());
            }
        } else if v.has_start() && !v.has_setter() {
            p.push(
                "has a start value but no setter (start values are applied through the setter)"
                    .to_string(),
            );
        } else if forbids_start && v.has_setter() {
            p.push("is calculated by the model and must not have a setter".to_string());
        }
        match &v.value {
            Value::Real(r) => {
                check_range(&mut p, r.min, r.max, r.start);
                if let Some(s) = r.start
                    && !s.is_finite()
                {
                    p.push(format!("start {s} is not finite"));
                }
                if let Some(n) = r.nominal
                    && !(n.is_finite() && n > 0.0)
                {
                    p.push(format!("nominal {n} must be finite and > 0"));
                }
                match (&r.unit, &r.display_unit) {
                    (Some(u), du) => match self.units.iter().find(|x| &x.name == u) {
                        None => p.push(format!("unit '{u}' is not declared")),
                        Some(unit) => {
                            if let Some(du) = du
                                && !unit.display_units.iter().any(|d| &d.name == du)
                            {
                                p.push(format!(
                                    "display unit '{du}' is not a display unit of '{u}'"
                                ));
                            }
                        }
                    },
                    (None, Some(du)) => p.push(format!("display unit '{du}' given without a unit")),
                    (None, None) => {}
                }
            }
            Value::Integer(i) => check_range(&mut p, i.min, i.max, i.start),
            Value::Enumeration(e) => {
                check_range(&mut p, e.min, e.max, e.start);
                match enumeration_values(&self.type_definitions, &e.declared_type) {
                    None => p.push(format!(
                        "enumeration type '{}' is not declared",
                        e.declared_type
                    )),
                    Some(values) => {
                        if let Some(s) = e.start
                            && !values.contains(&s)
                        {
                            p.push(format!(
                                "start {s} is not a value of enumeration '{}'",
                                e.declared_type
                            ));
                        }
                    }
                }
            }
            Value::Boolean(_) => {}
            Value::String(s) => {
                if s.start.as_deref().is_some_and(|x| x.contains('\0')) {
                    p.push("start contains a NUL character".to_string());
                }
            }
        }
        p
    }
}

// `!(a <= b)` on purpose: NaN must fail every bound.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn check_range<T: PartialOrd + std::fmt::Display + Copy>(
    p: &mut Vec<String>,
    min: Option<T>,
    max: Option<T>,
    start: Option<T>,
) {
    if let (Some(lo), Some(hi)) = (min, max)
        && !(lo <= hi)
    {
        p.push(format!("min {lo} is above max {hi}"));
    }
    if let Some(s) = start {
        if let Some(lo) = min
            && s < lo
        {
            p.push(format!("start {s} is below min {lo}"));
        }
        if let Some(hi) = max
            && s > hi
        {
            p.push(format!("start {s} is above max {hi}"));
        }
    }
}

/// The effective `initial` of a legal (causality, variability, initial) triple (FMI 2.0
/// section 2.2.7), or why the triple is illegal.
fn legal_initial(
    c: Causality,
    v: Variability,
    initial: Option<Initial>,
) -> Result<Option<Initial>, String> {
    use Causality as C;
    use Initial as I;
    use Variability as V;
    let allowed: &[Initial] = match (c, v) {
        (C::Parameter, V::Fixed | V::Tunable) => &[I::Exact],
        (C::CalculatedParameter, V::Fixed | V::Tunable) => &[I::Calculated, I::Approx],
        (C::Input, V::Discrete | V::Continuous) => &[],
        (C::Output | C::Local, V::Constant) => &[I::Exact],
        (C::Output | C::Local, V::Discrete | V::Continuous) => {
            &[I::Calculated, I::Exact, I::Approx]
        }
        (C::Local, V::Fixed | V::Tunable) => &[I::Calculated, I::Approx],
        (C::Independent, V::Continuous) => &[],
        _ => {
            return Err(format!(
                "causality {c} with variability {v} is not allowed by FMI 2.0"
            ));
        }
    };
    match initial {
        None => Ok(md::default_initial(c, v)),
        Some(i) if allowed.contains(&i) => Ok(Some(i)),
        Some(i) if allowed.is_empty() => Err(format!(
            "initial {i} given, but causality {c} allows no initial attribute"
        )),
        Some(i) => Err(format!(
            "initial {i} is not allowed for causality {c} with variability {v}"
        )),
    }
}

fn enumeration_values(types: &[md::SimpleType], name: &str) -> Option<Vec<i32>> {
    types
        .iter()
        .find(|t| t.name == name)
        .and_then(|t| match &t.kind {
            md::SimpleTypeKind::Enumeration { items, .. } => {
                Some(items.iter().map(|i| i.value).collect())
            }
            _ => None,
        })
}

fn is_c_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

pub(crate) fn space_index(t: md::VarType) -> usize {
    match t {
        md::VarType::Real => 0,
        md::VarType::Integer => 1,
        md::VarType::Boolean => 2,
        md::VarType::String => 3,
    }
}

/// A model's frozen interface: everything the XML says, plus the accessors behind each value
/// reference. Build it once per model type (e.g. in a `OnceLock`) with [`DeclarationBuilder`].
pub struct Declaration<M> {
    model_name: String,
    model_identifier: String,
    description: Option<String>,
    generation_tool: Option<String>,
    author: Option<String>,
    version: Option<String>,
    units: Vec<md::Unit>,
    type_definitions: Vec<md::SimpleType>,
    log_categories: Vec<md::LogCategory>,
    default_experiment: Option<md::DefaultExperiment>,
    capabilities: Capabilities,
    variables: Vec<Variable<M>>,
    /// Index into `variables` per value reference, per space.
    real: Vec<usize>,
    integer: Vec<usize>,
    boolean: Vec<usize>,
    string: Vec<usize>,
    guid: String,
    md: md::ModelDescription,
    xml: String,
    xml_c: CString,
}

impl<M: 'static> Declaration<M> {
    /// Starts a declaration; see [`DeclarationBuilder`].
    pub fn builder(
        model_name: impl Into<String>,
        model_identifier: impl Into<String>,
    ) -> DeclarationBuilder<M> {
        DeclarationBuilder::new(model_name, model_identifier)
    }
}

impl<M> Declaration<M> {
    pub fn model_name(&self) -> &str {
        &self.model_name
    }
    pub fn model_identifier(&self) -> &str {
        &self.model_identifier
    }
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }
    /// `{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}`: a hash of the XML written without it.
    pub fn guid(&self) -> &str {
        &self.guid
    }
    /// The complete modelDescription.xml.
    pub fn xml(&self) -> &str {
        &self.xml
    }
    /// The XML, NUL-terminated (what `fmi2rsModelDescription` returns).
    pub fn xml_cstr(&self) -> &std::ffi::CStr {
        &self.xml_c
    }
    /// The description the XML was written from (with Outputs and InitialUnknowns derived
    /// from the variables).
    pub fn model_description(&self) -> md::ModelDescription {
        self.md.clone()
    }
    pub fn capabilities(&self) -> Capabilities {
        self.capabilities
    }
    pub fn variables(&self) -> &[Variable<M>] {
        &self.variables
    }
    pub fn variable(&self, name: &str) -> Option<&Variable<M>> {
        self.variables.iter().find(|v| v.common.name == name)
    }
    pub fn log_categories(&self) -> &[md::LogCategory] {
        &self.log_categories
    }
    pub fn units(&self) -> &[md::Unit] {
        &self.units
    }
    pub fn type_definitions(&self) -> &[md::SimpleType] {
        &self.type_definitions
    }
    pub fn default_experiment(&self) -> Option<&md::DefaultExperiment> {
        self.default_experiment.as_ref()
    }

    /// The variable behind a value reference in a space.
    pub(crate) fn by_vr(&self, t: md::VarType, vr: u32) -> Option<&Variable<M>> {
        let table = match t {
            md::VarType::Real => &self.real,
            md::VarType::Integer => &self.integer,
            md::VarType::Boolean => &self.boolean,
            md::VarType::String => &self.string,
        };
        table
            .get(usize::try_from(vr).ok()?)
            .map(|&i| &self.variables[i])
    }

    /// Applies every start value through its setter, in declaration order, then checks that
    /// every variable with a start value reads back exactly that value (constants included),
    /// so the XML's start values are what the model starts from.
    pub(crate) fn apply_start_values(&self, m: &mut M) -> Result<(), String> {
        for v in &self.variables {
            let r = match &v.value {
                Value::Real(x) => x.start.zip(x.set.as_ref()).map(|(s, f)| f(m, s)),
                Value::Integer(x) => x.start.zip(x.set.as_ref()).map(|(s, f)| f(m, s)),
                Value::Enumeration(x) => x.start.zip(x.set.as_ref()).map(|(s, f)| f(m, s)),
                Value::Boolean(x) => x.start.zip(x.set.as_ref()).map(|(s, f)| f(m, s)),
                Value::String(x) => x.start.as_deref().zip(x.set.as_ref()).map(|(s, f)| f(m, s)),
            };
            if let Some(Err(e)) = r {
                return Err(format!(
                    "the setter of '{}' refused its start value: {e}",
                    v.common.name
                ));
            }
        }
        for v in &self.variables {
            let ok = match &v.value {
                // Bitwise: a start of -0.0 must read back as -0.0.
                Value::Real(x) => x.start.is_none_or(|s| (x.get)(m).to_bits() == s.to_bits()),
                Value::Integer(x) => x.start.is_none_or(|s| (x.get)(m) == s),
                Value::Enumeration(x) => x.start.is_none_or(|s| (x.get)(m) == s),
                Value::Boolean(x) => x.start.is_none_or(|s| (x.get)(m) == s),
                Value::String(x) => x.start.as_ref().is_none_or(|s| &(x.get)(m) == s),
            };
            if !ok {
                return Err(format!(
                    "variable '{}' reads back a value other than its declared start {} \
                     (the getter and the setter or the model's initial value disagree)",
                    v.common.name,
                    v.start_text().unwrap_or_default()
                ));
            }
        }
        Ok(())
    }

    fn build_model_description(&self, guid: String) -> md::ModelDescription {
        let c = &self.capabilities;
        let mut d = md::ModelDescription {
            model_name: self.model_name.clone(),
            guid,
            description: self.description.clone(),
            author: self.author.clone(),
            version: self.version.clone(),
            generation_tool: self.generation_tool.clone(),
            co_simulation: Some(md::CoSimulation {
                model_identifier: self.model_identifier.clone(),
                needs_execution_tool: false,
                can_handle_variable_communication_step_size: c
                    .can_handle_variable_communication_step_size,
                can_interpolate_inputs: false,
                max_output_derivative_order: 0,
                can_run_asynchronuously: false,
                can_be_instantiated_only_once_per_process: false,
                // Rust's allocator is used throughout; allocateMemory/freeMemory may be NULL.
                can_not_use_memory_management_functions: true,
                can_get_and_set_fmu_state: c.can_get_and_set_fmu_state,
                can_serialize_fmu_state: c.can_serialize_fmu_state,
                provides_directional_derivative: false,
            }),
            unit_definitions: self.units.clone(),
            type_definitions: self.type_definitions.clone(),
            log_categories: self.log_categories.clone(),
            default_experiment: self.default_experiment.clone(),
            model_variables: self
                .variables
                .iter()
                .map(Variable::to_scalar_variable)
                .collect(),
            ..Default::default()
        };
        d.model_structure = d.derived_model_structure();
        d
    }
}
