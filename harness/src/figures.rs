//! PNG figures of a study with plotters: the paper's Fig. 3 (path in the north-east plane and
//! altitude), Fig. 4 (angles against the flat references, the planned angles and the bounds),
//! Fig. 5 (`tau'` and its per-step change against their bounds), the position error of every
//! controller over time (log scale), and the suite's scorecard. Every figure reads named
//! columns of the recorded [`Table`]s, so it works for any run.
//!
//! Conventions (issue "figures people can read"): each controller has its own colour and line
//! style everywhere ([`look`]); the reference is drawn last, dashed black, on top; bound lines
//! carry their names in the legend; the legend sits beside the plot, never on the data; tick
//! labels carry only the decimals the axis needs (no `-0.0`, no `0.00004` on a flat angle).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;

use fmi2_import::table::Table;

const DEG: f64 = 180.0 / std::f64::consts::PI;
const FONT_CANDIDATES: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];
/// Width of the legend strip to the right of each plot (px).
const LEGEND_WIDTH: u32 = 190;

/// One run to draw: its label, its controller (for its colour and line style) and its rows.
pub struct Trace<'a> {
    pub label: String,
    pub controller: String,
    pub table: &'a Table,
}

/// The bounds drawn on Fig. 4 and Fig. 5: the run's enforced ones and the printed Table 1
/// (rad, rad/s^2, rad/s^2 per step).
#[derive(Clone, Copy, Debug)]
pub struct PlotBounds {
    pub angle_att: f64,
    pub angle_tq: f64,
    pub taup: f64,
    pub dtaup: f64,
}

/// A figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("figures: {0}")]
pub struct FigureError(pub String);

fn err_s<E: std::fmt::Display>(e: E) -> FigureError {
    FigureError(e.to_string())
}

/// plotters' ab_glyph backend needs a registered TTF; it keeps it in its own registry.
fn ensure_font() -> Result<(), FigureError> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let mut candidates: Vec<PathBuf> = FONT_CANDIDATES.iter().map(PathBuf::from).collect();
        // matplotlib in the project's venv ships the same font.
        let lib = crate::package::workspace_root().join(".venv/lib");
        if let Ok(rd) = std::fs::read_dir(&lib) {
            for e in rd.flatten() {
                candidates.push(
                    e.path()
                        .join("site-packages/matplotlib/mpl-data/fonts/ttf/DejaVuSans.ttf"),
                );
            }
        }
        let path = candidates.iter().find(|p| p.is_file()).ok_or_else(|| {
            format!(
                "no TTF font found (looked for {} and matplotlib's in .venv); install fonts-dejavu-core",
                FONT_CANDIDATES.join(", ")
            )
        })?;
        let path = path.display().to_string();
        let bytes = std::fs::read(&path).map_err(|e| format!("{path}: {e}"))?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("{path} is not a usable font"))
    })
    .clone()
    .map_err(FigureError)
}

/// Registers the figures' font (for other drawings of the crate, such as the scorecard).
pub fn ensure_font_public() -> Result<(), FigureError> {
    ensure_font()
}

/// How a line is drawn: solid, or dashed with (dash, gap) in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dash {
    Solid,
    Dashed(u32, u32),
}

/// A controller's colour and line style, the same in every figure.
pub fn look(controller: &str, index: usize) -> (RGBColor, Dash) {
    match controller {
        "mpc" => (RGBColor(31, 119, 180), Dash::Solid),
        "mpc_dob" => (RGBColor(255, 127, 14), Dash::Dashed(12, 5)),
        "pid" => (RGBColor(44, 160, 44), Dash::Dashed(3, 4)),
        "lqr" => (RGBColor(214, 39, 40), Dash::Dashed(8, 3)),
        "se3" => (RGBColor(148, 103, 189), Dash::Dashed(16, 4)),
        _ => {
            const C: [RGBColor; 3] = [
                RGBColor(140, 86, 75),
                RGBColor(227, 119, 194),
                RGBColor(127, 127, 127),
            ];
            (C[index % C.len()], Dash::Dashed(5, 5))
        }
    }
}

/// One series of a plot.
pub struct Line {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub color: RGBColor,
    pub dash: Dash,
    pub width: u32,
}

/// A horizontal bound line, drawn at `+value` and `-value` when `symmetric`.
pub struct Bound {
    pub label: String,
    pub value: f64,
    pub symmetric: bool,
    pub color: RGBColor,
}

/// One panel: lines (drawn in order, so the reference goes last), bounds, points.
pub struct Plot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub lines: Vec<Line>,
    pub bounds: Vec<Bound>,
    pub points: Vec<(f64, f64)>,
    /// The y axis in decades (values below 1e-6 of the largest are drawn at that floor).
    pub log_y: bool,
    /// The frame, if not fitted to every line.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// The smallest y span of a fitted frame: a flat signal keeps a readable axis.
    pub min_span: f64,
}

impl Plot {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Plot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            lines: Vec::new(),
            bounds: Vec::new(),
            points: Vec::new(),
            log_y: false,
            x_range: None,
            y_range: None,
            min_span: 0.0,
        }
    }
}

fn range_of<'a>(series: impl IntoIterator<Item = &'a [f64]>) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in series {
        for v in s.iter().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
}

fn padded((lo, hi): (f64, f64), pad: f64, min_span: f64) -> (f64, f64) {
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo)).max(0.5 * min_span).max(1e-12);
    let half = half * (1.0 + 2.0 * pad);
    (mid - half, mid + half)
}

/// A tick label with the decimals that the axis span needs, and no `-0`.
pub fn tick(v: f64, span: f64) -> String {
    let decimals = if span > 0.0 && span.is_finite() {
        (2.0 - span.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        2
    };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// A tick label of a decade axis: the value `10^v` in short form.
fn decade_tick(v: f64) -> String {
    let x = 10f64.powf(v);
    if (v - v.round()).abs() < 1e-9 {
        format!("1e{}", v.round() as i32)
    } else {
        format!("{x:.1e}")
    }
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

fn draw_line<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    pts: Vec<(f64, f64)>,
    color: RGBColor,
    dash: Dash,
    width: u32,
) -> Result<(), FigureError> {
    let style = ShapeStyle::from(&color).stroke_width(width);
    match dash {
        Dash::Solid => chart
            .draw_series(LineSeries::new(pts, style))
            .map(|_| ())
            .map_err(err_s),
        Dash::Dashed(d, g) => chart
            .draw_series(DashedLineSeries::new(pts, d, g, style))
            .map(|_| ())
            .map_err(err_s),
    }
}

/// Draws `plot` into `area`: the chart on the left, its legend in a strip on the right.
pub fn draw(area: &Area, plot: &Plot) -> Result<(), FigureError> {
    let (w, _) = area.dim_in_pixel();
    let (chart_area, legend_area) = area.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
    let floor = |lines: &[Line]| {
        let top = range_of(lines.iter().map(|l| l.y.as_slice())).map_or(1.0, |r| r.1);
        (top * 1e-6).max(1e-12)
    };
    let log_floor = if plot.log_y { floor(&plot.lines) } else { 0.0 };
    let ty = |v: f64| {
        if plot.log_y {
            v.max(log_floor).log10()
        } else {
            v
        }
    };
    let xs: Vec<&[f64]> = plot.lines.iter().map(|l| l.x.as_slice()).collect();
    let px: Vec<f64> = plot.points.iter().map(|p| p.0).collect();
    let (x0, x1) = plot.x_range.unwrap_or_else(|| {
        range_of(xs.into_iter().chain([px.as_slice()])).map_or((0.0, 1.0), |r| padded(r, 0.01, 0.0))
    });
    let (y0, y1) = match plot.y_range {
        Some((a, b)) => (ty(a), ty(b)),
        None => {
            let mut ys: Vec<f64> = plot
                .lines
                .iter()
                .flat_map(|l| l.y.iter().map(|v| ty(*v)))
                .collect();
            for b in &plot.bounds {
                ys.push(ty(b.value));
                if b.symmetric {
                    ys.push(ty(-b.value));
                }
            }
            ys.extend(plot.points.iter().map(|p| ty(p.1)));
            range_of([ys.as_slice()]).map_or((-1.0, 1.0), |r| padded(r, 0.05, plot.min_span))
        }
    };
    let (xspan, yspan) = (x1 - x0, y1 - y0);
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(&plot.title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(38)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err_s)?;
    let log_y = plot.log_y;
    let y_fmt = move |v: &f64| {
        if log_y {
            decade_tick(*v)
        } else {
            tick(*v, yspan)
        }
    };
    chart
        .configure_mesh()
        .x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .x_label_formatter(&|v| tick(*v, xspan))
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err_s)?;
    for b in &plot.bounds {
        let values: &[f64] = if b.symmetric {
            &[b.value, -b.value]
        } else {
            std::slice::from_ref(&b.value)
        };
        for v in values {
            draw_line(
                &mut chart,
                vec![(x0, ty(*v)), (x1, ty(*v))],
                b.color,
                Dash::Dashed(4, 4),
                1,
            )?;
        }
    }
    for l in &plot.lines {
        let pts: Vec<(f64, f64)> =
            l.x.iter()
                .zip(&l.y)
                .filter(|(_, y)| y.is_finite())
                .map(|(x, y)| (*x, ty(*y)))
                .collect();
        draw_line(&mut chart, pts, l.color, l.dash, l.width)?;
    }
    if !plot.points.is_empty() {
        chart
            .draw_series(
                plot.points
                    .iter()
                    .map(|p| Circle::new((p.0, ty(p.1)), 5, BLACK.filled())),
            )
            .map_err(err_s)?;
    }
    // The legend, beside the chart: a sample of each line, then the bounds, then the points.
    let mut entries: Vec<(String, RGBColor, Dash, u32, bool)> = plot
        .lines
        .iter()
        .map(|l| (l.label.clone(), l.color, l.dash, l.width, false))
        .collect();
    entries.extend(
        plot.bounds
            .iter()
            .map(|b| (b.label.clone(), b.color, Dash::Dashed(4, 4), 1, false)),
    );
    if !plot.points.is_empty() {
        entries.push(("waypoints".into(), BLACK, Dash::Solid, 1, true));
    }
    let font = ("sans-serif", 13).into_font();
    for (i, (label, color, dash, width, point)) in entries.iter().enumerate() {
        let y = 40 + 22 * i as i32;
        let style = ShapeStyle::from(color).stroke_width(*width);
        if *point {
            legend_area
                .draw(&Circle::new((18, y), 4, color.filled()))
                .map_err(err_s)?;
        } else {
            match dash {
                Dash::Solid => legend_area.draw(&PathElement::new(vec![(4, y), (34, y)], style)),
                Dash::Dashed(d, g) => legend_area.draw(&plotters::element::DashedPathElement::new(
                    vec![(4, y), (34, y)],
                    *d,
                    *g,
                    style,
                )),
            }
            .map_err(err_s)?;
        }
        legend_area
            .draw(&Text::new(label.clone(), (40, y - 7), font.clone()))
            .map_err(err_s)?;
    }
    Ok(())
}

fn cols(t: &Table, names: &[&str]) -> Result<Vec<Vec<f64>>, FigureError> {
    names
        .iter()
        .map(|n| t.col(n).map_err(FigureError))
        .collect()
}

fn scaled(v: Vec<f64>, k: f64) -> Vec<f64> {
    v.into_iter().map(|x| x * k).collect()
}

fn save(root: &Area, out: &Path) -> Result<PathBuf, FigureError> {
    root.present().map_err(err_s)?;
    Ok(out.to_path_buf())
}

fn run_line(run: &Trace, i: usize, x: Vec<f64>, y: Vec<f64>) -> Line {
    let (color, dash) = look(&run.controller, i);
    Line {
        label: run.label.clone(),
        x,
        y,
        color,
        dash,
        width: 2,
    }
}

fn reference_line(x: Vec<f64>, y: Vec<f64>) -> Line {
    Line {
        label: "reference".into(),
        x,
        y,
        color: BLACK,
        dash: Dash::Dashed(7, 5),
        width: 2,
    }
}

/// Fig. 3: the path against the reference and the waypoints, north-east plane and altitude,
/// the frame fitted to the reference and `runs` (diverging runs go in a figure of their own).
pub fn path_figure(
    out: &Path,
    title: &str,
    runs: &[Trace],
    waypoints: &[[f64; 3]],
) -> Result<PathBuf, FigureError> {
    ensure_font()?;
    let first = runs
        .first()
        .ok_or_else(|| FigureError("no run to draw".into()))?;
    let root = BitMapBackend::new(out, (1600, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(err_s)?;
    let (left, right) = root.split_horizontally(800);
    let r = cols(first.table, &["x_ref", "y_ref", "z_ref", "time"])?;
    let mut ne = Plot::new(
        &format!("{title}: north-east plane"),
        "east y (m)",
        "north x (m)",
    );
    let mut alt = Plot::new(&format!("{title}: altitude"), "time (s)", "z (m)");
    for (i, run) in runs.iter().enumerate() {
        let c = cols(run.table, &["x", "y", "z", "time"])?;
        ne.lines.push(run_line(run, i, c[1].clone(), c[0].clone()));
        alt.lines.push(run_line(run, i, c[3].clone(), c[2].clone()));
    }
    ne.lines.push(reference_line(r[1].clone(), r[0].clone()));
    alt.lines.push(reference_line(r[3].clone(), r[2].clone()));
    ne.points = waypoints.iter().map(|w| (w[1], w[0])).collect();
    ne.min_span = 0.5;
    alt.min_span = 0.5;
    draw(&left, &ne)?;
    draw(&right, &alt)?;
    save(&root, out)
}

/// Fig. 4: phi, theta, psi against the flat references, phi*, theta* and the bounds (the run's
/// enforced ones and, where they differ, the printed Table 1).
pub fn attitude_figure(
    out: &Path,
    title: &str,
    run: &Trace,
    enforced: &PlotBounds,
    printed: &PlotBounds,
) -> Result<PathBuf, FigureError> {
    ensure_font()?;
    let root = BitMapBackend::new(out, (1800, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(err_s)?;
    let areas = root.split_evenly((1, 3));
    let t = run.table.col("time").map_err(FigureError)?;
    let axes = [
        ("phi", Some("phi_ref"), Some("phi_star")),
        ("theta", Some("theta_ref"), Some("theta_star")),
        ("psi", Some("psi_ref"), None),
    ];
    let gray = RGBColor(120, 120, 120);
    let red = RGBColor(200, 30, 30);
    for (area, (name, flat, star)) in areas.iter().zip(axes) {
        let mut p = Plot::new(&format!("{title}: {name}"), "time (s)", "deg");
        let (color, dash) = look(&run.controller, 0);
        p.lines.push(Line {
            label: format!("{name} measured"),
            x: t.clone(),
            y: scaled(run.table.col(name).map_err(FigureError)?, DEG),
            color,
            dash,
            width: 2,
        });
        if let Some(s) = star {
            p.lines.push(Line {
                label: format!("{name}* planned"),
                x: t.clone(),
                y: scaled(run.table.col(s).map_err(FigureError)?, DEG),
                color: RGBColor(44, 160, 44),
                dash: Dash::Dashed(3, 3),
                width: 2,
            });
        }
        if let Some(f) = flat {
            let y = scaled(run.table.col(f).map_err(FigureError)?, DEG);
            p.lines.push(Line {
                label: format!("{name} flat reference"),
                ..reference_line(t.clone(), y)
            });
        }
        if name != "psi" {
            p.bounds.push(Bound {
                label: format!("{name}* bound {:.1} deg", enforced.angle_att * DEG),
                value: enforced.angle_att * DEG,
                symmetric: true,
                color: red,
            });
            p.bounds.push(Bound {
                label: format!("{name} bound {:.1} deg (soft)", enforced.angle_tq * DEG),
                value: enforced.angle_tq * DEG,
                symmetric: true,
                color: gray,
            });
            if (printed.angle_att - enforced.angle_att).abs() > 1e-12 {
                p.bounds.push(Bound {
                    label: format!("{name}* bound, Table 1 {:.1} deg", printed.angle_att * DEG),
                    value: printed.angle_att * DEG,
                    symmetric: true,
                    color: RGBColor(230, 150, 150),
                });
            }
        }
        p.min_span = 1.0;
        draw(area, &p)?;
    }
    save(&root, out)
}

/// Fig. 5: the applied `tau'` (top) and its per-step change (bottom) against their bounds, the
/// run's enforced ones and the printed Table 1.
pub fn tau_prime_figure(
    out: &Path,
    title: &str,
    run: &Trace,
    enforced: &PlotBounds,
    printed: &PlotBounds,
) -> Result<PathBuf, FigureError> {
    ensure_font()?;
    let root = BitMapBackend::new(out, (1800, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(err_s)?;
    let areas = root.split_evenly((2, 3));
    let t = run.table.col("time").map_err(FigureError)?;
    let (color, dash) = look(&run.controller, 0);
    let red = RGBColor(200, 30, 30);
    let pale = RGBColor(230, 150, 150);
    for (i, axis) in ["phi", "theta", "psi"].into_iter().enumerate() {
        let name = format!("tau_prime_{axis}");
        let v = scaled(run.table.col(&name).map_err(FigureError)?, DEG);
        // The change against the value before: 0 before the first sample (at rest).
        let dv: Vec<f64> = v
            .iter()
            .enumerate()
            .map(|(k, x)| x - if k == 0 { 0.0 } else { v[k - 1] })
            .collect();
        let mut p = Plot::new(&format!("{title}: tau' {axis}"), "time (s)", "deg/s^2");
        p.lines.push(Line {
            label: format!("tau' {axis}"),
            x: t.clone(),
            y: v,
            color,
            dash,
            width: 2,
        });
        p.bounds.push(Bound {
            label: format!("bound {:.1} deg/s^2", enforced.taup * DEG),
            value: enforced.taup * DEG,
            symmetric: true,
            color: red,
        });
        p.min_span = 1.0;
        draw(&areas[i], &p)?;
        let mut q = Plot::new(
            &format!("{title}: change of tau' {axis} per step"),
            "time (s)",
            "deg/s^2 per step",
        );
        q.lines.push(Line {
            label: "per-step change".into(),
            x: t.clone(),
            y: dv,
            color,
            dash,
            width: 2,
        });
        q.bounds.push(Bound {
            label: format!("enforced {:.2}", enforced.dtaup * DEG),
            value: enforced.dtaup * DEG,
            symmetric: true,
            color: red,
        });
        if (printed.dtaup - enforced.dtaup).abs() > 1e-12 {
            q.bounds.push(Bound {
                label: format!("Table 1 {:.2}", printed.dtaup * DEG),
                value: printed.dtaup * DEG,
                symmetric: true,
                color: pale,
            });
        }
        q.min_span = 2.0 * printed.dtaup * DEG;
        draw(&areas[3 + i], &q)?;
    }
    save(&root, out)
}

/// The position error `|xi_ref - xi|` over time for every run, in one plot, on a log scale.
pub fn error_figure(out: &Path, title: &str, runs: &[Trace]) -> Result<PathBuf, FigureError> {
    ensure_font()?;
    let root = BitMapBackend::new(out, (1200, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(err_s)?;
    let mut p = Plot::new(
        &format!("{title}: position error"),
        "time (s)",
        "|xi_ref - xi| (m), log scale",
    );
    for (i, run) in runs.iter().enumerate() {
        let c = cols(
            run.table,
            &["time", "x", "y", "z", "x_ref", "y_ref", "z_ref"],
        )?;
        let e: Vec<f64> = (0..c[0].len())
            .map(|k| {
                ((c[4][k] - c[1][k]).powi(2)
                    + (c[5][k] - c[2][k]).powi(2)
                    + (c[6][k] - c[3][k]).powi(2))
                .sqrt()
            })
            .collect();
        p.lines.push(run_line(run, i, c[0].clone(), e));
    }
    p.log_y = true;
    draw(&root, &p)?;
    save(&root, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_carry_the_decimals_the_span_needs() {
        assert_eq!(tick(-0.00001, 0.1), "0.000");
        assert_eq!(tick(0.0, 2.0), "0.00");
        assert_eq!(tick(-1.5, 10.0), "-1.5");
        assert_eq!(tick(1234.0, 3000.0), "1234");
        assert_eq!(tick(0.0001234, 0.0005), "0.000123");
        assert!(!tick(-1e-9, 1.0).starts_with('-'));
    }

    #[test]
    fn every_controller_has_its_own_look() {
        let looks: Vec<_> = crate::study::CONTROLLERS
            .iter()
            .enumerate()
            .map(|(i, c)| look(c, i))
            .collect();
        for (i, a) in looks.iter().enumerate() {
            for b in &looks[i + 1..] {
                assert!(a.0 != b.0 && a.1 != b.1);
            }
        }
    }
}
