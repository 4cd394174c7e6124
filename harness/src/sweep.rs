//! Monte Carlo sweep through the FMUs: per run, a wind drawn at random (Dryden turbulence with a
//! random seed and intensity, or a 1-cos gust with a random peak speed and horizontal
//! direction) and a model mismatch of the controller (`model_m`, `model_Ixx/Iyy/Izz`,
//! `model_KT` scaled by independent factors in [0.9, 1.1]); every controller flies the same
//! draws. All draws come from one ChaCha8 stream seeded by `--seed`, drawn before any run, so
//! the results do not depend on the number of threads. Runs go on all cores with rayon, each
//! worker with its own opened FMUs.

use std::path::Path;
use std::sync::Mutex;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use study_metrics::Metrics;

use crate::study::{self, RunSpec, StudyFmus};
use fmi2_import::master::{Master, Progress};
use fmi2_import::system::{Literal, VarRef};

/// One value per rayon worker thread, made on first use in that thread (each worker opens its
/// own FMUs once, however rayon splits the work).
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

/// The wind of one draw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WindDraw {
    /// Plant `wind_model = 4`: `wind_seed`, `wind_intensity` (m/s, horizontal sigma).
    Dryden { seed: i32, intensity: f64 },
    /// Plant `wind_model = 3` with the default timing: `wind_vmax` (m/s) along the horizontal
    /// direction `dir_deg` (deg from north toward east, the way the air moves).
    Gust { vmax: f64, dir_deg: f64 },
}

/// The random part of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Draw {
    pub run: usize,
    pub wind: WindDraw,
    /// Factors on the controller's nominal `model_m, model_Ixx, model_Iyy, model_Izz, model_KT`.
    pub mismatch: [f64; 5],
}

pub const MISMATCH_PARAMS: [&str; 5] =
    ["model_m", "model_Ixx", "model_Iyy", "model_Izz", "model_KT"];
/// Default relative half-width of the mismatch factors. The printed thrust-rate bound
/// (0.3 N/s) makes a mass error expensive: at 5 % the thrust needs 0.8 s to reach hover, so
/// wider draws mostly measure that bound (README, "Model mismatch").
pub const MISMATCH: f64 = 0.05;
/// Dryden intensity range (m/s) and gust peak range (m/s; the paper's gust is 25 km/h = 6.9 m/s).
pub const DRYDEN_INTENSITY: (f64, f64) = (0.25, 1.5);
pub const GUST_VMAX: (f64, f64) = (2.0, 10.0);

/// `runs` draws from `seed`.
pub fn draws(runs: usize, seed: u64, mismatch: f64) -> Vec<Draw> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..runs)
        .map(|run| {
            let wind = if rng.random_bool(0.5) {
                WindDraw::Dryden {
                    seed: rng.random_range(1..i32::MAX),
                    intensity: rng.random_range(DRYDEN_INTENSITY.0..DRYDEN_INTENSITY.1),
                }
            } else {
                WindDraw::Gust {
                    vmax: rng.random_range(GUST_VMAX.0..GUST_VMAX.1),
                    dir_deg: rng.random_range(0.0..360.0),
                }
            };
            let mismatch = std::array::from_fn(|_| 1.0 + rng.random_range(-mismatch..=mismatch));
            Draw {
                run,
                wind,
                mismatch,
            }
        })
        .collect()
}

impl Draw {
    /// The parameter values of this draw; `nominal` holds the controller's nominal
    /// `MISMATCH_PARAMS` (their start values).
    pub fn overrides(&self, nominal: &[f64; 5]) -> Vec<(VarRef, Literal)> {
        let plant = |n: &str, v: Literal| (VarRef::new("plant", n), v);
        let mut o = match self.wind {
            WindDraw::Dryden { seed, intensity } => vec![
                plant("wind_model", Literal::Text("dryden".into())),
                plant("wind_seed", Literal::Int(i64::from(seed))),
                plant("wind_intensity", Literal::Real(intensity)),
            ],
            WindDraw::Gust { vmax, dir_deg } => {
                let a = dir_deg.to_radians();
                vec![
                    plant("wind_model", Literal::Text("gust".into())),
                    plant("wind_vmax", Literal::Real(vmax)),
                    plant("wind_dir_x", Literal::Real(a.cos())),
                    plant("wind_dir_y", Literal::Real(a.sin())),
                    plant("wind_dir_z", Literal::Real(0.0)),
                ]
            }
        };
        for ((name, f), n) in MISMATCH_PARAMS.iter().zip(self.mismatch).zip(nominal) {
            o.push((VarRef::new("controller", *name), Literal::Real(n * f)));
        }
        o
    }
}

/// One run of one controller on one draw.
#[derive(Clone, Debug)]
pub struct SweepRow {
    pub draw: Draw,
    pub controller: String,
    /// The metrics, or the error of a run that could not be evaluated.
    pub result: Result<Metrics, String>,
    pub diverged: bool,
}

#[derive(Clone, Debug)]
pub struct SweepOptions {
    pub runs: usize,
    pub seed: u64,
    pub controllers: Vec<String>,
    pub tuning: String,
    pub stop: f64,
    /// Relative half-width of the model-mismatch factors.
    pub mismatch: f64,
}

/// The controller's nominal values of [`MISMATCH_PARAMS`]: their start values.
fn nominal(master: &Master) -> Result<[f64; 5], String> {
    let fmu = master
        .fmu("controller")
        .ok_or("the study system has no controller")?;
    let md = fmu.model_description();
    let mut out = [0.0; 5];
    for (o, name) in out.iter_mut().zip(MISMATCH_PARAMS) {
        *o = md
            .variable(name)
            .and_then(|v| v.real_attrs())
            .and_then(|a| a.start)
            .ok_or_else(|| {
                format!(
                    "{}: no Real parameter {name} with a start value",
                    md.model_name
                )
            })?;
    }
    Ok(out)
}

/// Runs the sweep; `progress` is called once per finished run.
pub fn run(
    fmus: &StudyFmus,
    opts: &SweepOptions,
    progress: Option<&(dyn Fn() + Sync)>,
) -> Result<Vec<SweepRow>, String> {
    let system = study::system(fmus, opts.stop);
    // Opened once here first, so a broken FMU is one clear error and not one per run.
    let probe = Master::new(&system).map_err(|e| e.to_string())?;
    let nominal = nominal(&probe)?;
    drop(probe);
    for c in &opts.controllers {
        RunSpec::new(1, c, &opts.tuning).map_err(|e| e.to_string())?;
    }
    let jobs: Vec<(Draw, String)> = draws(opts.runs, opts.seed, opts.mismatch)
        .into_iter()
        .flat_map(|d| opts.controllers.iter().map(move |c| (d, c.clone())))
        .collect();
    let masters: PerThread<Result<Master, String>> = PerThread::default();
    let rows = jobs
        .par_iter()
        .map(|(draw, controller)| {
            let result = masters.with(
                || Master::new(&system).map_err(|e| e.to_string()),
                |master| match master {
                    Err(e) => Err(e.clone()),
                    Ok(m) => {
                        let spec =
                            RunSpec::new(1, controller, &opts.tuning).expect("checked above");
                        let none: Option<Progress> = None;
                        study::run(m, &spec, &draw.overrides(&nominal), none).map_err(|f| f.error)
                    }
                },
            );
            if let Some(p) = progress {
                p();
            }
            let diverged = result.as_ref().is_ok_and(|r| r.diverged.is_some());
            SweepRow {
                draw: *draw,
                controller: controller.clone(),
                result: result.map(|r| r.metrics),
                diverged,
            }
        })
        .collect();
    Ok(rows)
}

/// The per-run CSV.
pub fn write_csv(path: &Path, rows: &[SweepRow]) -> Result<(), String> {
    let err = |e: csv::Error| format!("{}: {e}", path.display());
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let mut w = csv::Writer::from_path(path).map_err(err)?;
    w.write_record([
        "run",
        "controller",
        "wind",
        "wind_seed",
        "wind_intensity",
        "wind_vmax",
        "wind_dir_deg",
        "f_model_m",
        "f_model_Ixx",
        "f_model_Iyy",
        "f_model_Izz",
        "f_model_KT",
        "iae",
        "rmse",
        "max_err",
        "violations",
        "violations_paper",
        "worst_violation",
        "effort",
        "solver_failures",
        "step_us_p50",
        "diverged",
        "error",
    ])
    .map_err(err)?;
    for r in rows {
        let (kind, seed, intensity, vmax, dir) = match r.draw.wind {
            WindDraw::Dryden { seed, intensity } => (
                "dryden",
                seed.to_string(),
                intensity.to_string(),
                String::new(),
                String::new(),
            ),
            WindDraw::Gust { vmax, dir_deg } => (
                "gust",
                String::new(),
                String::new(),
                vmax.to_string(),
                dir_deg.to_string(),
            ),
        };
        let mut rec = vec![
            r.draw.run.to_string(),
            r.controller.clone(),
            kind.to_string(),
            seed,
            intensity,
            vmax,
            dir,
        ];
        rec.extend(r.draw.mismatch.iter().map(|f| f.to_string()));
        match &r.result {
            Ok(m) => {
                rec.extend([
                    m.iae.to_string(),
                    m.rmse.to_string(),
                    m.max_err.to_string(),
                    m.violations.to_string(),
                    m.violations_paper.to_string(),
                    m.worst_violation.to_string(),
                    m.effort.to_string(),
                    m.solver_failures.to_string(),
                    m.step_us_p50.to_string(),
                    r.diverged.to_string(),
                    String::new(),
                ]);
            }
            Err(e) => {
                rec.extend(std::iter::repeat_n(String::new(), 10));
                rec.push(e.clone());
            }
        }
        w.write_record(&rec).map_err(err)?;
    }
    w.flush().map_err(|e| format!("{}: {e}", path.display()))
}

/// Nearest-rank percentile (as study-metrics) of unsorted values.
fn percentile(values: &[f64], p: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let rank = ((p / 100.0) * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// Mean, p95 and worst IAE and violations per controller.
pub fn summary(rows: &[SweepRow], controllers: &[String]) -> String {
    let mut s = format!(
        "{:<8} {:>5} {:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}\n",
        "ctrl",
        "runs",
        "fail",
        "IAE mean",
        "IAE p95",
        "IAE worst",
        "viol mean",
        "viol p95",
        "viol max"
    );
    for c in controllers {
        let ok: Vec<&Metrics> = rows
            .iter()
            .filter(|r| &r.controller == c)
            .filter_map(|r| r.result.as_ref().ok())
            .collect();
        let failed = rows
            .iter()
            .filter(|r| &r.controller == c && (r.result.is_err() || r.diverged))
            .count();
        let iae: Vec<f64> = ok.iter().map(|m| m.iae).collect();
        let viol: Vec<f64> = ok.iter().map(|m| m.violations as f64).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let worst = |v: &[f64]| v.iter().copied().fold(f64::NAN, f64::max);
        s.push_str(&format!(
            "{:<8} {:>5} {:>5} {:>9.4} {:>9.4} {:>9.4} {:>9.1} {:>9.0} {:>9.0}\n",
            c,
            ok.len(),
            failed,
            mean(&iae),
            percentile(&iae, 95.0),
            worst(&iae),
            mean(&viol),
            percentile(&viol, 95.0),
            worst(&viol),
        ));
    }
    s.push_str(
        "fail: runs that diverged or could not be evaluated (their errors are in the CSV).\n",
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_deterministic_and_in_range() {
        let a = draws(50, 7, MISMATCH);
        assert_eq!(a, draws(50, 7, MISMATCH));
        assert_ne!(a, draws(50, 8, MISMATCH));
        assert_eq!(draws(10, 7, MISMATCH)[..], a[..10]);
        let mut kinds = [0; 2];
        for d in &a {
            for f in d.mismatch {
                assert!((1.0 - MISMATCH..=1.0 + MISMATCH).contains(&f));
            }
            match d.wind {
                WindDraw::Dryden { seed, intensity } => {
                    kinds[0] += 1;
                    assert!(seed >= 1);
                    assert!((DRYDEN_INTENSITY.0..DRYDEN_INTENSITY.1).contains(&intensity));
                }
                WindDraw::Gust { vmax, dir_deg } => {
                    kinds[1] += 1;
                    assert!((GUST_VMAX.0..GUST_VMAX.1).contains(&vmax));
                    assert!((0.0..360.0).contains(&dir_deg));
                }
            }
        }
        assert!(kinds[0] > 10 && kinds[1] > 10, "{kinds:?}");
    }

    #[test]
    fn overrides_scale_the_nominal_model() {
        let d = Draw {
            run: 0,
            wind: WindDraw::Gust {
                vmax: 5.0,
                dir_deg: 90.0,
            },
            mismatch: [1.1, 1.0, 0.9, 1.0, 1.05],
        };
        let o = d.overrides(&[0.5, 1.0, 2.0, 3.0, 4.0]);
        let get = |f: &str, n: &str| {
            o.iter()
                .find(|(r, _)| r.fmu == f && r.var == n)
                .map(|(_, v)| v.clone())
                .unwrap()
        };
        assert_eq!(get("plant", "wind_model"), Literal::Text("gust".into()));
        assert_eq!(get("controller", "model_m"), Literal::Real(0.5 * 1.1));
        assert_eq!(get("controller", "model_Iyy"), Literal::Real(2.0 * 0.9));
        match get("plant", "wind_dir_y") {
            Literal::Real(v) => assert!((v - 1.0).abs() < 1e-15),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn percentile_is_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 95.0), 95.0);
        assert_eq!(percentile(&[3.0, 1.0, 2.0], 95.0), 3.0);
    }
}
