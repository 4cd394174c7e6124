//! The README's results section, written by the main command from the study it just ran
//! (`cargo run --release -p harness -- --update-readme`): the table of the paper's study and a
//! thumbnail of each figure with one line on what it shows. The figures it shows are copied
//! into `docs/figures/`, so the README renders from a clone.

use std::path::{Path, PathBuf};

use crate::study::{PAPER_IAE, PAPER_STEP_TIME, StudyRun};

/// The markers around the generated section in README.md.
pub const BEGIN: &str = "<!-- BEGIN generated: results (cargo run --release -p harness -- --update-readme) -->";
pub const END: &str = "<!-- END generated: results -->";

/// What could not be written.
#[derive(Debug, thiserror::Error)]
#[error("README results: {path}: {why}")]
pub struct ReadmeError {
    pub path: String,
    pub why: String,
}

fn err(path: &Path) -> impl Fn(std::io::Error) -> ReadmeError + '_ {
    move |e| ReadmeError {
        path: path.display().to_string(),
        why: e.to_string(),
    }
}

/// A figure of `results/` shown in the README: its file and one line on what it shows.
struct Shown {
    file: String,
    what: String,
}

fn shown(runs: &[StudyRun], results: &Path) -> Vec<Shown> {
    let mut out = Vec::new();
    for sc in ["paper_1", "paper_2"] {
        let n = &sc[6..];
        let mut push = |file: String, what: String| {
            if results.join(&file).is_file() {
                out.push(Shown { file, what });
            }
        };
        push(
            format!("fig3_path_{sc}.png"),
            format!(
                "Scenario {n}, paper Fig. 3: the path in the north-east plane and the altitude, every controller of the default tuning, the reference dashed on top"
            ),
        );
        push(
            format!("fig3_path_{sc}_far.png"),
            format!("Scenario {n}: the runs that went more than 1 m off (the `paper` tuning), in a frame of their own"),
        );
        push(
            format!("error_{sc}.png"),
            format!("Scenario {n}: the position error of every run over time, log scale"),
        );
        push(
            format!("fig4_attitude_{sc}_mpc_dob_default.png"),
            format!("Scenario {n}, paper Fig. 4, `mpc_dob`: the angles against the flat references and the planned angles, with the bounds named"),
        );
        push(
            format!("fig5_tau_prime_{sc}_mpc_dob_default.png"),
            format!("Scenario {n}, paper Fig. 5, `mpc_dob`: `tau'` and its per-step change against their bounds (enforced, and Table 1 where it differs)"),
        );
    }
    let _ = runs;
    out
}

/// The generated section: the study's table and the figure thumbnails (paths relative to the
/// repository root).
pub fn section(runs: &[StudyRun], results: &Path) -> String {
    let mut s = format!("{BEGIN}\n");
    s.push_str(&format!(
        "\nThe paper's two scenarios through the FMUs (`cargo run --release -p harness`; Gauss-Seidel, \
         10 s at 0.01 s, start at rest). Paper, Table 3: IAE {} and {}, {:.0} ms per step.\n\n",
        PAPER_IAE[0],
        PAPER_IAE[1],
        PAPER_STEP_TIME * 1e3
    ));
    s.push_str("| scenario | controller | tuning | IAE | RMSE (m) | max err (m) | violations enforced / printed | solver failures | status |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in runs {
        let m = &r.metrics;
        let status = match &r.diverged {
            None => "completed".to_string(),
            Some((t, _)) => format!("diverged at {t:.2} s"),
        };
        s.push_str(&format!(
            "| {} | {} | {} | {:.4} | {:.4} | {:.4} | {} / {} | {} | {} |\n",
            r.spec.scenario.paper.map_or(r.spec.scenario_label(), |n| n.to_string()),
            r.spec.controller,
            r.spec.tuning,
            m.iae,
            m.rmse,
            m.max_err,
            m.violations,
            m.violations_paper,
            m.solver_failures,
            status
        ));
    }
    s.push_str("\n| figure | what it shows |\n|---|---|\n");
    for f in shown(runs, results) {
        s.push_str(&format!(
            "| <a href=\"docs/figures/{0}\"><img src=\"docs/figures/{0}\" width=\"360\"></a> | {1} |\n",
            f.file, f.what
        ));
    }
    s.push('\n');
    s.push_str(END);
    s
}

/// Rewrites the section of `readme` between the markers and copies the figures it shows from
/// `results` into `figures`. Returns the files written.
pub fn update(
    readme: &Path,
    figures: &Path,
    runs: &[StudyRun],
    results: &Path,
) -> Result<Vec<PathBuf>, ReadmeError> {
    let text = std::fs::read_to_string(readme).map_err(err(readme))?;
    let (Some(b), Some(e)) = (text.find(BEGIN), text.find(END)) else {
        return Err(ReadmeError {
            path: readme.display().to_string(),
            why: format!("no section between \"{BEGIN}\" and \"{END}\""),
        });
    };
    let new = format!(
        "{}{}{}",
        &text[..b],
        section(runs, results),
        &text[e + END.len()..]
    );
    std::fs::write(readme, new).map_err(err(readme))?;
    std::fs::create_dir_all(figures).map_err(err(figures))?;
    let mut written = vec![readme.to_path_buf()];
    for f in shown(runs, results) {
        let dst = figures.join(&f.file);
        std::fs::copy(results.join(&f.file), &dst).map_err(err(&dst))?;
        written.push(dst);
    }
    Ok(written)
}
