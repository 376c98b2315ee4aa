//! A small container of named byte sections, the layout of weights and checkpoint files:
//! an 8-byte magic, a section count, then per section its name and its bytes, all lengths
//! little-endian, and last the CRC-32 of everything before it (little-endian; Python's
//! `zlib.crc32`). Written by hand rather than as JSON so that megabytes of tensors and frames
//! are stored as they are.
//!
//! Files written before the checksum existed start with another magic ([`FileKind`]) and are
//! still read, unchecked, so that no run saved earlier is lost. The two magics of a kind differ
//! in two bytes, so no single damaged byte turns a checked file into an unchecked one.

use std::collections::BTreeMap;

use crate::crc32::crc32;

/// One kind of container file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileKind {
    /// What the file is, for errors ("weights", "checkpoint").
    pub name: &'static str,
    /// The magic files of this kind start with now; they end with a CRC-32.
    pub magic: &'static [u8; 8],
    /// The magic of the same kind written before checksums existed: read without a check.
    pub unchecked_magic: &'static [u8; 8],
}

/// Named sections, in name order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Container {
    sections: BTreeMap<String, Vec<u8>>,
}

/// A file that is not a container of the expected kind, or is cut short.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ContainerError(pub String);

impl core::fmt::Display for ContainerError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ContainerError {}

impl Container {
    /// An empty container.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds (or replaces) a section.
    pub fn put(&mut self, name: &str, bytes: Vec<u8>) {
        self.sections.insert(name.to_string(), bytes);
    }

    /// A section's bytes.
    pub fn get(&self, name: &str) -> Result<&[u8], ContainerError> {
        self.sections
            .get(name)
            .map(Vec::as_slice)
            .ok_or_else(|| ContainerError(format!("missing section \"{name}\"")))
    }

    /// Whether a section exists.
    pub fn has(&self, name: &str) -> bool {
        self.sections.contains_key(name)
    }

    /// The container as bytes: `kind`'s magic, the sections, the CRC-32.
    pub fn to_bytes(&self, kind: &FileKind) -> Vec<u8> {
        let mut out = kind.magic.to_vec();
        out.extend_from_slice(&(self.sections.len() as u32).to_le_bytes());
        for (name, bytes) in &self.sections {
            out.extend_from_slice(&(name.len() as u16).to_le_bytes());
            out.extend_from_slice(name.as_bytes());
            out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
            out.extend_from_slice(bytes);
        }
        let checksum = crc32(&out);
        out.extend_from_slice(&checksum.to_le_bytes());
        out
    }

    /// Reads a container of `kind`, checking its CRC-32 before anything else is read (a file
    /// with the kind's unchecked magic, from before checksums, is read as it is).
    pub fn from_bytes(bytes: &[u8], kind: &FileKind) -> Result<Self, ContainerError> {
        let magic = bytes.get(..8).ok_or_else(|| {
            ContainerError(format!("not a {} file: {} bytes", kind.name, bytes.len()))
        })?;
        let body = if magic == kind.magic {
            let split = bytes
                .len()
                .checked_sub(4)
                .filter(|&at| at >= 8)
                .ok_or_else(|| ContainerError(format!("{} file is truncated", kind.name)))?;
            let (body, stored) = bytes.split_at(split);
            let stored = u32::from_le_bytes(stored.try_into().expect("4 bytes"));
            let computed = crc32(body);
            if stored != computed {
                return Err(ContainerError(format!(
                    "{} file is damaged: its CRC-32 is {stored:#010x}, its contents give \
                     {computed:#010x} (a changed, cut or lengthened file)",
                    kind.name
                )));
            }
            body
        } else if magic == kind.unchecked_magic {
            bytes
        } else {
            return Err(ContainerError(format!(
                "not a {} file (wrong magic)",
                kind.name
            )));
        };
        let mut reader = Reader { bytes: body, at: 8 };
        let count = u32::from_le_bytes(reader.take(4)?.try_into().expect("4 bytes"));
        let mut sections = BTreeMap::new();
        for _ in 0..count {
            let name_len =
                u16::from_le_bytes(reader.take(2)?.try_into().expect("2 bytes")) as usize;
            let name = String::from_utf8(reader.take(name_len)?.to_vec())
                .map_err(|_| ContainerError("section name is not UTF-8".into()))?;
            let len = u64::from_le_bytes(reader.take(8)?.try_into().expect("8 bytes"));
            let len =
                usize::try_from(len).map_err(|_| ContainerError("section too large".into()))?;
            sections.insert(name, reader.take(len)?.to_vec());
        }
        if reader.at != body.len() {
            return Err(ContainerError(
                "trailing bytes after the last section".into(),
            ));
        }
        Ok(Self { sections })
    }

    /// The container in the layout from before checksums (`kind.unchecked_magic`, no CRC-32),
    /// for tests that files written then still load.
    #[doc(hidden)]
    pub fn to_unchecked_bytes(&self, kind: &FileKind) -> Vec<u8> {
        let mut out = self.to_bytes(kind);
        out.truncate(out.len() - 4);
        out[..8].copy_from_slice(kind.unchecked_magic);
        out
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], ContainerError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| ContainerError("file is truncated".into()))?;
        let slice = &self.bytes[self.at..end];
        self.at = end;
        Ok(slice)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KIND: FileKind = FileKind {
        name: "test",
        magic: b"TESTFIC2",
        unchecked_magic: b"TESTFIL1",
    };

    fn sample() -> Container {
        let mut c = Container::new();
        c.put("a", vec![1, 2, 3]);
        c.put("header", b"{}".to_vec());
        c
    }

    #[test]
    fn round_trips_and_rejects_damage() {
        let c = sample();
        let bytes = c.to_bytes(&KIND);
        assert_eq!(Container::from_bytes(&bytes, &KIND).unwrap(), c);
        let other = FileKind {
            magic: b"OTHERFI2",
            unchecked_magic: b"OTHERFI1",
            ..KIND
        };
        assert!(Container::from_bytes(&bytes, &other).is_err(), "wrong kind");
        assert!(
            Container::from_bytes(&bytes[..bytes.len() - 1], &KIND).is_err(),
            "truncated"
        );
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(
            Container::from_bytes(&longer, &KIND).is_err(),
            "trailing bytes"
        );
        assert!(Container::from_bytes(&bytes[..5], &KIND).is_err(), "a stub");
        assert_eq!(c.get("a").unwrap(), &[1, 2, 3]);
        assert!(c.get("b").is_err());
    }

    #[test]
    fn every_changed_byte_is_refused() {
        let bytes = sample().to_bytes(&KIND);
        for at in 0..bytes.len() {
            for flip in [0x01u8, 0x80, 0xFF] {
                let mut damaged = bytes.clone();
                damaged[at] ^= flip;
                assert!(
                    Container::from_bytes(&damaged, &KIND).is_err(),
                    "byte {at} ^ {flip:#04x} was read"
                );
            }
        }
        let error = {
            let mut damaged = bytes.clone();
            damaged[20] ^= 1;
            Container::from_bytes(&damaged, &KIND).unwrap_err().0
        };
        assert!(
            error.contains("damaged") && error.contains("CRC-32"),
            "{error}"
        );
    }

    #[test]
    fn files_from_before_checksums_still_read() {
        let c = sample();
        let old = c.to_unchecked_bytes(&KIND);
        assert_eq!(&old[..8], KIND.unchecked_magic);
        assert_eq!(old.len(), c.to_bytes(&KIND).len() - 4);
        assert_eq!(Container::from_bytes(&old, &KIND).unwrap(), c);
    }
}
