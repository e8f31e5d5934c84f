//! Numbers as text, the same everywhere: in the CSVs, the messages and the tables.

/// Seconds as a short human string: "12.3 µs", "4.56 ms", "7.89 s".
pub fn duration(s: f64) -> String {
    if s < 1e-3 {
        format!("{:.1} µs", s * 1e6)
    } else if s < 1.0 {
        format!("{:.2} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}

/// Formats a number for the CSVs: ten significant digits, scientific, deterministic.
pub fn number(x: f64) -> String {
    format!("{x:.9e}")
}

/// `x` with `decimals` decimals (and its sign, with `sign`), or in scientific notation with four
/// significant digits where the decimals would show fewer than two (`+0.0000` for 3e-7 m).
pub fn fixed(x: f64, decimals: usize, sign: bool) -> String {
    let shows_two_digits = x == 0.0 || !x.is_finite() || x.abs() >= 10f64.powi(1 - decimals as i32);
    match (shows_two_digits, sign) {
        (true, true) => format!("{x:+.decimals$}"),
        (true, false) => format!("{x:.decimals$}"),
        (false, true) => format!("{x:+.3e}"),
        (false, false) => format!("{x:.3e}"),
    }
}

/// A response this small against the structure's reach (m per m) is near zero: a difference
/// relative to its peak is then also given relative to the reach, which tells whether it
/// matters (the nonlinear model's Newton tolerance is 1e-10 of the reach).
pub const NEAR_ZERO_RESPONSE: f64 = 1e-6;

/// A difference `d` (m) between two responses, the reference peaking at `peak`, in words: its
/// fraction of the peak, and for a reference below [`NEAR_ZERO_RESPONSE`] of the structure's
/// `reach` its fraction of the reach too, saying so.
pub fn relative_difference(d: f64, peak: f64, reach: f64) -> String {
    let of_peak = if peak > 0.0 {
        format!("{} % of peak", fixed(100.0 * d / peak, 3, false))
    } else {
        "the reference is 0".to_owned()
    };
    of_peak + &near_zero_note(d, peak, reach).unwrap_or_default()
}

/// For a reference peaking below [`NEAR_ZERO_RESPONSE`] of the structure's `reach`: what a
/// difference `d` (m) is against the reach, as a clause to follow its fraction of the peak.
pub fn near_zero_note(d: f64, peak: f64, reach: f64) -> Option<String> {
    (peak < NEAR_ZERO_RESPONSE * reach).then(|| {
        format!(
            "; the response peaks at only {peak:.2e} m, below {NEAR_ZERO_RESPONSE:e} of the structure's reach: \
            the difference is {:.1e} of the reach",
            d / reach
        )
    })
}

/// A number for a sentence: to 12 significant digits, in its shortest form (a time of 29551 steps
/// of 1e-3 s is 29.551, not 29.551000000000002).
pub fn decimal(x: f64) -> String {
    let rounded: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    format!("{rounded}")
}
