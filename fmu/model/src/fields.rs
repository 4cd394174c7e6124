//! Tables of the real quantities of a plain struct: name, SI unit, display unit, description
//! and accessors, written once next to the struct. The FMUs declare their variables from these
//! tables (docs/fmu-interface.md), the harness and the tests read names from them, so a
//! quantity's name and unit are stated in one place. Nothing here is FMI-specific.

/// One real quantity of `T`, a scalar or a fixed-size array.
pub struct Field<T> {
    /// The name, or for an array the stem of `name_1 .. name_len`.
    pub name: &'static str,
    /// Per element of an array, what it is (`"x"`, `"vx"`, ...); empty for a scalar.
    pub labels: &'static [&'static str],
    /// An array's elements are `name_1, name_2, ..` when true, `name_<label>` when false.
    pub numbered: bool,
    /// SI unit in FMI notation (`"m/s2"`, `"N.m"`); empty if dimensionless.
    pub unit: &'static str,
    /// The unit to display (`"deg"` for `"rad"`); empty if the unit itself.
    pub display_unit: &'static str,
    pub description: &'static str,
    /// Element `i` (always 0 for a scalar).
    pub get: fn(&T, usize) -> f64,
    pub set: fn(&mut T, usize, f64),
}

/// One element of a [`Field`]: a scalar variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Element {
    pub index: usize,
    pub name: String,
    pub description: String,
}

impl<T> Field<T> {
    /// The number of elements (1 for a scalar).
    pub fn len(&self) -> usize {
        self.labels.len().max(1)
    }

    /// Element `i`'s reader, as a closure (for declarations that take one).
    pub fn getter(&self, i: usize) -> impl Fn(&T) -> f64 + Copy + Send + Sync + 'static
    where
        T: 'static,
    {
        let get = self.get;
        move |t| get(t, i)
    }

    /// Element `i`'s writer, as a closure.
    pub fn setter(&self, i: usize) -> impl Fn(&mut T, f64) + Copy + Send + Sync + 'static
    where
        T: 'static,
    {
        let set = self.set;
        move |t, v| set(t, i, v)
    }

    /// Always false: a field has at least one element.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The scalars of the field: a scalar's own name and description, or for an array
    /// `name_1 ..` (or `name_<label>`) described as `description, label`.
    pub fn elements(&self) -> impl Iterator<Item = Element> + '_ {
        (0..self.len()).map(|index| {
            if self.labels.is_empty() {
                Element {
                    index,
                    name: self.name.to_string(),
                    description: self.description.to_string(),
                }
            } else {
                let label = self.labels[index];
                let name = if self.numbered {
                    format!("{}_{}", self.name, index + 1)
                } else {
                    format!("{}_{label}", self.name)
                };
                Element {
                    index,
                    name,
                    description: format!("{}, {label}", self.description),
                }
            }
        })
    }
}

/// A table of the fields of `Self`.
pub trait Fields: Sized + 'static {
    const FIELDS: &'static [Field<Self>];

    /// The field with this element name (`"att_Qx_3"` finds `att_Qx`, element 2).
    fn find(name: &str) -> Option<(&'static Field<Self>, usize)> {
        Self::FIELDS
            .iter()
            .find_map(|f| f.elements().find(|e| e.name == name).map(|e| (f, e.index)))
    }
}

/// A [`Field`] entry: `field!("name", "unit", "display", "description", path.to.f64)` for a
/// scalar; `field!("stem", numbered ["a", "b"], ...)` for an array whose elements are
/// `stem_1, stem_2`; `field!("stem", named ["a", "b"], ...)` for `stem_a, stem_b`.
#[macro_export]
macro_rules! field {
    ($name:literal, numbered $labels:expr, $unit:literal, $display:literal, $desc:literal, $($path:tt)+) => {
        $crate::field!(@array true, $name, $labels, $unit, $display, $desc, $($path)+)
    };
    ($name:literal, named $labels:expr, $unit:literal, $display:literal, $desc:literal, $($path:tt)+) => {
        $crate::field!(@array false, $name, $labels, $unit, $display, $desc, $($path)+)
    };
    (@array $numbered:literal, $name:literal, $labels:expr, $unit:literal, $display:literal, $desc:literal, $($path:tt)+) => {
        $crate::fields::Field {
            name: $name,
            labels: &$labels,
            numbered: $numbered,
            unit: $unit,
            display_unit: $display,
            description: $desc,
            get: |t, i| t.$($path)+[i],
            set: |t, i, v| t.$($path)+[i] = v,
        }
    };
    ($name:literal, $unit:literal, $display:literal, $desc:literal, $($path:tt)+) => {
        $crate::fields::Field {
            name: $name,
            labels: &[],
            numbered: false,
            unit: $unit,
            display_unit: $display,
            description: $desc,
            get: |t, _| t.$($path)+,
            set: |t, _, v| t.$($path)+ = v,
        }
    };
}
