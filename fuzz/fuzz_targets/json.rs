//! JSON checks the fuzz targets of JSON-answering entry points share.

use serde_json::Value;

/// Whether no number anywhere in `v` is NaN.
pub fn no_nan(v: &Value) -> bool {
    match v {
        Value::Number(n) => n.as_f64().is_none_or(|x| !x.is_nan()),
        Value::Array(a) => a.iter().all(no_nan),
        Value::Object(o) => o.values().all(no_nan),
        _ => true,
    }
}
