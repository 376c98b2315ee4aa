//! A small container of named byte sections, the layout of weights and checkpoint files:
//! an 8-byte magic, a section count, then per section its name and its bytes, all lengths
//! little-endian. Written by hand rather than as JSON so that megabytes of tensors and frames
//! are stored as they are.

use std::collections::BTreeMap;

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

    /// The container as bytes, starting with `magic`.
    pub fn to_bytes(&self, magic: &[u8; 8]) -> Vec<u8> {
        let mut out = magic.to_vec();
        out.extend_from_slice(&(self.sections.len() as u32).to_le_bytes());
        for (name, bytes) in &self.sections {
            out.extend_from_slice(&(name.len() as u16).to_le_bytes());
            out.extend_from_slice(name.as_bytes());
            out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
            out.extend_from_slice(bytes);
        }
        out
    }

    /// Reads a container that must start with `magic`.
    pub fn from_bytes(bytes: &[u8], magic: &[u8; 8]) -> Result<Self, ContainerError> {
        let mut reader = Reader { bytes, at: 0 };
        if reader.take(8)? != magic {
            return Err(ContainerError(format!(
                "not a {} file (wrong magic)",
                String::from_utf8_lossy(magic)
            )));
        }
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
        if reader.at != bytes.len() {
            return Err(ContainerError(
                "trailing bytes after the last section".into(),
            ));
        }
        Ok(Self { sections })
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

    #[test]
    fn round_trips_and_rejects_damage() {
        let mut c = Container::new();
        c.put("a", vec![1, 2, 3]);
        c.put("header", b"{}".to_vec());
        let bytes = c.to_bytes(b"TESTFIL1");
        assert_eq!(Container::from_bytes(&bytes, b"TESTFIL1").unwrap(), c);
        assert!(
            Container::from_bytes(&bytes, b"OTHERFIL").is_err(),
            "wrong kind"
        );
        assert!(
            Container::from_bytes(&bytes[..bytes.len() - 1], b"TESTFIL1").is_err(),
            "truncated"
        );
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(
            Container::from_bytes(&longer, b"TESTFIL1").is_err(),
            "trailing bytes"
        );
        assert_eq!(c.get("a").unwrap(), &[1, 2, 3]);
        assert!(c.get("b").is_err());
    }
}
