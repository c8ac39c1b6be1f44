//! Progress reports from the readers, about every 1% of the bytes.

/// Calls a user's callback with (bytes done, bytes in all) as a reader advances, at most
/// about a hundred times a file.
pub(crate) struct Progress<'a> {
    report: &'a mut dyn FnMut(u64, u64),
    /// Bytes of earlier files (for a scan set); added to each report.
    base: u64,
    total: u64,
    step: u64,
    next: u64,
}

impl<'a> Progress<'a> {
    /// Progress over `total` bytes.
    pub(crate) fn new(report: &'a mut dyn FnMut(u64, u64), total: u64) -> Self {
        let step = (total / 100).max(1 << 16);
        Progress {
            report,
            base: 0,
            total,
            step,
            next: step,
        }
    }

    /// Reports that `done` bytes of the current file are read, if enough happened since the
    /// last report.
    #[inline]
    pub(crate) fn at(&mut self, done: usize) {
        let done = done as u64;
        if done >= self.next {
            self.next = done + self.step;
            (self.report)((self.base + done).min(self.total), self.total);
        }
    }

    /// Starts the next file, whose bytes follow `base` bytes of earlier ones.
    pub(crate) fn start_file(&mut self, base: u64) {
        self.base = base;
        self.next = self.step;
    }

    /// Reports everything done.
    pub(crate) fn finish(&mut self) {
        (self.report)(self.total, self.total);
    }
}

#[cfg(test)]
mod tests {
    use super::Progress;

    #[test]
    fn reports_rarely_and_ends_at_total() {
        let mut seen = Vec::new();
        let mut cb = |d, t| seen.push((d, t));
        let mut p = Progress::new(&mut cb, 10_000_000);
        for i in 0..10_000_000 {
            p.at(i);
        }
        p.finish();
        assert!(seen.len() <= 102, "{} reports", seen.len());
        assert_eq!(seen.last(), Some(&(10_000_000, 10_000_000)));
        assert!(seen.windows(2).all(|w| w[0].0 <= w[1].0));
    }
}
