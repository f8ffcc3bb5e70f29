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

use anyhow::Context;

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
pub fn bar_chart(title: &str, y_label: &str, groups: &[Group], path: &Path) -> anyhow::Result<()> {
    let (w, h, rgb) = render(title, y_label, groups, font_loaded())
        .map_err(|e| anyhow::anyhow!("{}: drawing the chart: {e}", path.display()))?;
    let png = svdist_datasets::codec::encode_rgb_png(w, h, &rgb);
    write_atomic(path, &png).with_context(|| format!("{}: writing the chart", path.display()))
}

/// The legend of the series drawn so far, in the chart's upper right corner.
fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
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
            legend(&mut chart)?;
        }
        root.present()?;
    }
    Ok((w, h, rgb))
}

/// One line: points (x, mean, half-width of its interval); a non-finite mean is a gap; a half-width
/// that is not finite or ≤ 0 draws no error bar. Points are drawn in the order of x, whatever the
/// order given; one whose x cannot sit on a logarithmic axis (not finite, or ≤ 0) is left out.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64, f64)>,
}

/// One chart of several: a title and its lines.
#[derive(Clone, Debug)]
pub struct Panel {
    pub title: String,
    pub series: Vec<Series>,
}

/// Each panel of a line chart is this wide; the image grows with their number.
const PANEL_WIDTH: u32 = 440;
const LINES_HEIGHT: u32 = 460;
/// The strip under the panels that holds the shared x label.
const FOOT: u32 = 28;

/// Panels side by side in one PNG sharing one y range (starting at 0, or lower where a mean is
/// negative, so that no point falls outside) and one x axis: logarithmic in x, ticks at `x_ticks`
/// (value, label — e.g. (4, "4"), (16, "16"), (64, "64"), (256, "online")), x range padded a little
/// beyond the first and last tick (or point, where one lies outside them). Series i is drawn in
/// `PALETTE[i % 4]` in every panel, with a marker at each point and a vertical error bar with caps
/// in the same colour; the legend, in the first panel, names series i after the first panel that
/// has one. Written atomically like [`bar_chart`].
///
/// An empty `panels` draws one empty panel (axes only) rather than failing: the numbers are in
/// the report's table, and a chart with nothing in it should not fail the run that made it.
pub fn line_chart(
    panels: &[Panel],
    x_label: &str,
    y_label: &str,
    x_ticks: &[(f64, String)],
    path: &Path,
) -> anyhow::Result<()> {
    let (w, h, rgb) = render_lines(panels, x_label, y_label, x_ticks, font_loaded())
        .map_err(|e| anyhow::anyhow!("{}: drawing the chart: {e}", path.display()))?;
    let png = svdist_datasets::codec::encode_rgb_png(w, h, &rgb);
    write_atomic(path, &png).with_context(|| format!("{}: writing the chart", path.display()))
}

/// A half-width worth an error bar.
fn error_bar(half_width: f64) -> Option<f64> {
    (half_width.is_finite() && half_width > 0.0).then_some(half_width)
}

/// A series' points as (ln x, mean, half-width), sorted by x, without those that have no place
/// on the axis; a non-finite mean stays in place, as the gap it stands for.
fn placed(points: &[(f64, f64, f64)]) -> Vec<(f64, f64, f64)> {
    let mut placed: Vec<_> = points
        .iter()
        .filter(|p| p.0.is_finite() && p.0 > 0.0)
        .map(|&(x, mean, half)| (x.ln(), mean, half))
        .collect();
    placed.sort_by(|a, b| a.0.total_cmp(&b.0));
    placed
}

/// The line chart as (width, height, RGB bytes); with `text` false nothing that needs a font is
/// drawn (no titles, labels, tick labels or legend).
fn render_lines(
    panels: &[Panel],
    x_label: &str,
    y_label: &str,
    x_ticks: &[(f64, String)],
    text: bool,
) -> Result<(u32, u32, Vec<u8>), Box<dyn std::error::Error>> {
    let blank = [Panel {
        title: String::new(),
        series: Vec::new(),
    }];
    let panels = if panels.is_empty() { &blank[..] } else { panels };
    let (w, h) = (PANEL_WIDTH * panels.len() as u32, LINES_HEIGHT);
    let mut rgb = vec![0u8; (w * h * 3) as usize];

    // Everything in ln x, on a linear axis: a logarithmic axis without plotters' own key points,
    // so that the ticks are exactly the ones asked for.
    let ticks: Vec<(f64, &str)> = x_ticks
        .iter()
        .filter(|t| t.0.is_finite() && t.0 > 0.0)
        .map(|(x, label)| (x.ln(), label.as_str()))
        .collect();
    let lines: Vec<Vec<Vec<(f64, f64, f64)>>> = panels
        .iter()
        .map(|p| p.series.iter().map(|s| placed(&s.points)).collect())
        .collect();
    let all = || lines.iter().flatten().flatten();
    let (x_lo, x_hi) = ticks
        .iter()
        .map(|t| t.0)
        .chain(all().map(|p| p.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
    let (x_lo, x_hi) = if x_lo <= x_hi { (x_lo, x_hi) } else { (0.0, 0.0) };
    let pad = if x_hi > x_lo { 0.08 * (x_hi - x_lo) } else { 0.5 };
    let (x_lo, x_hi) = (x_lo - pad, x_hi + pad);

    let means = || all().map(|p| p.1).filter(|m| m.is_finite());
    let y_lo = means().fold(0.0f64, f64::min);
    let top = means()
        .chain(
            all()
                .filter(|p| p.1.is_finite())
                .map(|p| p.1 + error_bar(p.2).unwrap_or(0.0)),
        )
        .filter(|v| v.is_finite())
        .fold(y_lo, f64::max);
    // Headroom above the highest error bar for the legend; extreme values that overflow it get
    // none, and a range of nothing gets a unit.
    let y_hi = [y_lo + (top - y_lo) * 1.3, top, y_lo + 1.0]
        .into_iter()
        .find(|v| v.is_finite() && *v > y_lo)
        .unwrap_or(f64::MAX);
    let series = lines.iter().map(Vec::len).max().unwrap_or(0);
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let (body, foot) = root.split_vertically(h - if text { FOOT } else { 0 });
        if text {
            let style = ("sans-serif", 16)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Top));
            foot.draw(&Text::new(x_label.to_string(), (w as i32 / 2, 2), style))?;
        }
        for (k, (area, (panel, lines))) in body
            .split_evenly((1, panels.len()))
            .iter()
            .zip(panels.iter().zip(&lines))
            .enumerate()
        {
            let mut builder = ChartBuilder::on(area);
            builder
                .margin(12)
                .x_label_area_size(if text { 28 } else { 16 })
                .y_label_area_size(if text { 64 } else { 16 });
            if text {
                builder.caption(&panel.title, ("sans-serif", 18));
            }
            let mut chart = builder.build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)?;
            let mut mesh = chart.configure_mesh();
            // The x axis's ticks are the caller's, drawn below; plotters' would be at round ln x.
            mesh.disable_x_mesh().x_labels(0);
            if text {
                mesh.label_style(("sans-serif", 14));
                // One y label for the row: the panels share the range.
                if k == 0 {
                    mesh.y_desc(y_label);
                }
            } else {
                mesh.y_labels(0);
            }
            mesh.draw()?;

            let grid = BLACK.mix(0.15);
            chart.draw_series(
                ticks
                    .iter()
                    .map(|t| PathElement::new(vec![(t.0, y_lo), (t.0, y_hi)], grid)),
            )?;
            for &(x, label) in &ticks {
                let (px, py) = chart.backend_coord(&(x, y_lo));
                root.draw(&PathElement::new(vec![(px, py), (px, py + 5)], BLACK))?;
                if text {
                    let style = ("sans-serif", 14)
                        .into_font()
                        .color(&BLACK)
                        .pos(Pos::new(HPos::Center, VPos::Top));
                    root.draw(&Text::new(label.to_string(), (px, py + 7), style))?;
                }
            }

            for i in 0..series {
                let colour = PALETTE[i % PALETTE.len()];
                let points = lines.get(i).map(Vec::as_slice).unwrap_or_default();
                let drawn = || points.iter().filter(|p| p.1.is_finite());
                // Error bars first, so that the line and markers sit on top. In pixels, where the
                // caps keep one width at any x.
                for &(x, mean, half) in drawn() {
                    let Some(half) = error_bar(half) else { continue };
                    let high = mean + half;
                    if !high.is_finite() {
                        continue;
                    }
                    let (px, top) = chart.backend_coord(&(x, high));
                    let (_, bottom) = chart.backend_coord(&(x, (mean - half).max(y_lo)));
                    let style = colour.stroke_width(1);
                    root.draw(&PathElement::new(vec![(px, top), (px, bottom)], style))?;
                    root.draw(&PathElement::new(vec![(px - 4, top), (px + 4, top)], style))?;
                    root.draw(&PathElement::new(vec![(px - 4, bottom), (px + 4, bottom)], style))?;
                }
                // A gap splits the line: a run of one point is its marker alone.
                for run in points.split(|p| !p.1.is_finite()).filter(|run| run.len() > 1) {
                    // A path, not a `LineSeries`: that needs a plotters feature this crate does without.
                    let path = run.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>();
                    chart.draw_series([PathElement::new(path, colour.stroke_width(2))])?;
                }
                let markers = chart.draw_series(drawn().map(|p| Circle::new((p.0, p.1), 4, colour.filled())))?;
                let label = panels.iter().find_map(|p| p.series.get(i)).map(|s| s.label.clone());
                if let (true, 0, Some(label)) = (text, k, label) {
                    markers.label(label).legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (20, 0)], colour.stroke_width(2))
                            + Circle::new((10, 0), 4, colour.filled())
                    });
                }
            }
            if text && k == 0 && series > 0 {
                legend(&mut chart)?;
            }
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
        let img = svdist_datasets::codec::decode_png(&bytes, &path).unwrap().to_rgb8();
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

    fn ticks() -> Vec<(f64, String)> {
        [(4.0, "4"), (16.0, "16"), (64.0, "64"), (256.0, "online")]
            .into_iter()
            .map(|(x, l)| (x, l.to_string()))
            .collect()
    }

    /// One panel: series 0 at 0.1 and series 1 at 0.2 over x = 4, 16, 64; `half` on series 0 only.
    fn panel(half: f64, middle: f64) -> Panel {
        let line = |label: &str, points: [(f64, f64, f64); 3]| Series {
            label: label.into(),
            points: points.to_vec(),
        };
        Panel {
            title: "FV".into(),
            series: vec![
                line("small", [(4.0, 0.1, half), (16.0, middle, half), (64.0, 0.1, half)]),
                line("large", [(64.0, 0.2, 0.0), (4.0, 0.2, f64::NAN), (16.0, 0.2, -1.0)]),
            ],
        }
    }

    /// (count, mean row) of the pixels of exactly `colour`.
    fn pixels_of(w: u32, pixels: &[u8], colour: RGBColor) -> (usize, f64) {
        let rows: Vec<usize> = pixels
            .chunks_exact(3)
            .enumerate()
            .filter(|(_, p)| *p == rgb(colour))
            .map(|(i, _)| i / w as usize)
            .collect();
        (rows.len(), rows.iter().sum::<usize>() as f64 / rows.len().max(1) as f64)
    }

    /// The row with the most black pixels: the x axis, where y is 0.
    fn axis_row(w: u32, pixels: &[u8]) -> usize {
        let mut black = vec![0usize; pixels.len() / 3 / w as usize];
        for (i, p) in pixels.chunks_exact(3).enumerate() {
            black[i / w as usize] += usize::from(p == [0, 0, 0]);
        }
        (0..black.len()).max_by_key(|&r| black[r]).unwrap()
    }

    #[test]
    fn without_a_font_lines_lie_at_their_means_in_their_colours() {
        let (w, h, pixels) = render_lines(&[panel(0.0, 0.1)], "lenses", "Abs Rel", &ticks(), false).unwrap();
        assert_eq!((w, h), (PANEL_WIDTH, LINES_HEIGHT));
        assert_eq!(pixels.len(), (w * h * 3) as usize);
        let ((small, small_row), (large, large_row)) =
            (pixels_of(w, &pixels, PALETTE[0]), pixels_of(w, &pixels, PALETTE[1]));
        assert!(
            small > 200 && large > 200,
            "{small} and {large} px of the series' colours"
        );
        assert_eq!(pixels_of(w, &pixels, PALETTE[2]).0, 0);
        assert_eq!(pixels_of(w, &pixels, PALETTE[3]).0, 0);
        // Twice the mean, twice the height above the axis, give or take the lines' width.
        let axis = axis_row(w, &pixels) as f64;
        let (small_up, large_up) = (axis - small_row, axis - large_row);
        assert!(small_up > 50.0, "the 0.1 line sits {small_up} px above the axis");
        assert!(
            (large_up - 2.0 * small_up).abs() <= 4.0,
            "lines {small_up} and {large_up} px above the axis should be in the ratio of 0.1 to 0.2"
        );
    }

    #[test]
    fn error_bars_add_pixels_in_their_series_colour() {
        let coloured = |half| {
            let (w, _, pixels) = render_lines(&[panel(half, 0.1)], "x", "y", &ticks(), false).unwrap();
            (pixels_of(w, &pixels, PALETTE[0]).0, pixels_of(w, &pixels, PALETTE[1]).0)
        };
        let (without, with) = (coloured(0.0), coloured(0.03));
        assert!(
            with.0 > without.0 + 100,
            "{} px with error bars, {} without",
            with.0,
            without.0
        );
        // Series 1 has no usable half-width (0, NaN, < 0), and stays the highest: nothing changes.
        assert_eq!(with.1, without.1);
    }

    #[test]
    fn a_missing_mean_leaves_a_gap() {
        let coloured = |middle| {
            let (w, _, pixels) = render_lines(&[panel(0.0, middle)], "x", "y", &ticks(), false).unwrap();
            pixels_of(w, &pixels, PALETTE[0]).0
        };
        let (full, gap) = (coloured(0.1), coloured(f64::NAN));
        // The two remaining points keep their markers; the line between them is gone.
        assert!(gap > 40 && gap + 100 < full, "{gap} px with a gap, {full} without");
        assert_eq!(coloured(f64::INFINITY), gap);
    }

    #[test]
    fn panels_share_one_y_range() {
        // Series 0 at 0.1 in both; the second panel alone has a higher line, which must not
        // stretch its axis away from the first's.
        let mut high = panel(0.0, 0.1);
        high.series[1].points = vec![(4.0, 0.4, 0.0), (64.0, 0.4, 0.0)];
        let (w, h, pixels) = render_lines(&[panel(0.0, 0.1), high], "x", "y", &ticks(), false).unwrap();
        assert_eq!((w, h), (2 * PANEL_WIDTH, LINES_HEIGHT));
        // Each half on its own.
        let half = |which: usize| -> Vec<u8> {
            pixels
                .chunks_exact(3 * w as usize)
                .flat_map(|row| row[which * 3 * PANEL_WIDTH as usize..][..3 * PANEL_WIDTH as usize].to_vec())
                .collect()
        };
        let (left, right) = (half(0), half(1));
        let (a, b) = (
            pixels_of(PANEL_WIDTH, &left, PALETTE[0]),
            pixels_of(PANEL_WIDTH, &right, PALETTE[0]),
        );
        assert!(
            a.0 > 200 && (a.1 - b.1).abs() < 1.0,
            "series 0 at rows {} and {}",
            a.1,
            b.1
        );
        assert_eq!(axis_row(PANEL_WIDTH, &left), axis_row(PANEL_WIDTH, &right));
    }

    #[test]
    fn no_panels_draw_one_empty_panel() {
        let (w, h, pixels) = render_lines(&[], "x", "y", &ticks(), false).unwrap();
        assert_eq!((w, h), (PANEL_WIDTH, LINES_HEIGHT));
        assert!(PALETTE.iter().all(|&c| pixels_of(w, &pixels, c).0 == 0));
        let dir = tempfile::tempdir().unwrap();
        line_chart(&[], "x", "y", &[], &dir.path().join("empty.png")).unwrap();
    }

    #[test]
    fn odd_data_is_drawn_without_panicking() {
        let odd = Panel {
            title: String::new(),
            series: vec![
                Series {
                    label: "odd".into(),
                    points: vec![
                        (f64::NAN, 0.1, 0.1),
                        (0.0, 0.1, 0.1),
                        (-4.0, 0.1, 0.1),
                        (f64::INFINITY, 0.1, 0.1),
                        (4.0, f64::NEG_INFINITY, 0.1),
                        (16.0, 1e308, 1e308),
                        (64.0, -1e308, f64::INFINITY),
                    ],
                },
                Series {
                    label: String::new(),
                    points: vec![],
                },
            ],
        };
        let bad_ticks = vec![(f64::NAN, "nan".to_string()), (0.0, "0".into()), (-1.0, "-1".into())];
        for ticks in [vec![], bad_ticks, ticks()] {
            render_lines(std::slice::from_ref(&odd), "x", "y", &ticks, false).unwrap();
            render_lines(
                &[
                    odd.clone(),
                    Panel {
                        title: "t".into(),
                        series: vec![],
                    },
                ],
                "x",
                "y",
                &ticks,
                false,
            )
            .unwrap();
        }
        // No point at all, with ticks at one value only.
        let one = [(8.0, "8".to_string())];
        render_lines(
            &[Panel {
                title: "t".into(),
                series: vec![],
            }],
            "x",
            "y",
            &one,
            false,
        )
        .unwrap();
    }

    #[test]
    fn line_chart_writes_a_png_of_its_panels() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lines.png");
        line_chart(
            &[panel(0.02, 0.1), panel(0.0, f64::NAN)],
            "lenses",
            "Abs Rel",
            &ticks(),
            &path,
        )
        .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let img = svdist_datasets::codec::decode_png(&bytes, &path).unwrap().to_rgb8();
        assert_eq!((img.width(), img.height()), (2 * PANEL_WIDTH, LINES_HEIGHT));
        let (w, pixels) = (img.width(), img.into_raw());
        assert!(pixels_of(w, &pixels, PALETTE[0]).0 > 200 && pixels_of(w, &pixels, PALETTE[1]).0 > 200);
    }
}
