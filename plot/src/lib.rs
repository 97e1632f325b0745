//! What the plots of `dfav bench` (dfav-bench) and `dfav sweep` (dfav-sweep) share: the font
//! they draw their text with, DejaVu Sans, bundled in the binary (assets/fonts, its licence
//! beside it), so plotting needs no system font libraries; titles wrapped to a plot's width;
//! and [`PlotError`], a plot that could not be drawn or written.

use plotters::style::FontStyle;
use std::fmt;
use std::path::{Path, PathBuf};

/// The bundled font's bytes.
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// A plot that could not be drawn or written: the file (or folder) and plotters' or the
/// system's error as its source.
#[derive(Debug)]
pub struct PlotError {
    pub path: PathBuf,
    pub source: Box<dyn std::error::Error + Send + Sync + 'static>,
}

impl PlotError {
    /// `path` and the error drawing or writing it.
    pub fn new(path: &Path, source: impl std::error::Error + Send + Sync + 'static) -> PlotError {
        PlotError {
            path: path.to_path_buf(),
            source: Box::new(source),
        }
    }
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.source)
    }
}

impl std::error::Error for PlotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(self.source.as_ref())
    }
}

/// Register the bundled font as plotters' "sans-serif" (idempotent: a second call replaces the
/// same font).
pub fn register() {
    // The bytes are a valid TrueType font, checked by the test below; a font plotters cannot
    // read would leave text undrawn, not fail the plot.
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
}

/// `title` in lines of at most `width` pixels in the bundled font at `size` (word-wrapped; a
/// word wider than the plot alone on its line), so that a plot's title is never cut off at its
/// edges: the image is as wide as its panels, not as its title.
pub fn title_lines(title: &str, width: u32, size: u32) -> Vec<String> {
    register();
    let font = plotters::style::FontDesc::new(
        plotters::style::FontFamily::SansSerif,
        f64::from(size),
        FontStyle::Normal,
    );
    let fits = |text: &str| font.box_size(text).map_or(true, |(w, _)| w <= width);
    let mut lines: Vec<String> = vec![];
    for word in title.split_whitespace() {
        match lines.last_mut() {
            Some(line) if fits(&format!("{line} {word}")) => {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_long_title_is_wrapped_to_the_plots_width_without_losing_a_word() {
        let title =
            "1000 Hz realtime, one 60 s run: closed loop vs raw chain vs its own cyclictest";
        let lines = super::title_lines(title, 540, 20);
        assert!(lines.len() >= 2, "{lines:?}");
        assert_eq!(lines.join(" "), title);
        let font = plotters::style::FontDesc::new(
            plotters::style::FontFamily::SansSerif,
            20.0,
            plotters::style::FontStyle::Normal,
        );
        for line in &lines {
            assert!(font.box_size(line).unwrap().0 <= 540, "{line}");
        }
        assert_eq!(super::title_lines("short", 540, 20), ["short"]);
    }

    #[test]
    fn the_bundled_font_is_accepted() {
        assert!(plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            super::FONT,
        )
        .is_ok());
    }
}
