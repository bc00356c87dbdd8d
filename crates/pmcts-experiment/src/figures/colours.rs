//! The figures' colours: the planners' line colours and the field's blue-to-red colour scale.

use plotters::style::RGBColor;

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

#[cfg(test)]
mod tests {
    use super::*;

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
}
