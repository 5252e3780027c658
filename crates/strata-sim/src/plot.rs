//! Figures (PNG and SVG, plotters) in the layout of the paper's Figs. 4–6 (Section V-A):
//!
//! - `fig4_energies`: kinetic, potential (Σ V_i), tank (Σ E_i + E_g) and total energy,
//!   one panel per controller, intervals where the total rises shaded;
//! - `fig5_errors`: `‖x_i − x_i^d‖` per level, the controllers overlaid;
//! - `fig6_level_energies`: the level energies `S_i` (rows: levels, columns:
//!   controllers), intervals where `S_i` rises shaded, local tank energies shown;
//!
//! and in the layout of the experiment's Figs. 7–8 (Section V-B):
//!
//! - `fig7_level_potentials`: the level potentials `V_i` (at `x̂_i` for tank levels) and
//!   the total energy, the controllers overlaid;
//! - `fig8_deviations`: `‖x̂_i − x_i‖` for the levels ≥ 2 and the task error of the
//!   lowest level in its original coordinates, the controllers overlaid.
//!
//! Figs. 7–8 shade the step periods: [`STEP_WINDOW`] seconds after each set-point time.
//!
//! Text is drawn with an embedded DejaVu Sans (no system fonts needed); PNG files are
//! encoded from the bitmap buffer by the `png` crate.

use crate::scenario::{controller_name, LevelDef, Scenario, TaskKind};
use crate::sim::Run;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;
use strata_control::{ControllerKind, Stiffness};

/// Most points drawn per series (longer series are strided).
const MAX_POINTS: usize = 2000;
const FONT: &str = "sans-serif";

static FONT_INIT: Once = Once::new();

fn register_font() {
    FONT_INIT.call_once(|| {
        // The embedded font is valid; a failure would only lose PNG text.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Errors of drawing or writing a figure, with their cause.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A figure file could not be created.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("PNG: {0}")]
    Png(#[from] png::EncodingError),
    /// The drawing backend failed (bitmap or SVG).
    #[error("drawing: {0}")]
    Draw(Box<dyn std::error::Error + Send + Sync>),
}

type PlotResult<T = ()> = Result<T, PlotError>;

/// A backend error that can be kept as the cause.
trait BackendError: std::error::Error + Send + Sync + 'static {}
impl<E: std::error::Error + Send + Sync + 'static> BackendError for E {}

fn err<E: BackendError>(e: DrawingAreaErrorKind<E>) -> PlotError {
    PlotError::Draw(Box::new(e))
}

fn controller_color(kind: ControllerKind) -> RGBColor {
    match kind {
        ControllerKind::Classical => RGBColor(214, 39, 40),
        ControllerKind::LocalTanks => RGBColor(31, 119, 180),
        ControllerKind::GlobalTank => RGBColor(44, 160, 44),
    }
}

fn controller_title(kind: ControllerKind) -> &'static str {
    match kind {
        ControllerKind::Classical => "classical (no tank)",
        ControllerKind::LocalTanks => "local energy tanks",
        ControllerKind::GlobalTank => "global energy tank",
    }
}

const SHADE: RGBColor = RGBColor(255, 200, 120);
const KINETIC: RGBColor = RGBColor(255, 127, 14);
const POTENTIAL: RGBColor = RGBColor(31, 119, 180);
const TANK: RGBColor = RGBColor(44, 160, 44);
const TOTAL: RGBColor = RGBColor(0, 0, 0);

fn series(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    let stride = t.len().div_ceil(MAX_POINTS).max(1);
    let mut v: Vec<(f64, f64)> = t
        .iter()
        .zip(y)
        .step_by(stride)
        .map(|(a, b)| (*a, *b))
        .collect();
    if let (Some(&lt), Some(&ly)) = (t.last(), y.last()) {
        if v.last().map(|p| p.0) != Some(lt) {
            v.push((lt, ly));
        }
    }
    v
}

/// [`series`] cut at its jumps (a change of more than 2 % of the panel's `span` between
/// two points), each jump its own two-point piece: plotters' bitmap rasteriser joins thick
/// segments with unbounded miters, and a jump followed by a small step back at the same
/// pixel column would draw a spike far outside the panel. Pieces without joins at the
/// jumps cannot.
fn pieces(t: &[f64], y: &[f64], span: f64) -> Vec<Vec<(f64, f64)>> {
    let pts = series(t, y);
    let jump = 0.02 * span.abs().max(f64::MIN_POSITIVE);
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for p in pts {
        if let Some(&last) = cur.last() {
            if (p.1 - last.1).abs() > jump {
                if cur.len() > 1 {
                    out.push(std::mem::take(&mut cur));
                } else {
                    cur.clear();
                }
                out.push(vec![last, p]);
            }
        }
        cur.push(p);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn range(ys: &[&[f64]]) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for y in ys {
        for &v in y.iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    lo = lo.min(0.0);
    let span = (hi - lo).max(1e-9);
    (lo, hi + 0.08 * span)
}

fn col(run: &Run, name: &str) -> Vec<f64> {
    run.log.column(name).unwrap_or_default()
}

/// Draws the five figures (Figs. 4–8) for `runs` into `dir` as PNG and SVG.
pub fn write_figures(dir: &Path, runs: &[&Run], sc: &Scenario) -> PlotResult {
    register_font();
    let ncols = runs.len();
    let level_names = &sc.levels;
    let r = level_names.len();
    let figs: [(&str, (u32, u32)); 5] = [
        ("fig4_energies", (1000, 300 * ncols as u32 + 40)),
        ("fig5_errors", (1000, 200 * r as u32 + 40)),
        (
            "fig6_level_energies",
            (360 * ncols as u32 + 40, 190 * r as u32 + 60),
        ),
        ("fig7_level_potentials", (1000, 200 * (r as u32 + 1) + 40)),
        ("fig8_deviations", (1000, 200 * r.max(1) as u32 + 40)),
    ];
    let steps = step_windows(sc);
    for (name, size) in figs {
        // PNG
        let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
            draw_figure(name, &root, runs, level_names, &steps)?;
            root.present().map_err(err)?;
        }
        write_png(&dir.join(format!("{name}.png")), size, &buf)?;
        // SVG
        let svg_path = dir.join(format!("{name}.svg"));
        let root = SVGBackend::new(&svg_path, size).into_drawing_area();
        draw_figure(name, &root, runs, level_names, &steps)?;
        root.present().map_err(err)?;
    }
    Ok(())
}

/// Length of the shaded step period after a set-point change in Figs. 7–8 (s).
pub const STEP_WINDOW: f64 = 1.0;

/// The step periods of a scenario: `[t, t + STEP_WINDOW]` (cut at the next set-point
/// time and at the end) for every distinct set-point time.
pub fn step_windows(sc: &Scenario) -> Vec<[f64; 2]> {
    let mut times: Vec<f64> = sc.setpoints.iter().map(|p| p.time).collect();
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    times
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            let next = times.get(k + 1).copied().unwrap_or(sc.duration);
            [t, (t + STEP_WINDOW).min(next).min(sc.duration)]
        })
        .collect()
}

fn draw_figure<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    name: &str,
    root: &DrawingArea<DB, Shift>,
    runs: &[&Run],
    level_names: &[LevelDef],
    steps: &[[f64; 2]],
) -> PlotResult {
    match name {
        "fig4_energies" => fig4(root, runs),
        "fig5_errors" => fig5(root, runs, level_names),
        "fig6_level_energies" => fig6(root, runs, level_names),
        "fig7_level_potentials" => fig7(root, runs, level_names, steps),
        _ => fig8(root, runs, level_names, steps),
    }
}

/// One panel of Figs. 7–8: `(caption, y label, column per run)`, the controllers
/// overlaid, the step periods shaded.
fn overlay_panels<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    area: &DrawingArea<DB, Shift>,
    runs: &[&Run],
    panels_spec: &[(String, &str, Vec<Vec<f64>>)],
    steps: &[[f64; 2]],
) -> PlotResult {
    let panels = area.split_evenly((panels_spec.len().max(1), 1));
    let t_end = runs
        .iter()
        .filter_map(|r| r.log.column("t").and_then(|t| t.last().copied()))
        .fold(1e-9, f64::max);
    for ((caption, ydesc, ys), panel) in panels_spec.iter().zip(panels.iter()) {
        let refs: Vec<&[f64]> = ys.iter().map(|y| y.as_slice()).collect();
        let (lo, mut hi) = range(&refs);
        if hi - lo < 1e-12 {
            hi = lo + 1.0;
        }
        let mut chart = ChartBuilder::on(panel)
            .caption(caption, (FONT, 14))
            .margin(6)
            .x_label_area_size(28)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .max_light_lines(2)
            .x_desc("t [s]")
            .y_desc(*ydesc)
            .label_style((FONT, 11))
            .axis_desc_style((FONT, 12))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(steps.iter().map(|iv| {
                Rectangle::new(
                    [(iv[0], lo), (iv[1], hi)],
                    RGBColor(200, 200, 200).mix(0.5).filled(),
                )
            }))
            .map_err(err)?;
        for (run, y) in runs.iter().zip(ys) {
            let t = col(run, "t");
            let c = controller_color(run.kind);
            // 1 px: plotters' bitmap rasteriser joins thick segments with unbounded
            // miters at the sharp corners of potential jumps (spikes outside the panel).
            chart
                .draw_series(LineSeries::new(series(&t, y), c.stroke_width(1)))
                .map_err(err)?
                .label(controller_name(run.kind))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font((FONT, 11))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Fig. 7: level potentials and total energy, controllers overlaid.
fn fig7<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    runs: &[&Run],
    levels: &[LevelDef],
    steps: &[[f64; 2]],
) -> PlotResult {
    let area = title_area(
        root,
        "Level potentials V_i and total energy (cf. paper Fig. 7); grey: step periods",
    )?;
    let mut spec: Vec<(String, &str, Vec<Vec<f64>>)> = levels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            (
                format!("level {}: {} — V_{}", i + 1, l.name, i + 1),
                "V [J]",
                runs.iter()
                    .map(|r| col(r, &format!("potential_{}", i + 1)))
                    .collect(),
            )
        })
        .collect();
    spec.push((
        "total energy (kinetic + Σ V_i + tanks)".into(),
        "energy [J]",
        runs.iter().map(|r| col(r, "total")).collect(),
    ));
    overlay_panels(&area, runs, &spec, steps)
}

/// Fig. 8: deviations ‖x̂_i − x_i‖ (levels ≥ 2) and the lowest level's task error.
fn fig8<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    runs: &[&Run],
    levels: &[LevelDef],
    steps: &[[f64; 2]],
) -> PlotResult {
    let area = title_area(
        root,
        "Deviations ‖x̂_i − x_i‖ and the lowest level's error (cf. paper Fig. 8); grey: step periods",
    )?;
    let r = levels.len();
    let mut spec: Vec<(String, &str, Vec<Vec<f64>>)> = (2..=r)
        .map(|i| {
            (
                format!("level {i}: {} — ‖x̂_{i} − x_{i}‖", levels[i - 1].name),
                "deviation",
                runs.iter()
                    .map(|run| col(run, &format!("deviation_{i}")))
                    .collect(),
            )
        })
        .collect();
    spec.push((
        format!(
            "level {r}: {} — error in the original coordinates ‖x_{r} − x_{r}^d‖",
            levels[r - 1].name
        ),
        "error",
        runs.iter()
            .map(|run| col(run, &format!("error_{r}")))
            .collect(),
    ));
    overlay_panels(&area, runs, &spec, steps)
}

fn write_png(path: &Path, (w, h): (u32, u32), rgb: &[u8]) -> PlotResult {
    let file = std::fs::File::create(path).map_err(|source| PlotError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    let mut wr = enc.write_header()?;
    wr.write_image_data(rgb)?;
    wr.finish()?;
    Ok(())
}

fn title_area<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> PlotResult<DrawingArea<DB, Shift>> {
    root.fill(&WHITE).map_err(err)?;
    let (top, rest) = root.split_vertically(34);
    top.draw_text(
        title,
        &TextStyle::from((FONT, 18).into_font().style(FontStyle::Bold)).color(&BLACK),
        (12, 8),
    )
    .map_err(err)?;
    Ok(rest)
}

fn shade<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    chart: &mut ChartContext<
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    intervals: &[[f64; 2]],
    (lo, hi): (f64, f64),
) -> PlotResult {
    chart
        .draw_series(intervals.iter().map(|iv| {
            // Widen sub-pixel intervals a little so that they stay visible.
            Rectangle::new(
                [(iv[0], lo), (iv[1].max(iv[0] + 0.01), hi)],
                SHADE.mix(0.55).filled(),
            )
        }))
        .map_err(err)?;
    Ok(())
}

/// Fraction of a panel's energy scale below which a rise is not shaded (it is still in
/// the summary's intervals).
const VISIBLE_RISE: f64 = 2e-3;

/// The intervals whose rise of `y` is at least `min_rise` (values looked up in the log).
fn visible(intervals: &[[f64; 2]], t: &[f64], y: &[f64], min_rise: f64) -> Vec<[f64; 2]> {
    let at = |x: f64| -> f64 {
        let i = t
            .partition_point(|&v| v < x - 1e-12)
            .min(t.len().saturating_sub(1));
        y.get(i).copied().unwrap_or(0.0)
    };
    intervals
        .iter()
        .filter(|iv| at(iv[1]) - at(iv[0]) >= min_rise)
        .copied()
        .collect()
}

/// Fig. 4: energies per controller.
fn fig4<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    runs: &[&Run],
) -> PlotResult {
    let area = title_area(root, "Energies (cf. paper Fig. 4); shaded: total energy rises (active intervals, rises ≥ 0.2 % of the scale)")?;
    let panels = area.split_evenly((runs.len(), 1));
    for (run, panel) in runs.iter().zip(panels.iter()) {
        let t = col(run, "t");
        let r = run.summary.levels.len();
        let n = t.len();
        let mut pot = vec![0.0; n];
        let mut tank = col(run, "tank_global");
        for i in 1..=r {
            for (p, v) in pot.iter_mut().zip(col(run, &format!("potential_{i}"))) {
                *p += v;
            }
            for (p, v) in tank.iter_mut().zip(col(run, &format!("tank_{i}"))) {
                *p += v;
            }
        }
        let kin = col(run, "kinetic");
        let total = col(run, "total");
        let yr = range(&[&kin, &pot, &tank, &total]);
        let t_end = t.last().copied().unwrap_or(1.0).max(1e-9);
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!(
                    "{} — energy generated {:.3e} J, max increase {:.3e} J",
                    controller_title(run.kind),
                    run.summary.energy_generated,
                    run.summary.max_energy_increase
                ),
                (FONT, 15),
            )
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..t_end, yr.0..yr.1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .max_light_lines(2)
            .x_desc("t [s]")
            .y_desc("energy [J]")
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .draw()
            .map_err(err)?;
        let audit = col(run, "audit");
        let shown = visible(
            &run.summary.active_intervals,
            &t,
            &audit,
            VISIBLE_RISE * (yr.1 - yr.0),
        );
        shade(&mut chart, &shown, yr)?;
        for (name, y, c) in [
            ("kinetic", &kin, KINETIC),
            ("potential Σ V_i", &pot, POTENTIAL),
            ("tanks", &tank, TANK),
            ("total", &total, TOTAL),
        ] {
            for (k, piece) in pieces(&t, y, yr.1 - yr.0).into_iter().enumerate() {
                let drawn = chart
                    .draw_series(LineSeries::new(piece, c.stroke_width(2)))
                    .map_err(err)?;
                if k == 0 {
                    drawn.label(name).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font((FONT, 12))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// What Fig. 5 shows for a level.
enum ErrorView {
    /// Signed components `x_i,k − x_i,k^d` (Euclidean levels).
    Components(usize),
    /// `‖x_i ⊖ x_i^d‖` (levels with an orientation).
    Norm,
    /// The coordinate itself and its bound (one unilateral task).
    Unilateral(f64),
}

fn error_view(l: &LevelDef) -> ErrorView {
    if l.tasks
        .iter()
        .any(|t| matches!(t.kind, TaskKind::Orientation { .. }))
    {
        return ErrorView::Norm;
    }
    if let [t] = l.tasks.as_slice() {
        if let Stiffness::Unilateral { bound, .. } = t.stiffness {
            return ErrorView::Unilateral(bound);
        }
    }
    if l.tasks
        .iter()
        .any(|t| matches!(t.stiffness, Stiffness::Unilateral { .. }))
    {
        return ErrorView::Norm;
    }
    ErrorView::Components(l.dim())
}

/// Fig. 5: task errors per level, controllers overlaid.
fn fig5<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    runs: &[&Run],
    levels: &[LevelDef],
) -> PlotResult {
    let area = title_area(
        root,
        "Task errors x_i − x_i^d per level (cf. paper Fig. 5); dashed: 2nd/3rd component",
    )?;
    let panels = area.split_evenly((levels.len(), 1));
    let t_end = runs
        .iter()
        .filter_map(|r| r.log.column("t").and_then(|t| t.last().copied()))
        .fold(1e-9, f64::max);
    for (i, panel) in panels.iter().enumerate() {
        let lvl = i + 1;
        let view = error_view(&levels[i]);
        // Per run: (t, [series]).
        let data: Vec<(Vec<f64>, Vec<Vec<f64>>)> = runs
            .iter()
            .map(|r| {
                let t = col(r, "t");
                let ys = match view {
                    ErrorView::Norm => vec![col(r, &format!("error_{lvl}"))],
                    ErrorView::Unilateral(_) => vec![col(r, &format!("x_{lvl}_1"))],
                    ErrorView::Components(m) => (1..=m)
                        .map(|k| {
                            let x = col(r, &format!("x_{lvl}_{k}"));
                            let xd = col(r, &format!("xd_{lvl}_{k}"));
                            x.iter().zip(&xd).map(|(a, b)| a - b).collect()
                        })
                        .collect(),
                };
                (t, ys)
            })
            .collect();
        let mut refs: Vec<&[f64]> = data
            .iter()
            .flat_map(|(_, ys)| ys.iter().map(|y| y.as_slice()))
            .collect();
        let bound_line;
        if let ErrorView::Unilateral(b) = view {
            bound_line = vec![b];
            refs.push(&bound_line);
        }
        let (mut lo, mut hi) = range(&refs);
        if let ErrorView::Components(_) = view {
            // Signed: symmetric margin.
            let mut mn = f64::INFINITY;
            for y in &refs {
                for &v in y.iter() {
                    mn = mn.min(v);
                }
            }
            if mn < 0.0 {
                lo = mn - 0.08 * (hi - mn);
            }
        }
        if hi - lo < 1e-12 {
            hi = lo + 1.0;
        }
        let (caption, ydesc) = match view {
            ErrorView::Norm => (
                format!("level {lvl}: {} — ‖x − x_d‖", levels[i].name),
                "error",
            ),
            ErrorView::Unilateral(b) => (
                format!(
                    "level {lvl}: {} — coordinate (spring acts beyond {b}, dotted)",
                    levels[i].name
                ),
                "value",
            ),
            ErrorView::Components(_) => (format!("level {lvl}: {}", levels[i].name), "x − x_d"),
        };
        let mut chart = ChartBuilder::on(panel)
            .caption(caption, (FONT, 14))
            .margin(6)
            .x_label_area_size(28)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .max_light_lines(2)
            .x_desc("t [s]")
            .y_desc(ydesc)
            .label_style((FONT, 11))
            .axis_desc_style((FONT, 12))
            .draw()
            .map_err(err)?;
        if let ErrorView::Unilateral(b) = view {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(0.0, b), (t_end, b)],
                    3,
                    4,
                    BLACK.mix(0.6).stroke_width(1),
                ))
                .map_err(err)?;
        }
        for (run, (t, ys)) in runs.iter().zip(&data) {
            let c = controller_color(run.kind);
            for (k, y) in ys.iter().enumerate() {
                for (j, piece) in pieces(t, y, hi - lo).into_iter().enumerate() {
                    if k == 0 {
                        let drawn = chart
                            .draw_series(LineSeries::new(piece, c.stroke_width(2)))
                            .map_err(err)?;
                        if j == 0 {
                            drawn
                                .label(controller_name(run.kind))
                                .legend(move |(x, y)| {
                                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                                });
                        }
                    } else {
                        chart
                            .draw_series(DashedLineSeries::new(piece, 6, 4, c.stroke_width(2)))
                            .map_err(err)?;
                    }
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font((FONT, 11))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Fig. 6: level energies, one column per controller.
fn fig6<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    runs: &[&Run],
    levels: &[LevelDef],
) -> PlotResult {
    let names: Vec<&str> = levels.iter().map(|l| l.name.as_str()).collect();
    let area = title_area(
        root,
        "Level energies S_i (cf. paper Fig. 6); shaded: S_i rises (≥ 0.2 % of the scale); green: local tank E_i",
    )?;
    let r = names.len();
    let panels = area.split_evenly((r, runs.len()));
    for i in 0..r {
        // Same y-range along a row, so that the controllers compare directly.
        let data: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = runs
            .iter()
            .map(|run| {
                (
                    col(run, "t"),
                    col(run, &format!("level_{}", i + 1)),
                    col(run, &format!("tank_{}", i + 1)),
                )
            })
            .collect();
        let refs: Vec<&[f64]> = data
            .iter()
            .flat_map(|(_, s, e)| [s.as_slice(), e.as_slice()])
            .collect();
        let yr = range(&refs);
        for (c, run) in runs.iter().enumerate() {
            let panel = &panels[i * runs.len() + c];
            let (t, s, e) = &data[c];
            let t_end = t.last().copied().unwrap_or(1.0).max(1e-9);
            let lsum = &run.summary.levels[i];
            let caption = if i == 0 {
                format!("{} — level 1: {}", controller_name(run.kind), names[i])
            } else {
                format!("level {}: {}", i + 1, names[i])
            };
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, (FONT, 12))
                .margin(5)
                .x_label_area_size(24)
                .y_label_area_size(46)
                .build_cartesian_2d(0.0..t_end, yr.0..yr.1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .max_light_lines(1)
                .label_style((FONT, 10))
                .x_labels(6)
                .y_labels(5)
                .draw()
                .map_err(err)?;
            let shown = visible(&lsum.active_intervals, t, s, VISIBLE_RISE * (yr.1 - yr.0));
            shade(&mut chart, &shown, yr)?;
            for piece in pieces(t, s, yr.1 - yr.0) {
                chart
                    .draw_series(LineSeries::new(piece, TOTAL.stroke_width(2)))
                    .map_err(err)?;
            }
            if run.kind == ControllerKind::LocalTanks && i > 0 {
                for piece in pieces(t, e, yr.1 - yr.0) {
                    chart
                        .draw_series(LineSeries::new(piece, TANK.stroke_width(2)))
                        .map_err(err)?;
                }
            }
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("max rise {:.2e} J", lsum.max_level_energy_increase),
                    (0.35 * t_end, yr.1 - 0.02 * (yr.1 - yr.0)),
                    (FONT, 11).into_font().color(&BLACK.mix(0.8)),
                )))
                .map_err(err)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::pieces;

    /// A step is cut out as its own two-point piece, and no other piece has a join at a
    /// change of more than 2 % of the span (where the rasteriser's miters would spike).
    #[test]
    fn a_jump_is_drawn_without_joins() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let y = [0.0, 0.0, 0.0, 1.0, 0.999, 0.998, 0.998, 0.0, 0.0, 0.0];
        let p = pieces(&t, &y, 1.0);
        assert_eq!(
            p,
            vec![
                vec![(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)],
                vec![(2.0, 0.0), (3.0, 1.0)],
                vec![(3.0, 1.0), (4.0, 0.999), (5.0, 0.998), (6.0, 0.998)],
                vec![(6.0, 0.998), (7.0, 0.0)],
                vec![(7.0, 0.0), (8.0, 0.0), (9.0, 0.0)],
            ]
        );
        for piece in p.iter().filter(|q| q.len() > 2) {
            assert!(piece.windows(2).all(|w| (w[1].1 - w[0].1).abs() <= 0.02));
        }
    }
}
