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
