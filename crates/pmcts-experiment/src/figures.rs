//! Figures as PNG: per planner the path over the ground truth and the samples over the final
//! estimate (the paper's Fig. 6 and 9), the error curves with a 95% band across seeds (Fig. 7 and
//! 10), and the hotspot-sample fraction (Fig. 11).
//!
//! Fields are drawn cell by cell on the estimation grid with a blue (low) to red (high) colour
//! scale fixed by the ground truth's range, so that truth and estimate are comparable; cells
//! masked in the ground truth are grey in both panels. Coordinates are shown in kilometres.
//!
//! # How figures are rendered
//!
//! Every figure (these and the study's, see [`PngBackend`] and [`draw_png`]) is laid out by
//! plotters, written as SVG by plotters' SVG back end and rasterised to PNG by `resvg` at the
//! figure's pixel size, on a white background; the PNG replaces the file atomically. Text is
//! shaped and drawn by resvg with DejaVu Sans embedded in the binary (the `dejavu` crate, regular
//! and bold), which also stands in for every generic family (`sans-serif`, `serif`, ...), and
//! plotters' layout (label areas, titles, captions) is given the same font's measurements; the
//! curve legends are drawn here rather than by plotters, whose legend box is sized by a crude
//! width estimate, so that every label fits its box. So glyphs sit at their exact sub-pixel
//! positions with even spacing, rotated axis descriptions render as well as horizontal text, and
//! figures look the same on every machine: the whole route is pure Rust and needs no system
//! library (no font-kit, fontconfig or FreeType), font file or C/C++ build.
//!
//! Filled rectangles (field cells, the colour bar, backgrounds) sit on whole pixels and are drawn
//! without anti-aliasing, so adjacent cells meet without seams; lines, markers, polygons and
//! text are anti-aliased and centred on pixels, as with a bitmap back end, so that 1-pixel axes
//! and ticks stay sharp. Rendering is deterministic: the same data give byte-identical PNGs.

use crate::curves::{CurvePoint, Metric, curve_grid, mean_curve};
use crate::error::ExperimentError;
use crate::trials::{TrialRecord, write_atomically};
use plotters::coord::Shift;
use plotters::coord::combinators::BindKeyPoints;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendTextStyle, DrawingErrorKind};
use pmcts_sim::record::{DecisionRecord, MissionOutcome};
use resvg::tiny_skia;
use resvg::usvg;
use resvg::usvg::fontdb;
use std::error::Error;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

type DrawResult = Result<(), Box<dyn Error>>;

/// File name of the error-curve figure.
pub const ERRORS_FIGURE: &str = "errors.png";
/// File name of the hotspot-fraction figure.
pub const HOTSPOT_FIGURE: &str = "hotspot_fraction.png";

/// File name of a planner's path-and-estimate figure.
#[must_use]
pub fn paths_figure(planner: &str) -> String {
    format!("paths_{planner}.png")
}

/// Line colours of the planners, in configuration order (repeats after eight).
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The colour of planner number `index`.
pub(crate) fn planner_colour(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

/// Key colours of the field scale, from low (blue) to high (red).
const FIELD_SCALE: [(u8, u8, u8); 9] = [
    (49, 54, 149),
    (69, 117, 180),
    (116, 173, 209),
    (171, 217, 233),
    (255, 255, 191),
    (254, 224, 144),
    (253, 174, 97),
    (244, 109, 67),
    (165, 0, 38),
];

/// The colour of `value` on the field scale over `[low, high]` (clamped; grey for NaN).
#[must_use]
pub fn field_colour(value: f64, low: f64, high: f64) -> RGBColor {
    if !value.is_finite() {
        return RGBColor(190, 190, 190);
    }
    let span = high - low;
    let position = if span > 0.0 {
        ((value - low) / span).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let scaled = position * (FIELD_SCALE.len() - 1) as f64;
    let index = (scaled.floor() as usize).min(FIELD_SCALE.len() - 2);
    let weight = scaled - index as f64;
    let (a, b) = (FIELD_SCALE[index], FIELD_SCALE[index + 1]);
    let blend =
        |x: u8, y: u8| (f64::from(x) + weight * (f64::from(y) - f64::from(x))).round() as u8;
    RGBColor(blend(a.0, b.0), blend(a.1, b.1), blend(a.2, b.2))
}

pub(crate) fn figure_error(path: &Path, error: &dyn Error) -> ExperimentError {
    ExperimentError::Figure {
        path: path.to_path_buf(),
        message: error.to_string(),
    }
}

/// Draws every figure into `dir` and returns the files written, in order.
///
/// `planners` gives the planner order; `figure_seed` chooses the trial drawn in the path
/// figures (the lowest seed index present when `figure_seed` has no trial).
///
/// # Errors
/// [`ExperimentError::Figure`] naming the PNG that could not be drawn (e.g. a full disk).
pub fn draw_all(
    dir: &Path,
    planners: &[String],
    records: &[TrialRecord],
    figure_seed: u64,
) -> Result<Vec<PathBuf>, ExperimentError> {
    std::fs::create_dir_all(dir).map_err(|source| ExperimentError::io(dir, source))?;
    register_font()?;
    let mut written = Vec::new();
    for (planner_index, planner) in planners.iter().enumerate() {
        let mut own: Vec<&TrialRecord> = records
            .iter()
            .filter(|record| &record.spec.planner == planner)
            .collect();
        own.sort_by_key(|record| record.spec.seed_index);
        let chosen = own
            .iter()
            .find(|record| record.spec.seed_index == figure_seed)
            .or_else(|| own.first());
        if let Some(record) = chosen {
            let path = dir.join(paths_figure(planner));
            draw_paths(
                &path,
                &record.outcome,
                planner_colour(planner_index),
                record.spec.seed_index,
            )
            .map_err(|error| figure_error(&path, error.as_ref()))?;
            written.push(path);
        }
    }
    let grouped = group_by_planner(planners, records);
    let path = dir.join(ERRORS_FIGURE);
    draw_curves(&path, &grouped, &Metric::ERRORS, (1200, 860))
        .map_err(|error| figure_error(&path, error.as_ref()))?;
    written.push(path);
    let path = dir.join(HOTSPOT_FIGURE);
    draw_curves(&path, &grouped, &[Metric::HotspotFraction], (900, 460))
        .map_err(|error| figure_error(&path, error.as_ref()))?;
    written.push(path);
    Ok(written)
}

/// The decision lists of each planner's trials, in seed order.
fn group_by_planner<'a>(
    planners: &'a [String],
    records: &'a [TrialRecord],
) -> Vec<(&'a str, Vec<&'a [DecisionRecord]>)> {
    planners
        .iter()
        .map(|planner| {
            let mut own: Vec<&TrialRecord> = records
                .iter()
                .filter(|record| &record.spec.planner == planner)
                .collect();
            own.sort_by_key(|record| record.spec.seed_index);
            (
                planner.as_str(),
                own.iter()
                    .map(|record| record.outcome.decisions.as_slice())
                    .collect(),
            )
        })
        .collect()
}

/// The family name the figures' text asks for; it resolves to the embedded DejaVu Sans.
const FONT_FAMILY: &str = "sans-serif";

/// The family name of the embedded font, as its name table gives it.
const EMBEDDED_FAMILY: &str = "DejaVu Sans";

/// The font database of the rasteriser: DejaVu Sans regular and bold, embedded in the binary by
/// the `dejavu` crate (no system fonts are ever loaded), standing in for every generic family so
/// that whatever family plotters writes into the SVG resolves to it. Built once per process.
fn font_database() -> &'static Arc<fontdb::Database> {
    static DATABASE: OnceLock<Arc<fontdb::Database>> = OnceLock::new();
    DATABASE.get_or_init(|| {
        let mut database = fontdb::Database::new();
        for face in [dejavu::sans::regular(), dejavu::sans::bold()] {
            database.load_font_source(fontdb::Source::Binary(Arc::new(face)));
        }
        database.set_sans_serif_family(EMBEDDED_FAMILY);
        database.set_serif_family(EMBEDDED_FAMILY);
        database.set_monospace_family(EMBEDDED_FAMILY);
        database.set_cursive_family(EMBEDDED_FAMILY);
        database.set_fantasy_family(EMBEDDED_FAMILY);
        Arc::new(database)
    })
}

/// Sets up the embedded DejaVu Sans for the figures' text, once per process, and checks that both
/// faces (regular and bold) were parsed, so that figures need no system font library or font
/// file. Drawing sets it up on first use too; calling this first reports a broken font early.
///
/// # Errors
/// [`ExperimentError::Figure`] when the embedded font could not be parsed.
pub(crate) fn register_font() -> Result<(), ExperimentError> {
    let faces = font_database()
        .faces()
        .filter(|face| {
            face.families
                .iter()
                .any(|(family, _)| family == EMBEDDED_FAMILY)
        })
        .count();
    if faces >= 2 {
        Ok(())
    } else {
        Err(ExperimentError::Figure {
            path: PathBuf::new(),
            message: "the embedded DejaVu Sans font could not be parsed".to_owned(),
        })
    }
}

/// The figures' text style: the embedded sans-serif font at `size` (plotters' font size: an em
/// of `size / 1.24` pixels).
pub(crate) fn font(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT_FAMILY, size).into_font())
}

/// Parsing options of the rasteriser: the embedded font database, DejaVu Sans by default.
fn svg_options() -> usvg::Options<'static> {
    usvg::Options {
        fontdb: Arc::clone(font_database()),
        font_family: EMBEDDED_FAMILY.to_owned(),
        ..usvg::Options::default()
    }
}

/// Draws a figure of `size` pixels with `draw` and writes it to `path` as PNG (see the module
/// docs for how); nothing is written when `draw` fails.
///
/// # Errors
/// The error of `draw`, or of rasterising or writing the figure.
pub(crate) fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<PngBackend, Shift>) -> DrawResult,
) -> DrawResult {
    let root = PngBackend::new(path, size).into_drawing_area();
    draw(&root)?;
    root.present()?;
    Ok(())
}

/// Which coordinate convention a run of SVG elements is drawn in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Layer {
    /// No element yet.
    Empty,
    /// Filled rectangles and pixels: the integer coordinates are pixel corners, so the shapes
    /// cover whole pixels; drawn without anti-aliasing (`shape-rendering="crispEdges"`).
    Fills,
    /// Everything else: the integer coordinates are pixel centres (shifted by half a pixel), as
    /// in a bitmap back end, so that 1-pixel lines cover one pixel row or column.
    Strokes,
}

impl Layer {
    fn opening(self) -> &'static str {
        match self {
            Self::Empty => "",
            Self::Fills => "<g shape-rendering=\"crispEdges\">\n",
            Self::Strokes => "<g transform=\"translate(0.5 0.5)\">\n",
        }
    }
}

/// A plotters drawing back end that writes a PNG: every element is serialised by plotters' SVG
/// back end into an in-memory SVG document, which [`present`](DrawingBackend::present)
/// rasterises with resvg at the same pixel size on white and writes to the path atomically
/// (through a temporary file in the same directory). Nothing is written unless `present` is
/// called. Text is measured with the embedded font the rasteriser draws it with, so that
/// plotters' layout fits the text as drawn.
pub(crate) struct PngBackend {
    path: PathBuf,
    size: (u32, u32),
    /// The SVG elements drawn so far, in runs of [`Layer`] groups.
    body: String,
    layer: Layer,
    /// A one-element SVG document from plotters' SVG back end, reused between elements.
    scratch: String,
    /// The lengths of the head and the tail that plotters' SVG back end puts around elements.
    frame: (usize, usize),
    presented: bool,
}

impl fmt::Debug for PngBackend {
    fn fmt(&self, formatter: &mut fmt::Formatter<'_>) -> fmt::Result {
        formatter
            .debug_struct("PngBackend")
            .field("path", &self.path)
            .field("size", &self.size)
            .field("presented", &self.presented)
            .finish_non_exhaustive()
    }
}

type BackendResult<T = ()> = Result<T, DrawingErrorKind<io::Error>>;

impl PngBackend {
    /// A back end for a PNG of `size` pixels (width, height) at `path`.
    pub(crate) fn new(path: &Path, size: (u32, u32)) -> Self {
        let mut empty = String::new();
        let _ = SVGBackend::with_string(&mut empty, size).present();
        let head = empty.find('\n').map_or(empty.len(), |newline| newline + 1);
        Self {
            path: path.to_path_buf(),
            size,
            body: String::new(),
            layer: Layer::Empty,
            scratch: empty.clone(),
            frame: (head, empty.len() - head),
            presented: false,
        }
    }

    /// Serialises what `draw` draws on plotters' SVG back end and appends it to `layer`.
    fn push(
        &mut self,
        layer: Layer,
        draw: impl FnOnce(&mut SVGBackend<'_>) -> BackendResult,
    ) -> BackendResult {
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.clear();
        let drawn = {
            let mut svg = SVGBackend::with_string(&mut scratch, self.size);
            draw(&mut svg).and_then(|()| svg.present())
        };
        let (head, tail) = self.frame;
        if drawn.is_ok() && scratch.len() > head + tail {
            if self.layer != layer {
                if self.layer != Layer::Empty {
                    self.body.push_str("</g>\n");
                }
                self.body.push_str(layer.opening());
                self.layer = layer;
            }
            append_element(&mut self.body, &scratch[head..scratch.len() - tail]);
        }
        self.scratch = scratch;
        drawn
    }

    /// The complete SVG document.
    fn document(&self) -> String {
        let (width, height) = self.size;
        let mut document = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" \
             viewBox=\"0 0 {width} {height}\">\n"
        );
        document.push_str(&self.body);
        if self.layer != Layer::Empty {
            document.push_str("</g>\n");
        }
        document.push_str("</svg>\n");
        document
    }

    /// The figure as PNG bytes.
    fn rasterise(&self) -> Result<Vec<u8>, String> {
        let (width, height) = self.size;
        let tree = usvg::Tree::from_str(&self.document(), &svg_options())
            .map_err(|error| format!("the figure's SVG could not be parsed: {error}"))?;
        let mut pixmap = tiny_skia::Pixmap::new(width, height)
            .ok_or_else(|| format!("a figure cannot be {width} x {height} pixels"))?;
        pixmap.fill(tiny_skia::Color::WHITE);
        resvg::render(
            &tree,
            tiny_skia::Transform::identity(),
            &mut pixmap.as_mut(),
        );
        pixmap
            .encode_png()
            .map_err(|error| format!("the figure could not be encoded as PNG: {error}"))
    }
}

/// Appends SVG `element`s written by plotters to `out`, with each `opacity` attribute (plotters
/// writes the colour's alpha so) turned into `fill-opacity` and `stroke-opacity`, and dropped
/// where it is 1. Each element is one shape with either a fill or a stroke (or one text), which
/// the two render exactly as `opacity` does, but without the off-screen layer that `opacity`
/// costs per element (translucent bands, light grid lines): it makes the curve figures about a
/// third faster to rasterise.
fn append_element(out: &mut String, element: &str) {
    const OPACITY: &str = " opacity=\"";
    let mut rest = element;
    while let Some(at) = rest.find(OPACITY) {
        let start = at + OPACITY.len();
        let Some(length) = rest[start..].find('"') else {
            break;
        };
        out.push_str(&rest[..at]);
        let value = &rest[start..start + length];
        if value != "1" {
            out.push_str(" fill-opacity=\"");
            out.push_str(value);
            out.push_str("\" stroke-opacity=\"");
            out.push_str(value);
            out.push('"');
        }
        rest = &rest[start + length + 1..];
    }
    out.push_str(rest);
}

fn drawing_error(message: String) -> DrawingErrorKind<io::Error> {
    DrawingErrorKind::DrawingError(io::Error::other(message))
}

/// The size plotters lays `text` out with: the advance width of the text as resvg shapes it with
/// the embedded font (so that label areas, titles and captions fit the text as drawn), and the
/// height of an em (as plotters' FreeType-based `ttf` text back end measures it).
fn measure_text<S: BackendTextStyle>(text: &str, style: &S) -> BackendResult<(u32, u32)> {
    let em = style.size() / 1.24;
    let height = em.round() as u32;
    if text.is_empty() {
        return Ok((0, height));
    }
    // The text as plotters' SVG back end writes it, in a document just large enough for it.
    let extent = (em * (text.chars().count() as f64 + 2.0)).ceil() as u32 + 16;
    let mut document = String::new();
    {
        let mut svg = SVGBackend::with_string(&mut document, (extent, extent));
        svg.draw_text(text, &MeasuredText(style), (0, extent as i32 / 2))?;
        svg.present()?;
    }
    let tree = usvg::Tree::from_str(&document, &svg_options())
        .map_err(|error| drawing_error(format!("text could not be measured: {error}")))?;
    let width = first_text(tree.root()).map_or(0.0, |text| text.bounding_box().width());
    Ok((f64::from(width).ceil() as u32, height))
}

/// The first text node of `group`, depth first.
fn first_text(group: &usvg::Group) -> Option<&usvg::Text> {
    group.children().iter().find_map(|node| match node {
        usvg::Node::Text(text) => Some(text.as_ref()),
        usvg::Node::Group(group) => first_text(group),
        _ => None,
    })
}

/// A text style as measured: the family, size and weight of `S`, unrotated, left-aligned and
/// black, so that the measured bounding box is the text's own.
struct MeasuredText<'a, S>(&'a S);

impl<S: BackendTextStyle> BackendTextStyle for MeasuredText<'_, S> {
    type FontError = S::FontError;

    fn size(&self) -> f64 {
        self.0.size()
    }

    fn style(&self) -> FontStyle {
        self.0.style()
    }

    fn anchor(&self) -> Pos {
        Pos::new(HPos::Left, VPos::Center)
    }

    fn family(&self) -> FontFamily<'_> {
        self.0.family()
    }

    fn layout_box(&self, text: &str) -> Result<((i32, i32), (i32, i32)), Self::FontError> {
        self.0.layout_box(text)
    }

    fn draw<E, DrawFunc: FnMut(i32, i32, BackendColor) -> Result<(), E>>(
        &self,
        text: &str,
        pos: BackendCoord,
        draw: DrawFunc,
    ) -> Result<Result<(), E>, Self::FontError> {
        self.0.draw(text, pos, draw)
    }
}

impl DrawingBackend for PngBackend {
    type ErrorType = io::Error;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> BackendResult {
        Ok(())
    }

    fn present(&mut self) -> BackendResult {
        if !self.presented {
            let png = self.rasterise().map_err(drawing_error)?;
            write_atomically(&self.path, &png).map_err(|error| drawing_error(error.to_string()))?;
            self.presented = true;
        }
        Ok(())
    }

    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> BackendResult {
        self.push(Layer::Fills, |svg| svg.draw_pixel(point, color))
    }

    fn draw_line<S: plotters_backend::BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> BackendResult {
        self.push(Layer::Strokes, |svg| svg.draw_line(from, to, style))
    }

    fn draw_rect<S: plotters_backend::BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> BackendResult {
        let layer = if fill { Layer::Fills } else { Layer::Strokes };
        self.push(layer, |svg| {
            svg.draw_rect(upper_left, bottom_right, style, fill)
        })
    }

    fn draw_path<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> BackendResult {
        self.push(Layer::Strokes, |svg| svg.draw_path(path, style))
    }

    fn draw_circle<S: plotters_backend::BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> BackendResult {
        self.push(Layer::Strokes, |svg| {
            svg.draw_circle(center, radius, style, fill)
        })
    }

    fn fill_polygon<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vertices: I,
        style: &S,
    ) -> BackendResult {
        self.push(Layer::Strokes, |svg| svg.fill_polygon(vertices, style))
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> BackendResult {
        self.push(Layer::Strokes, |svg| svg.draw_text(text, style, pos))
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> BackendResult<(u32, u32)> {
        measure_text(text, style)
    }
}

fn draw_paths(
    path: &Path,
    outcome: &MissionOutcome,
    colour: RGBColor,
    seed_index: u64,
) -> DrawResult {
    draw_png(path, (1200, 560), |root| {
        root.fill(&WHITE)?;
        let root = root.titled(
            &format!(
                "{} (seed {seed_index}, {} samples)",
                outcome.planner,
                outcome.samples.len()
            ),
            font(24),
        )?;
        let (panels, scale_area) = root.split_horizontally(1080);
        let (left, right) = panels.split_horizontally(540);
        let finite = outcome
            .ground_truth
            .iter()
            .copied()
            .filter(|value| value.is_finite());
        let (low, high) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        let (low, high) = if low <= high { (low, high) } else { (0.0, 1.0) };

        let mut truth = field_chart(&left, outcome, "ground truth and path")?;
        draw_field(&mut truth, outcome, &outcome.ground_truth, low, high)?;
        let track: Vec<(f64, f64)> = outcome
            .path
            .iter()
            .map(|pose| (pose[0] / 1000.0, pose[1] / 1000.0))
            .collect();
        truth.draw_series(LineSeries::new(
            track.iter().copied(),
            BLACK.stroke_width(2),
        ))?;
        if let Some(start) = track.first() {
            truth.draw_series(std::iter::once(Circle::new(*start, 6, colour.filled())))?;
        }
        if let Some(end) = outcome.path.last() {
            let extent = ((outcome.grid.x_max - outcome.grid.x_min) / 1000.0).abs();
            truth.draw_series(std::iter::once(arrow(*end, 0.035 * extent, colour)))?;
        }

        let mut estimate = field_chart(&right, outcome, "samples and final estimate")?;
        draw_field(&mut estimate, outcome, &outcome.final_mean, low, high)?;
        estimate.draw_series(
            outcome
                .samples
                .iter()
                .map(|sample| Cross::new((sample.x / 1000.0, sample.y / 1000.0), 3, BLACK)),
        )?;

        draw_colour_bar(&scale_area, low, high)?;
        Ok(())
    })
}

type FieldChart<'a> = ChartContext<
    'a,
    PngBackend,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn field_chart<'a>(
    area: &'a DrawingArea<PngBackend, Shift>,
    outcome: &MissionOutcome,
    caption: &str,
) -> Result<FieldChart<'a>, Box<dyn Error>> {
    let grid = outcome.grid;
    let mut chart = ChartBuilder::on(area)
        .caption(caption, font(19))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(50)
        .build_cartesian_2d(
            grid.x_min / 1000.0..grid.x_max / 1000.0,
            grid.y_min / 1000.0..grid.y_max / 1000.0,
        )?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (km)")
        .y_desc("y (km)")
        .label_style(font(14))
        .axis_desc_style(font(16))
        .draw()?;
    Ok(chart)
}

fn draw_field(
    chart: &mut FieldChart<'_>,
    outcome: &MissionOutcome,
    values: &[f64],
    low: f64,
    high: f64,
) -> DrawResult {
    let grid = outcome.grid;
    let cell_width = (grid.x_max - grid.x_min) / grid.cols.max(1) as f64 / 1000.0;
    let cell_height = (grid.y_max - grid.y_min) / grid.rows.max(1) as f64 / 1000.0;
    let (x0, y0) = (grid.x_min / 1000.0, grid.y_min / 1000.0);
    chart.draw_series((0..grid.rows).flat_map(|row| {
        (0..grid.cols).map(move |col| {
            let cell = row * grid.cols + col;
            // Masked cells of the ground truth are grey in both panels: no metric uses them.
            let masked = outcome
                .ground_truth
                .get(cell)
                .is_none_or(|truth| truth.is_nan());
            let value = if masked {
                f64::NAN
            } else {
                values.get(cell).copied().unwrap_or(f64::NAN)
            };
            let corner = (x0 + col as f64 * cell_width, y0 + row as f64 * cell_height);
            let opposite = (corner.0 + cell_width, corner.1 + cell_height);
            Rectangle::new([corner, opposite], field_colour(value, low, high).filled())
        })
    }))?;
    Ok(())
}

/// A filled triangle at `pose` (`[x, y, theta]` in metres) pointing along the heading.
fn arrow(pose: [f64; 3], size: f64, colour: RGBColor) -> Polygon<(f64, f64)> {
    let (x, y, theta) = (pose[0] / 1000.0, pose[1] / 1000.0, pose[2]);
    let point = |along: f64, across: f64| {
        (
            x + along * theta.cos() - across * theta.sin(),
            y + along * theta.sin() + across * theta.cos(),
        )
    };
    let tip = point(size, 0.0);
    let left = point(-0.6 * size, 0.55 * size);
    let right = point(-0.6 * size, -0.55 * size);
    Polygon::new(vec![tip, left, right], colour.filled())
}

fn draw_colour_bar(area: &DrawingArea<PngBackend, Shift>, low: f64, high: f64) -> DrawResult {
    let (low, high) = if high > low {
        (low, high)
    } else {
        (low - 0.5, low + 0.5)
    };
    let mut chart = ChartBuilder::on(area)
        .margin_top(42)
        .margin_bottom(52)
        .margin_right(10)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..1.0, low..high)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .label_style(font(13))
        .draw()?;
    let steps = 100;
    chart.draw_series((0..steps).map(|step| {
        let from = low + (high - low) * f64::from(step) / f64::from(steps);
        let to = low + (high - low) * f64::from(step + 1) / f64::from(steps);
        Rectangle::new(
            [(0.0, from), (1.0, to)],
            field_colour(0.5 * (from + to), low, high).filled(),
        )
    }))?;
    Ok(())
}

fn draw_curves(
    path: &Path,
    grouped: &[(&str, Vec<&[DecisionRecord]>)],
    metrics: &[Metric],
    size: (u32, u32),
) -> DrawResult {
    let max_samples = grouped
        .iter()
        .flat_map(|(_, trials)| trials.iter())
        .filter_map(|decisions| decisions.last().map(|record| record.samples))
        .max()
        .unwrap_or(0);
    let grid = curve_grid(max_samples);
    draw_png(path, size, |root| {
        root.fill(&WHITE)?;
        let seeds = grouped
            .iter()
            .map(|(_, trials)| trials.len())
            .max()
            .unwrap_or(0);
        let title = if metrics.len() == 1 {
            format!(
                "{} (mean and 95% interval of the mean over {seeds} seeds)",
                metrics[0].title()
            )
        } else {
            format!(
                "errors on the estimation grid, log scale (mean and 95% interval of the mean over {seeds} seeds)"
            )
        };
        let root = root.titled(&title, font(21))?;
        let panels = if metrics.len() == 1 {
            vec![root.clone()]
        } else {
            let columns = 2;
            root.split_evenly((metrics.len().div_ceil(columns), columns))
        };
        let right = max_samples.max(1) as f64;
        for (metric, area) in metrics.iter().zip(panels.iter()) {
            let curves: Vec<(usize, &str, Vec<CurvePoint>)> = grouped
                .iter()
                .enumerate()
                .map(|(index, (planner, trials))| {
                    (index, *planner, mean_curve(trials, *metric, &grid))
                })
                .collect();
            let finite = |value: &f64| value.is_finite();
            let highest = curves
                .iter()
                .flat_map(|(_, _, curve)| curve.iter().map(|point| point.high))
                .filter(finite)
                .fold(0.0_f64, f64::max);
            let caption = (metrics.len() > 1).then(|| metric.title());
            if metric.higher_is_better() {
                // A fraction: a linear axis over [0, 1].
                let panel = Panel {
                    caption,
                    metric: *metric,
                    right,
                    legend_at_top: false,
                };
                panel.draw(area, 0.0..highest.max(1.0), &curves)?;
            } else {
                // Errors fall by orders of magnitude over a mission: a logarithmic axis shows the
                // late-mission differences. The band's lower edge is clipped at the axis' bottom.
                let lowest = curves
                    .iter()
                    .flat_map(|(_, _, curve)| {
                        curve.iter().flat_map(|point| [point.low, point.mean])
                    })
                    .filter(|value| value.is_finite() && *value > 0.0)
                    .fold(f64::INFINITY, f64::min);
                let (bottom, top) = if lowest.is_finite() && highest > lowest {
                    (0.8 * lowest, 1.25 * highest)
                } else {
                    (1e-3, 1.0)
                };
                let panel = Panel {
                    caption,
                    metric: *metric,
                    right,
                    legend_at_top: true,
                };
                panel.draw(
                    area,
                    (bottom..top)
                        .log_scale()
                        .with_key_points(log_ticks(bottom, top)),
                    &curves,
                )?;
            }
        }
        Ok(())
    })
}

/// One panel of a curve figure.
struct Panel<'a> {
    caption: Option<&'a str>,
    metric: Metric,
    right: f64,
    /// Whether the legend sits in the upper (else the lower) right corner.
    legend_at_top: bool,
}

impl Panel<'_> {
    fn draw<Y>(
        self,
        area: &DrawingArea<PngBackend, Shift>,
        y_range: Y,
        curves: &[(usize, &str, Vec<CurvePoint>)],
    ) -> DrawResult
    where
        Y: AsRangedCoord<Value = f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let mut builder = ChartBuilder::on(area);
        if let Some(caption) = self.caption {
            builder.caption(caption, font(19));
        }
        let mut chart = builder
            .margin(14)
            .margin_right(30)
            .x_label_area_size(42)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..self.right, y_range)?;
        let (bottom, top) = {
            let range = chart.y_range();
            (range.start, range.end)
        };
        chart
            .configure_mesh()
            .x_label_formatter(&|samples| format!("{samples:.0}"))
            .y_label_formatter(&|value| significant_label(*value))
            .max_light_lines(4)
            .x_desc("samples")
            .y_desc(self.metric.title())
            .label_style(font(14))
            .axis_desc_style(font(16))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let clip = |value: f64| value.clamp(bottom, top);
        let mut legend = Vec::new();
        for (index, planner, curve) in curves {
            if curve.is_empty() {
                continue;
            }
            let colour = planner_colour(*index);
            let mut band: Vec<(f64, f64)> = curve
                .iter()
                .map(|point| (point.samples as f64, clip(point.high)))
                .collect();
            band.extend(
                curve
                    .iter()
                    .rev()
                    .map(|point| (point.samples as f64, clip(point.low))),
            );
            chart.draw_series(std::iter::once(Polygon::new(
                band,
                colour.mix(0.2).filled(),
            )))?;
            chart.draw_series(LineSeries::new(
                curve
                    .iter()
                    .map(|point| (point.samples as f64, clip(point.mean))),
                colour.stroke_width(3),
            ))?;
            legend.push((*planner, colour));
        }
        draw_legend(
            &chart.plotting_area().strip_coord_spec(),
            &legend,
            self.legend_at_top,
        )
    }
}

/// The legend of a curve panel: per planner its line and label, on a translucent white box with a
/// black border, in the upper or lower right corner of the plotting `area`. The layout is
/// plotters' series labels' (10-pixel margins, 30 pixels for the line, lines 1.25 font sizes
/// apart, rounded up to whole pixels), but the box is sized by the labels' widths as drawn, so
/// that any label fits it.
fn draw_legend(
    area: &DrawingArea<PngBackend, Shift>,
    entries: &[(&str, RGBColor)],
    at_top: bool,
) -> DrawResult {
    const FONT_SIZE: u32 = 14;
    const MARGIN: i32 = 10;
    const LINE_AREA: i32 = 30;
    if entries.is_empty() {
        return Ok(());
    }
    let style = font(FONT_SIZE);
    let mut text_width = 0;
    let mut text_height = 0;
    for (label, _) in entries {
        let (width, height) = area.estimate_text_size(label, &style)?;
        text_width = text_width.max(width as i32);
        text_height = text_height.max(height as i32);
    }
    // Whole pixels apart, so that the lines are evenly spaced.
    let step = (FONT_SIZE as i32 * 5 + 3) / 4;
    let line_top = |line: usize| line as i32 * step + MARGIN;
    let width = text_width + LINE_AREA + 2 * MARGIN;
    let height = line_top(entries.len() - 1) + text_height + MARGIN;
    let (area_width, area_height) = area.dim_in_pixel();
    let x = area_width as i32 - width - 5;
    let y = if at_top {
        5
    } else {
        area_height as i32 - height - 5
    };
    let corners = [(x, y), (x + width, y + height)];
    area.draw(&Rectangle::new(corners, WHITE.mix(0.85).filled()))?;
    area.draw(&Rectangle::new(corners, BLACK))?;
    for (line, (label, colour)) in entries.iter().enumerate() {
        let top = y + line_top(line);
        let middle = top + text_height / 2;
        area.draw(&PathElement::new(
            vec![(x + MARGIN, middle), (x + MARGIN + 24, middle)],
            colour.stroke_width(3),
        ))?;
        area.draw(&Text::new(
            *label,
            (x + MARGIN + LINE_AREA, top),
            style.clone(),
        ))?;
    }
    Ok(())
}

/// Ticks of a logarithmic axis: 1, 2 and 5 times the powers of ten within `[bottom, top]`.
fn log_ticks(bottom: f64, top: f64) -> Vec<f64> {
    let mut ticks = Vec::new();
    let (first, last) = (bottom.log10().floor() as i32, top.log10().ceil() as i32);
    for exponent in first..=last {
        for mantissa in [1.0, 2.0, 5.0] {
            let tick = mantissa * 10_f64.powi(exponent);
            if (bottom..=top).contains(&tick) {
                ticks.push(tick);
            }
        }
    }
    ticks
}

/// An axis label: up to three significant digits, without trailing zeros.
fn significant_label(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return "0".to_owned();
    }
    let magnitude = value.abs().log10().floor() as i32;
    let decimals = (2 - magnitude).clamp(0, 10) as usize;
    let text = format!("{value:.decimals$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{synthetic_outcome, temporary_dir};
    use crate::trials::TrialSpec;

    #[test]
    fn field_colours_run_from_blue_to_red_and_grey_for_nan() {
        assert_eq!(field_colour(0.0, 0.0, 1.0), RGBColor(49, 54, 149));
        assert_eq!(field_colour(1.0, 0.0, 1.0), RGBColor(165, 0, 38));
        assert_eq!(field_colour(-5.0, 0.0, 1.0), field_colour(0.0, 0.0, 1.0));
        assert_eq!(field_colour(0.5, 0.0, 1.0), RGBColor(255, 255, 191));
        assert_eq!(field_colour(f64::NAN, 0.0, 1.0), RGBColor(190, 190, 190));
        // Halfway between the first two key colours.
        assert_eq!(field_colour(1.0 / 16.0, 0.0, 1.0), RGBColor(59, 86, 165));
    }

    #[test]
    fn log_ticks_are_one_two_five_decades_inside_the_range() {
        assert_eq!(log_ticks(0.015, 0.6), [0.02, 0.05, 0.1, 0.2, 0.5]);
        assert_eq!(log_ticks(1.0, 10.0), [1.0, 2.0, 5.0, 10.0]);
        assert_eq!(significant_label(0.05), "0.05");
        assert_eq!(significant_label(0.125), "0.125");
        assert_eq!(significant_label(200.0), "200");
    }

    #[test]
    fn text_is_measured_with_the_embedded_font() {
        register_font().unwrap();
        // DejaVu Sans advances of "lawnmower": 5.773 em, at 14 / 1.24 pixels per em.
        let (width, height) = measure_text("lawnmower", &font(14)).unwrap();
        assert!((65..=66).contains(&width), "width {width}");
        assert_eq!(height, 11);
        let bold = TextStyle::from((FONT_FAMILY, 14, FontStyle::Bold).into_font());
        let (bold, _) = measure_text("lawnmower", &bold).unwrap();
        assert!(
            bold > width,
            "bold {bold} is not wider than regular {width}"
        );
        assert_eq!(measure_text("", &font(14)).unwrap(), (0, 11));
    }

    #[test]
    fn element_opacity_becomes_fill_and_stroke_opacity() {
        let mut out = String::new();
        append_element(
            &mut out,
            "<line opacity=\"0.2\" stroke=\"#000000\"/>\n<rect x=\"1\" opacity=\"1\" fill=\"#FFFFFF\"/>\n",
        );
        assert_eq!(
            out,
            "<line fill-opacity=\"0.2\" stroke-opacity=\"0.2\" stroke=\"#000000\"/>\n<rect x=\"1\" fill=\"#FFFFFF\"/>\n"
        );
    }

    #[test]
    fn cells_tile_without_seams_and_thin_lines_stay_one_pixel_wide() {
        let dir = temporary_dir("figure-pixels");
        let path = dir.join("pixels.png");
        draw_png(&path, (40, 30), |root| {
            root.fill(&WHITE)?;
            root.draw(&Rectangle::new([(0, 0), (10, 10)], RED.filled()))?;
            root.draw(&Rectangle::new([(10, 0), (20, 10)], BLUE.filled()))?;
            root.draw(&PathElement::new(vec![(0, 15), (30, 15)], BLACK))?;
            root.draw(&Text::new("Hg", (22, 0), font(14)))?;
            Ok(())
        })
        .unwrap();
        let pixmap = tiny_skia::Pixmap::load_png(&path).unwrap();
        let pixel = |x: u32, y: u32| {
            let colour = pixmap.pixel(x, y).unwrap();
            (colour.red(), colour.green(), colour.blue())
        };
        assert_eq!(pixel(9, 5), (255, 0, 0));
        assert_eq!(pixel(10, 5), (0, 0, 255));
        assert_eq!(pixel(19, 9), (0, 0, 255));
        assert_eq!(pixel(20, 5), (255, 255, 255));
        assert_eq!(pixel(5, 10), (255, 255, 255));
        assert_eq!(pixel(5, 15), (0, 0, 0));
        assert_eq!(pixel(5, 14), (255, 255, 255));
        assert_eq!(pixel(5, 16), (255, 255, 255));
        // The text is drawn: some pixels right of the cells are dark.
        let dark = (22..40)
            .flat_map(|x| (0..14).map(move |y| (x, y)))
            .filter(|&(x, y)| pixel(x, y).0 < 100)
            .count();
        assert!(dark > 10, "only {dark} dark pixels of text");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(
            &bytes[..8],
            b"\x89PNG\r\n\x1a\n",
            "{} is not a PNG",
            path.display()
        );
        let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        (width, height)
    }

    #[test]
    fn every_figure_is_drawn_as_a_png_of_the_declared_size() {
        let dir = temporary_dir("figures");
        let planners = vec!["information_mcts".to_owned(), "pareto_mcts".to_owned()];
        let mut records = Vec::new();
        for (planner_index, planner) in planners.iter().enumerate() {
            for seed_index in 0..3 {
                let mut outcome = synthetic_outcome(planner, seed_index, 60, 6, 6);
                outcome.ground_truth[0] = f64::NAN;
                records.push(TrialRecord {
                    experiment: "e".to_owned(),
                    config_hash: "h".to_owned(),
                    spec: TrialSpec {
                        trial_index: seed_index * 2 + planner_index as u64,
                        planner_index,
                        planner: planner.clone(),
                        seed_index,
                        world_seed: 0,
                        trial_seed: 0,
                    },
                    outcome,
                });
            }
        }
        let written = draw_all(&dir, &planners, &records, 1).unwrap();
        let names: Vec<String> = written
            .iter()
            .map(|path| path.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "paths_information_mcts.png",
                "paths_pareto_mcts.png",
                "errors.png",
                "hotspot_fraction.png"
            ]
        );
        assert_eq!(png_size(&written[0]), (1200, 560));
        assert_eq!(png_size(&written[2]), (1200, 860));
        assert_eq!(png_size(&written[3]), (900, 460));
        // Drawing is deterministic: the same records give the same bytes.
        let first: Vec<Vec<u8>> = written
            .iter()
            .map(|path| std::fs::read(path).unwrap())
            .collect();
        let again = draw_all(&dir, &planners, &records, 1).unwrap();
        let second: Vec<Vec<u8>> = again
            .iter()
            .map(|path| std::fs::read(path).unwrap())
            .collect();
        assert!(
            first == second,
            "figures differ between two draws of the same records"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
