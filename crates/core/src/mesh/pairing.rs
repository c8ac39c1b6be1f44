//! The combinatorial groundwork shared by validation, repair and construction: faces as flat
//! corner lists, corners grouped by undirected edge (a counting sort, O(corners)), and the fans
//! of faces around each vertex (union-find over corners).

/// Faces as flat corner lists. A corner `c` of face `f` is also the directed edge from
/// `idx[c]` to `idx[next[c]]`.
#[derive(Clone, Debug, Default)]
pub(super) struct Flat {
    /// The vertex at each corner.
    pub idx: Vec<u32>,
    /// The next corner of the same face.
    pub next: Vec<u32>,
    /// The face of each corner.
    pub face: Vec<u32>,
    /// Face `f` owns the corners `start[f]..start[f + 1]`.
    pub start: Vec<u32>,
    /// The input polygon each face came from.
    pub source: Vec<u32>,
}

impl Flat {
    /// No faces, with room for `faces` faces of `corners` corners in all.
    pub fn with_capacity(faces: usize, corners: usize) -> Self {
        let mut start = Vec::with_capacity(faces + 1);
        start.push(0);
        Flat {
            idx: Vec::with_capacity(corners),
            next: Vec::with_capacity(corners),
            face: Vec::with_capacity(corners),
            start,
            source: Vec::with_capacity(faces),
        }
    }

    /// Appends a face. The caller keeps the corner count within `u32`.
    pub fn push(&mut self, corners: &[u32], source: u32) {
        let first = self.idx.len() as u32;
        let f = self.source.len() as u32;
        let n = corners.len() as u32;
        self.idx.extend_from_slice(corners);
        self.next.extend((1..=n).map(|k| first + k % n));
        self.face.extend(std::iter::repeat_n(f, corners.len()));
        self.start.push(first + n);
        self.source.push(source);
    }

    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.source.len()
    }

    /// The corner range of face `f`.
    pub fn corners(&self, f: usize) -> std::ops::Range<usize> {
        self.start[f] as usize..self.start[f + 1] as usize
    }

    /// The vertex a corner's edge points to.
    #[inline]
    pub fn target(&self, c: u32) -> u32 {
        self.idx[self.next[c as usize] as usize]
    }

    /// The corner of `c`'s face that sits at `v`, which is `c`'s origin or target.
    #[inline]
    fn corner_at(&self, c: u32, v: u32) -> u32 {
        if self.idx[c as usize] == v {
            c
        } else {
            self.next[c as usize]
        }
    }

    /// Reverses the orientation of face `f`.
    pub fn flip(&mut self, f: usize) {
        let range = self.corners(f);
        self.idx[range].reverse();
    }
}

/// Corners grouped by undirected edge: group `g` is `order[bounds[g]..bounds[g + 1]]`, groups
/// sorted by (smaller vertex, larger vertex), corners within a group in increasing order.
pub(super) struct EdgeGroups {
    order: Vec<u32>,
    bounds: Vec<u32>,
}

impl EdgeGroups {
    /// Groups the corners of `flat`, whose vertex indices are all below `vertex_count`.
    pub fn new(vertex_count: usize, flat: &Flat) -> Self {
        let n = flat.idx.len();
        let key = |c: u32| {
            let (a, b) = (flat.idx[c as usize], flat.target(c));
            (a.min(b), a.max(b))
        };
        // Counting sort by the smaller vertex, then a small sort within each bucket.
        let mut start = vec![0u32; vertex_count + 1];
        for c in 0..n as u32 {
            start[key(c).0 as usize + 1] += 1;
        }
        for v in 0..vertex_count {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; n];
        for c in 0..n as u32 {
            let slot = &mut fill[key(c).0 as usize];
            order[*slot as usize] = c;
            *slot += 1;
        }
        let mut bounds = Vec::with_capacity(n / 2 + 2);
        for v in 0..vertex_count {
            let bucket = &mut order[start[v] as usize..start[v + 1] as usize];
            bucket.sort_unstable_by_key(|&c| (key(c).1, c));
            let mut previous = None;
            for (k, &c) in bucket.iter().enumerate() {
                let other = key(c).1;
                if previous != Some(other) {
                    bounds.push(start[v] + k as u32);
                    previous = Some(other);
                }
            }
        }
        bounds.push(n as u32);
        EdgeGroups { order, bounds }
    }

    /// The groups, one slice of corners per undirected edge.
    pub fn iter(&self) -> impl Iterator<Item = &[u32]> + '_ {
        self.bounds
            .windows(2)
            .map(move |w| &self.order[w[0] as usize..w[1] as usize])
    }
}

/// For every corner, the smallest corner of the fan it belongs to: corners at the same vertex
/// are in one fan when their faces are linked through edges at that vertex.
pub(super) fn fan_roots(flat: &Flat, groups: &EdgeGroups) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..flat.idx.len() as u32).collect();
    for group in groups.iter() {
        let first = group[0];
        let (a, b) = (flat.idx[first as usize], flat.target(first));
        for &c in &group[1..] {
            for v in [a, b] {
                union(&mut parent, flat.corner_at(first, v), flat.corner_at(c, v));
            }
        }
    }
    for c in 0..parent.len() {
        parent[c] = find(&mut parent, c as u32);
    }
    parent
}

/// The root of `x`'s set, halving the path on the way.
fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let up = parent[parent[x as usize] as usize];
        parent[x as usize] = up;
        x = up;
    }
    x
}

/// Joins the sets of `x` and `y`; the smaller root stays the root.
fn union(parent: &mut [u32], x: u32, y: u32) {
    let (rx, ry) = (find(parent, x), find(parent, y));
    if rx < ry {
        parent[ry as usize] = rx;
    } else {
        parent[rx as usize] = ry;
    }
}
