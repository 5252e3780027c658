//! Figures with the controllers overlaid in each panel: task errors, level potentials,
//! deviations.

use super::axis::data_range;
use super::panel::{draw_panel, Curve, Key, Panel, Swatch};
use super::signals::{level_signals, level_unit, panels, PanelSignals, Signal};
use super::style::{controller_color, controller_line, Line, PALETTE, STEP};
use super::{col, controller_keys, title_area, BackendError, Input, PlotResult};
use plotters::coord::Shift;
use plotters::prelude::*;
use strata_control::Stiffness;

/// The panels of the task-error figure: `(level, signals)`, level 1-based.
pub fn error_panels(input: &Input) -> Vec<(usize, PanelSignals)> {
    input
        .sc
        .levels
        .iter()
        .enumerate()
        .flat_map(|(i, l)| {
            panels(level_signals(input.sc, l))
                .into_iter()
                .map(move |g| (i + 1, g))
        })
        .collect()
}

/// A panel of signals of level `lvl`, the controllers overlaid: one signal is drawn in
/// the controllers' colours; several get a colour each (legend in the header) and the
/// controllers are told apart by line style.
fn signal_panel(input: &Input, lvl: usize, panel: &PanelSignals) -> Panel {
    let l = &input.sc.levels[lvl - 1];
    let sigs = &panel.signals;
    let first = &sigs[0];
    let what = match &panel.limb {
        Some(limb) => format!("{} ({limb})", first.shows),
        None => first.shows.clone(),
    };
    let y_label = format!("{} {}", first.quantity, first.unit.bracket());
    let mut p = Panel::new(
        format!("level {lvl}: {} — {what}", l.name),
        y_label,
        input.t_end(),
    );
    let mut all: Vec<Vec<f64>> = Vec::new();
    for run in &input.runs {
        let t = col(run, "t");
        for (k, s) in sigs.iter().enumerate() {
            let y = s.values(run, lvl);
            let color = if sigs.len() == 1 {
                controller_color(run.kind)
            } else {
                PALETTE[k % PALETTE.len()]
            };
            p.curves
                .push(Curve::new(&t, &y, controller_line(run.kind, color)));
            all.push(y);
        }
    }
    if sigs.len() > 1 {
        p.keys = sigs
            .iter()
            .enumerate()
            .map(|(k, s)| Key::line(s.name.clone(), Line::solid(PALETTE[k % PALETTE.len()], 3)))
            .collect();
        p.notes
            .push("line style: controller (legend at the top)".into());
    }
    if let Some(b) = first.bound {
        p.refs.push(b);
        all.push(vec![b]);
    }
    let norms = sigs.iter().all(Signal::is_norm);
    p.y = data_range(
        all.iter().map(|y| y.as_slice()),
        norms || first.bound.is_none(),
    );
    p.notes
        .extend(coinciding(sigs, &all, 0.01 * (p.y.1 - p.y.0)));
    p
}

/// Notes naming the signals whose curves lie on each other in every run (within `tol`),
/// so that a curve hidden under another is not taken for missing. `ys` holds the runs'
/// signals run by run.
fn coinciding(sigs: &[Signal], ys: &[Vec<f64>], tol: f64) -> Vec<String> {
    let n = sigs.len();
    let mut out = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            let same = ys.chunks(n).all(|run| {
                run[a].len() == run[b].len()
                    && run[a]
                        .iter()
                        .zip(&run[b])
                        .all(|(x, y)| (x - y).abs() <= tol)
            });
            if same {
                out.push(format!("{} lies on {}", sigs[b].name, sigs[a].name));
            }
        }
    }
    out
}

/// Task errors per level in their units, the controllers overlaid.
pub fn errors<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    input: &Input,
) -> PlotResult {
    let area = title_area(
        root,
        &input.title("Task errors per level"),
        &controller_keys(input),
    )?;
    let specs = error_panels(input);
    let areas = area.split_evenly((specs.len().max(1), 1));
    for ((lvl, sigs), a) in specs.iter().zip(areas.iter()) {
        draw_panel(a, &signal_panel(input, *lvl, sigs))?;
    }
    Ok(())
}

/// Panels of one column per run, the controllers overlaid, the step periods shaded.
fn overlay<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    area: &DrawingArea<DB, Shift>,
    input: &Input,
    specs: Vec<(String, String, Vec<Vec<f64>>)>,
    with_zero: bool,
) -> PlotResult {
    let areas = area.split_evenly((specs.len().max(1), 1));
    let steps = super::step_windows(input.sc);
    for ((caption, y_label, ys), a) in specs.into_iter().zip(areas.iter()) {
        let mut p = Panel::new(caption, y_label, input.t_end());
        p.y = data_range(ys.iter().map(|y| y.as_slice()), with_zero);
        p.shades = steps.iter().map(|iv| (*iv, STEP.mix(0.5))).collect();
        for (run, y) in input.runs.iter().zip(&ys) {
            let line = controller_line(run.kind, controller_color(run.kind));
            p.curves.push(Curve::new(&col(run, "t"), y, line));
        }
        draw_panel(a, &p)?;
    }
    Ok(())
}

/// The figure legend of an overlay figure with step periods.
fn overlay_keys(input: &Input) -> Vec<Key> {
    let mut keys = controller_keys(input);
    if input.sc.setpoints.is_empty() {
        return keys;
    }
    keys.push(Key {
        label: format!("first {} s after a set-point change", super::STEP_WINDOW),
        swatch: Swatch::Fill(STEP),
    });
    keys
}

/// Level potentials `V_i` and the total energy.
pub fn level_potentials<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    input: &Input,
) -> PlotResult {
    let area = title_area(
        root,
        &input.title("Level potentials V_i (at xhat_i on tank levels) and total energy"),
        &overlay_keys(input),
    )?;
    let mut specs: Vec<(String, String, Vec<Vec<f64>>)> = input
        .sc
        .levels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            (
                format!("level {}: {} — potential V_{}", i + 1, l.name, i + 1),
                format!("V_{} [J]", i + 1),
                input
                    .runs
                    .iter()
                    .map(|r| col(r, &format!("potential_{}", i + 1)))
                    .collect(),
            )
        })
        .collect();
    specs.push((
        "total energy (kinetic + Σ V_i + tanks)".into(),
        "energy [J]".into(),
        input.runs.iter().map(|r| col(r, "total")).collect(),
    ));
    overlay(&area, input, specs, true)
}

/// Deviations `‖xhat_i − x_i‖` (levels ≥ 2) and the lowest level's task error.
pub fn deviations<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    input: &Input,
) -> PlotResult {
    let area = title_area(
        root,
        &input.title("Deviations ‖xhat_i − x_i‖ and the lowest level's error"),
        &overlay_keys(input),
    )?;
    let levels = &input.sc.levels;
    let r = levels.len();
    let mut specs: Vec<(String, String, Vec<Vec<f64>>)> = (2..=r)
        .map(|i| {
            let unit = level_unit(input.sc, &levels[i - 1]).bracket();
            (
                format!("level {i}: {} — ‖xhat_{i} − x_{i}‖", levels[i - 1].name),
                format!("deviation {unit}"),
                input
                    .runs
                    .iter()
                    .map(|run| col(run, &format!("deviation_{i}")))
                    .collect(),
            )
        })
        .collect();
    if r > 0 {
        let lowest = &levels[r - 1];
        let unit = level_unit(input.sc, lowest).bracket();
        let unilateral = lowest
            .tasks
            .iter()
            .all(|t| matches!(t.stiffness, Stiffness::Unilateral { .. }));
        let what = if unilateral {
            "violation of its bound in the original coordinates".to_string()
        } else {
            format!("error in the original coordinates ‖x_{r} − x_{r}^d‖")
        };
        specs.push((
            format!("level {r}: {} — {what}", lowest.name),
            format!("error {unit}"),
            input
                .runs
                .iter()
                .map(|run| col(run, &format!("error_{r}")))
                .collect(),
        ));
    }
    overlay(&area, input, specs, true)
}
