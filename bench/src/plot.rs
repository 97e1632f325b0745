//! The bench's latency plots (PNG): per rate, one panel per wait strategy with the exceedance
//! curves (P(latency >= x), log-log) of the full closed loop, the raw iceoryx2 chain and
//! cyclictest's wake-up latency, the three the table compares; and the long 1 kHz run with its
//! own cyclictest. Drawn from the bench's JSON table, so they show what the table shows.

use super::error::BenchError;
use dfav_plot::PlotError;
use plotters::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// One panel: a title and its named curves (latency µs, exceedance probability).
struct Panel {
    title: String,
    curves: Vec<(&'static str, Vec<(f64, f64)>)>,
}

/// The curves' colours, in the order of [`panel`]'s curves: loop, raw chain, cyclictest.
const COLOURS: [RGBColor; 3] = [RGBColor(31, 119, 180), RGBColor(255, 127, 14), BLACK];

/// Write the plots of a bench table into `dir` (made if missing); the files written.
pub(super) fn write_plots(table: &Value, dir: &Path) -> Result<Vec<PathBuf>, BenchError> {
    dfav_plot::register();
    std::fs::create_dir_all(dir).map_err(|e| BenchError::Plot(PlotError::new(dir, e)))?;
    let rows = table["realtime"].as_array().cloned().unwrap_or_default();
    let mut rates: Vec<f64> = rows.iter().filter_map(|r| r["rate_hz"].as_f64()).collect();
    rates.dedup();
    let mut written = vec![];
    for rate in rates {
        let cyclictest = &table["cyclictest"][format!("{rate}")];
        let panels: Vec<Panel> = rows
            .iter()
            .filter(|r| r["rate_hz"].as_f64() == Some(rate))
            .map(|r| panel(r, cyclictest))
            .collect();
        let row = rows.iter().find(|r| r["rate_hz"].as_f64() == Some(rate));
        let title = format!(
            "{rate} Hz realtime: closed loop vs raw chain vs cyclictest ({} s runs, the last of {} repeats)",
            row.map_or(Value::Null, |r| r["duration_s"].clone()),
            row.map_or(Value::Null, |r| r["repeats"].clone()),
        );
        let path = dir.join(format!("latency-{rate}hz.png"));
        draw(&path, &title, &panels)?;
        written.push(path);
    }
    let long = &table["long_run"];
    if let Some(seconds) = long["duration_s"].as_f64() {
        let title = format!(
            "1000 Hz realtime, one {seconds} s run: closed loop vs raw chain vs its own cyclictest"
        );
        let path = dir.join(format!("latency-1000hz-{seconds}s.png"));
        draw(&path, &title, &[panel(&long["row"], &long["cyclictest"])])?;
        written.push(path);
    }
    Ok(written)
}

/// A row's panel: its loop and raw chain curves, and the cyclictest of its rate.
fn panel(row: &Value, cyclictest: &Value) -> Panel {
    Panel {
        title: format!(
            "{} ({})",
            row["wait"].as_str().unwrap_or("?"),
            row["setup"].as_str().unwrap_or("")
        ),
        curves: vec![
            ("closed loop (dfav run)", curve(&row["exceedance"]["loop"])),
            ("raw iceoryx2 chain", curve(&row["exceedance"]["floor"])),
            ("cyclictest wake-up", curve(&cyclictest["exceedance"])),
        ],
    }
}

/// A log axis' tick label: only 1, 2 and 5 times a power of ten are named (the ticks between
/// them, 3, 4, 6, ... 9, would run into one another at the end of each decade).
fn decade_label(v: &f64) -> String {
    if *v <= 0.0 {
        return String::new();
    }
    let decade = 10f64.powf(v.log10().floor());
    let m = (v / decade).round();
    if !(m == 1.0 || m == 2.0 || m == 5.0) || (v / decade - m).abs() > 1e-6 {
        return String::new();
    }
    if *v >= 1.0 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

/// `[[x, p], ...]` as points a log-log chart can draw (both positive).
fn curve(v: &Value) -> Vec<(f64, f64)> {
    v.as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| Some((p[0].as_f64()?, p[1].as_f64()?)))
        .filter(|(x, p)| *x > 0.0 && *p > 0.0)
        .collect()
}

fn draw(path: &Path, title: &str, panels: &[Panel]) -> Result<(), BenchError> {
    let e = |e: DrawingAreaErrorKind<_>| BenchError::Plot(PlotError::new(path, e));
    let width = 560 * panels.len().max(1) as u32;
    let root = BitMapBackend::new(path, (width, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut root = root;
    for line in dfav_plot::title_lines(title, width - 40, 20) {
        root = root.titled(&line, ("sans-serif", 20)).map_err(e)?;
    }
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (area, panel) in areas.iter().zip(panels) {
        let points: Vec<&(f64, f64)> = panel.curves.iter().flat_map(|(_, c)| c).collect();
        if points.is_empty() {
            area.draw(&Text::new(
                format!("{}: no distribution measured", panel.title),
                (20, 40),
                ("sans-serif", 16),
            ))
            .map_err(e)?;
            continue;
        }
        let x_min = points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let x_max = points.iter().map(|p| p.0).fold(0.0, f64::max);
        let p_min = points.iter().map(|p| p.1).fold(1.0, f64::min);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (x_min * 0.8..x_max * 1.25).log_scale(),
                (p_min * 0.5..1.5).log_scale(),
            )
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("latency (µs)")
            .x_label_formatter(&decade_label)
            .y_desc("P(latency ≥ x)")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(e)?;
        for ((name, c), colour) in panel.curves.iter().zip(COLOURS) {
            if c.is_empty() {
                continue;
            }
            chart
                .draw_series(LineSeries::new(c.iter().copied(), colour.stroke_width(2)))
                .map_err(e)?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_log_axis_names_1_2_and_5_of_each_decade_only() {
        let names: Vec<String> = [1.0, 2.0, 3.0, 5.0, 9.0, 10.0, 20.0, 70.0, 100.0, 0.5, 2.5]
            .iter()
            .map(decade_label)
            .collect();
        assert_eq!(
            names,
            ["1", "2", "", "5", "", "10", "20", "", "100", "0.5", ""]
        );
    }

    #[test]
    fn a_table_with_two_rates_and_a_long_run_gives_three_pngs() {
        let c = json!([[10.0, 1.0], [20.0, 0.1], [80.0, 0.001]]);
        let row = |rate: f64, wait: &str| {
            json!({"rate_hz": rate, "wait": wait, "setup": "plant=1", "duration_s": 1.0, "repeats": 1,
                   "exceedance": {"loop": c, "floor": [[5.0, 1.0], [9.0, 0.01]]}})
        };
        let table = json!({
            "realtime": [row(1000.0, "event"), row(1000.0, "busy-poll"), row(10000.0, "event")],
            "cyclictest": {"1000": {"exceedance": c}, "10000": {"exceedance": []}},
            "long_run": {"duration_s": 60.0, "row": row(1000.0, "event"), "cyclictest": {"exceedance": c}},
        });
        let dir = std::env::temp_dir().join(format!("dfav-plot-test-{}", std::process::id()));
        let files = write_plots(&table, &dir).unwrap();
        let names: Vec<String> = files
            .iter()
            .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "latency-1000hz.png",
                "latency-10000hz.png",
                "latency-1000hz-60s.png"
            ]
        );
        for f in &files {
            let bytes = std::fs::read(f).unwrap();
            assert_eq!(&bytes[1..4], b"PNG", "{}", f.display());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
