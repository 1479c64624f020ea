//! The plots of `report.html`, drawn with plotters' SVG backend (text stays text: the browser draws it, so no
//! font files are needed): success per category and per level, two bars per group with 95 % Wilson intervals,
//! and the attribution of ProbeAct's failures.

use plotters::prelude::*;

use super::plot::BAR;
use super::stats::wilson;
use super::success::CategoryCounts;
use crate::error::EvalError;

fn err(e: impl std::fmt::Display) -> EvalError {
    EvalError::Format {
        path: "report.html".into(),
        reason: format!("drawing a plot: {e}"),
    }
}

/// Plot height, pixels.
pub const HEIGHT: u32 = 360;
/// Half a bar's width in group units (a group is 1 wide; its two bars sit at ±[`OFFSET`]).
const HALF: f64 = 0.17;
/// Bar centres' offset from the group's centre.
const OFFSET: f64 = 0.2;

/// Success per group (categories or levels with n > 0): baseline and ProbeAct bars, 0–100 %, each with its
/// 95 % Wilson interval; the group's label says its n.
///
/// # Errors
/// [`EvalError::Format`] if plotters fails to draw.
pub fn rate_plot(title: &str, counts: &[CategoryCounts]) -> Result<String, EvalError> {
    let groups: Vec<&CategoryCounts> = counts.iter().filter(|c| c.n > 0).collect();
    let n = groups.len().max(1);
    let width = u32::try_from(140 + 120 * n).unwrap_or(u32::MAX).max(520);
    let names: Vec<String> = groups
        .iter()
        .map(|c| format!("{} (n={})", c.category, c.n))
        .collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(52)
            .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), 0f64..100f64)
            .map_err(err)?;
        let label = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                names.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&label)
            .y_desc("success %")
            .y_label_formatter(&|y| format!("{y:.0}"))
            .draw()
            .map_err(err)?;
        for (arm, name) in [(0usize, "baseline"), (1, "ProbeAct")] {
            let colour = RGBColor(BAR[arm][0], BAR[arm][1], BAR[arm][2]);
            let dx = if arm == 0 { -OFFSET } else { OFFSET };
            let k = |c: &CategoryCounts| if arm == 0 { c.baseline } else { c.probeact };
            chart
                .draw_series(groups.iter().enumerate().map(|(i, c)| {
                    let rate = 100.0 * k(c) as f64 / c.n as f64;
                    let x = i as f64 + dx;
                    Rectangle::new([(x - HALF, 0.0), (x + HALF, rate)], colour.filled())
                }))
                .map_err(err)?
                .label(name)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
                });
            chart
                .draw_series(groups.iter().enumerate().filter_map(|(i, c)| {
                    let (lo, hi) = wilson(k(c), c.n)?;
                    let rate = 100.0 * k(c) as f64 / c.n as f64;
                    Some(ErrorBar::new_vertical(
                        i as f64 + dx,
                        100.0 * lo,
                        rate,
                        100.0 * hi,
                        BLACK.stroke_width(1),
                        10,
                    ))
                }))
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Horizontal bars: ProbeAct failures per link of the chain (`(link, failures, of which broken)`), the broken
/// share drawn darker.
///
/// # Errors
/// [`EvalError::Format`] if plotters fails to draw.
pub fn attribution_plot(rows: &[(String, usize, usize)]) -> Result<String, EvalError> {
    let n = rows.len().max(1);
    let top = rows.iter().map(|r| r.1).max().unwrap_or(0).max(1);
    let height = u32::try_from(90 + 30 * n).unwrap_or(u32::MAX);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "ProbeAct failures by the link that broke",
                ("sans-serif", 16),
            )
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(170)
            .build_cartesian_2d(0f64..(top as f64 * 1.1), -0.5f64..(n as f64 - 0.5))
            .map_err(err)?;
        // Row 0 at the top, as in the table.
        let name = |y: &f64| {
            let i = y.round();
            if (y - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < rows.len() {
                rows[rows.len() - 1 - i as usize].0.clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(n)
            .y_label_formatter(&name)
            .x_desc("failures")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .draw()
            .map_err(err)?;
        let (all, broken) = (
            RGBColor(BAR[1][0], BAR[1][1], BAR[1][2]),
            RGBColor(150, 70, 10),
        );
        let at = |i: usize| (rows.len() - 1 - i) as f64;
        chart
            .draw_series(rows.iter().enumerate().map(|(i, r)| {
                Rectangle::new(
                    [(0.0, at(i) - 0.35), (r.1 as f64, at(i) + 0.35)],
                    all.filled(),
                )
            }))
            .map_err(err)?
            .label("failures")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], all.filled()));
        chart
            .draw_series(rows.iter().enumerate().map(|(i, r)| {
                Rectangle::new(
                    [(0.0, at(i) - 0.35), (r.2 as f64, at(i) + 0.35)],
                    broken.filled(),
                )
            }))
            .map_err(err)?
            .label("of which broken")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], broken.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn counts(category: &str, n: usize, baseline: usize, probeact: usize) -> CategoryCounts {
        CategoryCounts {
            category: category.into(),
            n,
            baseline,
            probeact,
            rescued: 0,
            broken: 0,
        }
    }

    /// Every `<rect>` of `fill` colour: (x, y, width, height).
    fn rects(svg: &str, fill: &str) -> Vec<[f64; 4]> {
        svg.split("<rect")
            .skip(1)
            .filter(|r| r.contains(&format!("fill=\"{fill}\"")))
            .map(|r| {
                let attr = |a: &str| -> f64 {
                    let at = r.find(&format!(" {a}=\"")).unwrap() + a.len() + 3;
                    r[at..].split('"').next().unwrap().parse().unwrap()
                };
                [attr("x"), attr("y"), attr("width"), attr("height")]
            })
            .collect()
    }

    #[test]
    fn bars_are_as_tall_as_their_rates_with_their_labels_and_intervals() {
        let cs = vec![
            counts("camera", 10, 5, 10),
            counts("empty", 0, 0, 0),
            counts("total", 10, 5, 10),
        ];
        let svg = rate_plot("success per category", &cs).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..80.min(svg.len())]);
        // Baseline bars (5/10) are half as tall as ProbeAct's (10/10); the empty category is skipped.
        let (b, p) = (rects(&svg, "#5A78AA"), rects(&svg, "#E68C28"));
        // One bar per drawn group, plus the legend's swatch.
        assert_eq!((b.len(), p.len()), (3, 3), "{svg}");
        let tall = |v: &[[f64; 4]]| v.iter().map(|r| r[3]).fold(0.0, f64::max);
        let ratio = tall(&b) / tall(&p);
        assert!(
            (ratio - 0.5).abs() < 0.02,
            "baseline/probeact height {ratio}"
        );
        for text in [
            "camera (n=10)",
            "total (n=10)",
            "success %",
            "baseline",
            "ProbeAct",
        ] {
            assert!(svg.contains(text), "{text} missing");
        }
        assert!(!svg.contains("empty (n=0)"));
        // Error bars: the Wilson interval of 5/10 is drawn as lines.
        assert!(svg.matches("<polyline").count() + svg.matches("<line").count() >= 4);
    }

    #[test]
    fn attribution_bars_count_failures() {
        let rows = vec![
            ("probe wrong".to_string(), 4, 1),
            ("policy (not addressed)".to_string(), 2, 0),
        ];
        let svg = attribution_plot(&rows).unwrap();
        let all = rects(&svg, "#E68C28");
        let widths: Vec<f64> = all.iter().map(|r| r[2]).collect();
        // 4 and 2 failures (and the legend swatch).
        let (w4, w2) = (widths[0], widths[1]);
        assert!((w4 / w2 - 2.0).abs() < 0.05, "{widths:?}");
        assert!(svg.contains("probe wrong") && svg.contains("policy (not addressed)"));
    }
}
