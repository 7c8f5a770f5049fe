//! The `START:STOP:STEP` speed ranges of the command line (`eigen`, `stability`).

/// Parse `START:STOP:STEP` (m/s, inclusive) into the speeds `START + k STEP` up to `STOP`.
///
/// Requires finite numbers, `STEP > 0`, `STOP >= START`, `START >= min_start` and at most
/// `max_count` speeds; the error says which, with an example (`example`).
pub fn parse_speed_range(
    s: &str,
    min_start: f64,
    max_count: usize,
    example: &str,
) -> Result<Vec<f64>, String> {
    let bad = || {
        format!("--speeds '{s}': expected START:STOP:STEP in m/s with {min_start} <= START <= STOP and STEP > 0, e.g. {example}")
    };
    let nums: Vec<f64> = s
        .split(':')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    let [a, b, h] = nums[..] else {
        return Err(bad());
    };
    if !(a.is_finite() && b.is_finite() && h.is_finite() && h > 0.0 && b >= a && a >= min_start) {
        return Err(bad());
    }
    // Counted in floating point first: a huge count must not wrap around when cast.
    let count = ((b - a) / h + 1e-9).floor() + 1.0;
    if !(count.is_finite() && count <= max_count as f64) {
        return Err(format!(
            "--speeds '{s}': {count:e} speeds is too many (at most {max_count})"
        ));
    }
    Ok((0..count as usize).map(|k| a + k as f64 * h).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_inclusive_and_bounded() {
        assert_eq!(
            parse_speed_range("0:1:0.5", 0.0, 10, "0:10:1").unwrap(),
            vec![0.0, 0.5, 1.0]
        );
        assert!(parse_speed_range("0:1e300:1e-300", 0.0, 10_000_000, "x")
            .unwrap_err()
            .contains("too many"));
        assert!(parse_speed_range("5:4:1", 0.0, 10, "x").is_err());
        assert!(parse_speed_range("0:4:1", 0.5, 10, "x").is_err());
        assert!(parse_speed_range("a:b", 0.0, 10, "x").is_err());
    }
}
