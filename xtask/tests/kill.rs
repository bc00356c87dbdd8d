//! Kill tests: `cargo xtask experiment` killed with SIGKILL at random moments (during trials,
//! checkpoint writes, the summary and figures) and rerun until it finishes gives, file for file,
//! the bytes of an uninterrupted run (the manifest aside, which records times), with no trial
//! lost or duplicated.

use std::collections::BTreeMap;
use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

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
/// a killed writer may leave (`*.tmp`, never read).
fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(current) = stack.pop() {
        for entry in fs::read_dir(&current).unwrap() {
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

/// SplitMix64: the kill moments come from a fixed seed.
fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Whether `child` exits before `deadline` (polled every 5 ms).
fn exited_before(child: &mut Child, deadline: Instant) -> bool {
    while Instant::now() < deadline {
        if child.try_wait().unwrap().is_some() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    false
}

#[test]
fn an_experiment_killed_at_random_moments_finishes_with_the_same_bytes() {
    let root = scratch("run");
    let config = root.join("killed.toml");
    fs::write(&config, CONFIG).unwrap();

    let reference_out = root.join("reference");
    let started = Instant::now();
    let status = command(&config, &reference_out).status().unwrap();
    assert!(status.success(), "the uninterrupted run failed");
    let duration = started.elapsed();
    eprintln!("uninterrupted run: {duration:?}");
    let reference = outputs(&reference_out.join("killed"));
    let trials = reference
        .keys()
        .filter(|name| name.starts_with("trials/"))
        .count();
    assert_eq!(trials, 6, "{:?}", reference.keys().collect::<Vec<_>>());
    assert!(reference.contains_key("summary.csv") && reference.contains_key("report.md"));

    let killed_out = root.join("killed");
    let mut state = 2019;
    let mut kills = 0u32;
    let mut attempts = 0;
    while kills < 8 {
        attempts += 1;
        assert!(attempts < 60, "only {kills} kills in {attempts} attempts");
        let started = Instant::now();
        let mut child = command(&config, &killed_out).spawn().unwrap();
        // Kill `k` by progress, not by the clock (machines differ): once at least
        // `[0, 1, 2, 3, 4, 5, 6, 6][k]` trial files exist (kill 7: once the summary is written),
        // plus a random delay, so that the kills land at start-up, inside trials and their
        // checkpoint writes, between trials, in the summary and in the figures.
        let uniform = (next(&mut state) >> 11) as f64 / (1u64 << 53) as f64;
        let experiment_dir = killed_out.join("killed");
        let wanted = [0, 1, 2, 3, 4, 5, 6, 6][kills as usize];
        let reached = |dir: &Path| {
            let stored = fs::read_dir(dir.join("trials")).map_or(0, |entries| {
                entries
                    .filter_map(Result::ok)
                    .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
                    .count()
            });
            stored >= wanted && (kills < 7 || dir.join("summary.csv").exists())
        };
        let progress_deadline = Instant::now() + duration * 20;
        while !reached(&experiment_dir)
            && Instant::now() < progress_deadline
            && child.try_wait().unwrap().is_none()
        {
            std::thread::sleep(Duration::from_millis(2));
        }
        let delay = if kills == 7 { 0.3 } else { 0.05 } * uniform;
        let deadline = Instant::now() + duration.mul_f64(delay);
        let finished = exited_before(&mut child, deadline);
        if !finished {
            child.kill().unwrap(); // SIGKILL
        }
        let status = child.wait().unwrap();
        if finished {
            let mut stderr = String::new();
            if let Some(mut pipe) = child.stderr.take() {
                pipe.read_to_string(&mut stderr).unwrap();
            }
            assert!(status.success(), "a rerun after a kill failed: {stderr}");
            // It finished before its kill: start afresh, so that every kill hits a live run.
            fs::remove_dir_all(&killed_out).unwrap();
        } else {
            kills += 1;
            let stored = fs::read_dir(killed_out.join("killed").join("trials"))
                .map_or(0, |entries| entries.count());
            let summary = killed_out.join("killed").join("summary.csv").exists();
            eprintln!(
                "kill {kills} after {:?}: {stored} trial files, summary written: {summary}",
                started.elapsed()
            );
        }
    }
    let output = command(&config, &killed_out).output().unwrap();
    assert!(
        output.status.success(),
        "the last rerun failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let killed = outputs(&killed_out.join("killed"));
    assert_eq!(
        killed.keys().collect::<Vec<_>>(),
        reference.keys().collect::<Vec<_>>(),
        "after {kills} kills"
    );
    for (name, bytes) in &reference {
        assert!(killed[name] == *bytes, "{name} differs after {kills} kills");
    }
}
