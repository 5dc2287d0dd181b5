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
    /// Put the legend top left (where the data leave room) instead of top right.
    pub(crate) legend_left: bool,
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
    // Generous room above the data: the legend goes there.
    Some(if log {
        (lo / 1.6, hi * 8.0)
    } else {
        let pad = ((hi - lo) * 0.1).max(hi.abs() * 0.05).max(1e-9);
        (if lo >= 0.0 { 0.0 } else { lo - pad }, hi + 6.0 * pad)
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
    let root = SVGBackend::new(path, (960, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut builder = ChartBuilder::on(&root);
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
        legend(&mut c, chart.legend_left)?;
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
        legend(&mut c, chart.legend_left)?;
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

fn legend<'a, DB, CT>(c: &mut ChartContext<'a, DB, CT>, left: bool) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    c.configure_series_labels()
        .position(if left {
            SeriesLabelPosition::UpperLeft
        } else {
            SeriesLabelPosition::UpperRight
        })
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(err)
}
