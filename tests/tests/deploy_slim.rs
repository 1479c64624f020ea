//! `deploy/liberoplus/slim.sh` on a throwaway git repository: it removes from the working tree what a device
//! call never reads (records under `results/`, tracked files over 1 MB but the weights) and `restore` brings
//! back exactly those, leaving an uncommitted edit alone. Regression: its first version exited with xargs'
//! 123 (stat on the files it had just removed) before printing anything.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;

fn git(dir: &Path, args: &[&str]) {
    let out = Command::new("git")
        .args([
            "-c",
            "user.name=t",
            "-c",
            "user.email=t@t",
            "-c",
            "commit.gpgsign=false",
        ])
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "git {args:?}: {out:?}");
}

fn write(dir: &Path, rel: &str, bytes: usize) {
    let p = dir.join(rel);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, vec![b'x'; bytes]).unwrap();
}

fn slim(dir: &Path, arg: &str) -> String {
    let out = Command::new("bash")
        .arg("deploy/liberoplus/slim.sh")
        .arg(arg)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "slim.sh {arg}: {out:?}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn slim_removes_what_a_device_call_never_reads_and_restore_brings_back_only_that() {
    let dir = std::env::temp_dir().join(format!("probeact-slim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    git(&dir, &["init", "-q"]);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/liberoplus/slim.sh");
    std::fs::create_dir_all(dir.join("deploy/liberoplus")).unwrap();
    std::fs::copy(script, dir.join("deploy/liberoplus/slim.sh")).unwrap();
    write(&dir, "results/run/results.jsonl", 100);
    write(&dir, "results/run/ep.mp4", 100);
    write(&dir, "media/big.bin", 1_500_000);
    write(&dir, "eval/weights/w.safetensors", 1_500_000);
    write(&dir, "src/lib.rs", 10);
    git(&dir, &["add", "-A"]);
    git(&dir, &["commit", "-qm", "init"]);
    std::fs::write(dir.join("src/lib.rs"), "uncommitted edit").unwrap();

    let said = slim(&dir, "slim");
    assert!(said.contains("missing: 3"), "{said}");
    for gone in [
        "results/run/results.jsonl",
        "results/run/ep.mp4",
        "media/big.bin",
    ] {
        assert!(!dir.join(gone).exists(), "{gone} still there");
    }
    assert!(
        dir.join("eval/weights/w.safetensors").exists(),
        "the weights stay"
    );
    assert!(dir.join("deploy/liberoplus/slim.sh").exists());

    let said = slim(&dir, "restore");
    assert!(said.contains("missing: 0"), "{said}");
    for back in [
        "results/run/results.jsonl",
        "results/run/ep.mp4",
        "media/big.bin",
    ] {
        assert!(dir.join(back).exists(), "{back} not restored");
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("src/lib.rs")).unwrap(),
        "uncommitted edit",
        "an uncommitted edit survives"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
