//! A real Slurm array job: `deploy/slurm_eval.sbatch` submitted with `sbatch --array` to a throwaway single-node
//! cluster (`tools/slurm_local.sh`: Debian's slurm-wlm unpacked into target/, auth/none, no munge or systemd).
//! Each array task takes its shard from `SLURM_ARRAY_TASK_ID`/`SLURM_ARRAY_TASK_COUNT`; `probeact merge` joins
//! them and the result equals an unsharded run episode for episode.
//!
//! Ignored: it needs `apt-get download` to reach Debian's packages the first time and takes about 2-3 minutes
//! on the 2-core machine (`cargo test --release -p probeact-eval --test slurm_array -- --ignored`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

mod common;
use common::records as read;

const BIN: &str = env!("CARGO_BIN_EXE_probeact");
const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
/// Array tasks; 10 episodes over 3 shards do not divide evenly, so the round robin is exercised.
const TASKS: usize = 3;

/// Short expert episodes with a phantom grasp (so ProbeAct's chain acts), as in tests/shards.rs.
const EVAL_ARGS: [&str; 7] = [
    "--policy",
    "expert",
    "--oracle",
    "--max-steps",
    "30",
    "--expert-grasp-offset",
    "0.06,0,0",
];

/// The running cluster; stopped (both daemons, by pid file) when dropped, also when an assertion fails.
struct Cluster {
    run: PathBuf,
}

impl Cluster {
    fn start() -> Self {
        let out = Command::new("bash")
            .arg(Path::new(REPO).join("tools/slurm_local.sh"))
            .arg("start")
            .output()
            .expect("run tools/slurm_local.sh");
        assert!(out.status.success(), "slurm_local.sh start: {out:?}");
        let stdout = String::from_utf8_lossy(&out.stdout);
        let run = PathBuf::from(stdout.lines().last().expect("run dir").trim());
        assert!(run.join("slurm.conf").is_file(), "{stdout}");
        Self { run }
    }

    /// A Slurm client command of this cluster.
    fn cmd(&self, name: &str) -> Command {
        Command::new(self.run.join("bin").join(name))
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg(Path::new(REPO).join("tools/slurm_local.sh"))
            .arg("stop")
            .arg(&self.run)
            .status();
    }
}

/// Waits for `child`, failing (and cancelling `job`) past `limit` so a stuck cluster cannot hang the suite.
fn wait(mut child: Child, limit: Duration, cluster: &Cluster) -> std::process::ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return st;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = cluster.cmd("scancel").arg("--name=probeact-eval").status();
            panic!("sbatch --wait still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

#[test]
#[ignore = "needs a slurm-wlm single-node cluster: tools/slurm_local.sh"]
fn a_slurm_array_job_merged_equals_the_unsharded_run() {
    let d = std::env::temp_dir().join(format!("probeact-slurm-array-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let m = d.join("m.json");
    let st = Command::new(BIN)
        .args(["manifest", "--suites", "libero_spatial"])
        .args(["--categories", "robot_init", "--per-category", "1"])
        .arg("--out")
        .arg(&m)
        .status()
        .unwrap();
    assert!(st.success());
    let n_episodes = 10;

    let cluster = Cluster::start();
    let bin_dir = Path::new(BIN).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let shards = d.join("shards");
    // The script's own #SBATCH lines ask for 4 CPUs and 8G; the command line overrides them for the 2-core
    // node. --wait makes sbatch return when every array task has ended, with the worst task's exit code.
    let child = cluster
        .cmd("sbatch")
        .current_dir(REPO)
        .env("PATH", path)
        .arg(format!("--array=0-{}", TASKS - 1))
        .args(["--wait", "--cpus-per-task=1", "--mem=2G", "--time=15"])
        .arg(format!("--output={}/task-%a.log", d.display()))
        .arg("deploy/slurm_eval.sbatch")
        .arg(&m)
        .arg(&shards)
        .args(EVAL_ARGS)
        .spawn()
        .unwrap();
    let st = wait(child, Duration::from_secs(20 * 60), &cluster);
    let logs: String = (0..TASKS)
        .map(|i| std::fs::read_to_string(d.join(format!("task-{i}.log"))).unwrap_or_default())
        .collect();
    assert!(st.success(), "array job failed: {st:?}\n{logs}");

    // Each task ran exactly its round-robin slice of the manifest, taken from Slurm's environment.
    let mut per_task = Vec::new();
    for i in 0..TASKS {
        let recs = read(&shards.join(format!("shard-{i}.jsonl")));
        assert!(!recs.is_empty(), "task {i} wrote nothing\n{logs}");
        assert!(
            recs.iter().all(|r| r.id % TASKS == i),
            "task {i} ran episodes of another shard: {:?}",
            recs.iter().map(|r| r.id).collect::<Vec<_>>()
        );
        per_task.push(shards.join(format!("shard-{i}.jsonl")));
    }
    let merged = d.join("merged.jsonl");
    // No --allow-missing: the shards together must cover the whole manifest.
    let out = Command::new(BIN)
        .args(["merge", "--manifest"])
        .arg(&m)
        .arg("--out")
        .arg(&merged)
        .arg("--results")
        .args(&per_task)
        .output()
        .unwrap();
    assert!(out.status.success(), "merge: {out:?}");

    let whole = d.join("whole.jsonl");
    let st = Command::new(BIN)
        .args(["eval", "--quiet", "--jobs", "1", "--manifest"])
        .arg(&m)
        .arg("--out")
        .arg(&whole)
        .args(EVAL_ARGS)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("SLURM_ARRAY_TASK_COUNT")
        .status()
        .unwrap();
    assert!(st.success());
    let (w, g) = (read(&whole), read(&merged));
    assert_eq!(w.len(), 2 * n_episodes, "both arms of every episode");
    assert_eq!(w, g, "episode for episode");
    let _ = std::fs::remove_dir_all(&d);
}
