//! Reading: serde-xml-rs into private raw structs whose attributes are all `Option<String>`, then a
//! conversion that parses each value and names the element and attribute at fault. Unknown attributes
//! and elements (vendor annotations, FMI 2.0.x additions) are ignored by serde's default behaviour.
//!
//! serde-xml-rs 0.8: attributes are read only through `@name` renames (docs/notes.md §2).

use serde::Deserialize;

use crate::types::*;

type Attr = Option<String>;

#[derive(Deserialize)]
struct RawRoot {
    #[serde(rename = "@fmiVersion")]
    fmi_version: Attr,
    #[serde(rename = "@modelName")]
    model_name: Attr,
    #[serde(rename = "@guid")]
    guid: Attr,
    #[serde(rename = "@description")]
    description: Attr,
    #[serde(rename = "@author")]
    author: Attr,
    #[serde(rename = "@version")]
    version: Attr,
    #[serde(rename = "@copyright")]
    copyright: Attr,
    #[serde(rename = "@license")]
    license: Attr,
    #[serde(rename = "@generationTool")]
    generation_tool: Attr,
    #[serde(rename = "@generationDateAndTime")]
    generation_date_and_time: Attr,
    #[serde(rename = "@variableNamingConvention")]
    variable_naming_convention: Attr,
    #[serde(rename = "@numberOfEventIndicators")]
    number_of_event_indicators: Attr,
    #[serde(rename = "ModelExchange")]
    model_exchange: Option<RawModelExchange>,
    #[serde(rename = "CoSimulation")]
    co_simulation: Option<RawCoSimulation>,
    #[serde(rename = "UnitDefinitions")]
    unit_definitions: Option<RawUnitDefinitions>,
    #[serde(rename = "TypeDefinitions")]
    type_definitions: Option<RawTypeDefinitions>,
    #[serde(rename = "LogCategories")]
    log_categories: Option<RawLogCategories>,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: Option<RawDefaultExperiment>,
    #[serde(rename = "ModelVariables")]
    model_variables: Option<RawModelVariables>,
    #[serde(rename = "ModelStructure")]
    model_structure: Option<RawModelStructure>,
}

#[derive(Deserialize)]
struct RawModelExchange {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: Attr,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: Attr,
    #[serde(rename = "@completedIntegratorStepNotNeeded")]
    completed_integrator_step_not_needed: Attr,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    can_be_instantiated_only_once_per_process: Attr,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    can_not_use_memory_management_functions: Attr,
    #[serde(rename = "@canGetAndSetFMUstate")]
    can_get_and_set_fmu_state: Attr,
    #[serde(rename = "@canSerializeFMUstate")]
    can_serialize_fmu_state: Attr,
    #[serde(rename = "@providesDirectionalDerivative")]
    provides_directional_derivative: Attr,
}

#[derive(Deserialize)]
struct RawCoSimulation {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: Attr,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: Attr,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    can_handle_variable_communication_step_size: Attr,
    #[serde(rename = "@canInterpolateInputs")]
    can_interpolate_inputs: Attr,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: Attr,
    #[serde(rename = "@canRunAsynchronuously")]
    can_run_asynchronuously: Attr,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    can_be_instantiated_only_once_per_process: Attr,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    can_not_use_memory_management_functions: Attr,
    #[serde(rename = "@canGetAndSetFMUstate")]
    can_get_and_set_fmu_state: Attr,
    #[serde(rename = "@canSerializeFMUstate")]
    can_serialize_fmu_state: Attr,
    #[serde(rename = "@providesDirectionalDerivative")]
    provides_directional_derivative: Attr,
}

#[derive(Deserialize)]
struct RawUnitDefinitions {
    #[serde(rename = "Unit", default)]
    units: Vec<RawUnit>,
}

#[derive(Deserialize)]
struct RawUnit {
    #[serde(rename = "@name")]
    name: Attr,
    #[serde(rename = "BaseUnit")]
    base_unit: Option<RawBaseUnit>,
    #[serde(rename = "DisplayUnit", default)]
    display_units: Vec<RawDisplayUnit>,
}

#[derive(Deserialize)]
struct RawBaseUnit {
    #[serde(rename = "@kg")]
    kg: Attr,
    #[serde(rename = "@m")]
    m: Attr,
    #[serde(rename = "@s")]
    s: Attr,
    #[serde(rename = "@A")]
    a: Attr,
    #[serde(rename = "@K")]
    k: Attr,
    #[serde(rename = "@mol")]
    mol: Attr,
    #[serde(rename = "@cd")]
    cd: Attr,
    #[serde(rename = "@rad")]
    rad: Attr,
    #[serde(rename = "@factor")]
    factor: Attr,
    #[serde(rename = "@offset")]
    offset: Attr,
}

#[derive(Deserialize)]
struct RawDisplayUnit {
    #[serde(rename = "@name")]
    name: Attr,
    #[serde(rename = "@factor")]
    factor: Attr,
    #[serde(rename = "@offset")]
    offset: Attr,
}

#[derive(Deserialize)]
struct RawTypeDefinitions {
    #[serde(rename = "SimpleType", default)]
    types: Vec<RawSimpleType>,
}

#[derive(Deserialize)]
struct RawSimpleType {
    #[serde(rename = "@name")]
    name: Attr,
    #[serde(rename = "@description")]
    description: Attr,
    #[serde(rename = "Real", default)]
    real: Vec<RawReal>,
    #[serde(rename = "Integer", default)]
    integer: Vec<RawInteger>,
    #[serde(rename = "Boolean", default)]
    boolean: Vec<RawStartOnly>,
    #[serde(rename = "String", default)]
    string: Vec<RawStartOnly>,
    #[serde(rename = "Enumeration", default)]
    enumeration: Vec<RawEnumeration>,
}

/// The Real element of a SimpleType or a ScalarVariable (the variable-only attributes stay `None`
/// in a SimpleType and are ignored there).
#[derive(Deserialize)]
struct RawReal {
    #[serde(rename = "@declaredType")]
    declared_type: Attr,
    #[serde(rename = "@quantity")]
    quantity: Attr,
    #[serde(rename = "@unit")]
    unit: Attr,
    #[serde(rename = "@displayUnit")]
    display_unit: Attr,
    #[serde(rename = "@relativeQuantity")]
    relative_quantity: Attr,
    #[serde(rename = "@min")]
    min: Attr,
    #[serde(rename = "@max")]
    max: Attr,
    #[serde(rename = "@nominal")]
    nominal: Attr,
    #[serde(rename = "@unbounded")]
    unbounded: Attr,
    #[serde(rename = "@start")]
    start: Attr,
    #[serde(rename = "@derivative")]
    derivative: Attr,
    #[serde(rename = "@reinit")]
    reinit: Attr,
}

/// The Integer element of a SimpleType or a ScalarVariable.
#[derive(Deserialize)]
struct RawInteger {
    #[serde(rename = "@declaredType")]
    declared_type: Attr,
    #[serde(rename = "@quantity")]
    quantity: Attr,
    #[serde(rename = "@min")]
    min: Attr,
    #[serde(rename = "@max")]
    max: Attr,
    #[serde(rename = "@start")]
    start: Attr,
}

/// Boolean and String elements (a SimpleType's have no attributes).
#[derive(Deserialize)]
struct RawStartOnly {
    #[serde(rename = "@start")]
    start: Attr,
}

/// The Enumeration element of a SimpleType (with Items) or a ScalarVariable (with declaredType).
#[derive(Deserialize)]
struct RawEnumeration {
    #[serde(rename = "@declaredType")]
    declared_type: Attr,
    #[serde(rename = "@quantity")]
    quantity: Attr,
    #[serde(rename = "@min")]
    min: Attr,
    #[serde(rename = "@max")]
    max: Attr,
    #[serde(rename = "@start")]
    start: Attr,
    #[serde(rename = "Item", default)]
    items: Vec<RawItem>,
}

#[derive(Deserialize)]
struct RawItem {
    #[serde(rename = "@name")]
    name: Attr,
    #[serde(rename = "@value")]
    value: Attr,
    #[serde(rename = "@description")]
    description: Attr,
}

#[derive(Deserialize)]
struct RawLogCategories {
    #[serde(rename = "Category", default)]
    categories: Vec<RawCategory>,
}

#[derive(Deserialize)]
struct RawCategory {
    #[serde(rename = "@name")]
    name: Attr,
    #[serde(rename = "@description")]
    description: Attr,
}

#[derive(Deserialize)]
struct RawDefaultExperiment {
    #[serde(rename = "@startTime")]
    start_time: Attr,
    #[serde(rename = "@stopTime")]
    stop_time: Attr,
    #[serde(rename = "@tolerance")]
    tolerance: Attr,
    #[serde(rename = "@stepSize")]
    step_size: Attr,
}

#[derive(Deserialize)]
struct RawModelVariables {
    #[serde(rename = "ScalarVariable", default)]
    variables: Vec<RawScalarVariable>,
}

#[derive(Deserialize)]
struct RawScalarVariable {
    #[serde(rename = "@name")]
    name: Attr,
    #[serde(rename = "@valueReference")]
    value_reference: Attr,
    #[serde(rename = "@description")]
    description: Attr,
    #[serde(rename = "@causality")]
    causality: Attr,
    #[serde(rename = "@variability")]
    variability: Attr,
    #[serde(rename = "@initial")]
    initial: Attr,
    #[serde(rename = "@canHandleMultipleSetPerTimeInstant")]
    can_handle_multiple_set_per_time_instant: Attr,
    #[serde(rename = "Real", default)]
    real: Vec<RawReal>,
    #[serde(rename = "Integer", default)]
    integer: Vec<RawInteger>,
    #[serde(rename = "Boolean", default)]
    boolean: Vec<RawStartOnly>,
    #[serde(rename = "String", default)]
    string: Vec<RawStartOnly>,
    #[serde(rename = "Enumeration", default)]
    enumeration: Vec<RawEnumeration>,
}

#[derive(Deserialize)]
struct RawModelStructure {
    #[serde(rename = "Outputs")]
    outputs: Option<RawUnknowns>,
    #[serde(rename = "Derivatives")]
    derivatives: Option<RawUnknowns>,
    #[serde(rename = "InitialUnknowns")]
    initial_unknowns: Option<RawUnknowns>,
}

#[derive(Deserialize)]
struct RawUnknowns {
    #[serde(rename = "Unknown", default)]
    unknowns: Vec<RawUnknown>,
}

#[derive(Deserialize)]
struct RawUnknown {
    #[serde(rename = "@index")]
    index: Attr,
    #[serde(rename = "@dependencies")]
    dependencies: Attr,
    #[serde(rename = "@dependenciesKind")]
    dependencies_kind: Attr,
}

// ---------------------------------------------------------------------------------------------
// Attribute parsing, each failure naming its element and attribute.

fn missing(element: &str, attribute: &str) -> Error {
    Error::Missing {
        element: element.to_string(),
        attribute: attribute.to_string(),
    }
}

fn invalid(element: &str, attribute: &str, value: &str, why: &str) -> Error {
    Error::Invalid {
        element: element.to_string(),
        attribute: attribute.to_string(),
        value: value.to_string(),
        why: why.to_string(),
    }
}

fn required(v: Attr, element: &str, attribute: &str) -> Result<String, Error> {
    v.ok_or_else(|| missing(element, attribute))
}

/// xs:boolean: `true`, `false`, `1`, `0` (whitespace collapsed).
fn opt_bool(v: &Attr, element: &str, attribute: &str) -> Result<Option<bool>, Error> {
    match v {
        None => Ok(None),
        Some(s) => match s.trim() {
            "true" | "1" => Ok(Some(true)),
            "false" | "0" => Ok(Some(false)),
            _ => Err(invalid(
                element,
                attribute,
                s,
                "not an xs:boolean (true/false)",
            )),
        },
    }
}

fn bool_or(v: &Attr, element: &str, attribute: &str, default: bool) -> Result<bool, Error> {
    Ok(opt_bool(v, element, attribute)?.unwrap_or(default))
}

/// xs:double. Rust's parser also takes `INF`, `-INF`, `NaN`; check() refuses non-finite values.
fn opt_f64(v: &Attr, element: &str, attribute: &str) -> Result<Option<f64>, Error> {
    match v {
        None => Ok(None),
        Some(s) => s
            .trim()
            .parse::<f64>()
            .map(Some)
            .map_err(|_| invalid(element, attribute, s, "not a number (xs:double)")),
    }
}

fn f64_or(v: &Attr, element: &str, attribute: &str, default: f64) -> Result<f64, Error> {
    Ok(opt_f64(v, element, attribute)?.unwrap_or(default))
}

fn opt_i32(v: &Attr, element: &str, attribute: &str) -> Result<Option<i32>, Error> {
    match v {
        None => Ok(None),
        Some(s) => {
            let t = s.trim();
            // xs:int allows a leading '+', which Rust's parser also accepts.
            t.parse::<i32>()
                .map(Some)
                .map_err(|_| invalid(element, attribute, s, "not a 32-bit integer (xs:int)"))
        }
    }
}

fn i32_or(v: &Attr, element: &str, attribute: &str, default: i32) -> Result<i32, Error> {
    Ok(opt_i32(v, element, attribute)?.unwrap_or(default))
}

fn opt_u32(v: &Attr, element: &str, attribute: &str) -> Result<Option<u32>, Error> {
    match v {
        None => Ok(None),
        Some(s) => s.trim().parse::<u32>().map(Some).map_err(|_| {
            invalid(
                element,
                attribute,
                s,
                "not an unsigned 32-bit integer (xs:unsignedInt)",
            )
        }),
    }
}

fn u32_or(v: &Attr, element: &str, attribute: &str, default: u32) -> Result<u32, Error> {
    Ok(opt_u32(v, element, attribute)?.unwrap_or(default))
}

/// A whitespace-separated list of xs:unsignedInt.
fn opt_u32_list(v: &Attr, element: &str, attribute: &str) -> Result<Option<Vec<u32>>, Error> {
    match v {
        None => Ok(None),
        Some(s) => s
            .split_whitespace()
            .map(|t| {
                t.parse::<u32>().map_err(|_| {
                    invalid(
                        element,
                        attribute,
                        s,
                        &format!("'{t}' is not an unsigned integer"),
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some),
    }
}

fn opt_string_list(v: &Attr) -> Option<Vec<String>> {
    v.as_ref()
        .map(|s| s.split_whitespace().map(str::to_string).collect())
}

fn opt_enum<T>(
    v: &Attr,
    element: &str,
    attribute: &str,
    parse: fn(&str) -> Option<T>,
    allowed: &str,
) -> Result<Option<T>, Error> {
    match v {
        None => Ok(None),
        Some(s) => parse(s.trim())
            .map(Some)
            .ok_or_else(|| invalid(element, attribute, s, &format!("expected one of {allowed}"))),
    }
}

// ---------------------------------------------------------------------------------------------
// Conversion.

/// Deepest element nesting accepted (an FMI 2.0 modelDescription needs about 5 levels). Deeper
/// documents are refused before the parser sees them: its time grows with the square of the
/// depth (docs/fmi.md, "Importer limits").
pub const MAX_DEPTH: usize = 64;

pub(crate) fn from_xml(xml: &str) -> Result<ModelDescription, Error> {
    check_root_element(xml)?;
    check_depth(xml)?;
    let raw: RawRoot = serde_xml_rs::SerdeXml::new()
        // Vendors may interleave unknown elements; keep collecting repeated children anyway.
        .overlapping_sequences(true)
        .from_str(xml)
        .map_err(|e| Error::Xml(e.to_string()))?;
    convert_root(raw)
}

/// One linear pass over the markup: `Err` once elements nest deeper than [`MAX_DEPTH`].
/// Comments, CDATA sections, processing instructions and declarations are skipped; quoted
/// attribute values may hold `>`.
fn check_depth(xml: &str) -> Result<(), Error> {
    let b = xml.as_bytes();
    let skip_to = |from: usize, end: &str| {
        xml[from..]
            .find(end)
            .map_or(b.len(), |k| from + k + end.len())
    };
    let mut depth = 0usize;
    let mut i = 0;
    while let Some(k) = xml[i..].find('<') {
        i += k;
        let rest = &xml[i..];
        if rest.starts_with("<!--") {
            i = skip_to(i + 4, "-->");
        } else if rest.starts_with("<![CDATA[") {
            i = skip_to(i + 9, "]]>");
        } else if rest.starts_with("<?") {
            i = skip_to(i + 2, "?>");
        } else if rest.starts_with("<!") {
            i = skip_to(i + 2, ">");
        } else if rest.starts_with("</") {
            depth = depth.saturating_sub(1);
            i = skip_to(i + 2, ">");
        } else {
            // A start tag: to its '>' outside quotes; `/>` closes it at once.
            let mut j = i + 1;
            let mut quote = None;
            while j < b.len() {
                match (quote, b[j]) {
                    (None, b'"' | b'\'') => quote = Some(b[j]),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                j += 1;
            }
            if j >= b.len() || b[j - 1] != b'/' {
                depth += 1;
                if depth > MAX_DEPTH {
                    return Err(Error::Xml(format!(
                        "elements nest deeper than {MAX_DEPTH} levels"
                    )));
                }
            }
            i = (j + 1).min(b.len());
        }
    }
    Ok(())
}

/// serde-xml-rs does not check the root element's name; a wrong document should not parse as an
/// empty description with misleading "missing attribute" errors.
fn check_root_element(xml: &str) -> Result<(), Error> {
    let mut rest = xml.trim_start_matches('\u{feff}');
    loop {
        rest = rest.trim_start();
        if let Some(r) = rest.strip_prefix("<?") {
            rest = r.split_once("?>").map(|(_, t)| t).unwrap_or("");
        } else if let Some(r) = rest.strip_prefix("<!--") {
            rest = r.split_once("-->").map(|(_, t)| t).unwrap_or("");
        } else if let Some(r) = rest.strip_prefix("<!") {
            // DOCTYPE without an internal subset.
            rest = r.split_once('>').map(|(_, t)| t).unwrap_or("");
        } else {
            break;
        }
    }
    let Some(r) = rest.strip_prefix('<') else {
        return Err(Error::Xml("no root element".to_string()));
    };
    let name: String = r
        .chars()
        .take_while(|c| !c.is_whitespace() && *c != '>' && *c != '/')
        .collect();
    let local = name.rsplit(':').next().unwrap_or("");
    if local == "fmiModelDescription" {
        Ok(())
    } else {
        Err(Error::Xml(format!(
            "root element is <{name}>, expected <fmiModelDescription>"
        )))
    }
}

fn convert_root(r: RawRoot) -> Result<ModelDescription, Error> {
    const EL: &str = "fmiModelDescription";
    let fmi_version = required(r.fmi_version, EL, "fmiVersion")?;
    let model_name = required(r.model_name, EL, "modelName")?;
    let guid = required(r.guid, EL, "guid")?;
    let number_of_event_indicators =
        opt_u32(&r.number_of_event_indicators, EL, "numberOfEventIndicators")?;

    let model_exchange = r.model_exchange.map(convert_me).transpose()?;
    let co_simulation = r.co_simulation.map(convert_cs).transpose()?;
    let unit_definitions = r
        .unit_definitions
        .map(|u| u.units)
        .unwrap_or_default()
        .into_iter()
        .enumerate()
        .map(|(i, u)| convert_unit(i, u))
        .collect::<Result<Vec<_>, _>>()?;
    let type_definitions = r
        .type_definitions
        .map(|t| t.types)
        .unwrap_or_default()
        .into_iter()
        .enumerate()
        .map(|(i, t)| convert_simple_type(i, t))
        .collect::<Result<Vec<_>, _>>()?;
    let log_categories = r
        .log_categories
        .map(|c| c.categories)
        .unwrap_or_default()
        .into_iter()
        .enumerate()
        .map(|(i, c)| {
            let el = format!("LogCategories/Category #{}", i + 1);
            Ok(LogCategory {
                name: required(c.name, &el, "name")?,
                description: c.description,
            })
        })
        .collect::<Result<Vec<_>, Error>>()?;
    let default_experiment = r
        .default_experiment
        .map(|d| {
            const DE: &str = "DefaultExperiment";
            Ok::<_, Error>(DefaultExperiment {
                start_time: opt_f64(&d.start_time, DE, "startTime")?,
                stop_time: opt_f64(&d.stop_time, DE, "stopTime")?,
                tolerance: opt_f64(&d.tolerance, DE, "tolerance")?,
                step_size: opt_f64(&d.step_size, DE, "stepSize")?,
            })
        })
        .transpose()?;
    let model_variables = r
        .model_variables
        .ok_or_else(|| Error::MissingElement {
            element: EL.to_string(),
            child: "ModelVariables".to_string(),
        })?
        .variables
        .into_iter()
        .enumerate()
        .map(|(i, v)| convert_variable(i, v))
        .collect::<Result<Vec<_>, _>>()?;
    let ms = r.model_structure.ok_or_else(|| Error::MissingElement {
        element: EL.to_string(),
        child: "ModelStructure".to_string(),
    })?;
    let model_structure = ModelStructure {
        outputs: convert_unknowns("Outputs", ms.outputs)?,
        derivatives: convert_unknowns("Derivatives", ms.derivatives)?,
        initial_unknowns: convert_unknowns("InitialUnknowns", ms.initial_unknowns)?,
    };

    Ok(ModelDescription {
        fmi_version,
        model_name,
        guid,
        description: r.description,
        author: r.author,
        version: r.version,
        copyright: r.copyright,
        license: r.license,
        generation_tool: r.generation_tool,
        generation_date_and_time: r.generation_date_and_time,
        variable_naming_convention: r.variable_naming_convention,
        number_of_event_indicators,
        co_simulation,
        model_exchange,
        unit_definitions,
        type_definitions,
        log_categories,
        default_experiment,
        model_variables,
        model_structure,
    })
}

fn convert_cs(c: RawCoSimulation) -> Result<CoSimulation, Error> {
    const EL: &str = "CoSimulation";
    Ok(CoSimulation {
        model_identifier: required(c.model_identifier, EL, "modelIdentifier")?,
        needs_execution_tool: bool_or(&c.needs_execution_tool, EL, "needsExecutionTool", false)?,
        can_handle_variable_communication_step_size: bool_or(
            &c.can_handle_variable_communication_step_size,
            EL,
            "canHandleVariableCommunicationStepSize",
            false,
        )?,
        can_interpolate_inputs: bool_or(
            &c.can_interpolate_inputs,
            EL,
            "canInterpolateInputs",
            false,
        )?,
        max_output_derivative_order: u32_or(
            &c.max_output_derivative_order,
            EL,
            "maxOutputDerivativeOrder",
            0,
        )?,
        can_run_asynchronuously: bool_or(
            &c.can_run_asynchronuously,
            EL,
            "canRunAsynchronuously",
            false,
        )?,
        can_be_instantiated_only_once_per_process: bool_or(
            &c.can_be_instantiated_only_once_per_process,
            EL,
            "canBeInstantiatedOnlyOncePerProcess",
            false,
        )?,
        can_not_use_memory_management_functions: bool_or(
            &c.can_not_use_memory_management_functions,
            EL,
            "canNotUseMemoryManagementFunctions",
            false,
        )?,
        can_get_and_set_fmu_state: bool_or(
            &c.can_get_and_set_fmu_state,
            EL,
            "canGetAndSetFMUstate",
            false,
        )?,
        can_serialize_fmu_state: bool_or(
            &c.can_serialize_fmu_state,
            EL,
            "canSerializeFMUstate",
            false,
        )?,
        provides_directional_derivative: bool_or(
            &c.provides_directional_derivative,
            EL,
            "providesDirectionalDerivative",
            false,
        )?,
    })
}

fn convert_me(c: RawModelExchange) -> Result<ModelExchange, Error> {
    const EL: &str = "ModelExchange";
    Ok(ModelExchange {
        model_identifier: required(c.model_identifier, EL, "modelIdentifier")?,
        needs_execution_tool: bool_or(&c.needs_execution_tool, EL, "needsExecutionTool", false)?,
        completed_integrator_step_not_needed: bool_or(
            &c.completed_integrator_step_not_needed,
            EL,
            "completedIntegratorStepNotNeeded",
            false,
        )?,
        can_be_instantiated_only_once_per_process: bool_or(
            &c.can_be_instantiated_only_once_per_process,
            EL,
            "canBeInstantiatedOnlyOncePerProcess",
            false,
        )?,
        can_not_use_memory_management_functions: bool_or(
            &c.can_not_use_memory_management_functions,
            EL,
            "canNotUseMemoryManagementFunctions",
            false,
        )?,
        can_get_and_set_fmu_state: bool_or(
            &c.can_get_and_set_fmu_state,
            EL,
            "canGetAndSetFMUstate",
            false,
        )?,
        can_serialize_fmu_state: bool_or(
            &c.can_serialize_fmu_state,
            EL,
            "canSerializeFMUstate",
            false,
        )?,
        provides_directional_derivative: bool_or(
            &c.provides_directional_derivative,
            EL,
            "providesDirectionalDerivative",
            false,
        )?,
    })
}

fn convert_unit(i: usize, u: RawUnit) -> Result<Unit, Error> {
    let name = required(u.name, &format!("UnitDefinitions/Unit #{}", i + 1), "name")?;
    let el = format!("Unit '{name}'");
    let base_unit = u
        .base_unit
        .map(|b| {
            let el = format!("{el} BaseUnit");
            Ok::<_, Error>(BaseUnit {
                kg: i32_or(&b.kg, &el, "kg", 0)?,
                m: i32_or(&b.m, &el, "m", 0)?,
                s: i32_or(&b.s, &el, "s", 0)?,
                a: i32_or(&b.a, &el, "A", 0)?,
                k: i32_or(&b.k, &el, "K", 0)?,
                mol: i32_or(&b.mol, &el, "mol", 0)?,
                cd: i32_or(&b.cd, &el, "cd", 0)?,
                rad: i32_or(&b.rad, &el, "rad", 0)?,
                factor: f64_or(&b.factor, &el, "factor", 1.0)?,
                offset: f64_or(&b.offset, &el, "offset", 0.0)?,
            })
        })
        .transpose()?;
    let display_units = u
        .display_units
        .into_iter()
        .enumerate()
        .map(|(j, d)| {
            let name = required(d.name, &format!("{el} DisplayUnit #{}", j + 1), "name")?;
            let del = format!("{el} DisplayUnit '{name}'");
            Ok(DisplayUnit {
                factor: f64_or(&d.factor, &del, "factor", 1.0)?,
                offset: f64_or(&d.offset, &del, "offset", 0.0)?,
                name,
            })
        })
        .collect::<Result<Vec<_>, Error>>()?;
    Ok(Unit {
        name,
        base_unit,
        display_units,
    })
}

fn convert_simple_type(i: usize, mut t: RawSimpleType) -> Result<SimpleType, Error> {
    let name = required(
        t.name,
        &format!("TypeDefinitions/SimpleType #{}", i + 1),
        "name",
    )?;
    let el = format!("SimpleType '{name}'");
    let present =
        t.real.len() + t.integer.len() + t.boolean.len() + t.string.len() + t.enumeration.len();
    if present > 1 {
        return Err(Error::Xml(format!(
            "{el}: more than one type element (Real, Integer, Boolean, String, Enumeration)"
        )));
    }
    let kind = if let Some(r) = t.real.pop() {
        let el = format!("{el} Real");
        SimpleTypeKind::Real {
            quantity: r.quantity,
            unit: r.unit,
            display_unit: r.display_unit,
            relative_quantity: bool_or(&r.relative_quantity, &el, "relativeQuantity", false)?,
            min: opt_f64(&r.min, &el, "min")?,
            max: opt_f64(&r.max, &el, "max")?,
            nominal: opt_f64(&r.nominal, &el, "nominal")?,
            unbounded: bool_or(&r.unbounded, &el, "unbounded", false)?,
        }
    } else if let Some(n) = t.integer.pop() {
        let el = format!("{el} Integer");
        SimpleTypeKind::Integer {
            quantity: n.quantity,
            min: opt_i32(&n.min, &el, "min")?,
            max: opt_i32(&n.max, &el, "max")?,
        }
    } else if !t.boolean.is_empty() {
        SimpleTypeKind::Boolean
    } else if !t.string.is_empty() {
        SimpleTypeKind::String
    } else if let Some(e) = t.enumeration.pop() {
        let eel = format!("{el} Enumeration");
        let items = e
            .items
            .into_iter()
            .enumerate()
            .map(|(j, it)| {
                let name = required(it.name, &format!("{eel} Item #{}", j + 1), "name")?;
                let iel = format!("{eel} Item '{name}'");
                let value =
                    opt_i32(&it.value, &iel, "value")?.ok_or_else(|| missing(&iel, "value"))?;
                Ok(EnumerationItem {
                    name,
                    value,
                    description: it.description,
                })
            })
            .collect::<Result<Vec<_>, Error>>()?;
        SimpleTypeKind::Enumeration {
            quantity: e.quantity,
            items,
        }
    } else {
        return Err(Error::MissingElement {
            element: el,
            child: "Real|Integer|Boolean|String|Enumeration".to_string(),
        });
    };
    Ok(SimpleType {
        name,
        description: t.description,
        kind,
    })
}

fn convert_variable(i: usize, mut v: RawScalarVariable) -> Result<ScalarVariable, Error> {
    let name = required(v.name, &format!("ScalarVariable #{}", i + 1), "name")?;
    let el = format!("ScalarVariable '{name}'");
    let value_reference = opt_u32(&v.value_reference, &el, "valueReference")?
        .ok_or_else(|| missing(&el, "valueReference"))?;
    let causality = opt_enum(
        &v.causality,
        &el,
        "causality",
        Causality::parse,
        "parameter, calculatedParameter, input, output, local, independent",
    )?
    .unwrap_or_default();
    let variability = opt_enum(
        &v.variability,
        &el,
        "variability",
        Variability::parse,
        "constant, fixed, tunable, discrete, continuous",
    )?;
    let initial = opt_enum(
        &v.initial,
        &el,
        "initial",
        Initial::parse,
        "exact, approx, calculated",
    )?;
    let can_handle_multiple_set_per_time_instant = opt_bool(
        &v.can_handle_multiple_set_per_time_instant,
        &el,
        "canHandleMultipleSetPerTimeInstant",
    )?;

    let present =
        v.real.len() + v.integer.len() + v.boolean.len() + v.string.len() + v.enumeration.len();
    if present > 1 {
        return Err(Error::Xml(format!(
            "{el}: more than one type element (Real, Integer, Boolean, String, Enumeration)"
        )));
    }
    let kind = if let Some(r) = v.real.pop() {
        let el = format!("{el} Real");
        VariableKind::Real(RealAttrs {
            declared_type: r.declared_type,
            quantity: r.quantity,
            unit: r.unit,
            display_unit: r.display_unit,
            relative_quantity: bool_or(&r.relative_quantity, &el, "relativeQuantity", false)?,
            min: opt_f64(&r.min, &el, "min")?,
            max: opt_f64(&r.max, &el, "max")?,
            nominal: opt_f64(&r.nominal, &el, "nominal")?,
            unbounded: bool_or(&r.unbounded, &el, "unbounded", false)?,
            start: opt_f64(&r.start, &el, "start")?,
            derivative: opt_u32(&r.derivative, &el, "derivative")?,
            reinit: bool_or(&r.reinit, &el, "reinit", false)?,
        })
    } else if let Some(n) = v.integer.pop() {
        let el = format!("{el} Integer");
        VariableKind::Integer(IntegerAttrs {
            declared_type: n.declared_type,
            quantity: n.quantity,
            min: opt_i32(&n.min, &el, "min")?,
            max: opt_i32(&n.max, &el, "max")?,
            start: opt_i32(&n.start, &el, "start")?,
        })
    } else if let Some(b) = v.boolean.pop() {
        VariableKind::Boolean {
            start: opt_bool(&b.start, &format!("{el} Boolean"), "start")?,
        }
    } else if let Some(s) = v.string.pop() {
        VariableKind::String { start: s.start }
    } else if let Some(e) = v.enumeration.pop() {
        let el = format!("{el} Enumeration");
        VariableKind::Enumeration(EnumAttrs {
            declared_type: required(e.declared_type, &el, "declaredType")?,
            quantity: e.quantity,
            min: opt_i32(&e.min, &el, "min")?,
            max: opt_i32(&e.max, &el, "max")?,
            start: opt_i32(&e.start, &el, "start")?,
        })
    } else {
        return Err(Error::MissingElement {
            element: el,
            child: "Real|Integer|Boolean|String|Enumeration".to_string(),
        });
    };

    Ok(ScalarVariable {
        name,
        value_reference,
        description: v.description,
        causality,
        variability,
        initial,
        can_handle_multiple_set_per_time_instant,
        kind,
    })
}

fn convert_unknowns(list: &str, raw: Option<RawUnknowns>) -> Result<Vec<Unknown>, Error> {
    raw.map(|u| u.unknowns)
        .unwrap_or_default()
        .into_iter()
        .enumerate()
        .map(|(i, u)| {
            let el = format!("ModelStructure/{list}/Unknown #{}", i + 1);
            let index = opt_u32(&u.index, &el, "index")?.ok_or_else(|| missing(&el, "index"))?;
            Ok(Unknown {
                index,
                dependencies: opt_u32_list(&u.dependencies, &el, "dependencies")?,
                dependencies_kind: opt_string_list(&u.dependencies_kind),
            })
        })
        .collect()
}

#[cfg(test)]
mod depth_tests {
    use super::*;

    fn deep(n: usize) -> String {
        format!(
            "<fmiModelDescription>{}{}</fmiModelDescription>",
            "<a x='>'>".repeat(n),
            "</a>".repeat(n)
        )
    }

    #[test]
    fn nesting_beyond_the_limit_is_refused_quickly() {
        assert!(check_depth(&deep(MAX_DEPTH - 1)).is_ok());
        assert!(check_depth(&deep(MAX_DEPTH)).is_err());
        let t0 = std::time::Instant::now();
        let e = check_depth(&deep(100_000)).unwrap_err();
        assert!(e.to_string().contains("64 levels"), "{e}");
        let e = from_xml(&deep(100_000)).unwrap_err();
        assert!(e.to_string().contains("64 levels"), "{e}");
        assert!(t0.elapsed() < std::time::Duration::from_secs(1));
    }

    #[test]
    fn self_closing_tags_comments_and_declarations_do_not_nest() {
        let flat = format!(
            "<?xml version='1.0'?><!-- <a><a> --><!DOCTYPE x><r a=\"/>\">{}<![CDATA[<b><b>]]></r>",
            "<v/><w a='1' />".repeat(1000)
        );
        assert!(check_depth(&flat).is_ok());
    }
}
