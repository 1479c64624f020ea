#![allow(clippy::unwrap_used, missing_docs)]
use super::*;
use std::time::Instant;

fn med(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn time(n: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..3 {
        f();
    }
    med((0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect())
}

#[test]
#[ignore]
fn profile_forward() {
    let mut p = parity::shipped();
    let (s, imgs) = (parity::fixture_state(), parity::fixture_images());
    let obs = crate::libero::observation(&s, Some(&imgs), parity::INSTRUCTION);
    let _g = tch::no_grad_guard();
    if std::env::var("ATTN2").is_ok() {
        p.net().profile_attn2();
        return;
    }
    if std::env::var("ATTN").is_ok() {
        p.net().profile_attn();
        return;
    }
    let n = 30;
    eprintln!(
        "act all hidden: {:.2} ms",
        time(n, || {
            p.act(&obs).unwrap();
        })
    );
    p.set_hidden_layers(vec![5]).unwrap();
    eprintln!(
        "act layer 5: {:.2} ms",
        time(n, || {
            p.act(&obs).unwrap();
        })
    );
    p.set_hidden_layers(vec![]).unwrap();
    eprintln!(
        "act none: {:.2} ms",
        time(n, || {
            p.act(&obs).unwrap();
        })
    );
    eprintln!(
        "input: {:.3} ms",
        time(n, || {
            p.input(&obs, parity::INSTRUCTION).unwrap();
        })
    );
    let input = p.input(&obs, parity::INSTRUCTION).unwrap();
    eprintln!(
        "net forward no hidden: {:.2} ms",
        time(n, || {
            p.net().forward(&input, false).unwrap();
        })
    );
    eprintln!(
        "net forward hidden: {:.2} ms",
        time(n, || {
            p.net().forward(&input, true).unwrap();
        })
    );
    let net = p.net();
    net.profile_real(&input);
    net.profile_parts(&input);
    net.profile_real(&input);
}
