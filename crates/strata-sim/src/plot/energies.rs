//! The energy figures: energies per controller, and the level energies `S_i`.

use super::axis::{data_range, energy};
use super::panel::{draw_panel, Curve, Key, Panel, Swatch};
use super::style::{self, Line, KINETIC, POTENTIAL, RISE, TANK, TOTAL};
use super::{col, title_area, BackendError, Input, PlotResult};
use crate::scenario::controller_name;
use plotters::coord::Shift;
use plotters::prelude::*;
use strata_control::ControllerKind;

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
        // Widen sub-pixel intervals a little so that they stay visible.
        .map(|iv| [iv[0], iv[1].max(iv[0] + 0.01)])
        .collect()
}

fn rise_shade() -> RGBAColor {
    RISE.mix(0.55)
}

/// Energies per controller: kinetic, Σ V_i, tanks and total.
pub fn energies<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    input: &Input,
) -> PlotResult {
    // The total is widest and drawn first: where it equals Σ V_i (no tanks, at rest)
    // both stay visible.
    let lines = [
        ("total", Line::solid(TOTAL, 4)),
        ("tanks Σ E_i + E_g", Line::solid(TANK, 2)),
        ("potential Σ V_i", Line::solid(POTENTIAL, 2)),
        ("kinetic", Line::solid(KINETIC, 2)),
    ];
    let mut keys: Vec<Key> = lines.iter().map(|(n, l)| Key::line(*n, *l)).collect();
    keys.push(Key {
        label: format!(
            "total energy rises (≥ {} % of the scale)",
            VISIBLE_RISE * 100.0
        ),
        swatch: Swatch::Fill(RISE),
    });
    let area = title_area(root, &input.title("Energies"), &keys)?;
    let panels = area.split_evenly((input.runs.len().max(1), 1));
    for (run, area) in input.runs.iter().zip(panels.iter()) {
        let t = col(run, "t");
        let r = run.summary.levels.len();
        let mut pot = vec![0.0; t.len()];
        let mut tank = col(run, "tank_global");
        tank.resize(t.len(), 0.0);
        for i in 1..=r {
            for (p, v) in pot.iter_mut().zip(col(run, &format!("potential_{i}"))) {
                *p += v;
            }
            for (p, v) in tank.iter_mut().zip(col(run, &format!("tank_{i}"))) {
                *p += v;
            }
        }
        let (kin, total) = (col(run, "kinetic"), col(run, "total"));
        let ys = [&total, &tank, &pot, &kin];
        let mut p = Panel::new(
            format!(
                "{} — energy generated {}, largest increase {}",
                style::controller_title(run.kind),
                energy(run.summary.energy_generated),
                energy(run.summary.max_energy_increase)
            ),
            "energy [J]",
            input.t_end(),
        );
        p.y = data_range(ys.iter().map(|y| y.as_slice()), true);
        let scale = p.y.1 - p.y.0;
        let audit = col(run, "audit");
        let shown = visible(
            &run.summary.active_intervals,
            &t,
            &audit,
            VISIBLE_RISE * scale,
        );
        p.shades = shown.into_iter().map(|iv| (iv, rise_shade())).collect();
        for (y, (_, line)) in ys.iter().zip(lines) {
            p.curves.push(Curve::new(&t, y, line));
        }
        draw_panel(area, &p)?;
    }
    Ok(())
}

/// Level energies `S_i`: rows levels, columns controllers, one value range per row.
pub fn level_energies<DB: DrawingBackend<ErrorType = BE>, BE: BackendError>(
    root: &DrawingArea<DB, Shift>,
    input: &Input,
) -> PlotResult {
    // S_i under the narrower E_i: at rest a level's energy is its tank's, both visible.
    let s_line = Line::solid(TOTAL, 4);
    let e_line = Line::solid(TANK, 2);
    let keys = vec![
        Key::line("level energy S_i", s_line),
        Key::line("local tank E_i (local tanks, levels ≥ 2)", e_line),
        Key {
            label: format!("S_i rises (≥ {} % of the scale)", VISIBLE_RISE * 100.0),
            swatch: Swatch::Fill(RISE),
        },
    ];
    let area = title_area(root, &input.title("Level energies S_i"), &keys)?;
    let levels = &input.sc.levels;
    let ncols = input.runs.len().max(1);
    let panels = area.split_evenly((levels.len().max(1), ncols));
    for (i, l) in levels.iter().enumerate() {
        let data: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = input
            .runs
            .iter()
            .map(|run| {
                (
                    col(run, "t"),
                    col(run, &format!("level_{}", i + 1)),
                    col(run, &format!("tank_{}", i + 1)),
                )
            })
            .collect();
        // One range along a row, so that the controllers compare directly.
        let yr = data_range(
            data.iter()
                .flat_map(|(_, s, e)| [s.as_slice(), e.as_slice()]),
            true,
        );
        for (c, run) in input.runs.iter().enumerate() {
            let (t, s, e) = &data[c];
            let lsum = &run.summary.levels[i];
            let mut p = Panel::new(
                format!(
                    "{}: level {} ({})",
                    controller_name(run.kind),
                    i + 1,
                    l.name
                ),
                format!("S_{} [J]", i + 1),
                input.t_end(),
            );
            p.y = yr;
            p.notes.push(format!(
                "largest rise {}",
                energy(lsum.max_level_energy_increase)
            ));
            let shown = visible(&lsum.active_intervals, t, s, VISIBLE_RISE * (yr.1 - yr.0));
            p.shades = shown.into_iter().map(|iv| (iv, rise_shade())).collect();
            p.curves.push(Curve::new(t, s, s_line));
            if run.kind == ControllerKind::LocalTanks && i > 0 {
                p.curves.push(Curve::new(t, e, e_line));
            }
            draw_panel(&panels[i * ncols + c], &p)?;
        }
    }
    Ok(())
}
