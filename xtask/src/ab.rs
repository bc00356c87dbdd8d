//! `cargo xtask ab`: times one case of work as built from a base revision and from the working
//! tree, alternately in one process, and says whether their results are the same.
//!
//! Two benchmark runs one after the other compare badly on a machine whose speed drifts (a
//! virtual machine's did by a third within minutes, `docs/performance.md`). Here both versions
//! are linked into one driver: the base revision is checked out into `target/ab/base` (a git
//! worktree) with its crates' versions renamed so that cargo can link them beside the working
//! tree's, the driver (`xtask/templates/ab-driver.rs.in`) is built in the release profile into
//! `target/ab/target`, and it times the two sides in bursts of about 10 ms, alternately, and
//! reports the median of the pairs' ratios: a drift that lasts seconds falls on both sides of a
//! pair alike.

use anyhow::{Context, Result, bail};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The arguments of `cargo xtask ab`.
#[derive(Debug, clap::Args)]
pub(crate) struct AbArgs {
    /// The revision to compare the working tree against (any git revision: a commit, a branch,
    /// `HEAD~3`). The same revision as the working tree's measures the noise of the comparison.
    #[arg(long, default_value = "HEAD")]
    base: String,
    /// What to time.
    #[arg(long, value_enum, default_value_t = Case::CoreClosed)]
    case: Case,
    /// With `--case core-closed`, time the base revision's open loop instead of its closed
    /// loop (for a revision from before `Search::closed_loop`; the results then differ only if
    /// the two loops' do).
    #[arg(long)]
    base_open_loop: bool,
    /// Pairs of bursts timed (after 10 pairs of warm-up).
    #[arg(long, default_value_t = 200)]
    pairs: usize,
}

/// The cases the driver can time, one unit of work each.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Case {
    /// The core search's closed loop on the fixed-map hotspot problem, 1000 iterations (the
    /// `search_fixed_map_hotspot/1000_iterations_closed` benchmark; the base revision needs
    /// `Search::closed_loop`).
    CoreClosed,
    /// The core search's open loop on the same problem (`.../1000_iterations`).
    CoreOpen,
    /// The informative decision: Pareto MCTS, the default 20-sample horizon, 1000 iterations,
    /// 1000 samples in the GP (`limits/informative_decision`).
    Decision,
}

impl Case {
    /// The case's name in the report.
    fn name(self) -> &'static str {
        match self {
            Case::CoreClosed => "core-closed",
            Case::CoreOpen => "core-open",
            Case::Decision => "decision",
        }
    }

    /// The driver's two sides of the case: invocations of its `core!` or `decision!` macro;
    /// with `base_open_loop`, the base side of `CoreClosed` runs the open loop.
    fn sides(self, base_open_loop: bool) -> String {
        ["base", "new"]
            .iter()
            .map(|side| match self {
                Case::CoreClosed | Case::CoreOpen => {
                    let open = self == Case::CoreOpen || (base_open_loop && *side == "base");
                    let constructor = if open { "new" } else { "closed_loop" };
                    format!("core!({side}, {side}_benches, {side}_core, {constructor});\n")
                }
                Case::Decision => {
                    format!("decision!({side}, {side}_benches, {side}_sim, {side}_motion);\n")
                }
            })
            .collect()
    }
}

/// The marker of the driver's source after which the case's sides are written.
const SIDES: &str = "// SIDES: the two sides of the case, written here by `cargo xtask ab`.\n";

/// The driver's source for `case` (see [`Case::sides`]).
fn driver_source(case: Case, base_open_loop: bool) -> String {
    DRIVER.replacen(SIDES, &format!("{SIDES}{}", case.sides(base_open_loop)), 1)
}

/// The driver's source.
const DRIVER: &str = include_str!("../templates/ab-driver.rs.in");

pub(crate) fn run(root: &Path, args: &AbArgs) -> Result<()> {
    if args.pairs == 0 {
        bail!("--pairs must be at least 1");
    }
    if args.base_open_loop && args.case != Case::CoreClosed {
        bail!("--base-open-loop is for --case core-closed");
    }
    let commit = git(
        root,
        &[
            "rev-parse",
            "--verify",
            &format!("{}^{{commit}}", args.base),
        ],
    )
    .with_context(|| format!("{} is not a revision of this repository", args.base))?;
    let base_label = git(root, &["rev-parse", "--short", &commit])?;
    let new_label = format!(
        "working tree ({})",
        git(root, &["describe", "--always", "--dirty"])?
    );
    let ab = root.join("target/ab");
    let base = ab.join("base");
    check_out(root, &base, &commit)?;
    let manifest = base.join("Cargo.toml");
    let text = fs::read_to_string(&manifest)
        .with_context(|| format!("could not read {}", manifest.display()))?;
    fs::write(&manifest, versioned_for_base(&text)?)?;
    let binary = build_driver(root, &ab, args)?;
    let case = match (args.case, args.base_open_loop) {
        (Case::CoreClosed, true) => "core-closed (the base side's open loop)",
        (case, _) => case.name(),
    };
    let driver_args = [
        case.to_owned(),
        args.pairs.to_string(),
        base_label,
        new_label,
    ];
    let quoted: Vec<String> = driver_args.iter().map(|a| format!("'{a}'")).collect();
    println!("{} {}", binary.display(), quoted.join(" "));
    let status = Command::new(&binary)
        .args(&driver_args)
        .status()
        .with_context(|| format!("could not start {}", binary.display()))?;
    if !status.success() {
        bail!("the driver failed ({status})");
    }
    Ok(())
}

/// Writes the driver of `args`' case into `ab/driver`, against the base revision checked out
/// in `ab/base` and the working tree `root`, and builds it into `ab/target`; its binary.
fn build_driver(root: &Path, ab: &Path, args: &AbArgs) -> Result<PathBuf> {
    let driver = ab.join("driver");
    fs::create_dir_all(driver.join("src"))?;
    let root_manifest = fs::read_to_string(root.join("Cargo.toml"))?;
    fs::write(
        driver.join("Cargo.toml"),
        driver_manifest(&root_manifest, root, &ab.join("base"))?,
    )?;
    fs::write(
        driver.join("src/main.rs"),
        driver_source(args.case, args.base_open_loop),
    )?;
    // The working tree's versions of every other crate, so that both sides build with them.
    fs::copy(root.join("Cargo.lock"), driver.join("Cargo.lock"))?;
    let target = ab.join("target");
    let status = Command::new(crate::ci::cargo())
        .args(["build", "--release", "--quiet", "--manifest-path"])
        .arg(driver.join("Cargo.toml"))
        .env("CARGO_TARGET_DIR", &target)
        .status()
        .context("could not start cargo build")?;
    if !status.success() {
        bail!(
            "the driver did not build ({status}); a base revision from before an API the \
             driver uses cannot be compared (`Search::closed_loop` for the closed loop)"
        );
    }
    Ok(target.join("release/pmcts-ab"))
}

/// Makes `dir` a detached worktree of `commit`, replacing whatever was there.
fn check_out(root: &Path, dir: &Path, commit: &str) -> Result<()> {
    if dir.exists() {
        let path = dir.to_string_lossy();
        // A worktree of an earlier run; a plain directory if git has forgotten it.
        let _ = git(root, &["worktree", "remove", "--force", &path]);
        if dir.exists() {
            fs::remove_dir_all(dir)?;
        }
    }
    git(root, &["worktree", "prune"])?;
    git(
        root,
        &[
            "worktree",
            "add",
            "--quiet",
            "--detach",
            &dir.to_string_lossy(),
            commit,
        ],
    )?;
    Ok(())
}

/// Runs git in `root`; its standard output, trimmed.
fn git(root: &Path, args: &[&str]) -> Result<String> {
    let output = Command::new("git")
        .args(args)
        .current_dir(root)
        .output()
        .context("could not start git")?;
    if !output.status.success() {
        bail!(
            "git {} failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    Ok(String::from_utf8(output.stdout)?.trim().to_owned())
}

/// The workspace manifest `manifest` with the version of its crates, `X` (that of
/// `[workspace.package]`), renamed to `X-base` wherever it is declared: in `[workspace.package]`
/// and in the `pmcts-*` entries of `[workspace.dependencies]`. Cargo links two packages of one
/// name only when their versions differ.
fn versioned_for_base(manifest: &str) -> Result<String> {
    let mut section = "";
    let mut version = None;
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            section = line;
        } else if section == "[workspace.package]"
            && let Some(value) = line.strip_prefix("version = ")
        {
            version = Some(value.trim_matches('"').to_owned());
        }
    }
    let Some(version) = version else {
        bail!("the base revision's Cargo.toml has no [workspace.package] version");
    };
    let (old, new) = (
        format!("version = \"{version}\""),
        format!("version = \"{version}-base\""),
    );
    let mut section = "";
    let mut out = String::with_capacity(manifest.len() + 64);
    for line in manifest.lines() {
        let trimmed = line.trim();
        if trimmed.starts_with('[') {
            section = trimmed;
        }
        let ours = (section == "[workspace.package]" && trimmed.starts_with("version = "))
            || (section == "[workspace.dependencies]" && trimmed.starts_with("pmcts-"));
        if ours {
            out.push_str(&line.replace(&old, &new));
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    Ok(out)
}

/// The driver's manifest: the crates it uses from both trees (`base_*` from `base`, `new_*`
/// from `root`), the random generators as the workspace declares them (`root_manifest`), and
/// the workspace's release profile.
fn driver_manifest(root_manifest: &str, root: &Path, base: &Path) -> Result<String> {
    let dependency = |name: &str| -> Result<&str> {
        root_manifest
            .lines()
            .find(|line| line.starts_with(&format!("{name} = ")))
            .with_context(|| format!("the workspace's Cargo.toml does not declare {name}"))
    };
    let mut text = String::from(
        "# Written by `cargo xtask ab` (xtask/src/ab.rs).\n\
         [package]\nname = \"pmcts-ab\"\nversion = \"0.0.0\"\nedition = \"2024\"\npublish = false\n\n\
         # Not a member of the project's workspace.\n[workspace]\n\n[dependencies]\n",
    );
    let std = ", features = [\"std\"]";
    let crates: [(&str, &str, &str, &str); 4] = [
        ("benches", "pmcts-benches", "benches", ""),
        ("core", "pmcts-core", "crates/pmcts-core", std),
        ("sim", "pmcts-sim", "crates/pmcts-sim", ""),
        ("motion", "pmcts-motion", "crates/pmcts-motion", std),
    ];
    for (side, tree) in [("base", base), ("new", root)] {
        let tree = toml_path(tree);
        for (alias, package, path, features) in crates {
            text.push_str(&format!(
                "{side}_{alias} = {{ package = \"{package}\", path = \"{tree}/{path}\"{features} }}\n"
            ));
        }
    }
    // The digest of the results, the one the test suites use.
    let support = toml_path(&root.join("crates/pmcts-test-support"));
    text.push_str(&format!(
        "pmcts-test-support = {{ path = \"{support}\" }}\n"
    ));
    for name in ["rand_chacha", "rand_core"] {
        text.push_str(dependency(name)?);
        text.push('\n');
    }
    text.push_str("\n[profile.release]\ndebug = \"line-tables-only\"\n");
    Ok(text)
}

/// `path` for a TOML basic string.
fn toml_path(path: &Path) -> String {
    path.to_string_lossy()
        .replace('\\', "\\\\")
        .replace('"', "\\\"")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn workspace_manifest() -> String {
        fs::read_to_string(crate::project_root().join("Cargo.toml")).unwrap()
    }

    #[test]
    fn the_base_manifest_renames_our_crates_versions_and_no_others() {
        let manifest = workspace_manifest();
        let renamed = versioned_for_base(&manifest).unwrap();
        let changed: Vec<(&str, &str)> = manifest
            .lines()
            .zip(renamed.lines())
            .filter(|(a, b)| a != b)
            .collect();
        assert_eq!(manifest.lines().count(), renamed.lines().count());
        // The package version and every pmcts-* dependency that states a version.
        let stated = manifest
            .lines()
            .filter(|l| l.starts_with("pmcts-") && l.contains("version = "))
            .count();
        assert_eq!(changed.len(), 1 + stated, "{changed:#?}");
        for (before, after) in changed {
            assert!(before.starts_with("version = ") || before.starts_with("pmcts-"));
            assert!(after.contains("-base\""), "{after}");
        }
        // A third-party crate whose version happened to be the workspace's would keep it.
        let odd = "[workspace.package]\nversion = \"0.9.0\"\n[workspace.dependencies]\n\
                   pmcts-core = { path = \"c\", version = \"0.9.0\" }\nrand = { version = \"0.9.0\" }\n";
        let renamed = versioned_for_base(odd).unwrap();
        assert!(renamed.contains("pmcts-core = { path = \"c\", version = \"0.9.0-base\" }"));
        assert!(renamed.contains("rand = { version = \"0.9.0\" }"));
    }

    #[test]
    fn bad_arguments_are_refused_before_anything_is_checked_out_or_built() {
        let root = crate::project_root();
        let args = |base: &str, case, base_open_loop, pairs| AbArgs {
            base: base.to_owned(),
            case,
            base_open_loop,
            pairs,
        };
        let cases = [
            (
                args("HEAD", Case::CoreClosed, false, 0),
                "--pairs must be at least 1",
            ),
            (
                args("HEAD", Case::Decision, true, 10),
                "--base-open-loop is for --case core-closed",
            ),
            (
                args("no-such-revision-of-pmcts", Case::CoreClosed, false, 10),
                "no-such-revision-of-pmcts is not a revision of this repository",
            ),
        ];
        for (args, expected) in cases {
            let error = run(&root, &args).unwrap_err();
            assert!(format!("{error:#}").contains(expected), "{error:#}");
        }
    }

    #[test]
    fn a_manifest_without_a_workspace_version_is_refused() {
        let error = versioned_for_base("[workspace]\nmembers = []\n").unwrap_err();
        assert!(error.to_string().contains("no [workspace.package] version"));
    }

    #[test]
    fn the_driver_links_both_sides_of_each_crate_and_the_workspaces_generators() {
        let root = crate::project_root();
        let base = root.join("target/ab/base");
        let text = driver_manifest(&workspace_manifest(), &root, &base).unwrap();
        for alias in ["benches", "core", "sim", "motion"] {
            for (side, tree) in [("base", &base), ("new", &root)] {
                let line = text
                    .lines()
                    .find(|l| l.starts_with(&format!("{side}_{alias} = ")))
                    .unwrap_or_else(|| panic!("{side}_{alias} missing:\n{text}"));
                assert!(line.contains(&toml_path(tree)), "{line}");
            }
        }
        assert!(text.contains("\nrand_chacha = ") && text.contains("\nrand_core = "));
        assert!(text.contains("\npmcts-test-support = { path = "));
        assert!(
            text.contains("\n[workspace]\n"),
            "kept out of the project's workspace"
        );
        let error = driver_manifest("[workspace]\n", &root, &base).unwrap_err();
        assert!(error.to_string().contains("rand_chacha"));
    }

    #[test]
    fn the_driver_gets_both_sides_of_every_case() {
        use clap::ValueEnum;
        assert_eq!(DRIVER.matches(SIDES).count(), 1, "one marker");
        let cases = Case::value_variants().iter().map(|&c| (c, false));
        for (case, base_open_loop) in cases.chain([(Case::CoreClosed, true)]) {
            let source = driver_source(case, base_open_loop);
            let sides: Vec<&str> = source
                .lines()
                .skip_while(|l| *l != SIDES.trim_end())
                .skip(1)
                .take(2)
                .collect();
            assert_eq!(sides.len(), 2);
            assert!(sides[0].contains("(base, base_") && sides[1].contains("(new, new_"));
            let macro_name = sides[0].split('!').next().unwrap();
            assert!(
                source.contains(&format!("macro_rules! {macro_name} {{")),
                "{macro_name}"
            );
            let loops: Vec<bool> = sides.iter().map(|s| s.ends_with(", new);")).collect();
            let expected = match case {
                Case::CoreClosed => vec![base_open_loop, false],
                Case::CoreOpen => vec![true, true],
                Case::Decision => vec![false, false],
            };
            assert_eq!(loops, expected, "{sides:?}");
        }
    }
}
