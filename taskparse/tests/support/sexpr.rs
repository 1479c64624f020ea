//! A minimal s-expression reader, enough for a BDDL file's `(:language …)` and `(:goal …)`.
//!
//! Test-only on purpose: the simulator crate owns real BDDL parsing; this reader exists so that the parser's
//! agreement with LIBERO can be checked without depending on it.

use std::fmt;

/// An atom or a list.
#[derive(Debug, Clone, PartialEq)]
pub enum Sexp {
    /// A bare word.
    Atom(String),
    /// A parenthesised list.
    List(Vec<Sexp>),
}

/// What went wrong reading a file.
#[derive(Debug)]
pub struct ReadError(pub String);

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Reads every top-level expression of `text` (`;` starts a comment to the end of the line).
pub fn read_all(text: &str) -> Result<Vec<Sexp>, ReadError> {
    let mut stack: Vec<Vec<Sexp>> = vec![Vec::new()];
    let mut atom = String::new();
    for (line_no, line) in text.lines().enumerate() {
        let line = line.split(';').next().unwrap_or("");
        for c in line.chars() {
            match c {
                '(' | ')' => {
                    if !atom.is_empty() {
                        let a = std::mem::take(&mut atom);
                        stack
                            .last_mut()
                            .ok_or_else(|| ReadError("reader stack empty".into()))?
                            .push(Sexp::Atom(a));
                    }
                    if c == '(' {
                        stack.push(Vec::new());
                    } else {
                        let done = stack
                            .pop()
                            .ok_or_else(|| ReadError("reader stack empty".into()))?;
                        let parent = stack.last_mut().ok_or_else(|| {
                            ReadError(format!("line {}: unmatched ')'", line_no + 1))
                        })?;
                        parent.push(Sexp::List(done));
                    }
                }
                c if c.is_whitespace() => {
                    if !atom.is_empty() {
                        let a = std::mem::take(&mut atom);
                        stack
                            .last_mut()
                            .ok_or_else(|| ReadError("reader stack empty".into()))?
                            .push(Sexp::Atom(a));
                    }
                }
                c => atom.push(c),
            }
        }
        if !atom.is_empty() {
            let a = std::mem::take(&mut atom);
            stack
                .last_mut()
                .ok_or_else(|| ReadError("reader stack empty".into()))?
                .push(Sexp::Atom(a));
        }
    }
    match stack.len() {
        1 => Ok(stack.pop().unwrap_or_default()),
        n => Err(ReadError(format!("{} unclosed '('", n - 1))),
    }
}

impl Sexp {
    /// The list's items, or `None` for an atom.
    pub fn items(&self) -> Option<&[Sexp]> {
        match self {
            Sexp::List(items) => Some(items),
            Sexp::Atom(_) => None,
        }
    }

    /// The atom's text, or `None` for a list.
    pub fn atom(&self) -> Option<&str> {
        match self {
            Sexp::Atom(a) => Some(a),
            Sexp::List(_) => None,
        }
    }

    /// The first list anywhere inside `self` (depth first) whose head atom is `key`.
    pub fn find(&self, key: &str) -> Option<&[Sexp]> {
        let items = self.items()?;
        if items.first().and_then(Sexp::atom) == Some(key) {
            return Some(items);
        }
        items.iter().find_map(|i| i.find(key))
    }
}

/// A goal atom: predicate and arguments, e.g. `("On", ["akita_black_bowl_1", "plate_1"])`.
#[derive(Debug, Clone, PartialEq)]
pub struct Atom {
    /// The predicate as written (`On`, `In`, `Open`, `Close`, `Turnon`, `Turnoff`, …).
    pub predicate: String,
    /// Its arguments.
    pub args: Vec<String>,
}

impl fmt::Display for Atom {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({} {})", self.predicate, self.args.join(" "))
    }
}

/// The instruction and goal atoms of one BDDL problem.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The words of `(:language …)`, joined by single spaces.
    pub language: String,
    /// The conjuncts of `(:goal (And …))` (or the single goal atom).
    pub goal: Vec<Atom>,
    /// The instance names of `(:fixtures …)` and `(:objects …)` (`wooden_cabinet_1`, `akita_black_bowl_1`): what
    /// the scene holds, so a phrase can be told to name something else.
    pub scene: Vec<String>,
}

fn to_atom(s: &Sexp) -> Result<Atom, ReadError> {
    let items = s
        .items()
        .ok_or_else(|| ReadError(format!("goal conjunct {s:?} is not a list")))?;
    let words: Option<Vec<&str>> = items.iter().map(Sexp::atom).collect();
    let words = words.ok_or_else(|| ReadError(format!("goal conjunct {s:?} is nested")))?;
    let (predicate, args) = words
        .split_first()
        .ok_or_else(|| ReadError("empty goal conjunct".into()))?;
    Ok(Atom {
        predicate: predicate.to_string(),
        args: args.iter().map(|a| a.to_string()).collect(),
    })
}

/// Extracts the language and goal of a BDDL file's text.
pub fn problem(text: &str) -> Result<Problem, ReadError> {
    let top = Sexp::List(read_all(text)?);
    let language = top
        .find(":language")
        .ok_or_else(|| ReadError("no (:language …)".into()))?;
    let language: Vec<&str> = language[1..].iter().filter_map(Sexp::atom).collect();
    let goal = top
        .find(":goal")
        .ok_or_else(|| ReadError("no (:goal …)".into()))?;
    let body = goal
        .get(1)
        .ok_or_else(|| ReadError("empty (:goal)".into()))?;
    let conjuncts = match body.items() {
        Some([head, rest @ ..]) if head.atom().is_some_and(|h| h.eq_ignore_ascii_case("and")) => {
            rest.to_vec()
        }
        Some(_) => vec![body.clone()],
        None => return Err(ReadError("(:goal) holds an atom, not a formula".into())),
    };
    let goal = conjuncts.iter().map(to_atom).collect::<Result<_, _>>()?;
    // `name1 name2 - type`: every atom before a `-` is an instance, the one after it its type.
    let mut scene = Vec::new();
    for key in [":fixtures", ":objects"] {
        let atoms: Vec<&str> = top
            .find(key)
            .map(|items| items[1..].iter().filter_map(Sexp::atom).collect())
            .unwrap_or_default();
        for (i, a) in atoms.iter().enumerate() {
            let is_type = i > 0 && atoms[i - 1] == "-";
            if *a != "-" && !is_type {
                scene.push(a.to_string());
            }
        }
    }
    Ok(Problem {
        language: language.join(" "),
        goal,
        scene,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_language_and_goal() -> Result<(), ReadError> {
        let p = problem(
            "(define (problem x) ; comment (\n (:language turn on the stove)\n (:goal (And (Turnon flat_stove_1) \
             (On a_1 b_1)))\n (:fixtures t - table) (:objects a_1 c_1 - a b_1 - b))",
        )?;
        assert_eq!(p.scene, ["t", "a_1", "c_1", "b_1"]);
        assert_eq!(p.language, "turn on the stove");
        assert_eq!(p.goal.len(), 2);
        assert_eq!(p.goal[1].to_string(), "(On a_1 b_1)");
        assert!(problem("(a (b)").is_err());
        assert!(problem("(a))").is_err());
        Ok(())
    }
}
