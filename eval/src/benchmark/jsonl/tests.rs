#![allow(clippy::unwrap_used)]
use super::*;
use crate::benchmark::header::{code_version, sample_fingerprint};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probeact-jsonl-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn header() -> ResultsHeader {
    ResultsHeader {
        probeact_results: RESULTS_FORMAT,
        manifest: "m.json".into(),
        fingerprint: sample_fingerprint(),
        code: code_version(),
        renderers: Vec::new(),
    }
}

/// Records for these tests: a number, negative when "errored" (not final).
fn open(p: &Path, h: &ResultsHeader) -> Result<Opened<i64>, EvalError> {
    Results::open_run::<i64>(p, h, |r| *r >= 0)
}

#[test]
fn a_new_file_appears_with_its_first_record_header_first() {
    let d = dir("new");
    let p = d.join("sub/r.jsonl");
    let mut o = open(&p, &header()).unwrap();
    assert!(!p.exists(), "nothing before the first record");
    o.results.append(&1i64).unwrap();
    o.results.append(&2i64).unwrap();
    let f: ResultsFile<i64> = read(&p).unwrap();
    assert_eq!((f.header, f.records), (Some(header()), vec![1, 2]));
    let _ = std::fs::remove_dir_all(&d);
}

/// Regression (issue 16): `eval --out m.json` on a manifest without a trailing newline cut its last `}`
/// (the torn-line repair) and then called it malformed.
#[test]
fn regression_a_file_that_is_not_results_is_left_byte_for_byte() {
    let d = dir("foreign");
    for (name, bytes) in [
        (
            "m.json",
            &b"{\n  \"config\": {},\n  \"episodes\": []\n}"[..],
        ),
        (
            "probe.safetensors",
            &b"\x08\x00\x00\x00\x00\x00\x00\x00{\"a\":1}\x01\x02"[..],
        ),
        ("one-line.json", &b"{\"id\": 3}"[..]),
    ] {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        let e = open(&p, &header()).unwrap_err().to_string();
        assert!(
            e.contains("not a probeact results file") && e.contains(name),
            "{e}"
        );
        assert_eq!(std::fs::read(&p).unwrap(), bytes, "{name} unchanged");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_torn_last_line_is_dropped_said_and_appends_continue_cleanly() {
    let d = dir("torn");
    let p = d.join("r.jsonl");
    let mut o = open(&p, &header()).unwrap();
    o.results.append(&1i64).unwrap();
    o.results.append(&2i64).unwrap();
    let mut f = OpenOptions::new().append(true).open(&p).unwrap();
    f.write_all(b"3").unwrap();
    drop(f);
    assert!(read::<i64>(&p).unwrap_err().to_string().contains("torn"));
    let mut o = open(&p, &header()).unwrap();
    assert_eq!((o.records.clone(), o.repaired_bytes), (vec![1, 2], 1));
    o.results.append(&4i64).unwrap();
    assert_eq!(read::<i64>(&p).unwrap().records, vec![1, 2, 4]);
    let _ = std::fs::remove_dir_all(&d);
}

/// Regression (issue 16): a results file of another run (other manifest, weights, probe, step limit...)
/// was "resumed" because only (episode id, arm) was compared.
#[test]
fn regression_a_file_of_another_run_is_refused_naming_the_fields() {
    let d = dir("other");
    let p = d.join("r.jsonl");
    let mut o = open(&p, &header()).unwrap();
    o.results.append(&1i64).unwrap();
    let before = std::fs::read(&p).unwrap();
    let mut h = header();
    h.fingerprint.protocol.max_steps = Some(600);
    h.fingerprint.probe_sha256 = Some("abc".into());
    match open(&p, &h) {
        Err(EvalError::OtherRun { fields, .. }) => {
            assert_eq!(fields.len(), 2, "{fields:?}");
            assert!(
                fields
                    .iter()
                    .any(|f| f.starts_with("protocol.max_steps: 30 → 600")),
                "{fields:?}"
            );
            assert!(
                fields.iter().any(|f| f.starts_with("probe_sha256:")),
                "{fields:?}"
            );
        }
        other => panic!("expected OtherRun, got {other:?}"),
    }
    assert_eq!(std::fs::read(&p).unwrap(), before, "unchanged");
    // Another code version is only a warning.
    let mut h = header();
    h.code = "probeact-eval 9.9.9".into();
    let o = open(&p, &h).unwrap();
    assert_eq!(o.other_code, Some(code_version()));
    let _ = std::fs::remove_dir_all(&d);
}

/// Regression (issue 16): errored records were final, so after the cause was fixed the episode was skipped
/// forever.
#[test]
fn regression_errored_records_are_removed_so_their_episodes_rerun() {
    let d = dir("retry");
    let p = d.join("r.jsonl");
    let mut o = open(&p, &header()).unwrap();
    for r in [1i64, -2, 3, -4] {
        o.results.append(&r).unwrap();
    }
    let o = open(&p, &header()).unwrap();
    assert_eq!((o.records, o.retried), (vec![1, 3], vec![-2, -4]));
    let f = read::<i64>(&p).unwrap();
    assert_eq!((f.header, f.records), (Some(header()), vec![1, 3]));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_empty_file_or_a_torn_header_is_a_new_run() {
    let d = dir("empty");
    let p = d.join("r.jsonl");
    std::fs::write(&p, "").unwrap();
    let mut o = open(&p, &header()).unwrap();
    o.results.append(&7i64).unwrap();
    assert_eq!(read::<i64>(&p).unwrap().records, vec![7]);
    std::fs::write(&p, "{\"probeact_results\":1,\"manif").unwrap();
    let mut o = open(&p, &header()).unwrap();
    o.results.append(&8i64).unwrap();
    let f = read::<i64>(&p).unwrap();
    assert_eq!((f.header, f.records), (Some(header()), vec![8]));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_malformed_record_line_is_named_and_nothing_changes() {
    let d = dir("bad-line");
    let p = d.join("r.jsonl");
    let text = format!(
        "{}\n1\nnot json\n",
        serde_json::to_string(&header()).unwrap()
    );
    std::fs::write(&p, &text).unwrap();
    let e = open(&p, &header()).unwrap_err().to_string();
    assert!(e.contains("line 3"), "{e}");
    assert_eq!(std::fs::read_to_string(&p).unwrap(), text);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn duplicates_are_found() {
    assert_eq!(duplicates([1, 2, 1, 3, 2, 1]), vec![1, 2]);
}
