//! The report's plots as SVG (plotters' SVG backend): axes with ticks,
//! axis names, a title and a legend. The text is SVG `<text>`, drawn by
//! the browser or viewer, so no font library is needed to make them.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::common::Result;

/// One named series of a plot.
pub(crate) struct Series {
    /// The legend's name.
    pub name: String,
    /// Its colour.
    pub colour: [u8; 3],
    /// The `(x, y)` points, in order.
    pub points: Vec<(f64, f64)>,
}

/// The axes of a plot.
pub(crate) struct Axes<'a> {
    /// The title over the plot.
    pub title: &'a str,
    /// The x axis' name.
    pub x: &'a str,
    /// The y axis' name.
    pub y: &'a str,
}

const SIZE: (u32, u32) = (720, 440);
const FONT: &str = "sans-serif";

fn err(what: &str) -> impl Fn(DrawingAreaErrorKind<std::io::Error>) -> String + '_ {
    move |e| format!("plot {what}: {e}")
}

/// Tick labels with as many decimals as an axis spanning `span` needs.
fn ticks(span: f64) -> impl Fn(&f64) -> String {
    let digits = if span >= 5.0 {
        0
    } else if span >= 0.5 {
        1
    } else {
        2
    };
    move |v| format!("{v:.digits$}")
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Finite bounds of the values, widened when empty or flat.
pub(crate) fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        (0.0, 1.0)
    } else if lo == hi {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo, hi)
    }
}

/// The series' legend, in the upper right corner.
fn legend<'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, CT>,
    title: &str,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 13))
        .border_style(BLACK.mix(0.4))
        .background_style(WHITE.mix(0.85))
        .draw()
        .map_err(err(title))
}

/// Lines (`dots = false`) or dots over fixed axis ranges, with a legend.
pub(crate) fn xy(
    axes: &Axes,
    x: (f64, f64),
    y: (f64, f64),
    series: &[Series],
    dots: bool,
) -> Result<String> {
    let mut svg = String::new();
    {
        let e = err(axes.title);
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(axes.title, (FONT, 18))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(56)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc(axes.x)
            .y_desc(axes.y)
            .x_label_formatter(&ticks(x.1 - x.0))
            .y_label_formatter(&ticks(y.1 - y.0))
            .label_style((FONT, 13))
            .draw()
            .map_err(&e)?;
        for s in series {
            let c = rgb(s.colour);
            let style = c.stroke_width(2);
            let drawn = if dots {
                chart
                    .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(&e)?
            } else {
                chart.draw_series(LineSeries::new(s.points.iter().copied(), style)).map_err(&e)?
            };
            drawn
                .label(s.name.as_str())
                .legend(move |(px, py)| PathElement::new(vec![(px, py), (px + 18, py)], style));
        }
        if !series.is_empty() {
            legend(&mut chart, axes.title)?;
        }
        root.present().map_err(&e)?;
    }
    Ok(svg)
}

/// Dots over a logarithmic y axis (values ≤ 0 are left out), x from the
/// data.
pub(crate) fn xy_log(axes: &Axes, series: &[Series]) -> Result<String> {
    let all = || series.iter().flat_map(|s| s.points.iter());
    let (x0, x1) = span(all().map(|p| p.0));
    let (y0, y1) = span(all().map(|p| p.1).filter(|&v| v > 0.0));
    let (y0, y1) = (y0.max(1e-9) * 0.8, y1.max(y0.max(1e-9)) * 1.25);
    let mut svg = String::new();
    {
        let e = err(axes.title);
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let pad = ((x1 - x0) * 0.03).max(0.5);
        let mut chart = ChartBuilder::on(&root)
            .caption(axes.title, (FONT, 18))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0 - pad..x1 + pad, (y0..y1).log_scale())
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc(axes.x)
            .y_desc(axes.y)
            .x_label_formatter(&ticks(x1 - x0))
            .y_label_formatter(&ticks(y1 - y0))
            .y_labels(12)
            .label_style((FONT, 13))
            .draw()
            .map_err(&e)?;
        for s in series {
            let c = rgb(s.colour);
            chart
                .draw_series(
                    s.points.iter().filter(|p| p.1 > 0.0).map(|&p| Circle::new(p, 3, c.filled())),
                )
                .map_err(&e)?
                .label(s.name.as_str())
                .legend(move |(px, py)| Circle::new((px + 9, py), 4, c.filled()));
        }
        if !series.is_empty() {
            legend(&mut chart, axes.title)?;
        }
        root.present().map_err(&e)?;
    }
    Ok(svg)
}

/// The bin counts of `values` in `[0, max)` with bins of `width` (a value
/// at or above `max` goes to the last bin; non-finite values are left out).
fn bins(values: &[f64], width: f64, max: f64) -> Vec<u32> {
    let n = ((max / width).ceil() as usize).max(1);
    let mut counts = vec![0u32; n];
    for &v in values.iter().filter(|v| v.is_finite() && **v >= 0.0) {
        counts[((v / width) as usize).min(n - 1)] += 1;
    }
    counts
}

/// Histograms side by side (small multiples sharing one y range), one
/// panel per series, of the series' y values.
pub(crate) fn histograms(axes: &Axes, series: &[Series], width: f64, max: f64) -> Result<String> {
    let counts: Vec<Vec<u32>> = series
        .iter()
        .map(|s| bins(&s.points.iter().map(|p| p.1).collect::<Vec<_>>(), width, max))
        .collect();
    let top = counts.iter().flatten().copied().max().unwrap_or(0).max(1);
    let cols = series.len().clamp(1, 3) as u32;
    let rows = (series.len() as u32).div_ceil(cols).max(1);
    let size = (SIZE.0, 60 + 260 * rows);
    let mut svg = String::new();
    {
        let e = err(axes.title);
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let root = root.titled(axes.title, (FONT, 18)).map_err(&e)?;
        let panels = root.split_evenly((rows as usize, cols as usize));
        for ((s, c), area) in series.iter().zip(&counts).zip(panels) {
            histogram_panel(&area, s, c, width, max, top, axes)?;
        }
        root.present().map_err(&e)?;
    }
    Ok(svg)
}

fn histogram_panel(
    area: &DrawingArea<SVGBackend, Shift>,
    s: &Series,
    counts: &[u32],
    width: f64,
    max: f64,
    top: u32,
    axes: &Axes,
) -> Result<()> {
    let e = err(axes.title);
    let total: u32 = counts.iter().sum();
    let caption = format!("{} ({} images)", s.name, total);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 14))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(40)
        .build_cartesian_2d(0.0..max, 0.0..top as f64 * 1.1)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc(axes.x)
        .y_desc(axes.y)
        .x_labels(5)
        .y_labels(5)
        .x_label_formatter(&ticks(max))
        .y_label_formatter(&ticks(top as f64))
        .label_style((FONT, 11))
        .draw()
        .map_err(&e)?;
    let c = rgb(s.colour);
    chart
        .draw_series(counts.iter().enumerate().map(|(k, &n)| {
            let x0 = k as f64 * width;
            Rectangle::new([(x0, 0.0), ((x0 + width).min(max), n as f64)], c.filled())
        }))
        .map_err(&e)?;
    Ok(())
}

/// Confusion matrices of azimuth classes 45° apart (class `k` centred on
/// `45°·k`, Table 3's; true class down, answered class across) side by
/// side, each cell shaded by its share of the row and labelled with its
/// count.
pub(crate) fn confusions(title: &str, panels: &[(String, Vec<Vec<u32>>)]) -> Result<String> {
    let cols = panels.len().max(1) as u32;
    let size = (330 * cols, 390);
    let mut svg = String::new();
    {
        let e = err(title);
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let root = root.titled(title, (FONT, 18)).map_err(&e)?;
        for ((name, m), area) in panels.iter().zip(root.split_evenly((1, cols as usize))) {
            let n = m.len() as i32;
            let mut chart = ChartBuilder::on(&area)
                .caption(name, (FONT, 14))
                .margin(8)
                .x_label_area_size(36)
                .y_label_area_size(44)
                .build_cartesian_2d((0..n - 1).into_segmented(), (0..n - 1).into_segmented())
                .map_err(&e)?;
            // Row t of the matrix is drawn at y = n − 1 − t (the first at
            // the top); the tick labels say the class.
            let class = |v: &SegmentValue<i32>| match v {
                SegmentValue::Exact(k) | SegmentValue::CenterOf(k) if (0..n).contains(k) => {
                    format!("{}°", 45 * k)
                }
                _ => String::new(),
            };
            let row = |v: &SegmentValue<i32>| match v {
                SegmentValue::Exact(k) | SegmentValue::CenterOf(k) => {
                    class(&SegmentValue::Exact(n - 1 - k))
                }
                SegmentValue::Last => String::new(),
            };
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("answered class")
                .y_desc("true class")
                .x_labels(n as usize)
                .y_labels(n as usize)
                .x_label_formatter(&class)
                .y_label_formatter(&row)
                .label_style((FONT, 11))
                .draw()
                .map_err(&e)?;
            for (t, r) in m.iter().enumerate() {
                let sum: u32 = r.iter().sum();
                let y = n - 1 - t as i32;
                for (a, &c) in r.iter().enumerate() {
                    let a = a as i32;
                    let share = if sum == 0 { 0.0 } else { c as f64 / sum as f64 };
                    let shade = (255.0 * (1.0 - 0.85 * share)) as u8;
                    let colour = if t as i32 == a {
                        RGBColor(shade, 255, shade)
                    } else {
                        RGBColor(255, shade, shade)
                    };
                    let corners = [
                        (SegmentValue::Exact(a), SegmentValue::Exact(y)),
                        (SegmentValue::Exact(a + 1), SegmentValue::Exact(y + 1)),
                    ];
                    chart
                        .draw_series(std::iter::once(Rectangle::new(corners, colour.filled())))
                        .map_err(&e)?;
                    if c > 0 {
                        let at = (SegmentValue::CenterOf(a), SegmentValue::CenterOf(y));
                        let style = (FONT, 12)
                            .into_font()
                            .color(&BLACK)
                            .pos(Pos::new(HPos::Center, VPos::Center));
                        chart
                            .draw_series(std::iter::once(Text::new(c.to_string(), at, style)))
                            .map_err(&e)?;
                    }
                }
            }
        }
        root.present().map_err(&e)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The text of every `<text>` element.
    fn texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let body = &t[t.find('>')? + 1..t.find("</text>")?];
                Some(body.trim().to_string())
            })
            .collect()
    }

    fn axes() -> Axes<'static> {
        Axes { title: "A title", x: "the x axis", y: "the y axis" }
    }

    fn series(name: &str, points: Vec<(f64, f64)>) -> Series {
        Series { name: name.into(), colour: [200, 30, 30], points }
    }

    #[test]
    fn a_line_plot_names_its_axes_and_series_and_ticks_its_range() {
        let s = [series("volume", vec![(0.0, 0.0), (1.0, 100.0)]), series("shape", vec![])];
        let svg = xy(&axes(), (0.0, 1.0), (0.0, 100.0), &s, false).unwrap();
        let t = texts(&svg);
        for text in ["A title", "the x axis", "the y axis", "volume", "shape", "0.0", "100", "0.5"]
        {
            assert!(t.iter().any(|s| s == text), "{text} missing from {t:?}");
        }
        assert!(svg.contains("<polyline"), "the line");
    }

    #[test]
    fn histograms_count_every_value_once_in_its_bin() {
        assert_eq!(bins(&[0.0, 9.9, 10.0, 179.0, 180.0, 500.0, f64::NAN, -1.0], 10.0, 180.0), {
            let mut v = vec![0u32; 18];
            v[0] = 2;
            v[1] = 1;
            v[17] = 3;
            v
        });
        // The y values are binned (a NaN error is left out; the x are
        // image indices).
        let s = [series("volume", vec![(0.0, 5.0), (1.0, 15.0), (2.0, f64::NAN), (3.0, 16.0)])];
        let svg = histograms(&axes(), &s, 10.0, 180.0).unwrap();
        assert!(svg.contains("volume (3 images)"), "{:?}", texts(&svg));
        assert!(svg.contains("the x axis"));
    }

    #[test]
    fn a_confusion_matrix_labels_every_nonzero_cell_with_its_count() {
        let m = vec![vec![3, 0], vec![1, 7]];
        let svg = confusions("Table 3", &[("volume".into(), m)]).unwrap();
        let t = texts(&svg);
        for text in ["3", "1", "7", "answered class", "true class", "volume", "0°", "45°"] {
            assert!(t.iter().any(|s| s == text), "{text} missing from {t:?}");
        }
        assert!(!t.iter().any(|s| s == "0"), "an empty cell has no label: {t:?}");
        assert_eq!(
            t.iter().filter(|s| s.ends_with('°')).count(),
            4,
            "two classes on each axis: {t:?}"
        );
    }

    #[test]
    fn a_log_plot_leaves_out_values_at_or_below_zero() {
        let s = [series("volume", vec![(0.0, 0.0), (1.0, 10.0), (2.0, 1000.0)])];
        let svg = xy_log(&axes(), &s).unwrap();
        assert_eq!(svg.matches("<circle").count(), 2 + 1, "two dots and the legend's");
    }
}
