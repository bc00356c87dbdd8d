//! The sealed single-file format of a saved online planner ([`crate::online`]'s `save`), and
//! what it shares with mission checkpoints: the format version and the FNV-1a checksum.
//!
//! A mission checkpoint is a journal of frames ([`crate::journal`]): the whole mission state
//! as the frames add it up, the samples, the records and the path so far, the robot's pose,
//! the GP hyperparameters and how many samples the grid posterior was last rebuilt from, every
//! RNG state (ChaCha8 with its serde support) and the planner's own progress. The grid
//! posterior itself is not stored: it is rebuilt by replaying the same operations (a rebuild
//! from the first `model_base` samples, then one rank-one update per later sample), which gives
//! bit-identical numbers. A fingerprint of the mission's configuration, planner, seed and
//! ground truth guards against resuming a different mission.
//!
//! Format of a saved planner: `bincode::serde::encode_to_vec` with
//! `bincode::config::standard()`, behind a format version, followed by the FNV-1a (64 bit,
//! little endian) of those bytes: a truncated, damaged or altered file is an error naming it,
//! never decoded into a state. Writes go to `<file>.tmp` first and are then renamed over the
//! file, so an interrupt never leaves a torn file.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::SimError;

/// Bumped whenever the layout of [`Checkpoint`] changes (2: the checksum trailer; 3: the sparse
/// model's inducing points and their random stream; 4: the online planner's state apart from
/// the mission's progress; 5: the loiter length and how a mission ended; 6: a refit owed by a
/// deadline-bound plan; 7: the peak metrics and early-ended trajectories of each decision
/// record; 8: mission checkpoints as journals of frames, with the predictive scores at the
/// evaluation points; 9: a team robot's identity, own samples and teammates' plans).
pub(crate) const FORMAT_VERSION: u32 = 9;

/// Bytes of the checksum after the encoded checkpoint.
const CHECKSUM_BYTES: usize = 8;

/// The most bytes the decoder lets a checkpoint's length prefixes claim (1 GiB): a damaged
/// header cannot make it allocate more.
const LIMIT: usize = 1 << 30;

fn checksum(bytes: &[u8]) -> [u8; CHECKSUM_BYTES] {
    let mut hash = Fnv1a::new();
    hash.write(bytes);
    hash.finish().to_le_bytes()
}

/// A stored mission state with its guard.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Checkpoint<S> {
    /// [`FORMAT_VERSION`] at writing time.
    pub(crate) format_version: u32,
    /// Fingerprint of the mission (configuration, planner, seed, ground truth).
    pub(crate) fingerprint: u64,
    /// The state.
    pub(crate) state: S,
}

fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".tmp");
    PathBuf::from(name)
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> SimError + '_ {
    move |source| SimError::io(path, source)
}

/// Writes `checkpoint` to `path` atomically (temporary file, flush, rename).
pub(crate) fn save<S: Serialize>(path: &Path, checkpoint: &Checkpoint<S>) -> Result<(), SimError> {
    let bytes = encode(path, checkpoint)?;
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent).map_err(io_error(parent))?;
    }
    let temporary = temporary_path(path);
    {
        let mut file = fs::File::create(&temporary).map_err(io_error(&temporary))?;
        file.write_all(&bytes).map_err(io_error(&temporary))?;
        file.sync_all().map_err(io_error(&temporary))?;
    }
    fs::rename(&temporary, path).map_err(io_error(path))
}

/// The sealed bytes of `checkpoint` (its encoding and checksum); `path` names it in errors.
pub(crate) fn encode<S: Serialize>(
    path: &Path,
    checkpoint: &Checkpoint<S>,
) -> Result<Vec<u8>, SimError> {
    let bytes = bincode::serde::encode_to_vec(checkpoint, bincode::config::standard()).map_err(
        |error| SimError::Checkpoint {
            path: path.to_owned(),
            reason: format!("cannot encode: {error}"),
        },
    )?;
    Ok(seal(bytes))
}

/// What a sealed file holds, for its error messages.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FileKind {
    /// What the user can do about a bad file.
    remedy: &'static str,
    /// What a file with another fingerprint belongs to.
    other: &'static str,
}

/// A saved online planner ([`crate::online::OnlinePlanner::save`]).
pub(crate) const PLANNER: FileKind = FileKind {
    remedy: "it cannot be restored; start a new planner",
    other: "something other than a saved planner",
};

/// Decodes and checks the bytes of a sealed file of `kind`; `path` names it in errors.
pub(crate) fn decode_kind<S: for<'de> Deserialize<'de>>(
    bytes: &[u8],
    path: &Path,
    fingerprint: u64,
    kind: FileKind,
) -> Result<Checkpoint<S>, SimError> {
    let remedy = kind.remedy;
    let corrupt = |reason: String| SimError::Checkpoint {
        path: path.to_owned(),
        reason,
    };
    let version_error = |found: u32| {
        corrupt(format!(
            "format version {found} is not the supported {FORMAT_VERSION}; {remedy}"
        ))
    };
    let Some(body_len) = bytes.len().checked_sub(CHECKSUM_BYTES) else {
        return Err(corrupt(format!(
            "truncated: {} bytes, shorter than its checksum; {remedy}",
            bytes.len()
        )));
    };
    let (body, stored_sum) = bytes.split_at(body_len);
    if checksum(body) != stored_sum {
        // Name an older format plainly; anything else is damage.
        if let Ok((found, _)) =
            bincode::decode_from_slice::<u32, _>(bytes, bincode::config::standard())
            && found != FORMAT_VERSION
            && found < 16
        {
            return Err(version_error(found));
        }
        return Err(corrupt(format!(
            "checksum mismatch: the file is truncated, damaged or altered; {remedy}"
        )));
    }
    let (checkpoint, read): (Checkpoint<S>, usize) =
        bincode::serde::decode_from_slice(body, bincode::config::standard().with_limit::<LIMIT>())
            .map_err(|error| corrupt(format!("cannot decode: {error}")))?;
    if read != body.len() {
        return Err(corrupt(format!(
            "{} trailing bytes after the checkpoint",
            body.len() - read
        )));
    }
    if checkpoint.format_version != FORMAT_VERSION {
        return Err(version_error(checkpoint.format_version));
    }
    if checkpoint.fingerprint != fingerprint {
        return Err(corrupt(format!(
            "belongs to {} (fingerprint {:016x}, expected {fingerprint:016x}); {remedy}",
            kind.other, checkpoint.fingerprint
        )));
    }
    Ok(checkpoint)
}

/// Appends the checksum a checkpoint file ends with (for tests and fuzzing of the decoder).
pub(crate) fn seal(mut body: Vec<u8>) -> Vec<u8> {
    let sum = checksum(&body);
    body.extend_from_slice(&sum);
    body
}

/// Removes the checkpoint at `path` (and a stale temporary file), if present.
pub(crate) fn remove(path: &Path) -> Result<(), SimError> {
    for file in [path.to_owned(), temporary_path(path)] {
        match fs::remove_file(&file) {
            Ok(()) => {}
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => return Err(SimError::Io { path: file, source }),
        }
    }
    Ok(())
}

/// FNV-1a, 64 bit: a stable hash for fingerprints (independent of the standard library's
/// randomised hasher).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fnv1a(u64);

impl Fnv1a {
    pub(crate) fn new() -> Fnv1a {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }

    pub(crate) fn write(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.0 ^= u64::from(byte);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    pub(crate) fn finish(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A test kind of sealed file.
    const TEST: FileKind = FileKind {
        remedy: "delete it to restart the trial",
        other: "another mission",
    };

    /// The sealed file at `path` (`None` when there is none).
    fn load<S: for<'de> Deserialize<'de>>(
        path: &Path,
        fingerprint: u64,
    ) -> Result<Option<Checkpoint<S>>, SimError> {
        match fs::read(path) {
            Ok(bytes) => decode_kind(&bytes, path, fingerprint, TEST).map(Some),
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(source) => Err(SimError::io(path, source)),
        }
    }

    fn scratch_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "pmcts-sim-checkpoint-{name}-{}",
            std::process::id()
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn round_trip_and_guards() {
        let dir = scratch_dir("round-trip");
        let path = dir.join("nested").join("mission.ckpt");
        assert!(load::<Vec<f64>>(&path, 7).unwrap().is_none());
        let checkpoint = Checkpoint {
            format_version: FORMAT_VERSION,
            fingerprint: 7,
            state: vec![1.5, f64::MIN_POSITIVE, -0.0],
        };
        save(&path, &checkpoint).unwrap();
        assert!(!temporary_path(&path).exists());
        let back: Checkpoint<Vec<f64>> = load(&path, 7).unwrap().unwrap();
        assert_eq!(back, checkpoint);
        assert!(back.state[2].is_sign_negative());

        let error = load::<Vec<f64>>(&path, 8).unwrap_err().to_string();
        assert!(error.contains("another mission"), "{error}");

        fs::write(&path, b"\x01\x02garbage").unwrap();
        let error = load::<Vec<f64>>(&path, 7).unwrap_err().to_string();
        assert!(error.contains("mission.ckpt"), "{error}");

        let old = Checkpoint {
            format_version: FORMAT_VERSION + 1,
            fingerprint: 7,
            state: vec![1.0],
        };
        save(&path, &old).unwrap();
        let error = load::<Vec<f64>>(&path, 7).unwrap_err().to_string();
        assert!(error.contains("format version"), "{error}");

        remove(&path).unwrap();
        assert!(!path.exists());
        remove(&path).unwrap();
        fs::remove_dir_all(&dir).unwrap();
    }

    /// Every truncation and every single-bit flip of a checkpoint is an error naming the file,
    /// never a decoded state.
    #[test]
    fn truncated_and_flipped_checkpoints_are_rejected() {
        let dir = scratch_dir("corrupt");
        let path = dir.join("mission.bin");
        let checkpoint = Checkpoint {
            format_version: FORMAT_VERSION,
            fingerprint: 11,
            state: (0..40).map(f64::from).collect::<Vec<f64>>(),
        };
        save(&path, &checkpoint).unwrap();
        let good = fs::read(&path).unwrap();
        let check = |bytes: &[u8], what: &str| {
            fs::write(&path, bytes).unwrap();
            let error = load::<Vec<f64>>(&path, 11).expect_err(what).to_string();
            assert!(error.contains("mission.bin"), "{what}: {error}");
        };
        for cut in 0..good.len() {
            check(&good[..cut], &format!("truncated to {cut}"));
        }
        for bit in 0..good.len() * 8 {
            let mut flipped = good.clone();
            flipped[bit / 8] ^= 1 << (bit % 8);
            check(&flipped, &format!("bit {bit} flipped"));
        }
        // A checkpoint of the previous format (no checksum) is named as such.
        let old = Checkpoint {
            format_version: 1,
            fingerprint: 11,
            state: vec![1.0_f64],
        };
        let bytes = bincode::serde::encode_to_vec(&old, bincode::config::standard()).unwrap();
        fs::write(&path, &bytes).unwrap();
        let error = load::<Vec<f64>>(&path, 11).unwrap_err().to_string();
        assert!(error.contains("format version 1"), "{error}");
        fs::write(&path, &good).unwrap();
        assert_eq!(load::<Vec<f64>>(&path, 11).unwrap().unwrap(), checkpoint);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn fnv_matches_reference_values() {
        // Reference values of FNV-1a 64 (from the algorithm's specification).
        let cases: &[(&[u8], u64)] = &[
            (b"", 0xcbf2_9ce4_8422_2325),
            (b"a", 0xaf63_dc4c_8601_ec8c),
            (b"foobar", 0x8594_4171_f739_67e8),
        ];
        for (input, expected) in cases {
            let mut hash = Fnv1a::new();
            hash.write(input);
            assert_eq!(hash.finish(), *expected, "{input:?}");
        }
    }
}
