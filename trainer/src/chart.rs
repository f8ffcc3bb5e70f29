//! A grouped bar chart as a PNG, for the experiment's result: one group per camera (and "all"),
//! one bar per (C_t or not) × (seen or unseen lenses), with the spread over seeds as error bars.
//!
//! Text goes through plotters' `ab_glyph` backend with a font read at run time from the usual
//! system paths (or `SVDIST_FONT`), so that no font library has to be built or linked. Where no
//! font is found the chart is still written, bars, axes and error bars only, without any text:
//! the report's table carries the numbers, and a missing font should not fail an hour's run.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use svdist_camera::write_atomic;

use crate::error::TrainError;

/// One bar: a mean and its spread (drawn as an error bar where > 0). A mean that is not finite
/// (a cell with no runs) leaves a gap rather than a bar of height zero, which would read as a
/// perfect score.
#[derive(Clone, Debug)]
pub struct Bar {
    pub label: String,
    pub mean: f64,
    pub spread: f64,
}

/// Bars side by side under one name on the x axis (a camera: FV, MVL, MVR, RV, or "all").
#[derive(Clone, Debug)]
pub struct Group {
    pub name: String,
    pub bars: Vec<Bar>,
}

/// Bar `i` of every group is drawn in `PALETTE[i % 4]`, and the legend names it after the first
/// group's bar `i`. The order fits the experiment's bars, seen with C_t, seen without, unseen with,
/// unseen without: hue tells C_t (blue) from no C_t (orange), shade tells seen lenses (dark) from
/// unseen ones (light), so that the comparison the experiment is about stands side by side.
pub const PALETTE: [RGBColor; 4] = [
    RGBColor(31, 94, 168),
    RGBColor(204, 85, 0),
    RGBColor(130, 178, 230),
    RGBColor(250, 178, 110),
];

const HEIGHT: u32 = 540;

/// Wide enough that four bars per group keep room for their value labels.
fn width(groups: usize) -> u32 {
    (160 + 180 * groups as u32).max(640)
}

/// Draws the chart and writes it to `path` as an RGB PNG, atomically (encoded in memory first, so
/// that an interrupted run never leaves half a file where a chart was).
pub fn bar_chart(title: &str, y_label: &str, groups: &[Group], path: &Path) -> Result<(), TrainError> {
    let (w, h, rgb) = render(title, y_label, groups, font_loaded())
        .map_err(|e| TrainError::io(path, format!("drawing the chart: {e}")))?;
    let png = svdist_datasets::writer::encode_rgb_png(w, h, &rgb);
    write_atomic(path, &png).map_err(|e| TrainError::io(path, e))
}

/// Registers the first system font found as plotters' "sans-serif", once per process; whether
/// text can be drawn.
fn font_loaded() -> bool {
    static LOADED: OnceLock<bool> = OnceLock::new();
    *LOADED.get_or_init(|| {
        const CANDIDATES: [&str; 9] = [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
            "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
            "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
            "/System/Library/Fonts/Supplemental/Arial.ttf",
            "/Library/Fonts/Arial.ttf",
            "C:\\Windows\\Fonts\\arial.ttf",
        ];
        let chosen = std::env::var("SVDIST_FONT").ok();
        for p in chosen.iter().map(String::as_str).chain(CANDIDATES) {
            let Ok(bytes) = std::fs::read(p) else { continue };
            // plotters keeps fonts for the life of the process; this runs once, so the leak is
            // one font file.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                return true;
            }
        }
        false
    })
}

/// The chart as (width, height, RGB bytes); with `text` false nothing that needs a font is drawn.
fn render(
    title: &str,
    y_label: &str,
    groups: &[Group],
    text: bool,
) -> Result<(u32, u32, Vec<u8>), Box<dyn std::error::Error>> {
    let (w, h) = (width(groups.len()), HEIGHT);
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    let bars = groups.iter().map(|g| g.bars.len()).max().unwrap_or(0);
    let top = groups
        .iter()
        .flat_map(|g| &g.bars)
        .map(|b| b.mean + b.spread.max(0.0))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    // Headroom above the tallest bar for its value label and the legend.
    let y_max = if top > 0.0 { top * 1.4 } else { 1.0 };
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut builder = ChartBuilder::on(&root);
        builder
            .margin(16)
            .x_label_area_size(36)
            .y_label_area_size(if text { 64 } else { 16 });
        if text {
            builder.caption(title, ("sans-serif", 22));
        }
        let mut chart = builder.build_cartesian_2d(0f64..groups.len().max(1) as f64, 0f64..y_max)?;
        let mut mesh = chart.configure_mesh();
        // The x axis is groups, not numbers: its names are drawn below, under each group's middle.
        mesh.disable_x_mesh().x_labels(0);
        if text {
            mesh.y_desc(y_label).label_style(("sans-serif", 14));
        } else {
            mesh.y_labels(0);
        }
        mesh.draw()?;

        // Bars fill the middle 80 % of their group's unit, with a small gap between neighbours.
        let slot = 0.8 / bars.max(1) as f64;
        let x0 = |g: usize, i: usize| g as f64 + 0.1 + i as f64 * slot;
        for i in 0..bars {
            let colour = PALETTE[i % PALETTE.len()];
            let drawn = groups.iter().enumerate().filter_map(|(g, group)| {
                let bar = group.bars.get(i).filter(|b| b.mean.is_finite())?;
                Some(Rectangle::new(
                    [(x0(g, i) + 0.05 * slot, 0.0), (x0(g, i) + 0.95 * slot, bar.mean)],
                    colour.filled(),
                ))
            });
            let series = chart.draw_series(drawn)?;
            let label = groups.iter().find_map(|g| g.bars.get(i)).map(|b| b.label.clone());
            if let (true, Some(label)) = (text, label) {
                series
                    .label(label)
                    .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled()));
            }
        }
        for (g, group) in groups.iter().enumerate() {
            for (i, bar) in group.bars.iter().enumerate().filter(|(_, b)| b.mean.is_finite()) {
                let mid = x0(g, i) + 0.5 * slot;
                let high = bar.mean + bar.spread.max(0.0);
                if bar.spread > 0.0 {
                    let (lo, cap) = ((bar.mean - bar.spread).max(0.0), 0.2 * slot);
                    let style = BLACK.stroke_width(2);
                    chart.draw_series([
                        PathElement::new(vec![(mid, lo), (mid, high)], style),
                        PathElement::new(vec![(mid - cap, lo), (mid + cap, lo)], style),
                        PathElement::new(vec![(mid - cap, high), (mid + cap, high)], style),
                    ])?;
                }
                if text {
                    let (px, py) = chart.backend_coord(&(mid, high));
                    let style = ("sans-serif", 12)
                        .into_font()
                        .color(&BLACK)
                        .pos(Pos::new(HPos::Center, VPos::Bottom));
                    root.draw(&Text::new(format!("{:.3}", bar.mean), (px, py - 3), style))?;
                }
            }
            if text {
                let (px, py) = chart.backend_coord(&(g as f64 + 0.5, 0.0));
                let style = ("sans-serif", 16)
                    .into_font()
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Center, VPos::Top));
                root.draw(&Text::new(group.name.clone(), (px, py + 8), style))?;
            }
        }
        if text && bars > 0 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font(("sans-serif", 14))
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .draw()?;
        }
        root.present()?;
    }
    Ok((w, h, rgb))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn groups(spread: f64) -> Vec<Group> {
        // Bar 1 of each group is twice bar 0; the spread only on bar 0.
        ["FV", "all"]
            .iter()
            .map(|name| Group {
                name: (*name).into(),
                bars: vec![
                    Bar {
                        label: "small".into(),
                        mean: 0.1,
                        spread,
                    },
                    Bar {
                        label: "large".into(),
                        mean: 0.2,
                        spread: 0.0,
                    },
                ],
            })
            .collect()
    }

    /// The longest vertical run of pixels of exactly `colour` in an RGB image: a bar's height,
    /// which the legend's small swatches cannot reach (nor add to, where one sits above a bar).
    fn tallest(w: u32, rgb: &[u8], colour: [u8; 3]) -> usize {
        let w = w as usize;
        let (mut run, mut best) = (vec![0; w], 0);
        for (i, p) in rgb.chunks_exact(3).enumerate() {
            let r = &mut run[i % w];
            *r = if p == colour { *r + 1 } else { 0 };
            best = best.max(*r);
        }
        best
    }

    fn rgb(c: RGBColor) -> [u8; 3] {
        [c.0, c.1, c.2]
    }

    #[test]
    fn bar_chart_draws_bars_in_their_colours_and_proportions() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("chart.png");
        bar_chart("Abs Rel", "Abs Rel", &groups(0.02), &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let img = svdist_datasets::writer::decode_png(&bytes, &path).unwrap().to_rgb8();
        let (w, h) = (img.width(), img.height());
        assert_eq!((w, h), (width(2), HEIGHT));
        let pixels = img.into_raw();
        let (small, large) = (
            tallest(w, &pixels, rgb(PALETTE[0])),
            tallest(w, &pixels, rgb(PALETTE[1])),
        );
        assert!(
            small > 50,
            "bar 0 should be drawn in PALETTE[0], tallest column {small} px"
        );
        // Twice the value, twice the height, give or take a pixel of rounding at each end.
        assert!(
            large.abs_diff(2 * small) <= 4,
            "bar heights {small} and {large} px should be in the ratio of 0.1 to 0.2"
        );
        // Only two bars per group: the other colours stay unused.
        assert_eq!(tallest(w, &pixels, rgb(PALETTE[2])), 0);
        assert_eq!(tallest(w, &pixels, rgb(PALETTE[3])), 0);
    }

    #[test]
    fn without_a_font_bars_and_error_bars_are_still_drawn() {
        let black = |spread| {
            let (w, h, pixels) = render("t", "y", &groups(spread), false).unwrap();
            assert_eq!(pixels.len(), (w * h * 3) as usize);
            let (small, large) = (
                tallest(w, &pixels, rgb(PALETTE[0])),
                tallest(w, &pixels, rgb(PALETTE[1])),
            );
            assert!(small > 50 && large.abs_diff(2 * small) <= 4, "{small} and {large} px");
            pixels.chunks_exact(3).filter(|p| *p == [0, 0, 0]).count()
        };
        // The error bars are black lines over the axes' black: more of it where there is a spread.
        assert!(black(0.03) > black(0.0) + 40);
    }
}
