//! In-process closed-loop study (docs/design.md §7): every scenario x controller for a tuning, as a table
//! beside the paper's Table 3 or as JSON lines.
//!
//! ```text
//! cargo run --release -p quad-controller --example closed_loop -- --json
//! cargo run --release -p quad-controller --example closed_loop -- --scenario 2 --controller mpc_dob --csv run.csv
//! cargo run --release -p quad-controller --example closed_loop -- --variant 2   # README tuning table
//! ```
//!
//! `--variant I` runs the `paper` tuning with the first `I` changes of `VARIANTS` applied
//! (cumulatively); `--variant` with the last index is the `default` tuning. It reproduces the
//! README's "paper, then each change that leads to default" table.

use clap::Parser;
use quad_controller::build::{build_controller, reference_for};
use quad_controller::mpc::TwoLayerMpc;
use quad_controller::{Controller, ControllerKind, Reference, ReferenceConfig, Tuning, TuningKind};
use quad_model::QuadParams;
use quad_sim::{RunResult, Scenario};
use std::io::Write;
use std::process::ExitCode;
use std::sync::Arc;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// The changes from `paper` to `default`, in the order the README's table applies them.
type Change = (&'static str, fn(&mut Tuning));
const VARIANTS: [Change; 6] = [
    ("attitude Np 10 -> 20", |t| t.attitude.np = 20),
    ("torque Qu x 0.01", |t| {
        t.torque.qu = t.torque.qu.map(|q| q * 0.01)
    }),
    ("tau' rate bound 0.1 -> 10 deg/s^2 per step", |t| {
        t.torque.dtaup_max = 10.0 * DEG
    }),
    (
        "reference control points 20 -> 26 (bound-aware spline)",
        |t| t.n_ctrl = 26,
    ),
    ("attitude terminal velocity weights Qtx 1 -> 200", |t| {
        t.attitude.qtx[3..].fill(200.0)
    }),
    (
        "sampled angles, step 0 from the measured rate (docs/design.md §5.8)",
        |t| {
            t.attitude.sampled_angles = true;
            t.attitude.first_step_from_rate = true;
            t.torque.dangle_margin = 1e-5;
        },
    ),
];

#[derive(Parser, Debug)]
#[command(about = "Closed-loop study of the two-layer MPC and the baselines (docs/design.md §7)")]
struct Args {
    /// One JSON object per line instead of the table.
    #[arg(long)]
    json: bool,
    /// Scenario 1 (drag) or 2 (drag + gust); both if omitted.
    #[arg(long)]
    scenario: Option<u32>,
    /// mpc, mpc_dob, pid or lqr; all if omitted.
    #[arg(long)]
    controller: Option<String>,
    /// default, paper or tracking.
    #[arg(long, default_value = "default")]
    tuning: String,
    /// `paper` plus the first I changes of the README's tuning table (overrides --tuning).
    #[arg(long)]
    variant: Option<usize>,
    /// `default` with change J (1-based, of the same list) left out, for the leave-one-out table.
    #[arg(long, hide = true, conflicts_with = "variant")]
    without: Option<usize>,
    /// Observer bandwidth of mpc_dob (rad/s), for the observer study.
    #[arg(long, hide = true)]
    observer_bandwidth: Option<f64>,
    /// Number of spline control points of the reference (overrides the tuning's).
    #[arg(long, hide = true)]
    n_ctrl: Option<usize>,
    /// Attitude horizon (overrides the tuning's).
    #[arg(long, hide = true)]
    att_np: Option<usize>,
    /// Torque horizon (overrides the tuning's).
    #[arg(long, hide = true)]
    tq_np: Option<usize>,
    /// Attitude terminal weight on the velocities (overrides the tuning's Qtx[3..6]).
    #[arg(long, hide = true)]
    att_qtx_vel: Option<f64>,
    /// tau' rate bound in deg/s^2 per step (overrides the tuning's).
    #[arg(long, hide = true)]
    dtaup_deg: Option<f64>,
    /// Torque-layer Qu factor applied on top of the tuning's.
    #[arg(long, hide = true)]
    tq_qu_factor: Option<f64>,
    /// Sampled angles in the attitude layer with this correction lead (steps), docs/design.md
    /// §5.8 (not in either tuning: measured, not landed).
    #[arg(long, hide = true)]
    sampled_angles: Option<f64>,
    /// With --sampled-angles: the first step's mean angle from the measured rate
    /// (`AttitudeTuning::first_step_from_rate`, docs/design.md §5.8).
    #[arg(long, hide = true)]
    first_step_from_rate: bool,
    /// The torque layer's angle-change margin (`TorqueTuning::dangle_margin`, docs/design.md §5.8).
    #[arg(long, hide = true)]
    tq_dangle_margin: Option<f64>,
    /// Use the plain min-snap reference (no derivative limits) instead of the bound-aware one.
    #[arg(long, hide = true)]
    plain_reference: bool,
    /// Write the time series of the run(s) to this CSV file.
    #[arg(long)]
    csv: Option<String>,
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("closed_loop: {e}");
            ExitCode::FAILURE
        }
    }
}

fn real_main() -> Result<(), String> {
    let args = Args::parse();
    let (mut tuning, tuning_name) = match args.variant {
        Some(i) => {
            if i > VARIANTS.len() {
                return Err(format!(
                    "--variant {i}: there are {} changes (0..={})",
                    VARIANTS.len(),
                    VARIANTS.len()
                ));
            }
            let mut t = Tuning::paper();
            for (_, f) in &VARIANTS[..i] {
                f(&mut t);
            }
            if i > 0 {
                eprintln!(
                    "variant {i}: paper + {}",
                    VARIANTS[..i]
                        .iter()
                        .map(|v| v.0)
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
            (t, format!("variant{i}"))
        }
        None if args.without.is_some() => {
            let j = args.without.unwrap_or(0);
            if j == 0 || j > VARIANTS.len() {
                return Err(format!("--without {j}: expected 1..={}", VARIANTS.len()));
            }
            let mut t = Tuning::paper();
            for (i, (_, f)) in VARIANTS.iter().enumerate() {
                if i + 1 != j {
                    f(&mut t);
                }
            }
            eprintln!("default without: {}", VARIANTS[j - 1].0);
            (t, format!("without{j}"))
        }
        None => {
            let k = TuningKind::from_name(&args.tuning).ok_or_else(|| {
                format!(
                    "--tuning {}: expected default, paper or tracking",
                    args.tuning
                )
            })?;
            (Tuning::of_kind(k), k.name().to_string())
        }
    };
    let scenarios = match args.scenario {
        None => Scenario::ALL.to_vec(),
        Some(n) => vec![
            Scenario::from_number(n).ok_or_else(|| format!("--scenario {n}: expected 1 or 2"))?,
        ],
    };
    let kinds = match &args.controller {
        None => ControllerKind::ALL.to_vec(),
        Some(name) => vec![
            ControllerKind::from_name(name)
                .ok_or_else(|| format!("--controller {name}: expected mpc, mpc_dob, pid or lqr"))?,
        ],
    };
    if let Some(n) = args.n_ctrl {
        tuning.n_ctrl = n;
    }
    if let Some(n) = args.att_np {
        tuning.attitude.np = n;
    }
    if let Some(n) = args.tq_np {
        tuning.torque.np = n;
    }
    if let Some(v) = args.att_qtx_vel {
        tuning.attitude.qtx[3..].fill(v);
    }
    if let Some(d) = args.dtaup_deg {
        tuning.torque.dtaup_max = d * DEG;
    }
    if let Some(lead) = args.sampled_angles {
        tuning.attitude.sampled_angles = true;
        tuning.attitude.correction_lead = lead;
        tuning.attitude.first_step_from_rate = args.first_step_from_rate;
    }
    if let Some(m) = args.tq_dangle_margin {
        tuning.torque.dangle_margin = m;
    }
    if let Some(f) = args.tq_qu_factor {
        tuning.torque.qu = tuning.torque.qu.map(|q| q * f);
    }
    let model = QuadParams::default();
    let reference = if args.plain_reference {
        let cfg = ReferenceConfig {
            n_ctrl: tuning.n_ctrl,
            ..ReferenceConfig::default()
        };
        Reference::new(&cfg, &model).map_err(|e| e.to_string())?
    } else {
        reference_for(&tuning, &model, ReferenceConfig::default()).map_err(|e| e.to_string())?
    };
    let reference = Arc::new(reference);
    if !args.json {
        let kind = if reference.config().limits.any() {
            "bound-aware"
        } else {
            "plain min-snap"
        };
        println!(
            "reference: {kind}, {} control points",
            reference.config().n_ctrl
        );
    }
    let mut results = Vec::new();
    for &sc in &scenarios {
        for &kind in &kinds {
            let mut ctrl: Box<dyn Controller> = match (kind, args.observer_bandwidth) {
                (ControllerKind::MpcDob, Some(bw)) => Box::new(
                    TwoLayerMpc::with_bandwidth(&tuning, &model, reference.clone(), true, bw)
                        .map_err(|e| e.to_string())?,
                ),
                _ => build_controller(kind, &tuning, &model, reference.clone())
                    .map_err(|e| e.to_string())?,
            };
            let r = quad_sim::run_with(sc, ctrl.as_mut(), &tuning, &model, &reference)
                .map_err(|e| e.to_string())?;
            if args.json {
                println!("{}", json_line(&r, &tuning_name));
            }
            results.push(r);
        }
    }
    if !args.json {
        print_table(&results, &tuning_name);
    }
    if let Some(path) = &args.csv {
        let mut f = std::fs::File::create(path).map_err(|e| format!("{path}: {e}"))?;
        writeln!(f, "{}", quad_sim::csv_header()).map_err(|e| format!("{path}: {e}"))?;
        for r in &results {
            for line in quad_sim::csv_lines(r) {
                writeln!(f, "{line}").map_err(|e| format!("{path}: {e}"))?;
            }
        }
    }
    Ok(())
}

fn json_line(r: &RunResult, tuning: &str) -> String {
    let status = match &r.diverged {
        None => study_metrics::Status::Completed,
        Some((t, _)) => study_metrics::Status::Diverged { t: *t },
    };
    let tail =
        study_metrics::tail_error(&r.samples, quad_sim::DURATION, study_metrics::SETTLE_WINDOW);
    study_metrics::json_line(
        &format!("paper_{}", r.scenario.number()),
        r.kind.name(),
        tuning,
        Some(&r.metrics),
        Some(tail),
        &status,
    )
}

fn print_table(results: &[RunResult], tuning: &str) {
    println!(
        "tuning: {tuning}    (paper, Table 3: IAE 0.0134 scenario 1, 0.2688 scenario 2; 61 ms per step)"
    );
    println!(
        "{:<3} {:<8} {:>9} {:>9} {:>9} {:>9} {:>6} {:>6} {:>9} {:>8} {:>8} {:>9} {:>5}  note",
        "sc",
        "ctrl",
        "IAE",
        "paper",
        "RMSE",
        "max err",
        "viol",
        "v.pap",
        "worst",
        "p50 us",
        "p99 us",
        "max us",
        "fail"
    );
    for r in results {
        let m = &r.metrics;
        let paper = if r.scenario == Scenario::One {
            0.0134
        } else {
            0.2688
        };
        let note = r
            .diverged
            .as_ref()
            .map(|(t, w)| format!("diverged at {t:.2} s: {w}"))
            .unwrap_or_default();
        println!(
            "{:<3} {:<8} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>6} {:>6} {:>9.2e} {:>8.0} {:>8.0} {:>9.0} {:>5}  {}",
            r.scenario.number(),
            r.kind.name(),
            m.iae,
            paper,
            m.rmse,
            m.max_err,
            m.violations,
            m.violations_paper,
            m.worst_violation,
            m.step_us_p50,
            m.step_us_p99,
            m.step_us_max,
            m.solver_failures,
            note
        );
    }
    // Per constraint (docs/design.md §7): which printed Table 1 bounds each run breaks, on how many
    // samples, and the worst relative excess.
    println!("printed Table 1 bounds broken: samples (worst relative excess |v|/bound - 1)");
    for r in results {
        let hover = QuadParams::default().hover_thrust();
        let v = study_metrics::violations(&r.samples, &quad_sim::paper_bounds(), hover);
        let list: Vec<String> = v
            .per_bound
            .iter()
            .map(|(name, c)| format!("{name} {} ({:.3})", c.count, c.worst))
            .collect();
        println!(
            "  {} {:<8} {}",
            r.scenario.number(),
            r.kind.name(),
            if list.is_empty() {
                "none".to_string()
            } else {
                list.join(", ")
            }
        );
    }
}
