//! The suite's scorecard (docs/metrics.md, "Scorecard columns"): one row per scenario and
//! controller (the seeds of a Dryden scenario aggregated), printed as a table, written as CSV
//! and drawn as one PNG: scenarios down, controllers across, each cell coloured by its IAE
//! relative to the best controller of its row, with violations, failures, divergence and runs
//! that did not settle marked.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::study::{CONTROLLERS, StudyFailure, StudyRun};

/// One scenario and controller.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoreRow {
    pub scenario: String,
    /// The scenario's group (docs/scenarios.md).
    pub group: String,
    pub controller: String,
    pub tuning: String,
    /// Runs aggregated (the scenario's seeds).
    pub runs: usize,
    /// Mean IAE over the completed or diverged runs (m s); `None` if every run failed.
    pub iae: Option<f64>,
    /// Largest max error (m).
    pub max_err: Option<f64>,
    /// Largest error over the last 5 s (m).
    pub tail_err: Option<f64>,
    /// Every run settled (docs/metrics.md, "Settled").
    pub settled: bool,
    /// Samples breaking an enforced bound / a printed Table 1 bound, summed over the runs.
    pub violations: usize,
    pub violations_paper: usize,
    pub solver_failures: usize,
    /// `completed`, `diverged` (any run) or `error` (any run).
    pub status: String,
}

/// The rows, in the order of the runs (scenario, then controller).
pub fn rows(runs: &[StudyRun], failed: &[StudyFailure]) -> Vec<ScoreRow> {
    let group_of = |name: &str| {
        runs.iter()
            .map(|r| &r.spec)
            .chain(failed.iter().map(|f| &f.spec))
            .find(|s| s.scenario.name == name)
            .map(|s| s.scenario.group.clone())
            .unwrap_or_default()
    };
    let mut keys: Vec<(String, String, String)> = Vec::new();
    let key = |s: &crate::study::RunSpec| {
        (
            s.scenario.name.clone(),
            s.controller.clone(),
            s.tuning.clone(),
        )
    };
    for k in runs
        .iter()
        .map(|r| key(&r.spec))
        .chain(failed.iter().map(|f| key(&f.spec)))
    {
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .map(|(scenario, controller, tuning)| {
            let ok: Vec<&StudyRun> = runs
                .iter()
                .filter(|r| key(&r.spec) == (scenario.clone(), controller.clone(), tuning.clone()))
                .collect();
            let errors = failed
                .iter()
                .filter(|f| key(&f.spec) == (scenario.clone(), controller.clone(), tuning.clone()))
                .count();
            let n = ok.len();
            let max = |f: &dyn Fn(&StudyRun) -> f64| ok.iter().map(|r| f(r)).reduce(f64::max);
            let status = if errors > 0 {
                "error"
            } else if ok.iter().any(|r| r.diverged.is_some()) {
                "diverged"
            } else {
                "completed"
            };
            ScoreRow {
                runs: n + errors,
                iae: (n > 0).then(|| ok.iter().map(|r| r.metrics.iae).sum::<f64>() / n as f64),
                max_err: max(&|r| r.metrics.max_err),
                tail_err: max(&|r| r.tail_err),
                settled: errors == 0 && n > 0 && ok.iter().all(|r| r.settled()),
                violations: ok.iter().map(|r| r.metrics.violations).sum(),
                violations_paper: ok.iter().map(|r| r.metrics.violations_paper).sum(),
                solver_failures: ok.iter().map(|r| r.metrics.solver_failures).sum(),
                status: status.into(),
                group: group_of(&scenario),
                scenario,
                controller,
                tuning,
            }
        })
        .collect()
}

/// The best IAE of the row's scenario (over its controllers), for the relative colour.
fn best_of(rows: &[ScoreRow], scenario: &str) -> Option<f64> {
    rows.iter()
        .filter(|r| r.scenario == scenario)
        .filter_map(|r| r.iae)
        .reduce(f64::min)
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |x| figure(x, prec))
}

/// `x` with `prec` decimals, or with three significant digits where those decimals would show
/// fewer than two of them (an IAE of 1.4e-5 is not "0.0000").
pub fn figure(x: f64, prec: usize) -> String {
    let prec_i = i32::try_from(prec).unwrap_or(i32::MAX);
    if x != 0.0 && x.is_finite() && x.abs() < 10f64.powi(1 - prec_i) {
        format!("{x:.2e}")
    } else {
        format!("{x:.prec$}")
    }
}

/// The scorecard as a text table.
pub fn table(rows: &[ScoreRow]) -> String {
    let w = rows
        .iter()
        .map(|r| r.scenario.len())
        .max()
        .unwrap_or(8)
        .max(8);
    let mut s = format!(
        "{:<w$} {:<8} {:<8} {:>4} {:>9} {:>7} {:>9} {:>9} {:>7} {:>5} {:>6} {:>4}  {}\n",
        "scenario",
        "ctrl",
        "tuning",
        "runs",
        "IAE",
        "x best",
        "max err",
        "tail err",
        "settled",
        "viol",
        "v.pap",
        "fail",
        "status"
    );
    for r in rows {
        let rel = match (r.iae, best_of(rows, &r.scenario)) {
            (Some(i), Some(b)) if b > 0.0 => format!("{:.2}", i / b),
            _ => "-".into(),
        };
        s.push_str(&format!(
            "{:<w$} {:<8} {:<8} {:>4} {:>9} {:>7} {:>9} {:>9} {:>7} {:>5} {:>6} {:>4}  {}\n",
            r.scenario,
            r.controller,
            r.tuning,
            r.runs,
            opt(r.iae, 4),
            rel,
            opt(r.max_err, 4),
            opt(r.tail_err, 4),
            if r.settled { "yes" } else { "no" },
            r.violations,
            r.violations_paper,
            r.solver_failures,
            r.status
        ));
    }
    s.push_str("\nper controller: scenarios flown clean (completed, settled, no enforced violation, no failed solve); mean IAE over the perturbation and wind scenarios\n");
    for c in summary(rows) {
        s.push_str(&format!(
            "  {:<16} clean {:>2}/{:<2}  mean IAE {} over {}\n",
            c.column,
            c.clean,
            c.cases,
            opt(c.mean_iae, 4),
            c.mean_cases
        ));
    }
    s
}

impl ScoreRow {
    /// Completed, settled, no enforced violation, no failed solve (docs/metrics.md, "Scorecard").
    pub fn clean(&self) -> bool {
        self.status == "completed"
            && self.settled
            && self.violations == 0
            && self.solver_failures == 0
    }

    /// The controller's column label: its name, with the tuning unless it is `default`.
    pub fn column(&self) -> String {
        if self.tuning == "default" {
            self.controller.clone()
        } else {
            format!("{} ({})", self.controller, self.tuning)
        }
    }
}

/// The groups whose mean IAE the summary compares (issue: "the perturbation and wind cases").
pub const SUMMARY_GROUPS: [&str; 2] = ["perturbation", "wind"];

/// One controller over the whole suite.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub column: String,
    /// Scenarios flown clean ([`ScoreRow::clean`]) of those flown.
    pub clean: usize,
    pub cases: usize,
    /// Mean IAE over the scenarios of [`SUMMARY_GROUPS`] (`None` if one of them has no IAE).
    pub mean_iae: Option<f64>,
    pub mean_cases: usize,
}

/// Per controller column, in the order of the rows.
pub fn summary(rows: &[ScoreRow]) -> Vec<Summary> {
    let mut cols: Vec<String> = Vec::new();
    for r in rows {
        if !cols.contains(&r.column()) {
            cols.push(r.column());
        }
    }
    cols.into_iter()
        .map(|column| {
            let mine: Vec<&ScoreRow> = rows.iter().filter(|r| r.column() == column).collect();
            let pw: Vec<&ScoreRow> = mine
                .iter()
                .copied()
                .filter(|r| SUMMARY_GROUPS.contains(&r.group.as_str()))
                .collect();
            let iaes: Option<Vec<f64>> = pw.iter().map(|r| r.iae).collect();
            Summary {
                clean: mine.iter().filter(|r| r.clean()).count(),
                cases: mine.len(),
                mean_iae: iaes
                    .filter(|v| !v.is_empty())
                    .map(|v| v.iter().sum::<f64>() / v.len() as f64),
                mean_cases: pw.len(),
                column,
            }
        })
        .collect()
}

/// The scorecard as Markdown: scenarios down, controllers across, each cell the mean IAE with
/// its marks (V: enforced violations, F: failed solves, "not settled", diverged, error); then
/// the summary per controller.
pub fn markdown(rows: &[ScoreRow]) -> String {
    let sums = summary(rows);
    let mut scenarios: Vec<(&str, &str)> = Vec::new();
    for r in rows {
        if !scenarios.iter().any(|(s, _)| *s == r.scenario) {
            scenarios.push((&r.scenario, &r.group));
        }
    }
    let mut s = String::from("| scenario | group |");
    for c in &sums {
        s.push_str(&format!(" {} |", c.column));
    }
    s.push_str("\n|---|---|");
    s.push_str(&"---|".repeat(sums.len()));
    s.push('\n');
    for (sc, group) in scenarios {
        s.push_str(&format!("| {sc} | {group} |"));
        let best = best_of(rows, sc);
        for c in &sums {
            let cell = match rows
                .iter()
                .find(|r| r.scenario == sc && r.column() == c.column)
            {
                None => String::new(),
                Some(r) => {
                    let mut t = match r.status.as_str() {
                        "error" => "error".to_string(),
                        "diverged" => format!("diverged ({})", opt(r.iae, 3)),
                        _ => opt(r.iae, 4),
                    };
                    if r.iae.is_some() && r.iae == best && r.status == "completed" {
                        t = format!("**{t}**");
                    }
                    if r.violations > 0 {
                        t.push_str(&format!(" V{}", r.violations));
                    }
                    if r.solver_failures > 0 {
                        t.push_str(&format!(" F{}", r.solver_failures));
                    }
                    if !r.settled && r.status == "completed" {
                        t.push_str(" not settled");
                    }
                    t
                }
            };
            s.push_str(&format!(" {cell} |"));
        }
        s.push('\n');
    }
    s.push_str("| **clean** (completed, settled, no V, no F) | |");
    for c in &sums {
        s.push_str(&format!(" {}/{} |", c.clean, c.cases));
    }
    s.push_str(&format!(
        "\n| **mean IAE**, {} cases | |",
        SUMMARY_GROUPS.join(" and ")
    ));
    for c in &sums {
        s.push_str(&format!(" {} ({}) |", opt(c.mean_iae, 4), c.mean_cases));
    }
    s.push('\n');
    s
}

/// What [`write`] could not do.
#[derive(Debug, thiserror::Error)]
pub enum ScorecardError {
    #[error("scorecard: {path}: {why}")]
    Io { path: String, why: String },
    #[error("scorecard: {0}")]
    Draw(String),
}

fn draw_err<E: std::fmt::Display>(e: E) -> ScorecardError {
    ScorecardError::Draw(e.to_string())
}

/// The colour of a cell: green at the row's best IAE, through yellow, to red at 10x and more.
fn cell_colour(ratio: f64) -> RGBColor {
    let f = (ratio.max(1.0).log10()).clamp(0.0, 1.0);
    let (r, g) = if f < 0.5 {
        (60.0 + 390.0 * f, 180.0)
    } else {
        (255.0, 180.0 - 260.0 * (f - 0.5))
    };
    RGBColor(r.min(255.0) as u8, g.max(60.0) as u8, 80)
}

/// Writes `scorecard.csv` and `scorecard.png` into `dir`.
pub fn write(dir: &Path, rows: &[ScoreRow]) -> Result<Vec<PathBuf>, ScorecardError> {
    let csv_path = dir.join("scorecard.csv");
    let io = |p: &Path| {
        let p = p.display().to_string();
        move |e: std::io::Error| ScorecardError::Io {
            path: p.clone(),
            why: e.to_string(),
        }
    };
    let mut text = String::from(
        "scenario,controller,tuning,runs,iae,iae_over_best,max_err,tail_err,settled,violations,violations_paper,solver_failures,status\n",
    );
    for r in rows {
        let rel = match (r.iae, best_of(rows, &r.scenario)) {
            (Some(i), Some(b)) if b > 0.0 => (i / b).to_string(),
            _ => String::new(),
        };
        let o = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
        text.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.scenario,
            r.controller,
            r.tuning,
            r.runs,
            o(r.iae),
            rel,
            o(r.max_err),
            o(r.tail_err),
            r.settled,
            r.violations,
            r.violations_paper,
            r.solver_failures,
            r.status
        ));
    }
    std::fs::write(&csv_path, text).map_err(io(&csv_path))?;
    let md = dir.join("scorecard.md");
    std::fs::write(&md, markdown(rows)).map_err(io(&md))?;
    let png = dir.join("scorecard.png");
    draw(&png, rows)?;
    Ok(vec![csv_path, md, png])
}

fn draw(out: &Path, rows: &[ScoreRow]) -> Result<(), ScorecardError> {
    crate::figures::ensure_font_public().map_err(draw_err)?;
    let mut scenarios: Vec<&str> = Vec::new();
    let mut controllers: Vec<String> = Vec::new();
    for r in rows {
        if !scenarios.contains(&r.scenario.as_str()) {
            scenarios.push(&r.scenario);
        }
        let c = if r.tuning == "default" {
            r.controller.clone()
        } else {
            format!("{} ({})", r.controller, r.tuning)
        };
        if !controllers.contains(&c) {
            controllers.push(c);
        }
    }
    // The study's order of controllers, then any others.
    controllers.sort_by_key(|c| {
        CONTROLLERS
            .iter()
            .position(|k| k == c)
            .unwrap_or(CONTROLLERS.len())
    });
    let (label_w, cell_w, cell_h, top, bottom) = (190i32, 150i32, 46i32, 70i32, 110i32);
    let width = (label_w + cell_w * controllers.len() as i32 + 20) as u32;
    let height = (top + cell_h * scenarios.len() as i32 + bottom) as u32;
    let root = BitMapBackend::new(out, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let font = |size| ("sans-serif", size).into_font();
    root.draw(&Text::new(
        "Scorecard: mean IAE per scenario and controller, coloured by IAE / best of the row",
        (10, 10),
        font(18),
    ))
    .map_err(draw_err)?;
    for (j, c) in controllers.iter().enumerate() {
        root.draw(&Text::new(
            c.clone(),
            (label_w + cell_w * j as i32 + 10, top - 24),
            font(15),
        ))
        .map_err(draw_err)?;
    }
    for (i, sc) in scenarios.iter().enumerate() {
        let y = top + cell_h * i as i32;
        root.draw(&Text::new(
            sc.to_string(),
            (10, y + cell_h / 2 - 8),
            font(14),
        ))
        .map_err(draw_err)?;
        let best = best_of(rows, sc);
        for (j, c) in controllers.iter().enumerate() {
            let x = label_w + cell_w * j as i32;
            let r = rows.iter().find(|r| {
                r.scenario == **sc
                    && (if r.tuning == "default" {
                        r.controller.clone()
                    } else {
                        format!("{} ({})", r.controller, r.tuning)
                    }) == *c
            });
            let rect = [(x + 2, y + 2), (x + cell_w - 2, y + cell_h - 2)];
            let Some(r) = r else {
                root.draw(&Rectangle::new(rect, RGBColor(240, 240, 240).filled()))
                    .map_err(draw_err)?;
                continue;
            };
            let fill = match (r.status.as_str(), r.iae, best) {
                ("error", _, _) => RGBColor(90, 90, 90),
                ("diverged", _, _) => RGBColor(150, 20, 20),
                (_, Some(i), Some(b)) if b > 0.0 => cell_colour(i / b),
                _ => RGBColor(200, 200, 200),
            };
            root.draw(&Rectangle::new(rect, fill.filled()))
                .map_err(draw_err)?;
            let main = match r.status.as_str() {
                "error" => "ERROR".to_string(),
                "diverged" => "DIVERGED".to_string(),
                _ => r.iae.map_or("-".into(), |v| format!("{v:.3e}")),
            };
            let text_colour = if matches!(r.status.as_str(), "error" | "diverged") {
                WHITE
            } else {
                BLACK
            };
            root.draw(&Text::new(
                main,
                (x + 8, y + 6),
                font(14).color(&text_colour),
            ))
            .map_err(draw_err)?;
            let mut marks = Vec::new();
            if r.violations > 0 {
                marks.push(format!("V{}", r.violations));
            }
            if r.solver_failures > 0 {
                marks.push(format!("F{}", r.solver_failures));
            }
            if !r.settled && r.status == "completed" {
                marks.push("not settled".into());
            }
            if !marks.is_empty() {
                root.draw(&Text::new(
                    marks.join(" "),
                    (x + 8, y + 25),
                    font(13).color(&text_colour),
                ))
                .map_err(draw_err)?;
            }
        }
    }
    let y = top + cell_h * scenarios.len() as i32 + 14;
    let legend = [
        "Green: the best IAE of its row; yellow about 3x; red 10x or more. Dark red: diverged; grey: error.",
        "V n: n samples broke an enforced bound;  F n: n failed solves;  not settled: the error exceeded",
        "2 cm in the last 5 s of the run (docs/metrics.md). Dryden rows are the mean over their seeds.",
    ];
    for (k, l) in legend.iter().enumerate() {
        root.draw(&Text::new(l.to_string(), (10, y + 20 * k as i32), font(13)))
            .map_err(draw_err)?;
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::figure;

    /// Decimals while they show two significant digits, three significant digits below.
    #[test]
    fn figure_keeps_small_values_readable() {
        assert_eq!(figure(0.0224, 4), "0.0224");
        assert_eq!(figure(0.0018, 4), "0.0018");
        assert_eq!(figure(0.00059, 4), "5.90e-4");
        assert_eq!(figure(1.4287e-5, 4), "1.43e-5");
        assert_eq!(figure(-2.0e-6, 4), "-2.00e-6");
        assert_eq!(figure(0.0, 4), "0.0000");
        assert_eq!(figure(34.2855, 4), "34.2855");
        assert_eq!(figure(f64::NAN, 4), "NaN");
    }
}
