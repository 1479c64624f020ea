//! LIBERO-plus's init-state files (`*.pruned_init`): `torch.save` zip archives whose `<dir>/data.pkl` is a
//! protocol-2 pickle of one numpy `float64` array (`numpy.core.multiarray._reconstruct` + `BUILD` with
//! `(1, shape, dtype('f8'), fortran, _codecs.encode(latin1 text, 'latin1'))`). Read here without Python:
//! a small pickle machine for exactly the opcodes such a pickle uses; anything else is an error.
//! `benchmark/__init__.py` `get_task_init_states` reshapes the single-state files of `_add_`/`_level`
//! variants (`(105,)`) to one row; [`load_init_file`] does the same for any 1-D array.

use crate::error::{Result, SimError};
use crate::init_states::InitStates;
use std::io::Read;
use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
enum Val {
    Mark,
    None,
    Bool(bool),
    Int(i64),
    Str(String),
    Bytes(Vec<u8>),
    Global(String),
    Tuple(Vec<Val>),
    /// `callable(args)`: kept symbolically.
    Call(Box<Val>, Vec<Val>),
    /// `BUILD`: object and state.
    Built(Box<Val>, Box<Val>),
}

/// Loads an init-state file (all rows, width 1 + nq + nv).
pub fn load_init_file(path: &Path) -> Result<InitStates> {
    let bad = |message: String| SimError::InitStates {
        path: path.to_path_buf(),
        message,
    };
    let file =
        std::fs::File::open(path).map_err(|source| crate::error::asset_error(path, source))?;
    let mut zip =
        zip::ZipArchive::new(file).map_err(|e| bad(format!("not a torch zip archive: {e}")))?;
    let pkl = zip
        .file_names()
        .find(|n| n.ends_with("/data.pkl"))
        .map(str::to_string)
        .ok_or_else(|| bad("no */data.pkl in the archive".into()))?;
    let mut bytes = Vec::new();
    zip.by_name(&pkl)
        .and_then(|mut f| f.read_to_end(&mut bytes).map_err(Into::into))
        .map_err(|e| bad(format!("{pkl}: {e}")))?;
    let (shape, data) = ndarray_f8(&bytes).map_err(|m| bad(format!("{pkl}: {m}")))?;
    let width = match shape[..] {
        [n] => n,
        [_, w] => w,
        _ => {
            return Err(bad(format!(
                "expected a 1-D or 2-D array, found shape {shape:?}"
            )))
        }
    };
    if shape.iter().product::<usize>() * 8 != data.len() {
        return Err(bad(format!(
            "shape {shape:?} but {} data bytes",
            data.len()
        )));
    }
    let rows = data
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
        .collect();
    InitStates::from_rows(path.to_path_buf(), width, rows)
}

/// Runs the pickle and returns (shape, little-endian f8 bytes) of the numpy array it builds.
fn ndarray_f8(p: &[u8]) -> std::result::Result<(Vec<usize>, Vec<u8>), String> {
    let mut stack: Vec<Val> = Vec::new();
    let mut memo: std::collections::HashMap<u32, Val> = Default::default();
    let mut i = 0usize;
    let take = |i: &mut usize, n: usize| -> std::result::Result<&[u8], String> {
        let s = p.get(*i..*i + n).ok_or("truncated pickle")?;
        *i += n;
        Ok(s)
    };
    let u32le = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let pop_mark = |stack: &mut Vec<Val>| -> std::result::Result<Vec<Val>, String> {
        let at = stack
            .iter()
            .rposition(|v| *v == Val::Mark)
            .ok_or("no MARK")?;
        let items = stack.split_off(at + 1);
        stack.pop();
        Ok(items)
    };
    let pop = |stack: &mut Vec<Val>| stack.pop().ok_or_else(|| "stack underflow".to_string());
    loop {
        let op = *take(&mut i, 1)?.first().ok_or("truncated pickle")?;
        match op {
            0x80 => {
                take(&mut i, 1)?;
            } // PROTO
            b'c' => {
                let rest = &p[i..];
                let mut parts = rest.splitn(3, |b| *b == b'\n');
                let (m, n) = (parts.next().ok_or("GLOBAL")?, parts.next().ok_or("GLOBAL")?);
                i += m.len() + n.len() + 2;
                stack.push(Val::Global(format!(
                    "{}.{}",
                    String::from_utf8_lossy(m),
                    String::from_utf8_lossy(n)
                )));
            }
            b'q' => {
                let k = u32::from(take(&mut i, 1)?[0]);
                memo.insert(k, stack.last().cloned().ok_or("BINPUT on empty stack")?);
            }
            b'r' => {
                let k = u32le(take(&mut i, 4)?);
                memo.insert(
                    k,
                    stack.last().cloned().ok_or("LONG_BINPUT on empty stack")?,
                );
            }
            b'h' => {
                let k = u32::from(take(&mut i, 1)?[0]);
                stack.push(memo.get(&k).cloned().ok_or("BINGET of an unset memo")?);
            }
            b'j' => {
                let k = u32le(take(&mut i, 4)?);
                stack.push(
                    memo.get(&k)
                        .cloned()
                        .ok_or("LONG_BINGET of an unset memo")?,
                );
            }
            b'K' => stack.push(Val::Int(i64::from(take(&mut i, 1)?[0]))),
            b'M' => {
                let b = take(&mut i, 2)?;
                stack.push(Val::Int(i64::from(u16::from_le_bytes([b[0], b[1]]))));
            }
            b'J' => stack.push(Val::Int(i64::from(u32le(take(&mut i, 4)?) as i32))),
            b'N' => stack.push(Val::None),
            0x88 => stack.push(Val::Bool(true)),
            0x89 => stack.push(Val::Bool(false)),
            b'(' => stack.push(Val::Mark),
            b')' => stack.push(Val::Tuple(Vec::new())),
            b't' => {
                let items = pop_mark(&mut stack)?;
                stack.push(Val::Tuple(items));
            }
            0x85..=0x87 => {
                let n = usize::from(op - 0x84);
                if stack.len() < n {
                    return Err("stack underflow".into());
                }
                let items = stack.split_off(stack.len() - n);
                stack.push(Val::Tuple(items));
            }
            b'X' => {
                let n = u32le(take(&mut i, 4)?) as usize;
                let s = std::str::from_utf8(take(&mut i, n)?).map_err(|e| e.to_string())?;
                stack.push(Val::Str(s.to_string()));
            }
            0x8c => {
                let n = usize::from(take(&mut i, 1)?[0]);
                let s = std::str::from_utf8(take(&mut i, n)?).map_err(|e| e.to_string())?;
                stack.push(Val::Str(s.to_string()));
            }
            b'B' => {
                let n = u32le(take(&mut i, 4)?) as usize;
                stack.push(Val::Bytes(take(&mut i, n)?.to_vec()));
            }
            b'C' => {
                let n = usize::from(take(&mut i, 1)?[0]);
                stack.push(Val::Bytes(take(&mut i, n)?.to_vec()));
            }
            b'R' => {
                let args = match pop(&mut stack)? {
                    Val::Tuple(a) => a,
                    other => return Err(format!("REDUCE with arguments {other:?}")),
                };
                let f = pop(&mut stack)?;
                stack.push(Val::Call(Box::new(f), args));
            }
            b'b' => {
                let state = pop(&mut stack)?;
                let obj = pop(&mut stack)?;
                stack.push(Val::Built(Box::new(obj), Box::new(state)));
            }
            b'.' => break,
            other => {
                return Err(format!(
                    "unsupported pickle opcode 0x{other:02x} at byte {}",
                    i - 1
                ))
            }
        }
    }
    let top = stack.pop().ok_or("empty pickle")?;
    let Val::Built(obj, state) = top else {
        return Err("the pickle is not a numpy array".into());
    };
    match *obj {
        Val::Call(f, _) if *f == Val::Global("numpy.core.multiarray._reconstruct".into()) => {}
        other => return Err(format!("the pickle builds {other:?}, not a numpy array")),
    }
    let Val::Tuple(st) = *state else {
        return Err("ndarray state is not a tuple".into());
    };
    let [_, Val::Tuple(shape), dtype, Val::Bool(fortran), data] = &st[..] else {
        return Err(format!("unexpected ndarray state {st:?}"));
    };
    let shape: Vec<usize> = shape
        .iter()
        .map(|v| match v {
            Val::Int(n) if *n >= 0 => Ok(*n as usize),
            other => Err(format!("shape entry {other:?}")),
        })
        .collect::<std::result::Result<_, _>>()?;
    if *fortran && shape.len() > 1 {
        return Err("Fortran-order arrays are not supported".into());
    }
    match dtype {
        Val::Built(d, st) => {
            let ok_type = matches!(&**d, Val::Call(g, a)
                if **g == Val::Global("numpy.dtype".into()) && a.first() == Some(&Val::Str("f8".into())));
            let ok_order =
                matches!(&**st, Val::Tuple(t) if t.get(1) == Some(&Val::Str("<".into())));
            if !ok_type || !ok_order {
                return Err(format!("expected dtype '<f8', found {dtype:?}"));
            }
        }
        other => return Err(format!("expected a numpy dtype, found {other:?}")),
    }
    let bytes = match data {
        Val::Bytes(b) => b.clone(),
        // `_codecs.encode(text, 'latin1')`: every char of the text is one byte.
        Val::Call(f, a) if **f == Val::Global("_codecs.encode".into()) => match &a[..] {
            [Val::Str(s), Val::Str(enc)] if enc == "latin1" => s
                .chars()
                .map(|c| u8::try_from(u32::from(c)).map_err(|_| format!("non-latin1 char {c:?}")))
                .collect::<std::result::Result<_, _>>()?,
            other => return Err(format!("unexpected _codecs.encode arguments {other:?}")),
        },
        other => return Err(format!("unexpected array data {other:?}")),
    };
    Ok((shape, bytes))
}
