//! Figures of a study (PNG and SVG, plotters), one kind per [`FigureKind`]:
//!
//! - energies: kinetic, potential (Σ V_i), tank (Σ E_i + E_g) and total energy, one
//!   panel per controller, intervals where the total rises shaded;
//! - task errors: per level, the errors of its tasks in their units, the controllers
//!   overlaid (one quantity and unit per panel, at most seven signals to a panel);
//! - level energies: `S_i` (rows: levels, columns: controllers), intervals where `S_i`
//!   rises shaded, local tank energies shown;
//! - level potentials: `V_i` (at `xhat_i` for tank levels) and the total energy, the
//!   controllers overlaid;
//! - deviations: `‖xhat_i − x_i‖` for the levels ≥ 2 and the lowest level's task error
//!   in its original coordinates, the controllers overlaid.
//!
//! The last two shade the step periods: [`STEP_WINDOW`] seconds after each set-point
//! time. Every panel is framed, its axes labelled with units, its legend and notes above
//! the plot area (`panel`).
//!
//! Text is drawn with an embedded DejaVu Sans (no system fonts needed; text avoids
//! combining accents, which its glyph rasteriser places apart from their letter); PNG
//! files are encoded from the bitmap buffer by the `png` crate.

mod axis;
mod energies;
mod overlays;
mod panel;
mod signals;
mod style;

use crate::scenario::Scenario;
use crate::sim::Run;
use panel::Key;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;
use style::FONT;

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

/// What a figure shows (module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FigureKind {
    /// Energies per controller.
    Energies,
    /// Task errors per level.
    Errors,
    /// Level energies `S_i`.
    LevelEnergies,
    /// Level potentials `V_i` and the total energy.
    LevelPotentials,
    /// Deviations `‖xhat_i − x_i‖` and the lowest level's error.
    Deviations,
}

/// Length of the shaded step period after a set-point change (s).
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

/// What a figure is drawn from.
struct Input<'a> {
    runs: Vec<&'a Run>,
    sc: &'a Scenario,
    /// The paper's figure it corresponds to, for the title.
    paper: Option<u8>,
}

impl Input<'_> {
    /// End of the time axis: the last logged time of any run.
    fn t_end(&self) -> f64 {
        self.runs
            .iter()
            .filter_map(|r| r.log.column("t").and_then(|t| t.last().copied()))
            .fold(1e-9, f64::max)
    }

    fn title(&self, what: &str) -> String {
        match self.paper {
            Some(n) => format!("{what} (cf. paper Fig. {n})"),
            None => what.to_string(),
        }
    }
}

/// A log column of a run (empty if absent).
fn col(run: &Run, name: &str) -> Vec<f64> {
    run.log.column(name).unwrap_or_default()
}

/// Draws figure `kind` of `runs` as `dir/stem.png` and `dir/stem.svg`; `paper` is the
/// paper's figure it corresponds to (named in the title), if any.
pub fn write_figure(
    dir: &Path,
    stem: &str,
    kind: FigureKind,
    runs: &[&Run],
    sc: &Scenario,
    paper: Option<u8>,
) -> PlotResult {
    register_font();
    let mut runs = runs.to_vec();
    // Bottom first, so that the narrower and dashed curves stay visible on top.
    runs.sort_by_key(|r| style::draw_order(r.kind));
    let input = Input { runs, sc, paper };
    let size = size(kind, &input);
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw(kind, &root, &input)?;
        root.present().map_err(err)?;
    }
    write_png(&dir.join(format!("{stem}.png")), size, &buf)?;
    let svg_path = dir.join(format!("{stem}.svg"));
    let root = SVGBackend::new(&svg_path, size).into_drawing_area();
    draw(kind, &root, &input)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Figure size (px) from its number of panels.
fn size(kind: FigureKind, input: &Input) -> (u32, u32) {
    let r = input.sc.levels.len() as u32;
    let n = input.runs.len().max(1) as u32;
    match kind {
        FigureKind::Energies => (1000, 330 * n + 60),
        FigureKind::Errors => (1000, 210 * overlays::error_panels(input).len() as u32 + 60),
        FigureKind::LevelEnergies => (380 * n + 20, 220 * r + 60),
        FigureKind::LevelPotentials => (1000, 200 * (r + 1) + 60),
        FigureKind::Deviations => (1000, 200 * r.max(1) + 60),
    }
}

fn draw<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    kind: FigureKind,
    root: &DrawingArea<DB, Shift>,
    input: &Input,
) -> PlotResult {
    match kind {
        FigureKind::Energies => energies::energies(root, input),
        FigureKind::Errors => overlays::errors(root, input),
        FigureKind::LevelEnergies => energies::level_energies(root, input),
        FigureKind::LevelPotentials => overlays::level_potentials(root, input),
        FigureKind::Deviations => overlays::deviations(root, input),
    }
}

/// Clears `root`, writes the title and the figure's legend `keys` at its top, and
/// returns the area below.
fn title_area<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    keys: &[Key],
) -> PlotResult<DrawingArea<DB, Shift>> {
    root.fill(&WHITE).map_err(err)?;
    let (top, rest) = root.split_vertically(56);
    top.draw_text(
        title,
        &TextStyle::from((FONT, 17).into_font().style(FontStyle::Bold)).color(&BLACK),
        (12, 6),
    )
    .map_err(err)?;
    let mut x = 12;
    let style = TextStyle::from((FONT, 12).into_font()).color(&BLACK);
    for k in keys {
        panel::draw_key_swatch(&top, (x, 38), &k.swatch)?;
        top.draw_text(&k.label, &style, (x + 28, 31)).map_err(err)?;
        let (w, _) = top.estimate_text_size(&k.label, &style).map_err(err)?;
        x += 28 + w as i32 + 22;
    }
    Ok(rest)
}

/// The legend of the controllers in `input` (colour and line style).
fn controller_keys(input: &Input) -> Vec<Key> {
    input
        .runs
        .iter()
        .map(|r| {
            let c = style::controller_color(r.kind);
            Key::line(
                crate::scenario::controller_name(r.kind),
                style::controller_line(r.kind, c),
            )
        })
        .collect()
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
