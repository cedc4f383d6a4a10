//! The certificate's "Written into the unit": each write of this very calibration
//! file (matched by its SHA-256) the history holds, with the firmware, the instance and slots,
//! the device IDs, every value and how the write ended.

use super::escape;
use crate::io::history::devices::DeviceWriteRecord;
use std::fmt::Write as _;

/// The section; nothing when the history holds no write of this calibration.
pub fn section(h: &mut String, writes: &[DeviceWriteRecord]) {
    if writes.is_empty() {
        return;
    }
    h.push_str("<h2>Written into the unit</h2><table class=\"p\"><tr><th>recorded (UTC)</th><th>firmware, IMU</th><th>unit</th><th>device IDs</th><th>values</th><th>outcome</th></tr>");
    for w in writes {
        let e = &w.entry;
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{} IMU {} ({})</td><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td>{}</td></tr>",
            escape(&w.recorded_utc),
            escape(&e.firmware),
            e.instance,
            escape(&e.slots),
            escape(&e.device),
            escape(&ids(&e.ids_json)),
            escape(&values(&e.values_json)),
            escape(&e.outcome)
        );
    }
    h.push_str("</table>");
}

/// `{"NAME": id}` as `NAME id, …` (the JSON as stored when it is not that).
fn ids(json: &str) -> String {
    match serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(json) {
        Ok(m) if m.is_empty() => "none".into(),
        Ok(m) => m
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", "),
        Err(_) => json.to_string(),
    }
}

/// `[{"name", "before", "asked", "state"}]` as `NAME before → asked (state), …`.
fn values(json: &str) -> String {
    let Ok(rows) = serde_json::from_str::<Vec<serde_json::Value>>(json) else {
        return json.to_string();
    };
    rows.iter()
        .map(|r| {
            format!(
                "{} {} → {} ({})",
                r["name"].as_str().unwrap_or("?"),
                r["before"],
                r["asked"],
                r["state"].as_str().unwrap_or("?")
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}
