//! Exact scaling by powers of two, which both backends use to keep every
//! intermediate of an evaluation near 1 whatever the curve's magnitude.

/// `x 2^e`, exactly (barring underflow below f64's subnormals), for any
/// `e` that f64 arithmetic can reach in two steps.
#[inline]
pub fn scale_by_power_of_two(x: f64, e: i32) -> f64 {
    let half = e / 2;
    x * power_of_two(half) * power_of_two(e - half)
}

/// `2^e` for `-1022 <= e <= 1023` (clamped to that range).
#[inline]
pub fn power_of_two(e: i32) -> f64 {
    let e = e.clamp(-1022, 1023);
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// The exponent `e` with `m 2^-e` in `[0.5, 1)` (`frexp`), for finite `m > 0`.
#[inline]
pub fn binary_exponent(m: f64) -> i32 {
    if m >= f64::MIN_POSITIVE {
        ((m.to_bits() >> 52) & 0x7ff) as i32 - 1022
    } else {
        binary_exponent(m * power_of_two(64)) - 64
    }
}

/// The exponent of the largest magnitude in `values` (see
/// [`binary_exponent`]); 0 when every value is zero.
#[inline]
pub fn largest_exponent(values: &[f64]) -> i32 {
    let largest = values.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if largest > 0.0 {
        binary_exponent(largest)
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaling_is_by_exact_powers_of_two() {
        // 2^e from its bits (`powi` promises no precision, and one build's
        // folding of `2f64.powi(-1074)` gave 0).
        let exact = |e: i32| {
            if e >= -1022 {
                f64::from_bits(((e + 1023) as u64) << 52)
            } else {
                f64::from_bits(1u64 << (e + 1074))
            }
        };
        for e in [-1074, -1060, -1022, -5, 0, 7, 1023] {
            assert_eq!(scale_by_power_of_two(1.0, e), exact(e), "2^{e}");
        }
        assert_eq!(scale_by_power_of_two(3.0, 1000) / exact(1000), 3.0);
        for m in [f64::MIN_POSITIVE / 8.0, 1e-300, 0.75, 1.0, 3.0e30, f64::MAX] {
            let e = binary_exponent(m);
            let scaled = scale_by_power_of_two(m, -e);
            assert!((0.5..1.0).contains(&scaled), "{m:e}: 2^{e} gives {scaled}");
        }
    }
}
