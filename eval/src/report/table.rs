//! [`Table`]: one set of formatted cells written both as Markdown and as CSV, so the two can never disagree.

/// A titled table of already-formatted cells.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Table {
    /// File stem of the CSV (`table1` → `table1.csv`).
    pub name: &'static str,
    /// Heading in the Markdown report.
    pub title: String,
    /// Column headers.
    pub headers: Vec<String>,
    /// Rows of cells, each as long as `headers`.
    pub rows: Vec<Vec<String>>,
    /// Notes printed under the table in Markdown (what the numbers rest on, the rules used).
    pub notes: Vec<String>,
}

impl Table {
    /// An empty table with these headers.
    pub fn new(name: &'static str, title: impl Into<String>, headers: &[&str]) -> Self {
        Self {
            name,
            title: title.into(),
            headers: headers.iter().map(|h| (*h).to_string()).collect(),
            rows: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// Appends a row.
    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    /// Appends a note.
    pub fn note(&mut self, note: impl Into<String>) {
        self.notes.push(note.into());
    }

    /// The Markdown section: heading, table (or "(none)" without rows) and notes.
    #[must_use]
    pub fn to_markdown(&self) -> String {
        let cell = |s: &str| s.replace('|', "\\|");
        let mut out = format!("### {}\n\n", self.title);
        if self.rows.is_empty() {
            out.push_str("(none)\n");
        } else {
            let line = |cells: &[String]| {
                let inner: Vec<String> = cells.iter().map(|c| cell(c)).collect();
                format!("| {} |\n", inner.join(" | "))
            };
            out.push_str(&line(&self.headers));
            out.push_str(&format!("|{}\n", "---|".repeat(self.headers.len())));
            for r in &self.rows {
                out.push_str(&line(r));
            }
        }
        if !self.notes.is_empty() {
            out.push('\n');
            for n in &self.notes {
                out.push_str(&format!("- {n}\n"));
            }
        }
        out
    }

    /// The HTML section (`report.html`): heading, table (or "(none)") and notes, every cell escaped.
    #[must_use]
    pub fn to_html(&self) -> String {
        let mut out = format!(
            "<section id=\"{}\">\n<h3>{}</h3>\n",
            self.name,
            escape(&self.title)
        );
        if self.rows.is_empty() {
            out.push_str("<p>(none)</p>\n");
        } else {
            out.push_str("<table>\n<thead><tr>");
            for h in &self.headers {
                out.push_str(&format!("<th>{}</th>", escape(h)));
            }
            out.push_str("</tr></thead>\n<tbody>\n");
            for r in &self.rows {
                out.push_str("<tr>");
                for c in r {
                    out.push_str(&format!("<td>{}</td>", escape(c)));
                }
                out.push_str("</tr>\n");
            }
            out.push_str("</tbody>\n</table>\n");
        }
        if !self.notes.is_empty() {
            out.push_str("<ul class=\"notes\">\n");
            for n in &self.notes {
                out.push_str(&format!("<li>{}</li>\n", escape(n)));
            }
            out.push_str("</ul>\n");
        }
        out.push_str("</section>\n");
        out
    }

    /// RFC 4180 CSV of the header and rows (notes are Markdown only).
    #[must_use]
    pub fn to_csv(&self) -> String {
        let field = |s: &str| {
            if s.contains([',', '"', '\n', '\r']) {
                format!("\"{}\"", s.replace('"', "\"\""))
            } else {
                s.to_string()
            }
        };
        let line = |cells: &[String]| {
            let f: Vec<String> = cells.iter().map(|c| field(c)).collect();
            format!("{}\n", f.join(","))
        };
        let mut out = line(&self.headers);
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out
    }
}

/// `s` with `&`, `<`, `>` and `"` escaped for HTML text and attribute values.
#[must_use]
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            c => out.push(c),
        }
    }
    out
}

/// A fraction as a percentage with one decimal (`0.4567` → `45.7`).
#[must_use]
pub fn pct(x: f64) -> String {
    format!("{:.1}", 100.0 * x)
}

/// An optional number with `digits` decimals, `–` when absent.
#[must_use]
pub fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "–".to_string(), |v| format!("{v:.digits$}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_and_csv_carry_the_same_cells() {
        let mut t = Table::new("t", "T", &["a", "b"]);
        t.row(vec!["1".into(), "x,y".into()]);
        t.row(vec!["p|q".into(), "say \"hi\"".into()]);
        t.note("rests on 2 rows");
        assert_eq!(t.to_csv(), "a,b\n1,\"x,y\"\np|q,\"say \"\"hi\"\"\"\n");
        let md = t.to_markdown();
        assert!(
            md.contains("| a | b |\n|---|---|\n| 1 | x,y |\n| p\\|q | say \"hi\" |\n"),
            "{md}"
        );
        assert!(md.contains("- rests on 2 rows"));
        let html = t.to_html();
        assert!(
            html.contains("<tr><td>p|q</td><td>say &quot;hi&quot;</td></tr>"),
            "{html}"
        );
        assert!(html.contains("<li>rests on 2 rows</li>"));
        assert_eq!(escape("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
        assert!(Table::new("e", "E", &["a"])
            .to_markdown()
            .contains("(none)"));
        assert_eq!(
            (pct(0.4567), opt(None, 2), opt(Some(0.126), 2)),
            ("45.7".into(), "–".into(), "0.13".into())
        );
    }
}
