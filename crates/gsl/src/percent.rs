//! How a rate in [0, 1] is written in every table and progress line: one decimal, in per cent.

/// "41.2%".
pub fn percent(x: f64) -> String {
    format!("{:.1}%", 100.0 * x)
}

/// "41.2" (a table whose header says the unit).
pub fn points(x: f64) -> String {
    format!("{:.1}", 100.0 * x)
}
