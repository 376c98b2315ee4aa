//! Request bodies as JSON, with errors that name the field. axum's own `Json` extractor
//! answers in plain text; this one answers every refusal in the API's JSON shape: 415 for a
//! body that is not `application/json`, 413 for one over the limit, 400 for malformed JSON or a
//! field of the wrong type (with the field's dotted path).

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{StatusCode, header};

use crate::error::ApiError;

/// The raw text of a JSON request body, checked for its content type and size.
pub struct JsonText(pub String);

impl<S: Send + Sync> FromRequest<S> for JsonText {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let is_json = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.split(';').next())
            .is_some_and(|v| v.trim().eq_ignore_ascii_case("application/json"));
        if !is_json {
            return Err(ApiError::with_status(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "the body must be JSON, sent with Content-Type: application/json",
            ));
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|rejection| {
            let status = rejection.status();
            if status == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::with_status(status, "the body is over the size limit")
            } else {
                ApiError::with_status(status, rejection.body_text())
            }
        })?;
        let text = String::from_utf8(bytes.to_vec())
            .map_err(|_| ApiError::bad_field("", "the body is not UTF-8"))?;
        Ok(Self(text))
    }
}

/// Parses JSON text into `T`; a type error names the dotted field path.
pub fn parse<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, ApiError> {
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." { String::new() } else { path };
        ApiError::bad_field(field, e.inner().to_string())
    })
}
