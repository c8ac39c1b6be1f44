//! Shared helpers for picking parameters (section 4.2.5).

/// `a > b`, false when the two are incomparable (a NaN): the test that a value is usable,
/// written as a call so that its negation reads plainly.
#[inline]
pub(crate) fn greater<T: PartialOrd>(a: T, b: T) -> bool {
    a > b
}

/// The median of `values` (the mean of the two middle values for an even count), or `None`
/// for an empty list. Values are compared with `total_cmp`, so the result is deterministic.
pub(crate) fn median(mut values: Vec<f64>) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_unstable_by(f64::total_cmp);
    let m = values.len() / 2;
    Some(if values.len() % 2 == 1 {
        values[m]
    } else {
        0.5 * (values[m - 1] + values[m])
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn median_of_odd_and_even_lists() {
        assert_eq!(super::median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(super::median(vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(super::median(vec![]), None);
    }
}
