//! Table 5 of the paper from a sweep: CSV (one row per channel, every figure) and Markdown (layers ×
//! poolings, held-out R², the best cell in bold, untrained channels as `—` with the reason below).

use super::{layer_name, SweepRow};
use probeact_probe::Pooling;
use std::fmt::Write as _;

/// One row per channel; untrained channels keep their layer, pooling and dim, empty figures and a `note`.
pub fn csv(rows: &[SweepRow]) -> String {
    let mut s = String::from(
        "layer,pooling,dim,pca,r_squared,mean_error_cm,median_error_cm,p90_error_cm,precision,recall,\
         train_frames,val_frames,val_objects,epochs,train_seconds,test_frames,test_r_squared,\
         test_median_error_cm,test_p90_error_cm,file,note\n",
    );
    for row in rows {
        let l = row.layer.map_or(String::new(), |l| l.to_string());
        let _ = write!(s, "{l},{},{},", row.pooling, row.dim);
        match &row.result {
            Ok(r) => {
                let file = r
                    .file
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let test = r.report.test.map_or(",,".to_string(), |t| {
                    format!(
                        "{:.6},{:.3},{:.3}",
                        t.r_squared, t.median_error_cm, t.p90_error_cm
                    )
                });
                let _ = writeln!(
                    s,
                    "{},{:.6},{:.3},{:.3},{:.3},{:.4},{:.4},{},{},{},{},{:.2},{},{test},{file},",
                    r.pca,
                    r.val.r_squared,
                    r.val.mean_error_cm,
                    r.val.median_error_cm,
                    r.val.p90_error_cm,
                    r.val.precision,
                    r.val.recall,
                    r.report.train_frames,
                    r.report.val_frames,
                    r.val.objects,
                    r.report.history.len(),
                    r.report.pca_seconds + r.report.train_seconds,
                    r.report.test_frames,
                );
            }
            Err(why) => {
                // CSV-quoted: reasons contain commas.
                let _ = writeln!(s, ",,,,,,,,,,,,,,,,,\"{}\"", why.replace('"', "\"\""));
            }
        }
    }
    s
}

/// Layers (rows, ascending) × poolings (columns, in dataset order), held-out R² to three decimals.
pub fn markdown(rows: &[SweepRow]) -> String {
    let mut poolings: Vec<Pooling> = Vec::new();
    let mut layers: Vec<Option<u32>> = Vec::new();
    for r in rows {
        if !poolings.contains(&r.pooling) {
            poolings.push(r.pooling);
        }
        if !layers.contains(&r.layer) {
            layers.push(r.layer);
        }
    }
    layers.sort();
    let r2 = |r: &SweepRow| r.result.as_ref().ok().map(|c| c.val.r_squared);
    let best = rows.iter().filter_map(r2).fold(f64::NEG_INFINITY, f64::max);
    let mut s = String::from("| layer |");
    for p in &poolings {
        let _ = write!(s, " {p} |");
    }
    s += "\n|---|";
    s += &"---|".repeat(poolings.len());
    s += "\n";
    for l in &layers {
        let _ = write!(s, "| {} |", layer_name(*l));
        for p in &poolings {
            let cell = rows.iter().find(|r| r.layer == *l && r.pooling == *p);
            match cell.map(|c| (c, r2(c))) {
                Some((_, Some(v))) if v == best => {
                    let _ = write!(s, " **{v:.3}** |");
                }
                Some((_, Some(v))) => {
                    let _ = write!(s, " {v:.3} |");
                }
                Some((_, None)) => s += " — |",
                None => s += " |",
            }
        }
        s += "\n";
    }
    if let Some(r) = rows.iter().find_map(|r| r.result.as_ref().ok()) {
        let _ = writeln!(
            s,
            "\nHeld-out R² (Eq. 3) on {} frames of held-out episodes ({} training frames, {} epochs).",
            r.report.val_frames,
            r.report.train_frames,
            r.report.history.len()
        );
    }
    // The cell chosen on validation, scored on the test split nothing was chosen on.
    let chosen = rows
        .iter()
        .filter_map(|r| r.result.as_ref().ok().map(|c| (r, c)))
        .find(|(_, c)| c.val.r_squared == best);
    if let Some((row, t)) = chosen.and_then(|(r, c)| c.report.test.map(|t| (r, t))) {
        let _ = writeln!(
            s,
            "\nChosen on validation: layer {} {}. Its test split ({} frames of episodes used neither to \
             train nor to choose): R² {:.3}, median error {:.2} cm, 90th percentile {:.2} cm.",
            layer_name(row.layer),
            row.pooling,
            t.frames,
            t.r_squared,
            t.median_error_cm,
            t.p90_error_cm
        );
    }
    for r in rows {
        if let Err(why) = &r.result {
            let _ = writeln!(
                s,
                "- layer {} {}: not trained: {why}",
                layer_name(r.layer),
                r.pooling
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::super::ChannelResult;
    use super::*;
    use probeact_probe::{ProbeMetrics, TrainReport};

    fn row(layer: u32, pooling: Pooling, r2: Option<f64>) -> SweepRow {
        let metrics = |r_squared| ProbeMetrics {
            r_squared,
            mean_error_cm: 2.0,
            median_error_cm: 1.5,
            p90_error_cm: 3.0,
            precision: 1.0,
            recall: 0.5,
            objects: 20,
            frames: 10,
        };
        SweepRow {
            layer: Some(layer),
            pooling,
            dim: 16,
            result: r2
                .map(metrics)
                .map(|val| ChannelResult {
                    layer: Some(layer),
                    pooling,
                    dim: 16,
                    pca: 4,
                    val,
                    report: TrainReport {
                        train_frames: 30,
                        val_frames: 10,
                        // Layer 1's channels also have a test split.
                        test_frames: if layer == 1 { 10 } else { 0 },
                        test: (layer == 1).then(|| metrics(0.7)),
                        history: Vec::new(),
                        kept_epoch: 0,
                        pca_seconds: 0.5,
                        train_seconds: 1.0,
                        samples_per_second: 1.0,
                    },
                    file: format!("probe_L{layer}.safetensors").into(),
                })
                .ok_or_else(|| "constant, so untrained".to_string()),
        }
    }

    #[test]
    fn the_markdown_table_is_layers_by_poolings_with_the_best_in_bold() {
        let rows = vec![
            row(1, Pooling::ImgMean, Some(0.5)),
            row(0, Pooling::ImgMean, Some(0.25)),
            row(0, Pooling::LastToken, None),
            row(1, Pooling::LastToken, Some(0.75)),
        ];
        let md = markdown(&rows);
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines[0], "| layer | img-mean | last |");
        assert_eq!(lines[2], "| 0 | 0.250 | — |");
        assert_eq!(lines[3], "| 1 | 0.500 | **0.750** |");
        assert!(md.contains("on 10 frames of held-out episodes (30 training frames"));
        assert!(md.contains("- layer 0 last: not trained: constant, so untrained"));
        assert!(
            md.contains("Chosen on validation: layer 1 last. Its test split (10 frames")
                && md.contains("R² 0.700, median error 1.50 cm, 90th percentile 3.00 cm."),
            "{md}"
        );
        // Without a test split there is no such line.
        assert!(!markdown(&rows[1..3]).contains("Chosen on validation"));
    }

    #[test]
    fn the_csv_has_one_row_per_channel_with_the_same_columns() {
        let rows = vec![
            row(0, Pooling::ImgMean, Some(0.25)),
            row(0, Pooling::LastToken, None),
        ];
        let text = csv(&rows);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        let cols = lines[0].split(',').count();
        assert_eq!(lines[1].split(',').count(), cols);
        assert!(lines[1].starts_with("0,img-mean,16,4,0.250000,2.000,1.500,3.000,"));
        assert!(
            lines[1].ends_with(",0,,,,probe_L0.safetensors,"),
            "{}",
            lines[1]
        );
        let with_test = csv(&[row(1, Pooling::ImgMean, Some(0.5))]);
        assert!(
            with_test.contains(",10,0.700000,1.500,3.000,probe_L1.safetensors,"),
            "{with_test}"
        );
        assert!(lines[2].starts_with("0,last,16,,,"));
        assert!(lines[2].ends_with("\"constant, so untrained\""));
        assert_eq!(
            lines[2].split(',').count(),
            cols + 1,
            "the note holds one comma"
        );
    }
}
