//! The report's SVG figures, drawn with plotters.

use std::path::Path;

use plotters::prelude::*;

/// One line of a chart.
pub(crate) struct Series {
    /// Legend entry.
    pub(crate) name: String,
    /// (x, y) points, x ascending.
    pub(crate) points: Vec<(f64, f64)>,
    /// Dashed lines mark references (roofs, re-normalized runs).
    pub(crate) dashed: bool,
}

/// A chart: title, axis labels, log or linear y.
pub(crate) struct Chart<'a> {
    /// Caption above the plot.
    pub(crate) title: &'a str,
    /// x-axis label (the x axis is always logarithmic).
    pub(crate) x_label: &'a str,
    /// y-axis label.
    pub(crate) y_label: &'a str,
    /// Logarithmic y axis.
    pub(crate) log_y: bool,
}

/// Axis numbers people read: 1k, 64k, 10M on the x axis; 3 significant digits on y.
fn x_tick(v: &f64) -> String {
    let v = *v;
    if v >= 1e6 {
        format!("{}M", trim(v / 1e6))
    } else if v >= 1e3 {
        format!("{}k", trim(v / 1e3))
    } else {
        trim(v)
    }
}

fn trim(v: f64) -> String {
    let s = format!("{v:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_owned()
}

fn y_tick(v: &f64) -> String {
    let v = *v;
    if v == 0.0 {
        "0".into()
    } else if (1e-2..1e5).contains(&v.abs()) {
        trim(v)
    } else {
        format!("{v:.0e}")
    }
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn bounds(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    // A little room around the data; the legend has its own panel beside the plot.
    Some(if log {
        (lo / 1.25, hi * 1.25)
    } else {
        let pad = ((hi - lo) * 0.08).max(hi.abs() * 0.03).max(1e-9);
        (if lo >= 0.0 { 0.0 } else { lo - pad }, hi + pad)
    })
}

/// Draws `series` to an SVG file at `path`. Returns an error message, never panics; a chart
/// without any drawable point is not written and reported as such.
pub(crate) fn draw(path: &Path, chart: &Chart<'_>, series: &[Series]) -> Result<(), String> {
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
    let (Some((x0, x1)), Some((y0, y1))) = (bounds(xs, true), bounds(ys, chart.log_y)) else {
        return Err(format!("{}: nothing to plot", path.display()));
    };
    let root = SVGBackend::new(path, (1120, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    // The legend in a panel of its own to the right: it never covers a line.
    let (plot, side) = root.split_horizontally(820);
    side_legend(&side, series)?;
    let mut builder = ChartBuilder::on(&plot);
    builder
        .caption(chart.title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(72);
    let x_range = (x0..x1).log_scale();
    if chart.log_y {
        let mut c = builder.build_cartesian_2d(x_range, (y0..y1).log_scale()).map_err(err)?;
        c.configure_mesh()
            .x_desc(chart.x_label)
            .y_desc(chart.y_label)
            .x_label_formatter(&x_tick)
            .y_label_formatter(&y_tick)
            .draw()
            .map_err(err)?;
        lines(&mut c, series, chart.log_y)?;
    } else {
        let mut c = builder.build_cartesian_2d(x_range, y0..y1).map_err(err)?;
        c.configure_mesh()
            .x_desc(chart.x_label)
            .y_desc(chart.y_label)
            .x_label_formatter(&x_tick)
            .y_label_formatter(&y_tick)
            .draw()
            .map_err(err)?;
        lines(&mut c, series, chart.log_y)?;
    }
    root.present().map_err(err)
}

fn lines<'a, DB, CT>(
    c: &mut ChartContext<'a, DB, CT>,
    series: &[Series],
    log_y: bool,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    for (i, s) in series.iter().enumerate() {
        let color = Palette99::pick(i).mix(1.0);
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0 > 0.0 && p.1.is_finite() && (!log_y || p.1 > 0.0))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let style = ShapeStyle::from(&color).stroke_width(2);
        let anno = if s.dashed {
            c.draw_series(DashedLineSeries::new(pts.clone(), 8, 5, style)).map_err(err)?
        } else {
            c.draw_series(LineSeries::new(pts.clone(), style)).map_err(err)?
        };
        anno.label(s.name.clone()).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 22, y)], ShapeStyle::from(&color).stroke_width(2))
        });
        c.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled()))).map_err(err)?;
    }
    Ok(())
}

/// The legend as a column of entries (line sample and name) in its own drawing area.
fn side_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    series: &[Series],
) -> Result<(), String> {
    let mut y = 60;
    for (i, s) in series.iter().enumerate() {
        if s.points.is_empty() {
            continue;
        }
        let color = Palette99::pick(i).mix(1.0);
        let style = ShapeStyle::from(&color).stroke_width(2);
        let line = vec![(6, y), (34, y)];
        if s.dashed {
            area.draw(&PathElement::new(vec![(6, y), (14, y)], style)).map_err(err)?;
            area.draw(&PathElement::new(vec![(20, y), (28, y)], style)).map_err(err)?;
        } else {
            area.draw(&PathElement::new(line, style)).map_err(err)?;
        }
        area.draw(&Circle::new((20, y), 3, color.filled())).map_err(err)?;
        area.draw(&Text::new(s.name.clone(), (42, y - 7), ("sans-serif", 13))).map_err(err)?;
        y += 20;
    }
    Ok(())
}

/// One bar chart row: a label and a value per bar kind (`None`: not measured).
pub(crate) struct BarRow {
    /// Row label (the scenario).
    pub(crate) name: String,
    /// One value per entry of the chart's `kinds`.
    pub(crate) values: Vec<Option<f64>>,
}

/// Horizontal bars on a logarithmic value axis with a reference line at 1: one row per
/// scenario, one bar per kind (e.g. the smallest and the largest N), the kinds named in a
/// legend above the plot.
pub(crate) fn draw_bars(
    path: &Path,
    title: &str,
    x_label: &str,
    kinds: &[String],
    rows: &[BarRow],
) -> Result<(), String> {
    let vals = rows.iter().flat_map(|r| r.values.iter().flatten().copied());
    let Some((lo, hi)) = bounds(vals.chain([1.0]), true) else {
        return Err(format!("{}: nothing to plot", path.display()));
    };
    let height = 120 + 34 * rows.len() as u32;
    let root = SVGBackend::new(path, (1120, height)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (top, plot) = root.split_vertically(70);
    top.draw(&Text::new(title.to_owned(), (14, 10), ("sans-serif", 22))).map_err(err)?;
    for (k, kind) in kinds.iter().enumerate() {
        let x = 14 + 220 * k as i32;
        let color = Palette99::pick(k).mix(1.0);
        top.draw(&Rectangle::new([(x, 44), (x + 22, 58)], color.filled())).map_err(err)?;
        top.draw(&Text::new(kind.clone(), (x + 30, 44), ("sans-serif", 14))).map_err(err)?;
    }
    let names: Vec<String> = rows.iter().map(|r| r.name.clone()).collect();
    let n = rows.len();
    let mut c = ChartBuilder::on(&plot)
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(420)
        // `into_segmented` over `0..m` makes m + 1 rows; one per scenario wanted.
        .build_cartesian_2d((lo..hi).log_scale(), (0..n.saturating_sub(1)).into_segmented())
        .map_err(err)?;
    c.configure_mesh()
        .x_desc(x_label)
        .x_label_formatter(&y_tick)
        .y_labels(n)
        .y_label_formatter(&|v: &SegmentValue<usize>| match v {
            SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
            _ => String::new(),
        })
        .disable_y_mesh()
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    // Bars are drawn in pixels from the reference line at 1, a pair per row around the row's
    // label: a gap between rows, and the label centred on its pair.
    let at = |v: f64, i: usize| c.backend_coord(&(v, SegmentValue::CenterOf(i)));
    let row_px = if n > 1 { (at(1.0, 0).1 - at(1.0, 1).1).abs() } else { 30 };
    let h = (row_px * 2 / 5).max(3);
    let mut bars = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        for (k, v) in r.values.iter().enumerate() {
            let Some(v) = *v else { continue };
            let dx = at(v, i).0 - at(1.0, i).0;
            let (top, bottom) = if k == 0 { (-h, -1) } else { (1, h) };
            bars.push((i, k, dx, top, bottom));
        }
    }
    for (i, k, dx, top, bottom) in bars {
        let color = Palette99::pick(k).mix(1.0);
        let bar = EmptyElement::at((1.0, SegmentValue::CenterOf(i)))
            + Rectangle::new([(0, top), (dx, bottom)], color.filled());
        c.draw_series(std::iter::once(bar)).map_err(err)?;
    }
    c.draw_series(std::iter::once(PathElement::new(
        vec![(1.0, SegmentValue::Exact(0)), (1.0, SegmentValue::Last)],
        ShapeStyle::from(&BLACK).stroke_width(1),
    )))
    .map_err(err)?;
    root.present().map_err(err)
}
