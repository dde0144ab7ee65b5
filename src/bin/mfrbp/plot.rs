//! `mfrbp eval --plot DIR`: the table's figures as SVG (plotters): RMSE against horizon per
//! column with its bootstrap interval, and the reliability diagram of the Gaussians.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use plotters::prelude::*;

use mfrbp::eval::table::Table;
use mfrbp::eval::uncertainty::regions;
use mfrbp::eval::{bootstrap_rmse, HORIZON_STEPS};
use mfrbp::rng::Rng;

/// File names under `--plot DIR`.
pub const RMSE_SVG: &str = "rmse.svg";
pub const RELIABILITY_SVG: &str = "reliability.svg";

fn color(i: usize) -> RGBColor {
    let (r, g, b) = Palette99::pick(i).rgb();
    RGBColor(r, g, b)
}

fn err(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("plotting: {e}")
}

/// Writes both figures into `dir` (created), titled with `caption`; returns their paths.
pub fn write_plots(table: &Table, dir: &Path, caption: &str, resamples: usize, seed: u64) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let rmse = dir.join(RMSE_SVG);
    let reliability = dir.join(RELIABILITY_SVG);
    rmse_plot(table, &rmse, caption, resamples, seed)?;
    reliability_plot(table, &reliability, caption)?;
    Ok(vec![rmse, reliability])
}

/// One column's RMSE per horizon: (horizon s, RMSE, low, high), metres.
type RmseSeries = (String, Vec<(f64, f64, f64, f64)>);

/// RMSE (m) against horizon, one line per column, bars: 95% bootstrap intervals over vehicles.
fn rmse_plot(table: &Table, path: &Path, caption: &str, resamples: usize, seed: u64) -> Result<()> {
    let series: Vec<RmseSeries> = table
        .columns
        .iter()
        .map(|c| {
            let e = c.pooled();
            let mut rng = Rng::new(seed);
            let points = HORIZON_STEPS
                .iter()
                .enumerate()
                .filter_map(|(h, &k)| bootstrap_rmse(&e, k, resamples, &mut rng).map(|i| ((h + 1) as f64, i.value, i.low, i.high)))
                .collect();
            (c.name.clone(), points)
        })
        .collect();
    let top = series.iter().flat_map(|s| s.1.iter().map(|p| p.3)).fold(1.0, f64::max) * 1.05;
    let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("RMSE against horizon, {caption}"), ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.8f64..5.2f64, 0f64..top)
        .map_err(err)?;
    chart.configure_mesh().x_desc("horizon (s)").y_desc("RMSE (m)").x_labels(5).draw().map_err(err)?;
    let n = series.len().max(1) as f64;
    for (i, (name, points)) in series.iter().enumerate() {
        let c = color(i);
        // Columns side by side at each horizon, so their intervals do not hide each other.
        let dx = (i as f64 - (n - 1.0) / 2.0) * 0.04;
        chart
            .draw_series(LineSeries::new(points.iter().map(|p| (p.0 + dx, p.1)), c.stroke_width(2)))
            .map_err(err)?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart.draw_series(points.iter().map(|p| ErrorBar::new_vertical(p.0 + dx, p.2, p.1, p.3, c.filled(), 6))).map_err(err)?;
    }
    chart.configure_series_labels().position(SeriesLabelPosition::UpperLeft).background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Observed against nominal coverage of the 50 / 1σ / 2σ / 90 / 95 % regions, one panel per
/// column, one line per horizon; the diagonal is a calibrated Gaussian.
fn reliability_plot(table: &Table, path: &Path, caption: &str) -> Result<()> {
    let mut regions: Vec<(usize, f64)> = regions().iter().enumerate().map(|(j, r)| (j, r.nominal)).collect();
    regions.sort_by(|a, b| a.1.total_cmp(&b.1));
    let cols = table.columns.len().max(1);
    let root = SVGBackend::new(path, (300 * cols as u32, 340)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (title, body) = root.split_vertically(30);
    title.titled(&format!("Reliability of the predicted Gaussians, {caption}"), ("sans-serif", 18)).map_err(err)?;
    for (panel, column) in body.split_evenly((1, cols)).iter().zip(&table.columns) {
        let e = column.pooled();
        let mut chart = ChartBuilder::on(panel)
            .caption(&column.name, ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(36)
            .build_cartesian_2d(0f64..1f64, 0f64..1f64)
            .map_err(err)?;
        chart.configure_mesh().x_desc("nominal").y_desc("observed").x_labels(6).y_labels(6).draw().map_err(err)?;
        chart.draw_series(LineSeries::new([(0.0, 0.0), (1.0, 1.0)], BLACK.mix(0.4))).map_err(err)?;
        for (h, &k) in HORIZON_STEPS.iter().enumerate() {
            let c = color(h);
            let points: Vec<(f64, f64)> = std::iter::once((0.0, 0.0)).chain(regions.iter().map(|&(j, nominal)| (nominal, e.coverage(k, j)))).collect();
            chart
                .draw_series(LineSeries::new(points.clone(), c.stroke_width(2)))
                .map_err(err)?
                .label(format!("{} s", h + 1))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
            chart.draw_series(points.iter().skip(1).map(|&p| Circle::new(p, 3, c.filled()))).map_err(err)?;
        }
        chart.configure_series_labels().position(SeriesLabelPosition::UpperLeft).background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}
