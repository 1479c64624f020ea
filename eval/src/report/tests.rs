//! Report tests on synthetic records whose tables were computed by hand (in the comments).
#![allow(clippy::unwrap_used)]

use nalgebra::Point3;
use probeact_fsm::Event;

use super::attribution::{attribute, attribution_tables, AttributionConfig, LINKS};
use super::chain::{confusion, overhead_table, table3};
use super::pairing::pair;
use super::success::{category_counts, table1, table4};
use super::*;
use crate::benchmark::record::{FirstClose, GraspAttempt};
use crate::benchmark::{EpisodeSpec, PerceptionSource};

/// A synthetic record: a failure with no close, 300 steps, everything else empty.
pub(super) fn synthetic(id: usize, arm: Arm, category: &str, success: bool) -> EpisodeRecord {
    let spec = EpisodeSpec {
        id,
        init: id,
        seed: 1000 + id as u64,
        category: category.into(),
        level: 1,
        split: "synthetic".into(),
    };
    EpisodeRecord {
        task_index: id % 3,
        success,
        steps: if success { 100 } else { 300 },
        queries: 30,
        instruction: "pick up the bowl and place it on the plate".into(),
        subtasks: 1,
        placed: usize::from(success),
        wall_s: 1.0,
        chain_us: 50.0,
        policy_us: 5000.0,
        ..EpisodeRecord::empty(
            &spec,
            arm,
            "libero_spatial",
            &format!("task{}", id % 3),
            PerceptionSource::Probe,
        )
    }
}

fn attempt(
    step: usize,
    lifted: bool,
    ee_lifted: bool,
    detected: bool,
    delay: Option<usize>,
) -> GraspAttempt {
    GraspAttempt {
        step,
        end: step + 20,
        lifted,
        ee_lifted,
        detected_empty: detected,
        detected_grasp: lifted && !detected,
        detect_delay: delay,
    }
}

fn close(probe: Option<f64>, endpoint: f64) -> Option<FirstClose> {
    Some(FirstClose {
        step: 40,
        probe_error: probe,
        endpoint_error: endpoint,
    })
}

fn p() -> Point3<f64> {
    Point3::new(0.0, 0.0, 0.9)
}

/// The synthetic benchmark (B = baseline, P = ProbeAct, S/F = success/failure):
/// - camera 0..6: B S S F F F F, P S F S S S F → b = 3 (ids 2, 3, 4), c = 1 (id 1).
/// - robot 6..11: B all F, P all S → b = 5, c = 0; id 11 P errored; id 12 B only (unpaired).
/// - nominal 20..27: B all F but 26, P all F, each P failure built for one attribution link → b = 0, c = 1.
pub(super) fn benchmark() -> Vec<EpisodeRecord> {
    use Arm::{Baseline as B, Probeact as P};
    let mut v = Vec::new();
    for (id, (b, p)) in [
        (true, true),
        (true, false),
        (false, true),
        (false, true),
        (false, true),
        (false, false),
    ]
    .into_iter()
    .enumerate()
    {
        v.push(synthetic(id, B, "camera", b));
        v.push(synthetic(id, P, "camera", p));
    }
    for id in 6..11 {
        v.push(synthetic(id, B, "robot", false));
        let mut r = synthetic(id, P, "robot", true);
        r.steps = 160;
        v.push(r);
    }
    v.push(synthetic(11, B, "robot", false));
    let mut errored = synthetic(11, P, "robot", false);
    errored.error = Some("policy server down".into());
    v.push(errored);
    v.push(synthetic(12, B, "robot", true));
    for id in 20..27 {
        v.push(synthetic(id, B, "nominal", id == 26));
        let mut r = synthetic(id, P, "nominal", false);
        r.first_close = close(Some(0.05), 0.2);
        let empty = |d| attempt(40, false, true, true, Some(d));
        match id {
            20 => r.first_close = None,
            21 => {
                r.first_close = close(Some(0.2), 0.2);
                r.attempts = vec![attempt(40, false, false, true, Some(3))]; // undetermined, reported
            }
            22 => r.attempts = vec![attempt(40, false, true, false, None)], // FN
            23 => r.attempts = vec![attempt(40, true, true, true, Some(5))], // FP
            24 => {
                r.attempts = vec![empty(4)]; // TP
                let e = Event::HardEmptyGrasp {
                    at: p(),
                    target_id: 1,
                    target_at: p(),
                    ee: p(),
                };
                r.events = vec![(44, e)];
            }
            25 => {
                r.attempts = vec![empty(6)]; // TP
                let e = Event::SoftEmptyGrasp {
                    at: p(),
                    target_id: 1,
                    target_at: p(),
                    ee: p(),
                };
                r.events = vec![(46, e)];
                r.zones = vec![([0.0, 0.0, 0.9], Some(0.02))];
            }
            _ => {
                r.attempts = vec![empty(2)]; // TP, no event: "unmatched"
                r.zones = vec![([0.3, 0.0, 0.9], Some(0.2))];
            }
        }
        v.push(r);
    }
    // A true negative on a ProbeAct success, and Table 3's first closes on the baseline arm.
    v[1].attempts = vec![attempt(40, true, true, false, None)];
    v[0].first_close = close(Some(0.02), 0.04); // id 0, success
    v[4].first_close = close(Some(0.10), 0.30); // id 2, failure
    v[6].first_close = close(None, 0.40); // id 3, failure
    v
}

#[test]
fn synthetic_table1_counts_and_mcnemar() {
    let recs = benchmark();
    let paired = pair(&recs).unwrap();
    let counts = category_counts(&paired);
    let names: Vec<&str> = counts.iter().map(|c| c.category.as_str()).collect();
    assert_eq!(names, ["camera", "nominal", "robot", "total"]);
    let t = table1(&paired, &counts);
    // camera: n 6, B 2/6, P 4/6, Δ +33.3, b 3, c 1, p = 2·(1 + 4)/16 = 0.625.
    assert_eq!(t.rows[0][1], "6");
    assert_eq!(t.rows[0][4], "33.3");
    assert_eq!(&t.rows[0][5..8], ["3", "1", "0.6250"]);
    // nominal: n 7, b 0, c 1, p = 1.
    assert_eq!(&t.rows[1][5..8], ["0", "1", "1.0000"]);
    // robot: 5 paired, b 5, c 0, p = 2/32 = 0.0625; id 11 errored (P), id 12 unpaired.
    assert_eq!(&t.rows[2][1..2], ["5"]);
    assert_eq!(&t.rows[2][5..10], ["5", "0", "0.0625", "0/1", "1"]);
    // total: n 18, B 3/18, P 9/18 → Δ 33.3; b 8, c 2 → p = 2·(1 + 10 + 45)/1024 = 0.109375.
    assert_eq!(t.rows[3][1], "18");
    assert_eq!(&t.rows[3][4..10], ["33.3", "8", "2", "0.1094", "0/1", "1"]);
    // B 3/18 = 16.7 %, Wilson [5.8, 39.2].
    assert_eq!(t.rows[3][2], "16.7 [5.8, 39.2]");
}

#[test]
fn synthetic_table3_and_table4() {
    let recs = benchmark();
    let paired = pair(&recs).unwrap();
    let t = table3(paired.finished.get(&Arm::Baseline).unwrap());
    // all: closes at ids 0, 2, 3 → n 3, 17 without a close; probe (2 + 10)/2 = 6.0 cm, median 6.0;
    // endpoint (4 + 30 + 40)/3 = 24.7, median 30.0.
    assert_eq!(
        t.rows[0],
        ["all", "3", "17", "2", "6.0", "6.0", "24.7", "30.0"]
    );
    assert_eq!(
        t.rows[1],
        ["success", "1", "3", "1", "2.0", "2.0", "4.0", "4.0"]
    );
    assert_eq!(
        t.rows[2],
        ["failure", "2", "14", "1", "10.0", "10.0", "35.0", "35.0"]
    );
    let t = table4(&paired);
    // both succeed: id 0 (100/100); rescued: ids 2–4 (300/100) and 6–10 (300/160) → P (3·100 + 5·160)/8 = 137.5.
    assert_eq!(t.rows[0], ["both succeed", "1", "100.0", "100.0"]);
    assert_eq!(t.rows[1], ["rescued", "8", "300.0", "137.5"]);
    assert_eq!(t.rows[2], ["broken", "2", "100.0", "300.0"]);
    assert_eq!(t.rows[3][..2], ["both fail", "7"]);
}

#[test]
fn synthetic_attribution_follows_the_rules_in_order() {
    let recs = benchmark();
    let cfg = AttributionConfig::default();
    let link = |id: usize| {
        let r = recs
            .iter()
            .find(|r| r.id == id && r.arm == Arm::Probeact)
            .unwrap();
        attribute(r, &cfg)
    };
    let got: Vec<&str> = (20..27).map(link).collect();
    let want: Vec<&str> = LINKS
        .iter()
        .copied()
        .filter(|l| *l != "tracker switched")
        .collect();
    assert_eq!(got, want);
    // An identity switch on the pick object comes after the probe and before detection: the missed failure
    // of id 22 with one switch is the tracker's.
    let mut switched = recs
        .iter()
        .find(|r| r.id == 22 && r.arm == Arm::Probeact)
        .unwrap()
        .clone();
    assert_eq!(attribute(&switched, &cfg), "missed failure");
    switched.id_switches = 1;
    assert_eq!(attribute(&switched, &cfg), "tracker switched");
    // Rule order: id 21 is also undetermined-and-reported, but the probe rule comes first; at ρ_enter = 0.25
    // the probe passes and, with nothing else wrong and no zone, it is "no zone" (a failure was reported).
    let r21 = recs
        .iter()
        .find(|r| r.id == 21 && r.arm == Arm::Probeact)
        .unwrap();
    assert_eq!(
        attribute(
            r21,
            &AttributionConfig {
                rho_enter: 0.25,
                r_safe: 0.05
            }
        ),
        "no zone"
    );
    let paired = pair(&recs).unwrap();
    let (t, eps) = attribution_tables(&paired, &cfg);
    // Failures: camera 1, 5 (no close) and nominal 20–26 = 9; never closed 3, of which broken 1 (id 1).
    assert_eq!(t.rows[0], ["never closed", "3", "33.3", "1"]);
    assert_eq!(t.rows[7], ["policy (not addressed)", "1", "11.1", "1"]);
    assert_eq!(t.rows[2], ["tracker switched", "0", "0.0", "0"]);
    assert_eq!(eps.rows.len(), 9);
    assert!(AttributionConfig {
        rho_enter: f64::NAN,
        r_safe: 0.05
    }
    .validate()
    .is_err());
}

#[test]
fn synthetic_detection_confusion() {
    let recs = benchmark();
    let paired = pair(&recs).unwrap();
    let probeact = paired.finished.get(&Arm::Probeact).unwrap();
    // TP: 24, 25, 26 (delays 4, 6, 2); FN: 22; FP: 23; TN: id 0; undetermined: 21 (reported).
    let c = confusion(probeact, None);
    assert_eq!(
        (c.tp, c.fn_, c.fp, c.tn, c.undetermined),
        (3, 1, 1, 1, (1, 1))
    );
    assert_eq!(stats::median(&c.delays), Some(4.0));
    let hard = confusion(probeact, Some("hard"));
    assert_eq!((hard.tp, hard.fp), (1, 0));
    let unmatched = confusion(probeact, Some("unmatched"));
    assert_eq!(
        (unmatched.tp, unmatched.fp, unmatched.undetermined),
        (1, 1, (1, 1))
    );
    // The baseline arm has no attempts at all here.
    assert_eq!(
        confusion(paired.finished.get(&Arm::Baseline).unwrap(), None),
        chain::Confusion::default()
    );
}

#[test]
fn synthetic_overhead_is_weighted_by_steps_and_queries() {
    let mut a = synthetic(0, Arm::Probeact, "x", true); // 100 steps, 30 queries, 50 µs, 5000 µs
    a.queries = 10;
    let mut b = synthetic(1, Arm::Probeact, "x", true);
    (b.steps, b.queries, b.chain_us, b.policy_us) = (300, 30, 150.0, 5000.0);
    let t = overhead_table(&[(Arm::Probeact, &[&a, &b])]);
    // chain (100·50 + 300·150)/400 = 125 µs; policy 5000 µs/query, 40 queries over 400 steps = 500 µs/step.
    assert_eq!(
        t.rows[0],
        ["probeact", "400", "40", "125.0", "5000.0", "500.0", "2.5", "25.0"]
    );
}

#[test]
fn bad_inputs_are_named() {
    let mut recs = benchmark();
    recs.push(synthetic(3, Arm::Baseline, "camera", false));
    let e = pair(&recs).unwrap_err().to_string();
    assert!(
        e.contains("duplicate") && e.contains("id 3, arm baseline"),
        "{e}"
    );
    let mut recs = benchmark();
    recs[1].seed = 7;
    let e = pair(&recs).unwrap_err().to_string();
    assert!(
        e.contains("id 0") && e.contains("different episodes"),
        "{e}"
    );
    let mut recs = benchmark();
    recs[0].perception = PerceptionSource::Oracle;
    assert!(pair(&recs).unwrap_err().to_string().contains("perception"));
    let mut recs = benchmark();
    recs[3].zones = vec![([0.0; 3], Some(f64::NAN))];
    let e = pair(&recs).unwrap_err().to_string();
    assert!(e.contains("id 1, probeact") && e.contains("zones"), "{e}");
    let dir = std::env::temp_dir();
    assert!(report(&[], &dir)
        .unwrap_err()
        .to_string()
        .contains("no episode records"));
}

#[test]
fn synthetic_report_writes_every_file_with_the_same_numbers() {
    let dir = std::env::temp_dir().join(format!("probeact-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let t5 = dir.join("sweep.csv");
    std::fs::write(&t5, "layer,pooling,r2\n4,spatial,0.81\n").unwrap();
    let out = dir.join("out");
    let options = ReportOptions {
        table5: Some(t5),
        ..ReportOptions::default()
    };
    let s = report_with(&benchmark(), &out, &options).unwrap();
    assert_eq!(s.paired, 18);
    for f in [
        "table1.csv",
        "table3.csv",
        "table4.csv",
        "detection.csv",
        "intervention.csv",
        "repeats.csv",
        "broken.csv",
        "attribution.csv",
        "attribution_episodes.csv",
        "overhead.csv",
        "table5.csv",
        "success.png",
        "report.md",
    ] {
        assert!(
            s.files.contains(&out.join(f)),
            "{f} missing from {:?}",
            s.files
        );
    }
    assert_eq!(
        std::fs::read_to_string(out.join("report.md")).unwrap(),
        s.markdown
    );
    assert!(
        s.markdown.contains("| total | 18 | 16.7 [5.8, 39.2] |"),
        "{}",
        s.markdown
    );
    assert!(s.markdown.contains("4,spatial,0.81"));
    let csv = std::fs::read_to_string(out.join("table1.csv")).unwrap();
    assert!(
        csv.lines()
            .any(|l| l.starts_with("total,18,\"16.7 [5.8, 39.2]\"")),
        "{csv}"
    );
    // Broken: ids 1 and 26.
    let broken = std::fs::read_to_string(out.join("broken.csv")).unwrap();
    assert_eq!(broken.lines().count(), 3);
    assert!(
        broken.contains("1,libero_spatial,task1,camera,1,1001,never closed\n"),
        "{broken}"
    );
    assert!(
        broken.contains("26,libero_spatial,task2,nominal,1,1026,policy (not addressed)\n"),
        "{broken}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Repeat distances by hand: failures at x = 0, 2 cm, 20 cm and a placement in between (not a failure);
/// the later failures' nearest earlier ones are 2 cm and 18 cm. A second episode with one failure adds none.
#[test]
fn repeat_table_measures_the_nearest_earlier_failure() {
    use super::chain::repeat_table;
    let at = |x: f64| Point3::new(x, 0.0, 0.9);
    let hard = |x| Event::HardEmptyGrasp {
        at: at(x),
        target_id: 1,
        target_at: at(0.5),
        ee: at(x),
    };
    let mut r = synthetic(1, Arm::Probeact, "camera", false);
    r.events = vec![
        (10, hard(0.0)),
        (
            20,
            Event::Placed {
                at: at(0.01),
                target_id: 1,
                ee: at(0.01),
            },
        ),
        (30, hard(0.02)),
        (
            40,
            Event::Drop {
                at: at(0.20),
                target_id: 1,
                object_at: at(0.2),
                cause: probeact_fsm::DropCause::GripperCollapse,
            },
        ),
    ];
    let mut one = synthetic(2, Arm::Probeact, "camera", false);
    one.events = vec![(10, hard(0.3))];
    let recs = [&r, &one];
    let t = repeat_table(&[(Arm::Probeact, &recs[..])]);
    let csv = t.to_csv();
    let row = csv.lines().nth(1).unwrap();
    // arm, episodes, ≥ 2 failures, later failures, median (2, 18 → 10), p10 (index round(0.1) = 0: 2),
    // p90 (index round(0.9) = 1: 18), max 18, ≤ 3 cm 1 of 2, ≤ 5 cm 1, ≤ 10 cm 1.
    assert_eq!(
        row, "probeact,2,1,2,10.0,2.0,18.0,18.0,1 (50.0 %),1 (50.0 %),1 (50.0 %)",
        "{csv}"
    );
    let empty = repeat_table(&[(Arm::Baseline, &[][..])]);
    assert!(
        empty.to_csv().lines().nth(1).unwrap().ends_with(",–,–,–"),
        "{}",
        empty.to_csv()
    );
}

/// A LIBERO-plus record: `exact` or a rule-drawn substitute (its row `category · substitute`).
fn liberoplus(mut r: EpisodeRecord, exact: bool, renderer: &str) -> EpisodeRecord {
    let lp = probeact_sim_libero::liberoplus::LiberoPlusEpisode {
        variant: format!("variant_{}", r.id),
        exact,
        missing: if exact {
            vec![]
        } else {
            vec!["scene x".into()]
        },
    };
    let category = r.category.clone();
    r.liberoplus = Some(crate::benchmark::record::LiberoPlusRecord::new(
        &lp,
        &category,
        !exact,
        probeact_sim_libero::env::Instruction::Clean,
    ));
    r.renderer = Some(renderer.into());
    r
}

/// By hand: exact ids 0-1 at level 1 (one success), id 2 at level 3 (a success); substitutes ids 3-4 at
/// level 2. A baseline-only run gets level rows of LIBERO-plus's own episodes only, and both totals.
#[test]
fn the_arm_level_table_has_levels_of_own_episodes_and_both_totals() {
    let recs: Vec<EpisodeRecord> = (0..5)
        .map(|id| {
            let (cat, exact, ok, level) = match id {
                0 => ("camera", true, true, 1),
                1 => ("camera", true, false, 1),
                2 => ("layout", true, true, 3),
                3 => ("light", false, true, 2),
                _ => ("light", false, false, 2),
            };
            let mut r = liberoplus(synthetic(id, Arm::Baseline, cat, ok), exact, "egl/mesa");
            r.level = level;
            r
        })
        .collect();
    let paired = pair(&recs).unwrap();
    let csv = success::arm_level_table(&paired).to_csv();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 4, "{csv}");
    assert!(rows[0].starts_with("level 1,2,\"50.0 ["), "{csv}");
    assert!(rows[1].starts_with("level 3,1,\"100.0 ["), "{csv}");
    assert!(
        rows[2].starts_with("\"total, LIBERO-plus's own episodes\",3,\"66.7 ["),
        "{csv}"
    );
    assert!(
        rows[3].starts_with("\"total, substitutes\",2,\"50.0 ["),
        "{csv}"
    );
}

/// By hand: camera exact 3 (2 successes, ids 0-2, NVIDIA), light substitutes 2 (1 success, ids 3-4, Mesa).
/// A baseline-only run: no pairs, and the arm table has every row with the two totals kept apart.
#[test]
fn liberoplus_substitutes_get_rows_and_a_total_of_their_own() {
    let recs: Vec<EpisodeRecord> = (0..5)
        .map(|id| {
            let (cat, exact, ok, gl) = match id {
                0 | 1 => ("camera", true, true, "egl/nvidia"),
                2 => ("camera", true, false, "egl/nvidia"),
                3 => ("light", false, true, "egl/mesa"),
                _ => ("light", false, false, "egl/mesa"),
            };
            liberoplus(synthetic(id, Arm::Baseline, cat, ok), exact, gl)
        })
        .collect();
    let paired = pair(&recs).unwrap();
    assert!(paired.pairs.is_empty());
    let csv = success::arm_table(&paired).to_csv();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 4, "{csv}");
    assert!(rows[0].starts_with("camera,3,\"66.7 ["), "{csv}");
    assert!(rows[0].ends_with(",egl/nvidia: 3"), "{csv}");
    assert!(
        rows[1].starts_with("light · substitute,2,\"50.0 ["),
        "{csv}"
    );
    assert!(
        rows[2].starts_with("\"total, LIBERO-plus's own episodes\",3,\"66.7 ["),
        "{csv}"
    );
    assert!(
        rows[3].starts_with("\"total, substitutes\",2,\"50.0 ["),
        "{csv}"
    );
    assert!(rows[3].ends_with(",egl/mesa: 2"), "{csv}");
    // Paired Table 1 of the same episodes with a ProbeAct arm: the totals are split the same way.
    let mut both = recs.clone();
    both.extend(recs.iter().map(|r| {
        let mut p = r.clone();
        p.arm = Arm::Probeact;
        p.success = true;
        p
    }));
    let paired = pair(&both).unwrap();
    let counts = category_counts(&paired);
    let names: Vec<(&str, usize, usize)> = counts
        .iter()
        .map(|c| (c.category.as_str(), c.n, c.baseline))
        .collect();
    assert_eq!(
        names,
        [
            ("camera", 3, 2),
            ("light · substitute", 2, 1),
            (success::TOTAL_OWN, 3, 2),
            (success::TOTAL_SUBSTITUTES, 2, 1)
        ]
    );
    let levels = success::level_counts(&paired);
    assert_eq!(
        levels[0].n, 3,
        "level rows count LIBERO-plus's own episodes only"
    );
}
