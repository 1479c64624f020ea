//! `report.html` against `report.md`: the same tables, cell for cell, and a page that needs nothing else.
#![allow(clippy::unwrap_used)]

use super::tests::benchmark;
use super::*;

/// Every Markdown table of `md`: rows of cells (`\|` unescaped), the `|---|` line left out.
fn markdown_tables(md: &str) -> Vec<Vec<Vec<String>>> {
    let mut out: Vec<Vec<Vec<String>>> = Vec::new();
    let mut open = false;
    for line in md.lines() {
        if line.starts_with("|---") {
            continue;
        }
        let Some(inner) = line.strip_prefix("| ").and_then(|l| l.strip_suffix(" |")) else {
            open = false;
            continue;
        };
        if !open {
            out.push(Vec::new());
            open = true;
        }
        let cells: Vec<String> = inner
            .replace("\\|", "\u{1}")
            .split(" | ")
            .map(|c| c.replace('\u{1}', "|"))
            .collect();
        if let Some(t) = out.last_mut() {
            t.push(cells);
        }
    }
    for line in md.lines().filter(|l| l.starts_with("|---")) {
        assert!(line.chars().all(|c| c == '|' || c == '-'), "{line}");
    }
    out
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&")
}

/// The cells of one `<tr>`: each `<th>…</th>` or `<td>…</td>`, unescaped.
fn cells(mut row: &str) -> Vec<String> {
    let mut out = Vec::new();
    while let Some(at) = [row.find("<th>"), row.find("<td>")]
        .into_iter()
        .flatten()
        .min()
    {
        let rest = &row[at + 4..];
        let end = rest.find("</t").unwrap();
        out.push(unescape(&rest[..end]));
        row = &rest[end..];
    }
    out
}

/// Every `<table>` of `html`: its rows' cells.
fn html_tables(html: &str) -> Vec<Vec<Vec<String>>> {
    html.split("<table>")
        .skip(1)
        .map(|t| {
            let body = t.split("</table>").next().unwrap();
            body.split("<tr>")
                .skip(1)
                .map(|row| cells(row.split("</tr>").next().unwrap()))
                .collect()
        })
        .collect()
}

fn out_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("probeact-html-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn the_page_carries_the_markdown_reports_tables_cell_for_cell() {
    let out = out_dir("tables");
    let s = report(&benchmark(), &out).unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(s.files.contains(&out.join("report.html")));
    let (m, h) = (markdown_tables(&s.markdown), html_tables(&html));
    // Table 1, the levels, Table 3, Table 4, detection, intervention, broken, attribution, overhead, time.
    assert!(m.len() >= 9, "{} Markdown tables", m.len());
    assert_eq!(h.len(), m.len(), "tables on the page vs in report.md");
    for (k, (a, b)) in m.iter().zip(&h).enumerate() {
        assert_eq!(a, b, "table {k}");
    }
    // The numbers a reader looks for first are there (Table 1's total row, as report.md has it).
    assert!(h[0]
        .iter()
        .any(|r| r[0] == "total" && r[1] == "18" && r[2] == "16.7 [5.8, 39.2]"));
    // Self-contained: three inline SVG plots, no script, stylesheet or image fetched.
    assert_eq!(html.matches("<svg").count(), 3);
    for fetch in ["<script", "<link", "<img", "src="] {
        assert!(!html.contains(fetch), "{fetch} on the page");
    }
    assert!(html.contains("Success per perturbation level"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn rescued_and_broken_episodes_link_the_videos_that_exist() {
    let out = out_dir("videos");
    let videos = out.join("videos");
    std::fs::create_dir_all(&videos).unwrap();
    // Episode 1 was broken (the synthetic benchmark); only its ProbeAct arm was filmed.
    std::fs::write(videos.join("ep1-probeact.mp4"), b"").unwrap();
    report(&benchmark(), &out).unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("episode 1 (broken)")
            && html.contains("<a href=\"videos/ep1-probeact.mp4\">probeact</a>"),
        "{}",
        &html[html.find("id=\"videos\"").unwrap()..]
    );
    assert!(!html.contains("ep1-baseline.mp4"));
    assert!(html.contains("episode 26 (broken)"));
    // Without the folder, the page says how to make them.
    let _ = std::fs::remove_dir_all(&videos);
    report(&benchmark(), &out).unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("probeact eval --videos DIR"));
    let _ = std::fs::remove_dir_all(&out);
}
