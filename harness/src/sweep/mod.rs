//! Monte Carlo sweeps through the FMUs (docs/sweeps.md): a definition file (`definition`), one
//! seeded generator shared with `scripts/sweep.py` (`generator`), and a per-run CSV that grows
//! as runs finish and that `--resume` completes (`table`). Every controller flies the same
//! drawn conditions (a paired comparison). Runs go on `workers` threads, each with its own
//! opened FMUs; results never depend on the number of threads or the order runs finish in.

pub mod definition;
pub mod generator;
pub mod table;

use std::collections::HashSet;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use crate::study::{self, RunSpec, StudyFmus};
use fmi2_import::master::{Master, Progress};
use fmi2_import::system::{Literal, VarRef};

pub use definition::{Definition, Overrides, WindKind};
pub use generator::{Conditions, Wind};
pub use table::{Outcome, Row};

/// What can go wrong in a sweep; each prints as one line naming what is at fault.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A bad definition file or option: `at` is `FILE: key` or `--option`.
    #[error("{at}: {msg}")]
    Definition { at: String, msg: String },
    /// The CSV could not be written or read.
    #[error("{path}: {msg}")]
    Csv { path: String, msg: String },
    /// An existing CSV that `--resume` cannot continue.
    #[error("{path}: line {line}: {msg} (cannot resume: remove the file or fix the options)")]
    Resume {
        path: String,
        line: u64,
        msg: String,
    },
    /// The FMUs cannot run this sweep.
    #[error("{0}")]
    Fmu(String),
}

/// One value per rayon worker thread, made on first use in that thread (each worker opens its
/// own FMUs once, however rayon splits the work). Used by the study command.
pub struct PerThread<T> {
    slots: Vec<Mutex<Option<T>>>,
}

impl<T> Default for PerThread<T> {
    fn default() -> Self {
        // One slot per worker of the current pool, plus one for a caller outside it.
        Self {
            slots: (0..=rayon::current_num_threads())
                .map(|_| Mutex::new(None))
                .collect(),
        }
    }
}

impl<T> PerThread<T> {
    pub fn with<R>(&self, init: impl FnOnce() -> T, f: impl FnOnce(&mut T) -> R) -> R {
        let last = self.slots.len() - 1;
        let i = rayon::current_thread_index().map_or(last, |i| i.min(last));
        let mut slot = self.slots[i]
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        f(slot.get_or_insert_with(init))
    }
}

impl Conditions {
    /// The FMU values of these conditions (docs/sweeps.md §3.4); `nominal` holds the start
    /// values of `def.mismatch.parameters`.
    pub fn overrides(&self, def: &Definition, nominal: &[f64]) -> Vec<(VarRef, Literal)> {
        let plant = |n: &str, v: Literal| (VarRef::new("plant", n), v);
        let mut o = vec![plant(
            "wind_model",
            Literal::Text(self.wind.kind().name().into()),
        )];
        match self.wind {
            Wind::None => {}
            Wind::Gust {
                speed,
                direction_deg,
            } => {
                let a = direction_deg * (std::f64::consts::PI / 180.0);
                o.extend([
                    plant("wind_vmax", Literal::Real(speed)),
                    plant("wind_dir_x", Literal::Real(a.cos())),
                    plant("wind_dir_y", Literal::Real(a.sin())),
                    plant("wind_dir_z", Literal::Real(0.0)),
                ]);
            }
            Wind::Dryden { seed, intensity } => o.extend([
                plant("wind_seed", Literal::Int(seed.into())),
                plant("wind_intensity", Literal::Real(intensity)),
            ]),
        }
        for ((name, f), n) in def
            .mismatch
            .parameters
            .iter()
            .zip(&self.factors)
            .zip(nominal)
        {
            o.push((
                VarRef::new("controller", name.as_str()),
                Literal::Real(n * f),
            ));
        }
        o
    }
}

/// The start values of `def.mismatch.parameters` in the controller FMU.
fn nominal(master: &Master, def: &Definition) -> Result<Vec<f64>, SweepError> {
    let fmu = master
        .fmu("controller")
        .ok_or_else(|| SweepError::Fmu("the study system has no controller".into()))?;
    let md = fmu.model_description();
    def.mismatch
        .parameters
        .iter()
        .map(|name| {
            md.variable(name)
                .and_then(|v| v.real_attrs())
                .and_then(|a| a.start)
                .ok_or_else(|| SweepError::Definition {
                    at: format!("{}: mismatch.parameters", def.source),
                    msg: format!(
                        "{} has no Real parameter `{name}` with a start value",
                        md.model_name
                    ),
                })
        })
        .collect()
}

/// Where a sweep writes and how it runs.
pub struct ExecOptions<'a> {
    pub out: &'a Path,
    /// Keep the runs already in `out` and run only the others (docs/sweeps.md §5).
    pub resume: bool,
    /// Worker threads, at least 1.
    pub workers: usize,
    /// Set (by a Ctrl-C handler) to stop dispatching: the runs in flight finish and are
    /// written, then `execute` returns with `interrupted`.
    pub stop: &'a AtomicBool,
}

/// The count shown by a progress display.
#[derive(Clone, Copy, Debug)]
pub struct Tally {
    /// Runs in the CSV (kept ones included) out of `total`.
    pub done: usize,
    pub total: usize,
    /// Runs kept from the CSV by `--resume`.
    pub kept: usize,
}

/// The end of a sweep.
#[derive(Clone, Debug)]
pub struct Report {
    /// The CSV's columns and every row in it, sorted by run and controller.
    pub header: Vec<String>,
    pub rows: Vec<Row>,
    pub total: usize,
    /// Rows kept from the CSV by `--resume`, and rows run now.
    pub kept: usize,
    pub ran: usize,
    /// Stopped by `stop` before every run was done; the CSV then holds the finished runs in
    /// the order they finished.
    pub interrupted: bool,
}

/// Runs the sweep `def`: appends each finished run to `opts.out` at once (flushed), and calls
/// `progress` after each. Completed, the CSV is rewritten sorted by run and controller.
pub fn execute(
    fmus: &StudyFmus,
    def: &Definition,
    opts: &ExecOptions,
    progress: &mut dyn FnMut(Tally),
) -> Result<Report, SweepError> {
    let conditions = generator::all_conditions(def);
    let header = table::header(def);
    let existing = if opts.resume {
        table::read_existing(opts.out, &header, def, &conditions)?
    } else {
        None
    };
    let system = study::system(fmus, def.stop_time);
    // Opened once here first, so a broken FMU is one clear error and not one per run.
    let probe = Master::new(&system).map_err(|e| SweepError::Fmu(e.to_string()))?;
    let nominal = nominal(&probe, def)?;
    drop(probe);
    let specs = def
        .controllers
        .iter()
        .map(|c| {
            RunSpec::new(1, c, &def.tuning).map_err(|e| SweepError::Definition {
                at: def.source.clone(),
                msg: e.to_string(),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;

    let (mut rows, mut sink) = match existing {
        Some((rows, len)) => (rows, table::CsvSink::append(opts.out, len)?),
        None => (Vec::new(), table::CsvSink::create(opts.out, &header)?),
    };
    let kept = rows.len();
    let done: HashSet<(usize, &str)> = rows.iter().map(|r| (r.run(), r.controller())).collect();
    let jobs: Vec<(usize, usize)> = (0..def.runs)
        .flat_map(|run| (0..def.controllers.len()).map(move |c| (run, c)))
        .filter(|(run, c)| !done.contains(&(*run, def.controllers[*c].as_str())))
        .collect();
    drop(done);
    let total = def.runs * def.controllers.len();
    progress(Tally {
        done: kept,
        total,
        kept,
    });

    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let halt = || opts.stop.load(Ordering::SeqCst) || failed.load(Ordering::SeqCst);
    let mut write_error = None;
    let mut ran = 0;
    std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel::<(usize, Outcome, f64)>();
        for _ in 0..opts.workers.max(1).min(jobs.len().max(1)) {
            let tx = tx.clone();
            let (system, jobs, specs, conditions, nominal) =
                (&system, &jobs, &specs, &conditions, &nominal);
            let (next, halt) = (&next, &halt);
            s.spawn(move || {
                let mut master: Option<Result<Master, String>> = None;
                while !halt() {
                    let j = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&(run, c)) = jobs.get(j) else { break };
                    let started = Instant::now();
                    let m = master
                        .get_or_insert_with(|| Master::new(system).map_err(|e| e.to_string()));
                    let outcome = match m {
                        Err(e) => Outcome::Error(e.clone()),
                        Ok(m) => {
                            let extra = conditions[run].overrides(def, nominal);
                            match study::run(m, &specs[c], &extra, None::<Progress>) {
                                Ok(r) => Outcome::Metrics {
                                    metrics: r.metrics,
                                    diverged_at: r.diverged.map(|d| d.0),
                                },
                                Err(f) => Outcome::Error(f.error),
                            }
                        }
                    };
                    if tx
                        .send((j, outcome, started.elapsed().as_secs_f64()))
                        .is_err()
                    {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (j, outcome, wall) in rx {
            let (run, c) = jobs[j];
            let row = Row::new(def, &conditions[run], &def.controllers[c], &outcome, wall);
            if write_error.is_none() {
                match sink.write(&row) {
                    Ok(()) => {
                        rows.push(row);
                        ran += 1;
                        progress(Tally {
                            done: kept + ran,
                            total,
                            kept,
                        });
                    }
                    Err(e) => {
                        failed.store(true, Ordering::SeqCst);
                        write_error = Some(e);
                    }
                }
            }
        }
    });
    drop(sink);
    if let Some(e) = write_error {
        return Err(e);
    }
    let interrupted = kept + ran < total;
    table::sort(&mut rows, def);
    if !interrupted {
        table::rewrite(opts.out, &header, &rows)?;
    }
    Ok(Report {
        header,
        rows,
        total,
        kept,
        ran,
        interrupted,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn def() -> Definition {
        let p = crate::package::workspace_root().join("harness/sweeps/default.toml");
        Definition::load(&p).unwrap()
    }

    #[test]
    fn draws_are_deterministic_prefix_stable_and_in_range() {
        let mut d = def();
        d.runs = 200;
        let a = generator::all_conditions(&d);
        assert_eq!(a, generator::all_conditions(&d));
        let mut short = d.clone();
        short.runs = 7;
        assert_eq!(generator::all_conditions(&short)[..], a[..7]);
        let mut other = d.clone();
        other.seed = 2;
        assert_ne!(generator::all_conditions(&other), a);
        let mut kinds = [0; 2];
        for c in &a {
            for f in &c.factors {
                assert!((0.95..=1.05).contains(f), "{f}");
            }
            match c.wind {
                Wind::Dryden { seed, intensity } => {
                    kinds[0] += 1;
                    assert!(seed >= 1);
                    assert!((0.25..=1.5).contains(&intensity));
                }
                Wind::Gust {
                    speed,
                    direction_deg,
                } => {
                    kinds[1] += 1;
                    assert!((2.0..=10.0).contains(&speed));
                    assert!((0.0..=360.0).contains(&direction_deg));
                }
                Wind::None => panic!("none is not in the default models"),
            }
        }
        assert!(kinds[0] > 70 && kinds[1] > 70, "{kinds:?}");
        // Another wind list changes the model drawn, not the other draws.
        let mut dryden = d.clone();
        dryden.wind.models = vec![WindKind::Dryden];
        for (x, y) in generator::all_conditions(&dryden).iter().zip(&a) {
            assert_eq!(x.factors, y.factors);
            if let Wind::Dryden { .. } = y.wind {
                assert_eq!(x.wind, y.wind);
            }
        }
    }

    /// Fixed known conditions of the default definition (also pinned in
    /// scripts/tests/test_sweep_pure.py).
    #[test]
    fn default_conditions_of_seed_1_are_pinned() {
        let d = def();
        let lines: Vec<String> = (0..3)
            .map(|i| table::conditions_json(&d, &generator::conditions(&d, i)))
            .collect();
        assert_eq!(lines, PINNED);
    }

    const PINNED: [&str; 3] = [
        r#"{"run":0,"wind_model":"dryden","wind_seed":1601554128,"wind_intensity":1.4637534419834952,"wind_vmax":null,"wind_dir_deg":null,"f_model_m":1.026289439191176,"f_model_Ixx":1.0377348686764174,"f_model_Iyy":1.0023067179850982,"f_model_Izz":0.9785508684396966,"f_model_KT":1.0293996605662306}"#,
        r#"{"run":1,"wind_model":"gust","wind_seed":null,"wind_intensity":null,"wind_vmax":4.034546053742682,"wind_dir_deg":35.668055428895286,"f_model_m":0.9668333036977819,"f_model_Ixx":1.0381714893319522,"f_model_Iyy":0.9900170832034156,"f_model_Izz":1.049464816943813,"f_model_KT":0.989862982508013}"#,
        r#"{"run":2,"wind_model":"gust","wind_seed":null,"wind_intensity":null,"wind_vmax":2.590827936275554,"wind_dir_deg":120.4872913123136,"f_model_m":0.9884909879626516,"f_model_Ixx":0.9601074486811628,"f_model_Iyy":0.9895486182014586,"f_model_Izz":0.99499092356223,"f_model_KT":1.0221017899016365}"#,
    ];

    #[test]
    fn overrides_scale_the_nominal_model_and_set_the_wind() {
        let d = def();
        let c = Conditions {
            run: 0,
            wind: Wind::Gust {
                speed: 5.0,
                direction_deg: 90.0,
            },
            factors: vec![1.1, 1.0, 0.9, 1.0, 1.05],
        };
        let o = c.overrides(&d, &[0.5, 1.0, 2.0, 3.0, 4.0]);
        let get = |f: &str, n: &str| {
            o.iter()
                .find(|(r, _)| r.fmu == f && r.var == n)
                .map(|(_, v)| v.clone())
                .unwrap()
        };
        assert_eq!(get("plant", "wind_model"), Literal::Text("gust".into()));
        assert_eq!(get("plant", "wind_vmax"), Literal::Real(5.0));
        assert_eq!(get("controller", "model_m"), Literal::Real(0.5 * 1.1));
        assert_eq!(get("controller", "model_Iyy"), Literal::Real(2.0 * 0.9));
        match get("plant", "wind_dir_y") {
            Literal::Real(v) => assert!((v - 1.0).abs() < 1e-15),
            other => panic!("{other:?}"),
        }
        let n = Conditions {
            wind: Wind::Dryden {
                seed: 7,
                intensity: 0.5,
            },
            ..c
        };
        let o = n.overrides(&d, &[0.5, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(o[0].1, Literal::Text("dryden".into()));
        assert_eq!(o[1], (VarRef::new("plant", "wind_seed"), Literal::Int(7)));
        assert_eq!(o.len(), 3 + 5);
    }
}
