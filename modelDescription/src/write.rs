//! Writing FMI 2.0 XML by hand: element order per `fmi2ModelDescription.xsd`, attributes escaped,
//! numbers in forms that parse back to the same bits.

use std::fmt::Write as _;

use crate::types::*;

/// Escapes an attribute value for use between double quotes. Tab, newline and carriage return become
/// character references, since attribute-value normalization would otherwise turn them into spaces.
pub(crate) fn escape_attr(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\t' => out.push_str("&#9;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            c => out.push(c),
        }
    }
    out
}

/// An xs:double that parses back to the same `f64`. Rust's `Display` and `LowerExp` both print the
/// shortest digits that round-trip; exponent form keeps 1e300 from becoming 301 characters.
/// Non-finite values become the xs:double spellings `INF`, `-INF`, `NaN` (check() reports them).
pub(crate) fn fmt_f64(x: f64) -> String {
    if x.is_nan() {
        "NaN".to_string()
    } else if x.is_infinite() {
        if x > 0.0 { "INF" } else { "-INF" }.to_string()
    } else if x == 0.0 || (1e-5..1e16).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn fmt_bool(b: bool) -> &'static str {
    if b { "true" } else { "false" }
}

/// Builds one start tag's attribute list.
struct Attrs(String);

impl Attrs {
    fn new() -> Self {
        Attrs(String::new())
    }
    fn s(&mut self, name: &str, value: &str) -> &mut Self {
        let _ = write!(self.0, " {name}=\"{}\"", escape_attr(value));
        self
    }
    fn os(&mut self, name: &str, value: &Option<String>) -> &mut Self {
        if let Some(v) = value {
            self.s(name, v);
        }
        self
    }
    fn f(&mut self, name: &str, value: f64) -> &mut Self {
        let _ = write!(self.0, " {name}=\"{}\"", fmt_f64(value));
        self
    }
    fn of(&mut self, name: &str, value: Option<f64>) -> &mut Self {
        if let Some(v) = value {
            self.f(name, v);
        }
        self
    }
    fn oi(&mut self, name: &str, value: Option<i32>) -> &mut Self {
        if let Some(v) = value {
            let _ = write!(self.0, " {name}=\"{v}\"");
        }
        self
    }
    fn ou(&mut self, name: &str, value: Option<u32>) -> &mut Self {
        if let Some(v) = value {
            let _ = write!(self.0, " {name}=\"{v}\"");
        }
        self
    }
    /// Written only when it differs from the XSD default.
    fn i_nz(&mut self, name: &str, value: i32) -> &mut Self {
        if value != 0 {
            let _ = write!(self.0, " {name}=\"{value}\"");
        }
        self
    }
    fn b(&mut self, name: &str, value: bool) -> &mut Self {
        let _ = write!(self.0, " {name}=\"{}\"", fmt_bool(value));
        self
    }
    fn ob(&mut self, name: &str, value: Option<bool>) -> &mut Self {
        if let Some(v) = value {
            self.b(name, v);
        }
        self
    }
    /// Written only when true (false is the XSD default).
    fn b_true(&mut self, name: &str, value: bool) -> &mut Self {
        if value {
            self.b(name, value);
        }
        self
    }
}

pub(crate) fn to_xml(md: &ModelDescription) -> String {
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");

    let mut a = Attrs::new();
    a.s("fmiVersion", &md.fmi_version)
        .s("modelName", &md.model_name)
        .s("guid", &md.guid)
        .os("description", &md.description)
        .os("author", &md.author)
        .os("version", &md.version)
        .os("copyright", &md.copyright)
        .os("license", &md.license)
        .os("generationTool", &md.generation_tool)
        .os("generationDateAndTime", &md.generation_date_and_time)
        .os("variableNamingConvention", &md.variable_naming_convention)
        .ou("numberOfEventIndicators", md.number_of_event_indicators);
    let _ = writeln!(x, "<fmiModelDescription{}>", a.0);

    if let Some(me) = &md.model_exchange {
        let mut a = Attrs::new();
        a.s("modelIdentifier", &me.model_identifier)
            .b_true("needsExecutionTool", me.needs_execution_tool)
            .b_true(
                "completedIntegratorStepNotNeeded",
                me.completed_integrator_step_not_needed,
            )
            .b_true(
                "canBeInstantiatedOnlyOncePerProcess",
                me.can_be_instantiated_only_once_per_process,
            )
            .b_true(
                "canNotUseMemoryManagementFunctions",
                me.can_not_use_memory_management_functions,
            )
            .b_true("canGetAndSetFMUstate", me.can_get_and_set_fmu_state)
            .b_true("canSerializeFMUstate", me.can_serialize_fmu_state)
            .b_true(
                "providesDirectionalDerivative",
                me.provides_directional_derivative,
            );
        let _ = writeln!(x, "  <ModelExchange{}/>", a.0);
    }

    if let Some(cs) = &md.co_simulation {
        // Every flag written explicitly: a reader sees the capabilities without knowing the defaults.
        let mut a = Attrs::new();
        a.s("modelIdentifier", &cs.model_identifier)
            .b("needsExecutionTool", cs.needs_execution_tool)
            .b(
                "canHandleVariableCommunicationStepSize",
                cs.can_handle_variable_communication_step_size,
            )
            .b("canInterpolateInputs", cs.can_interpolate_inputs)
            .ou(
                "maxOutputDerivativeOrder",
                Some(cs.max_output_derivative_order),
            )
            .b("canRunAsynchronuously", cs.can_run_asynchronuously)
            .b(
                "canBeInstantiatedOnlyOncePerProcess",
                cs.can_be_instantiated_only_once_per_process,
            )
            .b(
                "canNotUseMemoryManagementFunctions",
                cs.can_not_use_memory_management_functions,
            )
            .b("canGetAndSetFMUstate", cs.can_get_and_set_fmu_state)
            .b("canSerializeFMUstate", cs.can_serialize_fmu_state)
            .b(
                "providesDirectionalDerivative",
                cs.provides_directional_derivative,
            );
        let _ = writeln!(x, "  <CoSimulation{}/>", a.0);
    }

    if !md.unit_definitions.is_empty() {
        x.push_str("  <UnitDefinitions>\n");
        for u in &md.unit_definitions {
            write_unit(&mut x, u);
        }
        x.push_str("  </UnitDefinitions>\n");
    }

    if !md.type_definitions.is_empty() {
        x.push_str("  <TypeDefinitions>\n");
        for t in &md.type_definitions {
            write_simple_type(&mut x, t);
        }
        x.push_str("  </TypeDefinitions>\n");
    }

    if !md.log_categories.is_empty() {
        x.push_str("  <LogCategories>\n");
        for c in &md.log_categories {
            let mut a = Attrs::new();
            a.s("name", &c.name).os("description", &c.description);
            let _ = writeln!(x, "    <Category{}/>", a.0);
        }
        x.push_str("  </LogCategories>\n");
    }

    if let Some(d) = &md.default_experiment {
        let mut a = Attrs::new();
        a.of("startTime", d.start_time)
            .of("stopTime", d.stop_time)
            .of("tolerance", d.tolerance)
            .of("stepSize", d.step_size);
        let _ = writeln!(x, "  <DefaultExperiment{}/>", a.0);
    }

    x.push_str("  <ModelVariables>\n");
    for (i, v) in md.model_variables.iter().enumerate() {
        let _ = writeln!(x, "    <!-- {} -->", i + 1);
        write_variable(&mut x, v);
    }
    x.push_str("  </ModelVariables>\n");

    x.push_str("  <ModelStructure>\n");
    write_unknowns(&mut x, "Outputs", &md.model_structure.outputs);
    write_unknowns(&mut x, "Derivatives", &md.model_structure.derivatives);
    write_unknowns(
        &mut x,
        "InitialUnknowns",
        &md.model_structure.initial_unknowns,
    );
    x.push_str("  </ModelStructure>\n");

    x.push_str("</fmiModelDescription>\n");
    x
}

fn write_unit(x: &mut String, u: &Unit) {
    let mut a = Attrs::new();
    a.s("name", &u.name);
    if u.base_unit.is_none() && u.display_units.is_empty() {
        let _ = writeln!(x, "    <Unit{}/>", a.0);
        return;
    }
    let _ = writeln!(x, "    <Unit{}>", a.0);
    if let Some(b) = &u.base_unit {
        let mut a = Attrs::new();
        a.i_nz("kg", b.kg)
            .i_nz("m", b.m)
            .i_nz("s", b.s)
            .i_nz("A", b.a)
            .i_nz("K", b.k)
            .i_nz("mol", b.mol)
            .i_nz("cd", b.cd)
            .i_nz("rad", b.rad);
        // Bitwise comparison so that -0.0 survives the round trip.
        if b.factor.to_bits() != 1.0f64.to_bits() {
            a.f("factor", b.factor);
        }
        if b.offset.to_bits() != 0.0f64.to_bits() {
            a.f("offset", b.offset);
        }
        let _ = writeln!(x, "      <BaseUnit{}/>", a.0);
    }
    for d in &u.display_units {
        let mut a = Attrs::new();
        a.s("name", &d.name);
        if d.factor.to_bits() != 1.0f64.to_bits() {
            a.f("factor", d.factor);
        }
        if d.offset.to_bits() != 0.0f64.to_bits() {
            a.f("offset", d.offset);
        }
        let _ = writeln!(x, "      <DisplayUnit{}/>", a.0);
    }
    x.push_str("    </Unit>\n");
}

fn write_simple_type(x: &mut String, t: &SimpleType) {
    let mut a = Attrs::new();
    a.s("name", &t.name).os("description", &t.description);
    let _ = writeln!(x, "    <SimpleType{}>", a.0);
    match &t.kind {
        SimpleTypeKind::Real {
            quantity,
            unit,
            display_unit,
            relative_quantity,
            min,
            max,
            nominal,
            unbounded,
        } => {
            let mut a = Attrs::new();
            a.os("quantity", quantity)
                .os("unit", unit)
                .os("displayUnit", display_unit)
                .b_true("relativeQuantity", *relative_quantity)
                .of("min", *min)
                .of("max", *max)
                .of("nominal", *nominal)
                .b_true("unbounded", *unbounded);
            let _ = writeln!(x, "      <Real{}/>", a.0);
        }
        SimpleTypeKind::Integer { quantity, min, max } => {
            let mut a = Attrs::new();
            a.os("quantity", quantity).oi("min", *min).oi("max", *max);
            let _ = writeln!(x, "      <Integer{}/>", a.0);
        }
        SimpleTypeKind::Boolean => x.push_str("      <Boolean/>\n"),
        SimpleTypeKind::String => x.push_str("      <String/>\n"),
        SimpleTypeKind::Enumeration { quantity, items } => {
            let mut a = Attrs::new();
            a.os("quantity", quantity);
            let _ = writeln!(x, "      <Enumeration{}>", a.0);
            for it in items {
                let mut a = Attrs::new();
                a.s("name", &it.name)
                    .oi("value", Some(it.value))
                    .os("description", &it.description);
                let _ = writeln!(x, "        <Item{}/>", a.0);
            }
            x.push_str("      </Enumeration>\n");
        }
    }
    x.push_str("    </SimpleType>\n");
}

fn write_variable(x: &mut String, v: &ScalarVariable) {
    let mut a = Attrs::new();
    a.s("name", &v.name)
        .ou("valueReference", Some(v.value_reference))
        .os("description", &v.description)
        .s("causality", v.causality.as_str());
    if let Some(var) = v.variability {
        a.s("variability", var.as_str());
    }
    if let Some(init) = v.initial {
        a.s("initial", init.as_str());
    }
    a.ob(
        "canHandleMultipleSetPerTimeInstant",
        v.can_handle_multiple_set_per_time_instant,
    );
    let _ = writeln!(x, "    <ScalarVariable{}>", a.0);
    let mut a = Attrs::new();
    let tag = v.kind.type_name();
    match &v.kind {
        VariableKind::Real(r) => {
            a.os("declaredType", &r.declared_type)
                .os("quantity", &r.quantity)
                .os("unit", &r.unit)
                .os("displayUnit", &r.display_unit)
                .b_true("relativeQuantity", r.relative_quantity)
                .of("min", r.min)
                .of("max", r.max)
                .of("nominal", r.nominal)
                .b_true("unbounded", r.unbounded)
                .of("start", r.start)
                .ou("derivative", r.derivative)
                .b_true("reinit", r.reinit);
        }
        VariableKind::Integer(n) => {
            a.os("declaredType", &n.declared_type)
                .os("quantity", &n.quantity)
                .oi("min", n.min)
                .oi("max", n.max)
                .oi("start", n.start);
        }
        VariableKind::Boolean { start } => {
            a.ob("start", *start);
        }
        VariableKind::String { start } => {
            a.os("start", start);
        }
        VariableKind::Enumeration(e) => {
            a.s("declaredType", &e.declared_type)
                .os("quantity", &e.quantity)
                .oi("min", e.min)
                .oi("max", e.max)
                .oi("start", e.start);
        }
    }
    let _ = writeln!(x, "      <{tag}{}/>", a.0);
    x.push_str("    </ScalarVariable>\n");
}

fn write_unknowns(x: &mut String, list: &str, unknowns: &[Unknown]) {
    if unknowns.is_empty() {
        return;
    }
    let _ = writeln!(x, "    <{list}>");
    for u in unknowns {
        let mut a = Attrs::new();
        a.ou("index", Some(u.index));
        if let Some(d) = &u.dependencies {
            let list: Vec<String> = d.iter().map(u32::to_string).collect();
            a.s("dependencies", &list.join(" "));
        }
        if let Some(k) = &u.dependencies_kind {
            a.s("dependenciesKind", &k.join(" "));
        }
        let _ = writeln!(x, "      <Unknown{}/>", a.0);
    }
    let _ = writeln!(x, "    </{list}>");
}
