//! LIBERO-plus's `benchmark/libero_suite_task_map.py`: `libero_task_map = { "suite": [ "name", ... ], ... }`,
//! read as text. Only that shape is accepted (comments, either quote and trailing commas allowed); anything
//! else is an error naming the file and line.

use crate::error::{Result, SimError};
use std::collections::BTreeMap;
use std::path::Path;

/// Suite name → variant names, in file order.
pub type TaskMap = BTreeMap<String, Vec<String>>;

/// Reads and parses the task map at `path`.
pub fn read_task_map(path: &Path) -> Result<TaskMap> {
    let text = crate::error::read_asset(path)?;
    parse_task_map(&text).map_err(|(line, message)| SimError::TaskMap {
        path: path.to_path_buf(),
        message: format!("line {line}: {message}"),
    })
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum Tok {
    Ident(String),
    Str(String),
    Punct(char),
}

type Fail = (usize, String);

fn tokens(text: &str) -> std::result::Result<Vec<(usize, Tok)>, Fail> {
    let mut out = Vec::new();
    let mut line = 1;
    let mut it = text.chars().peekable();
    while let Some(c) = it.next() {
        match c {
            '\n' => line += 1,
            '#' => {
                while it.peek().is_some_and(|&n| n != '\n') {
                    it.next();
                }
            }
            '"' | '\'' => {
                let start = line;
                let mut s = String::new();
                loop {
                    match it.next() {
                        Some(n) if n == c => break,
                        Some('\n') | None => return Err((start, "unterminated string".into())),
                        Some('\\') => return Err((line, format!("escape in string {s:?}…"))),
                        Some(n) => s.push(n),
                    }
                }
                out.push((start, Tok::Str(s)));
            }
            c if c.is_whitespace() => {}
            c if "{}[]:,=".contains(c) => out.push((line, Tok::Punct(c))),
            c if c.is_ascii_alphabetic() || c == '_' => {
                let mut s = String::from(c);
                while let Some(&n) = it
                    .peek()
                    .filter(|n| n.is_ascii_alphanumeric() || **n == '_')
                {
                    s.push(n);
                    it.next();
                }
                out.push((line, Tok::Ident(s)));
            }
            other => return Err((line, format!("unexpected character {other:?}"))),
        }
    }
    Ok(out)
}

/// Parses the text; the error is (line, message).
pub(super) fn parse_task_map(text: &str) -> std::result::Result<TaskMap, Fail> {
    let toks = tokens(text)?;
    let last = toks.last().map_or(1, |(l, _)| *l);
    let mut i = 0;
    let mut next = |what: &str| -> std::result::Result<(usize, Tok), Fail> {
        let t = toks
            .get(i)
            .cloned()
            .ok_or_else(|| (last, format!("file ends where {what} was expected")))?;
        i += 1;
        Ok(t)
    };
    let expect = |(line, t): (usize, Tok), want: char| -> std::result::Result<(), Fail> {
        if t == Tok::Punct(want) {
            Ok(())
        } else {
            Err((line, format!("expected {want:?}, found {t:?}")))
        }
    };
    match next("libero_task_map")? {
        (_, Tok::Ident(n)) if n == "libero_task_map" => {}
        (l, t) => return Err((l, format!("expected `libero_task_map =`, found {t:?}"))),
    }
    expect(next("=")?, '=')?;
    expect(next("{")?, '{')?;
    let mut map = TaskMap::new();
    loop {
        let (line, key) = match next("a suite name or '}'")? {
            (_, Tok::Punct('}')) => break,
            (l, Tok::Str(k)) => (l, k),
            (l, t) => return Err((l, format!("expected a suite name, found {t:?}"))),
        };
        expect(next(":")?, ':')?;
        expect(next("[")?, '[')?;
        let mut names = Vec::new();
        loop {
            match next("a variant name or ']'")? {
                (_, Tok::Punct(']')) => break,
                (_, Tok::Str(s)) => names.push(s),
                (l, t) => {
                    return Err((l, format!("expected a variant name in {key}, found {t:?}")))
                }
            }
            match next("',' or ']'")? {
                (_, Tok::Punct(',')) => {}
                (_, Tok::Punct(']')) => break,
                (l, t) => return Err((l, format!("expected ',' or ']' in {key}, found {t:?}"))),
            }
        }
        if map.insert(key.clone(), names).is_some() {
            return Err((line, format!("suite {key} appears twice")));
        }
        match next("',' or '}'")? {
            (_, Tok::Punct(',')) => {}
            (_, Tok::Punct('}')) => break,
            (l, t) => return Err((l, format!("expected ',' or '}}', found {t:?}"))),
        }
    }
    if let Some((l, t)) = toks.get(i) {
        return Err((*l, format!("unexpected {t:?} after the map")));
    }
    Ok(map)
}
