//! Declares FMI variables from the field tables of `quad-model` (docs/fmu-interface.md): a
//! table lists each quantity of a struct once (name, unit, display unit, description,
//! accessors), and [`declare`] turns every element into a variable of the FMU, reading (and for
//! inputs and parameters writing) that struct inside the model. Both quadcopter FMUs use it,
//! so their shared variables (the state, the command, the parameters) cannot drift apart.

use fmi2_export::DeclarationBuilder;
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

/// Capitalises the first letter: a field description as a variable's description.
pub fn sentence(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}

/// Declares one settable Real variable per element of `fields` (an input or a parameter),
/// named `prefix + element + suffix`, that reads the part `T` of the model through `part` and
/// writes it through `part_mut`, refusing non-finite values. The start values are the elements
/// of `defaults`.
pub fn declare<M: 'static, T: 'static>(
    b: &mut DeclarationBuilder<M>,
    fields: &'static [Field<T>],
    role: Role,
    naming: Naming,
    part: fn(&M) -> &T,
    part_mut: fn(&mut M) -> &mut T,
    defaults: &T,
) {
    for f in fields {
        for e in f.elements() {
            let name = format!("{}{}{}", naming.prefix, e.name, naming.suffix);
            let h = b.real_field(&name, part, part_mut, f.getter(e.index), f.setter(e.index));
            let h = match role {
                Role::Input => h.input(),
                Role::Parameter => h.parameter(),
            };
            h.start((f.get)(defaults, e.index))
                .with_unit(f.unit)
                .with_display_unit(f.display_unit)
                .description((naming.describe)(&e.description));
        }
    }
}

/// Declares one Real output per element of `fields`, named as [`declare`] names them, reading
/// the value `read` computes from the model.
pub fn declare_outputs<M: 'static, T: 'static>(
    b: &mut DeclarationBuilder<M>,
    fields: &'static [Field<T>],
    naming: Naming,
    read: fn(&M) -> T,
) {
    for f in fields {
        for e in f.elements() {
            let name = format!("{}{}{}", naming.prefix, e.name, naming.suffix);
            let get = f.getter(e.index);
            b.real(&name, move |m| get(&read(m)))
                .output()
                .with_unit(f.unit)
                .with_display_unit(f.display_unit)
                .description((naming.describe)(&e.description));
        }
    }
}
