//! A recorded time series: named columns of f64, one row per communication point, written as
//! CSV in fmpy's layout (a header of quoted names, `"time"` first).

use std::io::Write;
use std::path::Path;

/// How a column is written: fmpy's CSV writes `str()` of a numpy scalar, so Integer (and
/// Enumeration) values appear without a fraction and Boolean values as `True` / `False`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ColumnKind {
    #[default]
    Real,
    Integer,
    Boolean,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub names: Vec<String>,
    /// One per column.
    pub kinds: Vec<ColumnKind>,
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    pub fn new(names: Vec<String>) -> Self {
        let kinds = vec![ColumnKind::Real; names.len()];
        Self {
            names,
            kinds,
            rows: Vec::new(),
        }
    }

    /// A table with the given column kinds.
    pub fn with_kinds(names: Vec<String>, kinds: Vec<ColumnKind>) -> Self {
        debug_assert_eq!(names.len(), kinds.len());
        Self {
            names,
            kinds,
            rows: Vec::new(),
        }
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// A column by name, or an error naming the missing column.
    pub fn col(&self, name: &str) -> Result<Vec<f64>, String> {
        let i = self
            .index(name)
            .ok_or_else(|| format!("the recording has no column '{name}'"))?;
        Ok(self.rows.iter().map(|r| r[i]).collect())
    }

    pub fn push(&mut self, row: Vec<f64>) {
        debug_assert_eq!(row.len(), self.names.len());
        self.rows.push(row);
    }

    /// fmpy's CSV: `"time","x",...` then one line per row. Reals are written like Python's
    /// `repr` (shortest round-trip), so a reader gets the exact f64 back.
    pub fn write_csv(&self, path: &Path) -> Result<(), String> {
        let err = |e: std::io::Error| format!("{}: {e}", path.display());
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(err)?;
        }
        let file = std::fs::File::create(path).map_err(err)?;
        self.write_csv_to(std::io::BufWriter::new(file))
            .map_err(err)
    }

    /// The CSV to any writer (stdout for `harness simulate` without `--output`).
    pub fn write_csv_to<W: Write>(&self, mut w: W) -> std::io::Result<()> {
        let header: Vec<String> = self.names.iter().map(|n| format!("\"{n}\"")).collect();
        writeln!(w, "{}", header.join(","))?;
        let mut line = String::new();
        for row in &self.rows {
            line.clear();
            for (i, v) in row.iter().enumerate() {
                if i > 0 {
                    line.push(',');
                }
                match self.kinds.get(i).copied().unwrap_or_default() {
                    ColumnKind::Integer if v.is_finite() => {
                        line.push_str(&format!("{}", *v as i64));
                    }
                    ColumnKind::Boolean => line.push_str(if *v != 0.0 { "True" } else { "False" }),
                    _ => line.push_str(&format_real(*v)),
                }
            }
            writeln!(w, "{line}")?;
        }
        w.flush()
    }
}

/// Python's `repr` of a float: shortest round-trip digits, `1.0` for integral values,
/// `1e-05` / `1e+20` in exponent form.
pub fn format_real(v: f64) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let s = format!("{v:?}");
    match s.find('e') {
        Some(i) => {
            let (mant, exp) = s.split_at(i);
            let exp = &exp[1..];
            let (sign, digits) = match exp.strip_prefix('-') {
                Some(d) => ('-', d),
                None => ('+', exp),
            };
            let mant = mant.strip_suffix(".0").unwrap_or(mant);
            format!("{mant}e{sign}{digits:0>2}")
        }
        None => s,
    }
}

#[cfg(test)]
mod tests {
    use super::format_real;

    #[test]
    fn reals_like_python_repr() {
        assert_eq!(format_real(1.0), "1.0");
        assert_eq!(format_real(0.01), "0.01");
        assert_eq!(format_real(1e-5), "1e-05");
        assert_eq!(format_real(-2.5e20), "-2.5e+20");
        assert_eq!(format_real(123.456), "123.456");
        let x = 0.1 + 0.2;
        assert_eq!(format_real(x).parse::<f64>().unwrap(), x);
    }
}
