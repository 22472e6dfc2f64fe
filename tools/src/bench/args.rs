//! Parsers of the benches' numeric options: a value that cannot be measured
//! is refused by clap, naming the option, before anything starts.

/// A count: a whole number of at least 1.
pub fn count<T: std::str::FromStr + PartialOrd + From<u8>>(text: &str) -> Result<T, String> {
    match text.parse::<T>() {
        Ok(n) if n >= T::from(1) => Ok(n),
        _ => Err(format!("{text:?}: expected a whole number of at least 1")),
    }
}

/// A whole number in `lo..=hi`.
pub fn in_range(text: &str, lo: usize, hi: usize) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(n) if (lo..=hi).contains(&n) => Ok(n),
        _ => Err(format!(
            "{text:?}: expected a whole number from {lo} to {hi}"
        )),
    }
}

/// A real-time tick rate, as the cell file takes it: (0, 10000] Hz.
pub fn rate_hz(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(r) if r.is_finite() && r > 0.0 && r <= 10_000.0 => Ok(r),
        _ => Err(format!("{text:?}: expected a rate in (0, 10000] Hz")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_ranges_and_rates_refuse_what_cannot_be_measured() {
        assert_eq!(count::<u64>("3"), Ok(3));
        assert!(count::<u64>("0").is_err());
        assert!(count::<usize>("-1").is_err());
        assert!(count::<u32>("lots").is_err());
        assert_eq!(in_range("8", 1, 8), Ok(8));
        assert!(in_range("9", 1, 8).is_err());
        assert!(in_range("0", 1, 8).is_err());
        assert_eq!(rate_hz("100"), Ok(100.0));
        for bad in ["0", "-5", "nan", "inf", "10001"] {
            assert!(rate_hz(bad).is_err(), "{bad}");
        }
    }
}
