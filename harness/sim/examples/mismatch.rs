//! Scratch: model-mass mismatch study. Plant = QuadParams::default(); controller model mass scaled.
//! env: MM (comma list of mass factors), NP (att horizon), BW (observer bw), CTRL (mpc,mpc_dob), SC (1,2), CSV (path prefix)
use quad_controller::build::reference_for;
use quad_controller::mpc::TwoLayerMpc;
use quad_controller::{ReferenceConfig, Tuning};
use quad_model::QuadParams;
use quad_sim::Scenario;
use std::io::Write;
use std::sync::Arc;

fn env<T: std::str::FromStr>(k: &str) -> Option<T> {
    std::env::var(k).ok().and_then(|v| v.parse().ok())
}

fn main() {
    let mut tuning = Tuning::default_tuning();
    if let Some(n) = env::<usize>("NP") {
        tuning.attitude.np = n;
    }
    if let Some(v) = env::<f64>("QTXV") {
        tuning.attitude.qtx[3..].fill(v);
    }
    if let Some(v) = env::<f64>("QTXZ") {
        tuning.attitude.qtx[2] = v;
    }
    if let Some(v) = env::<f64>("QUT0") {
        tuning.attitude.qu[0] = v;
    }
    if let Some(v) = env::<f64>("QDUT") {
        tuning.attitude.qdu[0] = v;
    }
    if let Some(v) = env::<f64>("QXZ") {
        tuning.attitude.qx[2] = v;
    }
    if let Some(v) = env::<f64>("QXVZ") {
        tuning.attitude.qx[5] = v;
    }
    // BW: one bandwidth on every axis; unset, the shipped per-axis observer (docs/design.md §5.6).
    let bw: Option<f64> = env("BW");
    let plant = QuadParams::default();
    let mm: Vec<f64> = std::env::var("MM")
        .unwrap_or("1.0,0.98,1.02,0.952,1.048".into())
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let ctrls: Vec<String> = std::env::var("CTRL")
        .unwrap_or("mpc,mpc_dob".into())
        .split(',')
        .map(String::from)
        .collect();
    let scs: Vec<u32> = std::env::var("SC")
        .unwrap_or("1".into())
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    // Reference built with the plant params (as quad_sim::run); the controller's reference is also its own? use model.
    for &sc in &scs {
        for c in &ctrls {
            let dob = c == "mpc_dob";
            let mut line = format!("sc{sc} {c:<8}");
            for &f in &mm {
                let mut model = plant;
                model.m = plant.m * f;
                let reference =
                    Arc::new(reference_for(&tuning, &model, ReferenceConfig::default()).unwrap());
                let mut ctrl = match bw {
                    Some(bw) => {
                        TwoLayerMpc::with_bandwidth(&tuning, &model, reference.clone(), dob, bw)
                    }
                    None => TwoLayerMpc::new(&tuning, &model, reference.clone(), dob),
                }
                .unwrap();
                // MODEL_HOVER: the old start, u_{-1} = the model's m g (run_with now sets the plant's).
                let model_hover = std::env::var("MODEL_HOVER").is_ok();
                let scen = Scenario::from_number(sc).unwrap();
                let r = if model_hover {
                    quad_sim::run_with_previous_thrust(
                        scen,
                        &mut ctrl,
                        &tuning,
                        &plant,
                        &reference,
                        model.hover_thrust(),
                    )
                    .unwrap()
                } else {
                    quad_sim::run_with(scen, &mut ctrl, &tuning, &plant, &reference).unwrap()
                };
                let m = &r.metrics;
                line += &format!(
                    " | m{f:.3}: IAE {:.3e} max {:.3} v{} f{} p50 {:.0}{}",
                    m.iae,
                    m.max_err,
                    m.violations,
                    m.solver_failures,
                    m.step_us_p50,
                    if r.diverged.is_some() { " DIV" } else { "" }
                );
                if let Ok(p) = std::env::var("CSV") {
                    let path = format!("{p}_sc{sc}_{c}_{f:.3}.csv");
                    let mut fh = std::fs::File::create(&path).unwrap();
                    writeln!(fh, "t,z,zref,vz,T,dz,phi,theta,x,xref,y,yref").unwrap();
                    for row in &r.rows {
                        writeln!(
                            fh,
                            "{},{},{},{},{},{},{},{},{},{},{},{}",
                            row.t,
                            row.pos[2],
                            row.pos_ref[2],
                            row.vel[2],
                            row.command.thrust,
                            row.diag.d_hat[2],
                            row.eta[0],
                            row.eta[1],
                            row.pos[0],
                            row.pos_ref[0],
                            row.pos[1],
                            row.pos_ref[1]
                        )
                        .unwrap();
                    }
                }
            }
            println!("{line}");
        }
    }
}
