//! The FMI 2.0 rules of docs/fmi.md §14.3 (FMI 2.0.4 sections 2.2.1-2.2.8), in the spirit of fmpy's
//! validator. Every message names the element or variable at fault.

use std::collections::{BTreeSet, HashMap, HashSet};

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

struct Problems(Vec<Problem>);

impl Problems {
    /// An error: the description breaks FMI 2.0 in a way an importer must refuse.
    fn add(&mut self, message: String) {
        self.0.push(Problem::new(message));
    }

    /// A warning: broken or suspect, but an importer can work around it.
    fn warn(&mut self, message: String) {
        self.0.push(Problem::warning(message));
    }

    /// xs:double may be INF or NaN; FMI quantities here may not.
    fn finite(&mut self, what: &str, attribute: &str, value: Option<f64>) {
        if let Some(x) = value
            && !x.is_finite()
        {
            self.add(format!("{what}: {attribute}={x} is not finite"));
        }
    }

    /// XML 1.0 cannot carry most control characters, even as character references.
    fn xml_text(&mut self, what: &str, attribute: &str, value: &str) {
        if let Some(c) = value.chars().find(|c| !is_xml_char(*c)) {
            self.warn(format!(
                "{what}: {attribute} contains U+{:04X}, which XML 1.0 cannot represent",
                c as u32
            ));
        }
    }

    fn xml_opt(&mut self, what: &str, attribute: &str, value: &Option<String>) {
        if let Some(v) = value {
            self.xml_text(what, attribute, v);
        }
    }
}

fn is_xml_char(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}' | '\u{10000}'..)
}

/// A C identifier (FMI 2.0: modelIdentifier is "a short class name according to C syntax").
fn is_c_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

pub(crate) fn check(md: &ModelDescription) -> Vec<Problem> {
    let mut p = Problems(Vec::new());
    check_root(md, &mut p);
    check_units(md, &mut p);
    check_types(md, &mut p);
    check_log_categories(md, &mut p);
    check_default_experiment(md, &mut p);
    check_variables(md, &mut p);
    check_model_structure(md, &mut p);
    p.0
}

fn check_root(md: &ModelDescription, p: &mut Problems) {
    const EL: &str = "fmiModelDescription";
    if md.fmi_version != "2.0" {
        p.add(format!(
            "{EL}: fmiVersion is '{}', expected '2.0'",
            md.fmi_version
        ));
    }
    if md.model_name.is_empty() {
        p.add(format!("{EL}: modelName is empty"));
    }
    if md.guid.is_empty() {
        p.add(format!("{EL}: guid is empty"));
    }
    if let Some(dt) = &md.generation_date_and_time
        && !is_xs_date_time(dt)
    {
        p.warn(format!(
            "{EL}: generationDateAndTime '{dt}' is not an xs:dateTime (e.g. 2024-05-01T12:00:00Z)"
        ));
    }
    if let Some(c) = &md.variable_naming_convention
        && c != "flat"
        && c != "structured"
    {
        p.warn(format!(
            "{EL}: variableNamingConvention '{c}' is neither 'flat' nor 'structured'"
        ));
    }
    for (attr, value) in [
        ("fmiVersion", Some(&md.fmi_version)),
        ("modelName", Some(&md.model_name)),
        ("guid", Some(&md.guid)),
        ("description", md.description.as_ref()),
        ("author", md.author.as_ref()),
        ("version", md.version.as_ref()),
        ("copyright", md.copyright.as_ref()),
        ("license", md.license.as_ref()),
        ("generationTool", md.generation_tool.as_ref()),
    ] {
        if let Some(v) = value {
            p.xml_text(EL, attr, v);
        }
    }

    match &md.co_simulation {
        None => p.add("no <CoSimulation> element: not a co-simulation FMU".to_string()),
        Some(cs) => check_model_identifier("CoSimulation", &cs.model_identifier, p),
    }
    if let Some(me) = &md.model_exchange {
        check_model_identifier("ModelExchange", &me.model_identifier, p);
    }
}

fn check_model_identifier(el: &str, id: &str, p: &mut Problems) {
    if id.is_empty() {
        p.add(format!("{el}: modelIdentifier is empty"));
    } else if !is_c_identifier(id) {
        p.add(format!(
            "{el}: modelIdentifier '{id}' is not a C identifier (letters, digits, '_')"
        ));
    }
}

fn check_units(md: &ModelDescription, p: &mut Problems) {
    let mut names = HashSet::new();
    for u in &md.unit_definitions {
        let el = format!("Unit '{}'", u.name);
        if u.name.is_empty() {
            p.warn("UnitDefinitions: a Unit has an empty name".to_string());
        }
        if !names.insert(u.name.as_str()) {
            p.warn(format!("{el}: unit name is not unique"));
        }
        p.xml_text(&el, "name", &u.name);
        if let Some(b) = &u.base_unit {
            p.finite(&format!("{el} BaseUnit"), "factor", Some(b.factor));
            p.finite(&format!("{el} BaseUnit"), "offset", Some(b.offset));
        }
        let mut display = HashSet::new();
        for d in &u.display_units {
            let del = format!("{el} DisplayUnit '{}'", d.name);
            if d.name.is_empty() {
                p.warn(format!("{el}: a DisplayUnit has an empty name"));
            }
            if !display.insert(d.name.as_str()) {
                p.warn(format!(
                    "{del}: display unit name is not unique in its unit"
                ));
            }
            p.xml_text(&del, "name", &d.name);
            p.finite(&del, "factor", Some(d.factor));
            p.finite(&del, "offset", Some(d.offset));
        }
    }
}

fn find_unit<'a>(md: &'a ModelDescription, name: &str) -> Option<&'a Unit> {
    md.unit_definitions.iter().find(|u| u.name == name)
}

/// `unit` must be declared, and `display_unit` must be a DisplayUnit of it.
fn check_unit_refs(
    md: &ModelDescription,
    what: &str,
    unit: Option<&str>,
    display_unit: Option<&str>,
    p: &mut Problems,
) {
    let declared = unit.and_then(|u| find_unit(md, u));
    if let Some(u) = unit
        && declared.is_none()
    {
        p.warn(format!(
            "{what}: unit '{u}' is not declared in UnitDefinitions"
        ));
    }
    if let Some(d) = display_unit {
        match (unit, declared) {
            (None, _) => p.warn(format!("{what}: displayUnit '{d}' given without a unit")),
            (Some(u), Some(decl)) if !decl.display_units.iter().any(|x| x.name == d) => p.warn(
                format!("{what}: displayUnit '{d}' is not a DisplayUnit of unit '{u}'"),
            ),
            _ => {}
        }
    }
}

fn check_types(md: &ModelDescription, p: &mut Problems) {
    let mut names = HashSet::new();
    for t in &md.type_definitions {
        let el = format!("SimpleType '{}'", t.name);
        if t.name.is_empty() {
            p.warn("TypeDefinitions: a SimpleType has an empty name".to_string());
        }
        if !names.insert(t.name.as_str()) {
            p.add(format!("{el}: type name is not unique"));
        }
        p.xml_text(&el, "name", &t.name);
        p.xml_opt(&el, "description", &t.description);
        match &t.kind {
            SimpleTypeKind::Real {
                unit,
                display_unit,
                min,
                max,
                nominal,
                ..
            } => {
                p.finite(&el, "min", *min);
                p.finite(&el, "max", *max);
                p.finite(&el, "nominal", *nominal);
                if let (Some(lo), Some(hi)) = (min, max)
                    && lo > hi
                {
                    p.add(format!("{el}: min={lo} > max={hi}"));
                }
                check_unit_refs(md, &el, unit.as_deref(), display_unit.as_deref(), p);
            }
            SimpleTypeKind::Integer { min, max, .. } => {
                if let (Some(lo), Some(hi)) = (min, max)
                    && lo > hi
                {
                    p.add(format!("{el}: min={lo} > max={hi}"));
                }
            }
            SimpleTypeKind::Boolean | SimpleTypeKind::String => {}
            SimpleTypeKind::Enumeration { items, .. } => {
                if items.is_empty() {
                    p.add(format!("{el}: an Enumeration needs at least one Item"));
                }
                let mut item_names = HashSet::new();
                let mut values = HashSet::new();
                for it in items {
                    if !item_names.insert(it.name.as_str()) {
                        p.add(format!("{el}: Item name '{}' is not unique", it.name));
                    }
                    if !values.insert(it.value) {
                        p.add(format!(
                            "{el}: Item '{}' repeats the value {}",
                            it.name, it.value
                        ));
                    }
                    p.xml_text(&el, "Item name", &it.name);
                    p.xml_opt(&el, "Item description", &it.description);
                }
            }
        }
    }
}

fn check_log_categories(md: &ModelDescription, p: &mut Problems) {
    let mut names = HashSet::new();
    for c in &md.log_categories {
        let el = format!("LogCategories/Category '{}'", c.name);
        if c.name.is_empty() {
            p.warn("LogCategories: a Category has an empty name".to_string());
        }
        if !names.insert(c.name.as_str()) {
            p.warn(format!("{el}: category name is not unique"));
        }
        p.xml_text(&el, "name", &c.name);
        p.xml_opt(&el, "description", &c.description);
    }
}

fn check_default_experiment(md: &ModelDescription, p: &mut Problems) {
    const EL: &str = "DefaultExperiment";
    let Some(d) = &md.default_experiment else {
        return;
    };
    p.finite(EL, "startTime", d.start_time);
    p.finite(EL, "stopTime", d.stop_time);
    p.finite(EL, "tolerance", d.tolerance);
    p.finite(EL, "stepSize", d.step_size);
    if let (Some(a), Some(b)) = (d.start_time, d.stop_time)
        && a.is_finite()
        && b.is_finite()
        && a >= b
    {
        p.add(format!("{EL}: startTime={a} is not before stopTime={b}"));
    }
    if let Some(h) = d.step_size
        && h.is_finite()
        && h <= 0.0
    {
        p.add(format!("{EL}: stepSize={h} is not positive"));
    }
    if let Some(t) = d.tolerance
        && t.is_finite()
        && t <= 0.0
    {
        p.warn(format!("{EL}: tolerance={t} is not positive"));
    }
}

/// Legal (causality, variability) pairs, FMI 2.0 section 2.2.7.
fn legal_combination(c: Causality, v: Variability) -> bool {
    use Causality as C;
    use Variability as V;
    matches!(
        (c, v),
        (C::Parameter | C::CalculatedParameter, V::Fixed | V::Tunable)
            | (C::Input, V::Discrete | V::Continuous)
            | (C::Output, V::Constant | V::Discrete | V::Continuous)
            | (C::Local, _)
            | (C::Independent, V::Continuous)
    )
}

/// Legal explicit `initial` values for a legal (causality, variability) pair; empty: no `initial`.
fn legal_initials(c: Causality, v: Variability) -> &'static [Initial] {
    use Causality as C;
    use Initial as I;
    use Variability as V;
    match (c, v) {
        (C::Output | C::Local, V::Constant) => &[I::Exact],
        (C::Parameter, V::Fixed | V::Tunable) => &[I::Exact],
        (C::CalculatedParameter | C::Local, V::Fixed | V::Tunable) => &[I::Calculated, I::Approx],
        (C::Output | C::Local, V::Discrete | V::Continuous) => {
            &[I::Calculated, I::Exact, I::Approx]
        }
        _ => &[],
    }
}

fn check_variables(md: &ModelDescription, p: &mut Problems) {
    let mut names: HashMap<&str, usize> = HashMap::new();
    let mut vrs: HashMap<(VarType, u32), Vec<usize>> = HashMap::new();
    let mut independents = Vec::new();
    let structured = md.variable_naming_convention.as_deref() == Some("structured");

    for (i, v) in md.model_variables.iter().enumerate() {
        let el = format!("ScalarVariable '{}'", v.name);
        if v.name.is_empty() {
            p.add(format!("ScalarVariable #{}: name is empty", i + 1));
        }
        if let Some(first) = names.insert(v.name.as_str(), i) {
            p.add(format!(
                "{el}: name is not unique (also ScalarVariable #{})",
                first + 1
            ));
        }
        p.xml_text(&el, "name", &v.name);
        p.xml_opt(&el, "description", &v.description);
        if structured {
            if !is_structured_name(&v.name) {
                p.warn(format!(
                    "{el}: not a legal name for variableNamingConvention 'structured'"
                ));
            }
        } else if v.name.contains(['\r', '\n', '\t']) {
            p.warn(format!(
                "{el}: a 'flat' name may not contain tab, line feed or carriage return"
            ));
        }

        // Variables of one type sharing a value reference are aliases (FMI 2.0 section 2.2.7:
        // the reference is unique per base type "with exception of variables that have
        // identical values"). Legal; checked below as sets.
        vrs.entry((v.var_type(), v.value_reference))
            .or_default()
            .push(i);

        if v.causality == Causality::Independent {
            independents.push(v.name.as_str());
            if !matches!(v.kind, VariableKind::Real(_)) {
                p.add(format!(
                    "{el}: an independent variable must be Real, not {}",
                    v.kind.type_name()
                ));
            }
        }

        // With an illegal combination or initial (reported), the start rules would only repeat it.
        let consistent = check_variability_and_initial(v, &el, p);
        check_start(v, consistent, &el, p);
        check_kind(md, v, &el, p);
    }

    let mut sets: Vec<&Vec<usize>> = vrs.values().filter(|s| s.len() > 1).collect();
    sets.sort();
    for set in sets {
        check_alias_set(md, set, p);
    }

    if independents.len() > 1 {
        p.add(format!(
            "ModelVariables: at most one independent variable is allowed, found {}",
            independents
                .iter()
                .map(|n| format!("'{n}'"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
}

/// One alias set (indices into ModelVariables, in order, at least two). An alias set is one
/// value, so at most one of its variables may carry a start value (the FMI Library behind the
/// FMU Compliance Checker refuses more); constants that agree are one value written twice.
/// Members of different variability or causality are legal but suspect (setting one changes
/// the other): a warning.
fn check_alias_set(md: &ModelDescription, set: &[usize], p: &mut Problems) {
    let vars: Vec<&ScalarVariable> = set.iter().map(|&i| &md.model_variables[i]).collect();
    let first = vars[0];
    let what = format!(
        "valueReference {} of type {:?}",
        first.value_reference,
        first.var_type()
    );
    let with_start: Vec<&ScalarVariable> = vars
        .iter()
        .copied()
        .filter(|v| v.kind.has_start())
        .collect();
    if with_start.len() > 1 {
        let agreeing_constants = with_start.iter().all(|v| {
            v.effective_variability() == Variability::Constant && v.kind == with_start[0].kind
        });
        if !agreeing_constants {
            p.add(format!(
                "ScalarVariable '{}': aliases of {what} ({}) have more than one start value: at most one variable of an alias set may have one",
                with_start[1].name,
                names_of(&with_start),
            ));
        }
    }
    let differ = |f: &dyn Fn(&ScalarVariable) -> String| vars.iter().any(|v| f(v) != f(first));
    if differ(&|v| v.effective_variability().to_string()) || differ(&|v| v.causality.to_string()) {
        p.warn(format!(
            "aliases of {what} ({}) differ in causality or variability",
            names_of(&vars)
        ));
    }
}

fn names_of(vars: &[&ScalarVariable]) -> String {
    vars.iter()
        .map(|v| format!("'{}'", v.name))
        .collect::<Vec<_>>()
        .join(", ")
}

/// False when the (causality, variability, initial) triple is illegal.
fn check_variability_and_initial(v: &ScalarVariable, el: &str, p: &mut Problems) -> bool {
    let is_real = matches!(v.kind, VariableKind::Real(_));
    let variability = v.effective_variability();
    if !is_real {
        match v.variability {
            None => p.warn(format!(
                "{el}: a {} variable needs an explicit variability (the default, continuous, is for Real only)",
                v.kind.type_name()
            )),
            Some(Variability::Continuous) => p.add(format!(
                "{el}: a {} variable cannot be continuous (only Real can)",
                v.kind.type_name()
            )),
            Some(_) => {}
        }
    }
    if !legal_combination(v.causality, variability) {
        p.add(format!(
            "{el}: causality '{}' with variability '{}' is not allowed",
            v.causality, variability
        ));
        return false;
    }
    if let Some(init) = v.initial {
        let legal = legal_initials(v.causality, variability);
        if legal.contains(&init) {
            return true;
        }
        if legal.is_empty() {
            p.add(format!(
                "{el}: causality '{}' with variability '{}' allows no initial attribute, found '{init}'",
                v.causality, variability
            ));
        } else {
            let list: Vec<&str> = legal.iter().map(|i| i.as_str()).collect();
            p.add(format!(
                "{el}: initial '{init}' is not allowed with causality '{}' and variability '{}' (allowed: {})",
                v.causality,
                variability,
                list.join(", ")
            ));
        }
        return false;
    }
    true
}

fn check_start(v: &ScalarVariable, consistent: bool, el: &str, p: &mut Problems) {
    let has = v.kind.has_start();
    let initial = if consistent {
        v.effective_initial()
    } else {
        None
    };
    let needs = v.causality == Causality::Input
        || matches!(initial, Some(Initial::Exact | Initial::Approx));
    if needs && !has {
        let why = if v.causality == Causality::Input {
            "an input".to_string()
        } else {
            format!("initial '{}'", initial.map_or("", |i| i.as_str()))
        };
        p.add(format!("{el}: a start value is required for {why}"));
    }
    if has {
        if v.causality == Causality::Independent {
            p.warn(format!(
                "{el}: an independent variable may not have a start value"
            ));
        } else if initial == Some(Initial::Calculated) {
            p.warn(format!(
                "{el}: a start value is not allowed with initial 'calculated'"
            ));
        }
    }
}

fn find_type<'a>(md: &'a ModelDescription, name: &str) -> Option<&'a SimpleType> {
    md.type_definitions.iter().find(|t| t.name == name)
}

/// The declared type, reporting a missing one or one of another kind.
fn declared<'a>(
    md: &'a ModelDescription,
    el: &str,
    declared_type: Option<&str>,
    expected: &str,
    matches_kind: fn(&SimpleTypeKind) -> bool,
    p: &mut Problems,
) -> Option<&'a SimpleTypeKind> {
    let name = declared_type?;
    match find_type(md, name) {
        None => {
            p.add(format!(
                "{el}: declaredType '{name}' is not in TypeDefinitions"
            ));
            None
        }
        Some(t) if !matches_kind(&t.kind) => {
            p.add(format!(
                "{el}: declaredType '{name}' is not a {expected} type"
            ));
            None
        }
        Some(t) => Some(&t.kind),
    }
}

/// `own_bounds`: the variable sets min or max itself (else a bad pair is its type's, reported there).
fn check_range<T: PartialOrd + std::fmt::Display + Copy>(
    el: &str,
    min: Option<T>,
    max: Option<T>,
    start: Option<T>,
    own_bounds: bool,
    p: &mut Problems,
) {
    if let (Some(lo), Some(hi)) = (min, max)
        && own_bounds
        && lo > hi
    {
        p.add(format!("{el}: min={lo} > max={hi}"));
    }
    if let (Some(lo), Some(s)) = (min, start)
        && s < lo
    {
        p.add(format!("{el}: start={s} is below min={lo}"));
    }
    if let (Some(hi), Some(s)) = (max, start)
        && s > hi
    {
        p.add(format!("{el}: start={s} is above max={hi}"));
    }
}

fn check_kind(md: &ModelDescription, v: &ScalarVariable, el: &str, p: &mut Problems) {
    match &v.kind {
        VariableKind::Real(r) => {
            p.finite(el, "min", r.min);
            p.finite(el, "max", r.max);
            p.finite(el, "nominal", r.nominal);
            p.finite(el, "start", r.start);
            let t = declared(
                md,
                el,
                r.declared_type.as_deref(),
                "Real",
                |k| matches!(k, SimpleTypeKind::Real { .. }),
                p,
            );
            let (t_unit, t_min, t_max) = match t {
                Some(SimpleTypeKind::Real { unit, min, max, .. }) => (unit.as_deref(), *min, *max),
                _ => (None, None, None),
            };
            // The variable's attributes override its type's (FMI 2.0 section 2.2.3).
            let unit = r.unit.as_deref().or(t_unit);
            if r.unit.is_some() || r.display_unit.is_some() {
                check_unit_refs(md, el, unit, r.display_unit.as_deref(), p);
            }
            check_range(
                el,
                r.min.or(t_min),
                r.max.or(t_max),
                r.start,
                r.min.is_some() || r.max.is_some(),
                p,
            );
            if let Some(d) = r.derivative {
                match d
                    .checked_sub(1)
                    .and_then(|i| md.model_variables.get(i as usize))
                {
                    None => p.add(format!(
                        "{el}: derivative={d} is not an index into ModelVariables (1..={})",
                        md.model_variables.len()
                    )),
                    Some(s) if !matches!(s.kind, VariableKind::Real(_)) => p.add(format!(
                        "{el}: derivative={d} refers to '{}', which is not Real",
                        s.name
                    )),
                    Some(s) if std::ptr::eq(s, v) => {
                        p.add(format!("{el}: derivative={d} refers to itself"))
                    }
                    Some(_) => {}
                }
            }
        }
        VariableKind::Integer(n) => {
            let t = declared(
                md,
                el,
                n.declared_type.as_deref(),
                "Integer",
                |k| matches!(k, SimpleTypeKind::Integer { .. }),
                p,
            );
            let (t_min, t_max) = match t {
                Some(SimpleTypeKind::Integer { min, max, .. }) => (*min, *max),
                _ => (None, None),
            };
            check_range(
                el,
                n.min.or(t_min),
                n.max.or(t_max),
                n.start,
                n.min.is_some() || n.max.is_some(),
                p,
            );
        }
        VariableKind::Boolean { .. } => {}
        VariableKind::String { start } => p.xml_opt(el, "start", start),
        VariableKind::Enumeration(e) => {
            let t = declared(
                md,
                el,
                Some(e.declared_type.as_str()),
                "Enumeration",
                |k| matches!(k, SimpleTypeKind::Enumeration { .. }),
                p,
            );
            if let Some(SimpleTypeKind::Enumeration { items, .. }) = t {
                if let Some(s) = e.start
                    && !items.iter().any(|it| it.value == s)
                {
                    p.add(format!(
                        "{el}: start={s} is not a value of enumeration '{}'",
                        e.declared_type
                    ));
                }
                // min/max default to the smallest/largest item value.
                let lo = e.min.or(items.iter().map(|it| it.value).min());
                let hi = e.max.or(items.iter().map(|it| it.value).max());
                check_range(el, lo, hi, e.start, e.min.is_some() || e.max.is_some(), p);
            } else {
                check_range(el, e.min, e.max, e.start, true, p);
            }
        }
    }
}

fn check_model_structure(md: &ModelDescription, p: &mut Problems) {
    let n = md.model_variables.len() as u32;
    let ms = &md.model_structure;
    let name_of = |i: u32| -> String {
        md.model_variables
            .get((i as usize).wrapping_sub(1))
            .map_or_else(|| "?".to_string(), |v| v.name.clone())
    };

    for (list, unknowns) in [
        ("Outputs", &ms.outputs),
        ("Derivatives", &ms.derivatives),
        ("InitialUnknowns", &ms.initial_unknowns),
    ] {
        let mut previous = 0u32;
        for u in unknowns.iter() {
            let el = format!("ModelStructure/{list}/Unknown index={}", u.index);
            if u.index == 0 || u.index > n {
                p.add(format!(
                    "{el}: index out of range 1..={n} (1-based into ModelVariables)"
                ));
            } else if u.index <= previous {
                p.warn(format!(
                    "{el} ('{}'): indices must be strictly ascending",
                    name_of(u.index)
                ));
            }
            previous = previous.max(u.index);
            check_dependencies(list, &el, u, n, p);
        }
    }

    // Outputs: exactly every output.
    let expected: BTreeSet<u32> = (1..=n)
        .filter(|&i| md.model_variables[i as usize - 1].causality == Causality::Output)
        .collect();
    compare_sets("Outputs", "an output", &expected, &ms.outputs, &name_of, p);

    // Derivatives refer to Real variables with a `derivative` attribute.
    let mut expected_initial: BTreeSet<u32> = (1..=n)
        .filter(|&i| is_initial_unknown_without_states(&md.model_variables[i as usize - 1]))
        .collect();
    for u in &ms.derivatives {
        let Some(der) = md.model_variables.get((u.index as usize).wrapping_sub(1)) else {
            continue;
        };
        let state = match &der.kind {
            VariableKind::Real(RealAttrs {
                derivative: Some(s),
                ..
            }) => *s,
            _ => {
                p.warn(format!(
                    "ModelStructure/Derivatives/Unknown index={}: '{}' is not a Real variable with a derivative attribute",
                    u.index, der.name
                ));
                continue;
            }
        };
        // States and derivatives with initial approx/calculated are initial unknowns too.
        for idx in [state, u.index] {
            if let Some(v) = md.model_variables.get((idx as usize).wrapping_sub(1))
                && matches!(
                    v.effective_initial(),
                    Some(Initial::Approx | Initial::Calculated)
                )
            {
                expected_initial.insert(idx);
            }
        }
    }
    compare_sets(
        "InitialUnknowns",
        "an initial unknown (an output with initial approx/calculated, a calculatedParameter, or a state or derivative with initial approx/calculated)",
        &expected_initial,
        &ms.initial_unknowns,
        &name_of,
        p,
    );
}

fn compare_sets(
    list: &str,
    what: &str,
    expected: &BTreeSet<u32>,
    actual: &[Unknown],
    name_of: &dyn Fn(u32) -> String,
    p: &mut Problems,
) {
    let actual: BTreeSet<u32> = actual.iter().map(|u| u.index).collect();
    for i in expected.difference(&actual) {
        p.warn(format!(
            "ScalarVariable '{}' (index {i}) is missing from ModelStructure/{list}",
            name_of(*i)
        ));
    }
    for i in actual.difference(expected) {
        p.warn(format!(
            "ModelStructure/{list}/Unknown index={i}: '{}' is not {what}",
            name_of(*i)
        ));
    }
}

fn check_dependencies(list: &str, el: &str, u: &Unknown, n: u32, p: &mut Problems) {
    if let Some(deps) = &u.dependencies {
        for d in deps {
            if *d == 0 || *d > n {
                p.add(format!("{el}: dependency {d} is out of range 1..={n}"));
            }
        }
    }
    if let Some(kinds) = &u.dependencies_kind {
        match &u.dependencies {
            None => p.warn(format!("{el}: dependenciesKind given without dependencies")),
            Some(deps) if deps.len() != kinds.len() => p.warn(format!(
                "{el}: dependencies has {} entries but dependenciesKind has {}",
                deps.len(),
                kinds.len()
            )),
            _ => {}
        }
        // FMI 2.0 section 2.2.8: InitialUnknowns allow only "dependent" and "constant".
        let allowed: &[&str] = if list == "InitialUnknowns" {
            &["dependent", "constant"]
        } else {
            &["dependent", "constant", "fixed", "tunable", "discrete"]
        };
        for k in kinds {
            if !allowed.contains(&k.as_str()) {
                p.warn(format!(
                    "{el}: dependenciesKind '{k}' is not one of {}",
                    allowed.join(", ")
                ));
            }
        }
    }
}

/// xs:dateTime: `-?YYYY-MM-DDThh:mm:ss(.s+)?(Z|(+|-)hh:mm)?`, with field ranges checked.
pub(crate) fn is_xs_date_time(s: &str) -> bool {
    fn digits(s: &str, n: usize) -> Option<(u32, &str)> {
        if s.len() < n || !s.as_bytes()[..n].iter().all(u8::is_ascii_digit) {
            return None;
        }
        Some((s[..n].parse().ok()?, &s[n..]))
    }
    let s = s.strip_prefix('-').unwrap_or(s);
    let year_len = s.bytes().take_while(u8::is_ascii_digit).count();
    // At least four digits; more only without a leading zero; year 0000 is not allowed (XSD 1.0).
    if year_len < 4 || (year_len > 4 && s.starts_with('0')) {
        return false;
    }
    let Ok(year) = s[..year_len].parse::<u64>() else {
        return false;
    };
    if year == 0 {
        return false;
    }
    let rest = &s[year_len..];
    let parse = || -> Option<bool> {
        let rest = rest.strip_prefix('-')?;
        let (month, rest) = digits(rest, 2)?;
        let rest = rest.strip_prefix('-')?;
        let (day, rest) = digits(rest, 2)?;
        let rest = rest.strip_prefix('T')?;
        let (hour, rest) = digits(rest, 2)?;
        let rest = rest.strip_prefix(':')?;
        let (minute, rest) = digits(rest, 2)?;
        let rest = rest.strip_prefix(':')?;
        let (second, mut rest) = digits(rest, 2)?;
        let mut fraction_zero = true;
        if let Some(r) = rest.strip_prefix('.') {
            let n = r.bytes().take_while(u8::is_ascii_digit).count();
            if n == 0 {
                return Some(false);
            }
            fraction_zero = r[..n].bytes().all(|b| b == b'0');
            rest = &r[n..];
        }
        let tz_ok = match rest {
            "" | "Z" => true,
            _ => {
                let r = rest.strip_prefix(['+', '-'])?;
                let (th, r) = digits(r, 2)?;
                let r = r.strip_prefix(':')?;
                let (tm, r) = digits(r, 2)?;
                r.is_empty() && tm <= 59 && (th < 14 || (th == 14 && tm == 0))
            }
        };
        let leap = year % 4 == 0 && (year % 100 != 0 || year % 400 == 0);
        let days_in_month = match month {
            1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
            4 | 6 | 9 | 11 => 30,
            2 if leap => 29,
            2 => 28,
            _ => return Some(false),
        };
        let time_ok = (hour <= 23 && minute <= 59 && second <= 59)
            || (hour == 24 && minute == 0 && second == 0 && fraction_zero);
        Some(tz_ok && (1..=days_in_month).contains(&day) && time_ok)
    };
    parse().unwrap_or(false)
}

/// The FMI 2.0 "structured" naming convention (section 2.2.9), as in fmpy's grammar:
/// `name = identifier | "der(" identifier ("," unsignedInteger)? ")"`,
/// `identifier = bname arrayIndices? ("." bname arrayIndices?)*`,
/// `bname = nondigit (nondigit | digit)* | qname`.
pub(crate) fn is_structured_name(s: &str) -> bool {
    fn unsigned(s: &[u8], i: &mut usize) -> bool {
        let start = *i;
        while *i < s.len() && s[*i].is_ascii_digit() {
            *i += 1;
        }
        *i > start
    }
    fn bname(s: &[u8], i: &mut usize) -> bool {
        match s.get(*i) {
            Some(b'\'') => {
                *i += 1;
                let start = *i;
                while let Some(&c) = s.get(*i) {
                    match c {
                        b'\'' => break,
                        b'\\' => {
                            if !matches!(
                                s.get(*i + 1),
                                Some(
                                    b'\''
                                        | b'"'
                                        | b'?'
                                        | b'\\'
                                        | b'a'
                                        | b'b'
                                        | b'f'
                                        | b'n'
                                        | b'r'
                                        | b't'
                                        | b'v'
                                )
                            ) {
                                return false;
                            }
                            *i += 2;
                        }
                        c if c.is_ascii_alphanumeric()
                            || b"_!#$%&()*+,-./:;<>=?@[]^{}|~ ".contains(&c) =>
                        {
                            *i += 1
                        }
                        _ => return false,
                    }
                }
                if *i == start || s.get(*i) != Some(&b'\'') {
                    return false;
                }
                *i += 1;
                true
            }
            Some(c) if c.is_ascii_alphabetic() || *c == b'_' => {
                while s
                    .get(*i)
                    .is_some_and(|c| c.is_ascii_alphanumeric() || *c == b'_')
                {
                    *i += 1;
                }
                true
            }
            _ => false,
        }
    }
    fn identifier(s: &[u8], i: &mut usize) -> bool {
        loop {
            if !bname(s, i) {
                return false;
            }
            if s.get(*i) == Some(&b'[') {
                *i += 1;
                loop {
                    if !unsigned(s, i) {
                        return false;
                    }
                    match s.get(*i) {
                        Some(b',') => *i += 1,
                        Some(b']') => {
                            *i += 1;
                            break;
                        }
                        _ => return false,
                    }
                }
            }
            if s.get(*i) == Some(&b'.') {
                *i += 1;
            } else {
                return true;
            }
        }
    }
    let b = s.as_bytes();
    let mut i = 0;
    if let Some(inner) = s.strip_prefix("der(") {
        let b = inner.as_bytes();
        if !identifier(b, &mut i) {
            return false;
        }
        if b.get(i) == Some(&b',') {
            i += 1;
            if !unsigned(b, &mut i) {
                return false;
            }
        }
        return b.get(i) == Some(&b')') && i + 1 == b.len();
    }
    identifier(b, &mut i) && i == b.len()
}
