//! Scenario files (docs/scenarios.md): what one study case flies, in TOML, with the linked
//! quantities stated once. A file names the reference (a named path or waypoints), the start
//! relative to the reference, the vehicle relative to the nominal one, the wind, the duration,
//! the master algorithm, the controllers, and raw FMU parameters; [`Scenario::overrides`] turns
//! it into the parameter values of the two FMUs for one run.
//!
//! Linked quantities (docs/scenarios.md, "Linked quantities"): the plant starts at the
//! controller's reference at the start time plus `start.offset` (a binding, so a changed
//! waypoint moves the start too); `vehicle.mass_factor` scales the plant's mass and sets the
//! controller's `T_prev0` to the plant's hover `m g` (the thrust that held it at rest); the
//! controller's own model (`model_*`) stays nominal unless `[controller]` says otherwise.

use std::path::{Path, PathBuf};

use fmi2_import::system::{Algorithm, Connection, Literal, VarRef};
use quad_model::{QuadParams, paper};
use serde::Deserialize;

/// The controller FMU's reference holds at most this many waypoints (`wp1_*` .. `wp10_*`).
pub const MAX_WAYPOINTS: usize = 10;

/// A scenario file that cannot be used: the file and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("scenario {file}: {why}")]
pub struct ScenarioError {
    pub file: String,
    pub why: String,
}

#[derive(Deserialize, Debug, Default, Clone)]
#[serde(deny_unknown_fields)]
struct ReferenceFile {
    path: Option<String>,
    time_scale: Option<f64>,
    waypoints: Option<Vec<[f64; 3]>>,
    times: Option<Vec<f64>>,
    center: Option<[f64; 3]>,
    size: Option<f64>,
    period: Option<f64>,
    climb: Option<f64>,
    turns: Option<f64>,
}

#[derive(Deserialize, Debug, Default, Clone)]
#[serde(deny_unknown_fields)]
struct StartFile {
    offset: Option<[f64; 3]>,
    velocity: Option<[f64; 3]>,
    attitude_deg: Option<[f64; 3]>,
    rates_deg: Option<[f64; 3]>,
}

#[derive(Deserialize, Debug, Default, Clone)]
#[serde(deny_unknown_fields)]
struct VehicleFile {
    mass_factor: Option<f64>,
    inertia_factor: Option<f64>,
}

#[derive(Deserialize, Debug, Default, Clone)]
#[serde(deny_unknown_fields)]
struct WindFile {
    model: Option<String>,
    speed: Option<f64>,
    direction: Option<[f64; 3]>,
    t0: Option<f64>,
    duration: Option<f64>,
    intensity: Option<f64>,
    seeds: Option<Vec<u32>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    description: String,
    group: String,
    duration: Option<f64>,
    step: Option<f64>,
    algorithm: Option<String>,
    paper: Option<u32>,
    controllers: Option<Vec<String>>,
    tuning: Option<String>,
    #[serde(default)]
    reference: ReferenceFile,
    #[serde(default)]
    start: StartFile,
    #[serde(default)]
    vehicle: VehicleFile,
    #[serde(default)]
    wind: WindFile,
    #[serde(default)]
    plant: toml::Table,
    #[serde(default)]
    controller: toml::Table,
}

/// The wind of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub enum Wind {
    None,
    Constant {
        speed: f64,
        direction: [f64; 3],
    },
    /// The paper's 1 - cos gust, with the plant's defaults where a field is `None`.
    Gust {
        speed: Option<f64>,
        direction: Option<[f64; 3]>,
        t0: Option<f64>,
        duration: Option<f64>,
    },
    /// Dryden turbulence with `sigma_u = intensity` (the plant halves it vertically), one run
    /// per seed.
    Dryden {
        intensity: f64,
        seeds: Vec<u32>,
    },
}

/// What a scenario tests (docs/scenarios.md): the paper's own runs, other paths near the
/// bounds, start perturbations, winds, a vehicle unlike the model, another master.
pub const GROUPS: [&str; 6] = ["paper", "path", "perturbation", "wind", "vehicle", "master"];

/// One parsed scenario file.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The file stem: the scenario's name in tables and JSON lines.
    pub name: String,
    pub description: String,
    /// One of [`GROUPS`]: what the scenario tests, for the scorecard's summary.
    pub group: String,
    pub file: Option<PathBuf>,
    /// Run length (s) and communication step (s).
    pub duration: f64,
    pub step: f64,
    pub algorithm: Algorithm,
    /// The paper's Table 3 scenario this one reproduces, if any (1 or 2).
    pub paper: Option<u32>,
    /// The controllers it flies (`None`: every one the study knows).
    pub controllers: Option<Vec<String>>,
    pub tuning: String,
    /// `None`: the controller FMU's default waypoints (the paper's path).
    pub waypoints: Option<(Vec<[f64; 3]>, Vec<f64>)>,
    pub offset: [f64; 3],
    pub velocity: [f64; 3],
    /// rad, rad/s.
    pub attitude: [f64; 3],
    pub rates: [f64; 3],
    pub mass_factor: f64,
    pub inertia_factor: f64,
    pub wind: Wind,
    pub plant: Vec<(String, Literal)>,
    pub controller: Vec<(String, Literal)>,
}

const DEG: f64 = std::f64::consts::PI / 180.0;

fn literal(v: &toml::Value) -> Option<Literal> {
    Some(match v {
        toml::Value::Float(x) => Literal::Real(*x),
        toml::Value::Integer(i) => Literal::Int(*i),
        toml::Value::Boolean(b) => Literal::Bool(*b),
        toml::Value::String(s) => Literal::Text(s.clone()),
        _ => return None,
    })
}

fn finite3(a: [f64; 3]) -> bool {
    a.iter().all(|v| v.is_finite())
}

impl Scenario {
    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: path.display().to_string(),
            why: e.to_string(),
        })?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut s = Scenario::from_toml(&name, &text).map_err(|why| ScenarioError {
            file: path.display().to_string(),
            why,
        })?;
        s.file = Some(path.to_path_buf());
        Ok(s)
    }

    /// Parses the text of a scenario file named `name`; the error names the key at fault.
    pub fn from_toml(name: &str, text: &str) -> Result<Scenario, String> {
        let f: ScenarioFile = toml::from_str(text).map_err(|e| e.to_string())?;
        let positive = |what: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(format!("{what} = {v} must be finite and > 0"))
            }
        };
        let duration = positive("duration", f.duration.unwrap_or(paper::study::DURATION))?;
        let step = positive("step", f.step.unwrap_or(paper::study::STEP))?;
        let algorithm = match &f.algorithm {
            None => Algorithm::GaussSeidel,
            Some(a) => a.parse().map_err(|e| format!("algorithm: {e}"))?,
        };
        if let Some(n) = f.paper
            && !(1..=2).contains(&n)
        {
            return Err(format!("paper = {n}: the paper has scenarios 1 and 2"));
        }
        if !GROUPS.contains(&f.group.as_str()) {
            return Err(format!(
                "group = \"{}\": one of {}",
                f.group,
                GROUPS.join(", ")
            ));
        }
        let waypoints = reference(&f.reference, duration)?;
        let vec3 = |what: &str, v: Option<[f64; 3]>, scale: f64| match v {
            None => Ok([0.0; 3]),
            Some(a) if finite3(a) => Ok(a.map(|x| x * scale)),
            Some(a) => Err(format!("{what} = {a:?} must be finite")),
        };
        let factor = |what: &str, v: Option<f64>| positive(what, v.unwrap_or(1.0));
        let wind = wind(&f.wind)?;
        let raw = |table: &toml::Table, fmu: &str| -> Result<Vec<(String, Literal)>, String> {
            table
                .iter()
                .map(|(k, v)| {
                    literal(v).map(|l| (k.clone(), l)).ok_or_else(|| {
                        format!("[{fmu}] {k} = {v}: a number, a boolean or a string expected")
                    })
                })
                .collect()
        };
        Ok(Scenario {
            name: name.to_string(),
            description: f.description,
            group: f.group,
            file: None,
            duration,
            step,
            algorithm,
            paper: f.paper,
            controllers: f.controllers,
            tuning: f.tuning.unwrap_or_else(|| "default".into()),
            waypoints,
            offset: vec3("start.offset", f.start.offset, 1.0)?,
            velocity: vec3("start.velocity", f.start.velocity, 1.0)?,
            attitude: vec3("start.attitude_deg", f.start.attitude_deg, DEG)?,
            rates: vec3("start.rates_deg", f.start.rates_deg, DEG)?,
            mass_factor: factor("vehicle.mass_factor", f.vehicle.mass_factor)?,
            inertia_factor: factor("vehicle.inertia_factor", f.vehicle.inertia_factor)?,
            wind,
            plant: raw(&f.plant, "plant")?,
            controller: raw(&f.controller, "controller")?,
        })
    }

    /// The seeds of the runs: one `None` unless the wind is Dryden turbulence.
    pub fn seeds(&self) -> Vec<Option<u32>> {
        match &self.wind {
            Wind::Dryden { seeds, .. } => seeds.iter().copied().map(Some).collect(),
            _ => vec![None],
        }
    }

    /// The start-value bindings: the plant starts at the controller's reference at the start
    /// time, plus the scenario's offset.
    pub fn bindings(&self) -> Vec<Connection> {
        start_bindings(self.offset)
    }

    /// The FMU parameter values of one run of `controller` (with the Dryden `seed`), in the
    /// order they are applied: derived quantities first, then the file's raw `[plant]` and
    /// `[controller]` values, which win.
    pub fn overrides(&self, controller: &str, seed: Option<u32>) -> Vec<(VarRef, Literal)> {
        let c = |n: &str, v: Literal| (VarRef::new("controller", n), v);
        let p = |n: &str, v: Literal| (VarRef::new("plant", n), v);
        let mut o = vec![
            c("controller", Literal::Text(controller.into())),
            c("tuning", Literal::Text(self.tuning.clone())),
        ];
        if let Some((wp, times)) = &self.waypoints {
            o.push(c("n_waypoints", Literal::Int(wp.len() as i64)));
            for (i, (w, t)) in wp.iter().zip(times).enumerate() {
                for (axis, v) in ["x", "y", "z"].iter().zip(w) {
                    o.push(c(&format!("wp{}_{axis}", i + 1), Literal::Real(*v)));
                }
                o.push(c(&format!("wp{}_t", i + 1), Literal::Real(*t)));
            }
        }
        let state = |prefix: &[&str; 3], v: [f64; 3], o: &mut Vec<(VarRef, Literal)>| {
            for (n, x) in prefix.iter().zip(v) {
                if x != 0.0 {
                    o.push(p(n, Literal::Real(x)));
                }
            }
        };
        state(&["vx0", "vy0", "vz0"], self.velocity, &mut o);
        state(&["phi0", "theta0", "psi0"], self.attitude, &mut o);
        state(&["p0", "q0", "r0"], self.rates, &mut o);
        let nominal = QuadParams::default();
        if self.mass_factor != 1.0 {
            let m = nominal.m * self.mass_factor;
            o.push(p("m", Literal::Real(m)));
            o.push(c("T_prev0", Literal::Real(m * nominal.g)));
        }
        if self.inertia_factor != 1.0 {
            for (n, v) in [
                ("Ixx", nominal.ixx),
                ("Iyy", nominal.iyy),
                ("Izz", nominal.izz),
            ] {
                o.push(p(n, Literal::Real(v * self.inertia_factor)));
            }
        }
        let dir = |o: &mut Vec<(VarRef, Literal)>, d: [f64; 3]| {
            for (axis, v) in ["x", "y", "z"].iter().zip(d) {
                o.push(p(&format!("wind_dir_{axis}"), Literal::Real(v)));
            }
        };
        match &self.wind {
            Wind::None => o.push(p("wind_model", Literal::Text("none".into()))),
            Wind::Constant { speed, direction } => {
                o.push(p("wind_model", Literal::Text("constant".into())));
                o.push(p("wind_vmax", Literal::Real(*speed)));
                dir(&mut o, *direction);
            }
            Wind::Gust {
                speed,
                direction,
                t0,
                duration,
            } => {
                o.push(p("wind_model", Literal::Text("gust".into())));
                if let Some(v) = speed {
                    o.push(p("wind_vmax", Literal::Real(*v)));
                }
                if let Some(d) = direction {
                    dir(&mut o, *d);
                }
                if let Some(v) = t0 {
                    o.push(p("wind_t0", Literal::Real(*v)));
                }
                if let Some(v) = duration {
                    o.push(p("wind_d", Literal::Real(*v)));
                }
            }
            Wind::Dryden { intensity, .. } => {
                o.push(p("wind_model", Literal::Text("dryden".into())));
                o.push(p("wind_intensity", Literal::Real(*intensity)));
                if let Some(s) = seed {
                    o.push(p("wind_seed", Literal::Int(i64::from(s))));
                }
            }
        }
        o.extend(self.plant.iter().map(|(n, v)| p(n, v.clone())));
        o.extend(self.controller.iter().map(|(n, v)| c(n, v.clone())));
        o
    }
}

/// The plant's start position from the controller's reference at the start time, displaced by
/// `offset` (m): `controller.x_ref -> plant.x0 + dx`, ...
pub fn start_bindings(offset: [f64; 3]) -> Vec<Connection> {
    ["x", "y", "z"]
        .iter()
        .zip(offset)
        .map(|(a, d)| {
            Connection::new(
                VarRef::new("controller", format!("{a}_ref")),
                VarRef::new("plant", format!("{a}0")),
            )
            .with_offset(d)
        })
        .collect()
}

/// Waypoints (m) and their times (s).
type WaypointPath = (Vec<[f64; 3]>, Vec<f64>);

/// The waypoints and times of a reference section (`None`: the controller FMU's defaults, the
/// paper's path, unscaled).
fn reference(r: &ReferenceFile, duration: f64) -> Result<Option<WaypointPath>, String> {
    let scale = r.time_scale.unwrap_or(1.0);
    if !(scale.is_finite() && scale > 0.0) {
        return Err(format!(
            "reference.time_scale = {scale} must be finite and > 0"
        ));
    }
    let paper_path = || {
        (
            paper::study::WAYPOINTS.to_vec(),
            paper::study::WAYPOINT_TIMES.to_vec(),
        )
    };
    let size = |default: f64| r.size.unwrap_or(default);
    let center = r.center.unwrap_or(paper::study::WAYPOINTS[0]);
    let period = r.period.unwrap_or(duration);
    let (wp, times) = match r.path.as_deref().unwrap_or("paper") {
        "paper" if r.time_scale.is_none() => return Ok(None),
        "paper" => paper_path(),
        "hover" => (vec![center, center], vec![0.0, period]),
        "waypoints" => match (&r.waypoints, &r.times) {
            (Some(w), Some(t)) => (w.clone(), t.clone()),
            _ => return Err("reference.path = \"waypoints\" needs waypoints and times".into()),
        },
        "figure8" => {
            // A lemniscate of Gerono of half-width `size` in the horizontal plane, one loop
            // from rest to rest through 9 waypoints.
            let a = size(1.0);
            (0..9)
                .map(|i| {
                    let th = std::f64::consts::TAU * i as f64 / 8.0;
                    let p = [
                        center[0] + a * th.sin(),
                        center[1] + a * th.sin() * th.cos(),
                        center[2],
                    ];
                    (p, period * i as f64 / 8.0)
                })
                .unzip()
        }
        "helix" => {
            // A climbing helix of radius `size`, `turns` turns, `climb` metres in all, through
            // 10 waypoints, starting on its circle at the centre's east-west line.
            let (radius, turns, climb) =
                (size(1.0), r.turns.unwrap_or(1.0), r.climb.unwrap_or(1.0));
            (0..MAX_WAYPOINTS)
                .map(|i| {
                    let f = i as f64 / (MAX_WAYPOINTS - 1) as f64;
                    let th = std::f64::consts::TAU * turns * f;
                    let p = [
                        center[0] + radius * (th.cos() - 1.0),
                        center[1] + radius * th.sin(),
                        center[2] + climb * f,
                    ];
                    (p, period * f)
                })
                .unzip()
        }
        other => {
            return Err(format!(
                "reference.path = \"{other}\": expected paper, hover, figure8, helix or waypoints"
            ));
        }
    };
    if wp.len() != times.len() || !(2..=MAX_WAYPOINTS).contains(&wp.len()) {
        return Err(format!(
            "reference: {} waypoints and {} times; 2 to {MAX_WAYPOINTS} of each expected",
            wp.len(),
            times.len()
        ));
    }
    if !wp.iter().all(|w| finite3(*w)) || !times.iter().all(|t| t.is_finite()) {
        return Err("reference: every waypoint and time must be finite".into());
    }
    let times: Vec<f64> = times.iter().map(|t| t * scale).collect();
    if times.windows(2).any(|w| w[1] <= w[0]) {
        return Err(format!("reference.times = {times:?} must increase"));
    }
    Ok(Some((wp, times)))
}

fn wind(w: &WindFile) -> Result<Wind, String> {
    let model = w.model.as_deref().unwrap_or("none");
    let speed = |default: Option<f64>| -> Result<Option<f64>, String> {
        match w.speed.or(default) {
            Some(v) if !(v.is_finite() && v >= 0.0) => {
                Err(format!("wind.speed = {v} must be finite and >= 0"))
            }
            v => Ok(v),
        }
    };
    let unused = |keys: &[(&str, bool)]| -> Result<(), String> {
        match keys.iter().find(|(_, set)| *set) {
            Some((k, _)) => Err(format!(
                "wind.{k} has no meaning for wind.model = \"{model}\""
            )),
            None => Ok(()),
        }
    };
    if let Some(d) = w.direction
        && !(finite3(d) && d.iter().any(|v| *v != 0.0))
    {
        return Err(format!("wind.direction = {d:?} must be finite and nonzero"));
    }
    Ok(match model {
        "none" => {
            unused(&[("speed", w.speed.is_some()), ("seeds", w.seeds.is_some())])?;
            Wind::None
        }
        "constant" => Wind::Constant {
            speed: speed(None)?.ok_or("wind.model = \"constant\" needs wind.speed")?,
            direction: w.direction.unwrap_or([-1.0, -1.0, 0.0]),
        },
        "gust" => {
            unused(&[
                ("seeds", w.seeds.is_some()),
                ("intensity", w.intensity.is_some()),
            ])?;
            Wind::Gust {
                speed: speed(None)?,
                direction: w.direction,
                t0: w.t0,
                duration: w.duration,
            }
        }
        "dryden" => {
            unused(&[
                ("speed", w.speed.is_some()),
                ("direction", w.direction.is_some()),
            ])?;
            let intensity = w.intensity.unwrap_or(1.0);
            if !(intensity.is_finite() && intensity >= 0.0) {
                return Err(format!(
                    "wind.intensity = {intensity} must be finite and >= 0"
                ));
            }
            let seeds = w.seeds.clone().unwrap_or_else(|| vec![1]);
            if seeds.is_empty() {
                return Err("wind.seeds must name at least one seed".into());
            }
            Wind::Dryden { intensity, seeds }
        }
        other => {
            return Err(format!(
                "wind.model = \"{other}\": expected none, constant, gust or dryden"
            ));
        }
    })
}

/// The catalogue: every `*.toml` of `dir`, sorted by name.
pub fn catalogue(dir: &Path) -> Result<Vec<Scenario>, ScenarioError> {
    let err = |why: String| ScenarioError {
        file: dir.display().to_string(),
        why,
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| err(e.to_string()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(err("no scenario files (*.toml)".into()));
    }
    files.iter().map(|f| Scenario::from_file(f)).collect()
}

/// The catalogue folder of the repository.
pub fn catalogue_dir() -> PathBuf {
    crate::package::workspace_root().join("harness/scenarios")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_scenarios_set_only_what_selects_them() {
        let s = Scenario::from_file(&catalogue_dir().join("paper_2.toml")).unwrap();
        let o = s.overrides("mpc_dob", None);
        let text = |v: &str| Literal::Text(v.into());
        assert_eq!(
            o[0],
            (VarRef::new("controller", "controller"), text("mpc_dob"))
        );
        assert_eq!(o[1], (VarRef::new("controller", "tuning"), text("default")));
        assert_eq!(o[2], (VarRef::new("plant", "wind_model"), text("gust")));
        assert_eq!(o.len(), 3);
        assert!(s.bindings().iter().all(|b| b.offset == 0.0));
        assert_eq!((s.paper, s.duration, s.step), (Some(2), 10.0, 0.01));
    }

    #[test]
    fn linked_quantities_follow_the_factors() {
        let s = Scenario::from_toml(
            "heavy",
            "description = \"x\"\ngroup = \"path\"\n[vehicle]\nmass_factor = 1.05\n[start]\noffset = [0, 0, 1]\n",
        )
        .unwrap();
        let o = s.overrides("mpc", None);
        let get = |f: &str, n: &str| {
            o.iter()
                .find(|(r, _)| r.fmu == f && r.var == n)
                .map(|x| x.1.clone())
        };
        assert_eq!(get("plant", "m"), Some(Literal::Real(0.5 * 1.05)));
        assert_eq!(
            get("controller", "T_prev0"),
            Some(Literal::Real(0.5 * 1.05 * 9.81))
        );
        assert_eq!(
            get("controller", "model_m"),
            None,
            "the model stays nominal"
        );
        assert_eq!(s.bindings()[2].offset, 1.0);
    }

    #[test]
    fn bad_files_name_the_key() {
        let bad = [
            (
                "description = \"x\"\ngroup = \"path\"\nduraton = 3",
                "duraton",
            ),
            (
                "description = \"x\"\ngroup = \"weather\"",
                "group = \"weather\"",
            ),
            ("description = \"x\"", "group"),
            (
                "description = \"x\"\ngroup = \"path\"\n[wind]\nmodel = \"storm\"",
                "storm",
            ),
            (
                "description = \"x\"\ngroup = \"path\"\n[wind]\nmodel = \"constant\"",
                "wind.speed",
            ),
            (
                "description = \"x\"\ngroup = \"path\"\n[reference]\npath = \"waypoints\"",
                "waypoints and times",
            ),
            (
                "description = \"x\"\ngroup = \"path\"\n[vehicle]\nmass_factor = -1",
                "mass_factor",
            ),
            (
                "description = \"x\"\ngroup = \"path\"\n[plant]\nm = [1, 2]",
                "[plant] m",
            ),
            (
                "description = \"x\"\ngroup = \"path\"\nalgorithm = \"euler\"",
                "algorithm",
            ),
        ];
        for (text, needle) in bad {
            let e = Scenario::from_toml("bad", text).unwrap_err();
            assert!(e.contains(needle), "{e} should name {needle}");
        }
    }

    #[test]
    fn named_paths_fit_the_controller() {
        for path in ["figure8", "helix", "hover"] {
            let s = Scenario::from_toml(
                "p",
                &format!("description = \"x\"\ngroup = \"path\"\nduration = 20\n[reference]\npath = \"{path}\"\n"),
            )
            .unwrap();
            let (wp, t) = s.waypoints.unwrap();
            assert!(wp.len() <= MAX_WAYPOINTS && wp.len() == t.len());
            assert_eq!(t[0], 0.0);
            assert_eq!(*t.last().unwrap(), 20.0);
        }
    }
}
