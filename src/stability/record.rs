//! A Rerun recording of a stability study (`bikecheck stability --rrd FILE`): the root locus
//! as plots against speed, engine eigenvalues as markers beside the theory's lines, the
//! root-locus picture, and the table.
//!
//! Speed is the plots' x axis: Rerun's plots run along a timeline, so the measured mean speed of
//! each engine run is written on a timeline `speed_m_per_s` as a duration whose seconds are the
//! speed in m/s (the viewer shows 4.25 m/s as "+4.25s").

use super::report::StudyReport;
use crate::analytic::whipple::Complex;
use crate::record::{self, shapes::source_colour, RecordError};
use rerun::blueprint::{Horizontal, Spatial2DView, TextDocumentView, TimeSeriesView, Vertical};
use rerun::{Color, EncodedImage, Scalars, SeriesLines, SeriesPoints, TextDocument, TimeColumn};
use std::path::Path;

/// Timeline of the plots: speed, m/s (as duration seconds).
pub const SPEED_TIMELINE: &str = "speed_m_per_s";

/// The k-th eigenvalue of each row (sorted by real part, then imaginary), NaN where missing.
fn nth(rows: &[Vec<Complex>], k: usize) -> (Vec<f64>, Vec<f64>) {
    rows.iter()
        .map(|e| e.get(k).map_or((f64::NAN, f64::NAN), |c| (c.re, c.im)))
        .unzip()
}

/// Write the study's recording to `path` (atomically), with the root-locus PNG `picture` if
/// given; returns the file size, bytes.
pub fn record_study(
    rep: &StudyReport,
    picture: Option<&Path>,
    path: &Path,
) -> Result<u64, RecordError> {
    record::record_file_with(path, &format!("stability {}", rep.bicycle), |rec| {
        let speeds: Vec<f64> = rep.rows.iter().map(|r| r.run.mean_speed).collect();
        let column = || TimeColumn::new_duration_secs(SPEED_TIMELINE, speeds.iter().copied());
        let engine: Vec<Vec<Complex>> = rep
            .rows
            .iter()
            .map(|r| r.run.fit.eigenvalues.clone())
            .collect();
        let theory: Vec<Vec<Complex>> = rep.rows.iter().map(|r| r.theory.clone()).collect();
        for (source, rows) in [("theory", &theory), ("engine", &engine)] {
            let [r, g, b] = source_colour(if source == "theory" {
                "whipple"
            } else {
                "engine"
            });
            for k in 0..4 {
                let (re, im) = nth(rows, k);
                // Only the upper half plane of the imaginary parts, as in Meijaard's Fig. 3.
                let im: Vec<f64> = im
                    .iter()
                    .map(|v| if *v > 0.0 { *v } else { f64::NAN })
                    .collect();
                for (part, values) in [("re", re), ("im", im)] {
                    let entity = format!("locus/{part}/{source}/{k}");
                    let name = format!("{source} {part} s{k} [1/s]");
                    if source == "theory" {
                        rec.log_static(
                            entity.as_str(),
                            &SeriesLines::new()
                                .with_names([name])
                                .with_colors([Color::from_rgb(r, g, b)]),
                        )?;
                    } else {
                        rec.log_static(
                            entity.as_str(),
                            &SeriesPoints::new()
                                .with_names([name])
                                .with_colors([Color::from_rgb(r, g, b)]),
                        )?;
                    }
                    rec.send_columns(
                        entity.as_str(),
                        [column()],
                        Scalars::new(values).columns_of_unit_batches()?,
                    )?;
                }
            }
        }
        if let Some(p) = picture {
            if let Ok(bytes) = std::fs::read(p) {
                rec.log_static("root_locus", &EncodedImage::from_file_contents(bytes))?;
            }
        }
        rec.log_static(
            "table",
            &TextDocument::from_markdown(format!("```\n{}```\n", rep.to_table())),
        )?;
        // Layout: real and imaginary parts against speed on the left, picture and table right.
        let plots = Vertical::new([
            TimeSeriesView::new("Re(s) [1/s] against speed [m/s]")
                .with_origin("locus/re")
                .into(),
            TimeSeriesView::new("Im(s) > 0 [1/s] against speed [m/s]")
                .with_origin("locus/im")
                .into(),
        ]);
        let side = Vertical::new([
            Spatial2DView::new("Root locus")
                .with_origin("root_locus")
                .into(),
            TextDocumentView::new("Table").with_origin("table").into(),
        ]);
        record::send_layout(
            rec,
            Horizontal::new([plots.into(), side.into()]).with_column_shares([1.4, 1.0]),
        )?;
        Ok(())
    })
}
