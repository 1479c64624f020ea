//! Runs that cannot lie (issue 16), through the real `probeact` binary: results of another run are refused
//! and left as they were, failed commands leave nothing new, broken runs exit non-zero, SIGINT and SIGTERM
//! stop after the record in flight, and an episode's record does not depend on what its worker ran before.
//! Scripted expert under simulator-oracle perception (no cameras), so the suite stays fast.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use probeact_eval::benchmark::{jsonl, EpisodeRecord};

mod common;
use common::{manifest, records, BIN};

fn dir(name: &str) -> PathBuf {
    common::dir("trust", name)
}

/// `manifest` with only the episodes of `ids` (ids kept), as a new file.
fn subset(m: &Path, ids: &[u64], out: &Path) -> PathBuf {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(m).unwrap()).unwrap();
    let eps = v["episodes"].as_array().unwrap().clone();
    v["episodes"] = serde_json::Value::Array(
        ids.iter()
            .map(|id| {
                eps.iter()
                    .find(|e| e["id"].as_u64() == Some(*id))
                    .unwrap()
                    .clone()
            })
            .collect(),
    );
    std::fs::write(out, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    out.to_path_buf()
}

fn eval(m: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(["eval", "--policy", "expert", "--oracle", "--quiet"])
        .args(["--expert-grasp-offset", "0.06,0,0"])
        .arg("--manifest")
        .arg(m)
        .arg("--out")
        .arg(out)
        .args(extra);
    c
}

fn run(mut c: Command) -> Output {
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Regression (issue 16, data loss): `eval --out m.json` on the manifest itself cut its last `}`; a copy of
/// a probe file lost 157 bytes the same way.
#[test]
fn regression_eval_never_modifies_a_file_that_is_not_its_results() {
    let d = dir("foreign");
    let m = manifest(&d);
    let before = std::fs::read(&m).unwrap();
    let o = run(eval(&m, &m, &["--max-steps", "5", "--limit", "1"]));
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("not a probeact results file"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read(&m).unwrap(),
        before,
        "the manifest is byte for byte as it was"
    );
    let probe = d.join("probe.safetensors");
    std::fs::copy(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/weights/probe_spatial.safetensors"
        ),
        &probe,
    )
    .unwrap();
    let before = std::fs::read(&probe).unwrap();
    let o = run(eval(&m, &probe, &["--max-steps", "5", "--limit", "1"]));
    assert!(!o.status.success());
    assert_eq!(std::fs::read(&probe).unwrap(), before);
}

/// Regression (issue 16): a results file of another manifest or step limit was "resumed" (exit 0); and a
/// failed command (bad `--weights`, unwritable `--trace`) left an output behind.
#[test]
fn regression_resume_checks_the_run_and_a_failed_command_leaves_nothing() {
    let d = dir("resume");
    let m = manifest(&d);
    let out = d.join("r.jsonl");
    let o = run(eval(&m, &out, &["--max-steps", "5", "--limit", "1"]));
    assert!(o.status.success(), "{}", stderr(&o));
    let before = std::fs::read(&out).unwrap();
    let o = run(eval(&m, &out, &["--max-steps", "6", "--limit", "1"]));
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("protocol.max_steps: 5 → 6"),
        "{}",
        stderr(&o)
    );
    let other = subset(&m, &[0], &d.join("other.json"));
    let o = run(eval(&other, &out, &["--max-steps", "5", "--limit", "1"]));
    assert!(stderr(&o).contains("manifest_sha256"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(&out).unwrap(),
        before,
        "refused files are untouched"
    );
    // The same run resumes: nothing to do, exit 0.
    let o = run(eval(&m, &out, &["--max-steps", "5", "--limit", "1"]));
    assert!(o.status.success(), "{}", stderr(&o));
    // A bad weight file and an unwritable trace folder fail before any episode, leaving no file.
    let fresh = d.join("fresh.jsonl");
    let mut c = Command::new(BIN);
    c.args(["eval", "--policy", "bc", "--oracle", "--quiet", "--weights"])
        .arg(d.join("missing.safetensors"))
        .arg("--manifest")
        .arg(&m)
        .arg("--out")
        .arg(&fresh);
    assert!(!run(c).status.success());
    let blocker = d.join("a-file");
    std::fs::write(&blocker, "x").unwrap();
    let mut c = eval(&m, &fresh, &["--max-steps", "5", "--limit", "1", "--trace"]);
    c.arg(blocker.join("traces"));
    let o = run(c);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("a-file"), "{}", stderr(&o));
    assert!(!fresh.exists(), "no results file from a failed command");
    // Zero workers and zero steps are refused, naming the flag.
    for (flag, v) in [("--jobs", "0"), ("--max-steps", "0")] {
        let o = run(eval(&m, &fresh, &[flag, v]));
        assert!(
            !o.status.success() && stderr(&o).contains(flag),
            "{flag}: {}",
            stderr(&o)
        );
    }
    assert!(!fresh.exists());
}

/// A copy of the installed data (`.deps/`, symlinked) in which `task`'s libero_spatial BDDL is garbage.
fn deps_with_corrupt_bddl(d: &Path, task: &str) -> PathBuf {
    let real = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../.deps")
        .canonicalize()
        .unwrap();
    let root = d.join("deps");
    let link_all = |from: &Path, to: &Path, except: &str| {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let e = e.unwrap();
            if e.file_name() != except {
                std::os::unix::fs::symlink(e.path(), to.join(e.file_name())).unwrap();
            }
        }
    };
    link_all(&real, &root, "libero");
    link_all(&real.join("libero"), &root.join("libero"), "bddl_files");
    let bddl = |r: &Path| r.join("libero/bddl_files");
    link_all(&bddl(&real), &bddl(&root), "libero_spatial");
    let spatial = |r: &Path| bddl(r).join("libero_spatial");
    link_all(&spatial(&real), &spatial(&root), &format!("{task}.bddl"));
    std::fs::write(
        spatial(&root).join(format!("{task}.bddl")),
        "(define (problem",
    )
    .unwrap();
    root
}

/// Regression (issue 16): a corrupt BDDL made every episode an errored record and the run exited 0 with
/// "(1 errored)"; errored records were final on resume.
#[test]
fn regression_errored_episodes_exit_3_with_causes_and_are_retried() {
    let d = dir("errored");
    let m = manifest(&d);
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
    let task = v["episodes"][1]["task"].as_str().unwrap().to_string();
    let deps = deps_with_corrupt_bddl(&d, &task);
    let out = d.join("r.jsonl");
    let args = ["--max-steps", "5", "--limit", "2"];
    let mut c = eval(&m, &out, &args);
    c.env("PROBEACT_DEPS", &deps);
    let o = run(c);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("2 of 4 episodes errored") && e.contains("2 ×"),
        "{e}"
    );
    let r = records(&out);
    assert_eq!(
        r.iter().filter(|r| r.error.is_some()).count(),
        2,
        "every record written"
    );
    // With the data repaired, resuming retries the errored episodes only, and succeeds.
    let o = run(eval(&m, &out, &args));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("retrying 2 errored episode(s)"),
        "{}",
        stderr(&o)
    );
    let r = records(&out);
    assert_eq!(
        (r.len(), r.iter().filter(|r| r.error.is_some()).count()),
        (4, 0)
    );
}

/// Starts `eval`, waits until `out` holds `lines` lines (the header counts), sends `SIG{sig}`, and returns
/// the run's output.
fn signalled(m: &Path, out: &Path, args: &[&str], lines: usize, sig: &str) -> Output {
    let child = eval(m, out, args)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while std::fs::read_to_string(out).map_or(0, |s| s.lines().count()) < lines
        && t0.elapsed() < Duration::from_secs(120)
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    let st = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(st.success());
    child.wait_with_output().unwrap()
}

/// SIGINT and SIGTERM finish the record in flight, say how to resume and exit 130 / 143; the resumed file
/// equals an uninterrupted run's.
#[test]
fn a_signalled_eval_exits_130_or_143_and_resumes_to_the_uninterrupted_records() {
    let d = dir("signal");
    let m = manifest(&d);
    let args = ["--max-steps", "120", "--limit", "4"];
    let reference = d.join("ref.jsonl");
    assert!(run(eval(&m, &reference, &args)).status.success());
    for (sig, code) in [("INT", 130), ("TERM", 143)] {
        let out = d.join(format!("{sig}.jsonl"));
        let o = signalled(&m, &out, &args, 2, sig);
        let e = stderr(&o);
        let n = records(&out).len();
        if n == 8 && o.status.success() {
            eprintln!("SIG{sig} came after the last record; nothing to test this round");
            continue;
        }
        assert_eq!(o.status.code(), Some(code), "SIG{sig}: {e}");
        assert!(
            e.contains(&format!("SIG{sig}")) && e.contains("rerun the same command to resume"),
            "{e}"
        );
        assert!(
            std::fs::read_to_string(&out).unwrap().ends_with('\n'),
            "no torn line"
        );
        assert!(run(eval(&m, &out, &args)).status.success());
        assert_eq!(
            records(&out),
            records(&reference),
            "SIG{sig}: resumed = uninterrupted"
        );
    }
}

/// Regression (stop 26's CI run): a signal that came while workers were inside episodes sometimes ended
/// the run by SIGSEGV after the resume message, not with 130 / 143: `exit` ran the C++ and Mesa exit
/// handlers under those workers. Four workers, signalled at different points, ten times (the old binary
/// died in 3 of 16 such rounds here).
#[test]
fn regression_a_signal_during_episodes_never_ends_in_a_crash() {
    let d = dir("crash");
    let m = manifest(&d);
    for round in 0..10_usize {
        let out = d.join(format!("r{round}.jsonl"));
        let (sig, code) = if round % 2 == 0 {
            ("INT", 130)
        } else {
            ("TERM", 143)
        };
        let args = ["--max-steps", "120", "--limit", "4", "--jobs", "4"];
        let o = signalled(&m, &out, &args, 1 + round % 4, sig);
        if o.status.success() {
            continue; // the signal came after the last record
        }
        assert_eq!(
            o.status.code(),
            Some(code),
            "round {round}, SIG{sig}: {:?} {}",
            o.status,
            stderr(&o)
        );
    }
}

/// Regression (issue 16): track ids carried over from the previous episode a worker ran (a resumed
/// ProbeAct episode recorded `target_id` 0 where the uninterrupted run recorded 2). One episode after two
/// different predecessors, and alone, on one worker: identical records.
#[test]
fn regression_an_episode_record_does_not_depend_on_what_ran_before_it() {
    let d = dir("reset");
    let m = manifest(&d);
    let args = ["--max-steps", "160", "--jobs", "1", "--arms", "probeact"];
    let mut got = Vec::new();
    for (name, ids) in [
        ("alone", vec![4]),
        ("after-0-1", vec![0, 1, 4]),
        ("after-2-3", vec![3, 2, 4]),
    ] {
        let sub = subset(&m, &ids, &d.join(format!("{name}.json")));
        let out = d.join(format!("{name}.jsonl"));
        let o = run(eval(&sub, &out, &args));
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let r: Vec<EpisodeRecord> = records(&out).into_iter().filter(|r| r.id == 4).collect();
        assert_eq!(r.len(), 1);
        got.push(r.into_iter().next().unwrap());
    }
    assert!(
        !got[0].events.is_empty(),
        "the episode must exercise the chain"
    );
    assert_eq!(got[0], got[1], "after episodes 0 and 1");
    assert_eq!(got[0], got[2], "after episodes 3 and 2");
}

fn merge(m: &Path, out: &Path, files: &[&Path], extra: &[&str]) -> Output {
    let mut c = Command::new(BIN);
    c.args(["merge", "--allow-missing", "--manifest"])
        .arg(m)
        .arg("--out")
        .arg(out)
        .args(extra)
        .arg("--results")
        .args(files);
    run(c)
}

/// `--skip-done`: a second file of a run split over machines holds exactly what the first did not finish, the
/// two merge (`--mixed-renderers`, as a GPU and a CPU half would) into the records of the whole run, and a file
/// of another run is refused before anything runs, leaving no results file.
#[test]
fn skip_done_runs_only_what_another_file_of_the_run_did_not_finish() {
    let d = dir("skip-done");
    let m = manifest(&d);
    let args = ["--max-steps", "5", "--arms", "baseline"];
    let whole = d.join("whole.jsonl");
    let o = run(eval(&m, &whole, &args));
    assert!(o.status.success(), "{}", stderr(&o));
    let first = d.join("first.jsonl");
    let o = run(eval(&m, &first, &[&args[..], &["--limit", "4"]].concat()));
    assert!(o.status.success(), "{}", stderr(&o));
    let second = d.join("second.jsonl");
    let skip = ["--skip-done", first.to_str().unwrap()];
    let o = run(eval(&m, &second, &[&args[..], &skip[..]].concat()));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("skipping 4"), "{}", stderr(&o));
    let (f, s, w) = (records(&first), records(&second), records(&whole));
    assert_eq!((f.len(), s.len(), w.len()), (4, 6, 10));
    assert!(
        f.iter().all(|r| s.iter().all(|x| x.key() != r.key())),
        "no episode ran twice"
    );
    let merged = d.join("merged.jsonl");
    let o = merge(
        &m,
        &merged,
        &[&first, &second],
        &["--arms", "baseline", "--mixed-renderers"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(records(&merged), w, "the two halves are the whole run");
    let third = d.join("third.jsonl");
    let o = run(eval(
        &m,
        &third,
        &[&["--max-steps", "6", "--arms", "baseline"][..], &skip[..]].concat(),
    ));
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("another run") && stderr(&o).contains("max_steps"),
        "{}",
        stderr(&o)
    );
    assert!(
        !third.exists(),
        "a refused --skip-done leaves no results file"
    );
}

/// Rewrites every line of a results file through `f` (line 0 is the header).
fn edit(p: &Path, f: impl Fn(usize, &mut serde_json::Value)) {
    let text: String = std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            f(i, &mut v);
            v.to_string() + "\n"
        })
        .collect();
    std::fs::write(p, text).unwrap();
}

/// Regression (issue 16): `merge` accepted a record whose episode differed from the manifest's ("0 missing")
/// and wrote `--out` even when it failed; `report` built one table from files of two runs with different
/// step limits. A run split over two renderers merges only with `--mixed-renderers`, and the report says
/// where each episode ran.
#[test]
fn regression_merge_and_report_refuse_to_mix_runs() {
    let d = dir("mix");
    let m = manifest(&d);
    let (s0, s1, other) = (
        d.join("s0.jsonl"),
        d.join("s1.jsonl"),
        d.join("other.jsonl"),
    );
    for (out, extra) in [
        (&s0, ["--shard", "0/2", "--max-steps", "5"]),
        (&s1, ["--shard", "1/2", "--max-steps", "5"]),
        (&other, ["--shard", "1/2", "--max-steps", "6"]),
    ] {
        let o = run(eval(&m, out, &[&extra[..], &["--limit", "1"]].concat()));
        assert!(o.status.success(), "{}", stderr(&o));
    }
    // Two runs: refused by report and merge, naming the file and the field; merge leaves no --out.
    let mut c = Command::new(BIN);
    c.args(["report", "--out"])
        .arg(d.join("rep"))
        .arg("--results")
        .args([&s0, &other]);
    let o = run(c);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("other.jsonl") && stderr(&o).contains("protocol.max_steps"),
        "{}",
        stderr(&o)
    );
    let merged = d.join("merged.jsonl");
    let o = merge(&m, &merged, &[&s0, &other], &[]);
    assert!(!o.status.success() && !merged.exists(), "{}", stderr(&o));
    // A record of another episode under a manifest id.
    let tampered = d.join("tampered.jsonl");
    std::fs::copy(&s1, &tampered).unwrap();
    edit(&tampered, |i, v| {
        if i > 0 {
            v["category"] = serde_json::json!("camera");
        }
    });
    let o = merge(&m, &merged, &[&s0, &tampered], &[]);
    assert!(!o.status.success() && !merged.exists());
    assert!(
        stderr(&o).contains("tampered.jsonl") && stderr(&o).contains("category"),
        "{}",
        stderr(&o)
    );
    // One run, shard 1 rendered elsewhere: only with --mixed-renderers, and the report says where.
    let nvidia = "egl/nvidia/Robosuite";
    edit(&s1, |i, v| {
        if i == 0 {
            v["fingerprint"]["renderer"] = serde_json::json!(nvidia);
        } else {
            v["renderer"] = serde_json::json!(nvidia);
        }
    });
    let o = merge(&m, &merged, &[&s0, &s1], &[]);
    assert!(
        !o.status.success() && stderr(&o).contains("--mixed-renderers"),
        "{}",
        stderr(&o)
    );
    let o = merge(&m, &merged, &[&s0, &s1], &["--mixed-renderers"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let h = jsonl::read::<EpisodeRecord>(&merged)
        .unwrap()
        .header
        .unwrap();
    assert_eq!(h.fingerprint.renderer, "mixed");
    assert_eq!(h.renderers, vec![nvidia.to_string(), "none".to_string()]);
    let mut c = Command::new(BIN);
    c.args(["report", "--out"])
        .arg(d.join("rep"))
        .arg("--results")
        .arg(&merged);
    let o = run(c);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = String::from_utf8_lossy(&o.stdout);
    assert!(
        md.contains("Where episodes ran") && md.contains(nvidia),
        "{md}"
    );
    // An empty results file is named.
    let empty = d.join("empty.jsonl");
    std::fs::write(&empty, "").unwrap();
    let mut c = Command::new(BIN);
    c.args(["report", "--out"])
        .arg(d.join("rep2"))
        .arg("--results")
        .arg(&empty);
    let o = run(c);
    assert!(
        !o.status.success() && stderr(&o).contains("empty.jsonl"),
        "{}",
        stderr(&o)
    );
}

/// Copies a shipped file and its manifest into `d`, changed by `f`.
fn tampered_copy(d: &Path, name: &str, f: impl Fn(&mut Vec<u8>)) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("weights")
        .join(name);
    let dst = d.join(name);
    let mut bytes = std::fs::read(&src).unwrap();
    f(&mut bytes);
    std::fs::write(&dst, bytes).unwrap();
    let manifest = |p: &Path| PathBuf::from(format!("{}.manifest.json", p.display()));
    std::fs::copy(manifest(&src), manifest(&dst)).unwrap();
    dst
}

/// Regression (issue 16): one flipped bit in the data of the shipped weights loaded and ran silently (the
/// sha256 in its manifest was never checked), and so did a probe whose recorded layer was edited.
#[test]
fn regression_a_changed_weight_or_probe_file_is_refused_naming_it() {
    let d = dir("checksum");
    let m = manifest(&d);
    let weights = tampered_copy(&d, "bc_spatial.safetensors", |b| {
        let last = b.len() - 1;
        b[last] ^= 0x01;
    });
    let probe = tampered_copy(&d, "probe_spatial.safetensors", |b| {
        let at = b.windows(11).position(|w| w == br#"\"layer\":5"#).unwrap();
        b[at + 10] = b'4';
    });
    let shipped = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/weights/bc_spatial.safetensors"
    );
    for (w, p, name) in [
        (weights.as_path(), None, "bc_spatial.safetensors"),
        (
            Path::new(shipped),
            Some(&probe),
            "probe_spatial.safetensors",
        ),
    ] {
        let out = d.join("r.jsonl");
        let mut c = Command::new(BIN);
        c.args([
            "eval",
            "--policy",
            "bc",
            "--quiet",
            "--limit",
            "1",
            "--weights",
        ])
        .arg(w)
        .arg("--manifest")
        .arg(&m)
        .arg("--out")
        .arg(&out);
        match p {
            Some(p) => c.arg("--probe").arg(p),
            None => c.arg("--oracle"),
        };
        let o = run(c);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("checksum mismatch") && e.contains(name), "{e}");
        assert!(!out.exists());
    }
}
