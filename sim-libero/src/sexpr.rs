//! S-expressions as BDDL writes them, with source positions for error messages.
//!
//! Follows `bddl.parsing.scan_tokens`: `;` starts a comment to the end of the line, atoms are maximal runs of
//! non-space, non-parenthesis characters, and everything is lower-cased (BDDL is case-insensitive: LIBERO reads
//! `(On a b)` as `on`).

use crate::error::{Result, SimError};

/// A position in the source text (1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pos {
    /// Line.
    pub line: usize,
    /// Column (in characters).
    pub col: usize,
}

/// One s-expression.
#[derive(Debug, Clone, PartialEq)]
pub enum Sexp {
    /// A bare token, lower-cased.
    Atom(String, Pos),
    /// A parenthesised list.
    List(Vec<Sexp>, Pos),
}

impl Sexp {
    /// Where the expression starts.
    pub fn pos(&self) -> Pos {
        match self {
            Sexp::Atom(_, p) | Sexp::List(_, p) => *p,
        }
    }

    /// The atom's text, if this is an atom.
    pub fn atom(&self) -> Option<&str> {
        match self {
            Sexp::Atom(s, _) => Some(s),
            Sexp::List(..) => None,
        }
    }

    /// The list's items, if this is a list.
    pub fn list(&self) -> Option<&[Sexp]> {
        match self {
            Sexp::List(v, _) => Some(v),
            Sexp::Atom(..) => None,
        }
    }

    /// A short description for error messages.
    pub fn describe(&self) -> String {
        match self {
            Sexp::Atom(s, _) => format!("atom {s:?}"),
            Sexp::List(v, _) => match v.first().and_then(Sexp::atom) {
                Some(head) => format!("list ({head} ...)"),
                None => "a list".to_string(),
            },
        }
    }
}

/// Deepest list nesting accepted. LIBERO's files nest 6 deep; the bound keeps the tree's recursive drop and
/// the parser's recursive descent far from the stack's limit on hostile input.
pub const MAX_DEPTH: usize = 64;

/// Parses exactly one top-level s-expression from `text`; `file` names the source in errors.
pub fn parse(text: &str, file: &str) -> Result<Sexp> {
    let err = |pos: Pos, expected: &str, found: &str| SimError::BddlSyntax {
        file: file.to_string(),
        line: pos.line,
        col: pos.col,
        expected: expected.to_string(),
        found: found.to_string(),
    };
    // Stack of open lists: (items, position of the opening parenthesis).
    let mut stack: Vec<(Vec<Sexp>, Pos)> = Vec::new();
    let mut top: Vec<Sexp> = Vec::new();
    let mut line = 1;
    let mut col = 0;
    let mut chars = text.chars().peekable();
    let mut atom = String::new();
    let mut atom_pos = Pos { line: 1, col: 1 };
    let flush =
        |atom: &mut String, pos: Pos, stack: &mut Vec<(Vec<Sexp>, Pos)>, top: &mut Vec<Sexp>| {
            if !atom.is_empty() {
                let a = Sexp::Atom(std::mem::take(atom).to_lowercase(), pos);
                match stack.last_mut() {
                    Some((items, _)) => items.push(a),
                    None => top.push(a),
                }
            }
        };
    while let Some(c) = chars.next() {
        col += 1;
        let here = Pos { line, col };
        match c {
            ';' => {
                flush(&mut atom, atom_pos, &mut stack, &mut top);
                while let Some(&n) = chars.peek() {
                    if n == '\n' {
                        break;
                    }
                    chars.next();
                }
            }
            '(' => {
                flush(&mut atom, atom_pos, &mut stack, &mut top);
                if stack.len() == MAX_DEPTH {
                    return Err(err(
                        here,
                        &format!("list nesting at most {MAX_DEPTH} deep"),
                        "a deeper '('",
                    ));
                }
                stack.push((Vec::new(), here));
            }
            ')' => {
                flush(&mut atom, atom_pos, &mut stack, &mut top);
                let (items, start) = stack
                    .pop()
                    .ok_or_else(|| err(here, "an opening '(' before this ')'", "')'"))?;
                let list = Sexp::List(items, start);
                match stack.last_mut() {
                    Some((parent, _)) => parent.push(list),
                    None => top.push(list),
                }
            }
            c if c.is_whitespace() => {
                flush(&mut atom, atom_pos, &mut stack, &mut top);
                if c == '\n' {
                    line += 1;
                    col = 0;
                }
            }
            c => {
                if atom.is_empty() {
                    atom_pos = here;
                }
                atom.push(c);
            }
        }
    }
    flush(&mut atom, atom_pos, &mut stack, &mut top);
    if let Some((_, start)) = stack.last() {
        return Err(err(*start, "a ')' closing the '(' here", "end of file"));
    }
    match top.len() {
        1 => top
            .pop()
            .ok_or_else(|| err(Pos { line, col }, "one expression", "nothing")),
        0 => Err(err(
            Pos { line: 1, col: 1 },
            "one top-level expression",
            "an empty file",
        )),
        _ => Err(err(
            top[1].pos(),
            "end of file after the first expression",
            &top[1].describe(),
        )),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn parses_nested_lists_lowercased() {
        let s = parse("(Define (A b) ; comment (\n c)", "t").unwrap();
        let items = s.list().unwrap();
        assert_eq!(items[0].atom(), Some("define"));
        assert_eq!(items[1].list().unwrap()[0].atom(), Some("a"));
        assert_eq!(items[2].atom(), Some("c"));
        assert_eq!(items[2].pos(), Pos { line: 2, col: 2 });
    }

    #[test]
    fn unclosed_paren_reports_opening_position() {
        let e = parse("(a\n  (b c)\n  (d", "f.bddl")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("f.bddl:3:3:"), "{e}");
        assert!(e.contains("end of file"), "{e}");
    }

    #[test]
    fn stray_close_paren() {
        let e = parse("(a))", "f").unwrap_err().to_string();
        assert!(e.starts_with("f:1:4:"), "{e}");
    }

    #[test]
    fn two_top_level_expressions() {
        let e = parse("(a) (b)", "f").unwrap_err().to_string();
        assert!(e.contains("1:5") && e.contains("end of file"), "{e}");
    }

    #[test]
    fn empty_file() {
        assert!(parse("  ; only a comment\n", "f").is_err());
    }

    /// Regression: a deeply nested file (a generator gone wrong, a corrupted download) built a tree whose
    /// recursive drop overflowed the stack, aborting the process. It is an error at the first level too deep.
    #[test]
    fn regression_deep_nesting_is_an_error_not_a_stack_overflow() {
        let deep = format!("{}{}", "(".repeat(200_000), ")".repeat(200_000));
        let e = parse(&deep, "deep.bddl").unwrap_err().to_string();
        assert!(e.starts_with("deep.bddl:1:"), "{e}");
        assert!(e.contains("nesting"), "{e}");
        // Unclosed as well as closed.
        assert!(parse(&"(".repeat(200_000), "d").is_err());
        // BDDL's own depth (define > section > region > attribute > ranges > rectangle) is far below it.
        let ok = format!("{}a{}", "(".repeat(MAX_DEPTH), ")".repeat(MAX_DEPTH));
        assert!(parse(&ok, "d").is_ok());
    }

    fn render(s: &Sexp) -> String {
        match s {
            Sexp::Atom(a, _) => a.clone(),
            Sexp::List(v, _) => format!("({})", v.iter().map(render).collect::<Vec<_>>().join(" ")),
        }
    }

    fn arb_sexp() -> impl Strategy<Value = Sexp> {
        let leaf = "[a-z0-9_.:-]{1,8}".prop_map(|s| Sexp::Atom(s, Pos { line: 1, col: 1 }));
        leaf.prop_recursive(4, 32, 6, |inner| {
            prop::collection::vec(inner, 0..6).prop_map(|v| Sexp::List(v, Pos { line: 1, col: 1 }))
        })
    }

    proptest! {
        /// Printing and re-parsing gives the same tree (positions aside).
        #[test]
        fn round_trip(v in prop::collection::vec(arb_sexp(), 0..5)) {
            let s = Sexp::List(v, Pos { line: 1, col: 1 });
            let text = render(&s);
            let back = parse(&text, "p").unwrap();
            prop_assert_eq!(render(&back), text);
        }

        /// Arbitrary text never panics the parser.
        #[test]
        fn never_panics(text in "[()a-z ;\n]{0,64}") {
            let _ = parse(&text, "p");
        }
    }
}
