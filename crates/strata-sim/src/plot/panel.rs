//! One panel: a header strip (caption, then legend and notes), and below it a framed plot
//! area over time with labelled axes, shaded intervals, reference lines and curves.
//!
//! Legends and notes live in the header, never over the data. Every curve is kept inside
//! the plot area (values clamped to the axis range) and cut into pieces wherever it turns
//! back sharply on the pixel grid: plotters' bitmap rasteriser joins thick segments with
//! unbounded miters, which at a jump followed by a small step back would spike far out of
//! the panel.

use super::axis::Axis;
use super::style::{Line, FONT, FRAME};
use super::{err, BackendError, PlotResult};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Most points drawn per curve (longer ones are strided, the last point kept).
const MAX_POINTS: usize = 2000;
/// Space right of the plot area, so that the last time tick's label fits (px).
const RIGHT: u32 = 24;
/// Height of a header line (px).
const HEADER_LINE: u32 = 17;

/// A curve over time.
pub struct Curve {
    /// `(t, y)` points.
    pub points: Vec<(f64, f64)>,
    /// Stroke.
    pub line: Line,
}

impl Curve {
    /// The curve of `y` over `t`, strided to at most [`MAX_POINTS`] points.
    pub fn new(t: &[f64], y: &[f64], line: Line) -> Self {
        let stride = t.len().div_ceil(MAX_POINTS).max(1);
        let mut points: Vec<(f64, f64)> = t
            .iter()
            .zip(y)
            .step_by(stride)
            .map(|(a, b)| (*a, *b))
            .collect();
        if let (Some(&lt), Some(&ly)) = (t.last(), y.get(t.len().wrapping_sub(1))) {
            if points.last().map(|p| p.0) != Some(lt) {
                points.push((lt, ly));
            }
        }
        Curve { points, line }
    }
}

/// What a legend entry shows.
pub enum Swatch {
    /// A line sample.
    Line(Line),
    /// A shaded area.
    Fill(RGBColor),
}

/// A legend entry.
pub struct Key {
    /// Text.
    pub label: String,
    /// Sample.
    pub swatch: Swatch,
}

impl Key {
    /// An entry for a line.
    pub fn line(label: impl Into<String>, line: Line) -> Self {
        Key {
            label: label.into(),
            swatch: Swatch::Line(line),
        }
    }
}

/// Everything a panel shows.
pub struct Panel {
    /// First header line.
    pub caption: String,
    /// Label of the value axis, with its unit.
    pub y_label: String,
    /// Value range (see [`super::axis::data_range`]).
    pub y: (f64, f64),
    /// End of the time axis (s).
    pub t_end: f64,
    /// Curves, bottom first.
    pub curves: Vec<Curve>,
    /// Legend entries (header).
    pub keys: Vec<Key>,
    /// Notes after the legend (header).
    pub notes: Vec<String>,
    /// Shaded time intervals and their colour.
    pub shades: Vec<([f64; 2], RGBAColor)>,
    /// Horizontal dotted reference lines (bounds).
    pub refs: Vec<f64>,
}

impl Panel {
    /// An empty panel.
    pub fn new(caption: impl Into<String>, y_label: impl Into<String>, t_end: f64) -> Self {
        Panel {
            caption: caption.into(),
            y_label: y_label.into(),
            y: (0.0, 0.0),
            t_end: t_end.max(1e-9),
            curves: Vec::new(),
            keys: Vec::new(),
            notes: Vec::new(),
            shades: Vec::new(),
            refs: Vec::new(),
        }
    }
}

fn text_style(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).color(&BLACK)
}

fn text_width<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    area: &DrawingArea<DB, Shift>,
    s: &str,
    size: u32,
) -> PlotResult<i32> {
    let (w, _) = area.estimate_text_size(s, &text_style(size)).map_err(err)?;
    Ok(w as i32)
}

/// Header items laid out in lines of at most `width` px: `(line, x, item)`.
enum Item<'a> {
    Key(&'a Key),
    Note(&'a str),
}

const SWATCH: i32 = 24;

fn layout<'a, DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    area: &DrawingArea<DB, Shift>,
    keys: &'a [Key],
    notes: &'a [String],
    width: i32,
) -> PlotResult<Vec<(u32, i32, Item<'a>)>> {
    let items = keys
        .iter()
        .map(Item::Key)
        .chain(notes.iter().map(|n| Item::Note(n.as_str())));
    let mut out = Vec::new();
    let (mut line, mut x) = (0u32, 6i32);
    for it in items {
        let w = match &it {
            Item::Key(k) => SWATCH + 4 + text_width(area, &k.label, 11)?,
            Item::Note(n) => text_width(area, n, 11)?,
        } + 14;
        if x + w > width && x > 6 {
            line += 1;
            x = 6;
        }
        out.push((line, x, it));
        x += w;
    }
    Ok(out)
}

/// Height of the header of `p` on an area `width` px wide.
pub fn header_height<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> PlotResult<u32> {
    let l = layout(area, &p.keys, &p.notes, area.dim_in_pixel().0 as i32)?;
    let lines = l.last().map_or(0, |(line, _, _)| line + 1);
    Ok(HEADER_LINE * (1 + lines) + 2)
}

/// Draws a line sample with its left end at `(x, y)` (filled rectangles, so that every
/// path in an SVG figure is a curve of a plot area).
pub fn draw_key_swatch<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    swatch: &Swatch,
) -> PlotResult {
    match swatch {
        Swatch::Line(l) => {
            let h = l.width.max(1) as i32;
            let (on, off) = l.dash.map_or((SWATCH, 0), |(a, b)| (a as i32, b as i32));
            let mut x0 = x;
            while x0 < x + SWATCH {
                let x1 = (x0 + on).min(x + SWATCH);
                area.draw(&Rectangle::new(
                    [(x0, y - h / 2), (x1, y - h / 2 + h)],
                    l.color.filled(),
                ))
                .map_err(err)?;
                x0 = x1 + off;
            }
        }
        Swatch::Fill(c) => {
            area.draw(&Rectangle::new(
                [(x, y - 5), (x + SWATCH, y + 5)],
                c.filled(),
            ))
            .map_err(err)?;
        }
    }
    Ok(())
}

/// The header: caption, then legend entries and notes.
fn draw_header<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> PlotResult {
    let bold = TextStyle::from((FONT, 13).into_font().style(FontStyle::Bold)).color(&BLACK);
    area.draw_text(&p.caption, &bold, (6, 3)).map_err(err)?;
    let width = area.dim_in_pixel().0 as i32;
    for (line, x, it) in layout(area, &p.keys, &p.notes, width)? {
        let y = (HEADER_LINE * (line + 1)) as i32 + 3;
        match it {
            Item::Key(k) => {
                draw_key_swatch(area, (x, y + 7), &k.swatch)?;
                area.draw_text(&k.label, &text_style(11), (x + SWATCH + 4, y))
                    .map_err(err)?;
            }
            Item::Note(n) => {
                area.draw_text(n, &text_style(11).color(&BLACK.mix(0.8)), (x, y))
                    .map_err(err)?;
            }
        }
    }
    Ok(())
}

/// Cuts `pts` (already inside the plot area) where the path turns back by more than
/// 120° on the pixel grid of `map`, the pieces sharing their end points; repeated pixels
/// are dropped first. Miters are then at most twice the line width.
pub fn cut_at_turns(
    pts: &[(f64, f64)],
    map: impl Fn(&(f64, f64)) -> (i32, i32),
) -> Vec<Vec<(f64, f64)>> {
    let mut kept: Vec<((f64, f64), (i32, i32))> = Vec::with_capacity(pts.len());
    for p in pts {
        let px = map(p);
        if kept.last().map(|k| k.1) != Some(px) {
            kept.push((*p, px));
        }
    }
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (i, (p, px)) in kept.iter().enumerate() {
        cur.push(*p);
        if let (Some(prev), Some(next)) = (i.checked_sub(1).map(|j| kept[j].1), kept.get(i + 1)) {
            let a = ((px.0 - prev.0) as f64, (px.1 - prev.1) as f64);
            let b = ((next.1 .0 - px.0) as f64, (next.1 .1 - px.1) as f64);
            let cos = (a.0 * b.0 + a.1 * b.1) / (a.0.hypot(a.1) * b.0.hypot(b.1));
            if cos < -0.5 {
                out.push(std::mem::replace(&mut cur, vec![*p]));
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Draws `p` on `area`.
pub fn draw_panel<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> PlotResult {
    let (header, body) = area.split_vertically(header_height(area, p)?);
    draw_header(&header, p)?;
    let x = Axis::new(0.0, p.t_end, 6);
    let y = Axis::new(p.y.0, p.y.1, 5);
    // At least the width of `-0.05`, so that panels stacked in a figure mostly align.
    let mut label_w = text_width(area, "-0.05", 11)?;
    for v in &y.ticks {
        label_w = label_w.max(text_width(area, &y.label(*v), 11)?);
    }
    let mut chart = ChartBuilder::on(&body)
        .margin_top(2)
        .margin_left(4)
        .margin_right(RIGHT)
        .margin_bottom(2)
        .x_label_area_size(34)
        .y_label_area_size(label_w as u32 + 28)
        .build_cartesian_2d(x.clone(), y.clone())
        .map_err(err)?;
    let (xf, yf) = (|v: &f64| x.label(*v), |v: &f64| y.label(*v));
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(p.y_label.as_str())
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .label_style((FONT, 11))
        .axis_desc_style((FONT, 12))
        .bold_line_style(BLACK.mix(0.12))
        // The frame is the axis line; grid lines mark the ticks.
        .axis_style(TRANSPARENT)
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(err)?;
    let clamp = |(t, v): (f64, f64)| (t.clamp(x.lo, x.hi), v.clamp(y.lo, y.hi));
    chart
        .draw_series(p.shades.iter().map(|(iv, c)| {
            let (a, b) = (clamp((iv[0], y.lo)), clamp((iv[1], y.hi)));
            Rectangle::new([a, b], c.filled())
        }))
        .map_err(err)?;
    for &r in p.refs.iter().filter(|r| (y.lo..=y.hi).contains(*r)) {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x.lo, r), (x.hi, r)],
                2,
                4,
                BLACK.mix(0.7).stroke_width(1),
            ))
            .map_err(err)?;
    }
    for c in &p.curves {
        let pts: Vec<(f64, f64)> = c
            .points
            .iter()
            .filter(|(t, v)| t.is_finite() && v.is_finite())
            .map(|q| clamp(*q))
            .collect();
        let style = c.line.color.stroke_width(c.line.width);
        for piece in cut_at_turns(&pts, |q| chart.backend_coord(q)) {
            match c.line.dash {
                None => chart.draw_series(LineSeries::new(piece, style)),
                Some((on, off)) => chart.draw_series(DashedLineSeries::new(piece, on, off, style)),
            }
            .map_err(err)?;
        }
    }
    chart
        .plotting_area()
        .draw(&Rectangle::new(
            [(x.lo, y.lo), (x.hi, y.hi)],
            FRAME.stroke_width(1),
        ))
        .map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{cut_at_turns, draw_panel, Curve, Panel};
    use crate::plot::style::{Line, FRAME};
    use plotters::prelude::*;

    /// A wide line that jumps and steps back within one pixel column (a set-point step,
    /// then the decay) leaves no pixel outside the frame of its plot area beyond half
    /// its width: the bitmap rasteriser's unbounded inner joins would draw a spike there.
    #[test]
    fn a_wide_jump_stays_in_its_frame() {
        crate::plot::register_font();
        let (w, h) = (400u32, 300u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        let color = RGBColor(10, 200, 30);
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            let mut p = Panel::new("jump", "value [m]", 10.0);
            // Jumps that cross a pixel column, each followed by a small step back at the
            // next sample (same column), at several sub-pixel phases.
            let mut pts = vec![(0.0, 0.0)];
            for (k, dt) in [0.01, 0.02, 0.03, 0.04, 0.05].iter().enumerate() {
                let t0 = 1.0 + 1.7 * k as f64;
                pts.extend([
                    (t0, 0.0),
                    (t0 + dt, 1.0),
                    (t0 + dt + 0.004, 0.9),
                    (t0 + 1.0, 0.0),
                ]);
            }
            pts.push((10.0, 0.0));
            let (t, y): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
            p.y = (0.0, 1.08);
            p.curves.push(Curve::new(&t, &y, Line::solid(color, 5)));
            draw_panel(&root, &p).unwrap();
            root.present().unwrap();
        }
        let px = |x: u32, y: u32| {
            let i = ((y * w + x) * 3) as usize;
            RGBColor(buf[i], buf[i + 1], buf[i + 2])
        };
        let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
        for y in 0..h {
            for x in 0..w {
                if px(x, y) == FRAME {
                    (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                }
            }
        }
        assert!(x1 > x0 + 100 && y1 > y0 + 100, "frame {x0} {y0} {x1} {y1}");
        let mut outside = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let inside = x + 3 >= x0 && x <= x1 + 3 && y + 3 >= y0 && y <= y1 + 3;
                if px(x, y) == color && !inside {
                    outside.push((x, y));
                }
            }
        }
        assert!(
            outside.is_empty(),
            "{} pixels outside, e.g. {:?}",
            outside.len(),
            &outside[..outside.len().min(5)]
        );
    }

    /// A jump followed by a small step back is cut at the reversal; smooth parts and
    /// repeated pixels are not.
    #[test]
    fn a_reversal_starts_a_new_piece() {
        let pts: Vec<(f64, f64)> = [0.0, 0.0, 10.0, 9.0, 8.9, 8.0, 8.0]
            .iter()
            .enumerate()
            .map(|(i, v)| (i as f64, *v))
            .collect();
        // Pixel grid: 1 px per unit in t, 10 px per unit in y, y downwards; the second
        // and third points share a pixel column.
        let map = |p: &(f64, f64)| ((p.0 * 0.4) as i32, (-10.0 * p.1) as i32);
        let pieces = cut_at_turns(&pts, map);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        assert_eq!(pieces[0].last(), pieces[1].first());
        assert_eq!(pieces[0].last(), Some(&(2.0, 10.0)));
    }
}
