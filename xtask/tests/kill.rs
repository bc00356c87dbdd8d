//! Kill tests: `cargo xtask experiment` killed with SIGKILL at random moments (during trials,
//! checkpoint writes, the summary and figures) and rerun gives, file for file, the bytes of an
//! uninterrupted run (the manifest aside, which records times), with no trial lost or
//! duplicated. Every cycle is checked, whether its run was killed or finished: what a killed
//! run leaves holds only files of the reference, byte for byte, plus trial checkpoints that
//! hold the trial's first decisions; a run that finishes holds exactly the reference. A rerun
//! resumes each checkpointed trial from the checkpoint's decision count instead of starting
//! it again: the harness prints `resumed trial <stem> from decision <n>` on the first decision
//! of a resumed mission, and the test holds that line against the checkpoint it read.

use pmcts_experiment::TrialRecord;
use pmcts_sim::record::DecisionRecord;
use std::collections::BTreeMap;
use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// `checkpoint_every` is spelled out: the test checks that every checkpoint holds a multiple
/// of it.
const CONFIG: &str = r#"
[experiment]
name = "killed"
description = "A tiny synthetic experiment for the kill test."
seeds = 2
base_seed = 7
summary_every = 20
figure_seed = 0

[world]
width = 10000.0
height = 10000.0
planning_rows = 20
planning_cols = 20

[world.field]
kind = "synthetic"
n_sources = 3

[mission]
sample_budget = 240
checkpoint_every = 10

[mission.search]
iterations = 300

[[planners]]
kind = "information_mcts"

[[planners]]
kind = "ucb_mcts"

[[planners]]
kind = "pareto_mcts"
chooser = "uniform"
"#;

const SAMPLE_BUDGET: usize = 240;
const CHECKPOINT_EVERY: usize = 10;

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("kill")
        .join(name);
    if dir.exists() {
        fs::remove_dir_all(&dir).unwrap();
    }
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn command(config: &Path, out: &Path) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_xtask"));
    command
        .args([
            "experiment",
            "killed",
            "--jobs",
            "2",
            "--no-progress",
            "--config",
        ])
        .arg(config)
        .arg("--out")
        .arg(out)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    command
}

/// Every output file (relative path -> bytes), leaving out the manifest and the temporary files
/// a killed writer may leave (`*.tmp`, never read). Checkpoints are included.
fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(current) = stack.pop() {
        let Ok(entries) = fs::read_dir(&current) else {
            continue; // a run killed before it made its directory
        };
        for entry in entries {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if path.is_dir() {
                stack.push(path);
            } else if name != "manifest.json" && !name.ends_with(".tmp") {
                let relative = path
                    .strip_prefix(dir)
                    .unwrap()
                    .to_string_lossy()
                    .into_owned();
                files.insert(relative, fs::read(&path).unwrap());
            }
        }
    }
    files
}

/// A reader of the bincode `standard()` encoding that mission checkpoints use
/// (`crates/pmcts-sim/src/checkpoint.rs`): variable-length integers, little-endian floats.
struct Bincode<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Bincode<'_> {
    fn take(&mut self, count: usize) -> &[u8] {
        let taken = &self.bytes[self.at..self.at + count];
        self.at += count;
        taken
    }

    fn varint(&mut self) -> u64 {
        let little_endian = |bytes: &[u8]| {
            bytes
                .iter()
                .rev()
                .fold(0_u64, |value, byte| (value << 8) | u64::from(*byte))
        };
        match self.take(1)[0] {
            small @ 0..=250 => u64::from(small),
            251 => little_endian(self.take(2)),
            252 => little_endian(self.take(4)),
            253 => little_endian(self.take(8)),
            marker => panic!("varint marker {marker} (u128 or reserved) in a checkpoint"),
        }
    }

    fn usize(&mut self) -> usize {
        usize::try_from(self.varint()).unwrap()
    }

    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take(8).try_into().unwrap())
    }
}

/// FNV-1a, 64 bit: the checksum a checkpoint file ends with.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, byte| {
        (hash ^ u64::from(*byte)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The decision records a mission checkpoint holds. A checkpoint is a journal
/// (`crates/pmcts-sim/src/journal.rs`): a 28-byte header (`PMCTSJNL`, the format version, the
/// fingerprint, the header's checksum), then frames of a length, a bincode body and its
/// checksum; a frame torn by the kill is left out, as the mission's reader leaves it out. Each
/// body starts with four totals, the samples (three floats each) and the decision records
/// since the previous frame (`decision`, `samples`, eight floats, `early_ends`, three floats
/// each). The checksums are checked and the records must be numbered 0, 1, ..., and add up to
/// the frames' totals, so a change of the layout fails here, loudly, rather than giving a wrong
/// count.
fn checkpoint_records(name: &str, bytes: &[u8]) -> Vec<DecisionRecord> {
    if bytes.len() < 28 && b"PMCTSJNL".starts_with(&bytes[..bytes.len().min(8)]) {
        return Vec::new(); // the first write, torn by the kill
    }
    assert_eq!(&bytes[..8], b"PMCTSJNL", "{name}: no journal header");
    assert_eq!(
        fnv1a(&bytes[..20]).to_le_bytes(),
        bytes[20..28],
        "{name}: checksum mismatch in the header"
    );
    let mut records = Vec::new();
    let mut at = 28;
    while let Some(length) = bytes.get(at..at + 8) {
        let length = usize::try_from(u64::from_le_bytes(length.try_into().unwrap())).unwrap();
        let Some(stored) = bytes.get(at + 8 + length..at + 16 + length) else {
            break; // torn by the kill
        };
        let body = &bytes[at + 8..at + 8 + length];
        assert_eq!(
            fnv1a(body).to_le_bytes(),
            stored,
            "{name}: checksum mismatch in a frame"
        );
        let mut reader = Bincode { bytes: body, at: 0 };
        let totals: Vec<usize> = (0..4).map(|_| reader.usize()).collect();
        let samples = reader.usize();
        reader.take(24 * samples);
        let count = reader.usize();
        assert!(count <= 10 * SAMPLE_BUDGET, "{name}: {count} decisions?");
        for _ in 0..count {
            let record = DecisionRecord {
                decision: reader.usize(),
                samples: reader.usize(),
                rmse: reader.f64(),
                mae: reader.f64(),
                hotspot_rmse: reader.f64(),
                hotspot_mae: reader.f64(),
                hotspot_fraction: reader.f64(),
                peak_rmse: reader.f64(),
                peak_mae: reader.f64(),
                peak_fraction: reader.f64(),
                early_ends: reader.varint(),
                x: reader.f64(),
                y: reader.f64(),
                theta: reader.f64(),
            };
            assert_eq!(
                record.decision,
                records.len(),
                "{name}: records out of order"
            );
            records.push(record);
        }
        assert_eq!(
            totals[1],
            records.len(),
            "{name}: the frame's total of records"
        );
        at += 16 + length;
    }
    records
}

/// Whether two floats are the same value (NaN equal to NaN: records hold NaN between metric
/// points).
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// The uninterrupted run's outputs and, per trial stem, its decision records.
struct Reference {
    files: BTreeMap<String, Vec<u8>>,
    decisions: BTreeMap<String, Vec<DecisionRecord>>,
}

impl Reference {
    fn read(dir: &Path) -> Self {
        let files = outputs(dir);
        let decisions = files
            .iter()
            .filter_map(|(name, bytes)| {
                let stem = name.strip_prefix("trials/")?.strip_suffix(".json")?;
                let record = TrialRecord::from_json(bytes, Path::new(name)).unwrap();
                Some((stem.to_owned(), record.outcome.decisions))
            })
            .collect();
        Self { files, decisions }
    }

    /// Checks the checkpoints in `files` and returns their decision counts by trial stem: each
    /// holds a positive multiple of `checkpoint_every` decisions of an unfinished trial (or none,
    /// when the kill tore its first write), the
    /// first decisions of the reference's trial, bit for bit.
    fn checkpoints(
        &self,
        files: &BTreeMap<String, Vec<u8>>,
        when: &str,
    ) -> BTreeMap<String, usize> {
        let mut counts = BTreeMap::new();
        for (name, bytes) in files {
            let Some(stem) = name
                .strip_prefix("checkpoints/")
                .and_then(|file| file.strip_suffix(".bin"))
            else {
                continue;
            };
            let records = checkpoint_records(name, bytes);
            let count = records.len();
            if count == 0 {
                // A first checkpoint torn by the kill: no checkpoint (the trial restarts).
                continue;
            }
            assert!(
                count > 0 && count.is_multiple_of(CHECKPOINT_EVERY),
                "{when}: {name} holds {count} decisions"
            );
            let expected = self
                .decisions
                .get(stem)
                .unwrap_or_else(|| panic!("{when}: {name} of no trial of the reference"));
            assert!(count < expected.len(), "{when}: {name} of a finished trial");
            for (found, wanted) in records.iter().zip(expected) {
                let floats = |r: &DecisionRecord| {
                    [
                        r.rmse,
                        r.mae,
                        r.hotspot_rmse,
                        r.hotspot_mae,
                        r.hotspot_fraction,
                        r.x,
                        r.y,
                        r.theta,
                    ]
                };
                assert!(
                    found.samples == wanted.samples
                        && floats(found)
                            .iter()
                            .zip(floats(wanted))
                            .all(|(a, b)| same(*a, b)),
                    "{when}: {name} decision {} is {found:?}, the reference's {wanted:?}",
                    found.decision
                );
            }
            counts.insert(stem.to_owned(), count);
        }
        counts
    }

    /// Checks what a run left in `files`: if `finished`, exactly the reference; otherwise a
    /// part of it (every file present has the reference's bytes) plus checkpoints.
    fn check(&self, files: &BTreeMap<String, Vec<u8>>, finished: bool, when: &str) {
        for (name, bytes) in files {
            if name.starts_with("checkpoints/") && !finished {
                continue; // checked by `checkpoints`
            }
            let Some(wanted) = self.files.get(name) else {
                panic!("{when}: {name} is not among the reference's outputs");
            };
            assert!(bytes == wanted, "{when}: {name} differs from the reference");
        }
        if finished {
            assert_eq!(
                files.keys().collect::<Vec<_>>(),
                self.files.keys().collect::<Vec<_>>(),
                "{when}"
            );
        }
    }
}

/// The `resumed trial <stem> from decision <n>` lines of a run's standard error.
fn resumes(stderr: &str, when: &str) -> BTreeMap<String, usize> {
    let mut resumed = BTreeMap::new();
    for line in stderr.lines() {
        let Some(rest) = line.strip_prefix("resumed trial ") else {
            continue;
        };
        let (stem, decision) = rest
            .split_once(" from decision ")
            .unwrap_or_else(|| panic!("{when}: {line}"));
        let decision = decision.parse().unwrap();
        let earlier = resumed.insert(stem.to_owned(), decision);
        assert!(earlier.is_none(), "{when}: {stem} resumed twice:\n{stderr}");
    }
    resumed
}

/// Checks that a run resumed every trial it took up from its checkpoint: each resume it
/// reports is from the decision count of the checkpoint it started with (`before`), and each
/// checkpointed trial it finished, or took further (a later checkpoint in `after`), reports
/// one. Returns the number of resumes checked.
fn check_resumes(
    before: &BTreeMap<String, usize>,
    after: &BTreeMap<String, usize>,
    files: &BTreeMap<String, Vec<u8>>,
    stderr: &str,
    when: &str,
) -> usize {
    let resumed = resumes(stderr, when);
    for (stem, decision) in &resumed {
        assert_eq!(
            before.get(stem),
            Some(decision),
            "{when}: {stem} resumed from decision {decision}, its checkpoint held {:?}",
            before.get(stem)
        );
    }
    for (stem, count) in before {
        let finished = files.contains_key(&format!("trials/{stem}.json"));
        let advanced = after.get(stem).is_some_and(|later| later != count);
        if finished || advanced {
            assert_eq!(
                resumed.get(stem),
                Some(count),
                "{when}: {stem} was checkpointed at decision {count}, then finished or went on \
                 (finished: {finished}), without resuming from there (restarted?):\n{stderr}"
            );
        }
    }
    resumed.len()
}

/// SplitMix64: the kill moments come from a fixed seed.
fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Whether `child` exits before `deadline` (polled every 5 ms), or has exited already.
fn exited_before(child: &mut Child, deadline: Instant) -> bool {
    while Instant::now() < deadline {
        if child.try_wait().unwrap().is_some() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.try_wait().unwrap().is_some()
}

/// The trial files in `dir`, and whether its summary is written.
fn progress(dir: &Path) -> (usize, bool) {
    (
        count_files(&dir.join("trials"), "json"),
        dir.join("summary.csv").exists(),
    )
}

/// Files in `dir` with the extension `extension` (0 when `dir` does not exist).
fn count_files(dir: &Path, extension: &str) -> usize {
    fs::read_dir(dir).map_or(0, |entries| {
        entries
            .filter_map(Result::ok)
            .filter(|e| e.path().extension().is_some_and(|x| x == extension))
            .count()
    })
}

/// What a kill waits for: at least `trials` trial files, the summary if `summary`, and a
/// checkpoint of a running trial if `checkpoint`.
#[derive(Clone, Copy, Debug)]
struct Moment {
    trials: usize,
    summary: bool,
    checkpoint: bool,
}

/// Waits until the run in `experiment_dir` has reached `moment`, or exits, or `timeout` passes;
/// then kills it after a further `delay`, unless it exits first. Returns whether it finished,
/// and its standard error.
fn run_until(
    mut child: Child,
    experiment_dir: &Path,
    moment: Moment,
    timeout: Duration,
    delay: Duration,
) -> (bool, String) {
    let progress_deadline = Instant::now() + timeout;
    while Instant::now() < progress_deadline && child.try_wait().unwrap().is_none() {
        let (stored, written) = progress(experiment_dir);
        let checkpointed = count_files(&experiment_dir.join("checkpoints"), "bin") > 0;
        if stored >= moment.trials
            && (written || !moment.summary)
            && (checkpointed || !moment.checkpoint)
        {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let finished = exited_before(&mut child, Instant::now() + delay);
    if !finished {
        child.kill().unwrap(); // SIGKILL
    }
    let status = child.wait().unwrap();
    let mut stderr = String::new();
    if let Some(mut pipe) = child.stderr.take() {
        pipe.read_to_string(&mut stderr).unwrap();
    }
    if finished {
        assert!(status.success(), "a rerun after a kill failed: {stderr}");
    }
    (finished, stderr)
}

/// Runs the experiment without interruption into `out`; returns its outputs and duration.
fn reference_run(config: &Path, out: &Path) -> (Reference, Duration) {
    let started = Instant::now();
    let status = command(config, out).status().unwrap();
    assert!(status.success(), "the uninterrupted run failed");
    let duration = started.elapsed();
    eprintln!("uninterrupted run: {duration:?}");
    let reference = Reference::read(&out.join("killed"));
    let names = reference.files.keys().collect::<Vec<_>>();
    assert_eq!(reference.decisions.len(), 6, "{names:?}");
    assert!(
        reference.files.contains_key("summary.csv") && reference.files.contains_key("report.md"),
        "{names:?}"
    );
    assert!(
        reference
            .decisions
            .values()
            .all(|d| d.len() > CHECKPOINT_EVERY),
        "trials too short to be checkpointed"
    );
    (reference, duration)
}

/// When kill `kills` comes, by progress, not by the clock (machines differ, and so does the
/// load beside the test): once at least `[0, 1, 2, 3, 4, 5, 6, 6][kills]` trial files exist
/// (kill 7: once the summary is written), plus a random delay (a fraction `uniform` of 5%, for
/// kill 7 of 30%, of the uninterrupted run), so that the kills land at start-up, inside trials
/// and their checkpoint writes, between trials, in the summary and in the figures. Kills 1, 3
/// and 5 also wait for a checkpoint of a running trial (and then at most 1% of the run), so
/// that resumes from a checkpoint are checked however fast the trials run. After the eighth
/// kill, the run goes to its end.
fn kill_moment(kills: usize, uniform: f64, duration: Duration) -> (Moment, Duration) {
    let moment = |trials, summary, checkpoint| Moment {
        trials,
        summary,
        checkpoint,
    };
    match kills {
        1 | 3 | 5 => (moment(kills, false, true), duration.mul_f64(0.01 * uniform)),
        0..7 => (
            moment(kills, false, false),
            duration.mul_f64(0.05 * uniform),
        ),
        7 => (moment(6, true, false), duration.mul_f64(0.3 * uniform)),
        _ => (moment(usize::MAX, true, false), Duration::ZERO),
    }
}

#[test]
fn an_experiment_killed_at_random_moments_finishes_with_the_same_bytes() {
    let root = scratch("run");
    let config = root.join("killed.toml");
    fs::write(&config, CONFIG).unwrap();
    let (reference, duration) = reference_run(&config, &root.join("reference"));

    // A run that finishes is checked and kept; the next run starts in a new directory, so that
    // every kill hits a live run and no evidence is deleted.
    let mut generation = 0;
    let mut killed_out = root.join(format!("killed-{generation}"));
    let mut checkpoints = BTreeMap::new();
    let mut state = 2019;
    let (mut kills, mut finished_runs, mut resumes_checked) = (0_usize, 0, 0);
    let mut attempts = 0;
    loop {
        attempts += 1;
        assert!(attempts < 60, "only {kills} kills in {attempts} attempts");
        let started = Instant::now();
        let child = command(&config, &killed_out).spawn().unwrap();
        let experiment_dir = killed_out.join("killed");
        let uniform = (next(&mut state) >> 11) as f64 / (1u64 << 53) as f64;
        let (wanted, delay) = kill_moment(kills, uniform, duration);
        let timeout = duration * 20;
        let (finished, stderr) = run_until(child, &experiment_dir, wanted, timeout, delay);
        assert!(
            finished || kills < 8,
            "the last rerun did not finish in {timeout:?}"
        );
        let when = if finished {
            format!("run {attempts}, finished after {kills} kills")
        } else {
            format!("run {attempts}, kill {}", kills + 1)
        };
        let files = outputs(&experiment_dir);
        reference.check(&files, finished, &when);
        let after = reference.checkpoints(&files, &when);
        resumes_checked += check_resumes(&checkpoints, &after, &files, &stderr, &when);
        let (stored, summary) = progress(&experiment_dir);
        eprintln!(
            "{when} after {:?}: {stored} trial files, summary written: {summary}, checkpoints \
             {after:?}",
            started.elapsed()
        );
        if !finished {
            kills += 1;
            checkpoints = after;
            continue;
        }
        finished_runs += 1;
        if kills == 8 {
            break;
        }
        generation += 1;
        killed_out = root.join(format!("killed-{generation}"));
        checkpoints = BTreeMap::new();
    }
    eprintln!("{kills} kills, {finished_runs} runs finished, {resumes_checked} resumes checked");
    assert!(
        resumes_checked >= 2,
        "only {resumes_checked} resumed trials: the kills rarely left a checkpoint"
    );
}
