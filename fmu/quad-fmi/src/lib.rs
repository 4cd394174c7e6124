//! Declares FMI variables from the field tables of `quad-model` (docs/fmu-interface.md): a
//! table lists each quantity of a struct once (name, unit, display unit, description,
//! accessors), and [`declare`] turns every element into a variable of the FMU, reading (and for
//! inputs and parameters writing) that struct inside the model. Both quadcopter FMUs use it,
//! so their shared variables (the state, the command, the parameters) cannot drift apart.

use fmi2_export::{DeclarationBuilder, Variability};
use quad_model::Field;

/// What the declared variables are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Inputs; their start values come from the given defaults.
    Input,
    /// Fixed parameters with the given defaults as start values.
    Parameter,
}

/// How a table entry becomes a variable name and description.
#[derive(Clone, Copy, Debug)]
pub struct Naming {
    pub prefix: &'static str,
    pub suffix: &'static str,
    /// The variable's description from the element's (e.g. "Measured {}").
    pub describe: fn(&str) -> String,
}

impl Naming {
    /// The field's own name, its description as a sentence.
    pub const PLAIN: Naming = Naming {
        prefix: "",
        suffix: "",
        describe: sentence,
    };
}

/// A description that speaks for itself in an FMU, which ships none of the project's documents:
/// each parenthesised citation of them (`(docs/design.md §4.6)`, `(docs/...: why)`) is dropped,
/// and a citation of the paper's tables says whose tables they are (`(Table 2)` becomes
/// `(the paper's Table 2)`).
pub fn self_contained(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(open) = rest.find('(') {
        let Some(len) = rest[open..].find(')') else {
            break;
        };
        let group = &rest[open + 1..open + len];
        out.push_str(&rest[..open]);
        if group.contains("docs/") {
            // Also the space before it.
            let trimmed = out.trim_end().len();
            out.truncate(trimmed);
        } else if group.starts_with("Table") || group.starts_with("Tables") {
            out.push_str("(the paper's ");
            out.push_str(group);
            out.push(')');
        } else {
            out.push_str(&rest[open..=open + len]);
        }
        rest = &rest[open + len + 1..];
    }
    out.push_str(rest);
    out
}

/// Capitalises the first letter: a field description as a variable's description.
pub fn sentence(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}

/// A declared `[min, max]` per element name of a field table, `None` where a quantity has no
/// physical range (any finite value).
pub type Ranges = fn(&str) -> Option<(f64, f64)>;

/// No declared range: every finite value is accepted.
pub fn no_range(_: &str) -> Option<(f64, f64)> {
    None
}

/// The physical ranges of the vehicle's parameters (`QuadParams::FIELDS`), declared as
/// `min`/`max` by both FMUs (docs/fmu-interface.md, "Limits"). FMI's bounds are inclusive: a
/// quantity that must be > 0 gets a small positive minimum, far below any real vehicle; the
/// maxima keep every product of the models far from overflow.
pub fn params_range(name: &str) -> Option<(f64, f64)> {
    Some(match name {
        "m" => (1e-3, 1e3),
        "g" => (1e-3, 1e2),
        "KT" => (1e-12, 1.0),
        "b" => (1e-15, 1.0),
        "L" => (1e-3, 1e2),
        "Ixx" | "Iyy" | "Izz" => (1e-9, 1e3),
        "C_D" | "rho" => (0.0, 1e2),
        "Ax" | "Ay" | "Az" => (0.0, 1e3),
        "w_max" => (1.0, 1e6),
        _ => return None,
    })
}

/// The plausibility limits of a state (`State::FIELDS`, `quad_model::state::limits`), as
/// declared ranges of an initial state.
pub fn state_range(name: &str) -> Option<(f64, f64)> {
    use quad_model::state::limits::{ANGLE, POSITION, RATE, VELOCITY};
    let limit = match name {
        "x" | "y" | "z" => POSITION,
        "vx" | "vy" | "vz" => VELOCITY,
        "phi" | "theta" | "psi" => ANGLE,
        "p" | "q" | "r" => RATE,
        _ => return None,
    };
    Some((-limit, limit))
}

/// Declares one settable Real variable per element of `fields` (an input or a parameter),
/// named `prefix + element + suffix`, that reads the part `T` of the model through `part` and
/// writes it through `part_mut`, refusing non-finite values and values outside the range
/// `ranges` gives the element (declared as `min`/`max`). The start values are the elements of
/// `defaults`.
#[allow(clippy::too_many_arguments)] // one call per group of variables; each argument is one aspect
pub fn declare<M: 'static, T: 'static>(
    b: &mut DeclarationBuilder<M>,
    fields: &'static [Field<T>],
    role: Role,
    naming: Naming,
    part: fn(&M) -> &T,
    part_mut: fn(&mut M) -> &mut T,
    defaults: &T,
    ranges: Ranges,
) {
    for f in fields {
        for e in f.elements() {
            let name = format!("{}{}{}", naming.prefix, e.name, naming.suffix);
            let h = b.real_field(&name, part, part_mut, f.getter(e.index), f.setter(e.index));
            let h = match role {
                Role::Input => h.input(),
                Role::Parameter => h.parameter(),
            };
            let h = h
                .start((f.get)(defaults, e.index))
                .with_unit(f.unit)
                .with_display_unit(f.display_unit)
                .description(self_contained(&(naming.describe)(&e.description)));
            if let Some((lo, hi)) = ranges(&e.name) {
                h.min(lo).max(hi);
            }
        }
    }
}

/// Declares one Real output per element of `fields`, named as [`declare`] names them, reading
/// the value `read` computes from the model, with `variability`: `Continuous` for a plant's
/// state, `Discrete` for a sampled controller's outputs, which change only at its samples.
pub fn declare_outputs<M: 'static, T: 'static>(
    b: &mut DeclarationBuilder<M>,
    fields: &'static [Field<T>],
    naming: Naming,
    variability: Variability,
    read: fn(&M) -> T,
) {
    for f in fields {
        for e in f.elements() {
            let name = format!("{}{}{}", naming.prefix, e.name, naming.suffix);
            let get = f.getter(e.index);
            b.real(&name, move |m| get(&read(m)))
                .output()
                .variability(variability)
                .with_unit(f.unit)
                .with_display_unit(f.display_unit)
                .description(self_contained(&(naming.describe)(&e.description)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::self_contained;

    #[test]
    fn citations_of_the_projects_documents_are_dropped() {
        assert_eq!(
            self_contained("flat roll reference (docs/design.md §4)"),
            "flat roll reference"
        );
        assert_eq!(
            self_contained("the project's tuning (docs/design.md §6b: each change, measured)"),
            "the project's tuning"
        );
        assert_eq!(
            self_contained("1: join (docs/design.md §4.6), 0: none"),
            "1: join, 0: none"
        );
        assert_eq!(
            self_contained("state weight (Table 2), x"),
            "state weight (the paper's Table 2), x"
        );
        assert_eq!(
            self_contained("speed (after the clamp)"),
            "speed (after the clamp)"
        );
        assert_eq!(self_contained("unbalanced (paren"), "unbalanced (paren");
    }
}
