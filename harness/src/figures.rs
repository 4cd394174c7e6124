//! PNG figures of a study with plotters: the paper's Fig. 3 (path in the north-east plane and
//! altitude), Fig. 4 (angles against the flat references, the planned angles and the bounds),
//! Fig. 5 (`tau'` against its bounds), and the position error of every controller over time.
//! Every figure reads named columns of the recorded [`Table`]s, so it works for any run.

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

/// One run to draw: its label and its recording.
pub struct Trace<'a> {
    pub label: String,
    pub table: &'a Table,
}

/// Bounds drawn as dashed lines (rad, rad/s^2).
#[derive(Clone, Copy, Debug)]
pub struct PlotBounds {
    pub angle_att: f64,
    pub angle_tq: f64,
    pub taup: f64,
}

/// plotters' ab_glyph backend needs a registered TTF; it keeps it in its own registry.
fn ensure_font() -> Result<(), String> {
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
                "figures: no TTF font found (looked for {} and matplotlib's in .venv); install fonts-dejavu-core",
                FONT_CANDIDATES.join(", ")
            )
        })?;
        let path = path.display().to_string();
        let bytes = std::fs::read(&path).map_err(|e| format!("figures: {path}: {e}"))?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("figures: {path} is not a usable font"))
    })
    .clone()
}

fn palette(i: usize) -> RGBColor {
    const C: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    C[i % C.len()]
}

fn range_of<'a>(series: impl IntoIterator<Item = &'a [f64]>, pad: f64) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in series {
        for v in s.iter().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let span = (hi - lo).max(1e-9);
    (lo - pad * span, hi + pad * span)
}

/// One drawn series: label, x, y, colour, dashed.
type Series = (String, Vec<f64>, Vec<f64>, RGBColor, bool);

type Fig<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

fn err_s<E: std::fmt::Display>(e: E) -> String {
    format!("figures: {e}")
}

/// Draws one panel: several (x, y) series, optional dashed horizontal bound lines.
#[allow(clippy::too_many_arguments)]
fn panel(
    area: &Fig,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    hlines: &[f64],
    points: &[(f64, f64)],
) -> Result<(), String> {
    let xs: Vec<&[f64]> = series.iter().map(|s| s.1.as_slice()).collect();
    let mut ys: Vec<&[f64]> = series.iter().map(|s| s.2.as_slice()).collect();
    ys.push(hlines);
    let px: Vec<f64> = points.iter().map(|p| p.0).collect();
    let py: Vec<f64> = points.iter().map(|p| p.1).collect();
    let (x0, x1) = range_of(xs.into_iter().chain([px.as_slice()]), 0.02);
    let (y0, y1) = range_of(ys.into_iter().chain([py.as_slice()]), 0.08);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err_s)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(err_s)?;
    for (label, x, y, color, dashed) in series {
        let pts = x
            .iter()
            .zip(y)
            .map(|(a, b)| (*a, *b))
            .filter(|p| p.1.is_finite());
        let style = ShapeStyle::from(color).stroke_width(2);
        let anno = if *dashed {
            chart
                .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                .map_err(err_s)?
        } else {
            chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(err_s)?
        };
        let c = *color;
        anno.label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    for h in hlines {
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, *h), (x1, *h)],
                4,
                4,
                ShapeStyle::from(&BLACK.mix(0.5)).stroke_width(1),
            ))
            .map_err(err_s)?;
    }
    if !points.is_empty() {
        chart
            .draw_series(points.iter().map(|p| Circle::new(*p, 5, BLACK.filled())))
            .map_err(err_s)?
            .label("waypoints")
            .legend(|(x, y)| Circle::new((x + 9, y), 4, BLACK.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(err_s)?;
    Ok(())
}

fn cols(t: &Table, names: &[&str]) -> Result<Vec<Vec<f64>>, String> {
    names.iter().map(|n| t.col(n)).collect()
}

fn scaled(v: Vec<f64>, k: f64) -> Vec<f64> {
    v.into_iter().map(|x| x * k).collect()
}

/// Fig. 3: the path against the reference and the waypoints, north-east plane and altitude.
pub fn path_figure(
    out: &Path,
    title: &str,
    runs: &[Trace],
    waypoints: &[[f64; 3]],
) -> Result<PathBuf, String> {
    ensure_font()?;
    let first = runs.first().ok_or("figures: no run to draw")?;
    let root = BitMapBackend::new(out, (1400, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err_s)?;
    let (left, right) = root.split_horizontally(700);
    let r = cols(first.table, &["x_ref", "y_ref", "z_ref", "time"])?;
    let mut ne = vec![(
        "reference".to_string(),
        r[1].clone(),
        r[0].clone(),
        BLACK,
        true,
    )];
    let mut alt = vec![(
        "reference".to_string(),
        r[3].clone(),
        r[2].clone(),
        RGBColor(0, 0, 0),
        true,
    )];
    for (i, run) in runs.iter().enumerate() {
        let c = cols(run.table, &["x", "y", "z", "time"])?;
        ne.push((
            run.label.clone(),
            c[1].clone(),
            c[0].clone(),
            palette(i),
            false,
        ));
        alt.push((
            run.label.clone(),
            c[3].clone(),
            c[2].clone(),
            palette(i),
            false,
        ));
    }
    let wp_ne: Vec<(f64, f64)> = waypoints.iter().map(|w| (w[1], w[0])).collect();
    panel(
        &left,
        &format!("{title}: north-east plane"),
        "east y (m)",
        "north x (m)",
        &ne,
        &[],
        &wp_ne,
    )?;
    panel(
        &right,
        &format!("{title}: altitude"),
        "time (s)",
        "z (m)",
        &alt,
        &[],
        &[],
    )?;
    root.present().map_err(err_s)?;
    Ok(out.to_path_buf())
}

/// Fig. 4: phi, theta, psi against the flat references, phi*, theta* and the bounds.
pub fn attitude_figure(
    out: &Path,
    title: &str,
    run: &Trace,
    b: &PlotBounds,
) -> Result<PathBuf, String> {
    ensure_font()?;
    let root = BitMapBackend::new(out, (1500, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(err_s)?;
    let areas = root.split_evenly((1, 3));
    let t = run.table.col("time")?;
    let axes = [
        ("phi", Some("phi_ref"), Some("phi_star")),
        ("theta", Some("theta_ref"), Some("theta_star")),
        ("psi", Some("psi_ref"), None),
    ];
    for (area, (name, flat, star)) in areas.iter().zip(axes) {
        let mut series = vec![(
            format!("{name} measured"),
            t.clone(),
            scaled(run.table.col(name)?, DEG),
            palette(0),
            false,
        )];
        if let Some(f) = flat {
            series.push((
                format!("{name} flat ref"),
                t.clone(),
                scaled(run.table.col(f)?, DEG),
                BLACK,
                true,
            ));
        }
        if let Some(s) = star {
            series.push((
                format!("{name}*"),
                t.clone(),
                scaled(run.table.col(s)?, DEG),
                palette(1),
                false,
            ));
        }
        let hl: Vec<f64> = if name == "psi" {
            vec![]
        } else {
            vec![
                b.angle_att * DEG,
                -b.angle_att * DEG,
                b.angle_tq * DEG,
                -b.angle_tq * DEG,
            ]
        };
        panel(
            area,
            &format!("{title}: {name}"),
            "time (s)",
            "deg",
            &series,
            &hl,
            &[],
        )?;
    }
    root.present().map_err(err_s)?;
    Ok(out.to_path_buf())
}

/// Fig. 5: the applied `tau'` against its bounds.
pub fn tau_prime_figure(
    out: &Path,
    title: &str,
    run: &Trace,
    b: &PlotBounds,
) -> Result<PathBuf, String> {
    ensure_font()?;
    let root = BitMapBackend::new(out, (1500, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(err_s)?;
    let areas = root.split_evenly((1, 3));
    let t = run.table.col("time")?;
    for (i, (area, name)) in areas
        .iter()
        .zip(["tau_prime_phi", "tau_prime_theta", "tau_prime_psi"])
        .enumerate()
    {
        let series = vec![(
            name.to_string(),
            t.clone(),
            scaled(run.table.col(name)?, DEG),
            palette(i),
            false,
        )];
        panel(
            area,
            &format!("{title}: {name}"),
            "time (s)",
            "deg/s^2",
            &series,
            &[b.taup * DEG, -b.taup * DEG],
            &[],
        )?;
    }
    root.present().map_err(err_s)?;
    Ok(out.to_path_buf())
}

/// The position error `|xi_ref - xi|` over time for every run, in one plot.
pub fn error_figure(out: &Path, title: &str, runs: &[Trace]) -> Result<PathBuf, String> {
    ensure_font()?;
    let root = BitMapBackend::new(out, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err_s)?;
    let mut series = Vec::new();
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
        series.push((run.label.clone(), c[0].clone(), e, palette(i), false));
    }
    panel(
        &root,
        &format!("{title}: position error"),
        "time (s)",
        "|xi_ref - xi| (m)",
        &series,
        &[],
        &[],
    )?;
    root.present().map_err(err_s)?;
    Ok(out.to_path_buf())
}
