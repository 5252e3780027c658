//! The geometry and text of the figures, read back from their SVG files (short runs of
//! the embedded paper scenarios): every curve lies inside the frame of its panel, every
//! panel has a time axis label and a value axis label with a unit, its tick labels are
//! distinct numbers, the last time tick fits in the figure, no header text (legend,
//! notes, captions) lies on a plot area, and no text uses combining accents.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use strata_control::ControllerKind;
use strata_sim::plot::{write_figure, FigureKind};
use strata_sim::scenario::embedded_base;
use strata_sim::{simulate, Mode, Run, Scenario, EMBEDDED};

/// The frame colour of a plot area (`plot::style::FRAME`).
const FRAME: &str = "#606060";

/// An SVG element: name, attributes, text content.
struct El {
    name: String,
    attrs: HashMap<String, String>,
    text: String,
}

impl El {
    fn num(&self, a: &str) -> f64 {
        self.attrs[a].parse().unwrap()
    }
}

/// The elements of an SVG file written by plotters (one tag per element, attributes in
/// double quotes, text on the line after a `<text>` tag).
fn parse(svg: &str) -> Vec<El> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let end = rest.find('>').unwrap();
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if tag.starts_with('/') || tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        let name: String = tag.chars().take_while(|c| c.is_alphanumeric()).collect();
        let mut attrs = HashMap::new();
        let mut a = &tag[name.len()..];
        while let Some(eq) = a.find("=\"") {
            let key = a[..eq].trim().to_string();
            let v = &a[eq + 2..];
            let close = v.find('"').unwrap();
            attrs.insert(key, v[..close].to_string());
            a = &v[close + 1..];
        }
        let text = if name == "text" {
            rest[..rest.find("</text>").unwrap()].trim().to_string()
        } else {
            String::new()
        };
        out.push(El { name, attrs, text });
    }
    out
}

#[derive(Clone, Copy, Debug)]
struct Box2 {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Box2 {
    fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
}

fn is_number(s: &str) -> bool {
    s.parse::<f64>().is_ok()
}

/// Checks one SVG figure with `panels` plot areas; returns the axis labels of the value
/// axes, top to bottom and left to right.
fn check_svg(path: &Path, panels: usize) -> Vec<String> {
    let svg = std::fs::read_to_string(path).unwrap();
    let name = path.display();
    let els = parse(&svg);
    let root = els.iter().find(|e| e.name == "svg").unwrap();
    let width = root.num("width");
    let boxes: Vec<Box2> = els
        .iter()
        .filter(|e| {
            e.name == "rect"
                && e.attrs.get("fill").map(String::as_str) == Some("none")
                && e.attrs.get("stroke").map(String::as_str) == Some(FRAME)
        })
        .map(|e| Box2 {
            x0: e.num("x"),
            y0: e.num("y"),
            x1: e.num("x") + e.num("width"),
            y1: e.num("y") + e.num("height"),
        })
        .collect();
    assert_eq!(boxes.len(), panels, "{name}: plot areas");

    // Every path is a curve inside one plot area (legend samples are rectangles).
    let mut paths = 0;
    for e in els.iter().filter(|e| e.name == "polyline") {
        let pts: Vec<(f64, f64)> = e.attrs["points"]
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect();
        assert!(
            boxes.iter().any(|b| pts.iter().all(|p| b.contains(*p))),
            "{name}: a path leaves its plot area: {:?}",
            &pts[..pts.len().min(6)]
        );
        paths += 1;
    }
    assert!(paths >= panels, "{name}: {paths} paths");

    let texts: Vec<&El> = els.iter().filter(|e| e.name == "text").collect();
    let pos = |e: &El| (e.num("x"), e.num("y"));
    // The plot area a text labels: the nearest one to its right (value axis) or above it
    // (time axis).
    let right_of = |(x, y): (f64, f64)| {
        boxes
            .iter()
            .enumerate()
            .filter(|(_, b)| b.x0 > x && y >= b.y0 - 2.0 && y <= b.y1 + 2.0)
            .min_by(|a, b| a.1.x0.total_cmp(&b.1.x0))
            .map(|(i, _)| i)
    };
    let above = |(x, y): (f64, f64)| {
        boxes
            .iter()
            .enumerate()
            .filter(|(_, b)| b.y1 < y && x >= b.x0 - 2.0 && x <= b.x1 + 2.0)
            .max_by(|a, b| a.1.y1.total_cmp(&b.1.y1))
            .map(|(i, _)| i)
    };
    let mut y_ticks = vec![Vec::new(); panels];
    let mut x_ticks = vec![Vec::new(); panels];
    let mut x_desc = vec![0; panels];
    let mut y_desc = vec![String::new(); panels];
    for e in &texts {
        let p = pos(e);
        let anchor = e.attrs["text-anchor"].as_str();
        let rotated = e.attrs.contains_key("transform");
        assert!(!e.text.contains("0.000e"), "{name}: {:?}", e.text);
        // Combining accents (x̂) are placed apart from their letter by the PNG rasteriser.
        assert!(
            !e.text.chars().any(|c| ('\u{300}'..='\u{36f}').contains(&c)),
            "{name}: combining character in {:?}",
            e.text
        );
        if is_number(&e.text) && anchor == "end" {
            y_ticks[right_of(p).unwrap()].push((p.1, e.text.clone()));
        } else if is_number(&e.text) && anchor == "middle" {
            let b = above(p).unwrap();
            x_ticks[b].push((p.0, e.text.clone()));
        } else if e.text == "t [s]" {
            x_desc[above(p).unwrap()] += 1;
        } else if rotated {
            y_desc[right_of(p).unwrap()] = e.text.clone();
        } else {
            // Titles, captions, legends and notes: never on a plot area.
            assert!(
                !boxes.iter().any(|b| b.contains(p)),
                "{name}: {:?} lies on a plot area",
                e.text
            );
        }
    }
    for i in 0..panels {
        assert_eq!(x_desc[i], 1, "{name}: panel {i} has no time axis label");
        let d = &y_desc[i];
        assert!(
            d.contains('[') && d.ends_with(']') && !d.contains("[]"),
            "{name}: panel {i}: value axis label {d:?} without a unit"
        );
        for (axis, ticks) in [("value", &mut y_ticks[i]), ("time", &mut x_ticks[i])] {
            assert!(
                ticks.len() >= 3,
                "{name}: panel {i}: {axis} ticks {ticks:?}"
            );
            let mut labels: Vec<&String> = ticks.iter().map(|t| &t.1).collect();
            labels.sort();
            labels.dedup();
            assert_eq!(
                labels.len(),
                ticks.len(),
                "{name}: panel {i}: repeated {axis} tick labels {ticks:?}"
            );
        }
        // The last time tick's label fits in the figure (about 0.6 em per character).
        let (x, last) = x_ticks[i]
            .iter()
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        let size: f64 = 11.0;
        assert!(
            x + 0.3 * size * last.len() as f64 <= width,
            "{name}: panel {i}: tick {last} at {x} cut at {width}"
        );
    }
    y_desc
}

fn scenario(name: &str, edits: &[(&str, &str)]) -> Scenario {
    let mut text = EMBEDDED
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap()
        .1
        .to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "{name}: {from}");
        text = text.replace(from, to);
    }
    Scenario::from_toml_str(&text, name, embedded_base().as_deref()).unwrap()
}

fn runs(sc: &Scenario) -> Vec<Run> {
    [
        ControllerKind::Classical,
        ControllerKind::LocalTanks,
        ControllerKind::GlobalTank,
    ]
    .into_iter()
    .map(|k| simulate(sc, k, Mode::Continuous, &mut |_| {}).unwrap())
    .collect()
}

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strata-figures-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const KINDS: [(FigureKind, &str); 5] = [
    (FigureKind::Energies, "energies"),
    (FigureKind::Errors, "errors"),
    (FigureKind::LevelEnergies, "level_energies"),
    (FigureKind::LevelPotentials, "level_potentials"),
    (FigureKind::Deviations, "deviations"),
];

/// Writes the five figures of `sc` and checks each; returns the value-axis labels of the
/// task-error figure.
fn check_all(tag: &str, sc: &Scenario, error_panels: usize) -> Vec<String> {
    let runs = runs(sc);
    let refs: Vec<&Run> = runs.iter().collect();
    let dir = out_dir(tag);
    let r = sc.levels.len();
    let mut errors = Vec::new();
    for (kind, stem) in KINDS {
        write_figure(&dir, stem, kind, &refs, sc, None).unwrap();
        assert!(dir.join(format!("{stem}.png")).is_file());
        let panels = match kind {
            FigureKind::Energies => 3,
            FigureKind::Errors => error_panels,
            FigureKind::LevelEnergies => 3 * r,
            FigureKind::LevelPotentials => r + 1,
            FigureKind::Deviations => r,
        };
        let labels = check_svg(&dir.join(format!("{stem}.svg")), panels);
        if kind == FigureKind::Errors {
            errors = labels;
        }
    }
    std::fs::remove_dir_all(&dir).ok();
    errors
}

/// paper-sim (1 s): a prismatic joint's error is in m, a revolute one's in rad, the
/// level-5 potential (zero throughout) still gets distinct ticks.
#[test]
fn paper_sim_figures_have_units_and_stay_in_their_panels() {
    let sc = scenario("paper-sim", &[("duration = 10.0", "duration = 1.0")]);
    let labels = check_all("sim", &sc, 5);
    assert_eq!(
        labels,
        [
            "position error [m]",
            "joint sum error [rad]",
            "joint error [rad]",
            "joint error [m]",
            "m_kin(tcp) [-]"
        ]
    );
}

/// paper-experiment (0.8 s at 500 Hz, through the first set-point step): the pose level
/// in two panels (m and rad), the 17 joints of level 3 in one panel per limb.
#[test]
fn paper_experiment_figures_have_units_and_stay_in_their_panels() {
    let sc = scenario(
        "paper-experiment",
        &[
            ("duration = 12.0", "duration = 0.8"),
            ("control = 1000.0", "control = 500.0"),
        ],
    );
    let labels = check_all("exp", &sc, 6);
    assert_eq!(
        labels,
        [
            "position error [m]",
            "orientation error [rad]",
            "joint error [rad]",
            "joint error [rad]",
            "joint error [rad]",
            "joint error [rad]"
        ]
    );
}
