//! Reading several results files as one run: what `merge` and `report` share.
//!
//! Files combine only when their headers' fingerprints agree; the files of a run split over two renderers
//! (shards on a GPU machine and on a CPU one) combine only when the caller allows it (`--mixed-renderers`),
//! and then every record keeps its own `renderer`, so the report can say which episodes ran where. A file
//! written before results headers existed can be read alone (with a warning), never combined.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use super::header::{ResultsHeader, RENDERER_FIELD};
use super::jsonl;
use super::record::{Arm, EpisodeRecord};
use crate::error::EvalError;

/// The value of a merged header's `renderer` when its records ran on several.
pub const MIXED: &str = "mixed";

/// The fingerprint field that may differ between the files of a run split over parts of one manifest
/// (`merge --parts`), each part checked against the whole by the caller.
pub const MANIFEST_FIELD: &str = "manifest_sha256";

/// Several results files read as one run.
#[derive(Debug, Clone)]
pub struct Combined {
    /// The run's header (the first file's, with `renderer` = [`MIXED`] and `renderers` listed when its
    /// records ran on several); `None` for one file written before headers.
    pub header: Option<ResultsHeader>,
    /// Every record, in file order.
    pub records: Vec<EpisodeRecord>,
    /// For each record, the index in `paths` of the file it came from.
    pub origin: Vec<usize>,
    /// Each file's own header, in `paths` order (`None`: written before headers).
    pub headers: Vec<Option<ResultsHeader>>,
}

fn refuse(path: &Path, reason: String) -> EvalError {
    EvalError::Format {
        path: path.to_path_buf(),
        reason,
    }
}

/// Reads `paths` as one run.
///
/// # Errors
/// As [`jsonl::read`]; [`EvalError::Format`] naming the file for a header whose fingerprint differs from the
/// first file's (with the fields), a header-less file beside others, or a duplicate (id, arm) (naming both
/// files); [`EvalError::Config`] when the files hold no records (naming them).
pub fn combine(paths: &[PathBuf], mixed_renderers: bool) -> Result<Combined, EvalError> {
    combine_allowing(paths, mixed_renderers, &[])
}

/// As [`combine`], with the fingerprint fields named in `also_allowed` free to differ between the files too
/// (e.g. [`MANIFEST_FIELD`] for `merge --parts`, which then checks each file's manifest itself).
///
/// # Errors
/// As [`combine`].
pub fn combine_allowing(
    paths: &[PathBuf],
    mixed_renderers: bool,
    also_allowed: &[&str],
) -> Result<Combined, EvalError> {
    let mut first: Option<(&Path, ResultsHeader)> = None;
    let mut seen: BTreeMap<(usize, Arm), &Path> = BTreeMap::new();
    let mut records = Vec::new();
    let mut origin = Vec::new();
    let mut renderers = BTreeSet::new();
    let mut headers = Vec::with_capacity(paths.len());
    for (index, path) in paths.iter().enumerate() {
        let file = jsonl::read::<EpisodeRecord>(path)?;
        headers.push(file.header.clone());
        match (&file.header, &first) {
            (None, _) if paths.len() > 1 => {
                return Err(refuse(
                    path,
                    "has no results header (written before headers existed), so nothing shows it belongs \
                     to the same run as the other files; report it alone"
                        .into(),
                ))
            }
            (None, _) => eprintln!(
                "warning: {} has no results header (written before headers existed): the run it holds \
                 cannot be checked",
                path.display()
            ),
            (Some(h), None) => first = Some((path, h.clone())),
            (Some(h), Some((p0, h0))) => {
                let mut allowed: Vec<&str> = also_allowed.to_vec();
                if mixed_renderers {
                    allowed.push(RENDERER_FIELD);
                }
                let fields = h.fingerprint.diff(&h0.fingerprint, &allowed);
                if !fields.is_empty() {
                    let only_renderer = fields.iter().all(|f| f.starts_with("renderer:"));
                    return Err(refuse(
                        path,
                        format!(
                            "is a result of another run than {} ({}){}",
                            p0.display(),
                            fields.join("; "),
                            if only_renderer {
                                ": only the renderer differs; pass --mixed-renderers to combine a run split over machines"
                            } else {
                                ""
                            }
                        ),
                    ));
                }
            }
        }
        let fallback = file.header.as_ref().map(|h| h.fingerprint.renderer.clone());
        for mut r in file.records {
            if let Some(first) = seen.insert(r.key(), path) {
                return Err(refuse(
                    path,
                    format!(
                        "duplicate record (id {}, arm {}), already in {}",
                        r.id,
                        r.arm.name(),
                        first.display()
                    ),
                ));
            }
            if r.renderer.is_none() {
                r.renderer.clone_from(&fallback);
            }
            if let Some(x) = &r.renderer {
                renderers.insert(x.clone());
            }
            records.push(r);
            origin.push(index);
        }
    }
    if records.is_empty() {
        return Err(EvalError::Config {
            field: "--results".into(),
            reason: format!(
                "no episode records in {}",
                paths
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    let header = first.map(|(_, mut h)| {
        if renderers.len() > 1 {
            h.fingerprint.renderer = MIXED.into();
            h.renderers = renderers.into_iter().collect();
        }
        h
    });
    Ok(Combined {
        header,
        records,
        origin,
        headers,
    })
}

/// A Markdown section saying which episodes ran on which renderer and machine, when they ran on more than
/// one (records written before the machine was kept count as `unrecorded`).
pub fn renderer_section(records: &[EpisodeRecord]) -> Option<String> {
    let mut by: BTreeMap<(&str, &str), BTreeSet<usize>> = BTreeMap::new();
    for r in records {
        by.entry((
            r.renderer.as_deref().unwrap_or("unrecorded"),
            r.machine.as_deref().unwrap_or("unrecorded"),
        ))
        .or_default()
        .insert(r.id);
    }
    if by.len() < 2 {
        return None;
    }
    let mut s = String::from(
        "## Where episodes ran\n\nThe records come from more than one renderer or machine (a run split over \
         machines); success can differ between them, so compare them per renderer and machine before reading \
         the totals.\n\n| renderer | machine | episodes | manifest ids |\n|---|---|---|---|\n",
    );
    for ((renderer, machine), ids) in by {
        s += &format!(
            "| {renderer} | {machine} | {} | {} |\n",
            ids.len(),
            ranges(&ids)
        );
    }
    s.push('\n');
    Some(s)
}

/// `0–4, 7, 9–10`.
fn ranges(ids: &BTreeSet<usize>) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut it = ids.iter().copied().peekable();
    while let Some(a) = it.next() {
        let mut b = a;
        while it.peek() == Some(&(b + 1)) {
            b += 1;
            it.next();
        }
        out.push(if a == b {
            a.to_string()
        } else {
            format!("{a}–{b}")
        });
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_compact() {
        let ids: BTreeSet<usize> = [0, 1, 2, 3, 4, 7, 9, 10].into_iter().collect();
        assert_eq!(ranges(&ids), "0–4, 7, 9–10");
    }
}
