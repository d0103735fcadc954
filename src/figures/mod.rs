//! Figures of a run in the style of the source papers (`dieselsim plot DIR`), each as PNG
//! and SVG: the transient's stacked time histories ([`transient`]), cylinder 1's p–V
//! diagram of the first and last transient cycles ([`pv`]) and the compressor map with the
//! transient's operating trajectory ([`compressor_map`]); and the heat-release figure of
//! `dieselsim heat-release` ([`heat_release`]).
//!
//! Text: PNG rendering needs glyphs, and a fresh CI machine may have no system fonts and no
//! fontconfig headers. So plotters is built with its `ab_glyph` rasteriser (no `ttf`/
//! font-kit) and Noto Sans (SIL OFL 1.1, shipped as bytes by the `notosans` crate) is
//! registered as "sans-serif" before anything is drawn. The same drawing code feeds the SVG
//! backend (text as `<text>` elements) and the bitmap backend, whose RGB buffer the `png`
//! crate encodes; this keeps the heavier `image` crate out and needs no SVG rasteriser.

pub mod compressor_map;
pub mod heat_release;
pub mod pv;
pub mod table;
pub mod transient;

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
pub use table::Table;

/// Why a figure could not be made.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// A CSV file is missing, unreadable or malformed as a whole.
    #[error("{file}: {message}")]
    Csv {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A column of a CSV file is missing or holds something that is not a number.
    #[error("{file}: column `{column}`: {message}")]
    Column {
        /// The file.
        file: String,
        /// The column.
        column: String,
        /// What is wrong.
        message: String,
    },
    /// The model (geometry, compressor map) could not be loaded or does not match the run.
    #[error("model: {0}")]
    Model(String),
    /// Drawing or writing a figure failed.
    #[error("{path}: {message}")]
    Output {
        /// The figure file.
        path: String,
        /// What failed.
        message: String,
    },
}

/// What `plot_run` made.
#[derive(Debug, Clone, Default)]
pub struct PlotReport {
    /// Files written.
    pub written: Vec<PathBuf>,
    /// Figures or parts of figures left out, and why (e.g. no `traces.csv`).
    pub notes: Vec<String>,
}

/// Makes every figure the run directory `dir` has data for, into `dir`. The geometry and
/// the compressor map come from `model` (default: the embedded MWM model); when the run's
/// `summary.json` names a different model the figures would be wrong, so that is an error.
pub fn plot_run(dir: &Path, model: Option<&Path>) -> Result<PlotReport, FigureError> {
    let cycles = Table::read(&dir.join("cycles.csv"))?;
    let engine = load_engine(model)?;
    let run_model = run_model_name(dir);
    if let Some(name) = &run_model
        && *name != engine.name
    {
        let given = model.map_or("the embedded default model".to_string(), |p| p.display().to_string());
        return Err(FigureError::Model(format!(
            "{}/summary.json names the model \"{name}\" but {given} is \"{}\": pass --model with the run's model file",
            dir.display(),
            engine.name
        )));
    }
    let mut report = PlotReport::default();
    let title = run_model.unwrap_or_else(|| engine.name.clone());
    let tr = transient::Transient::from_table(&cycles, &title)?;
    report.written.extend(write_figure(&tr, dir, "transient")?);
    let cm = compressor_map::CompressorMapFigure::new(&engine, &cycles)?;
    if cm.trajectory.is_empty() {
        report.notes.push(format!(
            "{}: no compressor_flow_kg_s/compressor_pr columns (a run made before they were recorded): compressor map drawn without the trajectory",
            cycles.file
        ));
    }
    report.written.extend(write_figure(&cm, dir, "compressor_map")?);
    let traces = dir.join("traces.csv");
    if traces.is_file() {
        let pvf = pv::PvFigure::from_table(&Table::read(&traces)?, &engine.geom, engine.v_pc)?;
        report.written.extend(write_figure(&pvf, dir, "pv")?);
    } else {
        report
            .notes
            .push(format!("{} not found (the run was made without --traces): p–V diagram skipped", traces.display()));
    }
    Ok(report)
}

fn load_engine(model: Option<&Path>) -> Result<crate::engine::Engine, FigureError> {
    let err = |e: crate::error::ConfigError| FigureError::Model(e.to_string());
    let (m, dir) = match model {
        Some(p) => {
            (crate::config::load_model(p).map_err(err)?, Some(p.parent().map(Path::to_path_buf).unwrap_or_default()))
        }
        None => (
            crate::config::model_from_str(crate::config::DEFAULT_MODEL_JSON, "(embedded) models/mwm_tbrhs518s.json")
                .map_err(err)?,
            None,
        ),
    };
    crate::engine::Engine::build(&m, dir.as_deref()).map_err(err)
}

/// The model name recorded in `dir/summary.json`, if the file is there and has one.
fn run_model_name(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v.get("model")?.as_str().map(str::to_string)
}

/// Registers the embedded font once (see the module doc for why). Every plotting entry
/// point calls it, since with `ab_glyph` an unregistered family cannot be measured.
pub fn register_fonts() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // Noto Sans parses (it is a fixed, valid TTF); a failure would only leave text out.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, notosans::REGULAR_TTF);
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, notosans::BOLD_TTF);
    });
}

/// A figure drawn identically on any plotters backend.
pub trait Figure {
    /// Size \[px\].
    fn size(&self) -> (u32, u32);
    /// Draws onto `root`; errors as text.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Writes `dir/{stem}.svg` and `dir/{stem}.png`; returns both paths.
pub fn write_figure(fig: &impl Figure, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, FigureError> {
    register_fonts();
    let (w, h) = fig.size();
    let out_err = |p: &Path, message: String| FigureError::Output { path: p.display().to_string(), message };
    let svg_path = dir.join(format!("{stem}.svg"));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        fig.draw(&root).map_err(|m| out_err(&svg_path, m))?;
        root.present().map_err(|e| out_err(&svg_path, e.to_string()))?;
    }
    std::fs::write(&svg_path, svg).map_err(|e| out_err(&svg_path, e.to_string()))?;
    let png_path = dir.join(format!("{stem}.png"));
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        fig.draw(&root).map_err(|m| out_err(&png_path, m))?;
        root.present().map_err(|e| out_err(&png_path, e.to_string()))?;
    }
    write_png(&png_path, &rgb, w, h).map_err(|m| out_err(&png_path, m))?;
    Ok(vec![png_path, svg_path])
}

/// Encodes an 8-bit RGB buffer as PNG.
fn write_png(path: &Path, rgb: &[u8], w: u32, h: u32) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut wr = enc.write_header().map_err(|e| e.to_string())?;
    wr.write_image_data(rgb).map_err(|e| e.to_string())?;
    wr.finish().map_err(|e| e.to_string())
}

/// Error text of a plotters call (for `map_err(msg)?`).
pub(crate) fn msg(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// Axis range around the finite values of `v`, padded by 6 % (a flat or empty series gets
/// a small fixed span, so the axis is never degenerate).
pub(crate) fn padded_range<'a>(v: impl IntoIterator<Item = &'a f64>) -> (f64, f64) {
    let (lo, hi) = v
        .into_iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-9 * hi.abs().max(lo.abs()).max(1e-12) {
        let pad = (0.05 * hi.abs()).max(1e-3);
        (lo - pad, hi + pad)
    } else {
        (lo - 0.06 * span, hi + 0.06 * span)
    }
}

/// Tick label with at most three significant digits and no trailing zeros ("17000",
/// "1.06", "0.3"): plotters' default prints log-axis ticks as "0.30000000000000004".
pub(crate) fn tick(v: &f64) -> String {
    let v = *v;
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let decimals = (2 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if s == "-0" { "0".into() } else { s }
}

/// Colours of the papers' style figures: a few distinct, print-safe ones.
pub(crate) const BLUE: RGBColor = RGBColor(31, 119, 180);
/// Second series.
pub(crate) const RED: RGBColor = RGBColor(214, 39, 40);
/// Third series.
pub(crate) const GREEN: RGBColor = RGBColor(44, 160, 44);
/// Map lines.
pub(crate) const GREY: RGBColor = RGBColor(110, 110, 110);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_short() {
        let t: Vec<String> =
            [17000.0, 1175.0, 1.06, 0.30000000000000004, 0.0, 2.0, -0.5, 1e-4].iter().map(tick).collect();
        assert_eq!(t, ["17000", "1175", "1.06", "0.3", "0", "2", "-0.5", "0.0001"]);
    }

    #[test]
    fn padded_range_is_never_degenerate() {
        assert_eq!(padded_range(&[]), (0.0, 1.0));
        let (a, b) = padded_range(&[2.0, 2.0]);
        assert!(a < 2.0 && b > 2.0);
        let (a, b) = padded_range(&[0.0, 10.0, f64::INFINITY, f64::NAN]);
        assert!((a + 0.6).abs() < 1e-12 && (b - 10.6).abs() < 1e-12);
    }

    struct Dot;
    impl Figure for Dot {
        fn size(&self) -> (u32, u32) {
            (120, 80)
        }
        fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
            root.fill(&WHITE).map_err(msg)?;
            root.draw(&Text::new("axis label", (5, 30), ("sans-serif", 16))).map_err(msg)?;
            Ok(())
        }
    }

    #[test]
    fn writes_a_png_with_rendered_text_and_an_svg() {
        let dir = std::env::temp_dir().join(format!("dieselsim_fig_unit_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = write_figure(&Dot, &dir, "dot").unwrap();
        let png = std::fs::read(&files[0]).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.contains("axis label"));
        // The text is rasterised (not silently dropped): some pixels are not white.
        let mut rgb = vec![0u8; 120 * 80 * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (120, 80)).into_drawing_area();
            Dot.draw(&root).unwrap();
        }
        assert!(rgb.iter().any(|b| *b < 128), "no dark pixel: the font did not render");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
