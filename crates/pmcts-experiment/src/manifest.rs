//! The manifest: where a set of results came from (code revision, configuration, seeds, machine,
//! time), and the content hash that ties trials to their configuration.
//!
//! The manifest is the one output that differs between two runs of the same experiment (it holds
//! the timestamp, the wall time and the thread count); every other output file is a function of
//! the configuration and the seeds alone.

use crate::error::ExperimentError;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::process::Command;
use std::time::{SystemTime, UNIX_EPOCH};

/// Version of the manifest layout.
pub const MANIFEST_FORMAT: u32 = 1;

/// The file name of the manifest of a whole experiment.
pub const MANIFEST_FILE: &str = "manifest.json";

/// The file name of the manifest of shard `index` of `count`.
#[must_use]
pub fn shard_manifest_file(index: usize, count: usize) -> String {
    format!("manifest-shard-{index}-of-{count}.json")
}

/// Provenance and settings of one run (or of a merge) of an experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Layout version ([`MANIFEST_FORMAT`]).
    pub format: u32,
    /// The experiment's name.
    pub experiment: String,
    /// Version of pmcts-sim that wrote the results.
    pub crate_version: String,
    /// The source revision (`git rev-parse HEAD`) when the run started, before any trial ran
    /// (trials kept from an earlier, resumed run may be of an earlier revision), or `unknown`.
    pub git_revision: String,
    /// Whether the working tree had uncommitted changes (`git status --porcelain`) when the run
    /// started; `None` when git was not available.
    pub git_dirty: Option<bool>,
    /// Hash of the trial-relevant configuration (see `ExperimentPlan::config_hash`).
    pub config_hash: String,
    /// The resolved configuration (after `--quick` and command-line overrides).
    pub config: serde_json::Value,
    /// Planner labels, in configuration order.
    pub planners: Vec<String>,
    /// The seed indices covered.
    pub seeds: Vec<u64>,
    /// The sample counts at which `summary.csv` records the metrics.
    pub summary_samples: Vec<usize>,
    /// The seed index whose paths the figures draw.
    pub figure_seed: u64,
    /// `"i/n"` for a shard run, `None` for a whole run or a merge.
    pub shard: Option<String>,
    /// Shard directories joined by a merge (empty for a run).
    pub merged_from: Vec<String>,
    /// Trials run by this invocation.
    pub trials_run: usize,
    /// Trials found finished and skipped.
    pub trials_skipped: usize,
    /// Worker threads.
    pub jobs: usize,
    /// The machine.
    pub host: Host,
    /// Start of the run, UTC, RFC 3339.
    pub started_at: String,
    /// Wall-clock duration of the run (seconds).
    pub wall_time_seconds: f64,
}

impl Manifest {
    /// Pretty JSON with a trailing newline.
    ///
    /// # Errors
    /// [`ExperimentError::Json`] if a value cannot be represented (a non-finite float).
    pub fn to_json(&self, path: &Path) -> Result<Vec<u8>, ExperimentError> {
        let mut bytes =
            serde_json::to_vec_pretty(self).map_err(|source| ExperimentError::Json {
                path: path.to_path_buf(),
                source,
            })?;
        bytes.push(b'\n');
        Ok(bytes)
    }

    /// Reads a manifest file.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] or [`ExperimentError::Json`] naming the file.
    pub fn read(path: &Path) -> Result<Self, ExperimentError> {
        let bytes = std::fs::read(path).map_err(|source| ExperimentError::io(path, source))?;
        serde_json::from_slice(&bytes).map_err(|source| ExperimentError::Json {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// The machine a run happened on.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Host {
    /// Host name (`/proc/sys/kernel/hostname`, `/etc/hostname` or `$HOSTNAME`), or `unknown`.
    pub name: String,
    /// Operating system (`std::env::consts::OS`).
    pub os: String,
    /// Processor architecture (`std::env::consts::ARCH`).
    pub arch: String,
    /// Logical processors available to the process.
    pub cpus: usize,
    /// The processor model (the first `model name` of `/proc/cpuinfo`), or empty where it is
    /// not known (and in manifests written before it was recorded). Results are the same bytes
    /// on one processor model; another may differ in the last bits (its SIMD path).
    #[serde(default)]
    pub cpu_model: String,
}

impl Host {
    /// Describes the current machine.
    #[must_use]
    pub fn current() -> Self {
        let from_file = |path: &str| {
            std::fs::read_to_string(path)
                .ok()
                .map(|text| text.trim().to_owned())
                .filter(|name| !name.is_empty())
        };
        let name = from_file("/proc/sys/kernel/hostname")
            .or_else(|| from_file("/etc/hostname"))
            .or_else(|| {
                std::env::var("HOSTNAME")
                    .ok()
                    .filter(|name| !name.is_empty())
            })
            .unwrap_or_else(|| "unknown".to_owned());
        Self {
            name,
            os: std::env::consts::OS.to_owned(),
            arch: std::env::consts::ARCH.to_owned(),
            cpus: std::thread::available_parallelism().map_or(1, usize::from),
            cpu_model: cpu_model(),
        }
    }
}

/// The first `model name` of `/proc/cpuinfo`, or empty.
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|line| line.starts_with("model name"))
                .and_then(|line| line.split_once(':'))
                .map(|(_, model)| model.trim().to_owned())
        })
        .unwrap_or_default()
}

/// The source revision of `dir` and whether its working tree is dirty, asked of `git`.
///
/// Returns `("unknown", None)` when git is missing or `dir` is not in a repository.
#[must_use]
pub fn git_revision(dir: &Path) -> (String, Option<bool>) {
    let run = |args: &[&str]| {
        Command::new("git")
            .arg("-C")
            .arg(dir)
            .args(args)
            .output()
            .ok()
            .filter(|output| output.status.success())
            .map(|output| String::from_utf8_lossy(&output.stdout).into_owned())
    };
    match run(&["rev-parse", "HEAD"]) {
        Some(revision) if !revision.trim().is_empty() => {
            let dirty = run(&["status", "--porcelain"]).map(|status| !status.trim().is_empty());
            (revision.trim().to_owned(), dirty)
        }
        _ => ("unknown".to_owned(), None),
    }
}

/// The current time as whole seconds since the Unix epoch.
#[must_use]
pub fn unix_seconds_now() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |elapsed| elapsed.as_secs())
}

/// Formats seconds since the Unix epoch as an RFC 3339 UTC timestamp (`2024-01-31T12:00:00Z`).
#[must_use]
pub fn utc_timestamp(unix_seconds: u64) -> String {
    let days = unix_seconds / 86_400;
    let seconds_of_day = unix_seconds % 86_400;
    let (year, month, day) = civil_from_days(days);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        seconds_of_day / 3600,
        seconds_of_day % 3600 / 60,
        seconds_of_day % 60
    )
}

/// Days since 1970-01-01 to a proleptic Gregorian (year, month, day) (H. Hinnant's algorithm).
fn civil_from_days(days: u64) -> (u64, u64, u64) {
    let shifted = days + 719_468;
    let era = shifted / 146_097;
    let day_of_era = shifted % 146_097;
    let year_of_era =
        (day_of_era - day_of_era / 1460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let month_index = (5 * day_of_year + 2) / 153;
    let day = day_of_year - (153 * month_index + 2) / 5 + 1;
    let month = if month_index < 10 {
        month_index + 3
    } else {
        month_index - 9
    };
    let year = year_of_era + era * 400 + u64::from(month <= 2);
    (year, month, day)
}

/// 64-bit FNV-1a hash of `bytes` (a change detector, not a cryptographic hash).
#[must_use]
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xCBF2_9CE4_8422_2325, |hash, &byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01B3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_match_known_dates() {
        let table = [
            (0, "1970-01-01T00:00:00Z"),
            (951_782_400, "2000-02-29T00:00:00Z"),
            (1_700_000_000, "2023-11-14T22:13:20Z"),
            (4_107_542_399, "2100-02-28T23:59:59Z"),
            (4_107_542_400, "2100-03-01T00:00:00Z"),
        ];
        for (seconds, expected) in table {
            assert_eq!(utc_timestamp(seconds), expected, "{seconds}");
        }
    }

    #[test]
    fn fnv1a64_matches_reference_vectors() {
        // Test vectors of the FNV reference implementation.
        assert_eq!(fnv1a64(b""), 0xCBF2_9CE4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xAF63_DC4C_8601_EC8C);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_F739_67E8);
    }

    #[test]
    fn git_outside_a_repository_is_unknown() {
        let dir = std::env::temp_dir().join(format!("pmcts-sim-{}-no-git", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // The system temporary directory is not inside a repository.
        let (revision, dirty) = git_revision(&dir);
        assert_eq!((revision.as_str(), dirty), ("unknown", None));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn git_inside_this_repository_reports_a_revision_when_git_exists() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
        let (revision, dirty) = git_revision(dir);
        let git_works = Command::new("git")
            .arg("-C")
            .arg(dir)
            .args(["rev-parse", "HEAD"])
            .output()
            .is_ok_and(|output| output.status.success());
        if git_works {
            assert_eq!(revision.len(), 40, "{revision}");
            assert!(revision.chars().all(|c| c.is_ascii_hexdigit()));
            assert!(dirty.is_some());
        } else {
            assert_eq!(revision, "unknown");
        }
    }

    #[test]
    fn shard_manifests_are_named_by_index_and_count() {
        assert_eq!(shard_manifest_file(0, 4), "manifest-shard-0-of-4.json");
    }
}
