//! An indexed binary min-heap with decrease- and increase-key: the priority queue of the
//! down-sampling (section 2.4.1).
//!
//! Written here rather than taken from a crate because the down-sampling needs to change or
//! drop the key of any item by its id in O(log n), with a total, deterministic order on
//! ties; `std::collections::BinaryHeap` has no such access, and a lazy-deletion heap would
//! hold a stale entry for each of the ~30 recomputations per removal.

/// A binary min-heap over ids `0..capacity`, ordered by (key, id), where each id is present
/// at most once and its key can be changed or removed by id.
#[derive(Clone, Debug)]
pub struct IndexedHeap {
    /// Heap-ordered ids.
    heap: Vec<usize>,
    /// Position of each id in `heap`, or `ABSENT`.
    position: Vec<usize>,
    /// Key of each id (meaningful only while present).
    key: Vec<f64>,
}

const ABSENT: usize = usize::MAX;

impl IndexedHeap {
    /// An empty heap for ids below `capacity`.
    pub fn new(capacity: usize) -> Self {
        IndexedHeap {
            heap: Vec::with_capacity(capacity),
            position: vec![ABSENT; capacity],
            key: vec![0.0; capacity],
        }
    }

    /// Number of ids present.
    pub fn len(&self) -> usize {
        self.heap.len()
    }

    /// True when no id is present.
    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }

    /// The key of `id`, if present.
    pub fn key(&self, id: usize) -> Option<f64> {
        (self.position.get(id).copied().unwrap_or(ABSENT) != ABSENT).then(|| self.key[id])
    }

    /// The id with the smallest (key, id), and its key, without removing it.
    pub fn peek(&self) -> Option<(usize, f64)> {
        self.heap.first().map(|&id| (id, self.key[id]))
    }

    /// Removes and returns the id with the smallest (key, id).
    pub fn pop(&mut self) -> Option<(usize, f64)> {
        let top = self.peek()?;
        self.remove(top.0);
        Some(top)
    }

    /// Inserts `id` with `key`, or changes its key if present (decrease- or increase-key).
    /// NaN keys sort last. Ids at or beyond the capacity are ignored.
    pub fn set(&mut self, id: usize, key: f64) {
        let Some(&at) = self.position.get(id) else {
            return;
        };
        self.key[id] = key;
        if at == ABSENT {
            self.heap.push(id);
            self.position[id] = self.heap.len() - 1;
            self.up(self.heap.len() - 1);
        } else {
            let at = self.up(at);
            self.down(at);
        }
    }

    /// Removes `id`; false when it was not present.
    pub fn remove(&mut self, id: usize) -> bool {
        let at = match self.position.get(id) {
            Some(&at) if at != ABSENT => at,
            _ => return false,
        };
        let last = self.heap.len() - 1;
        self.swap(at, last);
        self.heap.pop();
        self.position[id] = ABSENT;
        if at < self.heap.len() {
            let at = self.up(at);
            self.down(at);
        }
        true
    }

    fn less(&self, a: usize, b: usize) -> bool {
        let (ia, ib) = (self.heap[a], self.heap[b]);
        match self.key[ia].total_cmp(&self.key[ib]) {
            std::cmp::Ordering::Equal => ia < ib,
            o => o.is_lt(),
        }
    }

    fn swap(&mut self, a: usize, b: usize) {
        self.heap.swap(a, b);
        self.position[self.heap[a]] = a;
        self.position[self.heap[b]] = b;
    }

    fn up(&mut self, mut at: usize) -> usize {
        while at > 0 {
            let parent = (at - 1) / 2;
            if !self.less(at, parent) {
                break;
            }
            self.swap(at, parent);
            at = parent;
        }
        at
    }

    fn down(&mut self, mut at: usize) {
        loop {
            let (l, r) = (2 * at + 1, 2 * at + 2);
            let mut best = at;
            if l < self.heap.len() && self.less(l, best) {
                best = l;
            }
            if r < self.heap.len() && self.less(r, best) {
                best = r;
            }
            if best == at {
                return;
            }
            self.swap(at, best);
            at = best;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn matches_a_sorted_reference_under_random_updates() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 200;
        let mut heap = IndexedHeap::new(n);
        let mut reference: Vec<Option<f64>> = vec![None; n];
        for step in 0..5000 {
            let id = rng.random_range(0..n);
            match rng.random_range(0..4) {
                0 => {
                    assert_eq!(heap.remove(id), reference[id].is_some());
                    reference[id] = None;
                }
                1 => {
                    let best = (0..n)
                        .filter_map(|i| reference[i].map(|k| (k, i)))
                        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    let popped = heap.pop();
                    assert_eq!(popped.map(|(i, k)| (k, i)), best, "step {step}");
                    if let Some((_, i)) = best {
                        reference[i] = None;
                    }
                }
                _ => {
                    // Few distinct keys, so ties are frequent.
                    let key = rng.random_range(0..20) as f64;
                    heap.set(id, key);
                    reference[id] = Some(key);
                }
            }
            assert_eq!(heap.len(), reference.iter().flatten().count());
            assert_eq!(heap.key(id), reference[id]);
        }
        heap.set(n, 1.0);
        assert_eq!(heap.key(n), None);
    }
}
