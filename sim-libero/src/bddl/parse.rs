//! The BDDL grammar LIBERO accepts, with positions in every error.

use super::{Atom, Instance, Problem, ProblemClass, Region, LIBERO_PREDICATES};
use crate::error::{Result, SimError};
use crate::sexpr::{Pos, Sexp};

pub(super) struct Parser<'a> {
    pub(super) file: &'a str,
}

impl Parser<'_> {
    fn syntax(&self, pos: Pos, expected: &str, found: &str) -> SimError {
        SimError::BddlSyntax {
            file: self.file.to_string(),
            line: pos.line,
            col: pos.col,
            expected: expected.to_string(),
            found: found.to_string(),
        }
    }

    fn semantic(&self, pos: Pos, message: String) -> SimError {
        SimError::Bddl {
            file: self.file.to_string(),
            message: format!("{}:{}: {message}", pos.line, pos.col),
        }
    }

    fn list<'s>(&self, s: &'s Sexp, what: &str) -> Result<&'s [Sexp]> {
        s.list()
            .ok_or_else(|| self.syntax(s.pos(), what, &s.describe()))
    }

    fn atom<'s>(&self, s: &'s Sexp, what: &str) -> Result<&'s str> {
        s.atom()
            .ok_or_else(|| self.syntax(s.pos(), what, &s.describe()))
    }

    fn number(&self, s: &Sexp) -> Result<f64> {
        let a = self.atom(s, "a number")?;
        parse_number(a).ok_or_else(|| self.syntax(s.pos(), "a number", &format!("{a:?}")))
    }

    pub(super) fn problem(&self, root: &Sexp) -> Result<Problem> {
        let items = self.list(root, "(define ...)")?;
        match items.first().and_then(Sexp::atom) {
            Some("define") => {}
            _ => return Err(self.syntax(root.pos(), "(define ...)", &root.describe())),
        }
        let mut problem_name = None;
        let mut language = None;
        let mut objects: Vec<(String, Vec<String>)> = Vec::new();
        let mut fixtures: Vec<(String, Vec<String>)> = Vec::new();
        let mut regions = Vec::new();
        let mut obj_of_interest = Vec::new();
        let mut init = None;
        let mut goal = None;
        for group in &items[1..] {
            let g = self.list(group, "a (:section ...) list")?;
            let head = g
                .first()
                .ok_or_else(|| self.syntax(group.pos(), "a section name", "an empty list"))?;
            let head = self.atom(head, "a section name")?;
            match head {
                "problem" => {
                    let name = g
                        .get(1)
                        .ok_or_else(|| self.syntax(group.pos(), "a problem name", "nothing"))?;
                    problem_name =
                        Some((self.atom(name, "a problem name")?.to_string(), name.pos()));
                }
                ":domain" => {
                    let d = g
                        .get(1)
                        .map(|d| self.atom(d, "a domain name"))
                        .transpose()?;
                    if d != Some("robosuite") {
                        return Err(self.syntax(
                            group.pos(),
                            "(:domain robosuite)",
                            &format!("{d:?}"),
                        ));
                    }
                }
                ":requirements" | ":scene_properties" => {}
                ":language" => {
                    let words = g[1..]
                        .iter()
                        .map(|w| self.atom(w, "a word").map(str::to_string))
                        .collect::<Result<Vec<_>>>()?;
                    language = Some(words.join(" "));
                }
                ":objects" => typed_list(self, &g[1..], "object", &mut objects)?,
                ":fixtures" => typed_list(self, &g[1..], "fixture", &mut fixtures)?,
                ":obj_of_interest" => {
                    for o in &g[1..] {
                        obj_of_interest.push(self.atom(o, "an instance name")?.to_string());
                    }
                }
                ":regions" => {
                    for r in &g[1..] {
                        regions.push(self.region(r)?);
                    }
                }
                ":init" => {
                    init = Some(
                        g[1..]
                            .iter()
                            .map(|a| self.atom_expr(a))
                            .collect::<Result<Vec<_>>>()?,
                    )
                }
                ":goal" => {
                    let body = g
                        .get(1)
                        .ok_or_else(|| self.syntax(group.pos(), "a goal expression", "nothing"))?;
                    goal = Some(self.goal(body)?);
                }
                other => {
                    return Err(self.syntax(
                        head_pos(group),
                        "a known section (:objects, :fixtures, :regions, :init, :goal, ...)",
                        other,
                    ))
                }
            }
        }
        let (problem_name, name_pos) = problem_name
            .ok_or_else(|| self.syntax(root.pos(), "a (problem NAME) entry", "none"))?;
        let class = ProblemClass::from_problem_name(&problem_name).ok_or_else(|| {
            self.semantic(name_pos, format!("unknown problem class {problem_name:?}"))
        })?;
        let flatten = |groups: Vec<(String, Vec<String>)>| {
            groups
                .into_iter()
                .flat_map(|(c, names)| {
                    names.into_iter().map(move |n| Instance {
                        name: n,
                        category: c.clone(),
                    })
                })
                .collect::<Vec<_>>()
        };
        let problem = Problem {
            problem_name,
            class,
            language: language
                .ok_or_else(|| self.syntax(root.pos(), "a (:language ...) section", "none"))?,
            objects: flatten(objects),
            fixtures: flatten(fixtures),
            regions,
            obj_of_interest,
            init: init.ok_or_else(|| self.syntax(root.pos(), "an (:init ...) section", "none"))?,
            goal: goal.ok_or_else(|| self.syntax(root.pos(), "a (:goal ...) section", "none"))?,
        };
        self.check_names(&problem)?;
        Ok(problem)
    }

    fn region(&self, r: &Sexp) -> Result<Region> {
        let items = self.list(r, "a (region_name (:target ...) ...) entry")?;
        let name = items
            .first()
            .ok_or_else(|| self.syntax(r.pos(), "a region name", "an empty list"))?;
        let name = self.atom(name, "a region name")?.to_string();
        let mut target = None;
        let mut ranges = Vec::new();
        let mut yaw_rotation = [0.0, 0.0];
        let mut rgba = [0.0, 0.0, 1.0, 0.0];
        for attr in &items[1..] {
            let a = self.list(attr, "a (:attribute ...) list")?;
            let key = a
                .first()
                .ok_or_else(|| self.syntax(attr.pos(), "an attribute name", "an empty list"))?;
            match self.atom(key, "an attribute name")? {
                ":target" => {
                    if a.len() != 2 {
                        return Err(self.syntax(
                            attr.pos(),
                            "(:target NAME)",
                            &format!("{} items", a.len()),
                        ));
                    }
                    target = Some(self.atom(&a[1], "a target name")?.to_string());
                }
                ":ranges" => {
                    let rects = self.list(
                        a.get(1).ok_or_else(|| {
                            self.syntax(attr.pos(), "a list of ranges", "nothing")
                        })?,
                        "a list of ranges",
                    )?;
                    for rect in rects {
                        let v = self.list(rect, "(x_min y_min x_max y_max)")?;
                        if v.len() != 4 {
                            return Err(self.syntax(
                                rect.pos(),
                                "4 numbers (x_min y_min x_max y_max)",
                                &format!("{} items", v.len()),
                            ));
                        }
                        let mut q = [0.0; 4];
                        for (i, x) in v.iter().enumerate() {
                            q[i] = self.number(x)?;
                        }
                        ranges.push(q);
                    }
                }
                ":yaw_rotation" => {
                    let vals = self.list(
                        a.get(1).ok_or_else(|| {
                            self.syntax(attr.pos(), "a list of yaw pairs", "nothing")
                        })?,
                        "a list of yaw pairs",
                    )?;
                    // LIBERO keeps the last pair.
                    for val in vals {
                        let v = self.list(val, "(yaw_min yaw_max)")?;
                        if v.len() != 2 {
                            return Err(self.syntax(
                                val.pos(),
                                "2 numbers (yaw_min yaw_max)",
                                &format!("{} items", v.len()),
                            ));
                        }
                        yaw_rotation = [self.number(&v[0])?, self.number(&v[1])?];
                    }
                }
                ":rgba" => {
                    let v = self.list(
                        a.get(1)
                            .ok_or_else(|| self.syntax(attr.pos(), "(r g b a)", "nothing"))?,
                        "(r g b a)",
                    )?;
                    if v.len() != 4 {
                        return Err(self.syntax(
                            attr.pos(),
                            "4 numbers (r g b a)",
                            &format!("{} items", v.len()),
                        ));
                    }
                    for (i, x) in v.iter().enumerate() {
                        rgba[i] = self.number(x)?;
                    }
                }
                other => {
                    return Err(self.syntax(
                        key.pos(),
                        ":target, :ranges, :yaw_rotation or :rgba",
                        other,
                    ))
                }
            }
        }
        let target =
            target.ok_or_else(|| self.syntax(r.pos(), "a (:target NAME) in the region", "none"))?;
        Ok(Region {
            key: format!("{target}_{name}"),
            name,
            target,
            ranges,
            yaw_rotation,
            rgba,
        })
    }

    fn atom_expr(&self, s: &Sexp) -> Result<Atom> {
        let items = self.list(s, "a predicate atom (pred arg ...)")?;
        let pred = items
            .first()
            .ok_or_else(|| self.syntax(s.pos(), "a predicate name", "an empty list"))?;
        let predicate = self.atom(pred, "a predicate name")?.to_string();
        let args = items[1..]
            .iter()
            .map(|a| self.atom(a, "an argument name").map(str::to_string))
            .collect::<Result<Vec<_>>>()?;
        if !LIBERO_PREDICATES.contains(&predicate.as_str()) {
            return Err(self.syntax(
                pred.pos(),
                &format!("a LIBERO predicate ({})", LIBERO_PREDICATES.join(", ")),
                &format!("{predicate:?}"),
            ));
        }
        let arity = match predicate.as_str() {
            "on" | "in" => Some(2),
            "open" | "close" | "turnon" | "turnoff" => Some(1),
            _ => None,
        };
        if let Some(n) = arity {
            if args.len() != n {
                return Err(self.syntax(
                    s.pos(),
                    &format!("{n} argument(s) for {predicate}"),
                    &format!("{}", args.len()),
                ));
            }
        }
        Ok(Atom { predicate, args })
    }

    fn goal(&self, s: &Sexp) -> Result<Vec<Atom>> {
        let items = self.list(s, "a goal expression")?;
        match items.first().and_then(Sexp::atom) {
            Some("and") => items[1..].iter().map(|a| self.atom_expr(a)).collect(),
            _ => Ok(vec![self.atom_expr(s)?]),
        }
    }

    fn check_names(&self, p: &Problem) -> Result<()> {
        let known = |n: &str| {
            p.objects.iter().chain(&p.fixtures).any(|i| i.name == n) || p.region(n).is_some()
        };
        for (section, atoms) in [("init", &p.init), ("goal", &p.goal)] {
            for a in atoms {
                if let Some(bad) = a.args.iter().find(|n| !known(n)) {
                    return Err(SimError::Bddl {
                        file: self.file.to_string(),
                        message: format!(
                            ":{section} atom {a} names unknown instance or region {bad:?}"
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

fn head_pos(group: &Sexp) -> Pos {
    group
        .list()
        .and_then(|g| g.first())
        .map_or(group.pos(), Sexp::pos)
}

/// `a b - cat c - cat2 d`: LIBERO's dict semantics (a repeated category replaces the earlier group in place;
/// trailing untyped names go to `default`).
fn typed_list(
    p: &Parser<'_>,
    items: &[Sexp],
    default: &str,
    out: &mut Vec<(String, Vec<String>)>,
) -> Result<()> {
    let mut insert = |cat: String, names: Vec<String>| match out.iter_mut().find(|(c, _)| *c == cat)
    {
        Some(entry) => entry.1 = names,
        None => out.push((cat, names)),
    };
    let mut pending = Vec::new();
    let mut i = 0;
    while i < items.len() {
        let a = p.atom(&items[i], "an instance name or '-'")?;
        if a == "-" {
            let cat = items
                .get(i + 1)
                .ok_or_else(|| p.syntax(items[i].pos(), "a category after '-'", "end of list"))?;
            insert(
                p.atom(cat, "a category name")?.to_string(),
                std::mem::take(&mut pending),
            );
            i += 2;
        } else {
            pending.push(a.to_string());
            i += 1;
        }
    }
    if !pending.is_empty() {
        match out.iter_mut().find(|(c, _)| c == default) {
            Some(entry) => entry.1.extend(pending),
            None => out.push((default.to_string(), pending)),
        }
    }
    Ok(())
}

/// A BDDL number: a float literal, or `pi` with an optional sign, factor or divisor (LIBERO `eval`s these).
fn parse_number(a: &str) -> Option<f64> {
    if let Ok(v) = a.parse::<f64>() {
        return v.is_finite().then_some(v);
    }
    let (sign, rest) = a.strip_prefix('-').map_or((1.0, a), |r| (-1.0, r));
    let pi = std::f64::consts::PI;
    if rest == "pi" || rest == "np.pi" {
        return Some(sign * pi);
    }
    if let Some(d) = rest
        .strip_prefix("pi/")
        .or_else(|| rest.strip_prefix("np.pi/"))
    {
        return d
            .parse::<f64>()
            .ok()
            .filter(|d| *d != 0.0)
            .map(|d| sign * pi / d);
    }
    if let Some(f) = rest
        .strip_suffix("*pi")
        .or_else(|| rest.strip_suffix("*np.pi"))
    {
        return f.parse::<f64>().ok().map(|f| sign * f * pi);
    }
    None
}
