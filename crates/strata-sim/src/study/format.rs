//! Number and interval formats of the report's tables.

/// A number for the report: 0, four decimals, or two-digit exponent notation.
pub(super) fn e(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.2e}")
    }
}

/// Up to four intervals `[t0, t1]`, then how many in all.
pub(super) fn intervals(iv: &[[f64; 2]]) -> String {
    if iv.is_empty() {
        return "none".into();
    }
    let mut s: Vec<String> = iv
        .iter()
        .take(4)
        .map(|[a, b]| format!("[{a:.3}, {b:.3}]"))
        .collect();
    if iv.len() > 4 {
        s.push(format!("… ({} in all)", iv.len()));
    }
    s.join(", ")
}
