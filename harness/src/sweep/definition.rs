//! The sweep definition file (docs/sweeps.md §2): read, checked key by key, and overridden by
//! the command line. `scripts/quadfmu/sweeps.py` reads the same file with the same rules and
//! the same messages, so a bad file gives the same one line in both.

use std::path::Path;

use super::SweepError;
use crate::study::{CONTROLLERS, STEP, TUNINGS};

/// The plant wind models a sweep can draw (the plant's `wind_model` items of the same names).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WindKind {
    None,
    Gust,
    Dryden,
}

pub const WIND_MODELS: [&str; 3] = ["none", "gust", "dryden"];

impl WindKind {
    pub fn name(self) -> &'static str {
        match self {
            WindKind::None => "none",
            WindKind::Gust => "gust",
            WindKind::Dryden => "dryden",
        }
    }

    fn of(name: &str) -> Option<Self> {
        match name {
            "none" => Some(WindKind::None),
            "gust" => Some(WindKind::Gust),
            "dryden" => Some(WindKind::Dryden),
            _ => None,
        }
    }
}

/// `[wind]`, `[wind.gust]`, `[wind.dryden]`.
#[derive(Clone, Debug, PartialEq)]
pub struct WindDef {
    pub models: Vec<WindKind>,
    /// Peak speed (m/s), `0 <= low <= high`.
    pub gust_speed: (f64, f64),
    /// Direction the air moves toward (deg from north toward east), `low <= high`.
    pub gust_direction: (f64, f64),
    /// Horizontal sigma (m/s), `0 <= low <= high`.
    pub dryden_intensity: (f64, f64),
    /// `wind_seed`, both ends included, inside `i32`.
    pub dryden_seed: (i64, i64),
}

/// `[mismatch]`.
#[derive(Clone, Debug, PartialEq)]
pub struct MismatchDef {
    /// Factors `1 + e`, `e` uniform in `[-half_width, half_width]`; `0 <= half_width < 1`.
    pub half_width: f64,
    /// The controller's `model_*` parameters the factors scale, in slot order.
    pub parameters: Vec<String>,
}

/// A checked sweep definition.
#[derive(Clone, Debug, PartialEq)]
pub struct Definition {
    /// The file it was read from, as given (names the file in later errors).
    pub source: String,
    pub runs: usize,
    pub seed: u64,
    pub controllers: Vec<String>,
    pub tuning: String,
    /// Length of each run (s).
    pub stop_time: f64,
    pub wind: WindDef,
    pub mismatch: MismatchDef,
}

/// The command-line options that override the file (docs/sweeps.md §2.2); `None` keeps it.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// As typed (a negative number is reported, not refused by the parser).
    pub runs: Option<i128>,
    pub seed: Option<i128>,
    /// Comma-separated, as typed.
    pub controllers: Option<String>,
    pub tuning: Option<String>,
    pub stop_time: Option<f64>,
    pub mismatch: Option<f64>,
    /// Comma-separated, as typed.
    pub wind: Option<String>,
}

/// The largest `runs`: each run owns a block of 2^32 generator outputs (docs/sweeps.md §3.1).
pub const MAX_RUNS: u64 = 1 << 32;

const TOP_KEYS: [&str; 7] = [
    "runs",
    "seed",
    "controllers",
    "tuning",
    "stop_time",
    "wind",
    "mismatch",
];
const WIND_KEYS: [&str; 3] = ["models", "gust", "dryden"];
const GUST_KEYS: [&str; 2] = ["speed", "direction"];
const DRYDEN_KEYS: [&str; 2] = ["intensity", "seed"];
const MISMATCH_KEYS: [&str; 2] = ["half_width", "parameters"];

fn bad(at: &str, msg: impl Into<String>) -> SweepError {
    SweepError::Definition {
        at: at.to_string(),
        msg: msg.into(),
    }
}

/// `{:?}` of an f64 is the shortest decimal that reads back, as Python's `repr` (`10.0`).
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// One table of the file, with the dotted path of its keys.
struct Tab<'a> {
    file: &'a str,
    path: &'a str,
    t: &'a toml::Table,
}

impl<'a> Tab<'a> {
    fn key(&self, k: &str) -> String {
        if self.path.is_empty() {
            k.to_string()
        } else {
            format!("{}.{k}", self.path)
        }
    }

    fn at(&self, k: &str) -> String {
        format!("{}: {}", self.file, self.key(k))
    }

    /// The first unknown key (in sorted order), then the first missing one (in schema order).
    fn check_keys(&self, expected: &[&str]) -> Result<(), SweepError> {
        let mut unknown: Vec<&String> = self
            .t
            .keys()
            .filter(|k| !expected.contains(&k.as_str()))
            .collect();
        unknown.sort();
        if let Some(k) = unknown.first() {
            let at = format!("{}: {}", self.file, self.key(k));
            return Err(bad(
                &at,
                format!("unknown key (expected one of {})", expected.join(", ")),
            ));
        }
        if let Some(k) = expected.iter().find(|k| !self.t.contains_key(**k)) {
            return Err(bad(&self.at(k), "missing key"));
        }
        Ok(())
    }

    fn get(&self, k: &str) -> &'a toml::Value {
        &self.t[k]
    }

    fn expected(&self, k: &str, what: &str) -> SweepError {
        bad(
            &self.at(k),
            format!("expected {what}, found {}", type_name(self.get(k))),
        )
    }

    fn sub(&self, k: &str, path: &'a str) -> Result<Tab<'a>, SweepError> {
        match self.get(k) {
            toml::Value::Table(t) => Ok(Tab {
                file: self.file,
                path,
                t,
            }),
            _ => Err(self.expected(k, "a table")),
        }
    }

    fn int(&self, k: &str) -> Result<i64, SweepError> {
        self.get(k)
            .as_integer()
            .ok_or_else(|| self.expected(k, "an integer"))
    }

    fn float(&self, k: &str) -> Result<f64, SweepError> {
        as_number(self.get(k)).ok_or_else(|| self.expected(k, "a number"))
    }

    fn string(&self, k: &str) -> Result<&'a str, SweepError> {
        self.get(k)
            .as_str()
            .ok_or_else(|| self.expected(k, "a string"))
    }

    fn strings(&self, k: &str) -> Result<Vec<&'a str>, SweepError> {
        let err = || self.expected(k, "a list of strings");
        self.get(k)
            .as_array()
            .ok_or_else(err)?
            .iter()
            .map(|v| v.as_str().ok_or_else(err))
            .collect()
    }

    fn pair<T>(
        &self,
        k: &str,
        what: &str,
        conv: impl Fn(&toml::Value) -> Option<T>,
    ) -> Result<(T, T), SweepError> {
        let err = || self.expected(k, what);
        let a = self.get(k).as_array().ok_or_else(err)?;
        if a.len() != 2 {
            return Err(err());
        }
        Ok((conv(&a[0]).ok_or_else(err)?, conv(&a[1]).ok_or_else(err)?))
    }

    fn float_range(&self, k: &str, min: Option<f64>) -> Result<(f64, f64), SweepError> {
        let (lo, hi) = self.pair(k, "[low, high] (two numbers)", as_number)?;
        check_float_range(&self.at(k), lo, hi, min)?;
        Ok((lo, hi))
    }

    fn int_range(&self, k: &str, min: i64, max: i64) -> Result<(i64, i64), SweepError> {
        let (lo, hi) = self.pair(k, "[low, high] (two integers)", toml::Value::as_integer)?;
        if !(min <= lo && lo <= hi && hi <= max) {
            return Err(bad(
                &self.at(k),
                format!("[{lo}, {hi}] must satisfy {min} <= low <= high <= {max}"),
            ));
        }
        Ok((lo, hi))
    }
}

/// A TOML integer or float as f64 (`stop_time = 10` is 10 s).
fn as_number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The TOML type of a value, by the names of the TOML specification.
fn type_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a float",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a datetime",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

fn check_float_range(at: &str, lo: f64, hi: f64, min: Option<f64>) -> Result<(), SweepError> {
    let ok = lo.is_finite() && hi.is_finite() && lo <= hi && min.is_none_or(|m| m <= lo);
    if ok {
        return Ok(());
    }
    let rule = match min {
        Some(m) => format!("{} <= low <= high, both finite", num(m)),
        None => "low <= high, both finite".to_string(),
    };
    Err(bad(
        at,
        format!("[{}, {}] must satisfy {rule}", num(lo), num(hi)),
    ))
}

fn check_runs(at: &str, runs: i128) -> Result<usize, SweepError> {
    if (1..=i128::from(MAX_RUNS)).contains(&runs) {
        Ok(runs as usize)
    } else {
        Err(bad(at, format!("{runs} is out of range (1 to {MAX_RUNS})")))
    }
}

/// A list of names, each one of `known`, none twice, at least one.
fn check_names<'n>(
    at: &str,
    what: &str,
    names: &[&'n str],
    known: &[&str],
) -> Result<Vec<&'n str>, SweepError> {
    if names.is_empty() {
        return Err(bad(at, "the list is empty"));
    }
    for (i, n) in names.iter().enumerate() {
        if !known.contains(n) {
            return Err(bad(
                at,
                format!(
                    "unknown {what} `{n}` (expected one of {})",
                    known.join(", ")
                ),
            ));
        }
        if names[..i].contains(n) {
            return Err(bad(at, format!("`{n}` is listed twice")));
        }
    }
    Ok(names.to_vec())
}

fn check_tuning(at: &str, t: &str) -> Result<String, SweepError> {
    if TUNINGS.contains(&t) {
        Ok(t.to_string())
    } else {
        Err(bad(
            at,
            format!(
                "unknown tuning `{t}` (expected one of {})",
                TUNINGS.join(", ")
            ),
        ))
    }
}

/// A positive whole number of communication steps (docs/design.md §7: 0.01 s).
fn check_stop_time(at: &str, s: f64) -> Result<f64, SweepError> {
    let steps = (s / STEP).round();
    if s.is_finite() && steps >= 1.0 && (steps * STEP - s).abs() <= 1e-9 * s.max(1.0) {
        Ok(s)
    } else {
        Err(bad(
            at,
            format!(
                "{} s is not a positive whole number of {} s steps",
                num(s),
                num(STEP)
            ),
        ))
    }
}

fn check_half_width(at: &str, m: f64) -> Result<f64, SweepError> {
    if (0.0..1.0).contains(&m) {
        Ok(m)
    } else {
        Err(bad(at, format!("{} is out of range (0 <= m < 1)", num(m))))
    }
}

fn comma_list(s: &str) -> Vec<&str> {
    s.split(',')
        .map(str::trim)
        .filter(|x| !x.is_empty())
        .collect()
}

fn winds(at: &str, names: &[&str]) -> Result<Vec<WindKind>, SweepError> {
    Ok(check_names(at, "wind model", names, &WIND_MODELS)?
        .into_iter()
        .filter_map(WindKind::of)
        .collect())
}

impl Definition {
    /// Reads and checks `path`.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        let label = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| bad(&label, e.to_string()))?;
        Self::from_toml(&text, &label)
    }

    /// Parses and checks the text of a definition; `file` names it in the errors.
    pub fn from_toml(text: &str, file: &str) -> Result<Self, SweepError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            let msg = e.message().trim().replace('\n', " ");
            match line {
                Some(l) => bad(file, format!("TOML syntax error at line {l}: {msg}")),
                None => bad(file, format!("TOML syntax error: {msg}")),
            }
        })?;
        let top = Tab {
            file,
            path: "",
            t: &table,
        };
        top.check_keys(&TOP_KEYS)?;
        let runs = check_runs(&top.at("runs"), top.int("runs")?.into())?;
        let seed = top.int("seed")?;
        if seed < 0 {
            return Err(bad(
                &top.at("seed"),
                format!("{seed} is out of range (0 to {})", i64::MAX),
            ));
        }
        let controllers = check_names(
            &top.at("controllers"),
            "controller",
            &top.strings("controllers")?,
            &CONTROLLERS,
        )?
        .into_iter()
        .map(String::from)
        .collect();
        let tuning = check_tuning(&top.at("tuning"), top.string("tuning")?)?;
        let stop_time = check_stop_time(&top.at("stop_time"), top.float("stop_time")?)?;

        let wind = top.sub("wind", "wind")?;
        wind.check_keys(&WIND_KEYS)?;
        let models = winds(&wind.at("models"), &wind.strings("models")?)?;
        let gust = wind.sub("gust", "wind.gust")?;
        gust.check_keys(&GUST_KEYS)?;
        let dryden = wind.sub("dryden", "wind.dryden")?;
        dryden.check_keys(&DRYDEN_KEYS)?;
        let wind = WindDef {
            models,
            gust_speed: gust.float_range("speed", Some(0.0))?,
            gust_direction: gust.float_range("direction", None)?,
            dryden_intensity: dryden.float_range("intensity", Some(0.0))?,
            dryden_seed: dryden.int_range("seed", i32::MIN.into(), i32::MAX.into())?,
        };

        let mm = top.sub("mismatch", "mismatch")?;
        mm.check_keys(&MISMATCH_KEYS)?;
        let half_width = check_half_width(&mm.at("half_width"), mm.float("half_width")?)?;
        let names = mm.strings("parameters")?;
        for (i, n) in names.iter().enumerate() {
            if !n.starts_with("model_") || n.len() == "model_".len() {
                return Err(bad(
                    &mm.at("parameters"),
                    format!("`{n}` is not a model_* parameter of the controller"),
                ));
            }
            if names[..i].contains(n) {
                return Err(bad(&mm.at("parameters"), format!("`{n}` is listed twice")));
            }
        }
        Ok(Definition {
            source: file.to_string(),
            runs,
            seed: seed as u64,
            controllers,
            tuning,
            stop_time,
            wind,
            mismatch: MismatchDef {
                half_width,
                parameters: names.into_iter().map(String::from).collect(),
            },
        })
    }

    /// The definition with the given options in place of the file's values, each checked by
    /// the file's rule and named by its option in an error.
    pub fn with_overrides(mut self, o: &Overrides) -> Result<Self, SweepError> {
        if let Some(r) = o.runs {
            self.runs = check_runs("--runs", r)?;
        }
        if let Some(s) = o.seed {
            self.seed = u64::try_from(s)
                .map_err(|_| bad("--seed", format!("{s} is out of range (0 to {})", u64::MAX)))?;
        }
        if let Some(c) = &o.controllers {
            self.controllers =
                check_names("--controllers", "controller", &comma_list(c), &CONTROLLERS)?
                    .into_iter()
                    .map(String::from)
                    .collect();
        }
        if let Some(t) = &o.tuning {
            self.tuning = check_tuning("--tuning", t)?;
        }
        if let Some(s) = o.stop_time {
            self.stop_time = check_stop_time("--stop-time", s)?;
        }
        if let Some(m) = o.mismatch {
            self.mismatch.half_width = check_half_width("--mismatch", m)?;
        }
        if let Some(w) = &o.wind {
            self.wind.models = winds("--wind", &comma_list(w))?;
        }
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn default_text() -> String {
        let p = crate::package::workspace_root().join("harness/sweeps/default.toml");
        std::fs::read_to_string(p).expect("harness/sweeps/default.toml")
    }

    #[test]
    fn the_default_file_reads() {
        let d = Definition::from_toml(&default_text(), "default.toml").unwrap();
        assert_eq!(d.runs, 20);
        assert_eq!(d.seed, 1);
        assert_eq!(d.controllers, CONTROLLERS);
        assert_eq!(d.wind.models, [WindKind::Gust, WindKind::Dryden]);
        assert_eq!(d.wind.gust_speed, (2.0, 10.0));
        assert_eq!(d.wind.dryden_seed, (1, i32::MAX.into()));
        assert_eq!(d.mismatch.parameters.len(), 5);
    }

    fn err_of(text: &str) -> String {
        Definition::from_toml(text, "f.toml")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn every_bad_file_names_the_key_at_fault() {
        let base = default_text();
        let cases: [(&str, &str, &str); 12] = [
            (
                "speed = [2.0, 10.0]",
                "sped = [2.0, 10.0]",
                "f.toml: wind.gust.sped: unknown key (expected one of speed, direction)",
            ),
            (
                "speed = [2.0, 10.0]",
                "speed = [10.0, 2.0]",
                "f.toml: wind.gust.speed: [10.0, 2.0] must satisfy 0.0 <= low <= high, both finite",
            ),
            (
                "speed = [2.0, 10.0]",
                "speed = [2.0]",
                "f.toml: wind.gust.speed: expected [low, high] (two numbers), found an array",
            ),
            (
                "speed = [2.0, 10.0]",
                "",
                "f.toml: wind.gust.speed: missing key",
            ),
            (
                "runs = 20",
                "runs = 0",
                "f.toml: runs: 0 is out of range (1 to 4294967296)",
            ),
            (
                "runs = 20",
                "runs = \"many\"",
                "f.toml: runs: expected an integer, found a string",
            ),
            (
                "\"lqr\",",
                "\"lqr\", \"foo\",",
                "f.toml: controllers: unknown controller `foo` (expected one of mpc, mpc_dob, pid, lqr, se3)",
            ),
            (
                "stop_time = 10.0",
                "stop_time = 2.005",
                "f.toml: stop_time: 2.005 s is not a positive whole number of 0.01 s steps",
            ),
            (
                "half_width = 0.05",
                "half_width = 1.5",
                "f.toml: mismatch.half_width: 1.5 is out of range (0 <= m < 1)",
            ),
            (
                "seed = [1, 2147483647]",
                "seed = [1, 2147483648]",
                "f.toml: wind.dryden.seed: [1, 2147483648] must satisfy -2147483648 <= low <= high <= 2147483647",
            ),
            (
                "\"model_KT\"]",
                "\"m\"]",
                "f.toml: mismatch.parameters: `m` is not a model_* parameter of the controller",
            ),
            (
                "models = [\"gust\", \"dryden\"]",
                "models = [\"gust\", \"storm\"]",
                "f.toml: wind.models: unknown wind model `storm` (expected one of none, gust, dryden)",
            ),
        ];
        for (from, to, want) in cases {
            assert!(base.contains(from), "{from}");
            assert_eq!(err_of(&base.replacen(from, to, 1)), want);
        }
        assert!(err_of("runs = [").starts_with("f.toml: TOML syntax error at line 1: "));
    }

    #[test]
    fn options_override_and_are_checked_by_name() {
        let d = Definition::from_toml(&default_text(), "f.toml").unwrap();
        let o = Overrides {
            runs: Some(3),
            seed: Some(u64::MAX.into()),
            controllers: Some("pid, lqr".into()),
            stop_time: Some(2.0),
            mismatch: Some(0.1),
            wind: Some("dryden".into()),
            ..Overrides::default()
        };
        let d2 = d.clone().with_overrides(&o).unwrap();
        assert_eq!((d2.runs, d2.seed, d2.stop_time), (3, u64::MAX, 2.0));
        assert_eq!(d2.controllers, ["pid", "lqr"]);
        assert_eq!(d2.wind.models, [WindKind::Dryden]);
        assert_eq!(d2.mismatch.half_width, 0.1);
        let e = |o: Overrides| d.clone().with_overrides(&o).unwrap_err().to_string();
        assert_eq!(
            e(Overrides {
                controllers: Some("pid,pid".into()),
                ..Default::default()
            }),
            "--controllers: `pid` is listed twice"
        );
        assert_eq!(
            e(Overrides {
                tuning: Some("fast".into()),
                ..Default::default()
            }),
            "--tuning: unknown tuning `fast` (expected one of default, paper, tracking)"
        );
        assert_eq!(
            e(Overrides {
                wind: Some(",".into()),
                ..Default::default()
            }),
            "--wind: the list is empty"
        );
    }
}
