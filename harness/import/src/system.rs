//! A system of coupled FMUs: which FMUs (name -> file), how they are connected
//! (`fmu.var -> fmu.var`), their parameter/start values, the time grid and the master algorithm.
//! Built in code (the study) or read from a TOML file:
//!
//! ```toml
//! start = 0.0            # s, default 0
//! stop = 1.0             # s, required
//! step = 0.1             # s, the fixed communication step, required
//! algorithm = "gauss-seidel"   # or "jacobi"; default gauss-seidel
//! connect_by_name = false      # also connect every output to the equally named input of another FMU
//! connections = ["gain.y -> acc.u", "acc.y -> gain.u"]
//! bindings = []          # "a.v -> b.p": b's parameter p takes a.v's value after a's initialization
//!                        # ("a.v -> b.p + 0.5": plus a constant, for Real values)
//!
//! [[fmu]]                # in Gauss-Seidel order
//! name = "gain"
//! path = "gain.fmu"      # relative to the TOML file's folder
//! parameters = { k = 2.0, mode = "gain" }   # typed from the modelDescription
//!
//! [[fmu]]
//! name = "acc"
//! path = "acc.fmu"
//! ```
//!
//! Nothing here opens an FMU: names, types and causalities are checked by
//! [`crate::master::Master::new`] against the model descriptions.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The most communication steps a run may have (`(stop - start) / step`): every row is kept in
/// memory, so a run is refused beyond it (docs/fmi.md, "Importer limits").
pub const MAX_STEPS: usize = 1_000_000;

use serde::Deserialize;

/// The master algorithm of a fixed-step co-simulation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Algorithm {
    /// FMUs stepped one after the other in system order; each takes the newest values of its
    /// sources (those earlier in the order have already stepped).
    #[default]
    GaussSeidel,
    /// All inputs set from the values at `t_k`, then all FMUs stepped.
    Jacobi,
}

impl Algorithm {
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::GaussSeidel => "gauss-seidel",
            Algorithm::Jacobi => "jacobi",
        }
    }
}

impl FromStr for Algorithm {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().replace('_', "-").as_str() {
            "gauss-seidel" | "gaussseidel" | "gs" => Ok(Algorithm::GaussSeidel),
            "jacobi" => Ok(Algorithm::Jacobi),
            _ => Err(format!(
                "unknown algorithm \"{s}\" (expected \"gauss-seidel\" or \"jacobi\")"
            )),
        }
    }
}

impl fmt::Display for Algorithm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A parameter or start value as written by the user (TOML value or command-line text); typed
/// against the variable's declaration when it is applied.
#[derive(Clone, Debug, PartialEq)]
pub enum Literal {
    Real(f64),
    Int(i64),
    Bool(bool),
    /// Text: parsed by the variable's type (a number, `true`/`false`, an enumeration item name,
    /// or the string itself).
    Text(String),
}

impl fmt::Display for Literal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Literal::Real(v) => write!(f, "{v}"),
            Literal::Int(v) => write!(f, "{v}"),
            Literal::Bool(v) => write!(f, "{v}"),
            Literal::Text(s) => write!(f, "{s:?}"),
        }
    }
}

/// `fmu.variable`. The FMU name has no dot; the variable name may (`der(a.b)`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct VarRef {
    pub fmu: String,
    pub var: String,
}

impl VarRef {
    pub fn new(fmu: impl Into<String>, var: impl Into<String>) -> Self {
        Self {
            fmu: fmu.into(),
            var: var.into(),
        }
    }

    /// Parses `fmu.var` (split at the first dot).
    pub fn parse(s: &str) -> Result<Self, String> {
        let s = s.trim();
        match s.split_once('.') {
            Some((f, v)) if !f.is_empty() && !v.is_empty() => Ok(Self::new(f, v)),
            _ => Err(format!("\"{s}\" is not of the form fmu.variable")),
        }
    }
}

impl fmt::Display for VarRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.fmu, self.var)
    }
}

/// `from -> to`: the output `from` drives the input `to`.
#[derive(Clone, Debug, PartialEq)]
pub struct Connection {
    pub from: VarRef,
    pub to: VarRef,
    /// Added to a Real value on the way (bindings only: `a.x -> b.p + 0.5`): a plant started
    /// displaced from a controller's reference, say. 0 for connections.
    pub offset: f64,
}

impl Connection {
    pub fn new(from: VarRef, to: VarRef) -> Self {
        Self {
            from,
            to,
            offset: 0.0,
        }
    }

    /// A binding that adds `offset` to the Real value it carries.
    pub fn with_offset(mut self, offset: f64) -> Self {
        self.offset = offset;
        self
    }

    /// Parses `a.x -> b.u`, optionally followed by `+ c` or `- c` (a finite number).
    pub fn parse(s: &str) -> Result<Self, String> {
        let (a, b) = s
            .split_once("->")
            .ok_or_else(|| format!("connection \"{s}\" is not of the form a.x -> b.u"))?;
        let (b, offset) = match b.find(['+', '-']) {
            None => (b, 0.0),
            Some(i) => {
                let num = b[i..].replace(char::is_whitespace, "");
                let offset: f64 = num
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite())
                    .ok_or_else(|| {
                        format!(
                            "connection \"{s}\": \"{}\" is not a finite offset",
                            b[i..].trim()
                        )
                    })?;
                (&b[..i], offset)
            }
        };
        Ok(Self::new(VarRef::parse(a)?, VarRef::parse(b)?).with_offset(offset))
    }
}

impl fmt::Display for Connection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} -> {}", self.from, self.to)?;
        if self.offset != 0.0 {
            write!(
                f,
                " {} {}",
                if self.offset < 0.0 { "-" } else { "+" },
                self.offset.abs()
            )?;
        }
        Ok(())
    }
}

/// One FMU of a system.
#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    /// The name connections and parameters use (no dot).
    pub name: String,
    pub path: PathBuf,
    /// Parameter / start values, applied in this order.
    pub parameters: Vec<(String, Literal)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct System {
    /// In Gauss-Seidel order.
    pub components: Vec<Component>,
    pub connections: Vec<Connection>,
    /// Also connect every output to the input of the same name of every other FMU.
    pub connect_by_name: bool,
    /// Start-value bindings `a.v -> b.p`: once `a` (earlier in the order) is initialized, its
    /// value `v` is applied as `b`'s parameter/start value `p` (after `b`'s own values), e.g.
    /// the plant's initial position from the controller's reference at the start time.
    pub bindings: Vec<Connection>,
    pub start: f64,
    pub stop: f64,
    pub step: f64,
    pub algorithm: Algorithm,
}

#[derive(Debug, thiserror::Error)]
pub enum SystemError {
    #[error("{file}: {why}")]
    File { file: String, why: String },
    #[error("system: {0}")]
    Invalid(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSystem {
    #[serde(default)]
    start: Option<f64>,
    stop: f64,
    step: f64,
    #[serde(default)]
    algorithm: Option<String>,
    #[serde(default)]
    connect_by_name: bool,
    #[serde(default)]
    connections: Vec<String>,
    #[serde(default)]
    bindings: Vec<String>,
    #[serde(default, rename = "fmu")]
    fmus: Vec<RawFmu>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFmu {
    name: String,
    path: PathBuf,
    #[serde(default)]
    parameters: toml::Table,
}

fn literal_of(v: &toml::Value) -> Result<Literal, String> {
    Ok(match v {
        toml::Value::Float(f) => Literal::Real(*f),
        toml::Value::Integer(i) => Literal::Int(*i),
        toml::Value::Boolean(b) => Literal::Bool(*b),
        toml::Value::String(s) => Literal::Text(s.clone()),
        other => {
            return Err(format!(
                "a {} is not a scalar value (number, boolean or string)",
                other.type_str()
            ));
        }
    })
}

impl System {
    /// An empty system on the grid `start, start + step, .., stop`, Gauss-Seidel.
    pub fn new(start: f64, stop: f64, step: f64) -> Self {
        Self {
            components: Vec::new(),
            connections: Vec::new(),
            connect_by_name: false,
            bindings: Vec::new(),
            start,
            stop,
            step,
            algorithm: Algorithm::GaussSeidel,
        }
    }

    /// Adds an FMU (the next in Gauss-Seidel order).
    pub fn add_fmu(&mut self, name: impl Into<String>, path: impl Into<PathBuf>) -> &mut Self {
        self.components.push(Component {
            name: name.into(),
            path: path.into(),
            parameters: Vec::new(),
        });
        self
    }

    /// Adds a start-value binding (see [`System::bindings`]).
    pub fn bind(&mut self, from: &str, to: &str) -> Result<&mut Self, SystemError> {
        let from = VarRef::parse(from).map_err(SystemError::Invalid)?;
        let to = VarRef::parse(to).map_err(SystemError::Invalid)?;
        self.bindings.push(Connection::new(from, to));
        Ok(self)
    }

    pub fn connect(&mut self, from: &str, to: &str) -> Result<&mut Self, SystemError> {
        let from = VarRef::parse(from).map_err(SystemError::Invalid)?;
        let to = VarRef::parse(to).map_err(SystemError::Invalid)?;
        self.connections.push(Connection::new(from, to));
        Ok(self)
    }

    /// Sets (or replaces) a parameter / start value of the FMU `fmu`.
    pub fn set(&mut self, fmu: &str, var: &str, value: Literal) -> Result<&mut Self, SystemError> {
        let c = self
            .components
            .iter_mut()
            .find(|c| c.name == fmu)
            .ok_or_else(|| SystemError::Invalid(format!("no FMU named \"{fmu}\" in the system")))?;
        match c.parameters.iter_mut().find(|(n, _)| n == var) {
            Some(slot) => slot.1 = value,
            None => c.parameters.push((var.to_string(), value)),
        }
        Ok(self)
    }

    pub fn component(&self, name: &str) -> Option<&Component> {
        self.components.iter().find(|c| c.name == name)
    }

    /// Reads a TOML system file; relative FMU paths are relative to the file's folder.
    pub fn from_toml_file(path: &Path) -> Result<Self, SystemError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SystemError::File {
            file: file.clone(),
            why: e.to_string(),
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_toml_str(&text, base).map_err(|e| match e {
            SystemError::Invalid(why) => SystemError::File { file, why },
            other => other,
        })
    }

    /// Parses a TOML system; relative FMU paths are joined to `base`.
    pub fn from_toml_str(text: &str, base: &Path) -> Result<Self, SystemError> {
        let raw: RawSystem = toml::from_str(text)
            .map_err(|e| SystemError::Invalid(e.message().trim().to_string()))?;
        let algorithm = match &raw.algorithm {
            Some(a) => a.parse().map_err(SystemError::Invalid)?,
            None => Algorithm::GaussSeidel,
        };
        let mut sys = System::new(raw.start.unwrap_or(0.0), raw.stop, raw.step);
        sys.algorithm = algorithm;
        sys.connect_by_name = raw.connect_by_name;
        for f in raw.fmus {
            let path = if f.path.is_absolute() {
                f.path
            } else {
                base.join(f.path)
            };
            let mut parameters = Vec::with_capacity(f.parameters.len());
            for (k, v) in &f.parameters {
                let lit = literal_of(v).map_err(|why| {
                    SystemError::Invalid(format!("parameter {}.{k}: {why}", f.name))
                })?;
                parameters.push((k.clone(), lit));
            }
            sys.components.push(Component {
                name: f.name,
                path,
                parameters,
            });
        }
        for c in &raw.connections {
            sys.connections
                .push(Connection::parse(c).map_err(SystemError::Invalid)?);
        }
        for c in &raw.bindings {
            sys.bindings
                .push(Connection::parse(c).map_err(SystemError::Invalid)?);
        }
        sys.validate()?;
        Ok(sys)
    }

    /// The checks that need no FMU: names, grid.
    pub fn validate(&self) -> Result<(), SystemError> {
        let bad = |s: String| Err(SystemError::Invalid(s));
        if self.components.is_empty() {
            return bad("no FMU in the system (add [[fmu]] entries)".into());
        }
        for (i, c) in self.components.iter().enumerate() {
            if c.name.is_empty() || c.name.contains('.') || c.name.contains(char::is_whitespace) {
                return bad(format!(
                    "FMU name \"{}\" must be non-empty, without dots or spaces",
                    c.name
                ));
            }
            if self.components[..i].iter().any(|d| d.name == c.name) {
                return bad(format!("two FMUs are named \"{}\"", c.name));
            }
        }
        for (what, list) in [
            ("connection", &self.connections),
            ("binding", &self.bindings),
        ] {
            for conn in list {
                for end in [&conn.from, &conn.to] {
                    if self.component(&end.fmu).is_none() {
                        return bad(format!(
                            "{what} {conn}: no FMU named \"{}\" in the system",
                            end.fmu
                        ));
                    }
                }
            }
        }
        if !(self.start.is_finite() && self.stop.is_finite() && self.step.is_finite()) {
            return bad("start, stop and step must be finite".into());
        }
        if self.step <= 0.0 {
            return bad(format!("step {} s must be > 0", self.step));
        }
        if self.stop <= self.start {
            return bad(format!(
                "stop {} s must be after start {} s",
                self.stop, self.start
            ));
        }
        let n = (self.stop - self.start) / self.step;
        if n.is_nan() || n > MAX_STEPS as f64 {
            return bad(format!(
                "{n:e} communication steps from {} s to {} s by {} s: more than the limit of {MAX_STEPS} (docs/fmi.md, \"Importer limits\")",
                self.start, self.stop, self.step
            ));
        }
        Ok(())
    }

    /// The number of communication steps `N` (at most [`MAX_STEPS`] in a validated system): the grid is `t_k = start + k step`, `k = 0..N`,
    /// with `t_N <= stop` (to a relative 1e-9, so 10 / 0.01 gives 1000 steps).
    pub fn steps(&self) -> usize {
        let r = (self.stop - self.start) / self.step;
        let n = r.round();
        if (r - n).abs() <= 1e-9 * n.max(1.0) {
            n as usize
        } else {
            r.floor() as usize
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_toml_system() {
        let text = r#"
            stop = 1.0
            step = 0.25
            algorithm = "jacobi"
            connections = ["a.y -> b.u", " b.y->a.u "]
            [[fmu]]
            name = "a"
            path = "a.fmu"
            parameters = { k = 2.0, mode = "gain", n = 3, on = true }
            [[fmu]]
            name = "b"
            path = "/abs/b.fmu"
        "#;
        let s = System::from_toml_str(text, Path::new("/base")).unwrap();
        assert_eq!(s.algorithm, Algorithm::Jacobi);
        assert_eq!(s.start, 0.0);
        assert_eq!(s.steps(), 4);
        assert_eq!(s.components[0].path, PathBuf::from("/base/a.fmu"));
        assert_eq!(s.components[1].path, PathBuf::from("/abs/b.fmu"));
        assert_eq!(s.connections[1].to, VarRef::new("a", "u"));
        let p = &s.components[0].parameters;
        assert!(p.contains(&("k".into(), Literal::Real(2.0))));
        assert!(p.contains(&("mode".into(), Literal::Text("gain".into()))));
        assert!(p.contains(&("n".into(), Literal::Int(3))));
        assert!(p.contains(&("on".into(), Literal::Bool(true))));
    }

    #[test]
    fn rejects_bad_systems_by_name() {
        let err = |t: &str| {
            System::from_toml_str(t, Path::new("."))
                .unwrap_err()
                .to_string()
        };
        let fmus = "[[fmu]]\nname = \"a\"\npath = \"a.fmu\"\n";
        assert!(
            err(&format!(
                "stop = 1.0\nstep = 0.1\nconnections = [\"a.y -> c.u\"]\n{fmus}"
            ))
            .contains("no FMU named \"c\"")
        );
        assert!(
            err(&format!(
                "stop = 1.0\nstep = 0.1\nconnections = [\"a.y > a.u\"]\n{fmus}"
            ))
            .contains("a.x -> b.u")
        );
        assert!(err(&format!("stop = 1.0\nstep = 0.0\n{fmus}")).contains("step 0 s must be > 0"));
        assert!(
            err(&format!(
                "stop = 1.0\nstep = 0.1\nalgorithm = \"rk4\"\n{fmus}"
            ))
            .contains("unknown algorithm")
        );
        assert!(err(&format!("stop = 1.0\nstep = 0.1\nstpe = 3\n{fmus}")).contains("stpe"));
        assert!(err("stop = 1.0\nstep = 0.1\n").contains("no FMU"));
        assert!(
            err(&format!("stop = 1.0\nstep = 0.1\n{fmus}{fmus}"))
                .contains("two FMUs are named \"a\"")
        );
        assert!(err(&format!("step = 0.1\n{fmus}")).contains("stop"));
    }

    #[test]
    fn grid_counts_steps_robustly() {
        assert_eq!(System::new(0.0, 10.0, 0.01).steps(), 1000);
        assert_eq!(System::new(0.0, 1.0, 0.1).steps(), 10);
        assert_eq!(System::new(0.0, 1.05, 0.1).steps(), 10);
        assert_eq!(System::new(1.0, 2.0, 0.3).steps(), 3);
    }
}
