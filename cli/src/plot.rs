//! PNG figures with plotters: learning curves of a run and the toy example's gradient fields.
//! Text uses DejaVu Sans (Debian `fonts-dejavu-core`, installed by `ci/setup.sh`); without it the
//! figures are drawn without labels.

use std::path::Path;
use std::sync::OnceLock;

use plotters::prelude::*;

/// Registers DejaVu Sans as "sans-serif" once; false if the font file is missing.
pub fn ensure_font() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        let candidates = ["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/TTF/DejaVuSans.ttf"];
        for c in candidates {
            if let Ok(bytes) = std::fs::read(c) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

type PlotResult = Result<(), Box<dyn std::error::Error>>;

/// Draws every `losses/*` and `eval/score` series of a metrics.jsonl as small panels.
pub fn learning_curves(jsonl: &Path, png: &Path) -> PlotResult {
    let text = std::fs::read_to_string(jsonl)?;
    let rows: Vec<serde_json::Value> = text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect();
    let keys = ["losses/critic", "losses/actor", "losses/bc", "losses/guidance", "eval/score"];
    let series: Vec<(&str, Vec<(f64, f64)>)> = keys
        .iter()
        .map(|k| {
            let pts =
                rows.iter().filter_map(|r| Some((r["step"].as_f64()?, r.get(*k)?.as_f64()?))).filter(|(_, y)| y.is_finite()).collect();
            (*k, pts)
        })
        .filter(|(_, p): &(&str, Vec<(f64, f64)>)| !p.is_empty())
        .collect();
    let font = ensure_font();
    let root = BitMapBackend::new(png, (400 * series.len().max(1) as u32, 300)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, series.len().max(1)));
    for ((name, pts), area) in series.iter().zip(panels.iter()) {
        let (x0, x1) = (pts.first().map_or(0.0, |p| p.0), pts.last().map_or(1.0, |p| p.0).max(1.0));
        let (mut y0, mut y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        if (y1 - y0).abs() < 1e-12 {
            y0 -= 1.0;
            y1 += 1.0;
        }
        let mut builder = ChartBuilder::on(area);
        builder.margin(10).x_label_area_size(if font { 25 } else { 0 }).y_label_area_size(if font { 50 } else { 0 });
        if font {
            builder.caption(*name, ("sans-serif", 16));
        }
        let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1)?;
        if font {
            chart.configure_mesh().x_labels(4).y_labels(5).draw()?;
        }
        chart.draw_series(LineSeries::new(pts.iter().copied(), &BLUE))?;
    }
    root.present()?;
    Ok(())
}

/// One line of a [`mean_std_chart`]: its label and (x, mean, std) points.
#[derive(Debug, Clone)]
pub struct MeanStdSeries {
    /// The legend label.
    pub label: String,
    /// (x, mean, standard deviation) points, sorted by x.
    pub points: Vec<(f64, f64, f64)>,
}

/// How a [`mean_std_chart`] shows the spread.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spread {
    /// A shaded band mean ± std (learning curves).
    Band,
    /// Error bars at the points (final score against a varied value).
    ErrorBars,
}

/// The i-th colour of the charts' series (matplotlib's tab10, so algorithms are told apart).
fn series_colour(i: usize) -> RGBAColor {
    const TAB10: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = TAB10[i % TAB10.len()];
    RGBColor(r, g, b).to_rgba()
}

/// Draws lines of means with their spread over seeds, one colour per series, with a legend.
pub fn mean_std_chart(png: &Path, title: &str, x_label: &str, y_label: &str, series: &[MeanStdSeries], spread: Spread) -> PlotResult {
    let font = ensure_font();
    let pts = series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, m, s) in pts.filter(|p| p.0.is_finite() && p.1.is_finite()) {
        let s = if s.is_finite() { s } else { 0.0 };
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(m - s), y1.max(m + s));
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x1 - x0 < 1e-12 {
        (x0, x1) = (x0 - 0.5, x1 + 0.5);
    }
    if y1 - y0 < 1e-12 {
        (y0, y1) = (y0 - 1.0, y1 + 1.0);
    }
    let pad = 0.05 * (x1 - x0);
    let root = BitMapBackend::new(png, (640, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut builder = ChartBuilder::on(&root);
    builder.margin(12).x_label_area_size(if font { 40 } else { 0 }).y_label_area_size(if font { 55 } else { 0 });
    if font {
        builder.caption(title, ("sans-serif", 18));
    }
    let mut chart = builder.build_cartesian_2d((x0 - pad)..(x1 + pad), y0..y1)?;
    if font {
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).x_labels(6).y_labels(6).draw()?;
    }
    for (i, s) in series.iter().enumerate() {
        let colour = series_colour(i);
        let finite: Vec<(f64, f64, f64)> = s
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(|&(x, m, d)| (x, m, if d.is_finite() { d } else { 0.0 }))
            .collect();
        match spread {
            Spread::Band if finite.len() > 1 => {
                let mut poly: Vec<(f64, f64)> = finite.iter().map(|&(x, m, d)| (x, m + d)).collect();
                poly.extend(finite.iter().rev().map(|&(x, m, d)| (x, m - d)));
                chart.draw_series(std::iter::once(Polygon::new(poly, colour.mix(0.2).filled())))?;
            }
            Spread::ErrorBars | Spread::Band => {
                chart.draw_series(finite.iter().map(|&(x, m, d)| ErrorBar::new_vertical(x, m - d, m, m + d, colour.stroke_width(1), 6)))?;
            }
        }
        let line = chart.draw_series(LineSeries::new(finite.iter().map(|&(x, m, _)| (x, m)), colour.stroke_width(2)))?;
        if font {
            line.label(s.label.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
        }
        if spread == Spread::ErrorBars || finite.len() == 1 {
            chart.draw_series(finite.iter().map(|&(x, m, _)| Circle::new((x, m), 3, colour.filled())))?;
        }
    }
    if font && !series.is_empty() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()?;
    }
    root.present()?;
    Ok(())
}
