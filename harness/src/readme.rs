//! The README's results section, written by the main command from the study it just ran
//! (`cargo run --release -p harness -- --update-readme`): the table of the paper's study and a
//! thumbnail of each figure with one line on what it shows. The figures it shows are copied
//! into `docs/figures/`, so the README renders from a clone.

use std::path::{Path, PathBuf};

use crate::scorecard::{ScoreRow, figure, markdown};
use crate::study::{PAPER_IAE, PAPER_STEP_TIME, StudyRun};

/// The markers around a generated section of README.md: `name` and the command that writes it.
pub fn begin(name: &str, command: &str) -> String {
    format!("<!-- BEGIN generated: {name} ({command}) -->")
}
pub fn end(name: &str) -> String {
    format!("<!-- END generated: {name} -->")
}

/// The main command's section: its name and the command that writes it.
pub const RESULTS: (&str, &str) = (
    "results",
    "cargo run --release -p harness -- --update-readme",
);
/// The suite's section.
pub const SUITE: (&str, &str) = (
    "suite",
    "cargo run --release -p harness -- study --suite --update-readme",
);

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
            format!(
                "Scenario {n}: the runs that went more than 1 m off (the `paper` tuning), in a frame of their own"
            ),
        );
        push(
            format!("error_{sc}.png"),
            format!("Scenario {n}: the position error of every run over time, log scale"),
        );
        push(
            format!("fig4_attitude_{sc}_mpc_dob_default.png"),
            format!(
                "Scenario {n}, paper Fig. 4, `mpc_dob`: the angles against the flat references and the planned angles, with the bounds named"
            ),
        );
        push(
            format!("fig5_tau_prime_{sc}_mpc_dob_default.png"),
            format!(
                "Scenario {n}, paper Fig. 5, `mpc_dob`: `tau'` and its per-step change against their bounds (enforced, and Table 1 where it differs)"
            ),
        );
    }
    let _ = runs;
    out
}

/// The generated section: the study's table and the figure thumbnails (paths relative to the
/// repository root).
pub fn section(runs: &[StudyRun], results: &Path) -> String {
    let mut s = format!("{}\n", begin(RESULTS.0, RESULTS.1));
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
            "| {} | {} | {} | {} | {} | {} | {} / {} | {} | {} |\n",
            r.spec
                .scenario
                .paper
                .map_or(r.spec.scenario_label(), |n| n.to_string()),
            r.spec.controller,
            r.spec.tuning,
            figure(m.iae, 4),
            figure(m.rmse, 4),
            figure(m.max_err, 4),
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
    s.push_str(&end(RESULTS.0));
    s
}

/// The suite's section: the scorecard as Markdown, its PNG and the wall time of the run.
pub fn suite_section(rows: &[ScoreRow], wall_s: f64, workers: usize) -> String {
    let runs: usize = rows.iter().map(|r| r.runs).sum();
    let scenarios = rows
        .iter()
        .map(|r| &r.scenario)
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    format!(
        "{}\n\n`harness study --suite`: {scenarios} scenarios, {runs} runs through the FMUs, \
         {wall_s:.0} s wall time with {workers} worker threads. Each cell: the mean IAE (m s, over \
         the scenario's duration; the paper's 10 s window for its own scenarios), bold the best \
         of the row; V: samples breaking an enforced bound, F: failed solves, \"not settled\": \
         the error over the last 5 s exceeded 2 cm (docs/metrics.md, \"Scorecard\").\n\n{}\n\
         <a href=\"docs/figures/scorecard.png\"><img src=\"docs/figures/scorecard.png\" \
         width=\"720\"></a>\n\n{}",
        begin(SUITE.0, SUITE.1),
        markdown(rows),
        end(SUITE.0)
    )
}

/// Replaces the section `name` of `readme` (between its markers) with `section`.
fn replace_section(readme: &Path, name: &str, section: &str) -> Result<(), ReadmeError> {
    let text = std::fs::read_to_string(readme).map_err(err(readme))?;
    let b_mark = format!("<!-- BEGIN generated: {name} ");
    let e_mark = end(name);
    let fail = |why: String| ReadmeError {
        path: readme.display().to_string(),
        why,
    };
    let (Some(b), Some(e)) = (text.find(&b_mark), text.find(&e_mark)) else {
        return Err(fail(format!(
            "no section between \"{b_mark}...\" and \"{e_mark}\""
        )));
    };
    if e < b {
        return Err(fail(format!("\"{e_mark}\" comes before its BEGIN marker")));
    }
    let new = format!("{}{}{}", &text[..b], section, &text[e + e_mark.len()..]);
    std::fs::write(readme, new).map_err(err(readme))
}

/// Rewrites the suite's section and copies `scorecard.png` from `dir` into `figures`.
pub fn update_suite(
    readme: &Path,
    figures: &Path,
    rows: &[ScoreRow],
    (wall_s, workers): (f64, usize),
    dir: &Path,
) -> Result<Vec<PathBuf>, ReadmeError> {
    replace_section(readme, SUITE.0, &suite_section(rows, wall_s, workers))?;
    std::fs::create_dir_all(figures).map_err(err(figures))?;
    let dst = figures.join("scorecard.png");
    std::fs::copy(dir.join("scorecard.png"), &dst).map_err(err(&dst))?;
    Ok(vec![readme.to_path_buf(), dst])
}

/// Rewrites the section of `readme` between the markers and copies the figures it shows from
/// `results` into `figures`. Returns the files written.
pub fn update(
    readme: &Path,
    figures: &Path,
    runs: &[StudyRun],
    results: &Path,
) -> Result<Vec<PathBuf>, ReadmeError> {
    replace_section(readme, RESULTS.0, &section(runs, results))?;
    std::fs::create_dir_all(figures).map_err(err(figures))?;
    let mut written = vec![readme.to_path_buf()];
    for f in shown(runs, results) {
        let dst = figures.join(&f.file);
        std::fs::copy(results.join(&f.file), &dst).map_err(err(&dst))?;
        written.push(dst);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_section_is_replaced_between_its_markers_only() {
        let dir = tempfile::tempdir().unwrap();
        let readme = dir.path().join("README.md");
        let text = format!(
            "intro\n{}\nold results\n{}\nmiddle\n{}\nold suite\n{}\nend\n",
            begin(RESULTS.0, RESULTS.1),
            end(RESULTS.0),
            begin(SUITE.0, SUITE.1),
            end(SUITE.0)
        );
        std::fs::write(&readme, &text).unwrap();
        let new = format!("{}\nnew suite\n{}", begin(SUITE.0, SUITE.1), end(SUITE.0));
        replace_section(&readme, SUITE.0, &new).unwrap();
        let got = std::fs::read_to_string(&readme).unwrap();
        assert_eq!(got, text.replace("old suite", "new suite"));
        // Replacing again gives the same file: the markers survive.
        replace_section(&readme, SUITE.0, &new).unwrap();
        assert_eq!(std::fs::read_to_string(&readme).unwrap(), got);
        std::fs::write(&readme, "no markers\n").unwrap();
        let e = replace_section(&readme, RESULTS.0, "x").unwrap_err();
        assert!(e.to_string().contains("no section"), "{e}");
    }
}
