//! Names that come from requests (run ids, world names, model names) are checked before they
//! touch the file system: a short run of letters, digits, `_`, `-` and `.`, starting with a
//! letter or digit, so no request can name a path outside the data dir or a shipped folder
//! (`../x`, `a/b`, `.hidden` and the empty name are all refused).

use crate::error::ApiError;

/// The longest accepted name.
pub const MAX_NAME_LEN: usize = 100;

/// Whether `name` is a safe single path component.
pub fn is_safe_name(name: &str) -> bool {
    let mut chars = name.chars();
    let Some(first) = chars.next() else {
        return false;
    };
    name.len() <= MAX_NAME_LEN
        && first.is_ascii_alphanumeric()
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        && !name.contains("..")
}

/// `name` if it is safe, else a 400 naming `field`.
pub fn checked<'a>(field: &str, name: &'a str) -> Result<&'a str, ApiError> {
    if is_safe_name(name) {
        Ok(name)
    } else {
        Err(ApiError::bad_field(
            field,
            format!(
                "\"{}\" is not a valid {field}: use up to {MAX_NAME_LEN} letters, digits, '_', '-' or '.', starting with a letter or digit",
                name.escape_debug()
            ),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_plain_single_components_are_safe() {
        for good in [
            "simple",
            "run-1",
            "simple__dqn__n8__1__20261212-101010",
            "a.b",
        ] {
            assert!(is_safe_name(good), "{good}");
        }
        for bad in [
            "",
            "..",
            "../x",
            "a/b",
            "a\\b",
            ".hidden",
            "x..y",
            "-x",
            "a b",
            "é",
            &"x".repeat(MAX_NAME_LEN + 1),
        ] {
            assert!(!is_safe_name(bad), "{bad}");
        }
    }
}
