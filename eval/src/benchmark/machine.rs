//! Which machine ran a record: the CPU model (`/proc/cpuinfo`'s `model name`) and the logical cores this
//! process may use. Two runs of the same episodes on two CPUs were seen to differ (BcPolicy on libtorch, one
//! thread: 21 of 75 baseline records, two outcomes), so every record says where it ran, and a resumed file
//! says when the machine changed.

use std::collections::BTreeMap;

use super::record::EpisodeRecord;

/// `MODEL, N cores`, e.g. `AMD EPYC, 2 cores`; `unknown CPU, N cores` where `/proc/cpuinfo` cannot be read
/// or names no model.
pub fn this_machine() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    describe(&cpuinfo, cores)
}

/// [`this_machine`] from the text of `/proc/cpuinfo` and a core count.
pub fn describe(cpuinfo: &str, cores: usize) -> String {
    let model = cpuinfo
        .lines()
        .filter_map(|l| l.split_once(':'))
        .find(|(k, _)| k.trim() == "model name")
        .map(|(_, v)| v.split_whitespace().collect::<Vec<_>>().join(" "))
        .filter(|m| !m.is_empty())
        .unwrap_or_else(|| "unknown CPU".into());
    format!("{model}, {cores} cores")
}

/// The records of an earlier stretch of a resumed file that ran on another machine than `here`, counted per
/// machine (records without a machine are not counted: older code did not record it).
pub fn elsewhere<'a>(records: &'a [EpisodeRecord], here: &str) -> BTreeMap<&'a str, usize> {
    let mut by = BTreeMap::new();
    for m in records.iter().filter_map(|r| r.machine.as_deref()) {
        if m != here {
            *by.entry(m).or_default() += 1;
        }
    }
    by
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_model_name_is_read_and_a_missing_one_is_named_unknown() {
        let text =
            "processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD  EPYC\nflags\t: fpu\n\
                    processor\t: 1\nmodel name\t: AMD EPYC\n";
        assert_eq!(describe(text, 2), "AMD EPYC, 2 cores");
        assert_eq!(describe("processor : 0\n", 16), "unknown CPU, 16 cores");
        assert_eq!(describe("model name :   \n", 1), "unknown CPU, 1 cores");
    }

    #[test]
    fn records_of_other_machines_are_counted_per_machine() {
        let rec = |id| {
            let spec = crate::benchmark::EpisodeSpec {
                id,
                init: 0,
                seed: 1,
                category: "nominal".into(),
                level: 0,
                split: "synthetic".into(),
            };
            EpisodeRecord::empty(
                &spec,
                crate::benchmark::Arm::Baseline,
                "libero_spatial",
                "task",
                crate::benchmark::PerceptionSource::Probe,
            )
        };
        let mut rs: Vec<EpisodeRecord> = (0..4).map(rec).collect();
        rs[0].machine = Some("Intel Xeon, 2 cores".into());
        rs[1].machine = Some("AMD EPYC, 2 cores".into());
        rs[2].machine = Some("Intel Xeon, 2 cores".into());
        let by = elsewhere(&rs, "AMD EPYC, 2 cores");
        assert_eq!(by.len(), 1);
        assert_eq!(by["Intel Xeon, 2 cores"], 2);
        assert!(this_machine().ends_with("cores"));
    }
}
