//! Records the QPs the two MPC layers solve in the closed loop, for the replay test of the
//! fast QP path (`fmu/controller/tests/qp_replay.rs`, docs/design.md §12.3).
//!
//! `cargo run --release -p quad-sim --example record_qps [-- OUT]` flies `mpc_dob` with the
//! default tuning through both paper scenarios (1000 steps each) and keeps the attitude QP of
//! every 20th step and the three torque QPs of every 3rd: 100 + 2004 QPs, written as bincode
//! in gzip to OUT (default `fmu/controller/tests/data/qp_replay.bin.gz`).

use flate2::Compression;
use flate2::write::GzEncoder;
use quad_controller::build::reference_for;
use quad_controller::mpc::TwoLayerMpc;
use quad_controller::{Controller, ReferenceConfig, Tuning};
use quad_model::{QuadParams, State};
use quad_plant::Plant;
use quad_sim::Scenario;
use std::io::Write;
use std::sync::Arc;

fn main() -> Result<(), String> {
    let out = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../fmu/controller/tests/data/qp_replay.bin.gz"
        )
        .to_string()
    });
    let model = QuadParams::default();
    let tuning = Tuning::default_tuning();
    let reference = Arc::new(
        reference_for(&tuning, &model, ReferenceConfig::default()).map_err(|e| e.to_string())?,
    );
    let mut all = Vec::new();
    for sc in Scenario::ALL {
        let mut ctrl = TwoLayerMpc::new(&tuning, &model, reference.clone(), true)
            .map_err(|e| e.to_string())?;
        let mut seq = ctrl.qp_sequences(&format!("scenario {}", sc.number()));
        let init = State {
            pos: reference.sample(0.0).pos,
            ..State::default()
        };
        let mut plant = Plant::new(model, init, sc.wind(), 1e-3).map_err(|e| e.to_string())?;
        for k in 0..1000 {
            let y = *plant.state();
            let (cmd, _) = ctrl.step(k as f64 * tuning.dt, &y);
            ctrl.record_qps(&mut seq, (k % 20 == 0, k % 3 == 0));
            plant
                .step(&cmd, [0.0; 3], tuning.dt)
                .map_err(|e| e.to_string())?;
        }
        all.extend(seq);
    }
    let count: usize = all.iter().map(|s| s.steps.len()).sum();
    let bytes = bincode::serialize(&all).map_err(|e| e.to_string())?;
    let mut gz = GzEncoder::new(Vec::new(), Compression::best());
    gz.write_all(&bytes).map_err(|e| e.to_string())?;
    let packed = gz.finish().map_err(|e| e.to_string())?;
    std::fs::write(&out, &packed).map_err(|e| format!("{out}: {e}"))?;
    println!(
        "{count} QPs in {} sequences: {} bytes ({} before gzip) -> {out}",
        all.len(),
        packed.len(),
        bytes.len()
    );
    Ok(())
}
