//! `GET /api/runs/{id}/metrics?from=STEP&format=json|csv`: a run's metric series, one record
//! per window, with the learning crate's stable names as JSON keys or CSV columns.

use axum::Json;
use axum::extract::{Path, RawQuery, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use mdrl_learn::MetricRecord;
use mdrl_learn::run_dir::RunDir;

use crate::error::{ApiError, ApiResult};
use crate::names::checked;
use crate::state::AppState;

/// The output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Json,
    Csv,
}

/// Reads `from` and `format`, refusing unknown parameters so a typo is not silently ignored.
fn parse_query(query: Option<&str>) -> ApiResult<(u64, Format)> {
    let (mut from, mut format) = (0, Format::Json);
    for pair in query.unwrap_or("").split('&').filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
        match key {
            "from" => {
                from = value.parse().map_err(|_| {
                    ApiError::bad_field(
                        "from",
                        format!("must be a step number ≥ 0, got \"{value}\""),
                    )
                })?
            }
            "format" => {
                format = match value {
                    "json" => Format::Json,
                    "csv" => Format::Csv,
                    _ => {
                        return Err(ApiError::bad_field(
                            "format",
                            format!("must be json or csv, got \"{value}\""),
                        ));
                    }
                }
            }
            _ => {
                return Err(ApiError::bad_field(
                    key,
                    "unknown query parameter (known: from, format)",
                ));
            }
        }
    }
    Ok((from, format))
}

/// The records at or after step `from`.
#[utoipa::path(get, path = "/api/runs/{id}/metrics", tag = "runs",
    summary = "The run's metric series, one record per window, with the stable metric names",
    params(crate::routes::runs::RunId,
        ("from" = Option<u64>, Query, minimum = 0, description = "Only records at or after this step"),
        ("format" = Option<String>, Query, description = "json (the default) or csv")),
    responses(
        (status = 200, description = "The records", content(
            (Vec<MetricRecord> = "application/json"),
            (String = "text/csv"))),
        (status = 400, description = "A bad id, `from` or `format`, or an unknown query parameter", body = crate::error::ErrorBody),
        (status = 404, description = "No run with that id", body = crate::error::ErrorBody)))]
pub async fn get(
    State(state): State<AppState>,
    Path(id): Path<String>,
    RawQuery(query): RawQuery,
) -> ApiResult<Response> {
    let id = checked("id", &id)?.to_string();
    let (from, format) = parse_query(query.as_deref())?;
    state.runner.get(&id)?;
    let dir = state.runner.store().dir(&id);
    let records = tokio::task::spawn_blocking(move || {
        RunDir::existing(&dir).and_then(|dir| dir.read_metrics())
    })
    .await
    .map_err(ApiError::internal)?
    .map_err(|e| ApiError::internal(format!("reading the metrics of run {id}: {e}")))?;
    let records: Vec<MetricRecord> = records.into_iter().filter(|r| r.step >= from).collect();
    Ok(match format {
        Format::Json => Json(records).into_response(),
        Format::Csv => (
            [(header::CONTENT_TYPE, "text/csv; charset=utf-8")],
            to_csv(&records),
        )
            .into_response(),
    })
}

/// CSV with a header of the stable names; a missing value (no loss before learning starts)
/// is an empty cell.
fn to_csv(records: &[MetricRecord]) -> String {
    let rows: Vec<serde_json::Map<String, serde_json::Value>> = records
        .iter()
        .map(
            |r| match serde_json::to_value(r).expect("a record serialises") {
                serde_json::Value::Object(map) => map,
                _ => unreachable!("a record is an object"),
            },
        )
        .collect();
    let columns = mdrl_learn::metric_names::ALL;
    let mut csv = columns.join(",");
    csv.push('\n');
    for row in rows {
        let cells: Vec<String> = columns
            .iter()
            .map(|c| match row.get(*c) {
                Some(serde_json::Value::Null) | None => String::new(),
                Some(v) => v.to_string(),
            })
            .collect();
        csv.push_str(&cells.join(","));
        csv.push('\n');
    }
    csv
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn queries_parse_and_refuse_what_they_do_not_know() {
        assert_eq!(parse_query(None).unwrap(), (0, Format::Json));
        assert_eq!(
            parse_query(Some("from=500&format=csv")).unwrap(),
            (500, Format::Csv)
        );
        let field = |q: &str| parse_query(Some(q)).unwrap_err().field.unwrap();
        assert_eq!(field("from=-1"), "from");
        assert_eq!(field("from=x"), "from");
        assert_eq!(field("format=xml"), "format");
        assert_eq!(field("form=json"), "form");
    }
}
