//! `report.html`: the report as one self-contained page — the same [`Table`]s as `report.md` (so the two carry
//! the same cells), the plots inline as SVG ([`super::svg`]), and links to the videos of the rescued and broken
//! episodes where `eval --videos` made them. No script, no external file but the videos it links.

use std::path::{Path, PathBuf};

use super::table::{escape, Table};
use crate::benchmark::Arm;
use crate::cli::video::episodes::EpisodeVideos;

/// A paired episode whose outcome the chain changed, and the videos of its arms that exist.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Changed {
    /// Manifest id.
    pub id: usize,
    /// `rescued` or `broken`.
    pub outcome: &'static str,
    /// Task, category and level, as a reader names the episode.
    pub what: String,
    /// (arm, link target) for each arm's video found.
    pub videos: Vec<(Arm, String)>,
}

/// The page's parts, in reading order.
#[derive(Debug, Clone, Default)]
pub struct Page<'a> {
    /// The report's header (Markdown: a `# ` title and `- ` lines).
    pub header: &'a str,
    /// Markdown notes after the header (which renderer ran what), shown verbatim.
    pub notes: &'a str,
    /// The tables.
    pub tables: &'a [Table],
    /// SVG plots, each after the table of that name.
    pub plots: Vec<(&'static str, String)>,
    /// Rescued and broken episodes.
    pub changed: Vec<Changed>,
    /// The videos' folder as given (said when none was found).
    pub videos_dir: Option<PathBuf>,
    /// Table 5 (a CSV, shown verbatim), with where it came from.
    pub table5: Option<(String, String)>,
}

const STYLE: &str =
    "body{font-family:sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:.5em 0;font-size:13px}\
th,td{border:1px solid #bbb;padding:3px 7px;text-align:right}\
th{background:#eee}td:first-child,th:first-child{text-align:left}\
ul.notes{font-size:12px;color:#555}h3{margin-top:1.6em}\
figure{margin:.5em 0}pre{background:#f6f6f6;padding:.5em;font-size:12px;overflow-x:auto}";

/// `href` for `file` seen from a page in `page_dir`: relative when `file` lies under it, else absolute.
#[must_use]
pub fn href(file: &Path, page_dir: &Path) -> String {
    let (f, d) = (
        file.canonicalize().unwrap_or_else(|_| file.to_path_buf()),
        page_dir
            .canonicalize()
            .unwrap_or_else(|_| page_dir.to_path_buf()),
    );
    match f.strip_prefix(&d) {
        Ok(rel) => rel.to_string_lossy().replace('\\', "/"),
        Err(_) => format!("file://{}", f.display()),
    }
}

/// The videos of episode `id` in `dir` (`eval --videos`: `ep<id>-<arm>.mp4`), linked from `page_dir`.
#[must_use]
pub fn videos_of(dir: &Path, id: usize, page_dir: &Path) -> Vec<(Arm, String)> {
    [Arm::Baseline, Arm::Probeact]
        .into_iter()
        .filter_map(|arm| {
            let p = EpisodeVideos::path(dir, id, arm);
            p.is_file().then(|| (arm, href(&p, page_dir)))
        })
        .collect()
}

fn header_html(md: &str) -> String {
    let mut out = String::new();
    let mut items = Vec::new();
    for line in md.lines() {
        if let Some(t) = line.strip_prefix("# ") {
            out.push_str(&format!("<h1>{}</h1>\n", escape(t)));
        } else if let Some(t) = line.strip_prefix("- ") {
            items.push(format!("<li>{}</li>", escape(t)));
        } else if !line.trim().is_empty() {
            items.push(format!("<li>{}</li>", escape(line)));
        }
    }
    out.push_str(&format!("<ul>\n{}\n</ul>\n", items.join("\n")));
    out
}

fn changed_html(page: &Page<'_>) -> String {
    let mut out = String::from("<section id=\"videos\">\n<h3>Rescued and broken episodes</h3>\n");
    if page.changed.is_empty() {
        out.push_str("<p>No paired episode changed outcome.</p>\n");
    } else {
        out.push_str("<ul>\n");
        for c in &page.changed {
            let links: Vec<String> = c
                .videos
                .iter()
                .map(|(arm, h)| format!("<a href=\"{}\">{}</a>", escape(h), arm.name()))
                .collect();
            out.push_str(&format!(
                "<li>episode {} ({}), {}: {}</li>\n",
                c.id,
                c.outcome,
                escape(&c.what),
                if links.is_empty() {
                    "no video".to_string()
                } else {
                    links.join(" · ")
                }
            ));
        }
        out.push_str("</ul>\n");
    }
    if page.changed.iter().all(|c| c.videos.is_empty()) && !page.changed.is_empty() {
        out.push_str(&match &page.videos_dir {
            Some(d) => format!(
                "<p>No video of these episodes in {}.</p>\n",
                escape(&d.display().to_string())
            ),
            None => "<p>Videos: <code>probeact eval --videos DIR</code> films the episodes, \
                     <code>probeact report --videos DIR</code> links them here.</p>\n"
                .to_string(),
        });
    }
    out.push_str("</section>\n");
    out
}

/// The whole page.
#[must_use]
pub fn page(p: &Page<'_>) -> String {
    let title = p
        .header
        .lines()
        .find_map(|l| l.strip_prefix("# "))
        .unwrap_or("ProbeAct benchmark report");
    let mut out = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n\
         <style>{STYLE}</style>\n</head>\n<body>\n",
        escape(title)
    );
    out.push_str(&header_html(p.header));
    if !p.notes.trim().is_empty() {
        out.push_str(&format!("<pre>{}</pre>\n", escape(p.notes.trim())));
    }
    for t in p.tables {
        out.push_str(&t.to_html());
        for (_, svg) in p.plots.iter().filter(|(after, _)| *after == t.name) {
            out.push_str(&format!("<figure>\n{svg}\n</figure>\n"));
        }
        if t.name == "broken" {
            out.push_str(&changed_html(p));
        }
    }
    if let Some((from, csv)) = &p.table5 {
        out.push_str(&format!(
            "<section id=\"table5\">\n<h3>Table 5: probe R² by layer × pooling (from {}, verbatim)</h3>\n\
             <pre>{}</pre>\n</section>\n",
            escape(from),
            escape(csv)
        ));
    }
    out.push_str("</body>\n</html>\n");
    out
}
