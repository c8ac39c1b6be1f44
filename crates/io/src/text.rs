//! Lines, tokens and numbers of the text formats: CRLF or LF line ends, trailing
//! whitespace, comments, and the line number of every problem.

use crate::error::{IoError, Location};
use pss_core::Real;

/// `bytes` as UTF-8, or an error naming the first line that is not.
pub(crate) fn utf8(bytes: &[u8], first_line: usize) -> Result<&str, IoError> {
    std::str::from_utf8(bytes).map_err(|e| {
        let good = &bytes[..e.valid_up_to()];
        let line = first_line + good.iter().filter(|&&b| b == b'\n').count();
        IoError::parse(Location::Line(line), "text is not valid UTF-8")
    })
}

/// The lines of a text, numbered from 1 (or from where a header ended), without their
/// line ends (`\n` or `\r\n`).
pub(crate) struct Lines<'a> {
    rest: &'a str,
    /// Byte offset of `rest` in the whole file.
    offset: usize,
    /// Number of the line last returned.
    line: usize,
}

impl<'a> Lines<'a> {
    /// The lines of `text`, which starts at byte `offset` of its file, on line
    /// `first_line`.
    pub(crate) fn new(text: &'a str, offset: usize, first_line: usize) -> Self {
        Lines {
            rest: text,
            offset,
            line: first_line - 1,
        }
    }

    /// The number of the line last returned (0 before the first).
    pub(crate) fn line(&self) -> usize {
        self.line
    }

    /// Where the line last returned is, for errors.
    pub(crate) fn at(&self) -> Location {
        Location::Line(self.line.max(1))
    }

    /// Bytes of the file consumed so far.
    pub(crate) fn offset(&self) -> usize {
        self.offset
    }

    /// The next line, or `None` at the end.
    pub(crate) fn next_line(&mut self) -> Option<&'a str> {
        if self.rest.is_empty() {
            return None;
        }
        let (line, consumed) = match self.rest.find('\n') {
            Some(i) => (&self.rest[..i], i + 1),
            None => (self.rest, self.rest.len()),
        };
        self.rest = &self.rest[consumed..];
        self.offset += consumed;
        self.line += 1;
        Some(line.strip_suffix('\r').unwrap_or(line))
    }

    /// The next line that is not blank once a comment starting with `comment` is cut off,
    /// trimmed; `None` at the end.
    pub(crate) fn next_data_line(&mut self, comment: Option<char>) -> Option<&'a str> {
        loop {
            let mut line = self.next_line()?;
            if let Some(c) = comment
                && let Some(i) = line.find(c)
            {
                line = &line[..i];
            }
            let line = line.trim();
            if !line.is_empty() {
                return Some(line);
            }
        }
    }

    /// The text after the line last returned.
    pub(crate) fn rest(&self) -> &'a str {
        self.rest
    }
}

/// Parses a real number the way `S` parses it (an `f32` is parsed directly, not through
/// `f64`, so that shortest round-trip output reads back exactly), returned as `f64`, which
/// holds every `f32` exactly. NaN and infinities parse (`nan`, `inf`), for the caller to
/// drop or reject.
#[inline]
pub(crate) fn parse_real<S: Real>(token: &str) -> Option<f64> {
    if S::NAME == "f32" {
        token.parse::<f32>().ok().map(f64::from)
    } else {
        token.parse::<f64>().ok()
    }
}

/// Parses a colour channel: an integer 0..=255, or a real 0..=1 scaled to 0..=255.
/// Out-of-range values are clamped.
pub(crate) fn parse_channel(token: &str) -> Option<u8> {
    if let Ok(i) = token.parse::<i64>() {
        return Some(i.clamp(0, 255) as u8);
    }
    let v = token.parse::<f64>().ok()?;
    v.is_finite().then(|| unit_to_channel(v))
}

/// A colour channel from a real in 0..=1 (clamped).
#[inline]
pub(crate) fn unit_to_channel(v: f64) -> u8 {
    (v * 255.0).round().clamp(0.0, 255.0) as u8
}

/// An error at `at` saying a value could not be read.
pub(crate) fn bad_number(at: Location, what: &str, token: &str) -> IoError {
    let shown: String = token.chars().take(40).collect();
    IoError::parse(at, format!("{what}: `{shown}` is not a number"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_handle_crlf_comments_and_blank_lines() {
        let mut l = Lines::new("a b \r\n\r\n# c\n  x # y\nlast", 0, 1);
        assert_eq!(l.next_data_line(Some('#')), Some("a b"));
        assert_eq!(l.line(), 1);
        assert_eq!(l.next_data_line(Some('#')), Some("x"));
        assert_eq!(l.at(), Location::Line(4));
        assert_eq!(l.next_data_line(Some('#')), Some("last"));
        assert_eq!(l.next_data_line(Some('#')), None);
    }

    #[test]
    fn utf8_errors_name_the_line() {
        let e = utf8(b"ok\nok\n\xff", 1).unwrap_err();
        assert_eq!(e.to_string(), "line 3: text is not valid UTF-8");
    }

    #[test]
    fn numbers_and_channels() {
        assert_eq!(parse_real::<f32>("0.1"), Some(f64::from(0.1f32)));
        assert_eq!(parse_real::<f64>("0.1"), Some(0.1));
        assert!(parse_real::<f64>("nan").unwrap().is_nan());
        assert_eq!(parse_real::<f64>("x"), None);
        assert_eq!(parse_channel("255"), Some(255));
        assert_eq!(parse_channel("0.5"), Some(128));
        assert_eq!(parse_channel("300"), Some(255));
        assert_eq!(parse_channel("nan"), None);
    }
}
