//! An append-only file of checksummed frames: what a mission checkpoint is since format 8, so
//! that a checkpoint costs what changed since the last one, not the whole mission so far.
//!
//! Layout (integers little endian):
//!
//! ```text
//! header  "PMCTSJNL" | format version: u32 | fingerprint: u64 | FNV-1a of the 20 bytes before: u64
//! frame   body length: u64 | body (bincode, `config::standard()`) | FNV-1a of the body: u64
//! frame   ...
//! ```
//!
//! A checkpoint appends one frame and syncs the file: no temporary file, no rename, one write.
//! A frame holds what the caller chooses (for a mission: the samples, records and path since the
//! previous frame, and the rest of the state whole).
//!
//! **Reading.** The header must be intact, of this format and of this mission (else an error
//! naming the file); a file that holds only the start of a header is a first write torn by a
//! crash, and no checkpoint. Frames are read in order; a frame whose length runs past the end of the
//! file, or a tail shorter than a length, is a write torn by a crash or a kill: it and anything
//! after it are ignored, and the next append overwrites them. Every complete frame must pass its
//! checksum and decode to the end of its body: damage is an error naming the file, never a
//! decoded state. A journal cut at a frame boundary is therefore an older checkpoint of the
//! same mission, from which the mission continues with the same results.

use std::fs;
use std::io::{Seek, SeekFrom, Write};
use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::SimError;
use crate::checkpoint::{FORMAT_VERSION, Fnv1a};

/// The first bytes of a journal.
const MAGIC: &[u8; 8] = b"PMCTSJNL";

/// Bytes of the header.
pub(crate) const HEADER_BYTES: usize = 28;

/// The largest frame body the reader accepts (1 GiB): a damaged length cannot make it
/// allocate more.
const LIMIT: usize = 1 << 30;

fn fnv(bytes: &[u8]) -> u64 {
    let mut hash = Fnv1a::new();
    hash.write(bytes);
    hash.finish()
}

/// The header of a journal of the mission with `fingerprint`.
fn header(fingerprint: u64) -> [u8; HEADER_BYTES] {
    let mut bytes = [0; HEADER_BYTES];
    bytes[..8].copy_from_slice(MAGIC);
    bytes[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes[12..20].copy_from_slice(&fingerprint.to_le_bytes());
    let sum = fnv(&bytes[..20]);
    bytes[20..].copy_from_slice(&sum.to_le_bytes());
    bytes
}

/// `frame` as its bytes in the journal: length, body, checksum.
pub(crate) fn encode_frame<F: Serialize>(path: &Path, frame: &F) -> Result<Vec<u8>, SimError> {
    let body =
        bincode::serde::encode_to_vec(frame, bincode::config::standard()).map_err(|error| {
            SimError::Checkpoint {
                path: path.to_owned(),
                reason: format!("cannot encode: {error}"),
            }
        })?;
    let mut bytes = Vec::with_capacity(body.len() + 16);
    bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&body);
    bytes.extend_from_slice(&fnv(&body).to_le_bytes());
    Ok(bytes)
}

/// Appends `frame` to the journal at `path`, whose first `keep` bytes are the valid ones read
/// or written before (0: a new journal of the mission with `fingerprint`, replacing any file
/// there), and syncs it. Returns the journal's new valid length.
pub(crate) fn append<F: Serialize>(
    path: &Path,
    fingerprint: u64,
    keep: u64,
    frame: &F,
) -> Result<u64, SimError> {
    let io = |source| SimError::io(path, source);
    let frame = encode_frame(path, frame)?;
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent).map_err(|source| SimError::io(parent, source))?;
    }
    let mut file = if keep == 0 {
        let mut file = fs::File::create(path).map_err(io)?;
        file.write_all(&header(fingerprint)).map_err(io)?;
        file
    } else {
        let mut file = fs::OpenOptions::new().write(true).open(path).map_err(io)?;
        // Drops a torn frame after the valid part, if any.
        file.set_len(keep).map_err(io)?;
        file.seek(SeekFrom::Start(keep)).map_err(io)?;
        file
    };
    file.write_all(&frame).map_err(io)?;
    file.sync_data().map_err(io)?;
    let start = if keep == 0 { HEADER_BYTES as u64 } else { keep };
    Ok(start + frame.len() as u64)
}

/// What [`read`] found: the complete frames in order and the journal's valid length.
pub(crate) type Frames<F> = (Vec<F>, u64);

/// Reads the journal at `path` of the mission with `fingerprint`: `Ok(None)` when there is
/// none, or when it holds no complete frame (a first write torn by a crash); an error when the
/// file is unreadable, damaged, of another format or of another mission (see the module docs).
pub(crate) fn read<F: DeserializeOwned>(
    path: &Path,
    fingerprint: u64,
) -> Result<Option<Frames<F>>, SimError> {
    let bytes = match fs::read(path) {
        Ok(bytes) => bytes,
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(SimError::io(path, source)),
    };
    let (frames, valid) = decode(&bytes, path, fingerprint)?;
    Ok((!frames.is_empty()).then_some((frames, valid)))
}

/// Decodes the bytes of a journal (see [`read`]); `path` names it in errors.
pub(crate) fn decode<F: DeserializeOwned>(
    bytes: &[u8],
    path: &Path,
    fingerprint: u64,
) -> Result<Frames<F>, SimError> {
    let remedy = "delete it to restart the trial";
    let corrupt = |reason: String| SimError::Checkpoint {
        path: path.to_owned(),
        reason: format!("{reason}; {remedy}"),
    };
    check_header(bytes, fingerprint).map_err(corrupt)?;
    let mut frames = Vec::new();
    if bytes.len() < HEADER_BYTES {
        // The start of a header: a first write torn by a crash.
        return Ok((frames, 0));
    }
    let mut at = HEADER_BYTES;
    while let Some(length) = bytes.get(at..at + 8) {
        let length = u64::from_le_bytes(length.try_into().expect("8 bytes"));
        let Some(end) = usize::try_from(length)
            .ok()
            .filter(|&length| length <= LIMIT)
            .and_then(|length| (at + 8).checked_add(length))
        else {
            return Err(corrupt(format!("frame at byte {at} claims {length} bytes")));
        };
        let Some(stored) = bytes.get(end..end + 8) else {
            break; // a torn last frame
        };
        let body = &bytes[at + 8..end];
        if fnv(body).to_le_bytes() != stored {
            return Err(corrupt(format!(
                "checksum mismatch in the frame at byte {at}: the file is damaged or altered"
            )));
        }
        let (frame, read): (F, usize) = bincode::serde::decode_from_slice(
            body,
            bincode::config::standard().with_limit::<LIMIT>(),
        )
        .map_err(|error| corrupt(format!("cannot decode the frame at byte {at}: {error}")))?;
        if read != body.len() {
            return Err(corrupt(format!(
                "{} trailing bytes in the frame at byte {at}",
                body.len() - read
            )));
        }
        frames.push(frame);
        at = end + 8;
    }
    Ok((frames, at as u64))
}

/// Why the header of `bytes` is not that of a journal of this format for `fingerprint`.
fn check_header(bytes: &[u8], fingerprint: u64) -> Result<(), String> {
    let magic = &bytes[..bytes.len().min(MAGIC.len())];
    if magic != &MAGIC[..magic.len()] {
        // A checkpoint of formats 1 to 7 starts with its version, a small varint.
        return Err(match bytes.first() {
            Some(&version @ 1..=7) => {
                format!("format version {version} is not the supported {FORMAT_VERSION}")
            }
            _ => "not a mission checkpoint (no journal header)".to_owned(),
        });
    }
    let Some(head) = bytes.get(..HEADER_BYTES) else {
        return Ok(()); // the start of a header
    };
    if fnv(&head[..20]).to_le_bytes() != head[20..] {
        return Err("checksum mismatch in the header: the file is damaged or altered".to_owned());
    }
    let version = u32::from_le_bytes(head[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(format!(
            "format version {version} is not the supported {FORMAT_VERSION}"
        ));
    }
    let found = u64::from_le_bytes(head[12..20].try_into().expect("8 bytes"));
    if found != fingerprint {
        return Err(format!(
            "belongs to another mission (fingerprint {found:016x}, expected {fingerprint:016x})"
        ));
    }
    Ok(())
}

/// A valid journal of the mission with `fingerprint` whose only frame has the body `body` (for
/// fuzzing the frame decoder behind the checksums).
pub(crate) fn sealed_journal(fingerprint: u64, body: &[u8]) -> Vec<u8> {
    let mut bytes = header(fingerprint).to_vec();
    bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
    bytes.extend_from_slice(body);
    bytes.extend_from_slice(&fnv(body).to_le_bytes());
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("pmcts-journal-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir.join("mission.bin")
    }

    fn frames(path: &Path) -> (Vec<Vec<f64>>, u64) {
        read::<Vec<f64>>(path, 11).unwrap().unwrap()
    }

    #[test]
    fn frames_append_and_read_back_in_order() {
        let path = scratch("append");
        assert!(read::<Vec<f64>>(&path, 11).unwrap().is_none());
        let first = append(&path, 11, 0, &vec![1.0, -0.0]).unwrap();
        let second = append(&path, 11, first, &vec![f64::NAN]).unwrap();
        assert_eq!(fs::metadata(&path).unwrap().len(), second);
        let (read_back, valid) = frames(&path);
        assert_eq!(valid, second);
        assert_eq!(read_back[0], [1.0, -0.0]);
        assert!(read_back[0][1].is_sign_negative() && read_back[1][0].is_nan());
        // Another mission's journal, and a new journal replacing an old one.
        let error = read::<Vec<f64>>(&path, 12).unwrap_err().to_string();
        assert!(
            error.contains("another mission") && error.contains("mission.bin"),
            "{error}"
        );
        append(&path, 11, 0, &vec![5.0]).unwrap();
        assert_eq!(frames(&path).0, [vec![5.0]]);
    }

    /// Cut anywhere, a journal is its longest complete prefix of frames (none: no checkpoint),
    /// and the next append replaces the torn tail; a flipped bit is an error or, in the last
    /// frame's length, a torn tail: never a different state.
    #[test]
    fn a_torn_tail_is_dropped_and_damage_is_an_error() {
        let path = scratch("torn");
        let mut valid = 0;
        let mut ends = Vec::new();
        for frame in 0..3 {
            valid = append(&path, 11, valid, &vec![f64::from(frame); 4]).unwrap();
            ends.push(valid);
        }
        let good = fs::read(&path).unwrap();
        for cut in 0..good.len() {
            fs::write(&path, &good[..cut]).unwrap();
            let complete = ends.iter().filter(|&&end| end as usize <= cut).count();
            match read::<Vec<f64>>(&path, 11) {
                Ok(None) => assert_eq!(complete, 0, "cut {cut}"),
                Ok(Some((read_back, at))) => {
                    assert_eq!(read_back.len(), complete, "cut {cut}");
                    assert_eq!(at, ends[complete - 1], "cut {cut}");
                }
                Err(error) => panic!("cut {cut}: {error}"),
            }
        }
        // The next append overwrites a torn tail.
        fs::write(&path, &good[..good.len() - 3]).unwrap();
        let (_, at) = frames(&path);
        let end = append(&path, 11, at, &vec![9.0]).unwrap();
        assert_eq!(fs::metadata(&path).unwrap().len(), end);
        assert_eq!(frames(&path).0.last().unwrap(), &[9.0]);
        let starts: Vec<usize> = std::iter::once(HEADER_BYTES)
            .chain(ends.iter().map(|&end| end as usize))
            .take(3)
            .collect();
        let expected: Vec<Vec<f64>> = (0..3).map(|frame| vec![f64::from(frame); 4]).collect();
        for bit in 0..good.len() * 8 {
            let mut flipped = good.clone();
            flipped[bit / 8] ^= 1 << (bit % 8);
            fs::write(&path, &flipped).unwrap();
            let read_back = match read::<Vec<f64>>(&path, 11) {
                Err(error) => {
                    assert!(error.to_string().contains("mission.bin"));
                    continue;
                }
                Ok(found) => found.map_or_else(Vec::new, |(frames, _)| frames),
            };
            // Only a length made to run past the end reads as a torn tail: what is left is
            // the frames before it, an older checkpoint, never a different state.
            let frame = starts.iter().rposition(|&start| start * 8 <= bit).unwrap();
            assert!(
                bit < (starts[frame] + 8) * 8,
                "bit {bit} flipped gave a state"
            );
            assert_eq!(read_back, expected[..frame], "bit {bit}");
        }
        // A checkpoint of the previous formats is named as such.
        fs::write(&path, [7u8, 3, 0, 0]).unwrap();
        let error = read::<Vec<f64>>(&path, 11).unwrap_err().to_string();
        assert!(error.contains("format version 7"), "{error}");
    }
}
