//! Pictures of a solve as SVG: the plan on the plane (`plan`) and the convergence curve
//! (`convergence`), for the API, the CLI and anyone who would rather look than read JSON.
//!
//! The documents are element trees of the `svg` crate, so escaping and nesting are its business;
//! this module decides geometry, rounding and style. Drawn things carry classes and `data-*`
//! attributes (`route`, `depot`, `tasks`, `point`) so tests and scripts can count them.

pub mod convergence;
pub mod plan;

/// Rounds a canvas coordinate to a tenth of a pixel: on a canvas about 1000 px wide nothing
/// finer shows, and every digit dropped is a byte saved per coordinate of a large plan.
fn px(v: f64) -> f32 {
    ((v * 10.0).round() / 10.0) as f32
}

/// A colour per agent: hues a golden angle apart (so agents next to each other in the list
/// differ clearly) at two lightnesses (so a thousand agents still differ from their neighbours
/// in hue order).
fn agent_colour(i: usize) -> String {
    let hue = (i as f64 * 137.507_764) % 360.0;
    let lightness = if i.is_multiple_of(2) { 0.42 } else { 0.56 };
    hsl_hex(hue, 0.72, lightness)
}

fn hsl_hex(h: f64, s: f64, l: f64) -> String {
    let c = (1.0 - (2.0 * l - 1.0).abs()) * s;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let m = l - c / 2.0;
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let byte = |v: f64| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    format!("#{:02x}{:02x}{:02x}", byte(r), byte(g), byte(b))
}

/// A cost with six significant digits: enough to compare plans by eye, without the noise of
/// the full float.
fn cost(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (5 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
    format!("{v:.digits$}")
}

/// About `n` round tick values (1, 2 or 5 × 10^k apart) covering `lo..=hi`, and how many
/// decimals their labels need.
fn ticks(lo: f64, hi: f64, n: usize) -> (Vec<f64>, usize) {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return (vec![lo], 0);
    }
    let raw = span / n.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|f| f * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude);
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let scale = 10f64.powi(decimals as i32);
    let values = (first..=last)
        .map(|i| (i as f64 * step * scale).round() / scale)
        .collect();
    (values, decimals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_inside_the_range() {
        let (t, d) = ticks(0.0, 1.0, 5);
        assert_eq!(t, vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        assert_eq!(d, 1);
        let (t, d) = ticks(1234.0, 1876.0, 5);
        assert_eq!(t, vec![1400.0, 1600.0, 1800.0]);
        assert_eq!(d, 0);
        assert_eq!(ticks(3.0, 3.0, 5).0, vec![3.0]);
    }

    #[test]
    fn costs_keep_six_significant_digits() {
        assert_eq!(cost(123.456789), "123.457");
        assert_eq!(cost(1234567.8), "1234568");
        assert_eq!(cost(0.5), "0.500000");
        assert_eq!(cost(0.0), "0");
    }

    #[test]
    fn colours_are_hex_and_neighbours_differ() {
        let a = agent_colour(0);
        assert!(a.starts_with('#') && a.len() == 7, "{a}");
        assert_ne!(agent_colour(1), agent_colour(2));
        assert_eq!(px(12.34), 12.3);
    }
}
