//! What the flat reference needs of the bounds (docs/design.md §4, §9b): the plain min-snap reference at
//! 16 / 18 / 20 / 24 / 26 control points and the bound-aware one of the `default` tuning at
//! 20 to 26, against the printed Table 1 (`paper`) and the `default` tuning's bounds; and
//! whether a bound-aware reference can fit the printed Table 1 at all.
//!
//! `cargo run --release -p quad-controller --example reference_report`

use quad_controller::reference::enforced_bounds;
use quad_controller::{Reference, ReferenceConfig, Tuning};
use quad_model::Bounds;
use quad_model::QuadParams;

fn show(title: &str, r: &Reference, dt: f64, bounds: &[(&str, Bounds)]) {
    let rep = r.bound_report(dt);
    println!(
        "== {title}: snap cost {:.3} m^2/s^7, {} QPs",
        r.snap_cost(),
        r.design_iterations()
    );
    for (name, b) in bounds {
        let fit = match rep.fits(b) {
            Ok(()) => "fits".to_string(),
            Err(e) => e,
        };
        println!("-- against {name}: {fit}");
        print!("{}", rep.table(b));
    }
    println!();
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = QuadParams::default();
    let default = Tuning::default_tuning();
    let paper = Tuning::paper();
    let bounds = [
        ("printed Table 1 (paper)", enforced_bounds(&paper)),
        ("default tuning", enforced_bounds(&default)),
    ];
    for n in [16, 18, 20, 24, 26] {
        let cfg = ReferenceConfig {
            n_ctrl: n,
            ..ReferenceConfig::default()
        };
        let r = Reference::new(&cfg, &model)?;
        show(
            &format!("plain min-snap, {n} control points"),
            &r,
            default.dt,
            &bounds,
        );
    }
    println!("(the default tuning has n_ctrl = {})\n", default.n_ctrl);
    for n in [20, 22, 23, 24, 26] {
        let t = Tuning {
            n_ctrl: n,
            ..default
        };
        let cfg = ReferenceConfig::for_tuning(&t, &model)?;
        let start = std::time::Instant::now();
        match Reference::new(&cfg, &model) {
            Ok(r) => {
                let title = format!(
                    "bound-aware for the default tuning, {n} control points (built in {:.0?})",
                    start.elapsed()
                );
                show(&title, &r, default.dt, &bounds);
            }
            Err(e) => println!("== bound-aware for the default tuning, {n} control points: {e}\n"),
        }
    }
    println!(
        "limits for the default tuning: {:?}\n",
        ReferenceConfig::for_tuning(&default, &model)?.limits
    );
    // Whether any bound-aware reference fits the printed Table 1 (its tau' rate bound).
    for n in [24, 30, 40] {
        let t = Tuning { n_ctrl: n, ..paper };
        match ReferenceConfig::for_tuning(&t, &model).and_then(|c| Reference::new(&c, &model)) {
            Ok(r) => show(
                &format!("bound-aware for the paper tuning, {n} control points"),
                &r,
                paper.dt,
                &bounds,
            ),
            Err(e) => println!("== bound-aware for the paper tuning, {n} control points: {e}\n"),
        }
    }
    Ok(())
}
