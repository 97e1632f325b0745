//! Reading figures out of the JSON the runs print, and writing them back (NaN as null).

use dfav_recorder::stats::median;
use serde_json::{json, Value};

pub(super) fn num(v: &Value, path: &[&str]) -> f64 {
    let mut cur = v;
    for k in path {
        cur = &cur[*k];
    }
    cur.as_f64().unwrap_or(f64::NAN)
}

pub(super) fn med(values: &[f64]) -> f64 {
    median(values).unwrap_or(f64::NAN)
}

/// JSON cannot hold NaN: such figures become null.
pub(super) fn finite(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}
