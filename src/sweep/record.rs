//! A Rerun recording of a finished sweep (`bikecheck sweep --rrd FILE`): per model, the map
//! (the same heatmap PNG as `<model>.png`), every case as a point on the axis plane coloured by
//! pass or fail, and the validity boundary as a curve; plus the boundary table as a document.
//!
//! The maps are images under `maps/<model>`; the cases and the boundary are drawn under
//! `plane/<model>` on a square of side 100 (axis 1 across, axis 2 up: 2D views count y down, so
//! y = 100 (1 - u)), so that axes of different units share one view; each point's label (shown
//! on hover) gives its real values and metric.

use super::output::{passes, Written};
use crate::record::{self, RecordError};
use rerun::blueprint::{ContainerLike, Grid, Horizontal, Spatial2DView, TextDocumentView};
use rerun::{Color, EncodedImage, LineStrips2D, Points2D, TextDocument};
use std::path::Path;

/// Colour of a case within tolerance (blue, as in the PNG maps).
const PASS: [u8; 3] = [60, 120, 230];
/// Colour of a case beyond tolerance (red).
const FAIL: [u8; 3] = [220, 60, 50];

/// Position of `v` on an axis running from `lo` to `hi`, scaled to 0..1 (0.5 for a single
/// value), logarithmically for a log axis.
fn unit(v: f64, lo: f64, hi: f64, log: bool) -> f32 {
    let (v, lo, hi) = if log && lo > 0.0 && v > 0.0 {
        (v.ln(), lo.ln(), hi.ln())
    } else {
        (v, lo, hi)
    };
    if hi > lo {
        ((v - lo) / (hi - lo)) as f32
    } else {
        0.5
    }
}

/// Write the sweep's recording to `path` (atomically); returns its size, bytes.
pub fn record_sweep(w: &Written, out_dir: &Path, path: &Path) -> Result<u64, RecordError> {
    let s = &w.settings;
    let name = format!("sweep {}", s.name);
    record::record_file_with(path, &name, |rec| {
        let a1 = &s.axes[0];
        let a2 = s.axes.get(1);
        let scale = |i: usize, v: f64| -> f32 {
            let a = &s.axes[i];
            let (lo, hi) = (a.values[0], a.values[a.values.len() - 1]);
            unit(v, lo, hi, a.spacing == super::Spacing::Log)
        };
        let plane = |u: f32, v: f32| -> [f32; 2] { [100.0 * u, 100.0 * (1.0 - v)] };
        let pos = |vals: &[f64]| -> [f32; 2] {
            let y = if a2.is_some() { scale(1, vals[1]) } else { 0.5 };
            plane(scale(0, vals[0]), y)
        };
        let radius = 45.0 / (a1.values.len().max(a2.map_or(1, |a| a.values.len())) as f32);
        for m in &w.summary.models {
            let base = format!("maps/{}", m.model);
            let png = if s.axes.len() == 2 {
                out_dir.join(format!("{}.png", m.model))
            } else {
                out_dir.join("models.png")
            };
            if let Ok(bytes) = std::fs::read(&png) {
                rec.log_static(
                    format!("{base}/heatmap"),
                    &EncodedImage::from_file_contents(bytes),
                )?;
            }
            let mut points = Vec::with_capacity(w.cases.len());
            let mut colors = Vec::with_capacity(w.cases.len());
            let mut labels = Vec::with_capacity(w.cases.len());
            for c in &w.cases {
                let metric = c.models.get(&m.model).and_then(|o| o.metric);
                points.push(pos(&c.values));
                let ok = passes(metric, s.tolerance);
                let [r, g, b] = if ok { PASS } else { FAIL };
                colors.push(Color::from_rgb(r, g, b));
                let values: Vec<String> = s
                    .axes
                    .iter()
                    .zip(&c.values)
                    .map(|(a, v)| format!("{} = {v} {}", a.label, a.unit))
                    .collect();
                let metric = metric.map_or("none".to_string(), |v| format!("{v:.4}"));
                labels.push(format!(
                    "{}: {} {} = {metric}",
                    values.join(", "),
                    s.state,
                    s.metric.name()
                ));
            }
            rec.log_static(
                format!("plane/{}/cases", m.model),
                &Points2D::new(points)
                    .with_colors(colors)
                    .with_labels(labels)
                    .with_radii([radius])
                    .with_show_labels(false),
            )?;
            let curve: Vec<[f32; 2]> = m
                .boundary
                .iter()
                .filter_map(|b| {
                    let x = b.max_valid?;
                    let y = match (a2, b.axis2) {
                        (Some(_), Some(v)) => scale(1, v),
                        _ => 0.5,
                    };
                    Some(plane(scale(0, x), y))
                })
                .collect();
            if !curve.is_empty() {
                let [r, g, b] = record::shapes::source_colour(&m.model);
                rec.log_static(
                    format!("plane/{}/boundary", m.model),
                    &LineStrips2D::new([curve])
                        .with_colors([Color::from_rgb(r, g, b)])
                        .with_radii([radius * 0.4]),
                )?;
            }
        }
        // Layout: per model its map beside its case plane, in a grid; the table on the right.
        let rows: Vec<ContainerLike> = w
            .summary
            .models
            .iter()
            .map(|m| {
                Horizontal::new([
                    Spatial2DView::new(format!("{} map", m.model))
                        .with_origin(format!("maps/{}", m.model))
                        .into(),
                    Spatial2DView::new(format!("{} cases", m.model))
                        .with_origin(format!("plane/{}", m.model))
                        .into(),
                ])
                .into()
            })
            .collect();
        let root = Horizontal::new([
            Grid::new(rows).into(),
            TextDocumentView::new("Boundary")
                .with_origin("summary")
                .into(),
        ])
        .with_column_shares([3.0, 1.0]);
        record::send_layout(rec, root)?;
        rec.log_static(
            "summary",
            &TextDocument::from_markdown(format!(
                "sweep {} ({} cases), tolerance {} on {} of {}\n\n```\n{}```\n",
                s.name,
                s.cases,
                s.tolerance,
                s.metric.name(),
                s.state,
                w.boundary_table
            )),
        )?;
        Ok(())
    })
}
