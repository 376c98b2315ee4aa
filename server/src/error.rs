//! Every error the API answers: an HTTP status and a JSON body `{"error": ..., "field": ...}`
//! that names what was wrong. Internal errors are logged with their context and answered
//! without it, so no path or internal detail leaks to a client.

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// The body of every error answer.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[schema(as = Error)]
pub struct ErrorBody {
    /// What was wrong.
    pub error: String,
    /// The field at fault, as a dotted path (`memory.stack_frames`), or null.
    pub field: Option<String>,
}

/// An error answer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ApiError {
    /// The HTTP status.
    pub status: StatusCode,
    /// What went wrong, for a person.
    pub error: String,
    /// The request field at fault (`memory.stack_frames`, `id`, `from`), if one is.
    pub field: Option<String>,
}

impl ApiError {
    /// 400: the request is wrong in `field`.
    pub fn bad_field(field: impl Into<String>, error: impl Into<String>) -> Self {
        let field = field.into();
        Self {
            status: StatusCode::BAD_REQUEST,
            error: error.into(),
            field: (!field.is_empty()).then_some(field),
        }
    }

    /// 404: nothing by that name.
    pub fn not_found(field: &str, error: impl Into<String>) -> Self {
        Self {
            status: StatusCode::NOT_FOUND,
            error: error.into(),
            field: Some(field.to_string()),
        }
    }

    /// 409: the run is in a state that does not allow it.
    pub fn conflict(error: impl Into<String>) -> Self {
        Self {
            status: StatusCode::CONFLICT,
            error: error.into(),
            field: None,
        }
    }

    /// 503: the server is shutting down.
    pub fn shutting_down() -> Self {
        Self {
            status: StatusCode::SERVICE_UNAVAILABLE,
            error: "the server is shutting down".into(),
            field: None,
        }
    }

    /// 500: logs `context` and answers without it.
    pub fn internal(context: impl core::fmt::Display) -> Self {
        tracing::error!("internal error: {context}");
        Self {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            error: "internal error; the server log has the details".into(),
            field: None,
        }
    }

    /// An error with any status.
    pub fn with_status(status: StatusCode, error: impl Into<String>) -> Self {
        Self {
            status,
            error: error.into(),
            field: None,
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (
            self.status,
            Json(ErrorBody {
                error: self.error,
                field: self.field,
            }),
        )
            .into_response()
    }
}

/// The answer of every route that can fail.
pub type ApiResult<T> = Result<T, ApiError>;
