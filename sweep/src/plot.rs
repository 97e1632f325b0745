//! outcome.png: every point over the first one or two swept paths, coloured by its final mode
//! and, for a mission, whether it was done (`L · mission done` against a run that ended in L
//! at the horizon) (one path: the simulated time at the end on the vertical axis). Values that are not numbers
//! (a choice of strings) are placed at their rank among the values the sweep took.

use super::results::PointRecord;
use dfav_plot::PlotError;
use plotters::prelude::*;
use std::path::Path;

/// What a point's marker says: its final mode, and ` · mission done` when the supervisor
/// declared the mission done.
fn outcome(r: &PointRecord) -> String {
    if r.end == "mission done" {
        format!("{} · mission done", r.final_mode)
    } else {
        r.final_mode.clone()
    }
}

/// A colour per final mode (the plant's modes), grey for a run that gave none, dark green for a
/// mission done.
fn mode_colour(mode: &str) -> RGBColor {
    if mode.ends_with("mission done") {
        return RGBColor(0x00, 0x64, 0x00);
    }
    match mode {
        "FF" => RGBColor(0x2c, 0xa0, 0x2c),
        "L" => RGBColor(0x1f, 0x77, 0xb4),
        "Lb" => RGBColor(0x17, 0xbe, 0xcf),
        "ToL" => RGBColor(0xff, 0x7f, 0x0e),
        "SS" => RGBColor(0x94, 0x67, 0xbd),
        "SEP" => RGBColor(0x8c, 0x56, 0x4b),
        "Fault" => RGBColor(0xd6, 0x27, 0x28),
        "SING" => RGBColor(0x00, 0x00, 0x00),
        "" => RGBColor(0xa0, 0xa0, 0xa0),
        _ => RGBColor(0xe3, 0x77, 0xc2),
    }
}

/// An axis of the plot: each point's coordinate, and the names of its categories (if any).
struct Axis {
    coords: Vec<f64>,
    categories: Vec<String>,
}

fn axis(cells: Vec<String>) -> Axis {
    let nums: Option<Vec<f64>> = cells.iter().map(|c| c.parse::<f64>().ok()).collect();
    match nums {
        Some(coords) if coords.iter().all(|x| x.is_finite()) => Axis {
            coords,
            categories: vec![],
        },
        _ => {
            let mut categories = cells.clone();
            categories.sort();
            categories.dedup();
            let coords = cells
                .iter()
                .map(|c| categories.iter().position(|k| k == c).unwrap_or(0) as f64)
                .collect();
            Axis { coords, categories }
        }
    }
}

fn range(v: &[f64]) -> std::ops::Range<f64> {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = if hi > lo { (hi - lo) * 0.05 } else { 0.5 };
    (lo - pad)..(hi + pad)
}

fn describe(path: &str, a: &Axis) -> String {
    if a.categories.is_empty() {
        path.to_string()
    } else {
        let cats: Vec<String> = a
            .categories
            .iter()
            .enumerate()
            .map(|(i, c)| format!("{i}={c}"))
            .collect();
        format!("{path} ({})", cats.join(", "))
    }
}

fn distinct(v: &[f64]) -> usize {
    let mut s: Vec<f64> = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.dedup();
    s.len().max(1)
}

/// Draw outcome.png for `records` over `paths` (the first one or two are used).
pub fn plot(
    path: &Path,
    title: &str,
    paths: &[String],
    records: &[PointRecord],
) -> Result<(), PlotError> {
    dfav_plot::register();
    let x = axis(records.iter().map(|r| r.values[0].clone()).collect());
    let (y, y_desc) = if paths.len() >= 2 {
        let y = axis(records.iter().map(|r| r.values[1].clone()).collect());
        let d = describe(&paths[1], &y);
        (y, d)
    } else {
        let coords = records.iter().map(|r| r.t_end.unwrap_or(0.0)).collect();
        (
            Axis {
                coords,
                categories: vec![],
            },
            "t_end (s, simulated)".to_string(),
        )
    };
    let outcomes: Vec<String> = records.iter().map(outcome).collect();
    let (w, h) = (1000u32, 760u32);
    let legend_w = if outcomes.iter().any(|o| o.len() > 6) {
        250
    } else {
        170
    };
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    let e = |err: DrawingAreaErrorKind<_>| PlotError::new(path, err);
    root.fill(&WHITE).map_err(e)?;
    let (mut area, legend) = root.split_horizontally(w - legend_w);
    for line in dfav_plot::title_lines(title, w - legend_w - 32, 22) {
        area = area.titled(&line, ("sans-serif", 22)).map_err(e)?;
    }
    let mut chart = ChartBuilder::on(&area)
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(range(&x.coords), range(&y.coords))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(describe(&paths[0], &x))
        .y_desc(y_desc)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(0xf0, 0xf0, 0xf0))
        .draw()
        .map_err(e)?;
    // A marker as wide as a grid cell, so a grid reads as a map.
    let cell = ((w as f64 - 400.0) / distinct(&x.coords) as f64)
        .min((h as f64 - 130.0) / distinct(&y.coords) as f64);
    let radius = (cell * 0.45).clamp(2.0, 14.0) as i32;
    let mut modes: Vec<&str> = outcomes.iter().map(String::as_str).collect();
    modes.sort();
    modes.dedup();
    legend
        .draw(&Text::new("outcome", (12, 40), ("sans-serif", 17)))
        .map_err(e)?;
    for (row, mode) in modes.into_iter().enumerate() {
        let colour = mode_colour(mode);
        let count = outcomes.iter().filter(|o| *o == mode).count();
        let label = format!("{} ({count})", if mode.is_empty() { "error" } else { mode });
        let y0 = 76 + 28 * row as i32;
        legend
            .draw(&Circle::new((22, y0), 8, colour.filled()))
            .map_err(e)?;
        legend
            .draw(&Text::new(label, (38, y0 - 9), ("sans-serif", 16)))
            .map_err(e)?;
        chart
            .draw_series(
                outcomes
                    .iter()
                    .enumerate()
                    .filter(|(_, o)| *o == mode)
                    .map(|(i, _)| Circle::new((x.coords[i], y.coords[i]), radius, colour.filled())),
            )
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}
