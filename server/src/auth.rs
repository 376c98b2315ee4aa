//! Who may change things. Every route that changes state (creating, stopping, resuming and
//! deleting runs; connecting, switching and stopping the robot) answers only requests from the
//! loopback interface (127.0.0.1, ::1), or requests that carry `Authorization: Bearer TOKEN`
//! with the token `mdrl serve --token` was started with. Anything else gets 403. A request
//! whose peer address is unknown counts as off the loopback. Reading (runs, metrics, weights,
//! worlds, the robot's state, the event streams) is open to anyone who can reach the server.

use std::net::{IpAddr, SocketAddr};

use axum::extract::FromRequestParts;
use axum::extract::connect_info::ConnectInfo;
use axum::http::request::Parts;
use axum::http::{StatusCode, header};

use crate::error::ApiError;
use crate::state::AppState;

/// Proof that a request may change things: it came from this machine, or it carries the token.
pub struct Operator;

fn is_loopback(ip: IpAddr) -> bool {
    match ip {
        IpAddr::V4(v4) => v4.is_loopback(),
        IpAddr::V6(v6) => {
            v6.is_loopback() || v6.to_ipv4_mapped().is_some_and(|v4| v4.is_loopback())
        }
    }
}

/// Compares without stopping at the first difference, so timing does not tell how much of a
/// guess was right.
fn same_secret(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The credentials of an `Authorization: Bearer ...` value. The scheme's name is
/// case-insensitive (RFC 7235, section 2.1), so `bearer` and `BEARER` count too.
pub fn bearer(value: &str) -> Option<&str> {
    let (scheme, credentials) = value.trim().split_once(' ')?;
    scheme
        .eq_ignore_ascii_case("bearer")
        .then(|| credentials.trim())
}

/// Whether a request's `Origin`, if it sends one, is the server it was sent to. Browsers send
/// `Origin` with every cross-origin POST or DELETE, so a page of another site open in the user's
/// browser cannot stop, resume or delete runs on a server at `localhost` (the loopback check alone
/// would let it through: the browser is on this machine). Tools like curl send none.
pub fn same_origin(headers: &axum::http::HeaderMap) -> bool {
    let Some(origin) = headers.get(header::ORIGIN) else {
        return true;
    };
    let (Ok(origin), Some(host)) = (
        origin.to_str(),
        headers.get(header::HOST).and_then(|h| h.to_str().ok()),
    ) else {
        return false;
    };
    origin.split_once("://").is_some_and(|(scheme, authority)| {
        matches!(scheme, "http" | "https") && authority.eq_ignore_ascii_case(host)
    })
}

impl FromRequestParts<AppState> for Operator {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        if !same_origin(&parts.headers) {
            return Err(ApiError::with_status(
                StatusCode::FORBIDDEN,
                "a cross-site request: this route changes things, and a page of another origin may not use it",
            ));
        }
        let peer = parts
            .extensions
            .get::<ConnectInfo<SocketAddr>>()
            .map(|info| info.0.ip());
        if peer.is_some_and(is_loopback) {
            return Ok(Self);
        }
        let Some(token) = state.token.as_deref() else {
            return Err(ApiError::with_status(
                StatusCode::FORBIDDEN,
                "this route changes things, and only this machine may use it (start mdrl serve with --token to allow others)",
            ));
        };
        let sent = parts
            .headers
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(bearer);
        if sent.is_some_and(|sent| same_secret(sent.as_bytes(), token.as_bytes())) {
            Ok(Self)
        } else {
            Err(ApiError::with_status(
                StatusCode::FORBIDDEN,
                "changing things from another machine needs Authorization: Bearer with the server's token (mdrl serve --token)",
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_in_every_spelling_and_nothing_else() {
        for ip in ["127.0.0.1", "127.1.2.3", "::1", "::ffff:127.0.0.1"] {
            assert!(is_loopback(ip.parse().unwrap()), "{ip}");
        }
        for ip in [
            "10.0.0.1",
            "192.168.1.5",
            "0.0.0.0",
            "::",
            "fe80::1",
            "::ffff:10.0.0.1",
        ] {
            assert!(!is_loopback(ip.parse().unwrap()), "{ip}");
        }
    }

    #[test]
    fn secrets_match_only_exactly() {
        assert!(same_secret(b"s3cret", b"s3cret"));
        assert!(!same_secret(b"s3cret", b"s3cre"));
        assert!(!same_secret(b"s3cret", b"s3creT"));
        assert!(!same_secret(b"", b"x"));
    }

    #[test]
    fn only_a_page_of_the_servers_own_origin_passes() {
        let headers = |origin: Option<&str>, host: Option<&str>| {
            let mut h = axum::http::HeaderMap::new();
            if let Some(o) = origin {
                h.insert(header::ORIGIN, o.parse().unwrap());
            }
            if let Some(v) = host {
                h.insert(header::HOST, v.parse().unwrap());
            }
            h
        };
        let host = Some("127.0.0.1:8080");
        assert!(same_origin(&headers(None, host)), "curl sends no Origin");
        assert!(same_origin(&headers(Some("http://127.0.0.1:8080"), host)));
        assert!(!same_origin(&headers(Some("http://evil.example"), host)));
        assert!(!same_origin(&headers(Some("http://127.0.0.1:9999"), host)));
        assert!(!same_origin(&headers(Some("null"), host)));
        assert!(!same_origin(&headers(Some("http://127.0.0.1:8080"), None)));
    }

    #[test]
    fn the_bearer_scheme_is_case_insensitive() {
        assert_eq!(bearer("Bearer abc"), Some("abc"));
        assert_eq!(bearer("bearer abc"), Some("abc"));
        assert_eq!(bearer("BEARER  abc "), Some("abc"));
        assert_eq!(bearer("Basic abc"), None);
        assert_eq!(bearer("Bearerabc"), None);
    }
}
