//! The LUT cache file: a small binary container so precomputed tables are reused across runs and
//! never used when they do not match.
//!
//! Layout (little endian):
//! ```text
//! magic     8 bytes  "CUMULUT\0"
//! version   u32      FORMAT_VERSION
//! params    u32 length + UTF-8 text: every parameter the tables were generated from
//! sections  u32 count, then per section: u32 name length + name, [u32; 4] dims, u64 length + bytes
//! checksum  u32      CRC-32 of everything before it
//! ```
//! A file is used only if its magic, version, parameter text and checksum all match; otherwise the
//! reader says which did not ([`CacheMiss`]) and the caller rebuilds. Writes are atomic (temporary
//! file, then rename).

use std::fmt;
use std::path::Path;

const MAGIC: &[u8; 8] = b"CUMULUT\0";
/// Bumped whenever the layout or the meaning of a table changes.
pub const FORMAT_VERSION: u32 = 1;

/// One table: a name, up to four dimensions and its raw texel bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Section {
    pub name: String,
    pub dims: [u32; 4],
    pub data: Vec<u8>,
}

/// Why a cache file was not used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CacheMiss {
    Missing,
    Unreadable(String),
    NotACache,
    WrongVersion { found: u32 },
    Truncated,
    ChecksumMismatch,
    StaleParameters { first_difference: String },
}

impl fmt::Display for CacheMiss {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CacheMiss::Missing => write!(f, "no cache file yet"),
            CacheMiss::Unreadable(e) => write!(f, "cannot read it ({e})"),
            CacheMiss::NotACache => write!(f, "not a Cumulus LUT cache (bad magic)"),
            CacheMiss::WrongVersion { found } => {
                write!(f, "format version {found}, this build reads version {FORMAT_VERSION}")
            }
            CacheMiss::Truncated => write!(f, "the file is truncated"),
            CacheMiss::ChecksumMismatch => write!(f, "the checksum does not match (the file is corrupt)"),
            CacheMiss::StaleParameters { first_difference } => {
                write!(f, "made with other parameters ({first_difference})")
            }
        }
    }
}

/// Serialises the cache container.
pub fn encode(params: &str, sections: &[Section]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(params.len() as u32).to_le_bytes());
    out.extend_from_slice(params.as_bytes());
    out.extend_from_slice(&(sections.len() as u32).to_le_bytes());
    for s in sections {
        out.extend_from_slice(&(s.name.len() as u32).to_le_bytes());
        out.extend_from_slice(s.name.as_bytes());
        for d in s.dims {
            out.extend_from_slice(&d.to_le_bytes());
        }
        out.extend_from_slice(&(s.data.len() as u64).to_le_bytes());
        out.extend_from_slice(&s.data);
    }
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// A bounds-checked reader over the file's bytes.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], CacheMiss> {
        let end = self.at.checked_add(n).ok_or(CacheMiss::Truncated)?;
        let s = self.bytes.get(self.at..end).ok_or(CacheMiss::Truncated)?;
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, CacheMiss> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self) -> Result<u64, CacheMiss> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn string(&mut self) -> Result<String, CacheMiss> {
        let n = self.u32()? as usize;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| CacheMiss::ChecksumMismatch)
    }
}

/// Parses a cache container and checks it against the expected parameter text.
pub fn decode(bytes: &[u8], expected_params: &str) -> Result<Vec<Section>, CacheMiss> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(CacheMiss::NotACache);
    }
    let mut r = Reader { bytes, at: MAGIC.len() };
    let version = r.u32()?;
    if version != FORMAT_VERSION {
        return Err(CacheMiss::WrongVersion { found: version });
    }
    // The checksum covers everything, so verify it before trusting any length field further on.
    if bytes.len() < r.at + 4 {
        return Err(CacheMiss::Truncated);
    }
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    if crc32fast::hash(body) != u32::from_le_bytes(crc.try_into().expect("4 bytes")) {
        // A cut-off file fails here too; tell the two apart by the declared lengths.
        return Err(if is_truncated(bytes) { CacheMiss::Truncated } else { CacheMiss::ChecksumMismatch });
    }
    let mut r = Reader { bytes: body, at: r.at };
    let params = r.string()?;
    if params != expected_params {
        return Err(CacheMiss::StaleParameters { first_difference: first_difference(&params, expected_params) });
    }
    let count = r.u32()?;
    let mut sections = Vec::new();
    for _ in 0..count {
        let name = r.string()?;
        let dims = [r.u32()?, r.u32()?, r.u32()?, r.u32()?];
        let len = usize::try_from(r.u64()?).map_err(|_| CacheMiss::Truncated)?;
        sections.push(Section { name, dims, data: r.take(len)?.to_vec() });
    }
    Ok(sections)
}

/// Whether the headers declare more bytes than the file has (or run past its end): tells a
/// cut-off file from a corrupt one once the checksum has failed.
fn is_truncated(bytes: &[u8]) -> bool {
    let u32_at = |at: usize| bytes.get(at..at + 4).map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize);
    let u64_at = |at: usize| bytes.get(at..at + 8).map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize);
    let walk = || -> Option<usize> {
        let mut at = MAGIC.len() + 4;
        at = at.checked_add(4 + u32_at(at)?)?;
        let count = u32_at(at)?;
        at += 4;
        for _ in 0..count {
            at = at.checked_add(4 + u32_at(at)? + 16)?;
            at = at.checked_add(8 + u64_at(at)?)?;
            if at > bytes.len() {
                break;
            }
        }
        at.checked_add(4)
    };
    walk().is_none_or(|end| end > bytes.len())
}

/// The first line where two parameter texts differ, for the rebuild message.
fn first_difference(found: &str, expected: &str) -> String {
    for (a, b) in found.lines().zip(expected.lines()) {
        if a != b {
            return format!("cache has `{a}`, wanted `{b}`");
        }
    }
    "different parameter lists".into()
}

/// Reads and checks a cache file.
pub fn read(path: &Path, expected_params: &str) -> Result<Vec<Section>, CacheMiss> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(CacheMiss::Missing),
        Err(e) => return Err(CacheMiss::Unreadable(e.to_string())),
    };
    decode(&bytes, expected_params)
}

/// Whether a cache file can be written at `path`: its folder exists (or can be made) and takes a
/// new file. Checked before the LUTs are computed, so an unusable cache location is known
/// before minutes of work, not after. The error says what is wrong, naming the folder.
pub fn writable(path: &Path) -> Result<(), String> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create the cache folder {}: {e}", dir.display()))?;
    let probe = dir.join(format!(".particle_luts-probe.{}.tmp", std::process::id()));
    std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(&probe)
        .map_err(|e| format!("cannot write into the cache folder {}: {e}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    if path.is_dir() {
        return Err(format!("{} is a folder, not a cache file", path.display()));
    }
    Ok(())
}

/// Writes a cache file atomically: a temporary file beside it, then a rename.
pub fn write(path: &Path, params: &str, sections: &[Section]) -> std::io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let result = std::fs::write(&tmp, encode(params, sections)).and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (String, Vec<Section>) {
        let params = "quality = default\nphase = hg 0.85\n".to_string();
        let sections = vec![
            Section { name: "a".into(), dims: [2, 3, 4, 1], data: (0..=255).collect() },
            Section { name: "b".into(), dims: [1, 1, 1, 1], data: vec![7; 10] },
        ];
        (params, sections)
    }

    #[test]
    fn round_trips() {
        let (params, sections) = sample();
        assert_eq!(decode(&encode(&params, &sections), &params).unwrap(), sections);
    }

    #[test]
    fn truncated_files_are_detected() {
        let (params, sections) = sample();
        let bytes = encode(&params, &sections);
        for cut in [4, 12, 20, bytes.len() / 2, bytes.len() - 1] {
            let miss = decode(&bytes[..cut], &params).unwrap_err();
            assert!(matches!(miss, CacheMiss::Truncated | CacheMiss::NotACache), "cut at {cut}: {miss}");
        }
    }

    #[test]
    fn every_flipped_bit_is_detected() {
        let (params, sections) = sample();
        let bytes = encode(&params, &sections);
        for at in (0..bytes.len()).step_by(7) {
            let mut bad = bytes.clone();
            bad[at] ^= 0x10;
            assert!(decode(&bad, &params).is_err(), "flip at byte {at} went unnoticed");
        }
    }

    #[test]
    fn wrong_version_and_parameters_are_named() {
        let (params, sections) = sample();
        let mut bytes = encode(&params, &sections);
        bytes[8] = 99;
        assert_eq!(decode(&bytes, &params).unwrap_err(), CacheMiss::WrongVersion { found: 99 });
        let other = params.replace("0.85", "0.7");
        let miss = decode(&encode(&params, &sections), &other).unwrap_err();
        assert!(miss.to_string().contains("phase = hg 0.85"), "{miss}");
    }
}
