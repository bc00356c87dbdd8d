//! The PNG back end of every figure (the experiment's and the study's): [`PngBackend`], the
//! embedded font it draws and measures text with, and [`draw_png`], which draws a figure with it.
//!
//! # How figures are rendered
//!
//! Every figure is laid out by plotters, written as SVG by plotters' SVG back end and rasterised
//! to PNG by `resvg` at the figure's pixel size, on a white background; the PNG replaces the file
//! atomically. Text is shaped and drawn by resvg with DejaVu Sans embedded in the binary (the
//! `dejavu` crate, regular and bold), which also stands in for every generic family
//! (`sans-serif`, `serif`, ...), and plotters' layout (label areas, titles, captions) is given the
//! same font's measurements; the curve legends are drawn by the curve figures themselves rather
//! than by plotters, whose legend box is sized by a crude width estimate, so that every label fits
//! its box. So glyphs sit at their exact sub-pixel positions with even spacing, rotated axis
//! descriptions render as well as horizontal text, and figures look the same on every machine:
//! the whole route is pure Rust and needs no system library (no font-kit, fontconfig or
//! FreeType), font file or C/C++ build.
//!
//! Filled rectangles (field cells, the colour bar, backgrounds) sit on whole pixels and are drawn
//! without anti-aliasing, so adjacent cells meet without seams; lines, markers, polygons and
//! text are anti-aliased and centred on pixels, as with a bitmap back end, so that 1-pixel axes
//! and ticks stay sharp. Rendering is deterministic: the same data give byte-identical PNGs.

use crate::error::ExperimentError;
use crate::trials::write_atomically;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendTextStyle, DrawingErrorKind};
use resvg::tiny_skia;
use resvg::usvg;
use resvg::usvg::fontdb;
use std::error::Error;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

/// What drawing a figure returns: plotters' and the back end's errors, boxed.
pub(crate) type DrawResult = Result<(), Box<dyn Error>>;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::temporary_dir;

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
}
