//! Colours, line styles and fonts of the figures.
//!
//! Overlaid controllers are told apart by colour and by line: the classical curve is the
//! widest and drawn first, the local-tank curve narrower on top of it, the global-tank
//! curve dashed on top of both, so that curves lying on each other all stay visible.

use plotters::prelude::*;
use strata_control::ControllerKind;

/// Font family the embedded DejaVu Sans is registered under.
pub const FONT: &str = "sans-serif";

/// How a curve is stroked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// Colour.
    pub color: RGBColor,
    /// Width (px).
    pub width: u32,
    /// Dash and gap lengths (px), `None` for a solid line.
    pub dash: Option<(u32, u32)>,
}

impl Line {
    /// A solid line.
    pub const fn solid(color: RGBColor, width: u32) -> Self {
        Line {
            color,
            width,
            dash: None,
        }
    }
}

/// Controllers in drawing order (bottom first).
pub fn draw_order(kind: ControllerKind) -> u8 {
    match kind {
        ControllerKind::Classical => 0,
        ControllerKind::LocalTanks => 1,
        ControllerKind::GlobalTank => 2,
    }
}

/// The colour of a controller.
pub fn controller_color(kind: ControllerKind) -> RGBColor {
    match kind {
        ControllerKind::Classical => RGBColor(214, 39, 40),
        ControllerKind::LocalTanks => RGBColor(31, 119, 180),
        ControllerKind::GlobalTank => RGBColor(44, 160, 44),
    }
}

/// The stroke of a controller's curve in colour `color`.
pub fn controller_line(kind: ControllerKind, color: RGBColor) -> Line {
    match kind {
        ControllerKind::Classical => Line::solid(color, 4),
        ControllerKind::LocalTanks => Line::solid(color, 2),
        ControllerKind::GlobalTank => Line {
            color,
            width: 2,
            dash: Some((7, 5)),
        },
    }
}

/// Title of a controller's panel.
pub fn controller_title(kind: ControllerKind) -> &'static str {
    match kind {
        ControllerKind::Classical => "classical (no tank)",
        ControllerKind::LocalTanks => "local energy tanks",
        ControllerKind::GlobalTank => "global energy tank",
    }
}

/// Colours of the signals of a panel with several (joints, axes): distinct from each
/// other and from the controllers' red, blue and green, which they share panels with.
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(0, 0, 0),
];

/// Shading of intervals where an energy rises.
pub const RISE: RGBColor = RGBColor(255, 200, 120);
/// Shading of the step periods after set-point changes.
pub const STEP: RGBColor = RGBColor(200, 200, 200);
/// Kinetic energy.
pub const KINETIC: RGBColor = RGBColor(255, 127, 14);
/// Potential energy.
pub const POTENTIAL: RGBColor = RGBColor(31, 119, 180);
/// Tank energy.
pub const TANK: RGBColor = RGBColor(44, 160, 44);
/// Total energy.
pub const TOTAL: RGBColor = RGBColor(0, 0, 0);
/// The frame of a plot area (also what tests find panels by in the SVG).
pub const FRAME: RGBColor = RGBColor(96, 96, 96);
