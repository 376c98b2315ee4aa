//! What the learning crate's fuzz targets share: the fuzzer's bytes made into a file of a
//! container kind. A file's CRC-32 stops random bytes at the first check, so the first byte
//! chooses: even, the bytes are sealed as the kind writes them (its magic, the bytes, their
//! CRC-32) and every parser behind the check is reached; odd, they are read as they came
//! (the magic, the checksum and the unchecked pre-checksum layout included).

use mdrl_learn::container::FileKind;
use mdrl_learn::crc32::crc32;

/// The file the parser under test is given.
pub fn file_of(kind: &FileKind, data: &[u8]) -> Vec<u8> {
    match data.split_first() {
        Some((&mode, rest)) if mode % 2 == 0 => {
            let mut file = kind.magic.to_vec();
            file.extend_from_slice(rest);
            let sum = crc32(&file);
            file.extend_from_slice(&sum.to_le_bytes());
            file
        }
        Some((_, rest)) => rest.to_vec(),
        None => Vec::new(),
    }
}
